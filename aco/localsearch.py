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

:func:`straighten_many` runs the passes of several paths (an iteration's best ants) as one set
of numpy calls, with the same result per path as :func:`straighten`: on paths of a few dozen
turn cells the calls' overhead, not the arithmetic, is the time.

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
_COSTX = np.append(_COSTS, [0.0, 0.0])  # index -2 (no step) costs nothing


def _splits(dr: np.ndarray, dc: np.ndarray, diagonals: bool) -> tuple[np.ndarray, ...]:
    """``(K1, N1, K2, N2)``, each of shape ``(split types, pairs)``: leg 1 of N1 moves K1,
    then N2 moves K2, from one vertex to the other (displacement ``(dr, dc)``).

    Split types: two orthogonal legs (row first, column first); with diagonals also a diagonal
    and an orthogonal leg (either order) and two diagonal legs (either order). A leg of 0
    moves is absent (its K may be -1); a split of the wrong parity gets N1 = -1.
    """
    sr, sc = np.sign(dr), np.sign(dc)
    adr, adc = np.abs(dr), np.abs(dc)
    kr = _K_OF[3 * sr + 4]  # move (sr, 0)
    kc = _K_OF[sc + 4]  # move (0, sc)
    if not diagonals:
        rows = [(kr, kc), (adr, adc), (kc, kr), (adc, adr)]
    else:
        kd = _K_OF[3 * sr + sc + 4]  # move (sr, sc)
        m = np.minimum(adr, adc)
        ko = np.where(adr > adc, kr, kc)
        rest = np.abs(adr - adc)
        both = dr + dc
        a, b = both // 2, (dr - dc) // 2  # a (1, 1) + b (1, -1) = (dr, dc)
        odd = (both & 1) == 1
        ka = _K_OF[4 * np.sign(a) + 4]  # move (sign a, sign a)
        kb = _K_OF[2 * np.sign(b) + 4]  # move (sign b, -sign b)
        aa, ab = np.abs(a), np.abs(b)
        rows = [
            (kr, kc, kd, ko, ka, kb),
            (adr, adc, m, rest, np.where(odd, -1, aa), np.where(odd, -1, ab)),
            (kc, kr, ko, kd, kb, ka),
            (adc, adr, rest, m, ab, aa),
        ]
    t = len(rows[0])
    return tuple(np.concatenate(r).reshape(t, -1) for r in rows)


_TRIU: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _pairs(nv: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.triu_indices(nv, 2)``: the vertex pairs at least two apart (cached per ``nv``)."""
    hit = _TRIU.get(nv)
    if hit is None:
        hit = np.triu_indices(nv, 2)
        if len(_TRIU) > 1024:
            _TRIU.clear()
        _TRIU[nv] = hit
    return hit


def straighten(
    path: list[int], env: Environment, ray: np.ndarray, x: float = 1.0, y: float = 1.0,
    max_passes: int = 100,
) -> list[int]:
    """The path (flat cells) after repeated best-improving one-/two-leg replacements."""
    return straighten_many([path], env, ray, x, y, max_passes)[0]


def straighten_many(
    paths: list[list[int]], env: Environment, ray: np.ndarray, x: float = 1.0, y: float = 1.0,
    max_passes: int = 100, cache: dict | None = None,
) -> list[list[int]]:
    """:func:`straighten` of each path, the passes of all paths vectorised together.

    Each path gets exactly the passes it would get alone (the result is the same, bit for
    bit); batching only shares the numpy calls, which on paths of a few dozen turn cells cost
    more than the arithmetic. ``cache`` (optional) maps ``tuple(path)`` of any path met along
    the way to its final result: a pass that produces a path seen before stops there.
    """
    w = env.grid.shape[1]
    steps = MOVES8[:, 0] * w + MOVES8[:, 1]  # the flat offset of each move
    step_of = steps.tolist()
    ray_flat = ray.reshape(-1)
    n = env.n_cells
    diagonals = env.connectivity == 8
    out = [list(p) for p in paths]
    seen: list[list[tuple]] = [[] for _ in out]  # the paths met on the way, for the cache
    active = list(range(len(out)))
    if cache is not None:
        for i in range(len(out)):
            key = tuple(out[i])
            hit = cache.get(key)
            if hit is not None:
                out[i] = list(hit)
            else:
                seen[i].append(key)
        active = [i for i in active if seen[i]]
    cut: set[int] = set()
    for _ in range(max_passes):
        active = [i for i in active if len(out[i]) >= 3]
        if not active:
            break
        k = len(active)
        lens = [len(out[i]) for i in active]
        mp = max(lens)
        cells2 = np.zeros((k, mp), dtype=np.int64)
        for j, i in enumerate(active):
            cells2[j, : lens[j]] = out[i]
        r2, c2 = np.divmod(cells2, w)
        lens_a = np.asarray(lens)
        # mvx[j, t]: the move from cell t to t + 1 of path j; -2 past its last step
        mvx = np.full((k, mp), -2, dtype=np.int64)
        # (past a path's end the padding makes any step: clipped to a move, then masked)
        dr = r2[:, 1:] - r2[:, :-1]
        dc = c2[:, 1:] - c2[:, :-1]
        np.minimum(np.maximum(dr, -1, out=dr), 1, out=dr)
        np.minimum(np.maximum(dc, -1, out=dc), 1, out=dc)
        mvx[:, :-1] = _K_OF[(dr + 1) * 3 + (dc + 1)]
        mvx[np.arange(mp)[None, :] >= (lens_a - 1)[:, None]] = -2
        pref = np.zeros((k, mp))
        # row by row the same sequential sums as one path's cumsum (accumulate is sequential)
        np.cumsum(_COSTX[mvx[:, :-1]], axis=1, out=pref[:, 1:])
        flag = np.empty((k, mp), dtype=bool)
        flag[:, 0] = True
        np.not_equal(mvx[:, 1:], mvx[:, :-1], out=flag[:, 1:])
        vflat = np.flatnonzero(flag)  # padded flat positions of the vertices, row by row
        nvs = flag.sum(axis=1).tolist()
        ia_l, ib_l, ga_l, nv_l, row_l = [], [], [], [], []
        vb = 0
        total = 0
        for j in range(k):
            ia, ib = _pairs(nvs[j])
            total += ia.size
            if ia.size:
                ia_l.append(ia)
                ib_l.append(ib)
                ga_l.append(vb)
                nv_l.append(nvs[j])
                row_l.append(j)
            vb += nvs[j]
        if total == 0:
            break
        IA = np.concatenate(ia_l)
        IB = np.concatenate(ib_l)
        sizes = [a.size for a in ia_l]
        base = np.repeat(np.array(ga_l), sizes)
        NV = np.repeat(np.array(nv_l), sizes)
        u = vflat[base + IA]
        v = vflat[base + IB]
        mvf, pf, rf, cf, cellf = mvx.ravel(), pref.ravel(), r2.ravel(), c2.ravel(), cells2.ravel()
        k_in = np.where(IA > 0, mvf[u - 1], -1)
        k_out = np.where(IB < NV - 1, mvf[v], -1)
        old = x * (pf[v] - pf[u]) + y * ((IB - IA - 1) + (IA > 0) + (IB < NV - 1))
        K1, N1, K2, N2 = _splits(rf[v] - rf[u], cf[v] - cf[u], diagonals)
        cu = cellf[u]
        has1, has2 = N1 > 0, N2 > 0
        ok = (N1 >= 0) & (has1 | has2)
        # a leg of N <= 0 moves passes the ray test whatever its K (rays are >= 0)
        k1c = np.maximum(K1, 0)
        ok &= ray_flat[k1c * n + cu] >= N1
        # where leg 1 is too long the corner may lie off the map: look up cell 0 there
        corner = np.where(ok, cu + N1 * steps[k1c], 0)
        ok &= ray_flat[np.maximum(K2, 0) * n + corner] >= N2
        first = np.where(has1, K1, K2)
        last = np.where(has2, K2, K1)
        # (bool arrays: + would be a logical or, hence the integer sum)
        turns = np.add(has1 & has2, (k_in >= 0) & (k_in != first), dtype=np.int64)
        turns += (k_out >= 0) & (k_out != last)
        length = np.maximum(N1, 0) * _COSTS[K1] + N2 * _COSTS[K2]
        gain = np.where(ok, old - (x * length + y * turns), 0.0)
        best_gain = np.zeros(IA.size)
        best_type = np.full(IA.size, -1)
        for t in range(gain.shape[0]):  # the first split type of the largest gain wins
            better = gain[t] > best_gain + 1e-9
            best_gain[better] = gain[t][better]
            best_type[better] = t
        # the improving pairs, row by row, best first (ties: in pair order, a stable sort)
        imp = np.flatnonzero(best_gain > 1e-9)
        if imp.size == 0:
            break
        row_all = np.repeat(np.asarray(row_l), sizes)
        row_of = row_all[imp]
        order = imp[np.lexsort((-best_gain[imp], row_of))]
        bt = best_type[order]
        shift = row_all[order] * mp
        cand = list(zip(
            (u[order] - shift).tolist(), (v[order] - shift).tolist(), K1[bt, order].tolist(),
            np.maximum(N1[bt, order], 0).tolist(), K2[bt, order].tolist(),
            N2[bt, order].tolist(), strict=True,
        ))
        ends = np.cumsum(np.bincount(row_of, minlength=k)).tolist()
        still = []
        for j, i in enumerate(active):
            lo, hi = (ends[j - 1] if j else 0), ends[j]
            if hi == lo:
                continue
            path = out[i]
            taken = _take(path, cand[lo: min(hi, lo + 256)], step_of)
            if not taken:
                continue
            new: list[int] = []
            at0 = 0
            for uj, vj, middle in taken:
                new += path[at0: uj + 1]
                new += middle
                at0 = vj
            new += path[at0:]
            out[i] = new
            if cache is not None:
                key = tuple(new)
                hit = cache.get(key)
                if hit is not None:
                    out[i] = list(hit)
                    continue
                seen[i].append(key)
            still.append(i)
        active = still
    else:
        cut = set(active)  # still improving after max_passes: keys would map to a cut result
    if cache is not None:
        if len(cache) > 4096:
            cache.clear()
        for i, keys in enumerate(seen):
            if i in cut:
                continue
            final = tuple(out[i])
            for key in keys:
                cache[key] = final
    return out


def _take(path: list[int], cand: list[tuple], step_of: list[int]) -> list:
    """The best replacements of one pass that can be applied together, as ``(u, v, middle
    cells)`` sorted by ``u``; ``cand``: ``(u, v, k1, n1, k2, n2)`` of the improving pairs,
    best first.

    Their stretches are strictly apart (the turn at a shared vertex depends on both) and
    their new cells meet neither the kept path nor each other: then the gains add up and the
    result is a simple path.
    """
    index = {c: t for t, c in enumerate(path)}
    taken: list[tuple[int, int, list[int]]] = []
    claimed: set[int] = set()
    occupied = bytearray(len(path))
    for uj, vj, k1, n1, k2, n2 in cand:
        if 1 in occupied[uj: vj + 1]:
            continue
        s1, s2 = step_of[k1], step_of[k2]
        c0 = path[uj]
        corner = c0 + s1 * n1
        middle = [c0 + s1 * t for t in range(1, n1 + 1)]
        middle += [corner + s2 * t for t in range(1, n2 + 1)]
        middle.pop()  # the last is path[vj]
        clash = False
        for cell in middle:
            at = index.get(cell, -1)
            if at >= 0 and not uj < at < vj:
                clash = True
                break
        if clash or claimed.intersection(middle):
            continue
        claimed.update(middle)
        occupied[uj: vj + 1] = b"\x01" * (vj + 1 - uj)
        taken.append((uj, vj, middle))
    taken.sort()
    return taken

