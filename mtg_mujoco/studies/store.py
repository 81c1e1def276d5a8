"""One resumable store of finished runs: a run record per run, written as each run finishes.

Sweeps and experiments keep their runs here; an interrupted study resumes from what is stored.
A stored run is reused only if it is whole and was made from the same scenario and method;
anything else is run again, with a warning.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from ..record import RecordError, keep, load, save
from ..result import Result
from ..scenario import replace
from ..schema import Scenario


def settled(s: Scenario) -> Scenario:
    """s with `safety.kind: auto` written as the filter it runs: a run stored before auto was
    the default (safety.kind none) is the run auto makes of the same body."""
    if s.safety.kind != "auto" or s.filter_kind == "auto":
        return s
    return replace(s, "a stored run", **{"safety.kind": s.filter_kind})


class Store:
    def __init__(self, root: Path):
        self.root = Path(root)

    def path(self, name: str) -> Path:
        return self.root / f"{name}.npz"

    def get(self, name: str, s: Scenario, method: str) -> Result | None:
        """The stored run `name` if it is whole and of (s, method), else None."""
        p = self.path(name)
        if not p.exists():
            return None
        try:
            r = load(p)
        except RecordError as e:
            print(f"warning: {e}; running it again", file=sys.stderr)
            return None
        # the same configuration: the files it kept, and any list of methods beside its own (a
        # run of one method does not depend on which others a study runs)
        same = settled(dataclasses.replace(r.scenario, methods=s.methods)) == \
            settled(keep(s, p.parent))
        if r.method != method or not same:
            print(f"warning: {p}: stored for another configuration; running it again",
                  file=sys.stderr)
            return None
        return r

    def put(self, name: str, r: Result) -> None:
        save(self.path(name), r)

    def names(self) -> list[str]:
        return sorted(str(p.relative_to(self.root).with_suffix("")) for p in
                      self.root.rglob("*.npz"))
