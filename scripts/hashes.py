"""Hashes of what runs compute, to show that a refactor changes no number.

Every packaged scenario (a sweep's base) x every registered method x both backends, at 20 s,
a safety run, a comm run and a run of each robot body: the SHA-256 of the trajectories,
commands, samples, model parameters and metrics of each. Bit-identity is a property of one
machine (BLAS kernels and compilers differ between machines), so the hashes are recorded and
checked here, not in CI:

    python scripts/hashes.py > before.json      # before the change
    python scripts/hashes.py --check before.json  # after: exit 1 naming each run that differs
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys

import numpy as np

from mtg_mujoco.registry import METHODS
from mtg_mujoco.scenario import load_scenario, packaged, replace
from mtg_mujoco.sim import simulate
from mtg_mujoco.studies.sweep import is_sweep, load_sweep

DURATION = 20.0
NEW = ("wall_contact", "coverage_1m", "stuck_time", "block_tv", "wall_depth",  # added since
       "unreachable", "outside", "outside_max", "crashes", "sensing")
BODIES = {  # the bodies with controllers of their own, and the unicycle's other controller
    "unicycle": {"dynamics.robot": "unicycle"},
    "unicycle-heading": {"dynamics.robot": "unicycle", "dynamics.unicycle.control": "heading"},
    "quadrotor": {"dynamics.robot": "quadrotor"},
    "unicycle-cbf8": {"dynamics.robot": "unicycle", "safety.kind": "cbf", "team.n_robots": 8},
}


def digest(r) -> str:
    h = hashlib.sha256()
    for a in (r.positions, r.velocities, r.commands, r.samples, r.values, r.a_hat,
              *(r.metrics[k] for k in sorted(r.metrics))):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    stats = {k: v for k, v in r.tracking.items()  # wall times; keys added since, always 0 here
             if not k.startswith("qp_time") and k not in NEW}
    h.update(json.dumps(stats, sort_keys=True).encode())
    return h.hexdigest()[:16]


def cases():
    for name in packaged():
        base = load_sweep(name).base if is_sweep(name) else load_scenario(name)
        for backend in ("ideal", "mujoco"):
            s = replace(base, **{"duration": DURATION, "dynamics.backend": backend,
                                 "video.enabled": False})
            for method in METHODS.names():
                yield f"{name}/{backend}/{method}", s, method
    s = replace(load_scenario("static"), **{"duration": DURATION, "safety.kind": "cbf",
                                            "team.n_robots": 8, "video.enabled": False})
    for backend in ("ideal", "mujoco"):
        yield f"cbf8/{backend}/gaps", replace(s, **{"dynamics.backend": backend}), "gaps"
    s = replace(load_scenario("moving"), **{
        "duration": DURATION, "dynamics.backend": "ideal", "video.enabled": False,
        "team.comm.kind": "disk", "team.comm.radius": 6.0, "team.comm.delay": 1.0,
        "team.comm.drop": 0.2, "team.comm.coverage": "exchanged", "team.comm.zeta": 1.0})
    for method in ("adaptive", "gaps", "voronoi"):
        yield f"network/ideal/{method}", s, method
    s = replace(load_scenario("moving"), **{"duration": DURATION, "video.enabled": False})
    for body, extra in BODIES.items():
        for backend in ("ideal", "mujoco"):
            sb = replace(s, **{"dynamics.backend": backend, **extra})
            yield f"{body}/{backend}/adaptive", sb, "adaptive"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", metavar="FILE", help="compare with hashes written before")
    args = ap.parse_args()
    got = {key: digest(simulate(s, m)) for key, s, m in cases()}
    if not args.check:
        json.dump(got, sys.stdout, indent=1)
        print()
        return 0
    with open(args.check) as f:
        want = json.load(f)
    bad = [k for k in want if got.get(k) != want[k]]
    for k in bad:
        print(f"differs: {k}: {want[k]} -> {got.get(k)}")
    print(f"{len(want) - len(bad)} of {len(want)} runs bit-identical")
    new = sorted(set(got) - set(want))
    if new:  # cases added after the file was written: nothing to compare them with
        print(f"{len(new)} runs not in {args.check}: {', '.join(new)}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
