"""The command line: run a scenario or a sweep, replay a run folder, run the experiments.

    python -m mtg_mujoco.run SCENARIO [--out DIR] [--seed N] [--no-video] [--set key=value ...]
                                      [--jobs J] [--setting NAME] [--format png|pdf|svg]
    python -m mtg_mujoco.replay DIR [--figures] [--video [separate|side_by_side]]
                                    [--heatmap model|target|truth] [--format png|pdf|svg] [--out D]
    python -m mtg_mujoco.experiments paper|methods [--seeds N] [--scenarios a,b] [--resume]
                                     [--backends ideal,mujoco] [--scheduler tcp://host:port] ...

SCENARIO is a YAML file or the name of a packaged one (`mtg-run --help` lists them all).
Exit codes: 0 done; 1 the run failed (the folder is left as DIR.incomplete);
2 bad input; 3 off-screen rendering is unavailable (use --no-video).
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections.abc import Callable
from pathlib import Path

from .outputs.style import FORMATS
from .problem import Problem
from .progress import Progress
from .record import RecordError, RunFolderError, load_run, record_name, run_folder
from .scenario import Scenario, ScenarioError, load_scenario, packaged, replace, resolve

EXIT_FAILED, EXIT_INPUT, EXIT_NO_RENDER = 1, 2, 3
HELP_SCENARIO = ("scenario or sweep YAML file, or a packaged scenario's name ("
                 + ", ".join(packaged()) + ")")


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2), like every other bad input."""

    def error(self, message: str):
        self.exit(EXIT_INPUT, f"error: {self.prog}: {message} (see --help)\n")


class Terminated(BaseException):
    """SIGTERM, handled like an interrupt: recorded in INCOMPLETE, workers stopped, exit 143."""


def _terminate(signum, frame):
    raise Terminated("SIGTERM: the run was terminated")


def _on_sigterm() -> None:
    """SIGTERM raises Terminated in the main thread (where the commands run)."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {value}")
    return value


def _first_line(e: BaseException) -> str:
    """An exception's message on one line (MuJoCo's compile errors take two)."""
    text = str(e).strip()
    return text.splitlines()[0] if text else ""


def _error(msg: str, code: int) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return code


def command(main: Callable[..., int]) -> Callable[..., int]:
    """A command's main: an interrupt or SIGTERM before its work began (while the input is
    checked, a user's field function called) ends it with 130 or 143 and one line."""
    import functools

    @functools.wraps(main)
    def wrapper(argv: list[str] | None = None) -> int:
        return guarded(lambda: main(argv), "{how} while the input was checked; nothing was "
                       "written")
    return wrapper


def guarded(body: Callable[[], int], stopped: str = "", failed: str | None = None) -> int:
    """`body()`'s exit code, or the one of how it ended: an interrupt 130 and SIGTERM 143 (saying
    `stopped`, its {how} filled, if given), an error EXIT_FAILED (saying `failed`, its {error}
    filled; without `failed` the error goes on up). Every command ends through here."""
    try:
        return body()
    except (KeyboardInterrupt, Terminated) as e:
        term = isinstance(e, Terminated)
        if stopped:
            how = "terminated (SIGTERM)" if term else "interrupted"
            print("\n" + stopped.format(how=how), file=sys.stderr)
        return 143 if term else 130
    except Exception as e:  # noqa: BLE001 - one line here; the caller kept what it could
        if failed is None:
            raise
        error = f"{type(e).__name__}: {_first_line(e)}"
        print(("\n" if stopped else "") + "error: " + failed.format(error=error),
              file=sys.stderr)
        return EXIT_FAILED


def _no_render() -> str | None:
    """EGL_HINT [why] if off-screen rendering is unavailable here, else None (or, where
    MUJOCO_GL names another backend, that it is the one that does not work)."""
    import os

    from .outputs.video import EGL_HINT, probe

    why = probe()
    if why is None:
        return None
    gl = os.environ.get("MUJOCO_GL", "egl")
    if gl != "egl":
        return (f"off-screen rendering with MUJOCO_GL={gl} does not work here [{why}]: unset "
                "it or set MUJOCO_GL=egl (Debian: libegl1 libegl-mesa0 libgl1-mesa-dri), or "
                "pass --no-video")
    return f"{EGL_HINT} [{why}]"


# --- run ---------------------------------------------------------------------------------


def _writable(folder: Path) -> bool:
    """Can a file be made in `folder`? (Tried: permissions alone pass /proc for root.)"""
    import tempfile

    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".probe"):
            return True
    except OSError:
        return False


def rerun_target(text: str | None, flag: str = "--rerun") -> str | None:
    """A .rrd file or a viewer's address; raises ScenarioError if it is neither, or if
    rerun-sdk is missing."""
    if text is None:
        return None
    from importlib.util import find_spec

    if find_spec("rerun") is None:
        from .outputs.rerun import HINT

        raise ScenarioError(flag, "", HINT)
    if "://" in text:
        _viewer(text, flag)
        return text
    path = Path(text)
    if path.suffix != ".rrd" or path.exists() or not _writable(path.parent):
        raise ScenarioError(flag, "", "a new .rrd file in an existing folder it may write, or "
                            "a viewer's address rerun+http://HOST:PORT/proxy", text)
    return text


def _viewer(text: str, flag: str) -> None:
    """A viewer's address that is well formed and answers (a TCP connection within 2 s), or
    ScenarioError: a run must not simulate for a viewer that is not there."""
    import socket
    from urllib.parse import urlsplit

    url = urlsplit(text)
    try:
        port = url.port
    except ValueError:
        port = -1
    if url.scheme not in ("rerun", "rerun+http", "rerun+https") or not url.hostname or \
            port is not None and not 0 < port < 65536:
        raise ScenarioError(flag, "", "a .rrd file or a viewer's address "
                            "rerun+http://HOST:PORT/proxy", text)
    port = port or (443 if url.scheme.endswith("s") else 9876)
    try:
        socket.create_connection((url.hostname, port), timeout=2.0).close()
    except OSError as e:
        raise ScenarioError(flag, "", f"a Rerun viewer listening at {url.hostname}:{port} "
                            f"({e.strerror or e}; start one with `rerun`, or write a .rrd "
                            "file)", text) from None


def run_parser() -> argparse.ArgumentParser:
    p = Parser(prog="mtg-run", description="Run every method of a scenario "
                                "and write one complete run folder.")
    p.add_argument("scenario", help=HELP_SCENARIO)
    p.add_argument("--out", type=Path, help="run folder to create (default runs/NAME-seedN-TIME)")
    p.add_argument("--seed", type=int, help="override the scenario's seed")
    p.add_argument("--no-video", action="store_true", help="skip the videos (no EGL needed)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set field.gamma=0.3 (repeatable)")
    p.add_argument("--jobs", type=positive_int, default=None,
                   help="worker processes (default: one per method or run, at most the cores)")
    p.add_argument("--setting", help="with a sweep file: run this one setting as a normal run "
                   "(videos, figures), e.g. --setting tau=1")
    p.add_argument("--format", choices=FORMATS, default="png", help="figure format")
    p.add_argument("--rerun", metavar="FILE.rrd|ADDRESS", help="also log the run as a Rerun "
                   "recording: a .rrd file, or stream it live to a viewer at ADDRESS "
                   "(rerun+http://HOST:PORT/proxy); needs the `rerun` extra")
    p.add_argument("--quiet", action="store_true", help="no progress (the summary still prints)")
    return p


def _load(args) -> tuple[Scenario | None, object | None]:
    """(scenario, None) for a normal run, (None, sweep) for a study; raises ScenarioError."""
    from .scenario import parse_overrides
    from .studies.sweep import is_sweep, load_sweep

    overrides = parse_overrides(args.overrides)
    if is_sweep(args.scenario):
        sw = load_sweep(args.scenario, overrides, seed=args.seed)
        if args.setting is None:
            return None, sw
        s = sw.setting(args.setting).scenario
        return (replace(s, **{"video.enabled": False}) if args.no_video else s), None
    if args.setting is not None:
        raise ScenarioError("--setting", args.setting, "a sweep file (with a `study` key)")
    if args.no_video:
        overrides.append(("video.enabled", False))
    return load_scenario(args.scenario, overrides, seed=args.seed), None


@command
def run_main(argv: list[str] | None = None) -> int:
    args = run_parser().parse_args(argv)
    _on_sigterm()
    try:
        s, sw = _load(args)
        rerun = rerun_target(args.rerun)
        if rerun is not None and sw is not None:
            raise ScenarioError("--rerun", "", "a scenario (or a sweep's --setting), not a "
                                "whole sweep")
    except ScenarioError as e:
        return _error(str(e), EXIT_INPUT)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out = args.out or Path("runs") / (f"{sw.name}-{stamp}" if sw else
                                      f"{s.name}-seed{s.seed}-{stamp}")
    if out.exists():
        return _error(f"--out: expected a folder that does not exist yet, got '{out}'",
                      EXIT_INPUT)
    if s is not None and s.video.enabled and (why := _no_render()):
        return _error(why, EXIT_NO_RENDER)
    def body() -> int:
        from .runner import run, run_study

        try:
            with run_folder(out) as tmp:
                if sw is not None:
                    text = run_study(sw, tmp, args.jobs, Progress(quiet=args.quiet),
                                     args.format)
                else:
                    from .outputs.files import run_table

                    summary = run(s, tmp, args.jobs, Progress(s.methods, quiet=args.quiet),
                                  args.format, rerun)
                    text = run_table(summary)
                    for m, res in summary["methods"].items():  # also in summary.json
                        for w in res["warnings"]:
                            print(f"warning: {m}: {w}", file=sys.stderr)
        except RunFolderError as e:
            return _error(str(e), EXIT_INPUT)
        print(text)
        print(f"run folder: {out}")
        return 0

    # the folder is left as OUT.incomplete, its INCOMPLETE holding the traceback
    return guarded(body, f"{{how}}; partial output in {out}.incomplete",
                   f"the run failed ({{error}}); partial output in {out}.incomplete (its "
                   "INCOMPLETE has the traceback)")


# --- replay ------------------------------------------------------------------------------


def replay_parser() -> argparse.ArgumentParser:
    p = Parser(prog="mtg-replay", description="Re-draw the "
                                "figures and re-render the videos of a run folder from its run "
                                "records, without simulating.")
    p.add_argument("folder", type=Path, help="a run folder (with run_<method>.npz)")
    p.add_argument("--figures", action="store_true", help="re-draw the figures")
    p.add_argument("--video", nargs="?", const="separate", choices=("separate", "side_by_side"),
                   help="re-render the videos: one per method (default) or side by side")
    p.add_argument("--heatmap", choices=("model", "target", "truth"),
                   help="what the heat-map on the ground shows")
    p.add_argument("--format", choices=FORMATS, default="png", help="figure format")
    p.add_argument("--out", type=Path, help="where to write (default: the run folder itself)")
    p.add_argument("--jobs", type=positive_int, default=None,
                   help="worker processes for the videos")
    p.add_argument("--rerun", metavar="FILE.rrd", help="write the run as a Rerun recording "
                   "(trajectories, samples, the model's heat-map, metrics; the `rerun` extra)")
    p.add_argument("--quiet", action="store_true", help="no progress")
    return p


@command
def replay_main(argv: list[str] | None = None) -> int:
    args = replay_parser().parse_args(argv)
    _on_sigterm()
    try:
        results = load_run(args.folder)
        rerun = rerun_target(args.rerun)
        if rerun is not None and "://" in rerun:
            raise ScenarioError("--rerun", "", "a new .rrd file (replay writes one)", rerun)
        rs = list(results.values())
        if args.heatmap is not None and args.figures and args.video is None:
            raise ScenarioError("--heatmap", "", "--video (or neither --figures nor --video): "
                                "the heat-map is the videos'", args.heatmap)
        # the records are data; drawing them again needs what they name (a field's function),
        # found where it was when they ran, or here
        from .registry import search

        search(*rs[0].search, Path.cwd())
        problem = Problem(rs[0].scenario, str(args.folder / record_name(rs[0].method)))
    except (RecordError, ScenarioError) as e:
        return _error(str(e), EXIT_INPUT)
    s = problem.scenario
    both = not args.figures and args.video is None and rerun is None
    layout = args.video or (s.video.layout if both else None)
    if layout and (why := _no_render()):
        return _error(why.replace("--no-video", "--figures"), EXIT_NO_RENDER)
    out = args.out or args.folder
    if out.exists() and not out.is_dir():
        return _error(f"--out: expected a folder (or one to create), got the file '{out}'",
                      EXIT_INPUT)
    if args.out is not None and out.resolve() != args.folder.resolve() and \
            any(out.glob("run_*.npz")):
        return _error(f"--out: expected a folder without another run's records, got '{out}'",
                      EXIT_INPUT)

    def body() -> int:
        from .runner import replay

        out.mkdir(parents=True, exist_ok=True)
        progress = Progress(list(results), quiet=args.quiet)
        lines = replay(args.folder, results, out, figures=args.figures or both, layout=layout,
                       rerun=rerun, fmt=args.format, heatmap=args.heatmap, jobs=args.jobs,
                       p=problem, progress=progress)
        progress.end()
        for line in lines:
            print(line)
        return 0

    return guarded(body, failed="replay failed ({error})")  # each file is whole or absent


# --- experiments -------------------------------------------------------------------------


def _common(q, default_out: str, scenarios: str) -> None:
    q.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 (default 10)")
    q.add_argument("--out", type=Path, default=None, help=f"results folder (default {default_out})")
    q.add_argument("--duration", type=float, default=None, help="override T [s] (quick looks)")
    q.add_argument("--backends", default="ideal,mujoco", help="comma list of ideal, mujoco")
    q.add_argument("--scenarios", default=scenarios,
                   help="comma list of scenario files or packaged names")
    q.add_argument("--jobs", type=positive_int, default=None, help="local worker processes")
    q.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786")
    q.add_argument("--resume", action="store_true", help="keep finished runs in OUT, run the rest")
    q.add_argument("--docs", type=Path, default=None, help="also write the report and its "
                   "figures into DOCS (paper: RESULTS.md and results/; methods: NAME.md and "
                   "name/, see --report)")
    q.add_argument("--format", choices=FORMATS, default="png", help="figure format")
    q.add_argument("--quiet", action="store_true", help="no progress")


def experiments_parser() -> argparse.ArgumentParser:
    from .studies.benchmark import SCENARIOS
    from .studies.experiments import PAPER

    p = Parser(prog="mtg-experiments",
                                description="The paper's experiments, and the methods benchmark, "
                                "across seeds.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    q = sub.add_parser("paper", help="scenarios x backends x methods x seeds, figures, claims")
    _common(q, "results/paper", ",".join(PAPER))
    q.add_argument("--sensitivity", default="sensitivity", help="sweep file of the sensitivity "
                   "study (default: the packaged one)")
    q.add_argument("--no-sensitivity", action="store_true", help="skip the sensitivity study")
    q = sub.add_parser("methods", help="every method on the paper's and random fields: ranking, "
                       "Pareto plots, NRMSE(t)")
    _common(q, "results/methods", ",".join(SCENARIOS))
    q.add_argument("--fields", type=int, default=None, help="random fields drawn from "
                   "--random (field seeds 0..N-1; default 10, 0 for none)")
    q.add_argument("--family", default=None, help="train | test: a family's fields instead "
                   "of random ones, its members 0..N-1 (N = --fields, default all 60) on "
                   "--random's settings (docs/families/)")
    q.add_argument("--random", default="random", help="the scenario of the random fields "
                   "(default: the packaged one)")
    q.add_argument("--methods", default=None, help="comma list of methods (default: every "
                   "registered one)")
    q.add_argument("--report", default="METHODS", type=_report_name,
                   help="the report's name: OUT/NAME.md, and DOCS/NAME.md with its figures in "
                   "DOCS/name/ (default METHODS)")
    q.add_argument("--variant", action="append", default=[], metavar="NAME:KEY=VALUE[;...]",
                   help="also run every method (or those after @) with these changes, labelled "
                   "METHOD+NAME, e.g. cbf:safety.kind=cbf or res@gaps:gaps.forget=residual "
                   "(repeatable)")
    q.add_argument("--field-seeds", type=int, default=None, help="seeds of each random or "
                   "family field (default: --seeds)")
    q.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key in every run, e.g. learned.policy=FILE with "
                   "--methods learned,... (repeatable)")
    _learn_parser(sub)
    return p


def _learn_parser(sub) -> None:
    from .studies.learn import Settings

    d = Settings()
    q = sub.add_parser("learn", help="train PPO on the vector environment over training seeds: "
                       "policies, learning curves, checkpoints (the learn extra)")
    q.add_argument("--scenario", default="moving", help="scenario file or packaged name")
    q.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key (repeatable)")
    q.add_argument("--seeds", type=positive_int, default=3, help="training seeds 0..N-1")
    q.add_argument("--steps", type=positive_int, default=d.steps,
                   help="env-steps per seed (rounded up to whole steps of the worlds)")
    q.add_argument("--worlds", type=positive_int, default=d.worlds, help="worlds B")
    q.add_argument("--ticks", type=positive_int, default=d.ticks, help="control ticks a step")
    q.add_argument("--reward", default=d.reward, help="coverage | ergodic | nrmse | information")
    q.add_argument("--target", default=d.target, help="adaptive | uniform: the target covered")
    q.add_argument("--grid", type=positive_int, default=d.grid,
                   help="coarse views' cells per axis, 1-256")
    q.add_argument("--layers", default=",".join(map(str, d.layers)),
                   help="hidden layers' widths, e.g. 128,128")
    q.add_argument("--rollouts", type=positive_int, default=d.rollouts,
                   help="steps per world per update")
    q.add_argument("--every", type=positive_int, default=d.every,
                   help="env-steps between checkpoints (rounded to whole updates)")
    q.add_argument("--family", default=None, help="train | test: each episode on a member "
                   "of the family, its field replacing --scenario's (use random, the "
                   "families' own settings, for the documented study)")
    q.add_argument("--members", type=positive_int, default=d.members,
                   help="with --family: its members 0..N-1")
    q.add_argument("--out", type=Path, default=Path("results/learn"), help="results folder")
    q.add_argument("--resume", action="store_true", help="go on from OUT's checkpoints")
    q.add_argument("--quiet", action="store_true", help="no progress")


def _report_name(text: str) -> str:
    from .scenario import NAME

    if not NAME[0](text) or "." in text:
        raise argparse.ArgumentTypeError(f"expected a plain name without '.', got {text!r}")
    return text


STUDY_KEYS = ("methods", "seed", "dynamics.backend", "duration", "video")


def _variants(items: list[str], methods: list[str]) -> tuple[dict[str, dict], dict]:
    """--variant NAME[@M1,M2]:KEY=VALUE[;...] -> ({name: changes}, {name: its methods})."""
    from .scenario import NAME, parse_overrides

    out: dict[str, dict] = {}
    only: dict[str, tuple[str, ...]] = {}
    for item in items:
        head, sep, rest = item.partition(":")
        name, at, of = head.partition("@")
        if not sep or not NAME[0](name) or "+" in name or name in out:
            raise ScenarioError("--variant", "", "NAME[@METHOD,...]:KEY=VALUE[;KEY=VALUE], NAME "
                                "a new plain name", item)
        if at:
            ms = [m.strip() for m in of.split(",") if m.strip()]
            if not ms or any(m not in methods for m in ms):
                raise ScenarioError(f"--variant {name}", "", "methods among --methods ("
                                    f"{', '.join(methods)}) after @", of)
            only[name] = tuple(ms)
        try:
            pairs = parse_overrides([x for x in rest.split(";") if x.strip()])
        except ScenarioError as e:
            raise ScenarioError(f"--variant {name}", e.key, e.expected) from None
        if not pairs:
            raise ScenarioError("--variant", "", "at least one KEY=VALUE after NAME:", item)
        keys = [k for k, _ in pairs]
        twice = next((k for k in keys if keys.count(k) > 1), None)
        if twice is not None:
            raise ScenarioError(f"--variant {name}", twice, "each key once in a variant", item)
        out[name] = dict(pairs)
        chosen = next((k for k in STUDY_KEYS if k in out[name] or any(
            x.startswith(k + ".") for x in out[name])), None)
        if chosen is not None:  # a study's table compares runs alike in these
            raise ScenarioError(f"--variant {name}", chosen, "a key other than "
                                + ", ".join(STUDY_KEYS) + " (the study's own flags choose "
                                "those: --methods, --seeds, --backends, --duration)")
    return out, only


def _check_reach(args) -> None:
    """What an experiment writes and talks to, checked before its first run: --docs a folder
    (or none yet), --scheduler a cluster that answers (within 10 s)."""
    if args.docs is not None and args.docs.exists() and not args.docs.is_dir():
        raise ScenarioError("--docs", "", "a folder (or one to create)", str(args.docs))
    if args.scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise ScenarioError("--scheduler", "", "dask.distributed installed: pip install "
                                "'mtg_mujoco[dask]'") from None
        try:
            Client(args.scheduler, timeout=10).close()
        except Exception as e:  # noqa: BLE001 - any failure to reach it, said in one line
            raise ScenarioError("--scheduler", "", "a Dask scheduler that answers ("
                                f"{type(e).__name__}: {_first_line(e)})",
                                args.scheduler) from None


def _names(text: str, flag: str, what: str) -> list[str]:
    names = [x.strip() for x in text.split(",") if x.strip()]
    if not names:
        raise ScenarioError(flag, "", f"a comma list of {what}")
    return names


def _plan(args):
    from .registry import BACKENDS, METHODS
    from .studies.experiments import Plan

    backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    bad = [b for b in backends if b not in BACKENDS]
    if bad or not backends:
        raise ScenarioError("--backends", "", BACKENDS.choices() + " (comma list)", bad)
    if not 1 <= args.seeds <= 10_000:
        raise ScenarioError("--seeds", "", "an integer in [1, 10000]", args.seeds)
    if args.duration is not None and not args.duration > 0:
        raise ScenarioError("--duration", "", "a positive number of seconds", args.duration)
    if args.command == "paper":
        names = _names(args.scenarios, "--scenarios", "scenario files or names")
        sources = {resolve(n).stem: resolve(n) for n in names}
        return Plan(sources, backends, args.seeds, args.duration)
    from .core.families import FAMILY_SIZE, STREAMS
    from .studies.benchmark import make_plan

    if args.family is not None and args.family not in STREAMS:
        raise ScenarioError("--family", "", "train or test", args.family)
    fields = args.fields if args.fields is not None else \
        FAMILY_SIZE if args.family is not None else 10
    names = _names(args.scenarios, "--scenarios", "scenario files or names") \
        if args.scenarios.strip() or not fields else []
    methods = _names(args.methods, "--methods", "methods") if args.methods is not None \
        else list(METHODS.names())
    bad = [m for m in methods if m not in METHODS]
    if bad or len(set(methods)) != len(methods):
        raise ScenarioError("--methods", "", "distinct " + METHODS.choices(), bad or methods)
    if args.family is not None and not 1 <= fields <= FAMILY_SIZE:
        raise ScenarioError("--fields", "", f"an integer in [1, {FAMILY_SIZE}] with --family "
                            "(its members)", fields)
    if not 0 <= fields <= 1000:
        raise ScenarioError("--fields", "", "an integer in [0, 1000]", fields)
    if fields and args.family is None and load_scenario(args.random).field.kind != "random":
        raise ScenarioError("--random", "", "a scenario whose field.kind is random (the fields "
                            "are drawn by field.seed)", args.random)
    if args.field_seeds is not None and not 1 <= args.field_seeds <= 10_000:
        raise ScenarioError("--field-seeds", "", "an integer in [1, 10000]", args.field_seeds)
    if args.field_seeds is not None and not fields:
        raise ScenarioError("--field-seeds", "", "to be left out with --fields 0 (no random or "
                            "family fields to seed)", args.field_seeds)
    variants, only = _variants(args.variant, methods)
    from .loading import parse_overrides

    return make_plan(names, fields, backends, args.seeds, args.duration, tuple(methods),
                     args.random, variants, args.family, only, args.field_seeds,
                     dict(parse_overrides(args.set)))


@command
def experiments_main(argv: list[str] | None = None) -> int:
    from .studies import experiments as ex
    from .studies.reports import methods_report, paper_report

    args = experiments_parser().parse_args(argv)
    _on_sigterm()
    if args.command == "learn":
        return _learn(args, argv)
    try:
        plan = _plan(args)
        for r in {(r.scenario, r.backend, r.variant): r for r in plan.runs()}.values():
            plan.scenario(r)  # --duration and --backends validated against each scenario
        sw = None
        if args.command == "paper" and not args.no_sensitivity:
            from .studies.sweep import load_sweep

            sw = load_sweep(args.sensitivity)
        _check_reach(args)
    except ScenarioError as e:
        return _error(str(e), EXIT_INPUT)
    out = args.out or Path("results") / args.command
    if out.exists() and not out.is_dir():
        return _error(f"--out: expected a folder, got the file '{out}'", EXIT_INPUT)
    if out.exists() and not args.resume and any(out.iterdir()):
        return _error(f"--out: expected a new folder (or --resume), got '{out}'", EXIT_INPUT)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        return _error(f"--out: cannot create '{out}' ({e.strerror or e})", EXIT_INPUT)
    wall = time.perf_counter()
    progress = Progress(quiet=args.quiet)
    ran: list = []
    code = guarded(lambda: ran.append(ex.execute(plan, out, args.jobs, args.scheduler,
                                                 progress, args.resume)) or 0,
                   f"{{how}}; the finished runs are kept in {out / 'runs'} (--resume goes on "
                   "from them)")
    if code:
        return code
    done, failed, reused = ran[0]
    progress.end()
    if not args.quiet:
        print(f"{len(plan.runs())} runs, {reused} already done", file=sys.stderr)
    for r, f in failed:
        print(f"failed: {r.name}: {f.error}", file=sys.stderr)
    if failed:
        (out / "failures.log").write_text("".join(f"== {r.name}\n{f.trace}\n" for r, f in failed))
    cmd = "python -m mtg_mujoco.experiments " + shlex.join(  # as a shell would take it back
        a for a in (argv if argv is not None else sys.argv[1:]) if a != "--resume")
    if args.command == "methods":
        for line in methods_report(plan, done, out, args, cmd, wall, reused):
            print(line)
    else:
        for claim, measured in paper_report(plan, done, out, args, sw, cmd, wall, reused,
                                            Progress(quiet=args.quiet)):
            print(f"{claim}: {measured}")
    print(f"results folder: {out}")
    return EXIT_FAILED if failed else 0


def _learn(args, argv) -> int:
    from .loading import parse_overrides
    from .studies import learn

    try:
        layers = tuple(int(x) for x in args.layers.split(","))
        if not layers or min(layers) < 1 or max(layers) > 4096:
            raise ValueError
    except ValueError:
        return _error(f"--layers: expected widths in [1, 4096], e.g. 128,128, got "
                      f"{args.layers!r}", EXIT_INPUT)
    st = learn.Settings(steps=args.steps, worlds=args.worlds, ticks=args.ticks,
                        reward=args.reward, target=args.target, grid=args.grid, layers=layers,
                        rollouts=args.rollouts, every=args.every, family=args.family,
                        members=args.members)
    try:
        s = load_scenario(args.scenario, parse_overrides(args.set))
        learn.check(st, s)
    except ScenarioError as e:
        return _error(str(e), EXIT_INPUT)
    out = args.out
    if args.members != learn.Settings.members and args.family is None:
        return _error("--members: expected to be left out without --family", EXIT_INPUT)
    if out.exists() and (not out.is_dir() or (not args.resume and any(out.iterdir()))):
        return _error(f"--out: expected a new folder (or --resume), got '{out}'", EXIT_INPUT)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        return _error(f"--out: cannot create '{out}' ({e.strerror or e})", EXIT_INPUT)
    cmd = "python -m mtg_mujoco.experiments " + shlex.join(
        a for a in (argv if argv is not None else sys.argv[1:]) if a != "--resume")
    why = learn.unresumable(out, args.seeds) if args.resume else None
    if why:
        return _error(f"--resume: expected {why}", EXIT_INPUT)
    differs = learn.differs(out, st, s) if args.resume else None
    if differs:
        return _error(f"--resume: expected the settings {out} was trained with ({differs})",
                      EXIT_INPUT)
    learn.write_config(out, st, s, args.seeds, cmd)
    progress = Progress([f"learn {args.seeds} seeds"], quiet=args.quiet)
    states: list = []

    def body() -> int:
        for k in range(args.seeds):
            states.append(learn.train(st, s, k, out / f"seed{k}", args.resume,
                                      lambda f, k=k: progress([(k + f) / args.seeds])))
        return 0

    code = guarded(body, f"{{how}}; what was checkpointed is kept in {out} (--resume goes on "
                   "from there)")
    progress.end()
    if code:
        return code
    for done in states:
        k = done["seed"]
        print(f"seed {k}: {done['steps']} env-steps in {done['wall_s']:.0f} s, policy "
              f"{out / f'seed{k}' / 'policy.npz'}")
    return 0
