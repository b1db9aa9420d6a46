"""``python -m ipf_env.scenarios``: run a scenario (see :mod:`ipf_env.scenarios.cli`)."""

import sys

from ipf_env.scenarios.cli import main

sys.exit(main())
