"""A local search on one ant's path: replace a stretch between two turn cells by a
one- or two-leg connection when that lowers S = x*L + y*T (the ACO + local search hybrid).

The ant path's *vertices* are its start, its goal and the cells where it turns. For every pair
of vertices ``(u, v)`` the stretch between them may be replaced by a straight leg (when ``v -
u`` is along one of the eight headings) or by two straight legs (every split of ``v - u`` into
two headings: diagonal then orthogonal, orthogonal then diagonal, two orthogonal, two diagonal
legs). A leg is legal when the precomputed *ray* table says the robot can go that many steps
straight from its first cell. The best improving replacement whose cells do not meet the rest
of the path is applied, and the search repeats until no replacement improves S. Each check is
O(1), a pass O(V^2) for V vertices; this is not an exact solver (it never leaves the ant's
corridor of one- and two-leg shortcuts), it straightens what the ant found.

>>> import numpy as np
>>> from aco.grid import environment
>>> env = environment(np.zeros((4, 4), dtype=bool))
>>> zigzag = [0, 1, 5, 6, 10, 11, 15]  # (0,0) E S E S E S
>>> [env.cell(c) for c in straighten(zigzag, env, rays(env))]
[(0, 0), (1, 1), (2, 2), (3, 3)]
"""

from __future__ import annotations

import numpy as np

from aco.grid import SQRT2, Environment
from aco.heuristics import MOVES8

_DIRS = {(int(dr), int(dc)): k for k, (dr, dc) in enumerate(MOVES8)}
_COST = [SQRT2 if (dr and dc) else 1.0 for dr, dc in MOVES8]


def rays(env: Environment) -> np.ndarray:
    """``ray[k, i]``: how many legal moves ``k`` in a row the robot can make from cell ``i``.

    Pointer doubling over the neighbour table: log2(side) rounds of numpy gathers.
    """
    n = env.n_cells
    out = np.zeros((8, n), dtype=np.int64)
    for k in range(8):
        ptr = np.append(env.nbr[:, k], n)  # the sentinel n points at itself
        cnt = (ptr < n).astype(np.int64)
        cnt[n] = 0
        span = 1
        while span < max(env.grid.shape):
            full = cnt == span
            cnt = cnt + np.where(full, cnt[ptr], 0)
            ptr = ptr[ptr]
            span *= 2
        out[k] = cnt[:n]
    return out


# move index of a unit step (dr, dc), by (dr + 1) * 3 + (dc + 1); -1 for (0, 0)
_K_OF = np.full(9, -1, dtype=np.int64)
for _k, (_dr, _dc) in enumerate(MOVES8.tolist()):
    _K_OF[(_dr + 1) * 3 + (_dc + 1)] = _k
_COSTS = np.array(_COST)


def _kof(dr: np.ndarray, dc: np.ndarray) -> np.ndarray:
    """Move index of the unit steps ``(dr, dc)`` (entries in -1..1; -1 for no move)."""
    return _K_OF[(dr + 1) * 3 + (dc + 1)]


def _candidates(dr: np.ndarray, dc: np.ndarray, diagonals: bool) -> list[tuple]:
    """Per split type, ``(k1, n1, k2, n2)`` arrays: leg 1 of n1 moves k1, then n2 moves k2.

    A leg of 0 moves is absent; invalid splits (wrong parity, no diagonals) get n1 = -1.
    """
    sr, sc = np.sign(dr), np.sign(dc)
    adr, adc = np.abs(dr), np.abs(dc)
    zero = np.zeros_like(dr)
    kr, kc = _kof(sr, zero), _kof(zero, sc)
    out = [(kr, adr, kc, adc), (kc, adc, kr, adr)]  # two orthogonal legs, either order
    if diagonals:
        m = np.minimum(adr, adc)
        kd = _kof(sr, sc)
        ko = np.where(adr > adc, kr, kc)
        rest = np.abs(adr - adc)
        out += [(kd, m, ko, rest), (ko, rest, kd, m)]
        a, b = (dr + dc) // 2, (dr - dc) // 2  # a (1, 1) + b (1, -1) = (dr, dc)
        even = (dr + dc) % 2 == 0
        k1 = _kof(np.sign(a), np.sign(a))
        k2 = _kof(np.sign(b), -np.sign(b))
        n1 = np.where(even, np.abs(a), -1)
        out += [(k1, n1, k2, np.abs(b)), (k2, np.where(even, np.abs(b), -1), k1, np.abs(a))]
    return out


def straighten(
    path: list[int], env: Environment, ray: np.ndarray, x: float = 1.0, y: float = 1.0,
    max_passes: int = 100,
) -> list[int]:
    """The path (flat cells) after repeated best-improving one-/two-leg replacements."""
    w = env.grid.shape[1]
    step_of = MOVES8[:, 0] * w + MOVES8[:, 1]
    ray_flat = ray.reshape(-1)
    n = env.n_cells
    diagonals = env.connectivity == 8
    path = list(path)
    pos = np.full(n, -1, dtype=np.int64)  # index of each cell on the path, -1 off it
    for _ in range(max_passes):
        p = len(path)
        if p < 3:
            return path
        cells = np.asarray(path, dtype=np.int64)
        r, c = np.divmod(cells, w)
        mv = _kof(np.diff(r), np.diff(c))
        pref = np.concatenate([[0.0], np.cumsum(_COSTS[mv])])
        inner = np.flatnonzero(mv[1:] != mv[:-1]) + 1
        verts = np.concatenate([[0], inner, [p - 1]])
        nv = verts.size
        ia, ib = np.triu_indices(nv, 2)  # vertex pairs at least two apart
        if ia.size == 0:
            return path
        u, v = verts[ia], verts[ib]
        k_in = np.where(u > 0, mv[np.maximum(u - 1, 0)], -1)
        k_out = np.where(v < p - 1, mv[np.minimum(v, p - 2)], -1)
        old = x * (pref[v] - pref[u]) + y * ((ib - ia - 1) + (ia > 0) + (ib < nv - 1))
        dr, dc = r[v] - r[u], c[v] - c[u]
        best_gain = np.zeros(ia.size)
        best_type = np.full(ia.size, -1)
        splits = _candidates(dr, dc, diagonals)
        cu = cells[u]
        jin = k_in >= 0
        jout = k_out >= 0
        for t, (k1, n1, k2, n2) in enumerate(splits):
            has1, has2 = n1 > 0, n2 > 0
            ok = (n1 >= 0) & (has1 | has2)
            k1c = np.maximum(k1, 0)
            ok &= ~has1 | (ray_flat[k1c * n + cu] >= n1)
            # where leg 1 is too long the corner may lie off the map: look up cell 0 there
            corner = np.where(ok, cu + np.where(has1, n1, 0) * step_of[k1c], 0)
            ok &= ~has2 | (ray_flat[np.maximum(k2, 0) * n + corner] >= n2)
            first = np.where(has1, k1, k2)
            last = np.where(has2, k2, k1)
            # (bool arrays: + would be a logical or, hence the integer sum)
            turns = np.add(has1 & has2, jin & (k_in != first), dtype=np.int64)
            turns += jout & (k_out != last)
            length = np.where(has1, n1, 0) * _COSTS[k1] + np.where(has2, n2, 0) * _COSTS[k2]
            gain = np.where(ok, old - (x * length + y * turns), 0.0)
            better = gain > best_gain + 1e-9
            best_gain[better] = gain[better]
            best_type[better] = t
        order = np.argsort(-best_gain, kind="stable")
        order = order[best_gain[order] > 1e-9]
        if order.size == 0:
            return path
        # take the best replacements whose stretches are strictly apart (the turn at a shared
        # vertex depends on both) and whose new cells meet neither the kept path nor each
        # other: then the gains add up and the result is a simple path
        pos[cells] = np.arange(p)
        taken: list[tuple[int, int, np.ndarray]] = []
        claimed: set[int] = set()
        occupied = bytearray(p)
        for jj in order[:256].tolist():
            uj, vj = int(u[jj]), int(v[jj])
            if 1 in occupied[uj: vj + 1]:
                continue
            k1, n1, k2, n2 = (int(arr[jj]) for arr in splits[best_type[jj]])
            n1, n2 = max(n1, 0), max(n2, 0)
            corner = path[uj] + int(step_of[k1]) * n1
            middle = np.concatenate([
                path[uj] + step_of[k1] * np.arange(1, n1 + 1),
                corner + step_of[k2] * np.arange(1, n2 + 1),
            ])[:-1]  # the last is path[vj]
            at = pos[middle]
            if not ((at < 0) | ((at > uj) & (at < vj))).all():
                continue
            mid = middle.tolist()
            if claimed.intersection(mid):
                continue
            claimed.update(mid)
            occupied[uj: vj + 1] = b"\x01" * (vj + 1 - uj)
            taken.append((uj, vj, middle))
        pos[cells] = -1
        if not taken:
            return path
        taken.sort()
        out: list[int] = []
        at0 = 0
        for uj, vj, middle in taken:
            out += path[at0: uj + 1]
            out += middle.tolist()
            at0 = vj
        out += path[at0:]
        path = out
    return path
