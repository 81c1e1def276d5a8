"""`python -m mtg_mujoco.experiments paper ...`: the paper's experiments (see mtg_mujoco.cli)."""

import sys

from .cli import experiments_main as main

if __name__ == "__main__":
    sys.exit(main())
