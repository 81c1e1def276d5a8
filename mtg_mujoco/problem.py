"""The coverage problem of a scenario, built once: the grid, the free space the team covers, the
true field, the robot body, the bases and the starts; and from them every stage of a run.

A validated Scenario becomes a Problem once (scenario.from_dict builds one to validate, and
each process that runs it builds its own). Every check that must build something to be made
(a domain that exists, a field that is usable over the run, starts that can be placed, each
plug-in's own checks) runs here, in construction, and names the scenario's file and key. Every
stage (sensor, model, exchange, method, filter, body and its backend, starts) is then made by a
method of the Problem from its own section and what the Problem has built; no stage reads the
Scenario.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import MISSING
from functools import cached_property

import numpy as np

from . import fields
from .bodies.base import Body, BodyContext
from .cache import cached_eigenpairs
from .config import ConfigError, ScenarioError
from .core.basis import CosineBasis, Grid, RBFBasis, bins
from .core.comm import Network
from .core.domain import Domain
from .core.ergodic import SMC, Exchanged
from .core.laplacian import LaplacianBasis
from .core.methods import Context, Method
from .core.metrics import nrmse
from .core.model import EnvModel
from .core.safety import FilterContext
from .core.sensor import Sensor
from .domains import build_domain, team_region
from .dynamics import MujocoConfig
from .loading import build
from .registry import BACKENDS, BODIES, FILTERS, METHODS, Registry, RegistryError
from .schema import Scenario
from .starts import initial_positions, spacing

MAX_EIGEN_CELLS = 40_000  # free cells of a laplacian basis (G = 200 on an open map)
PHI_RANGE = (1e-150, 1e150)  # max phi on the grid: its squares sum over the grid, finitely


@contextmanager
def refused(source: str):
    """A plug-in's ConfigError as a ScenarioError naming `source` (the scenario's file)."""
    try:
        yield
    except ConfigError as e:
        raise ScenarioError(source, e.key, e.expected,
                            MISSING if e.got is None else e.got) from None


class Problem:
    """Everything about a scenario that does not change during a run."""

    def __init__(self, s: Scenario, source: str = "<scenario>"):
        if not s.resolved:  # read from a record: its plug-ins' code is imported only now
            s = build(s.to_dict(), source)
        self.scenario, self.source = s, source
        self.n_robots, self.u_max = s.team.n_robots, s.team.u_max
        self.radius, self.size = s.dynamics.radius, s.domain.size
        self.dt, self.h = s.rates.control_dt, s.rates.physics_dt  # control period, physics step
        self.dts = 1.0 / s.rates.sample_rate  # sample period
        self.duration, self.n_ticks, self.every = s.duration, s.n_ticks, s.ticks_per_sample
        self.grid = Grid(*s.domain.size, s.domain.grid)
        with refused(source):
            self._build(s, source)

    def _build(self, s: Scenario, source: str) -> None:
        full = build_domain(s.domain, self.grid)
        if not full.free.any():
            key = {"map": "file", "polygon": "outline"}.get(s.domain.kind, "kind")
            raise ConfigError(f"domain.{key}", f"a free space with at least one free cell of the "
                              f"{self.grid.G} x {self.grid.G} grid (it is all wall)",
                              getattr(s.domain, key, s.domain.kind))
        self.walls = s.walls
        self.domain, self.left_out = team_region(full, s.team.initial_positions)
        self._fits(s)
        self.truth = fields.build_field(s.field, s.duration, s.domain.size)
        self._usable(s)
        backend = s.dynamics.own if isinstance(s.dynamics.own, MujocoConfig) else MujocoConfig()
        self.body_context = _body_context(s, self, backend)
        self.body = self._body(s)
        self.lead = self.body.lead
        plugin(BACKENDS, s.dynamics.backend, "dynamics.backend")
        self._methods(s)
        self._chosen(s)
        self.safe_distance = self._safety(s)
        if s.filtered and not self.body.holonomic:  # its corrections would not be realised
            if s.safety.kind == "auto":
                raise ConfigError("dynamics.robot", "a body whose default_filter is none when "
                                  "the point it reads cannot move sideways (it chose "
                                  f"{s.filter_kind!r})", s.dynamics.robot)
            sec = getattr(type(self.body), "section", None) or s.dynamics.robot
            hint = f"; dynamics.{sec}.reads: projected reads one that can" \
                if hasattr(self.body.cfg, "reads") else ""
            raise ConfigError("safety.kind", f"none with this body ({s.dynamics.robot}: the "
                              "point it reads cannot move sideways, so a filter's corrections, "
                              f"velocities of that point, would not be realised{hint})",
                              s.safety.kind)
        self._starts(s, full)

    # -- checks that build -----------------------------------------------------------------

    def _body(self, s: Scenario) -> Body:
        """The robot body, built from its settings; on MuJoCo its MJCF checked too."""
        name = s.dynamics.robot
        cls = plugin(BODIES, name, "dynamics.robot")
        if not (isinstance(cls, type) and issubclass(cls, Body)):
            raise ConfigError("dynamics.robot", "a body class (a subclass of "
                              "mtg_mujoco.bodies.base.Body: docs/plugins.md)", name)
        own = getattr(cls, "Config", None) is not None
        if own and ":" in name and not getattr(cls, "section", None):
            raise ConfigError("dynamics.robot", "a body with settings of its own to name its "
                              "`section` (the key under dynamics they go under)", name)
        cfg = s.dynamics.settings(getattr(cls, "section", None) or name) if own else None
        try:
            body = cls(self.body_context, cfg)
        except ConfigError:
            raise
        except Exception as e:  # noqa: BLE001 - a user's body may fail in any way
            text = str(e).strip().splitlines()
            raise ConfigError("dynamics.robot", "a body that can be built "
                              f"({type(e).__name__}: {text[0] if text else ''})", name) from None
        if s.dynamics.backend == "mujoco":
            body.verify()
        return body

    def _fits(self, s: Scenario) -> None:
        """A Laplacian basis the free space can carry (on any domain it is asked for)."""
        if self.basis_kind != "laplacian":
            return
        cells = int(self.domain.free.sum())
        if s.ergodic.n_coeffs**2 > cells:
            raise ConfigError("ergodic.n_coeffs", f"K^2 at most the {cells} free cells the "
                              "team can reach (laplacian basis)", s.ergodic.n_coeffs)
        if cells > MAX_EIGEN_CELLS:
            raise ConfigError("domain.grid", f"at most {MAX_EIGEN_CELLS} free cells for the "
                              f"laplacian basis (this is {cells})", s.domain.grid)

    def _usable(self, s: Scenario) -> None:
        """phi on the grid the run uses, at 11 instants over [0, T] (once if static): finite,
        and its peak in PHI_RANGE (every metric divides by it, the target normalises by it)."""
        times = np.linspace(0.0, s.duration, 11) if self.truth.moving else [0.0]
        key = f"field.{fields.KEYS.get(s.field.kind, 'kind')}"
        G = self.grid.G
        for t in times:
            with np.errstate(all="ignore"):
                phi = self._masked(self.truth.on_grid(self.grid, float(t)))
            peak = float(np.max(phi)) if np.all(np.isfinite(phi)) else math.inf
            if not PHI_RANGE[0] <= peak <= PHI_RANGE[1]:
                where = "the grid" if self.domain.empty else "the free space"
                what = f"zero (or nearly) on {where}" if peak < PHI_RANGE[0] else \
                    "not finite" if math.isinf(peak) else "too large"
                raise ConfigError(key, f"a field whose peak on the {G} x {G} grid stays in "
                                  f"[{PHI_RANGE[0]:g}, {PHI_RANGE[1]:g}] over the run (it is "
                                  f"{what} at t = {t:g} s)")

    def _methods(self, s: Scenario) -> None:
        """Each method a method class, with its settings' section named; its own checks."""
        for name in s.methods:
            if name not in METHODS:
                raise ConfigError("methods", "an importable entry point: " + METHODS.why(name),
                                  name)
            cls = METHODS.get(name)
            if not isinstance(cls, type) or not callable(getattr(cls, "command", None)):
                raise ConfigError("methods", "method classes (with density, measure and "
                                  "command: core/methods.py)", name)
            if getattr(cls, "Config", None) is not None and ":" in name and \
                    not getattr(cls, "section", None):
                raise ConfigError("methods", "a method with settings of its own to name its "
                                  "`section` (the key they go under)", name)
            check = getattr(cls, "check", None)
            if check is not None:
                check(self._settings(name), self.context())

    @staticmethod
    def _chosen(s: Scenario) -> None:
        """With safety.kind auto, the body's choice names a filter (or none)."""
        if s.safety.kind != "auto":
            return
        kind = s.filter_kind
        if not (isinstance(kind, str) and kind != "auto" and (kind == "none" or kind in FILTERS)):
            raise ConfigError("dynamics.robot", "a body whose default_filter(cfg) names 'none' "
                              "or a registered filter (safety.kind auto asks it), not "
                              f"{kind!r}", s.dynamics.robot)

    def _safety(self, s: Scenario) -> float:
        """The safety filter's own checks; the closest distance it allows (the starts', and the
        statistics', otherwise): its `distance`, or 2 (radius + lead) + 0.1."""
        d = getattr(s.safety, "distance", None) if s.filtered else None
        distance = d if d is not None else 2 * (self.radius + self.lead) + 0.1
        if s.filtered:
            cls = plugin(FILTERS, s.filter_kind, "safety.kind")
            if not callable(getattr(cls, "filter", None)):
                raise ConfigError("safety.kind", "a filter class (with filter(x, u): "
                                  "core/safety.py)", s.filter_kind)
            check = getattr(cls, "check", None)
            if check is not None:
                check(self._filter_settings(s), self._filter_context(distance))
        return distance

    def _starts(self, s: Scenario, full: Domain) -> None:
        """Starts that exist: explicit ones inside A, clear of the walls and apart by the
        filter's distance (which the barriers must hold from the first tick), or seeded ones
        that can be placed."""
        pos = s.team.initial_positions
        Lx, Ly = self.size
        if pos is None:
            self._placement(s)
            return
        if len(pos) != self.n_robots:
            raise ConfigError("team.initial_positions", f"{self.n_robots} positions "
                              "(team.n_robots)", len(pos))
        x = np.array(pos, float)
        for i, (a, b) in enumerate(pos):
            if not (0 <= a <= Lx and 0 <= b <= Ly):
                raise ConfigError(f"team.initial_positions[{i}]",
                                  f"a point inside [0, {Lx}] x [0, {Ly}]", [a, b])
        if not full.empty:
            room = np.where(full.is_free(x), full.clearance(x), 0.0)
            for i in np.flatnonzero(room < self.radius):
                where = f"{room[i]:.3g} m here" if room[i] > 0 else "it is in a wall"
                raise ConfigError(f"team.initial_positions[{i}]", "a point in the free space at "
                                  f"least dynamics.radius = {self.radius:g} m from any wall "
                                  f"({where})", list(pos[i]))
        if len(pos) > 1:
            d = np.sqrt(((x[:, None] - x[None]) ** 2).sum(-1)) + np.diag(np.full(len(x), np.inf))
            i, k = np.unravel_index(np.argmin(d), d.shape)
            if not s.filtered and d[i, k] < 2 * self.radius:  # hulls that start inside each other
                raise ConfigError("team.initial_positions", "starts whose discs do not overlap, "
                                  f"at least 2 dynamics.radius = {2 * self.radius:g} m apart "
                                  f"(robots {i} and {k} are {d[i, k]:.3g} m apart)",
                                  [list(pos[i]), list(pos[k])])
            if s.filtered and d[i, k] < self.safe_distance:
                auto = "; safety.kind auto runs the filter for this body, none turns it off" \
                    if s.safety.kind == "auto" else ""
                raise ConfigError("team.initial_positions", "starts at least the safety "
                                  f"filter's distance {self.safe_distance:g} m apart (robots {i} "
                                  f"and {k} are {d[i, k]:.3g} m apart{auto})",
                                  [list(pos[i]), list(pos[k])])

    def _placement(self, s: Scenario) -> None:
        """The seeded starts can be placed: their discs fit in A away from the symmetry lines (an
        area bound first, then the placement itself), else the key at fault is named."""
        Lx, Ly = self.size
        apart = self.spacing
        key = "safety.distance" if s.filtered and apart > 2.5 * self.radius else \
            "dynamics.radius"
        c = s.team.clearance
        free = max(0.0, 1.0 - 4 * c - 4 * math.sqrt(2) * c)  # A less the strips about the lines
        free *= self.domain.area / (Lx * Ly)  # of the free space the team starts in
        if self.n_robots > 1 and self.n_robots * 0.866 * apart**2 > free * Lx * Ly:
            key = "team.clearance" if free < 0.5 else key
            raise ConfigError(key, f"starts that fit: {self.n_robots} robots {apart:.3g} m "
                              f"apart need more than the {free * Lx * Ly:.3g} m^2 of A clear "
                              f"of its symmetry lines (team.clearance {c:g})",
                              getattr(s.safety, "distance", None) if key == "safety.distance"
                              else self.radius if key == "dynamics.radius" else c)
        if self.n_robots == 1:  # nothing to keep apart: the lines' strips, or the walls
            key = "team.clearance" if self.domain.empty else "dynamics.radius"
        try:
            self.initial_positions()
        except RuntimeError:
            robots = f"{self.n_robots} robots {apart:.3g} m apart" if self.n_robots > 1 else \
                "a robot"
            raise ConfigError(key, f"starts that can be placed: {robots} in A clear of its "
                              "symmetry lines and 1.25 radii from any wall (a lower "
                              "team.clearance, fewer robots, or a smaller distance)") from None

    # -- what is built ---------------------------------------------------------------------

    @property
    def basis_kind(self) -> str:
        return self.scenario.basis_kind

    @cached_property
    def basis(self) -> CosineBasis | LaplacianBasis:
        """SMC's basis f_k: the cosine basis of A, or the free space's Laplacian eigenfunctions
        (kept in the user's cache)."""
        K = self.scenario.ergodic.n_coeffs
        if self.basis_kind == "cosine":
            return CosineBasis(self.grid, K)
        return LaplacianBasis(self.domain, K * K, cached_eigenpairs(self.domain, K * K))

    @cached_property
    def rbf(self) -> RBFBasis:
        m = self.scenario.model
        return RBFBasis(self.grid, m.n_basis, m.width)

    @property
    def free(self) -> np.ndarray | None:
        """The free space the team covers on the grid (G, G), or None for all of A."""
        return None if self.domain.empty else self.domain.free

    @cached_property
    def boxes(self) -> np.ndarray | None:
        """The walls of the free space the team covers as boxes (R, 4) [x0, x1, y0, y1] in m
        (None: the empty rectangle)."""
        return np.asarray(self.domain.boxes, float) if self.walls else None

    @property
    def spacing(self) -> float:
        """How far apart seeded starts are."""
        return spacing(self.radius, self.safe_distance if self.scenario.filtered else None)

    def free_on(self, grid: Grid) -> np.ndarray | None:
        """`free` on another grid over A (nearest cell), or None for all of A."""
        if self.domain.empty:
            return None
        G = self.grid.G
        return self.domain.free[np.ix_(bins(grid.xs, self.grid.Lx, G),
                                       bins(grid.ys, self.grid.Ly, G))]

    def unreachable(self, starts: np.ndarray) -> float:
        """The free area [m^2] of the team's space that robots' discs cannot get to from
        `starts` (N, 2): behind passages narrower than a disc (`Domain.unreached`); 0 on the
        empty rectangle."""
        if not self.walls:
            return 0.0
        return float(self.domain.unreached(self.radius, starts).sum() * self.grid.dA)

    def initial_positions(self, seed: int | None = None) -> np.ndarray:
        """The starts (N, 2) of the run with `seed` (the scenario's if None)."""
        s = self.scenario
        region = self.domain if self.walls else None
        return initial_positions(s.team, self.size, region, self.radius, self.spacing,
                                 s.seed if seed is None else seed)

    def phi(self, t: float) -> np.ndarray:
        """The true phi on the grid at time t -> (G, G); 0 outside the free space (no robot
        measures there, and no metric counts it)."""
        if not self.truth.moving:
            return self.phi0
        return self._masked(self.truth.on_grid(self.grid, t))

    def _masked(self, phi: np.ndarray) -> np.ndarray:
        return phi if self.domain.empty else np.where(self.domain.free, phi, 0.0)

    @cached_property
    def phi0(self) -> np.ndarray:
        return self._masked(self.truth.on_grid(self.grid, 0.0))

    @cached_property
    def phi_max(self) -> float:
        """Peak of phi at t = 0: the scale of every heat-map."""
        return float(self.phi0.max())

    def oracle(self, phi: np.ndarray) -> float:
        """NRMSE of the best fit of phi in the RBF span over the free space (the least-squares
        fit on its cells alone, scored on them): what no model of samples can beat."""
        if self.free is None:
            return float(nrmse(self.rbf.evaluate(self.rbf.best_fit(phi)), phi))
        a = self._free_fit @ phi[self.free]
        return float(nrmse(self.rbf.evaluate(a), phi, self.free))

    @cached_property
    def _free_fit(self) -> np.ndarray:
        """The pseudo-inverse (m, F) of the RBF features at the free cells' centres."""
        X, Y = np.meshgrid(self.grid.xs, self.grid.ys, indexing="ij")
        K = self.rbf.features(np.stack([X[self.free], Y[self.free]], axis=1))
        return np.linalg.pinv(K)

    def texels(self, n: int) -> tuple[Grid, RBFBasis]:
        """An n x n grid over A with the model's RBFs on it (heat-maps of videos)."""
        m = self.scenario.model
        grid = Grid(*self.size, n)
        return grid, RBFBasis(grid, m.n_basis, m.width)

    # -- the stages of a run ---------------------------------------------------------------

    def context(self, on: tuple[Grid, RBFBasis] | None = None,
                seed: int | None = None) -> Context:
        """What a method knows of the problem, on the problem's grid (or another with its RBFs,
        e.g. `texels`); `seed`: the run's (the scenario's if None)."""
        s = self.scenario
        grid, rbf = on or (self.grid, self.rbf)
        # the disc about the point the method reads and commands: a unicycle's lead ahead of
        # its hull (the filter keeps that disc off the walls, so its lanes and routes do too)
        return Context(grid, rbf, self.n_robots, self.u_max, self.dt, self.dts,
                       s.target.floor, s.model.tau_forget, s.pooled, self.free_on(grid),
                       self.radius + self.lead, s.seed if seed is None else seed)

    def _settings(self, name: str):
        cls = METHODS.get(name)
        if getattr(cls, "Config", None) is None:
            return None
        return getattr(self.scenario, getattr(cls, "section", None) or name)

    def method(self, name: str, on: tuple[Grid, RBFBasis] | None = None,
               seed: int | None = None) -> Method:
        """A new instance of the registered method `name` (its state is one run's), built from
        `context(on, seed)` and its own section of the scenario."""
        return METHODS.get(name)(self.context(on, seed), self._settings(name))

    def sensor(self, seed: int) -> Sensor:
        """The robots' sensor of the run with `seed` (its noise drawn from it)."""
        return Sensor(self.truth, self.scenario.field.noise_std,
                      np.random.default_rng([seed, 1]))

    def model(self, seed: int) -> EnvModel | Network:
        """The team's environment model: pooled or per robot, or each robot's own over a
        network (its messages' losses drawn from `seed`)."""
        s = self.scenario
        m, c, N = s.model, s.team.comm, self.n_robots
        common = dict(alpha=m.alpha, tau_forget=m.tau_forget, dts=self.dts,
                      integrator=m.integrator)
        if c.kind is None:
            return EnvModel(self.rbf, N, sharing=m.sharing, cells=m.cells, forget=m.forget,
                            scale=m.scale, **common)
        period = 1 if c.period is None else round(c.period / self.dts)
        return Network(self.rbf, N, kind=c.kind, radius=c.radius, period=period,
                       delay=round(c.delay / self.dts), drop=c.drop, seed=seed,
                       complete=s.pooled, zeta=c.zeta,
                       coverage=self.basis.shape if c.coverage == "exchanged" else None,
                       **common)

    def coverage(self) -> SMC:
        """The team's coverage record C_k and the SMC feedback law."""
        e = self.scenario.ergodic
        return SMC(self.basis, self.n_robots, self.u_max, e.s_k, e.boundary)

    def exchange(self, smc: SMC, model: EnvModel | Network) -> Exchanged | None:
        """Each robot's own belief of the coverage, when the team exchanges it (else None)."""
        if self.scenario.team.comm.coverage != "exchanged":
            return None
        return Exchanged(smc, lambda: model.others)

    @staticmethod
    def _filter_settings(s: Scenario):
        """The filter's own settings: the scenario's, or its defaults where auto chose it."""
        if s.safety.kind != "auto":
            return s.safety.own
        cfg = FILTERS.config(s.filter_kind)
        return None if cfg is None else cfg()

    def _filter_context(self, distance: float) -> FilterContext:
        # on a walled domain A's edges are walls: the read point's disc stays inside them
        rim = self.radius + self.lead if self.walls else 0.0
        return FilterContext(self.n_robots, self.u_max, self.dt, self.size, distance,
                             self.radius + self.lead, self.boxes, rim)

    def filter(self):
        """A new safety filter between the method's commands and the robots (its state is one
        run's), or None."""
        s = self.scenario
        if not s.filtered:
            return None
        return FILTERS.get(s.filter_kind)(self._filter_context(self.safe_distance),
                                          self._filter_settings(s))

    def team(self, record_steps: bool = False):
        """The robots on the scenario's backend: the body's MJCF team, or its ideal twin."""
        return BACKENDS.get(self.scenario.dynamics.backend)(self, record_steps=record_steps)


def plugin(reg: Registry, name: str, key: str):
    """The plug-in `name` of `reg`, or ConfigError naming `key` (unknown, or not importable:
    a record of a run with one registered by name in another process, say)."""
    try:
        return reg.get(name)
    except RegistryError:
        raise ConfigError(key, reg.expected(name), name) from None


def _body_context(s: Scenario, p: Problem, backend: MujocoConfig) -> BodyContext:
    return BodyContext(p.n_robots, p.radius, p.u_max, p.h, p.dt, s.dynamics.backend, p.size,
                       backend, p.domain if s.walls else None, s.dynamics.wall_margin)

