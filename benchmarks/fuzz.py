"""Many more random scenarios than CI runs: the property test of tests/test_fuzz.py, N examples.

    python benchmarks/fuzz.py [--examples 1000]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--examples", type=int, default=1000)
    args = p.parse_args()
    env = dict(os.environ, MTG_FUZZ_EXAMPLES=str(args.examples))
    return subprocess.call([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                            str(ROOT / "tests" / "test_fuzz.py")], cwd=ROOT, env=env)


if __name__ == "__main__":
    sys.exit(main())
