"""The package's shape: data flows one way through layers, no cycles, short functions, and a
repository that stands on its own."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import ROOT

PKG = ROOT / "mtg_mujoco"
# Every module in a layer of its own, lowest first: a module may import those below it, never
# one above (annotations included), so the order is the package's one way of data.
LAYERS = [
    "version", "config", "registry", "colors", "gl", "numerics",
    # the numerics: arrays in, arrays out
    "core.__init__", "core.basis", "core.domain", "core.bodies", "core.metrics", "core.target",
    "core.field", "core.families", "core.laplacian", "core.model", "core.sensor", "core.comm",
    "core.ergodic", "core.survey", "core.methods", "core.hedac", "core.safety",
    # the scenario, and what is built from it once
    "schema", "checks", "loading", "fields", "domains", "dynamics", "bodies.__init__",
    "bodies.base", "bodies.point", "bodies.unicycle", "bodies.quadrotor", "starts", "cache",
    "problem", "scenario",
    # a run, and what it leaves
    "scene", "robots", "episode", "batch", "result", "sim", "record",
    "outputs.__init__", "outputs.style", "outputs.files", "outputs.figures", "outputs.video",
    "outputs.rerun",
    # what is made of runs
    "studies.__init__", "studies.jobs", "studies.store", "studies.figures", "studies.sweep",
    "studies.experiments", "studies.bodies", "studies.benchmark", "studies.reports", "runner",
    "envs.common", "envs.coverage", "envs.parallel", "envs.vector", "envs.policy", "envs.family",
    "envs.__init__",
    "learned", "studies.learn",
    "progress", "cli", "run", "replay", "experiments", "__init__",
]


def modules() -> dict[str, Path]:
    return {".".join(p.relative_to(PKG).with_suffix("").parts): p for p in PKG.rglob("*.py")}


def layer(name: str) -> int:
    return LAYERS.index(name)


def imports(name: str, path: Path) -> set[str]:
    """Package modules that `name` imports (at any depth, for type checking too), as names of
    `modules()` (a package as its __init__)."""
    pkg = name.split(".")[:-1]  # the package a relative import starts from
    found, todo = set(), [ast.parse(path.read_text())]
    while todo:
        node = todo.pop()
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.ImportFrom) and child.level > 0:
                base = pkg[: len(pkg) - (child.level - 1)]
                target = ".".join([*base, *(child.module or "").split(".")]).strip(".")
                if child.module:  # `from .x import y`: module x (y may be a name in it)
                    found.add(target)
                found.update(f"{target}.{a.name}".strip(".") for a in child.names)
            elif isinstance(child, ast.ImportFrom) and (child.module or "").startswith(
                    "mtg_mujoco"):
                found.add(child.module.removeprefix("mtg_mujoco").strip(".") or "__init__")
            todo.append(child)
    mods = modules()
    return {m if m in mods else f"{m}.__init__" for m in found
            if m in mods or f"{m}.__init__" in mods} - {name}


def test_every_module_has_a_layer_of_its_own():
    assert sorted(LAYERS) == sorted(modules()) and len(set(LAYERS)) == len(LAYERS)


def test_no_module_imports_a_layer_above_it():
    bad = [f"{n} -> {m}" for n, p in modules().items() for m in imports(n, p)
           if layer(m) > layer(n)]
    assert bad == []


def test_the_import_graph_has_no_cycle():
    mods = modules()
    graph = {n: imports(n, p) for n, p in mods.items()}
    state: dict[str, int] = {}

    def visit(n, trail):
        state[n] = 1
        for m in graph.get(n, ()):
            if state.get(m) == 1:
                raise AssertionError(" -> ".join([*trail, n, m]))
            if m not in state:
                visit(m, [*trail, n])
        state[n] = 2

    for n in graph:
        if n not in state:
            visit(n, [])


def test_the_core_knows_nothing_of_mujoco_files_or_scenarios():
    for name, path in modules().items():
        if name.startswith("core."):
            text = path.read_text()
            assert not re.search(r"^\s*(import|from) (mujoco|yaml|matplotlib)", text, re.M), name
            assert "open(" not in text and "read_text" not in text, name


def test_the_core_imports_nothing_above_it_not_even_for_type_checking():
    """Core takes plain parameters: no scenario, field file or problem type reaches it, in
    annotations neither (a plug-in declares its own settings with mtg_mujoco.config)."""
    allowed = {"config", "registry", "version"}
    bad = []
    for name, path in modules().items():
        if not name.startswith("core."):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.level >= 2 or (
                    node.module or "").startswith("mtg_mujoco")):
                top = (node.module or "").removeprefix("mtg_mujoco.").split(".")[0]
                if top not in allowed:
                    bad.append(f"{name}: from {'.' * node.level}{node.module or ''}")
    assert bad == []


def test_nothing_is_built_through_a_registry_when_the_package_is_imported():
    """Importing the package imports no plug-in by name (a section's defaults are made when a
    scenario is, not at import), and no MuJoCo."""
    code = ("import sys, mtg_mujoco; from mtg_mujoco.registry import REGISTRIES; "
            "print([k for k, r in REGISTRIES.items() if r._loaded], 'mujoco' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True)
    assert out.stdout.split() == ["[]", "False"]


def test_no_function_is_longer_than_60_lines():
    long = []
    for name, path in modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and \
                    node.end_lineno - node.lineno + 1 > 60:
                long.append(f"{name}.{node.name}")
    assert long == []


def test_no_text_points_outside_the_repository():
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if files.returncode != 0:
        pytest.skip("not a git checkout")
    pattern = re.compile(r"\.\./shared|SPEC\.md|SPEC \d|[Ii]ssue [0-9]+|issue tracker")
    hits = []
    for rel in files.stdout.split():
        p = ROOT / rel
        if p.suffix in (".py", ".md", ".yaml", ".xml", ".toml", ".txt", ".sh", "") and p.is_file():
            if rel == "tests/test_layout.py":
                continue
            for i, line in enumerate(p.read_text(errors="ignore").splitlines(), 1):
                if pattern.search(line):
                    hits.append(f"{rel}:{i}: {line.strip()[:80]}")
    assert hits == []


def test_no_report_or_doc_grades_against_a_goal_of_ours():
    """The package measures and compares; it has no goals: no "goal met", no verdict of a
    threshold of its own, in its code, its scenarios or its docs (a robot's goal point, as
    Voronoi's, is no such thing)."""
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if files.returncode != 0:
        pytest.skip("not a git checkout")
    pattern = re.compile(r"\bnot met\b|\*\*met\*\*|: met\b|\bgoals? (is |are )?met\b|goal \(|"
                         r"\bgoal:|\bgoal (set|for)\b|goal [<>]=|\bthe goal\b|\bcontradicted\b|"
                         r"\binconclusive\b|\*\*supported\*\*", re.IGNORECASE)
    hits = []
    for rel in files.stdout.split():
        if rel.startswith(("mtg_mujoco/", "docs/", "scripts/", "benchmarks/")) or \
                rel == "README.md":
            p = ROOT / rel
            if p.suffix in (".py", ".md", ".yaml") and p.is_file():
                for i, line in enumerate(p.read_text(errors="ignore").splitlines(), 1):
                    if pattern.search(line):
                        hits.append(f"{rel}:{i}: {line.strip()[:80]}")
    assert hits == []
