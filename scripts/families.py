"""Draw the field families (mtg_mujoco/core/families.py): one contact sheet per family, every
member at t = 0 on 20 x 20 m, drifting members with arrows to where their centres end at T.

    python scripts/families.py docs/families

writes train.png and test.png. The members are drawn from seeds alone (the `train` and `test`
streams are disjoint), so this script only shows them; scenarios use them as
`field: {kind: family, family: train, index: 7}`.
"""

import sys
from pathlib import Path

from mtg_mujoco.core.basis import Grid
from mtg_mujoco.core.families import FAMILY_SIZE, member
from mtg_mujoco.outputs import style


def sheet(out: Path, family: str, T: float = 300.0) -> str:
    grid = Grid(20.0, 20.0, 80)
    cols = 10
    fig, axes = style.figure(cols, FAMILY_SIZE // cols, width=1.6, height=1.6)
    for i, ax in enumerate(axes.ravel()):
        f = member(family, i, T, (20.0, 20.0))
        phi = f.on_grid(grid, 0.0)
        ax.imshow(phi.T, origin="lower", extent=(0, 20, 0, 20), cmap="viridis", vmin=0)
        for a, b in f.paths():
            ax.annotate("", b, a, arrowprops=dict(arrowstyle="->", color="w", lw=0.8))
        kind = type(f).__name__.lower()
        ax.set_title(f"{i}: {kind}{' (moves)' if f.moving else ''}", fontsize=6)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.grid(False)
    fig.suptitle(f"field family '{family}': {FAMILY_SIZE} members at t = 0 (arrows: drift "
                 "over T)")
    with style.resolution(60):
        return style.save(fig, out, family)


def main(out: str) -> None:
    Path(out).mkdir(parents=True, exist_ok=True)
    for family in ("train", "test"):
        print(Path(out) / sheet(Path(out), family))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/families")
