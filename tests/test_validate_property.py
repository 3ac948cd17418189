"""Property tests: a brute-force router's legal solutions pass; one illegal step never does.

The router here is a prioritised breadth-first search over (cell, cycle), written for the test
and independent of the validator: each droplet avoids the static and dynamic zones of the
droplets routed before it, and arrives only where it can stay.
"""

from __future__ import annotations

from collections import deque

from hypothesis import given, settings
from hypothesis import strategies as st

from dmfb.model import (
    DropletRoute,
    Net,
    Problem,
    Rect,
    Solution,
    Subproblem,
    SubproblemSolution,
)
from dmfb.validate import validate


def close(a, b):
    return abs(a[0] - b[0]) < 2 and abs(a[1] - b[1]) < 2


def at(route, t):
    return route[min(t, len(route) - 1)]


def free(cell, t, others):
    """The cell at cycle t keeps clear of every earlier droplet at t-1, t and t+1."""
    for r in others:
        for dt in (-1, 0, 1):
            if t + dt >= 0 and close(cell, at(r, t + dt)):
                return False
    return True


def bfs_route(w, h, blocked, src, dst, others, horizon, mate=None):
    """A shortest legal route from src to dst among the earlier routes, or None.

    With ``mate`` (the route of the other droplet of a 3-pin net) the droplet may instead
    meet it and go on with it: a merge.
    """
    if not free(src, 0, others):
        return None
    settle = max((len(r) for r in others), default=0) + 2
    start = (src, 0)
    prev = {start: None}
    queue = deque([start])

    def path(node):
        out = []
        while node is not None:
            out.append(node[0])
            node = prev[node]
        return out[::-1]

    while queue:
        cell, t = queue.popleft()
        if mate is not None and cell == at(mate, t):
            return path((cell, t)) + list(mate[t + 1 :])
        if cell == dst:
            # Reaching the sink is for good (rule 10): settle here or this path is dead.
            if not all(free(dst, u, others) for u in range(t, max(t, settle) + 1)):
                continue
            return path((cell, t))
        if t >= horizon:
            continue
        x, y = cell
        for nxt in ((x, y), (x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if not (0 <= nxt[0] < w and 0 <= nxt[1] < h) or nxt in blocked:
                continue
            node = (nxt, t + 1)
            if node in prev or not free(nxt, t + 1, others):
                continue
            prev[node] = (cell, t)
            queue.append(node)
    return None


@st.composite
def routed_instances(draw):
    """A small random problem and a legal solution of it (1-3 nets, some 3-pin)."""
    w = draw(st.integers(4, 7))
    h = draw(st.integers(4, 7))
    blocks = []
    for _ in range(draw(st.integers(0, 2))):
        x1 = draw(st.integers(0, w - 1))
        y1 = draw(st.integers(0, h - 1))
        x2 = draw(st.integers(x1, min(w - 1, x1 + 1)))
        y2 = draw(st.integers(y1, min(h - 1, y1 + 1)))
        blocks.append(Rect(x1, y1, x2, y2, f"B{len(blocks)}"))
    blocked = {c for b in blocks for c in b.cells()}
    cells = [(x, y) for x in range(w) for y in range(h) if (x, y) not in blocked]
    n = draw(st.integers(1, 3))
    nets, routes, per_net = [], [], []
    for i in range(n):
        srcs = [draw(st.sampled_from(cells))]
        if draw(st.integers(0, 2)) == 0:
            srcs.append(draw(st.sampled_from([c for c in cells if c != srcs[0]] or cells)))
            if srcs[1] == srcs[0]:
                continue
        dst = draw(st.sampled_from(cells))
        if any(close(src, r[0]) or close(dst, r[-1]) for src in srcs for r in routes):
            continue
        first = bfs_route(w, h, blocked, srcs[0], dst, routes, horizon=3 * (w + h))
        if first is None:
            continue
        mine = [first]
        if len(srcs) == 2:
            second = bfs_route(w, h, blocked, srcs[1], dst, routes, 3 * (w + h), mate=first)
            if second is None:
                continue
            mine.append(second)
        nets.append(Net(f"n{i}", tuple(srcs), dst))
        per_net.append(mine)
        routes.extend(mine)
    if not routes:
        src = cells[0]
        nets.append(Net("n0", (src,), src))
        per_net.append([[src]])
    sub = Subproblem(1, tuple(blocks), tuple(nets))
    problem = Problem("rand", w, h, (sub,), timing_constraint=None)
    sol = Solution(
        "rand",
        [
            SubproblemSolution(
                1,
                True,
                [
                    DropletRoute(net.name, src, net.sink, list(r))
                    for net, rs in zip(nets, per_net, strict=True)
                    for src, r in zip(net.sources, rs, strict=True)
                ],
            )
        ],
    )
    return problem, sol


@settings(max_examples=60, deadline=None)
@given(routed_instances())
def test_bfs_solutions_are_valid(inst):
    problem, sol = inst
    assert validate(problem, sol) == []


MUTATIONS = ("diagonal", "jump", "off-array", "block", "teleport")
EXPECTED = {
    "diagonal": {"move"},
    "jump": {"move"},
    "off-array": {"off-array"},
    "block": {"blockage"},
    "teleport": {"move"},
}


@settings(max_examples=150, deadline=None)
@given(routed_instances(), st.sampled_from(MUTATIONS), st.data())
def test_one_illegal_step_is_always_caught(inst, kind, data):
    problem, sol = inst
    sub = problem.subproblems[0]
    drops = sol.subproblems[0].droplets
    d = drops[data.draw(st.integers(0, len(drops) - 1))]
    if len(d.route) == 1:
        d.route.append(d.route[0])  # a legal stall at the sink, so there is a step to break
    t = data.draw(st.integers(1, len(d.route) - 1))
    x, y = d.route[t - 1]
    if kind == "diagonal":
        dx, dy = data.draw(st.sampled_from([(1, 1), (1, -1), (-1, 1), (-1, -1)]))
        new = (x + dx, y + dy)
    elif kind == "jump":
        dx, dy = data.draw(st.sampled_from([(2, 0), (-2, 0), (0, 2), (0, -2)]))
        new = (x + dx, y + dy)
    elif kind == "off-array":
        new = data.draw(
            st.sampled_from([(-1, y), (problem.width, y), (x, -1), (x, problem.height)])
        )
    elif kind == "block":
        blocked = [c for b in sub.blocks for c in b.cells()]
        if not blocked:
            return
        new = data.draw(st.sampled_from(blocked))
    else:
        far = [
            (a, b)
            for a in range(problem.width)
            for b in range(problem.height)
            if abs(a - x) + abs(b - y) >= 2
        ]
        new = data.draw(st.sampled_from(far))
    d.route[t] = new
    found = {v.rule for v in validate(problem, sol)}
    assert EXPECTED[kind] <= found, (kind, t, new, found)
