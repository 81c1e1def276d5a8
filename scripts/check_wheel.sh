#!/usr/bin/env bash
# Builds the wheel, installs it in a fresh virtual environment and runs a packaged scenario by
# name from an empty folder: the installed package must find its models and scenarios itself.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$PYTHON" -m pip wheel -q --no-deps -w "$tmp/dist" . >/dev/null
"$PYTHON" -m venv "$tmp/venv"
"$tmp/venv/bin/python" -m pip install -q "$tmp"/dist/mtg_mujoco-*.whl
mkdir "$tmp/work"
cd "$tmp/work"
"$tmp/venv/bin/mtg-run" static --no-video --set duration=2 --out run >/dev/null
for robot in unicycle quadrotor; do  # the other robot files ship too
  "$tmp/venv/bin/mtg-run" static --no-video --set duration=1 --set "dynamics.robot=$robot" \
    --out "run_$robot" >/dev/null
done
"$tmp/venv/bin/python" -m mtg_mujoco.replay run --figures >/dev/null
test -f run/summary.json && test -f run/run_adaptive.npz && test -f run/trajectories.png
echo "wheel check: installed package ran 'static' from $tmp/work"
