"""The run record: one compressed .npz per method that holds a whole `Result`, and atomic writes.

Run folders, sweeps and experiments all store runs in this one format, so any stored run can be
reloaded, re-plotted and re-rendered without simulating. Every file is written to a temporary
name beside its target and renamed into place: a file that exists is whole.

A record is data: reading one imports neither MuJoCo nor any plug-in outside the package, and
runs no user code (a python field's function is a name; a method or field of the user's keeps
its settings as data). Its scenario is resolved, and what it names imported, only when it is
run or drawn again (a Problem built from it says then what is missing).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import traceback
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import yaml

from .config import ScenarioError
from .loading import FILES, build
from .registry import SEARCHED
from .result import Result
from .schema import Scenario
from .version import __version__

FORMAT = 2  # bump when the layout below changes (and say in `_upgrade` how an older one reads)
ARRAYS = ("t", "positions", "velocities", "commands", "t_s", "samples", "values", "a_hat")
OPTIONAL = ("step_velocities", "headings", "poses", "crashed")  # kept when a run has them


class RecordError(ValueError):
    """A stored run that cannot be read back (truncated, foreign or of another format)."""


@contextmanager
def atomic(path: Path) -> Iterator[Path]:
    """Yield a temporary path beside `path`; rename it onto `path` if the block succeeds."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.part{path.suffix}")  # keeps the type
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def record_name(method: str) -> str:
    return f"run_{method}.npz"


def digest(path: Path) -> str:
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def files_of(s: Scenario) -> dict[str, str]:
    """The files a scenario reads: "field.file", "domain.file", "learned.policy" -> path."""
    return {f"{sec}.{key}": f for sec, key in FILES
            if (f := getattr(getattr(s, sec, None), key, None))}


def keep(s: Scenario, folder: Path) -> Scenario:
    """`s` run on copies of the files it reads kept in `folder` (each named by its content's
    hash), so that the folder holds what it ran on, whatever later happens to the originals."""
    folder = Path(folder).resolve()
    changes = {}
    for key, src in files_of(s).items():
        if Path(src).parent == folder:
            continue
        dst = folder / f"{key.split('.')[0]}-{digest(Path(src))[:16]}{Path(src).suffix.lower()}"
        if not dst.is_file():
            folder.mkdir(parents=True, exist_ok=True)
            with atomic(dst) as tmp:
                shutil.copyfile(src, tmp)
        changes[key] = str(dst)
    if not changes:
        return s
    data = s.data()  # the same settings, on the copies (same contents: nothing to check again)
    for key, path in changes.items():
        sec, name = key.split(".")
        data[sec][name] = path
    return build(data, "keep")


def portable(s: Scenario, folder: Path) -> dict:
    """`s` as data, files inside `folder` named relative to it (the folder re-runs and replays
    wherever it is moved)."""
    data = s.to_dict()
    for sec, key in FILES:
        f = data.get(sec, {})
        if f.get(key) and Path(f[key]).parent == Path(folder).resolve():
            f[key] = Path(f[key]).name
    return data


def save(path: Path, r: Result) -> None:
    """Write `r` to `path` (.npz), atomically, its field file kept beside it (`keep`)."""
    s = keep(r.scenario, path.parent)
    files = {k: digest(Path(f)) for k, f in files_of(s).items()}
    meta = {"format": FORMAT, "mtg_mujoco": __version__, "method": r.method, "search": SEARCHED,
            "scenario": yaml.safe_dump(portable(s, path.parent), sort_keys=False),
            "files": files, "tracking": r.tracking, "warnings": r.warnings,
            "wall_time": r.wall_time, "metrics": list(r.metrics)}
    arrays = {k: getattr(r, k) for k in ARRAYS}
    arrays.update({f"metric_{k}": v for k, v in r.metrics.items()})
    for key in OPTIONAL:
        if getattr(r, key) is not None:
            arrays[key] = getattr(r, key)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic(path) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, meta=np.array(json.dumps(meta)), **arrays)


def load(path: Path) -> Result:
    """The Result stored at `path`; raises RecordError if it is not a whole record."""
    if not zipfile.is_zipfile(path):
        raise RecordError(f"{path}: not a readable run record (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta.get("format") not in (1, FORMAT):
                raise RecordError(f"{path}: record format {meta.get('format')}, "
                                  f"expected {FORMAT} (or 1)")
            arrays = {k: z[k] for k in ARRAYS}
            metrics = {k: z[f"metric_{k}"] for k in meta["metrics"]}
            extra = {k: z[k] for k in OPTIONAL if k in z.files}
    except RecordError:
        raise
    except Exception as e:  # noqa: BLE001 - any failure to read means not a whole record
        raise RecordError(f"{path}: not a readable run record ({type(e).__name__}: {e})") \
            from None
    missing = [k for k in META if k not in meta]
    if missing or not isinstance(meta.get("scenario"), str) or \
            not isinstance(meta.get("method"), str):
        raise RecordError(f"{path}: not a whole run record (its meta lacks "
                          f"{', '.join(missing) or 'a scenario or method'})")
    folders = meta.get("search", [])  # where its plug-ins' modules were found (not imported)
    if not isinstance(folders, list) or not all(isinstance(f, str) for f in folders):
        raise RecordError(f"{path}: not a readable run record (its search folders are not a "
                          "list of paths)")
    try:
        data = yaml.safe_load(meta["scenario"])
    except yaml.YAMLError as e:
        raise RecordError(f"{path}: not a readable run record (its scenario is not YAML: "
                          f"{str(e).splitlines()[0]})") from None
    if not isinstance(data, dict) or not data:
        raise RecordError(f"{path}: not a whole run record (its scenario is empty)")
    _upgrade(data, meta["format"])
    _check_files(path, data, meta.get("files", {}))
    try:
        s = build(data, str(path), resolve=False)  # data: no plug-in's code, no user code
    except ScenarioError as e:
        raise RecordError(f"{path}: not a readable run record (its scenario: {e})") from None
    _check_shapes(path, s, arrays, metrics)
    return Result(meta["method"], s, metrics=metrics, tracking=meta["tracking"],
                  warnings=meta["warnings"], wall_time=meta["wall_time"], search=folders,
                  **extra, **arrays)


def _upgrade(data: dict, format: int) -> None:
    """An older record's scenario in today's keys: format 1 called `video.heatmap` `floor`."""
    video = data.get("video")
    if format == 1 and isinstance(video, dict) and "floor" in video:
        video["heatmap"] = video.pop("floor")


def _check_files(path: Path, data: dict, files: dict) -> None:
    """The files the record ran on, beside it and unchanged (a relative name is relative to the
    record's folder)."""
    for sec, key in FILES:
        f = data.get(sec)
        if not isinstance(f, dict) or not isinstance(f.get(key), str) or not f[key]:
            continue
        file = path.parent / f[key]  # an absolute name stays itself
        f[key] = str(file.resolve())
        want = files.get(f"{sec}.{key}") if isinstance(files, dict) else None
        if want is None:
            continue  # a record from before files were kept
        if not file.is_file():
            raise RecordError(f"{path}: the {sec} file it ran on, {file}, is missing (the run "
                              "folder keeps it: move the folder whole)")
        if digest(file) != want:
            raise RecordError(f"{path}: the {sec} file {file} changed since the run (sha256 "
                              f"{digest(file)[:16]}..., the run's {want[:16]}...)")


META = ("format", "method", "scenario", "tracking", "warnings", "wall_time", "metrics")


def _check_shapes(path: Path, s, arrays: dict, metrics: dict) -> None:
    """Arrays of the shapes its scenario implies, and trajectories that are finite."""
    N, n = s.team.n_robots, s.n_ticks
    n_s = n // s.ticks_per_sample + 1
    want = {"t": (n + 1,), "positions": (n + 1, N, 2), "velocities": (n + 1, N, 2),
            "commands": (n, N, 2), "t_s": (n_s,), "samples": (n_s, N, 2), "values": (n_s, N)}
    for k, shape in want.items():
        if arrays[k].shape != shape:
            raise RecordError(f"{path}: not a whole run record ({k} has shape "
                              f"{arrays[k].shape}, its scenario implies {shape})")
        if not np.all(np.isfinite(arrays[k])):
            raise RecordError(f"{path}: not a whole run record ({k} is not finite)")
    if arrays["a_hat"].shape[0] != n_s or any(v.shape != (n_s,) for v in metrics.values()):
        raise RecordError(f"{path}: not a whole run record (a_hat or a metric is not one "
                          "value per sample instant)")
    if "nrmse" in metrics and not np.all(np.isfinite(metrics["nrmse"])):
        raise RecordError(f"{path}: not a whole run record (its NRMSE is not finite)")


def load_run(folder: str | Path) -> dict[str, Result]:
    """Every method's Result from a run folder, in the scenario's order of methods."""
    folder = Path(folder)
    if not folder.is_dir():
        raise RecordError(f"{folder}: expected a run folder, and there is no such folder")
    found = {p.name[len("run_"):-len(".npz")]: p for p in folder.glob("run_*.npz")}
    if not found:
        raise RecordError(f"{folder}: no run records (run_<method>.npz) in this folder")
    results = {m: load(p) for m, p in found.items()}
    runs = {}
    for m, r in results.items():  # one run's records share their scenario, but for `methods`
        key = {k: v for k, v in r.scenario.to_dict().items() if k != "methods"}
        runs.setdefault(repr(key), []).append(m)
    if len(runs) > 1:
        groups = "; ".join(", ".join(ms) for ms in runs.values())
        raise RecordError(f"{folder}: records of different runs in one folder ({groups}): "
                          "expected one run's")
    order = [m for m in next(iter(results.values())).scenario.methods if m in results]
    return {m: results[m] for m in order + sorted(set(results) - set(order))}


INCOMPLETE = "INCOMPLETE"


class RunFolderError(ValueError):
    """The run folder cannot be had: it (or its .incomplete) exists already, another run's or
    a user's, or it cannot be created there."""


@contextmanager
def run_folder(out: Path) -> Iterator[Path]:
    """Build a run folder as OUT.incomplete/ and rename it to OUT when the block succeeds.

    The .incomplete folder is created exclusively, so one run alone owns it, and nothing that
    this run did not create is ever deleted. A failure leaves OUT.incomplete/INCOMPLETE with the
    error, and re-raises.
    """
    tmp = out.with_name(out.name + ".incomplete")
    try:
        tmp.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:  # e.g. a file where a folder should be
        raise RunFolderError(f"--out: cannot create '{tmp.parent}' ({e.strerror or e}); "
                             "choose another --out") from None
    try:
        tmp.mkdir()
    except FileExistsError:
        raise RunFolderError(f"--out: '{tmp}' exists (another run is writing it, or an earlier "
                             "one failed: its INCOMPLETE says why); move it away or choose "
                             "another --out") from None
    except OSError as e:
        raise RunFolderError(f"--out: cannot create '{tmp}' ({e.strerror or e}); choose "
                             "another --out") from None
    if out.exists():
        tmp.rmdir()
        raise RunFolderError(f"--out: expected a folder that does not exist yet, got '{out}'")
    marker = tmp / INCOMPLETE
    marker.write_text("this run has not finished\n")
    try:
        yield tmp
    except BaseException as e:
        how = "was interrupted" if isinstance(e, KeyboardInterrupt) else \
            "was stopped" if not isinstance(e, Exception) else "failed"
        marker.write_text(f"this run {how}:\n" + "".join(traceback.format_exception(e)))
        raise
    marker.unlink()
    if out.exists():  # made by someone else meanwhile: keep both, overwrite neither
        raise RunFolderError(f"--out: '{out}' appeared while this run wrote '{tmp}'")
    tmp.rename(out)
