"""`python -m mtg_mujoco.run SCENARIO ...`: run a scenario or a sweep (see mtg_mujoco.cli)."""

import sys

from .cli import run_main as main

if __name__ == "__main__":
    sys.exit(main())
