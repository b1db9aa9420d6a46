"""The shipped scenario files. Installed as the data package ``ipf_env.configs``."""
