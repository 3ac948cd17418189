"""The fast paths of the view and reservations against plain references.

The numpy BFS against a plain breadth-first search over Python lists (the implementation it
replaced); the used-cell counts and the zone counts kept by reserve/release (compiled)
against the cells and zones recomputed from the routes; the windowed mask readers
(``allowed_at``, ``allowed_into``, ``closed_into``, ``park_column``) against slices of
``allowed_masks``, net-mates and waste partners included; and the compiled pairwise check
``routes_conflict`` against the rule read cycle pair by cycle pair.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from dmfb.model import WASTE, Net, Problem, Rect, Subproblem
from scheduler.prioritized import routes_conflict
from scheduler.view import Reservations, TimeExpandedView


def _plain_bfs(w: int, h: int, free: list, inblock: list | None, target: int) -> list[int]:
    """Breadth-first search from ``target`` one cell at a time (moves into ``inblock`` from
    outside illegal)."""
    dist = [-1] * (w * h)
    if not free[target]:
        return dist
    dist[target] = 0
    frontier = [target]
    while frontier:
        nxt = []
        for v in frontier:
            x, y = divmod(v, h)
            for nx, ny in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
                if not (0 <= nx < w and 0 <= ny < h):
                    continue
                u = nx * h + ny
                if dist[u] >= 0 or not free[u]:
                    continue
                if inblock is not None and inblock[v] and not inblock[u]:
                    continue
                dist[u] = dist[v] + 1
                nxt.append(u)
        frontier = nxt
    return dist


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6))
def test_bfs_matches_plain_search(seed):
    rng = np.random.default_rng(seed)
    w, h = int(rng.integers(1, 14)), int(rng.integers(1, 14))
    sub = Subproblem(1, (), (Net("a", ((0, 0),), (w - 1, h - 1)),))
    view = TimeExpandedView(Problem("p", w, h, (sub,), 20), sub)
    free = (rng.random(w * h) > rng.random() * 0.6).tolist()
    inblock = None
    if rng.random() < 0.5:
        m = np.zeros((w, h), dtype=bool)
        x, y = int(rng.integers(w)), int(rng.integers(h))
        m[x : x + int(rng.integers(1, 4)), y : y + int(rng.integers(1, 4))] = True
        inblock = m.reshape(-1).tolist()
    target = int(rng.integers(w * h))
    want = _plain_bfs(w, h, free, inblock, target)
    assert view.bfs(free, inblock, target) == want
    # Arrays in, and the shared table's answer the second time: the same list.
    assert view.bfs(np.array(free), None if inblock is None else np.array(inblock), target) == want


def _mixed_view() -> TimeExpandedView:
    """Plain nets, one 3-pin net and two nets bound for one waste reservoir."""
    nets = (
        Net("a", ((0, 0),), (6, 0)),
        Net("m", ((0, 6), (3, 8)), (6, 6)),
        Net("w1", ((8, 2),), (8, 8), sink_name=WASTE),
        Net("w2", ((2, 3),), (8, 8), sink_name=WASTE),
    )
    sub = Subproblem(1, (Rect(3, 3, 4, 4),), nets)
    return TimeExpandedView(Problem("mixed", 9, 9, (sub,), 30), sub)


def _plain_zone(view: TimeExpandedView, routes: dict, parked: dict, cycles: int) -> np.ndarray:
    """``zone[t, x, y]``: how many droplets have a cell at t-1, t or t+1 (parked: the last
    for ever after; not parked: nothing past the end) within one cell of ``(x, y)``."""
    zone = np.zeros((cycles, view.width, view.height), dtype=np.int64)
    for d, route in routes.items():
        for t in range(cycles):
            near = np.zeros((view.width + 2, view.height + 2), dtype=bool)
            for s in (t - 1, t, t + 1):
                if s < 0 or (not parked[d] and s >= len(route)):
                    continue
                x, y = route[min(s, len(route) - 1)]
                near[x : x + 3, y : y + 3] = True  # the 3x3 box, on a grid padded by one
            zone[t] += near[1:-1, 1:-1]
    return zone


def _walk(view: TimeExpandedView, d: int, rng: np.random.Generator, n: int) -> list:
    """A random legal-looking walk of ``n`` cells from droplet ``d``'s source (off blocks)."""
    route = [view.droplets[d].source]
    for _ in range(n - 1):
        x, y = route[-1]
        opts = [(x + dx, y + dy) for dx, dy in ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1))
                if view.in_array((x + dx, y + dy)) and not view.blocked[x + dx, y + dy]]
        route.append(opts[int(rng.integers(len(opts)))])
    return route


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10**6))
def test_used_cells_and_window_masks(seed):
    rng = np.random.default_rng(seed)
    view = _mixed_view()
    res = Reservations(view)
    routes: dict[int, list] = {}
    parked: dict[int, bool] = {}
    for _ in range(12):
        d = int(rng.integers(len(view.droplets)))
        if d in routes:
            res.release(d)
            del routes[d]
        elif rng.random() < 0.2:
            res.hold(d, view.droplets[d].source)  # waits at its source: not parked
            routes[d], parked[d] = [view.droplets[d].source], False
        else:
            # Up to 40 cells: longer than the horizon too (the zone array grows).
            r = _walk(view, d, rng, int(rng.integers(1, 40)))
            parked[d] = bool(rng.random() < 0.8)
            res.reserve(d, r, park=parked[d])
            routes[d] = r
        assert res.used_cells() == {c for r in routes.values() if len(r) > 1 for c in r}
        # The compiled zone update against the zones' definition, droplet by droplet.
        assert np.array_equal(res.zone, _plain_zone(view, routes, parked, res.cycles))
        for q in range(len(view.droplets)):
            if q in routes:
                continue
            masks = res.allowed_masks(q)
            n = res.cycles
            idx = np.minimum(np.arange(0, n + 3), n - 1)
            assert np.array_equal(res.allowed_at(q, idx), masks[idx])
            a, b = sorted(int(v) for v in rng.integers(0, n + 1, 2))
            out = np.zeros((b - a, view.width, view.height), dtype=bool)
            res.allowed_into(q, a, b, out)
            assert np.array_equal(out, masks[a:b])
            x, y = int(rng.integers(view.width)), int(rng.integers(view.height))
            want = np.logical_and.accumulate(masks[::-1, x, y])[::-1]  # free from t on
            assert np.array_equal(res.park_column(q, (x, y)), want)
            t = int(rng.integers(0, n + 3))
            closed = np.zeros((view.width, view.height), dtype=bool)
            res.closed_into(q, t, closed)
            assert np.array_equal(closed, ~res.allowed_mask(q, t))
            # A row range into a strided view of a padded buffer, as the sweeps write it.
            xa, xb = sorted(int(v) for v in rng.integers(0, view.width + 1, 2))
            pad = np.ones((view.width + 2, view.height + 2), dtype=bool)
            res.closed_into(q, t, pad[1 + xa : 1 + xb, 1:-1], slice(xa, xb))
            assert np.array_equal(pad[1 + xa : 1 + xb, 1:-1], ~res.allowed_mask(q, t)[xa:xb])
            assert pad[0].all() and pad[-1].all() and pad[:, 0].all() and pad[:, -1].all()



def _plain_conflict(view: TimeExpandedView, i: int, ri: list, j: int, rj: list) -> bool:
    """Some cycles t, s with |t - s| <= 1 put the droplets (parked after their routes) within
    one cell of each other where :meth:`TimeExpandedView.exempt` does not let them be."""
    n = max(len(ri), len(rj)) + 1
    for t in range(n):
        for s in range(max(t - 1, 0), min(t + 2, n)):
            a, b = ri[min(t, len(ri) - 1)], rj[min(s, len(rj) - 1)]
            if max(abs(a[0] - b[0]), abs(a[1] - b[1])) <= 1 and not view.exempt(i, j, a, b):
                return True
    return False


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10**6))
def test_routes_conflict_is_the_plain_rule(seed):
    rng = np.random.default_rng(seed)
    view = _mixed_view()
    found = set()
    for _ in range(30):
        i, j = (int(v) for v in rng.choice(len(view.droplets), 2, replace=False))
        ri = _walk(view, i, rng, int(rng.integers(1, 25)))
        rj = _walk(view, j, rng, int(rng.integers(1, 25)))
        if rng.random() < 0.3:  # both end round their sinks: the waste pair's exemption
            ri, rj = ri + [view.droplets[i].sink], rj + [view.droplets[j].sink]
        want = _plain_conflict(view, i, ri, j, rj)
        assert routes_conflict(view, i, ri, j, rj) == want
        found.add((view.exempt_kind(i, j), want))
    assert any(w for _, w in found) and not all(w for _, w in found)


def test_passable_cells_are_kept_per_view_and_sink():
    """The sweeps' passable cells (off blockages, never over the droplet's own sink) and their
    complement padded by a closed border: computed afresh they are the same, kept they are
    read-only, and another view of the same chip gets its own."""
    from scheduler.wavefront import _through

    view = _mixed_view()
    for drop in view.droplets:
        through, off = _through(view, drop.sink)
        want = ~view.blocked
        want[drop.sink] = False
        assert np.array_equal(through, want)
        pad = np.ones((view.width + 2, view.height + 2), dtype=bool)
        pad[1:-1, 1:-1] = ~want
        assert np.array_equal(off, pad.reshape(-1))
        assert _through(view, drop.sink)[0] is through  # kept
        assert not through.flags.writeable and not off.flags.writeable
    other = _mixed_view()
    assert _through(other, view.droplets[0].sink)[0] is not _through(view, view.droplets[0].sink)[0]
