"""Scenarios: frozen, validated configuration built once from YAML.

Every parameter has a default (docs/method.md says where each comes from); a YAML file overrides
any subset. Validation happens here, at the edge, in two parts: the keys (loading.py: an unknown
key, a wrong type or an out-of-range value; checks.py: keys that must agree), then what can only
be checked by building it (problem.py: the domain, the field over the run, the robot body, the
starts, each plug-in's own checks). Either raises `ScenarioError`, whose message names the file,
the key path and what was expected. A resolved scenario written back out (`to_yaml`) loads to
an equal one. The schema itself is schema.py.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from . import registry
from .config import ScenarioError
from .loading import (
    FILES,
    absolute_files,
    build,
    packaged,
    parse_overrides,
    read_yaml,
    resolve_path,
    set_key,
)
from .problem import Problem
from .schema import NAME, Field, Scenario, plain

__all__ = ["FILES", "NAME", "Field", "Scenario", "ScenarioError", "from_dict", "load_scenario",
           "packaged", "parse_overrides", "plain", "replace", "resolve"]

resolve = resolve_path  # a scenario file by path, or the name of a packaged one


def from_dict(data: dict, source: str = "<dict>") -> Scenario:
    """Build and validate a Scenario from plain data: its keys, each method's section checked
    against that method's Config, and a Problem built from it (which checks what must be built:
    the domain, the field, the body, the starts, the plug-ins')."""
    s = build(data, source)
    Problem(s, source)
    return s


def load_scenario(
    path: str | Path, overrides: list[tuple[str, Any]] | None = None, seed: int | None = None
) -> Scenario:
    """Read a scenario YAML file (or a packaged one by name), apply `--set` style overrides and a
    seed, and validate."""
    path = resolve_path(path)
    data = read_yaml(path)
    if isinstance(data, dict) and "study" in data:  # a sweep of scenarios, not one
        raise ScenarioError(str(path), "study", "a scenario, and this file is a study of "
                            "several (run it with python -m mtg_mujoco.run FILE; "
                            "mtg_mujoco.studies.sweep.load_sweep reads it)", data["study"])
    data.setdefault("name", path.stem)
    registry.search(path.parent, Path.cwd())  # where its fields' and methods' modules live
    absolute_files(data, path.parent)  # the file's paths are relative to the file
    for key, value in first_methods(overrides or []):
        set_key(data, key, value)
    absolute_files(data, Path.cwd())  # and those given with --set to the working directory
    if seed is not None:
        data["seed"] = seed
    try:
        return from_dict(data, str(path))
    except ScenarioError as e:  # a key given with --set (or --seed) is named as given there
        given = [k for k, _ in overrides or []]
        if any(e.key == k or e.key.startswith((k + ".", k + "[")) for k in given):
            raise ScenarioError("--set", e.key, e.expected, e.got) from None
        if seed is not None and e.key == "seed":
            raise ScenarioError("--seed", "", e.expected, e.got) from None
        raise


def first_methods(changes) -> list[tuple[str, Any]]:
    """(key, value) pairs with `methods` first: a method's own section is a key once the
    method is named, whatever order the keys were given in."""
    return sorted(changes, key=lambda kv: kv[0] != "methods")


def replace(scenario: Scenario, source: str = "<replace>", /, **changes: Any) -> Scenario:
    """A copy with nested changes, e.g. replace(s, **{"dynamics.backend": "ideal"}); validated,
    with errors naming `source` (where the changes came from). A relative `field.file` is
    relative to the working directory, as with --set (the copy's scenario.yaml re-runs from
    anywhere)."""
    data = scenario.data()
    for key, value in first_methods(changes.items()):
        try:
            set_key(data, key, value)
        except ScenarioError as e:
            raise ScenarioError(source, e.key, e.expected) from None
    if any(f"{sec}.{key}" in changes for sec, key in FILES):
        absolute_files(data, Path.cwd())
    return from_dict(data, source)
