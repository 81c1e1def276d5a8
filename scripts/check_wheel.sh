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
# a trained policy runs as a method without the learning extra (numpy inference)
"$tmp/venv/bin/python" - <<'PY'
import importlib.util

import gymnasium
import numpy as np

import mtg_mujoco  # noqa: F401 - registers the environment
from mtg_mujoco.learned import Policy

assert importlib.util.find_spec("jax") is None, "the wheel's own install has no JAX"
env = gymnasium.make("mtg_mujoco/Coverage-v0", scenario="static", layout="flat", grid=6)
d = env.observation_space.shape[0]
rng = np.random.default_rng(0)
W = [rng.normal(0, 0.1, s).astype(np.float32) for s in ((d, 8), (8, 8))]
b = [np.zeros(8, np.float32)] * 2
Policy(W, b, {"layout": "flat", "grid": 6, "ticks": 1, "method": "adaptive"}, 4, (20.0, 20.0),
       (d,)).save("policy.npz")
PY
"$tmp/venv/bin/mtg-run" static --no-video --set duration=1 --set "methods=[learned]" \
  --set learned.policy=policy.npz --out run_learned >/dev/null
test -f run_learned/run_learned.npz
test -f run/summary.json && test -f run/run_adaptive.npz && test -f run/trajectories.png
echo "wheel check: installed package ran 'static' from $tmp/work"
