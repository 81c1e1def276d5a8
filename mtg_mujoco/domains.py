"""Domain kinds: the free space of A = [0, Lx] x [0, Ly] on the grid, from a scenario's `domain`.

`rectangle` (all of A, the default); `polygon` (`outline` and `holes`, lists of [x, y] in metres,
with shapely's geometry); `map` (`file`: an occupancy image read as seen, its top row the far
edge y = Ly and dark = occupied, or a .npy bool array [ix, iy] with True = occupied, stretched
over A). Each builds a core.domain.Domain; nothing else reads these keys.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config import ConfigError, option
from .core.basis import Grid, bins
from .core.domain import Domain
from .fields import stamp
from .registry import DOMAINS
from .schema import Domain as Section

POINTS = 10_000  # vertices of an outline or of all holes together
PIXELS = 4096**2


class DomainError(ConfigError):
    """A domain that cannot be built: `key` of the domain section, what was expected, what was
    got (None: nothing to show)."""

    def __init__(self, key: str, expected: str, got: object = None):
        super().__init__(f"domain.{key}", expected, got)


def rectangle(cfg, grid: Grid) -> Domain:
    """`domain.kind: rectangle`: all of A is free."""
    return Domain(grid, np.ones((grid.G, grid.G), bool))


@dataclass(frozen=True)
class PolygonConfig:
    outline: tuple[tuple[float, float], ...] | None = option(
        None, None, "the free space's outer boundary, [[x, y], ...] in m inside A")
    holes: tuple[tuple[tuple[float, float], ...], ...] = option(
        (), None, "obstacles inside the outline, each [[x, y], ...] in m")


def _ring(points, key: str, size) -> np.ndarray:
    try:
        p = np.array(points, dtype=float)
    except (TypeError, ValueError):
        raise DomainError(key, "a list of [x, y] points in m", points) from None
    if p.ndim != 2 or p.shape[1] != 2 or not 3 <= len(p) <= POINTS:
        raise DomainError(key, f"a list of 3 to {POINTS} [x, y] points in m",
                          f"shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise DomainError(key, "finite coordinates")
    Lx, Ly = size
    if p.min() < 0 or np.any(p.max(axis=0) > [Lx, Ly]):
        raise DomainError(key, f"points inside A = [0, {Lx:g}] x [0, {Ly:g}] (domain.size)",
                          p[np.argmax(np.any((p < 0) | (p > [Lx, Ly]), axis=1))].tolist())
    if np.linalg.matrix_rank(p - p[0], tol=1e-9 * max(Lx, Ly)) < 2:
        raise DomainError(key, "points that enclose an area (they lie on a line)")
    return p


def polygon(cfg, grid: Grid) -> Domain:
    """`domain.kind: polygon`: the cells whose centres lie inside the outline and outside every
    hole."""
    import shapely
    from shapely.validation import explain_validity

    if cfg.outline is None:
        raise DomainError("outline", "a list of [x, y] points in m (kind polygon)")
    size = (grid.Lx, grid.Ly)
    outer = shapely.Polygon(_ring(cfg.outline, "outline", size))
    if not outer.is_valid:
        raise DomainError("outline", f"a simple polygon ({explain_validity(outer)})")
    holes = []
    for k, h in enumerate(cfg.holes):
        ring = shapely.Polygon(_ring(h, f"holes[{k}]", size))
        if not ring.is_valid:
            raise DomainError(f"holes[{k}]", f"a simple polygon ({explain_validity(ring)})")
        if not outer.covers(ring):  # it may touch the outline
            raise DomainError(f"holes[{k}]", "a hole inside the outline")
        holes.append(ring)
    shape = outer.difference(shapely.union_all(holes)) if holes else outer
    X, Y = np.meshgrid(grid.xs, grid.ys, indexing="ij")
    free = shapely.contains_xy(shape, X, Y)
    if free.all() and shape.area < 0.999 * grid.Lx * grid.Ly:  # a wall the grid cannot see
        raise DomainError("grid", f"a grid fine enough to resolve the outline and holes (every "
                          f"cell centre of the {grid.G} x {grid.G} grid is inside them, so "
                          f"there would be no wall)", grid.G)
    return Domain(grid, free)


@dataclass(frozen=True)
class MapConfig:
    file: str | None = option(None, None, "an occupancy image (.png, .jpg: dark = occupied, "
                              "top row = far edge y = Ly) or a .npy bool array [ix, iy] "
                              "(True = occupied), relative to the scenario file")


def occupancy(cfg, grid: Grid) -> Domain:
    """`domain.kind: map`: the map's cell under each grid cell's centre."""
    from .core.field import FieldError
    from .fields import IMAGES, read_array

    if cfg.file is None:
        raise DomainError("file", "a path to an image or a .npy bool array (kind map)")
    path = Path(cfg.file)
    if not path.is_file():
        raise DomainError("file", "an existing file", str(path))
    suffix = path.suffix.lower()
    if suffix not in (".npy", *IMAGES):
        raise DomainError("file", "a .npy, .png or .jpg file", str(path))
    try:
        values = read_array(path)
    except FieldError as e:
        raise DomainError("file", e.expected, e.got) from None
    if values.ndim != 2 or values.size == 0 or values.size > PIXELS:
        raise DomainError("file", f"a 2-D map of at most {PIXELS} cells", f"shape {values.shape}")
    if suffix == ".npy":
        if not np.all(np.isin(values, (0.0, 1.0))):
            raise DomainError("file", "a bool array (True = occupied)", str(path))
        occupied = values > 0.5
    else:
        occupied = values < 0.5 * 255  # luminance of an 8-bit image: dark is occupied
    nx, ny = occupied.shape
    free = ~occupied[np.ix_(bins(grid.xs, grid.Lx, nx), bins(grid.ys, grid.Ly, ny))]
    if free.all() and occupied.any():  # every wall falls between the cells' centres
        raise DomainError("grid", f"a grid fine enough to resolve the map's walls (no cell "
                          f"centre of the {grid.G} x {grid.G} grid is on one)", grid.G)
    return Domain(grid, free)


polygon.Config, occupancy.Config = PolygonConfig, MapConfig


def build_domain(d: Section, grid: Grid) -> Domain:
    """The free space of the `domain` section on the problem's `grid` (a core.domain.Domain),
    built once per process for the same settings and file."""
    return _domain(d, grid, stamp(getattr(d, "file", None)))


@functools.lru_cache(maxsize=8)
def _domain(d: Section, grid: Grid, stamp) -> Domain:
    return DOMAINS.get(d.kind)(d, grid)


def team_region(dom: Domain, starts: tuple | None) -> tuple[Domain, float]:
    """The part of the free space the team can reach, and the free area it cannot [m^2]: the
    pieces that hold an explicit start (`starts`), or the largest piece for seeded starts."""
    labels = dom.pieces
    if dom.empty or labels.max() <= 1:
        return dom, 0.0
    if starts is not None:
        c = dom.cells(np.array(starts, float))
        keep = np.unique(labels[c[:, 0], c[:, 1]])
    else:
        keep = [np.bincount(labels.ravel())[1:].argmax() + 1]
    region = Domain(dom.grid, np.isin(labels, keep) & dom.free)
    return region, dom.area - region.area
