"""What the package keeps in the user's cache folder ($XDG_CACHE_HOME/mtg_mujoco, or
~/.cache/mtg_mujoco): the Laplacian basis's eigenpairs of a free space, by the hash of its mask
and grid. The numerics (core/laplacian.py) read no files; an unwritable cache is only slower."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

from .core.domain import Domain
from .core.laplacian import eigenpairs
from .numerics import one_thread

VERSION = 1  # of the cached eigenfunctions' layout and solver; bump when either changes


def cache_folder() -> Path:
    root = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(root) / "mtg_mujoco"


def cached_eigenpairs(domain: Domain, n: int) -> tuple[np.ndarray, np.ndarray]:
    """`core.laplacian.eigenpairs`, kept in the cache folder by the hash of the domain's mask
    and grid."""
    g = domain.grid
    key = hashlib.sha256(np.packbits(domain.free).tobytes() +
                         repr((g.Lx, g.Ly, g.G, n, VERSION)).encode()).hexdigest()[:24]
    path = cache_folder() / f"laplacian-{key}.npz"
    try:
        with np.load(path) as z:
            lam, f = z["lam"], z["f"]
        if f.shape[1:] == (g.G, g.G):
            return lam, f
    except (OSError, ValueError, KeyError):
        pass
    with one_thread():  # threads only contend on two cores (4x slower, loaded)
        lam, f = eigenpairs(domain, n)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.stem}.{os.getpid()}.part.npz")
        np.savez(tmp, lam=lam, f=f)
        os.replace(tmp, path)
    except OSError:
        pass
    return lam, f
