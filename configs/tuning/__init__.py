"""The shipped training configs and the RL Baselines3 Zoo hyperparameter files (rl_zoo/). Installed as the data package ``tuning.configs``."""
