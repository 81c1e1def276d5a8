"""The field kinds, built from the scenario's `field` section as `kind(cfg, duration, size)`:
Gaussian bumps (`bumps`), seeded random bumps (`random`), an array or image file (`grid`), a
Python function (`python`). They read and check their input here, at the edge, and raise
`FieldError` naming the key; the pure arithmetic is in core/field.py, on plain parameters.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from .config import SEED, UNIT_OPEN_CLOSED, between, option
from .core.basis import Grid
from .core.families import FAMILY_SIZE, member
from .core.field import Bumps, FieldError, Gridded, on_grid_pointwise, random_bumps
from .registry import ENTRY, FIELDS, load
from .schema import Field

# Each kind's own keys of the `field` section (beside `kind` and `noise_std`, which all share).


@dataclass(frozen=True)
class Bump:
    center: tuple[float, float] = option((10.0, 10.0), None, "centre at t = 0 in m")
    sigma: float = option(2.0, between(1e-3, 1e3, "a number of metres"),
                          "standard deviation in m")
    amplitude: float = option(1.0, between(1e-9, 1e9, "a number"), "peak value A_j")
    end: tuple[float, float] | None = option(None, None, "centre at t = T (moving), or null "
                                             "(static)")


@dataclass(frozen=True)
class Motion:
    profile: Literal["scurve", "speed"] = option("scurve", None, "reading of the s-curve")
    gamma: float = option(0.2, UNIT_OPEN_CLOSED, "s-curve exponent")


@dataclass(frozen=True)
class BumpsConfig(Motion):
    bumps: tuple[Bump, ...] = option((Bump((15.0, 6.0), 2.0), Bump((8.0, 14.0), 2.2)), None,
                                     "the Gaussian bumps of phi")


@dataclass(frozen=True)
class RandomConfig(Motion):
    seed: int = option(0, SEED, "seed of the field (apart from the run's seed)")
    count: int = option(6, between(1, 100), "number of Gaussian bumps")
    sigmas: tuple[float, float] = option((1.5, 3.5), (lambda v: 1e-3 <= v[0] <= v[1] <= 1e3,
                                         "[low, high] with 1e-3 <= low <= high <= 1e3 m"),
                                         "range of the bumps' sigma [m]")
    drift: float = option(0.0, between(0, 1e4, "a number of metres"), "distance each centre "
                          "moves over T [m] (0: static)")
    scale: float = option(1.0, between(1e-9, 1e9, "a number"), "amplitude scale")


@dataclass(frozen=True)
class FamilyConfig:
    family: Literal["train", "test"] = option("train", None, "which family: train (to choose "
                                              "a method's settings on) | test (to judge it on)")
    index: int = option(0, between(0, FAMILY_SIZE - 1), "which member of the family")


@dataclass(frozen=True)
class GridConfig:
    file: str | None = option(None, None, "a .npy, .csv, .png or .jpg file (relative to the "
                              "scenario file)")
    scale: float = option(1.0, between(1e-9, 1e9, "a number"), "peak value")
    frame_times: tuple[float, ...] | None = option(None, None, "the time [s] of each frame of "
                                                   "a (F, nx, ny) .npy")


@dataclass(frozen=True)
class PythonConfig:
    callable: str | None = option(None, None, '"package.module:function", phi(x (P, 2), t) '
                                  "-> (P,) >= 0")
    moving: bool = option(True, None, "does phi change with t? (false: static, evaluated "
                          "once; a function that changes is then refused)")

def bumps(cfg: Field, duration: float, size: tuple[float, float] = (20.0, 20.0)) -> Bumps:
    """`field.kind: bumps`: the listed bumps, each from `center` to `end` (or still); at least
    one, with finite centres, reaching A at t = 0 (phi is zero on A otherwise)."""
    b = cfg.bumps
    if not b:
        raise FieldError("bumps", "at least one bump", [])
    _reach(b, size)
    return Bumps([x.center for x in b], [x.center if x.end is None else x.end for x in b],
                 [x.sigma for x in b], [x.amplitude for x in b], duration, cfg.profile,
                 cfg.gamma)


def random_field(cfg: Field, duration: float, size: tuple[float, float] = (20.0, 20.0)) -> Bumps:
    """`field.kind: random`: core.field.random_bumps from the section's keys."""
    return random_bumps(cfg.seed, cfg.count, cfg.sigmas, cfg.scale, cfg.drift, duration, size,
                        cfg.profile, cfg.gamma)


def family_field(cfg: Field, duration: float, size: tuple[float, float] = (20.0, 20.0)):
    """`field.kind: family`: member `index` of the `train` or `test` family
    (core/families.py says how each is drawn)."""
    return member(cfg.family, cfg.index, duration, size)


def _reach(b: tuple[Bump, ...], size: tuple[float, float]) -> None:
    """Finite centres, and a bump within about 6 sigma of A."""
    Lx, Ly = size
    peaks = []
    for i, x in enumerate(b):
        for name, c in (("center", x.center), ("end", x.end)):
            if c is not None and not all(math.isfinite(v) for v in c):
                raise FieldError(f"bumps[{i}].{name}", "finite coordinates", list(c))
        dx = max(0.0, -x.center[0], x.center[0] - Lx)  # distance from A
        dy = max(0.0, -x.center[1], x.center[1] - Ly)
        peaks.append(-(dx * dx + dy * dy) / (2 * x.sigma**2))  # log of its largest share on A
    if max(peaks) < math.log(1e-9):
        raise FieldError("bumps", "a bump that reaches A at t = 0 (within about 6 sigma of it): "
                         "phi is zero on A otherwise")


bumps.Config, random_field.Config = BumpsConfig, RandomConfig
family_field.Config = FamilyConfig


MAX_VALUES = 20_000_000  # elements of a grid field, all frames (160 MB as float64)
IMAGES = (".png", ".jpg", ".jpeg")


def read_array(path: Path) -> np.ndarray:
    """A .npy, .csv or grayscale image as a float array; an image as [ix, iy] (its top row is the
    far edge y = Ly, light is high; colour is read as its luminance)."""
    suffix = path.suffix.lower()
    try:
        if suffix == ".npy":
            raw = np.load(path, allow_pickle=False)
            if raw.dtype.kind not in "biuf":  # complex, structured, text: not a field's values
                raise FieldError("file", "an array of real numbers", f"dtype {raw.dtype}")
            return np.asarray(raw, dtype=float)
        if suffix == ".csv":
            import warnings

            with warnings.catch_warnings():  # an empty file warns before it fails
                warnings.simplefilter("ignore")
                values = np.loadtxt(path, delimiter=",", ndmin=2, dtype=float)
            if values.size == 0:
                raise FieldError("file", "a .csv file with values", str(path))
            return values
        if suffix in IMAGES:
            import imageio.v3 as iio

            img = np.asarray(iio.imread(path, plugin="pillow"), dtype=float)
            if img.ndim == 3:  # RGB(A): luminance, alpha dropped
                img = img[..., :3] @ np.array([0.299, 0.587, 0.114]) if img.shape[2] >= 3 \
                    else img[..., 0]
            return np.flipud(img).T.copy()  # rows top to bottom -> [ix, iy], iy up
    except FieldError:
        raise
    except (OSError, ValueError) as e:
        raise FieldError("file", f"a readable {suffix} file ({_first(e)})", str(path)) from None
    raise FieldError("file", "a .npy, .csv, .png or .jpg file", str(path))


def _first(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return text[0] if text else type(e).__name__


class GridFile(Gridded):
    """`field.kind: grid`: a 2-D array (or a .npy of frames (F, nx, ny) with `field.frame_times`)
    from `field.file`, stretched over A (core.field.Gridded says how)."""

    Config = GridConfig

    def __init__(self, cfg: Field, duration: float, size: tuple[float, float]):
        if cfg.file is None:
            raise FieldError("file", "a path to a .npy, .csv, .png or .jpg file (kind grid)")
        path = Path(cfg.file)
        if not path.is_file():
            raise FieldError("file", "an existing file", str(path))
        values = read_array(path)
        rank3 = values.ndim == 3 and path.suffix.lower() == ".npy"
        if values.ndim != 2 and not rank3:
            raise FieldError("file", "a 2-D array (or a .npy of frames (F, nx, ny))",
                             f"shape {values.shape}")
        frames = values if rank3 else values[None]
        if frames.size == 0 or frames.size > MAX_VALUES:
            raise FieldError("file", f"between 1 and {MAX_VALUES} values", frames.size)
        if not np.all(np.isfinite(frames)):
            raise FieldError("file", "finite values (no NaN or inf)")
        if frames.min() < 0:
            raise FieldError("file", "values >= 0", float(frames.min()))
        if frames.max() < 1e-300:  # it is scaled to field.scale: 1 / max must be finite
            raise FieldError("file", "an array whose peak is at least 1e-300 (not all zero)",
                             float(frames.max()))
        super().__init__(frames, _times(cfg, len(frames)), size, cfg.scale)


def _times(cfg: Field, F: int) -> np.ndarray | None:
    times = cfg.frame_times
    if F == 1:
        if times is not None and len(times) != 1:
            raise FieldError("frame_times", "null (or one time) for a single-frame field",
                             list(times))
        return None
    if times is None or len(times) != F:
        raise FieldError("frame_times", f"{F} times in s, one per frame of the file",
                         None if times is None else list(times))
    t = np.array(times, float)
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
        raise FieldError("frame_times", "finite, strictly increasing times", list(times))
    return t


class PythonField:
    """`field.kind: python`: phi(x, t) = f(x, t) for `field.callable` "package.module:function",
    called with x of shape (P, 2) in metres and t in seconds, returning (P,) values >= 0.

    It moves unless `field.moving` says it does not (and then it must not differ on a 16 x 16
    probe grid at five times in [0, T]).
    """

    Config = PythonConfig

    def __init__(self, cfg: Field, duration: float, size: tuple[float, float]):
        self.name = cfg.callable
        if not ENTRY.fullmatch(self.name or ""):
            raise FieldError("callable", '"package.module:function" (kind python)', self.name)
        try:
            self.f = load(self.name)
        except Exception as e:  # noqa: BLE001 - any failure to import the user's module
            raise FieldError("callable", f"an importable function ({type(e).__name__}: "
                             f"{_first(e)})", self.name) from None
        if not callable(self.f):
            raise FieldError("callable", "a callable", self.name)
        probe = Grid(size[0], size[1], 16)
        first = self.on_grid(probe, 0.0)
        if first.max() <= 0:
            raise FieldError("callable", "a function that is not zero everywhere on A at t = 0")
        # Moving unless declared static: no probe can tell a function that changes only between
        # the instants it looks at; one declared static that changes at a probe is refused.
        self.moving = cfg.moving
        if not self.moving and any(not np.array_equal(first, self.on_grid(probe, t))
                                   for t in np.linspace(0.0, duration, 5)[1:]):
            raise FieldError("moving", "true: the function changes with t", False)

    def __call__(self, x: np.ndarray, t: float) -> np.ndarray:
        try:
            raw = np.asarray(self.f(x.copy(), float(t)))
        except (Exception, SystemExit) as e:  # noqa: BLE001 - the user's code: say where
            raise FieldError("callable", f"a function that runs ({type(e).__name__}: "
                             f"{_first(e)})", self.name) from None
        if raw.dtype.kind not in "biuf":  # complex, text, objects: not values of phi
            raise FieldError("callable", "real values", f"dtype {raw.dtype}")
        v = raw.astype(float, copy=False)
        if v.shape != (len(x),):
            raise FieldError("callable", f"values of shape ({len(x)},)", f"shape {v.shape}")
        if not np.all(np.isfinite(v)) or v.min(initial=0.0) < 0:
            raise FieldError("callable", "finite values >= 0")
        return v

    def on_grid(self, grid: Grid, t: float, xs: np.ndarray | None = None,
                ys: np.ndarray | None = None) -> np.ndarray:
        return on_grid_pointwise(self, grid, t, xs, ys)

    def paths(self) -> list[tuple[np.ndarray, np.ndarray]]:
        return []


# The key a field kind's values come from, named when phi is not usable over the run.
KEYS = {"bumps": "bumps", "grid": "file", "random": "sigmas", "python": "callable",
        "family": "index"}


def build_field(f: Field, duration: float, size: tuple[float, float]):
    """The true field phi(x, t) of the `field` section, built once per process for the same
    settings and the same file (validation and a run's Problem share it: a file is read, a
    function probed, once)."""
    return _field(f, duration, size, stamp(getattr(f, "file", None)))


@functools.lru_cache(maxsize=8)
def _field(f: Field, duration: float, size: tuple[float, float], stamp):
    return FIELDS.get(f.kind)(f, duration, size)


def stamp(path: str | None) -> tuple[int, int] | None:
    """A file's (mtime, size), so that a cache of what was built from it sees it change (None:
    no file, or none there: the kind says what is wrong with it)."""
    try:
        st = Path(path).stat() if path else None
    except OSError:
        return None
    return None if st is None else (st.st_mtime_ns, st.st_size)
