"""`python -m mtg_mujoco.replay DIR ...`: re-draw and re-render a run folder (mtg_mujoco.cli)."""

import sys

from .cli import replay_main as main

if __name__ == "__main__":
    sys.exit(main())
