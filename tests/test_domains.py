"""Domains that are not an empty rectangle: the free space, its Laplacian basis, walls on both
backends, and bad domains refused in one line."""

import numpy as np
import pytest

from mtg_mujoco import simulate
from mtg_mujoco.cache import cached_eigenpairs
from mtg_mujoco.cli import run_main
from mtg_mujoco.core.basis import CosineBasis, Grid
from mtg_mujoco.core.domain import Domain, rectangles, slide
from mtg_mujoco.core.ergodic import SMC
from mtg_mujoco.core.laplacian import LaplacianBasis, eigenpairs, laplacian
from mtg_mujoco.problem import Problem
from mtg_mujoco.scenario import replace
from mtg_mujoco.scene import contact_margin

from .conftest import scenario

B = ["--no-video", "--set", "dynamics.backend=ideal", "--set", "duration=10"]
# three walls 0.4 m thick with 1.6 m gaps, alternately at the top and the bottom: a serpentine
SERPENTINE = {"domain.kind": "polygon", "domain.outline": [[0, 0], [20, 0], [20, 20], [0, 20]],
              "domain.holes": [[[5, 0], [5.4, 0], [5.4, 18.4], [5, 18.4]],
                               [[10, 1.6], [10.4, 1.6], [10.4, 20], [10, 20]],
                               [[15, 0], [15.4, 0], [15.4, 18.4], [15, 18.4]]]}


def small_map():
    free = np.ones((7, 7), bool)
    free[3, :5] = False  # a wall from the bottom, open at the top
    free[5, 2:] = False
    free[0, 6] = False
    return Domain(Grid(7.0, 7.0, 7), free)


def test_distances_and_geodesics_match_brute_force_on_a_small_map():
    d = small_map()
    G, free = 7, d.free
    cells = [(i, j) for i in range(G) for j in range(G)]
    # Floyd-Warshall on the same moves: 4-neighbours, and diagonals past no wall's corner
    D = np.full((G * G, G * G), np.inf)
    for i, j in cells:
        D[i * G + j, i * G + j] = 0.0 if free[i, j] else np.inf
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)):
            a, b = i + di, j + dj
            if 0 <= a < G and 0 <= b < G and free[i, j] and free[a, b] and \
                    free[a, j] and free[i, b]:
                D[i * G + j, a * G + b] = np.hypot(di, dj)
    for k in range(G * G):
        D = np.minimum(D, D[:, k:k + 1] + D[k:k + 1, :])
    src = np.array([[0, 0], [6, 6], [4, 1]])
    got = d.geodesic(src)
    for s, g in zip(src, got, strict=True):
        want = D[s[0] * G + s[1]].reshape(G, G)
        assert np.allclose(np.where(np.isinf(want), -1, want), np.where(np.isinf(g), -1, g))
    walls = [c for c in cells if not free[c]]
    for i, j in cells:  # to the nearest wall cell's face (or A's edge), brute force
        if free[i, j]:
            faces = [np.hypot(i - a, j - b) - 0.5 for a, b in walls] + \
                [i + 0.5, j + 0.5, G - i - 0.5, G - j - 0.5]
            assert d.distance[i, j] == pytest.approx(min(faces))
    assert d.pieces.max() == 1


def test_rectangles_cover_exactly_the_occupied_cells():
    occ = ~small_map().free
    got = np.zeros_like(occ, int)
    for a, b, c, e in rectangles(occ):
        got[a:b + 1, c:e + 1] += 1
    assert np.array_equal(got, occ.astype(int))


def test_on_an_empty_square_the_laplacian_basis_is_the_cosine_one():
    grid = Grid(20.0, 20.0, 100)
    lap = LaplacianBasis(Domain(grid, np.ones((100, 100), bool)), 100)
    k = np.arange(12)
    exact = np.sort((np.pi**2 * (k[:, None] ** 2 + k[None] ** 2) / 400.0).ravel())
    assert np.allclose(lap.lam[1:20], exact[1:20], rtol=0.01) and abs(lap.lam[0]) < 1e-9
    f = lap.f.reshape(lap.n, -1)
    assert np.allclose(f @ f.T * grid.dA, np.eye(lap.n), atol=1e-9)  # orthonormal
    cos = CosineBasis(grid, 10)
    # Lambda_k is the cosine basis' weight at the same eigenvalue
    assert np.allclose(np.sort(lap.Lambda_k[0])[::-1][:20],
                       np.sort(cos.Lambda_k.ravel())[::-1][:20], rtol=0.03)
    # the ergodic metric of one fixed trajectory against the uniform target, within 1%
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.normal(0.0, 0.3, (4000, 4, 2)), axis=0) % 40.0
    x = np.where(x > 20.0, 40.0 - x, x)  # a random walk folded into A
    metrics = []
    for basis in (cos, lap):
        smc = SMC(basis, 4, 1.0)
        mu_k = basis.project(np.full((100, 100), 1 / 400.0))[None]
        for j, xj in enumerate(x):
            smc.accumulate(xj, 0.1 * j, mu_k)
        metrics.append(float(smc.metric(mu_k)[0]))
    assert metrics[1] == pytest.approx(metrics[0], rel=0.01)


def test_laplacian_eigenfunctions_solve_their_equation_and_respect_walls():
    s = scenario("static", **SERPENTINE)
    p = Problem(s)
    lap = p.basis
    assert isinstance(lap, LaplacianBasis)
    L, cells = laplacian(p.domain)
    for k in (1, 5, 30):  # -Lap f_k = lambda_k f_k on the free cells
        v = lap.f[k][cells[:, 0], cells[:, 1]]
        assert np.abs(L @ v - lap.lam[k] * v).max() < 1e-6 * np.abs(L @ v).max()
    # Neumann at a wall's face (wall at x in [5, 5.4], cells of 0.2 m): no gradient through
    # it, and in the half cell before it the normal slope grows linearly off the face
    y = np.linspace(2.0, 17.0, 31) + 0.07  # off the lines of cell centres (kinks)
    for face, inward in ((5.0, -1.0), (5.4, 1.0)):
        at = [lap.gradients(np.stack([np.full_like(y, face + inward * d), y], 1))[:, 0, :, 0]
              for d in (1e-9, 0.025, 0.05)]
        assert np.abs(at[0]).max() < 1e-7 * np.abs(at[2]).max()
        assert np.allclose(at[2], 2 * at[1], atol=1e-12)
    # and by finite differences, everywhere the gradient is the values' (near walls too)
    rng = np.random.default_rng(1)
    x = rng.uniform(0.0, 20.0, (3000, 2))
    x = x[p.domain.is_free(x)]
    e = 1e-6
    for axis in (0, 1):
        de = np.eye(2)[axis] * e
        fd = (lap.values(x + de) - lap.values(x - de))[:, 0] / (2 * e)
        assert np.allclose(fd, lap.gradients(x)[:, 0, :, axis], atol=1e-6)


def test_a_robot_beside_a_face_is_drawn_back_off_it():
    """Seed 12 of the empty square, uniform, ideal: when the half cell at A's edge was flat
    across the edge the robots, once in it, slid along the edges for good (coverage 0.65,
    window NRMSE 0.095 against the cosine basis's 0.027)."""
    s = scenario("static", seed=12, **{"dynamics.backend": "ideal", "ergodic.basis": "laplacian",
                                       "duration": 150.0})
    r = simulate(s, "uniform")
    assert r.tracking["coverage_1m"] > 0.95


def test_the_basis_is_cached_by_the_domains_hash(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    d = small_map()
    a = LaplacianBasis(d, 20, cached_eigenpairs(d, 20))
    assert len(list((tmp_path / "mtg_mujoco").glob("laplacian-*.npz"))) == 1
    b = LaplacianBasis(d, 20, cached_eigenpairs(d, 20))
    assert np.array_equal(a.f, b.f) and np.array_equal(a.lam, b.lam)
    assert np.allclose(eigenpairs(d, 20)[1], a.f)


def test_a_polygon_and_a_map_of_the_same_shape_give_the_same_mask(tmp_path):
    import imageio.v3 as iio

    poly = Problem(scenario("static", **SERPENTINE)).domain.free
    img = np.where(poly, 255, 0).astype(np.uint8).T[::-1]  # rows top (y = Ly) down
    iio.imwrite(tmp_path / "m.png", img)
    np.save(tmp_path / "m.npy", ~poly)
    for f in ("m.png", "m.npy"):
        s = scenario("static", **{"domain.kind": "map", "domain.file": str(tmp_path / f)})
        assert np.array_equal(Problem(s).domain.free, poly), f


def test_a_map_is_read_as_seen(tmp_path):
    import imageio.v3 as iio

    img = np.full((10, 20), 255, np.uint8)  # 10 rows (y), 20 columns (x)
    img[0, 0] = 0  # the top-left pixel: x = 0, y = Ly
    iio.imwrite(tmp_path / "m.png", img)
    s = scenario("static", **{"domain.kind": "map", "domain.file": str(tmp_path / "m.png"),
                              "domain.size": [20.0, 10.0], "domain.grid": 20})
    free = Problem(s).domain.free
    assert not free[0, 19] and free.sum() == 20 * 20 - 2  # a 1 x 1 m pixel: 2 cells of 0.5 m


@pytest.mark.parametrize("sets, key", [
    (["domain.kind=map", "domain.file=nothing.png"], "domain.file: expected an existing file"),
    (["domain.kind=map", "domain.file=bad.png"], "domain.file: expected a readable"),
    (["domain.kind=map", "domain.file=walls.npy"], "domain.file: expected a free space"),
    (["domain.kind=polygon", "domain.outline=[[0,0],[10,10],[10,0],[0,10]]"],
     "domain.outline: expected a simple polygon (Self-intersection"),
    (["domain.kind=polygon", "domain.outline=[[0,0],[5,5],[10,10]]"],
     "domain.outline: expected points that enclose an area (they lie on a line)"),
    (["domain.kind=polygon", "domain.outline=[[0,0],[10,0],[10,10]]",
      "domain.holes=[[[12,1],[13,1],[13,2]]]"], "domain.holes[0]: expected a hole inside"),
    (["domain.kind=polygon", "domain.outline=[[0,0],[30,0],[30,10]]"],
     "domain.outline: expected points inside A"),
    (["domain.kind=polygon"], "domain.outline: expected a list of [x, y] points"),
    (["domain.kind=polygon", "domain.outline=[[0,0],[20,0],[20,20],[0,20]]",
      "domain.holes=[[[4,4],[16,4],[16,16],[4,16]]]", "team.initial_positions=[[10,10]]",
      "team.n_robots=1"], "team.initial_positions[0]: expected a point in the free space"),
    (["domain.kind=rectangle", "domain.outline=[[0,0],[1,0],[1,1]]"], "domain.outline"),
])
def test_bad_domains_are_one_line_naming_the_key(sets, key, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.png").write_bytes(b"not a png")
    np.save(tmp_path / "walls.npy", np.ones((5, 5), bool))
    args = [x for s in sets for x in ("--set", s)]
    assert run_main(["static", *B, *args, "--out", "o"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and key in err, err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("backend", ["ideal", "mujoco"])
@pytest.mark.parametrize("method", ["adaptive", "uniform", "gaps", "hedac", "voronoi", "lawnmower"])
def test_no_robot_centre_is_ever_in_a_wall(backend, method):
    s = scenario("static", **SERPENTINE, **{"dynamics.backend": backend, "duration": 40.0})
    r = simulate(s, method)
    p = Problem(s)
    x = r.positions.reshape(-1, 2)
    assert p.domain.is_free(x).all()
    if backend == "mujoco":  # the disc stays out too: never beyond the walls' contact margin
        c = p.domain.cells(x)
        assert p.domain.distance[c[:, 0], c[:, 1]].min() > s.dynamics.radius - 0.1
        assert "wall_contact" in r.tracking
        assert 0.0 <= r.tracking["wall_depth"] <= contact_margin(s.team.u_max, s.dynamics.radius)
    assert np.isfinite(r.metrics["nrmse"]).all()


@pytest.mark.parametrize("robot", ["point", "unicycle", "quadrotor"])
@pytest.mark.parametrize("u_max", [1.0, 2.0])
def test_a_robot_driven_into_a_wall_stops_within_its_contact_margin(robot, u_max):
    """Head-on into a wall at u_max, then pressing on: MuJoCo's soft contact lets the hull in
    by about v / (e omega) (7.5 mm at 1 m/s for the point mass, omega = 51 rad/s at the default
    solref), inside the margin of 10 mm per m/s; at rest the disc stays clear of the wall. (A
    quadrotor brakes short of the wall: here without its brake; with it, it never touches.)"""
    brake = {"dynamics.quadrotor.brake": False} if robot == "quadrotor" else {}
    s = scenario("office", **{"team.n_robots": 1, "team.u_max": u_max, "dynamics.robot": robot,
                              "dynamics.backend": "mujoco", **brake})
    if robot == "quadrotor":
        braked = Problem(replace(s, **{"dynamics.quadrotor.brake": True})).team()
        braked.reset(np.array([[2.0, 8.0]]))
        for _ in range(round(4.0 / s.rates.control_dt)):
            braked.step(np.array([[0.0, u_max]]))
        assert braked.totals.wall_contact_time == 0 and braked.totals.wall_depth == 0
    team = Problem(s).team()
    team.reset(np.array([[2.0, 8.0]]))  # a wall along y = 9.8 for x in [0, 4]
    for _ in range(round(4.0 / s.rates.control_dt)):  # 1.8 m to go, at 1.2 m/s at most (unicycle)
        team.step(np.array([[0.0, u_max]]))
    margin = contact_margin(s.team.u_max, s.dynamics.radius)
    assert margin == pytest.approx(0.01 * u_max)
    assert 0.3 * margin < team.totals.wall_depth < margin  # it met the wall, and stayed out
    assert team.totals.wall_contact_time > 1.0  # then pressed on against it
    if robot == "point":
        assert 9.8 - s.dynamics.radius - team.positions[0, 1] > 0.5 * margin


def margin_of(s):
    return contact_margin(s.team.u_max, s.dynamics.radius)


def test_the_contact_margin_grows_with_speed_up_to_a_fifth_of_a_radius():
    s = scenario("office")
    assert margin_of(replace(s, **{"team.u_max": 0.5})) == pytest.approx(0.005)
    assert margin_of(replace(s, **{"team.u_max": 100.0})) == pytest.approx(0.05)
    assert margin_of(replace(s, **{"dynamics.radius": 0.01})) == pytest.approx(0.002)


def test_sliding_keeps_the_part_along_the_wall():
    d = small_map()  # cells of 1 m; cell (3, 0..4) is wall
    x = np.array([[2.5, 1.5], [2.5, 1.5], [2.5, 6.5]])
    step = np.array([[1.0, 0.3], [1.0, 0.0], [1.0, 0.0]])
    got = slide(d, x, step)
    assert np.allclose(got, [[2.5, 1.8], [2.5, 1.5], [3.5, 6.5]])


def test_pieces_the_team_cannot_reach_are_left_out_and_said():
    cut = {"domain.kind": "polygon", "domain.outline": [[0, 0], [20, 0], [20, 20], [0, 20]],
           "domain.holes": [[[14, 0], [15, 0], [15, 20], [14, 20]]], "duration": 10.0,
           "dynamics.backend": "ideal"}
    s = scenario("static", **cut)
    p = Problem(s)
    assert p.left_out == pytest.approx(5 * 20, rel=0.02) and p.domain.pieces.max() == 1
    assert (p.initial_positions()[:, 0] < 14).all()
    r = simulate(s, "uniform")
    assert any("leaves out" in w for w in r.warnings)
    mu = p.method("uniform").density(np.zeros((1, 100, 100)))[0]
    assert mu[p.domain.free].sum() * p.grid.dA == pytest.approx(1.0) and mu[75:].max() == 0


def test_no_robot_stops_for_good_in_a_walls_corner():
    """A free cell with walls on two sides: the stencil of its corner quadrant has no other
    free corner; the gradient there is the cell's own, so robots do not stall (they did, 80% of
    the time on the lake, before)."""
    free = np.ones((20, 20), bool)
    free[:5, :] = False
    free[:, :5] = False
    d = Domain(Grid(4.0, 4.0, 20), free)
    lap = LaplacianBasis(d, 30)
    corner = np.array([[1.01, 1.01]])  # in cell (5, 5), towards the wall corner
    assert np.abs(lap.gradients(corner)[0, 0, 1:]).max() > 1e-3
    s = scenario("static", **SERPENTINE, **{"dynamics.backend": "ideal", "duration": 60.0})
    r = simulate(s, "uniform")
    assert r.tracking["stuck_time"] < 0.05 and r.tracking["coverage_1m"] > 0.5


def test_spread_measures_against_hand_counts():
    from mtg_mujoco.core import metrics

    grid = Grid(4.0, 4.0, 4)  # 1 m cells, 16 blocks of one cell each
    free = np.ones((4, 4), bool)
    x = np.array([[[0.5, 0.5]], [[0.5, 0.5]], [[3.5, 0.5]], [[3.5, 0.5]]])  # (4 ticks, 1, 2)
    v = np.array([[[0, 0]], [[0, 0]], [[3, 0]], [[0, 0.05]]], float)
    mass = np.full(16, 1 / 16)
    m = metrics.spread(x, v, 1.0, grid, free, mass)
    # within 1 m of (0.5, 0.5) or (3.5, 0.5): the two cells, and one neighbour each way
    assert m["coverage_1m"] == pytest.approx(6 / 16)
    assert m["stuck_time"] == pytest.approx(2 / 3)  # speeds 0, 3, 0.05 after the start
    assert m["block_tv"] == pytest.approx(0.5 * (2 * abs(0.5 - 1 / 16) + 14 / 16))


def hedac(free, length=1.0, L=20.0):
    from mtg_mujoco.core.basis import RBFBasis
    from mtg_mujoco.core.hedac import Hedac
    from mtg_mujoco.core.methods import Context

    G = free.shape[0]
    grid = Grid(L, L, G)
    ctx = Context(grid, RBFBasis(grid, 4, 1.0), 1, 1.0, 0.1, 0.5, 0.01, np.inf, True, free)
    return Hedac(ctx, Hedac.Config(length=length))


def test_hedacs_potential_solves_its_equation_and_decays_as_the_closed_form():
    from scipy.special import k0

    h = hedac(np.ones((100, 100), bool))
    s = np.zeros((100, 100))
    s[50, 50] = 1.0  # a point source at (10.1, 10.1)
    u = h.potential(s)
    L, cells = laplacian(h.domain)
    v = u[cells[:, 0], cells[:, 1]]
    assert np.abs(v + L @ v - s[cells[:, 0], cells[:, 1]]).max() < 1e-12
    # -ell^2 Lap u + u = delta: u ~ K0(r / ell), the modified Bessel function, away from the
    # source (r >> h) and from the walls (10 ell away)
    r = np.array([2.0, 3.0, 4.0])
    got = u[50 + (r / 0.2).astype(int), 50]
    want = k0(r / 1.0)
    assert np.allclose(got / got[0], want / want[0], rtol=0.05)


def test_hedacs_coverage_stays_on_its_side_of_a_wall():
    """With walls, what a robot covers spreads through the free space: all of it on the
    robot's side of a thin wall (a Euclidean kernel of width sigma = 1 m puts a quarter of it
    across one 0.3 m away), its mass kept, and on open ground the Gaussian's spread."""
    free = np.ones((100, 100), bool)  # 20 m, 0.2 m cells
    free[51:53, :] = False  # a closed wall at x = 10.2-10.6 m
    h = hedac(free)
    x = np.array([[9.9, 10.1]])  # 0.3 m from the wall
    for _ in range(10):
        h.command(x, np.ones((1, 100, 100)), None, None, None)
    c = h.covered()
    assert c[53:].max() == 0  # nothing behind the wall
    assert c.sum() * 0.2 * 0.2 == pytest.approx(1.0)  # a density, as the Gaussian's
    euclid = h._kernel(x) * 0.04
    assert euclid[53:].sum() > 0.2
    # on open ground, the variance per axis is sigma^2, as K's
    h = hedac(np.pad(np.ones((98, 98), bool), 1))
    x = np.array([[10.1, 10.1]])  # a cell's centre
    h.command(x, np.ones((1, 100, 100)), None, None, None)
    c = h.covered() * 0.04
    xs = (np.arange(100) + 0.5) * 0.2 - 10.1
    assert (c.sum(axis=1) * xs**2).sum() == pytest.approx(1.0, rel=0.02)


def test_hedacs_heat_does_not_pass_through_walls():
    free = np.ones((40, 40), bool)
    free[19:21, :] = False  # a wall across A, closed
    s = np.zeros((40, 40))
    s[5, 20] = 1.0
    assert hedac(free.copy(), L=8.0).potential(s)[21:].max() == 0
    free[19:21, 30:34] = True  # a door
    assert hedac(free, L=8.0).potential(s)[21:].max() > 0


@pytest.mark.parametrize("backend", ["ideal", "mujoco"])
def test_the_safety_filter_keeps_the_discs_out_of_the_walls(backend):
    s = scenario("static", **SERPENTINE, **{"dynamics.backend": backend, "duration": 40.0,
                                            "safety.kind": "cbf"})
    r = simulate(s, "adaptive")
    p = Problem(s)
    b = p.domain.boxes
    x = r.positions.reshape(-1, 2)
    q = np.stack([np.clip(x[:, None, 0], b[:, 0], b[:, 1]),
                  np.clip(x[:, None, 1], b[:, 2], b[:, 3])], axis=-1)
    gap = np.linalg.norm(x[:, None] - q, axis=-1).min()  # to the nearest box, exactly
    assert gap >= s.dynamics.radius - (1e-6 if backend == "ideal" else 0.02), gap
    assert r.tracking["qp_failures"] == 0


def test_voronoi_with_walls_heads_round_a_wall_not_into_it():
    """One robot, all the mass behind a wall that is open only at the top: its goal is up its
    own corridor, along the shortest free path, and the partition is by geodesic distance."""
    from mtg_mujoco.core.methods import GeodesicCells

    free = np.ones((20, 20), bool)  # 1 m cells
    free[9:11, :16] = False  # a wall from the bottom up to y = 16 m
    d = Domain(Grid(20.0, 20.0, 20), free)
    cells = GeodesicCells(d, every=1, ahead=2.0, radius=0.25)
    mu = np.zeros((1, 20, 20))
    mu[0, 15, 2] = 1.0  # behind the wall, at the bottom
    goal = cells.goals(np.array([[4.5, 2.5]]), mu, np.zeros(1, int))[0]
    assert goal[1] > 2.5 + 1.0 and goal[0] < 9.0  # up its corridor, on its side of the wall
    two = cells._goals(np.array([[4.5, 2.5], [15.5, 2.5]]), mu, np.zeros(2, int))
    assert np.allclose(two[1], [15.5, 2.5], atol=1.0)  # the robot beside the mass stays


def test_the_survey_tours_every_lane_through_free_space_only():
    from mtg_mujoco.core.survey import lanes, split, tour

    d = Problem(scenario("static", **SERPENTINE)).domain
    ways = lanes(d, 2.0, 0.5)
    assert len(ways) == 10 and all(d.is_free(w).all() for w in ways)  # one run per column
    t = tour(d, ways)
    # densely along the tour: never in a wall (straight pieces join free cells' centres)
    fine = np.concatenate([np.linspace(a, b, 20) for a, b in zip(t[:-1], t[1:], strict=True)])
    assert d.is_free(fine).all()
    pieces = split(t, 4)
    lengths = [np.linalg.norm(np.diff(q, axis=0), axis=1).sum() for q in pieces]
    assert np.allclose(lengths, lengths[0], rtol=1e-9)
    assert np.allclose(pieces[0][0], t[0]) and np.allclose(pieces[-1][-1], t[-1])


def test_hedac_robots_with_their_own_potentials_part_instead_of_herding():
    """One potential for the team: the robots climb it together (two within 1 m of each other
    at most ticks); one each, its source without the others' bumps: they spread and cover more."""
    base = scenario("office", **{"dynamics.backend": "ideal", "duration": 150.0,
                                 "methods": ["hedac"]})
    runs = {a: simulate(replace(base, **{"hedac.apart": a}), "hedac") for a in (False, True)}

    def spread(r):
        x = r.positions
        d = np.linalg.norm(x[:, :, None] - x[:, None], axis=-1)
        return d[:, *np.triu_indices(x.shape[1], 1)].mean()

    assert spread(runs[True]) > 2 * spread(runs[False])
    assert runs[True].tracking["coverage_1m"] > runs[False].tracking["coverage_1m"] + 0.05
    p = Problem(base)
    h = p.method("hedac")
    x = np.array([[3.1, 3.1], [3.1, 15.1], [15.1, 15.1], [15.1, 3.1]])  # at cell centres
    mu = np.full((p.grid.G, p.grid.G), 1.0 / p.domain.area) * p.domain.free
    s = h.sources(mu, x)  # each robot's is cut around the others, not around itself
    cells = np.round(x / p.domain.h - 0.5).astype(int)
    for i, j in ((0, 2), (2, 0), (1, 3)):
        assert s[i][tuple(cells[j])] == 0.0 < s[j][tuple(cells[j])]
