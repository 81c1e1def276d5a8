"""The methods benchmark: the ranking's arithmetic, the Pareto set, and a small run end to end."""

import csv
import math

import pytest

from mtg_mujoco.cli import experiments_main
from mtg_mujoco.registry import METHODS
from mtg_mujoco.studies import benchmark as bm


def test_random_fields_rank_as_one_group():
    assert bm.group("random03") == "random" and bm.group("random") == "random"
    assert bm.group("static") == "static" and bm.group("randomly") == "randomly"


def test_paired_wins_count_pairs_of_field_and_seed_and_ignore_ties():
    values = {
        ("random", "ideal", "a", "nrmse"): {("r0", 0): 0.1, ("r0", 1): 0.3, ("r1", 0): 0.2},
        ("random", "ideal", "b", "nrmse"): {("r0", 0): 0.2, ("r0", 1): 0.1, ("r1", 0): 0.2},
        ("random", "ideal", "a", "t_good"): {("r0", 0): 10.0, ("r0", 1): math.inf,
                                             ("r1", 0): math.inf},
        ("random", "ideal", "b", "t_good"): {("r0", 0): 20.0, ("r0", 1): 30.0,
                                             ("r1", 0): math.inf},
    }
    rows = {(r["method"], r["metric"]): r for r in bm.aggregate(values)}
    assert rows[("a", "nrmse")]["wins"] == 1 and rows[("b", "nrmse")]["wins"] == 1
    assert rows[("a", "nrmse")]["mean"] == pytest.approx(0.2)
    a = rows[("a", "t_good")]  # never reaching GOOD is inf: the median says so, the mean skips
    assert a["reached"] == pytest.approx(1 / 3) and a["median"] == math.inf and a["mean"] == 10
    assert a["wins"] == 1 and rows[("b", "t_good")]["wins"] == 1


def test_the_pareto_set_keeps_what_nothing_beats_on_both():
    pts = {"a": (0.5, 0.3), "b": (0.1, 0.1), "c": (0.4, 0.4), "d": (0.5, 0.3)}
    assert bm.pareto(pts) == ["a", "b", "d"]  # c is beaten by a; a and d tie


def test_a_small_benchmark_writes_the_ranking_figures_and_report(tmp_path):
    out, docs = tmp_path / "res", tmp_path / "docs"
    assert experiments_main(["methods", "--seeds", "2", "--duration", "10", "--fields", "2",
                             "--scenarios", "static", "--backends", "ideal", "--out", str(out),
                             "--docs", str(docs)]) == 0
    with open(out / "ranking.csv") as f:
        rows = list(csv.DictReader(f))
    n_methods = len(METHODS.names())
    assert len(rows) == 2 * n_methods * len(bm.METRICS)  # (static, random) x methods x metrics
    assert {r["n"] for r in rows if r["group"] == "random"} == {"4"}  # 2 fields x 2 seeds
    md = (docs / "METHODS.md").read_text()
    for part in ("## Who does best where", "## Ranking", "lowest window NRMSE", "Pareto set",
                 "](methods/pareto_ideal.png)", "## `gaps` against uniform"):
        assert part in md
    assert "goal" not in md.lower() and "not met" not in md
    for name in ("pareto_ideal.png", "nrmse_ideal.png"):
        assert (out / name).stat().st_size > 10_000 and (docs / "methods" / name).exists()
    assert len(list((out / "runs").rglob("*.npz"))) == 3 * n_methods * 2


@pytest.mark.parametrize("extra, expected", [
    (["--methods", "adaptive,bogus"], "--methods: expected distinct one of"),
    (["--methods", "uniform,uniform"], "--methods: expected distinct"),
    (["--fields", "-1"], "--fields: expected an integer in [0, 1000]"),
    (["--random", "nowhere.yaml"], "nowhere.yaml: expected an existing scenario file"),
    (["--variant", "a:b"], "--variant a: b: expected key.path=value"),
    (["--variant", "cbf:safety.kind=qp"], "with --variant cbf: safety.kind: expected one of"),
    (["--variant", "nocolon"], "--variant: expected NAME[@METHOD,...]:KEY=VALUE"),
])
def test_bad_benchmark_options_are_one_line(tmp_path, capsys, extra, expected):
    code = experiments_main(["methods", "--out", str(tmp_path / "x"), *extra])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and expected in err, err


def test_a_safety_variant_is_reported_against_its_unfiltered_twin(tmp_path):
    out = tmp_path / "res"
    assert experiments_main(["methods", "--seeds", "1", "--duration", "10", "--fields", "0",
                             "--scenarios", "static", "--backends", "ideal", "--methods",
                             "adaptive", "--variant", "n6:team.n_robots=6", "--variant",
                             "n6cbf:team.n_robots=6;safety.kind=cbf", "--report", "SAFETY",
                             "--out", str(out)]) == 0
    md = (out / "SAFETY.md").read_text()
    assert md.startswith("# SAFETY: every method and variant across seeds")
    assert "| static | ideal | adaptive+n6cbf vs adaptive+n6 |" in md
    with open(out / "ranking.csv") as f:
        methods = {r["method"] for r in csv.DictReader(f)}
    assert methods == {"adaptive", "adaptive+n6", "adaptive+n6cbf"}


def test_the_walls_report_is_read_from_the_runs(tmp_path):
    """On a domain with walls the report counts covered seeds, holds each method against the
    cosine basis (a method without a basis against the best cosine run) and counts centres in
    walls; the best-covering method per field is named with those counts."""
    out = tmp_path / "w"
    assert experiments_main(["methods", "--scenarios", "office", "--fields", "0", "--seeds", "1",
                             "--duration", "20", "--backends", "ideal", "--methods",
                             "uniform,hedac", "--variant", "cosine:ergodic.basis=cosine",
                             "--report", "W", "--out", str(out)]) == 0
    text = (out / "W.md").read_text()
    walls = text.split("## Walls")[1].split("## Figures")[0]
    rows = [r.split(" | ") for r in walls.splitlines() if r.startswith("| office")]
    assert {r[2] for r in rows} == {"uniform", "uniform+cosine", "hedac", "hedac+cosine"}
    assert all(r[7] == "0" for r in rows)  # no centre in a wall on the ideal backend
    hedac = next(r for r in rows if r[2] == "hedac")
    assert "than the best cosine-basis method" in hedac[6]
    covered = {r[2]: int(r[3].split(" of ")[0]) for r in rows}
    assert covered["uniform"] == 0  # 20 s cannot cover a 20 m office
    assert "- office, ideal, uniform target: uniform covers in 0 of 1" in walls
    assert "goal" not in walls.lower() and "met." not in walls


def test_the_best_covering_method_is_said_with_its_depth_into_the_walls():
    """The centres found in walls and the depth into the walls' contact margin, beside the
    margin; beyond it (the ideal backend's discs overlap walls) how far into the wall; a record
    without the depth says so."""
    def case(deep, backend="mujoco", inside=0):
        return {("lake", backend, "uniform"): [bm.Claim(10, 0.99, "uniform", 10, 10, 10, inside,
                                                        deep, 0.01, 0.03, 0.06)]}

    def line(best):
        return bm.walls_best(best)[-1]

    assert line(case(0.0078)) == ("- lake, mujoco, uniform target: uniform covers in 10 of 10 "
                                  "seeds, block_tv below the cosine basis's in 10 of 10 (means "
                                  "0.030 against 0.060), 0 centres in walls, 7.8 mm deep into the "
                                  "10 mm contact margin.")
    assert line(case(math.nan)).endswith("depth into the walls not recorded.")
    assert line(case(0.25, "ideal", inside=3)).endswith(
        ", 3 centres in walls, a disc 240.0 mm into a wall (beyond its 10 mm contact margin).")
    assert bm.walls_best({}) == []


def test_a_body_variant_has_a_section_of_its_own_and_stays_out_of_the_ranking(tmp_path):
    """A variant that changes dynamics.robot alone is a body, not a method: the report shows
    it beside the point mass (per group, backend and method, with the filter auto ran) and
    ranks the methods on the point mass alone."""
    out = tmp_path / "b"
    assert experiments_main(["methods", "--scenarios", "office", "--fields", "0", "--seeds", "2",
                             "--duration", "10", "--backends", "ideal", "--methods",
                             "uniform", "--variant", "uni:dynamics.robot=unicycle",
                             "--report", "B", "--out", str(out)]) == 0
    text = (out / "B.md").read_text()
    bodies = text.split("## Bodies")[1].split("## Figures")[0]
    rows = [r.split(" | ") for r in bodies.splitlines() if r.startswith("| office")]
    assert [(r[2], r[3], r[4]) for r in rows] == [("point", "none", "uniform"),
                                                 ("unicycle", "cbf", "uniform")]
    assert all(r[-2] == "0" and r[-1] == "1.000 |" for r in rows)  # no crash, always sensing
    assert "(" in rows[1][6]  # two seeds: a mean with their range
    with open(out / "ranking.csv") as f:
        assert {r["method"] for r in csv.DictReader(f)} == {"uniform"}
    walls = text.split("## Walls")[1].split("## Bodies")[0]
    assert "uniform+uni" not in walls


def test_body_variants_are_named_by_their_body_and_kept_apart():
    """A variant that sets the body with other keys, or a second variant of the same body, is
    a row of its own, named by its body and its variant."""
    from mtg_mujoco.studies.bodies import body_variants
    from mtg_mujoco.studies.experiments import Plan

    plan = Plan({}, ("ideal",), 1, variants={
        "uni": {"dynamics.robot": "unicycle"}, "uni2": {"dynamics.robot": "unicycle"},
        "odd": {"dynamics.robot": "unicycle", "team.u_max": 2.0},
        "pt": {"dynamics.robot": "point"}, "cos": {"ergodic.basis": "cosine"}})
    assert body_variants(plan) == {"uni": "unicycle", "uni2": "unicycle (uni2)",
                                   "odd": "unicycle (odd)", "pt": "point (pt)"}
