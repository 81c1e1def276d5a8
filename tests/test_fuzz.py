"""Property-based: random scenarios through the library either refuse in one line or run clean.

Each example changes a few keys of the static scenario to values drawn from around and beyond
their valid ranges (wrong types too), then loads and, if valid, simulates it on the ideal backend
(and the MuJoCo one for some). A rejection must be one line naming a key; a run must finish with
finite metrics wherever they are defined. `benchmarks/fuzz.py --examples 1000` runs more.
"""

from __future__ import annotations

import math
import os

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mtg_mujoco import simulate
from mtg_mujoco.registry import METHODS
from mtg_mujoco.scenario import ScenarioError, load_scenario

EXAMPLES = int(os.environ.get("MTG_FUZZ_EXAMPLES", "200"))
NUMBER = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6))
ODD = st.one_of(st.none(), st.text(max_size=5), st.booleans(), st.lists(st.integers(), max_size=3))


# a star-shaped polygon about the centre of the 20 m square: simple whatever its radii
STAR = st.lists(st.floats(2.0, 9.9), min_size=3, max_size=8).map(
    lambda r: [[10 + q * math.cos(2 * math.pi * k / len(r)),
                10 + q * math.sin(2 * math.pi * k / len(r))] for k, q in enumerate(r)])


def mostly(valid, *bad):
    """Valid values three times in four, then anything of `bad`."""
    return st.one_of(valid, valid, valid, st.one_of(*bad))


KEYS = {
    "duration": mostly(st.sampled_from([1.0, 2.0, 3.0]), st.floats(-5, 5),
                       st.sampled_from([0.5, 0.0, 2.05, math.nan, math.inf]), ODD),
    "seed": mostly(st.integers(0, 2**63 - 1), st.integers(-5, 2**64), ODD),
    "team.n_robots": mostly(st.integers(1, 12), st.integers(-2, 300), ODD),
    "team.u_max": mostly(st.floats(0.01, 5), NUMBER),
    "rates.sample_rate": mostly(st.sampled_from([0.5, 1.0, 2.0, 5.0, 10.0]), NUMBER),
    "field.gamma": mostly(st.floats(0.01, 1.0), NUMBER),
    "field.noise_std": mostly(st.floats(0, 2), NUMBER),
    "field.bumps": mostly(
        st.lists(st.fixed_dictionaries({
            "center": st.lists(st.floats(-10, 30), min_size=2, max_size=2),
            "sigma": st.floats(0.1, 20), "amplitude": st.floats(1e-3, 10)}),
            min_size=1, max_size=3),
        st.lists(st.fixed_dictionaries({
            "center": st.lists(NUMBER, min_size=2, max_size=2), "sigma": NUMBER,
            "amplitude": NUMBER}), max_size=2), ODD),
    "model.n_basis": mostly(st.integers(2, 14), st.integers(-1, 40), ODD),
    "model.width": mostly(st.floats(0.1, 5), NUMBER),
    "model.alpha": mostly(st.floats(1e-3, 100), NUMBER),
    "model.tau_forget": mostly(st.one_of(st.floats(0.1, 100), st.just("inf")), NUMBER),
    "model.sharing": mostly(st.sampled_from(["pooled", "per_robot"]), st.just("shared")),
    "target.floor": mostly(st.floats(0, 0.99), NUMBER),
    "ergodic.n_coeffs": mostly(st.integers(1, 20), st.integers(-1, 200), ODD),
    "ergodic.s_k": mostly(st.sampled_from(["paper", "integral"]), st.just("other")),
    "domain.size": mostly(st.lists(st.floats(1, 50), min_size=2, max_size=2),
                          st.lists(NUMBER, min_size=2, max_size=2), ODD),
    "domain.grid": mostly(st.integers(2, 60), st.integers(-1, 2000), ODD),
    "dynamics.backend": mostly(st.sampled_from(["ideal", "mujoco"]), st.just("bullet")),
    "dynamics.tau": mostly(st.floats(1e-3, 2), NUMBER),
    "dynamics.force_limit": mostly(st.one_of(st.none(), st.floats(0.1, 50)), NUMBER),
    "methods": mostly(st.sampled_from([[m] for m in METHODS.names()]),
                      st.just(["bogus"]), st.just([]), ODD),
    "field.kind": mostly(st.sampled_from(["bumps", "random", "python", "family"]),
                         st.just("nope"), ODD),
    "field.seed": mostly(st.integers(0, 2**63 - 1), st.integers(-5, 2**64), ODD),
    "field.count": mostly(st.integers(1, 12), st.integers(-2, 200), ODD),
    "field.sigmas": mostly(st.lists(st.floats(0.2, 5), min_size=2, max_size=2).map(sorted),
                           st.lists(NUMBER, min_size=2, max_size=2), ODD),
    "field.drift": mostly(st.floats(0, 30), NUMBER),
    "gaps.beta": mostly(st.floats(0, 20), NUMBER),
    "gaps.prior": mostly(st.floats(0.01, 10), NUMBER),
    "gaps.tau": mostly(st.one_of(st.none(), st.floats(0.1, 100)), NUMBER),
    "lawnmower.spacing": mostly(st.one_of(st.none(), st.floats(0.05, 30)), NUMBER),
    "voronoi.gain": mostly(st.floats(0.01, 10), NUMBER),
    "field.callable": mostly(st.sampled_from([f"tests.fieldfuncs:{f}" for f in (
        "ridge", "smooth", "spill", "glitch")]), st.sampled_from([
            f"tests.fieldfuncs:{f}" for f in ("negative", "wrong_shape", "complex_values",
                                              "exits", "zero_late", "huge", "tiny")]),
        st.just("nosuch:phi"), ODD),
    "field.moving": mostly(st.booleans(), ODD),
    "safety.kind": mostly(st.sampled_from(["auto", "none", "cbf"]), st.just("qp"), ODD),
    "safety.distance": mostly(st.one_of(st.none(), st.floats(0.1, 5)), NUMBER),
    "safety.gamma": mostly(st.floats(0.1, 10), NUMBER),
    "team.comm.kind": mostly(st.sampled_from(["all", "none", "disk"]), st.just("mesh"), ODD),
    "team.comm.radius": mostly(st.floats(0, 30), NUMBER),
    "team.comm.drop": mostly(st.floats(0, 0.9), NUMBER),
    "team.comm.coverage": mostly(st.sampled_from(["shared", "exchanged"]), ODD),
    "team.clearance": mostly(st.floats(0, 0.24), NUMBER),
    "dynamics.radius": mostly(st.floats(0.05, 2), NUMBER),
    "domain.kind": mostly(st.sampled_from(["rectangle", "polygon"]), st.just("hexagon"), ODD),
    "domain.outline": mostly(STAR, st.lists(st.lists(st.floats(-5, 25), min_size=2,
                                                     max_size=2), max_size=6),
                             st.lists(st.lists(NUMBER, min_size=2, max_size=2), max_size=4), ODD),
    "domain.holes": mostly(st.lists(STAR.map(lambda o: [[10 + 0.3 * (x - 10), 10 + 0.3 * (y - 10)]
                                                        for x, y in o]), max_size=1),
                           st.lists(st.lists(st.lists(NUMBER, min_size=2, max_size=2),
                                             max_size=4), max_size=2), ODD),
    "ergodic.basis": mostly(st.sampled_from(["cosine", "laplacian", None]), st.just("fourier")),
    "hedac.length": mostly(st.floats(0.1, 20), NUMBER),
    "hedac.sigma": mostly(st.floats(0.1, 5), NUMBER),
    "hedac.target": mostly(st.sampled_from(["model", "uniform"]), ODD),
    "hedac.apart": mostly(st.booleans(), ODD),
    "dynamics.robot": mostly(st.sampled_from(["point", "unicycle", "quadrotor"]),
                             st.just("tank"), ODD),
    "dynamics.unicycle.projection": mostly(st.floats(0.01, 0.5), NUMBER),
    "dynamics.unicycle.control": mostly(st.sampled_from(["projection", "heading"]), ODD),
    "dynamics.unicycle.reads": mostly(st.sampled_from(["projected", "centre"]), ODD),
    "dynamics.unicycle.torque": mostly(st.floats(0.05, 10), NUMBER),
    "dynamics.quadrotor.attitude_bandwidth": mostly(st.floats(2, 80), NUMBER,
                                                    st.floats(80, 2000)),
    "dynamics.unicycle.friction": mostly(st.floats(0.05, 3), NUMBER),
    "dynamics.unicycle.turn_gain": mostly(st.floats(0.1, 20), NUMBER),
    "dynamics.mass": mostly(st.floats(0.1, 10), NUMBER),
    "dynamics.wall_margin": mostly(st.floats(0, 2), NUMBER),
    "team.comm.period": mostly(st.one_of(st.none(), st.sampled_from([0.1, 0.5, 1.0])), NUMBER),
    "dynamics.quadrotor.velocity_tau": mostly(st.floats(0.05, 2), NUMBER),
    "dynamics.quadrotor.tilt": mostly(st.floats(5, 60), NUMBER),
    # rates a controller keeps at h = 2 ms and 10 Hz control, and any other number
    "dynamics.unicycle.rate": mostly(st.sampled_from([10.0, 50.0, 100.0, 250.0]), NUMBER),
    "dynamics.quadrotor.rate": mostly(st.sampled_from([100.0, 250.0, 500.0]), NUMBER),
    "dynamics.quadrotor.velocity_rate": mostly(st.sampled_from([10.0, 50.0]), NUMBER),
    "field.family": mostly(st.sampled_from(["train", "test"]), ODD),
    "field.index": mostly(st.integers(0, 59), st.integers(-3, 100), ODD),
    "model.cells": mostly(st.one_of(st.none(), st.integers(1, 12)), st.integers(-2, 500), ODD),
    "model.forget": mostly(st.sampled_from(["time", "residual"]), st.just("never"), ODD),
    "model.scale": mostly(st.floats(1e-3, 10), NUMBER),
    "gaps.uncertainty": mostly(st.sampled_from(["variance", "reduction"]), ODD),
    "gaps.forget": mostly(st.sampled_from(["time", "residual"]), ODD),
    "gaps.scale": mostly(st.floats(1e-3, 10), NUMBER),
    "gaps.noise": mostly(st.floats(0, 3), NUMBER),
    "gaps.start": mostly(st.sampled_from(["gaps", "uniform"]), ODD),
    "gaps.until": mostly(st.floats(0, 1), NUMBER),
    "gaps.trust": mostly(st.sampled_from(["always", "informed"]), ODD),
}


CHANGES = st.lists(st.sampled_from(sorted(KEYS)), min_size=1, max_size=4, unique=True).flatmap(
    lambda keys: st.tuples(*[st.tuples(st.just(k), KEYS[k]) for k in keys]))


@settings(max_examples=EXAMPLES, deadline=None, derandomize="MTG_FUZZ_EXAMPLES" not in os.environ,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(CHANGES)
def test_random_scenarios_refuse_in_one_line_or_run_clean(changes):
    base = [("duration", 2.0), ("domain.grid", 40), ("dynamics.backend", "ideal"),
            ("methods", ["adaptive"])]
    try:
        s = load_scenario("static", [*base, *changes])
    except ScenarioError as e:
        assert "\n" not in str(e) and ": expected " in str(e), str(e)
        return
    r = simulate(s, s.methods[0])
    for name, v in r.metrics.items():
        v = v[1:] if name.startswith("erg_") else v  # undefined at t = 0 (no coverage yet)
        assert np.all(np.isfinite(v)), (name, changes)
    assert np.all(np.isfinite(r.positions)) and np.all(np.isfinite(r.a_hat))
    assert all(math.isfinite(x) for x in r.tracking.values())
