"""Grid maps: loading 0/1 text matrices, legal moves, distances, bundled maps.

A map is a 2-D numpy array of booleans, ``True`` = obstacle, row 0 = the first line of the
file (the paper's ``G(i, j)``, eq. (1)). Cells are ``(row, col)`` tuples, 0-based.

Moves are the eight compass steps of :data:`aco.heuristics.MOVES8` (index ``k`` has turn
label ``k + 1``), or only the four orthogonal ones. A diagonal step needs *both* side cells
free unless ``corner_cutting=True`` (then only the target cell must be free, as in the
MATLAB lineage of ACO path-planning codes). Step costs are 1 and sqrt(2).

>>> grid = parse_map("0 0 0\\n0 1 0\\n0 0 0")
>>> grid.shape, bool(grid[1, 1])
((3, 3), True)
>>> [c for c, _k, _d in neighbours(grid, (0, 0))]
[(0, 1), (1, 0)]
>>> [c for c, _k, _d in neighbours(grid, (0, 1), corner_cutting=True)]
[(0, 2), (1, 2), (1, 0), (0, 0)]
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from aco.heuristics import MOVES4_INDEX, MOVES8

Cell = tuple[int, int]
SQRT2 = math.sqrt(2.0)
STEP_COST = np.array([SQRT2 if (dr and dc) else 1.0 for dr, dc in MOVES8])
"""Cost of move ``k``: 1 orthogonal, sqrt(2) diagonal."""


class MapError(ValueError):
    """A map file or array that is not a rectangular 0/1 matrix, or a bad start/goal.

    ``file`` and ``line`` (1-based) name the place at fault when known; the ``dmfb`` CLI turns
    this into its ``InputError`` (``aco`` imports nothing from ``dmfb``).
    """

    def __init__(self, message: str, *, file: str | None = None, line: int | None = None):
        self.message = message
        self.file = file
        self.line = line
        where = ""
        if file is not None:
            where = f"{file}:{line}: " if line is not None else f"{file}: "
        super().__init__(where + message)


def parse_map(text: str, *, source: str | None = None) -> np.ndarray:
    """Parse a 0/1 matrix (values separated by spaces, commas or nothing) into a bool array."""
    rows: list[list[bool]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        tokens = line.replace(",", " ").split()
        if len(tokens) == 1 and len(tokens[0]) > 1:
            tokens = list(tokens[0])  # a compact "0100..." line
        row = []
        for tok in tokens:
            if tok not in ("0", "1"):
                raise MapError(f"value {tok!r} is not 0 or 1", file=source, line=lineno)
            row.append(tok == "1")
        if rows and len(row) != len(rows[0]):
            raise MapError(
                f"ragged map: {len(row)} values on this line, {len(rows[0])} on the first row",
                file=source,
                line=lineno,
            )
        rows.append(row)
    if not rows:
        raise MapError("empty map", file=source)
    return np.array(rows, dtype=bool)


def as_grid(grid) -> np.ndarray:
    """Check and convert an array-like of 0/1 (or bools) to a 2-D bool array."""
    arr = np.asarray(grid)
    if arr.ndim != 2 or arr.size == 0:
        raise MapError(f"a map must be a non-empty 2-D array, got shape {arr.shape}")
    if arr.dtype != bool:
        if not np.isin(arr, (0, 1)).all():
            raise MapError("map values must be 0 (free) or 1 (obstacle)")
        arr = arr.astype(bool)
    return arr


def bundled_maps() -> list[str]:
    """Names of the maps shipped in ``aco/data/maps`` (file names without ``.txt``)."""
    folder = resources.files("aco") / "data" / "maps"
    return sorted(p.name[:-4] for p in folder.iterdir() if p.name.endswith(".txt"))


def load_map(name_or_path: str | Path) -> np.ndarray:
    """Load a map from a file path, or by the name of a bundled map (see :func:`bundled_maps`)."""
    path = Path(name_or_path)
    if path.is_file():
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise MapError(f"cannot read map: {exc}", file=str(path)) from exc
        return parse_map(text, source=str(path))
    name = str(name_or_path)
    name = name[:-4] if name.endswith(".txt") else name
    if name in bundled_maps():
        ref = resources.files("aco") / "data" / "maps" / f"{name}.txt"
        return parse_map(ref.read_text(encoding="utf-8"), source=name)
    raise MapError(
        f"no such map file or bundled map: {name_or_path!s} "
        f"(bundled: {', '.join(bundled_maps())})"
    )


def move_indices(connectivity: int = 8) -> tuple[int, ...]:
    """Indices into :data:`MOVES8` allowed with 4- or 8-connectivity."""
    if connectivity == 8:
        return tuple(range(8))
    if connectivity == 4:
        return MOVES4_INDEX
    raise ValueError(f"connectivity must be 4 or 8, not {connectivity!r}")


def is_legal_move(
    grid: np.ndarray, cell: Cell, k: int, *, corner_cutting: bool = False
) -> bool:
    """Whether move ``k`` from the free ``cell`` stays on the map and off obstacles."""
    h, w = grid.shape
    r, c = cell
    dr, dc = int(MOVES8[k][0]), int(MOVES8[k][1])
    nr, nc = r + dr, c + dc
    if not (0 <= nr < h and 0 <= nc < w) or grid[nr, nc]:
        return False
    if dr and dc and not corner_cutting:
        # the robot's body sweeps both side cells of a diagonal step
        return not grid[r + dr, c] and not grid[r, c + dc]
    return True


def neighbours(
    grid: np.ndarray, cell: Cell, *, corner_cutting: bool = False, connectivity: int = 8
) -> Iterator[tuple[Cell, int, float]]:
    """Yield ``(next_cell, k, cost)`` for each legal move from ``cell``, in label order."""
    for k in move_indices(connectivity):
        if is_legal_move(grid, cell, k, corner_cutting=corner_cutting):
            yield (cell[0] + int(MOVES8[k][0]), cell[1] + int(MOVES8[k][1])), k, STEP_COST[k]


def neighbour_table(
    grid: np.ndarray, *, corner_cutting: bool = False, connectivity: int = 8
) -> np.ndarray:
    """The flat-index neighbour table ``nbr[cell, k]``, shape ``(H*W, 8)``.

    ``nbr[i, k]`` is the flat index of the cell reached by move ``k`` from cell ``i``, or the
    sentinel ``H*W`` when the move is illegal (off the map, onto or through an obstacle, not
    in the connectivity, or from an obstacle). The sentinel lets the vectorised walk gather
    from arrays padded with one extra always-forbidden column instead of branching.
    """
    grid = as_grid(grid)
    h, w = grid.shape
    n = h * w
    rows, cols = np.divmod(np.arange(n), w)
    free = ~grid.ravel()
    padded = np.ones((h + 2, w + 2), dtype=bool)
    padded[1:-1, 1:-1] = grid
    nbr = np.full((n, 8), n, dtype=np.int64)
    for k in move_indices(connectivity):
        dr, dc = int(MOVES8[k][0]), int(MOVES8[k][1])
        ok = free & ~padded[rows + 1 + dr, cols + 1 + dc]
        if dr and dc and not corner_cutting:
            ok &= ~padded[rows + 1 + dr, cols + 1] & ~padded[rows + 1, cols + 1 + dc]
        nbr[ok, k] = (rows[ok] + dr) * w + cols[ok] + dc
    return nbr


def octile(a: Cell, b: Cell) -> float:
    """The octile distance: the shortest 8-connected length on an empty map."""
    dr, dc = abs(a[0] - b[0]), abs(a[1] - b[1])
    return SQRT2 * min(dr, dc) + abs(dr - dc)


def euclid(a: Cell, b: Cell) -> float:
    """The straight-line distance between two cell centres."""
    return math.hypot(a[0] - b[0], a[1] - b[1])


def parse_cell(text: str, what: str = "cell") -> Cell:
    """Parse ``"ROW,COL"`` into a cell."""
    parts = text.replace(" ", "").split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        return int(parts[0]), int(parts[1])
    except ValueError:
        raise MapError(f"{what} must be ROW,COL (two integers), not {text!r}") from None


def check_endpoints(grid: np.ndarray, start: Cell, goal: Cell) -> None:
    """Raise :class:`MapError` when start or goal is off the map or on an obstacle."""
    h, w = grid.shape
    for what, (r, c) in (("start", start), ("goal", goal)):
        if not (0 <= r < h and 0 <= c < w):
            raise MapError(f"{what} ({r},{c}) is off the {h}x{w} map")
        if grid[r, c]:
            raise MapError(f"{what} ({r},{c}) is on an obstacle")


def default_endpoints(grid: np.ndarray) -> tuple[Cell, Cell]:
    """Start top-left, goal bottom-right (the paper's convention)."""
    h, w = grid.shape
    return (0, 0), (h - 1, w - 1)


@dataclass(frozen=True)
class Environment:
    """Everything a colony needs about one map and move rule, precomputed as arrays.

    ``nbr`` is :func:`neighbour_table`; ``cost[k]`` the step cost; ``dist_goal[i]`` the
    Euclidean distance of cell ``i`` to the goal (used by eq. (7) and the goal heuristic);
    ``field[i]`` the obstacle-aware distance of cell ``i`` to the goal (the length of a
    shortest path under the move rule, :func:`distance_field`; inf where unreachable).
    """

    grid: np.ndarray
    start: Cell
    goal: Cell
    corner_cutting: bool
    connectivity: int
    nbr: np.ndarray
    dist_goal: np.ndarray
    field: np.ndarray

    @property
    def n_cells(self) -> int:
        """Number of cells, free or not (the flat index range; ``n_cells`` is the sentinel)."""
        return int(self.grid.size)

    def flat(self, cell: Cell) -> int:
        """Flat index of a cell."""
        return cell[0] * self.grid.shape[1] + cell[1]

    def cell(self, index: int) -> Cell:
        """Cell of a flat index."""
        r, c = divmod(int(index), self.grid.shape[1])
        return r, c


def environment(
    grid,
    start: Cell | None = None,
    goal: Cell | None = None,
    *,
    corner_cutting: bool = False,
    connectivity: int = 8,
) -> Environment:
    """Build the :class:`Environment` (checks the map and the endpoints)."""
    grid = as_grid(grid)
    d_start, d_goal = default_endpoints(grid)
    start = tuple(start) if start is not None else d_start
    goal = tuple(goal) if goal is not None else d_goal
    check_endpoints(grid, start, goal)
    h, w = grid.shape
    rows, cols = np.divmod(np.arange(h * w), w)
    dist_goal = np.hypot(rows - goal[0], cols - goal[1])
    nbr = neighbour_table(grid, corner_cutting=corner_cutting, connectivity=connectivity)
    field = distance_field(nbr, goal[0] * w + goal[1])
    return Environment(grid, start, goal, corner_cutting, connectivity, nbr, dist_goal, field)


def distance_field(nbr: np.ndarray, goal: int) -> np.ndarray:
    """Shortest-path length from every cell to the flat cell ``goal`` (inf: unreachable).

    One label-correcting sweep from the goal over the neighbour table (legal moves are
    symmetric, so distances *to* the goal are distances *from* it): each round relaxes only
    the neighbours of the cells improved in the round before, so the work is a few passes over
    the free cells. Exact for the step costs 1 and sqrt(2); not an exact solver of the
    planning problem (it ignores turns), just the obstacle-aware yardstick of the heuristic.

    >>> nbr = neighbour_table(parse_map("0 0 0\\n1 1 0\\n0 0 0"))
    >>> [round(float(v), 3) for v in distance_field(nbr, 0)[[2, 5, 6]]]
    [2.0, 3.0, 6.0]
    """
    n = nbr.shape[0]
    dist = np.full(n + 1, np.inf)  # the sentinel n stays inf
    dist[goal] = 0.0
    frontier = np.array([goal], dtype=np.int64)
    while frontier.size:
        nb = nbr[frontier]
        cand = dist[frontier][:, None] + STEP_COST[None, :]
        ok = (nb < n) & (cand < dist[nb] - 1e-12)
        if not ok.any():
            break
        j, c = nb[ok], cand[ok]
        np.minimum.at(dist, j, c)
        frontier = np.unique(j)
    return dist[:n]
