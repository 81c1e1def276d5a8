"""README.md is a front door: short, its Python blocks run as pasted, its links lead somewhere."""

import os
import re
import subprocess
import sys

import pytest

from .conftest import ROOT

README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"```python\n(.*?)```", README, re.S)
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")),
        ROOT / "mtg_mujoco" / "models" / "README.md"]


def test_the_readme_is_a_front_door():
    assert len(README.splitlines()) <= 250
    commands = re.findall(r"^    make (\w+)$", README, re.M)
    assert commands == ["run", "test"]  # the two fresh-machine commands, and no others
    assert "docs/still.png" in README and (ROOT / "docs" / "still.png").stat().st_size > 10_000


@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_each_python_block_runs_as_pasted(code, tmp_path):
    """In a fresh interpreter, from an empty folder, as a reader would paste it."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip()  # each block prints what it shows


def test_there_are_an_episode_and_an_environment_example():
    assert len(BLOCKS) >= 2
    assert any("Episode(" in b for b in BLOCKS) and any("gymnasium.make(" in b for b in BLOCKS)


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name if p.parent.name != "models"
                         else "models-README")
def test_every_relative_link_leads_to_a_file(doc):
    text = doc.read_text()
    bad = []
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text):
        if "://" in target:
            continue
        if not (doc.parent / target).exists():
            bad.append(target)
    assert bad == []


def test_every_long_doc_has_a_table_of_contents_that_links_its_sections():
    from mtg_mujoco.studies.reports import anchor

    for doc in sorted((ROOT / "docs").glob("*.md")):
        lines = doc.read_text().splitlines()
        if len(lines) <= 100:
            continue
        heads = [ln.lstrip("#").strip() for ln in lines if ln.startswith(("## ", "### "))]
        first = next(i for i, ln in enumerate(lines) if ln.startswith("## "))
        links = set(re.findall(r"\]\((#[^)]+)\)", "\n".join(lines[:first])))
        assert links and links <= {anchor(h) for h in heads}, (doc.name, links - {
            anchor(h) for h in heads})


def test_a_reports_contents_are_made_once_and_remade_when_it_grows():
    from mtg_mujoco.studies.reports import contents

    page = "# R\n\nMade by x.\n\n## A b\n\ntext\n\n## `c` d, e\n\nmore\n"
    once = contents(page)
    assert "- [A b](#a-b)\n- [`c` d, e](#c-d-e)\n" in once and contents(once) == once
    grown = contents(once + "\n## F\n\nlast\n")
    assert grown.count("<!-- contents -->") == 1 and "- [F](#f)" in grown
