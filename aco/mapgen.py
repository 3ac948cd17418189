"""A deterministic, seeded generator of paper-like block maps (the paper's maps are unpublished).

The 30x30 and 50x50 maps bundled in ``aco/data/maps`` were made by ``python -m aco.mapgen``,
which calls :func:`paper_like_map` for each size: rectangular obstacle blocks dropped at
random, one free cell apart, until the obstacle density is reached, the corners around start
(top-left) and goal (bottom-right) kept clear, then accepted only when the goal is reachable
under the strict move rule (no corner cutting) and the shortest path is 15-40 % longer than on
an empty map (the paper's optima, 49.6 on 30x30 and 89.6 on 50x50, are 21 % and 29 % over
the diagonal).

>>> grid, seed = paper_like_map(12, density=0.25, seed=1)
>>> grid.shape, bool(grid[0, 0]), bool(grid[11, 11])
((12, 12), False, False)
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from aco.exact import Unreachable, shortest_path
from aco.grid import octile

# size -> (density, largest block side, base seed): the settings of the bundled maps
BUNDLED = {30: (0.30, 5, 30), 50: (0.30, 6, 50)}


def block_map(size: int, density: float, max_block: int, rng: np.random.Generator) -> np.ndarray:
    """Random separate rectangular blocks up to ``density`` obstacle cells; corners kept clear."""
    grid = np.zeros((size, size), dtype=bool)
    keep = np.zeros_like(grid)
    keep[:3, :3] = True  # room to leave the start and to enter the goal
    keep[-3:, -3:] = True
    for _attempt in range(200 * size * size):
        if grid.mean() >= density:
            break
        h, w = rng.integers(1, max_block + 1, size=2)
        r = int(rng.integers(0, size - h + 1))
        c = int(rng.integers(0, size - w + 1))
        # blocks keep one free cell between them, so corridors run between the blocks
        if keep[r : r + h, c : c + w].any() or grid[
            max(r - 1, 0) : r + h + 1, max(c - 1, 0) : c + w + 1
        ].any():
            continue
        grid[r : r + h, c : c + w] = True
    return grid


def scattered_map(size: int, density: float, rng: np.random.Generator) -> np.ndarray:
    """Single obstacle cells, each cell blocked with probability ``density``; corners clear."""
    grid = rng.random((size, size)) < density
    grid[:3, :3] = False
    grid[-3:, -3:] = False
    return grid


def paper_like_map(
    size: int,
    *,
    density: float = 0.28,
    max_block: int = 5,
    seed: int = 0,
    detour: tuple[float, float] = (1.15, 1.40),
) -> tuple[np.ndarray, int]:
    """The first map from seeds ``seed, seed+1, ...`` that is reachable with a paper-like detour.

    Returns the map and the seed that made it.
    """
    for s in range(seed, seed + 10_000):
        grid = block_map(size, density, max_block, np.random.default_rng(s))
        start, goal = (0, 0), (size - 1, size - 1)
        try:
            length = shortest_path(grid, start, goal).length
        except Unreachable:
            continue
        ratio = length / octile(start, goal)
        if detour[0] <= ratio <= detour[1]:
            return grid, s
    raise RuntimeError("no acceptable map found")  # pragma: no cover


def write_map(grid: np.ndarray, path: Path) -> None:
    """Write a map as the 0/1 text format (spaces between values, one row per line)."""
    text = "\n".join(" ".join("1" if v else "0" for v in row) for row in grid) + "\n"
    path.write_text(text, encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """Regenerate the bundled paper-like maps (``python -m aco.mapgen [--out DIR]``)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "data" / "maps")
    args = parser.parse_args(argv)
    for size, (density, max_block, base) in BUNDLED.items():
        grid, used = paper_like_map(size, density=density, max_block=max_block, seed=base)
        out = args.out / f"paperlike_{size}x{size}.txt"
        write_map(grid, out)
        sp = shortest_path(grid, (0, 0), (size - 1, size - 1))
        print(
            f"{out.name}: seed {used}, {int(grid.sum())} obstacles ({grid.mean():.0%}), "
            f"shortest {sp.length:.2f}"
        )
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
