"""Shared scenarios for the tests: the packaged ones, shortened where a test allows."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from mtg_mujoco.scenario import Scenario, load_scenario, replace

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


def _egl() -> str | None:
    from mtg_mujoco.outputs.video import probe

    return probe()


# Rendering tests skip where no off-screen GL works, except where MTG_REQUIRE_EGL is set (.ci/run
# sets it): there they run, and fail, so that a CI without EGL cannot pass them by skipping.
EGL = _egl()
needs_egl = pytest.mark.skipif(EGL is not None and not os.environ.get("MTG_REQUIRE_EGL"),
                               reason=f"no off-screen GL here: {EGL}")


def scenario(name: str = "static", **changes) -> Scenario:
    """A repository scenario with dotted-key changes, e.g. scenario(**{"duration": 20.0})."""
    s = load_scenario(SCENARIOS / f"{name}.yaml")
    return replace(s, **changes) if changes else s


@pytest.fixture
def registered():
    """register(registry, name, entry) for this test only."""
    done = []

    def add(registry, name, entry):
        registry.register(name, entry)
        done.append((registry, name))

    yield add
    for registry, name in done:
        registry.unregister(name)


@pytest.fixture(scope="session")
def static_ideal_runs():
    """300 s on the static field, ideal backend, both methods (shared by several tests)."""
    from mtg_mujoco import simulate

    s = scenario("static", **{"dynamics.backend": "ideal"})
    return {m: simulate(s, m) for m in ("uniform", "adaptive")}
