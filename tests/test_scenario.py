"""Scenarios round-trip: what a run writes loads back to the same scenario and re-runs as it is."""

import math

import pytest
import yaml

from mtg_mujoco.scenario import ScenarioError, from_dict, load_scenario, packaged, replace
from mtg_mujoco.studies.sweep import is_sweep

from .conftest import SCENARIOS

FILES = sorted(p for p in SCENARIOS.glob("*.yaml") if not is_sweep(p))


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_every_scenario_file_round_trips_through_its_resolved_yaml(path, tmp_path):
    s = load_scenario(path)
    written = tmp_path / "scenario.yaml"
    written.write_text(s.to_yaml())
    assert load_scenario(written) == s


@pytest.mark.parametrize("changes", [
    {"model.tau_forget": math.inf},
    {"model.tau_forget": 20.0, "dynamics.force_limit": 3.0},
    {"team.initial_positions": [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0], [7.0, 8.0]]},
])
def test_non_finite_and_nested_values_round_trip(changes, tmp_path):
    s = replace(load_scenario("static"), **changes)
    assert from_dict(yaml.safe_load(s.to_yaml())) == s


@pytest.mark.parametrize("text", ["inf", ".inf", "Infinity", "+inf"])
def test_infinity_may_be_written_as_text(text, tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(f"model:\n  tau_forget: {text}\n")
    assert load_scenario(p).model.tau_forget == math.inf


def test_infinity_is_refused_where_a_finite_number_is_needed(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("duration: .inf\n")
    with pytest.raises(ScenarioError, match="duration: expected a positive finite number"):
        load_scenario(p)


def test_packaged_scenarios_load_by_name_from_anywhere(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert {"static", "moving", "moving_fast", "tracking", "sensitivity"} <= set(packaged())
    assert load_scenario("static") == load_scenario(SCENARIOS / "static.yaml")
    assert load_scenario("moving.yaml").field.gamma == 0.2


def test_an_unknown_name_lists_the_packaged_ones(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ScenarioError, match="one of the names .*moving_fast"):
        load_scenario("statik")


def test_unknown_methods_and_backends_name_the_registered_ones(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("methods: [adaptive, greedy]\n")
    with pytest.raises(ScenarioError, match="methods: expected a list of one of 'adaptive'"):
        load_scenario(p)
