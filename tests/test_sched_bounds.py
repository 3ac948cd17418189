"""The lower bound and the per-droplet distances against a BFS written from the benchmark rules
(orthogonal moves, blockages closed except the module a droplet starts in, until it leaves)."""

from __future__ import annotations

from collections import deque

from hypothesis import given, settings
from hypothesis import strategies as st
from rules_moves import rule_moves

from dmfb.model import Net, Problem, Rect, Subproblem
from scheduler.bounds import UNREACHABLE, droplet_distances, lower_bound
from scheduler.view import TimeExpandedView


def rule_bfs(problem: Problem, sub: Subproblem, source) -> dict:
    """Fewest moves from ``source`` to every cell; states carry 'still inside the home module'."""
    home = next((b for b in sub.blocks if b.contains(source)), None)
    start = (source, home is not None)
    dist = {start: 0}
    queue = deque([start])
    best = {source: 0}
    while queue:
        state0 = queue.popleft()
        (c, inside), k = state0, dist[state0]
        for n, still in rule_moves(problem, sub, home, c, inside):
            state = (n, still)
            if state not in dist:
                dist[state] = k + 1
                best.setdefault(n, k + 1)
                queue.append(state)
    return best


cells = st.tuples(st.integers(0, 5), st.integers(0, 4))


@settings(max_examples=40, deadline=None)
@given(
    src=cells,
    dst=cells,
    rects=st.lists(st.tuples(cells, st.integers(0, 2), st.integers(0, 2)), max_size=3),
)
def test_distances_and_bound_match_rule_bfs(src, dst, rects):
    """fwd from the source, bwd to the sink and the bound equal the rule BFS (a droplet may
    start inside a module and leave it)."""
    blocks = tuple(Rect(x, y, min(x + w, 5), min(y + h, 4)) for (x, y), w, h in rects)
    sub = Subproblem(1, blocks, (Net("a", (src,), dst),))
    p = Problem("b", 6, 5, (sub,), 40)
    want = rule_bfs(p, sub, src)
    view = TimeExpandedView(p, sub)
    fwd, bwd = droplet_distances(view, 0)
    for x in range(6):
        for y in range(5):
            assert int(fwd[x, y]) == want.get((x, y), UNREACHABLE), (x, y)
            # bwd[c]: from c to the sink, as a droplet of that net starting at c would go
            # (only meaningful for cells outside blockages and for the source itself).
            if not sub.is_blocked((x, y)) or (x, y) == src:
                c_sub = Subproblem(1, blocks, (Net("a", ((x, y),), dst),))
                back = rule_bfs(p, c_sub, (x, y)).get(dst, UNREACHABLE)
                assert int(bwd[x, y]) == back, (x, y)
    assert lower_bound(p, sub) == want.get(dst)


def test_bound_is_the_largest_droplet_distance():
    """Two nets: the bound is the longer one's distance around a wall (hand-computed)."""
    wall = Rect(2, 0, 2, 3)
    a = Net("a", ((0, 0),), (4, 0))  # around the wall's top: 4 up, 4 across, 4 down = 12
    b = Net("b", ((0, 4),), (4, 4))  # straight: 4
    sub = Subproblem(1, (wall,), (a, b))
    p = Problem("w", 5, 5, (sub,), 40)
    assert lower_bound(p, sub) == 12
    walled = Subproblem(1, (Rect(2, 0, 2, 4),), (a, b))
    assert lower_bound(Problem("x", 5, 5, (walled,), 40), walled) is None
