"""The vectorised fluidic checks agree with a plain scalar reference on random walks.

Random routes (stalls and unit steps, some droplets bound for one waste reservoir) break the
fluidic rules in every way; the validator's static and dynamic reports must be exactly the
reference's pairs and cycles.
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from dmfb.model import DropletRoute, Net, Problem, Solution, Subproblem, SubproblemSolution
from dmfb.validate import droplet_label, validate

STEPS = [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)]


def close(a, b):
    return abs(a[0] - b[0]) < 2 and abs(a[1] - b[1]) < 2


def in_box(c, w):
    return abs(c[0] - w[0]) <= 1 and abs(c[1] - w[1]) <= 1


@st.composite
def walks(draw):
    size = 7
    waste = (3, 3)
    n = draw(st.integers(2, 4))
    nets, routes = [], []
    for i in range(n):
        x, y = draw(st.integers(0, size - 1)), draw(st.integers(0, size - 1))
        route = [(x, y)]
        for _ in range(draw(st.integers(0, 8))):
            dx, dy = draw(st.sampled_from(STEPS))
            x, y = min(max(x + dx, 0), size - 1), min(max(y + dy, 0), size - 1)
            route.append((x, y))
        to_waste = draw(st.booleans())
        if to_waste:
            route += _walk_to(route[-1], waste)
        sink = route[-1]
        nets.append(Net(f"n{i}", (route[0],), sink, sink_name="W" if to_waste else ""))
        routes.append(route)
    sub = Subproblem(1, (), tuple(nets))
    problem = Problem("walk", size, size, (sub,), timing_constraint=None)
    drs = [
        DropletRoute(nt.name, nt.sources[0], nt.sink, r) for nt, r in zip(nets, routes, strict=True)
    ]
    return problem, Solution("walk", [SubproblemSolution(1, True, drs)])


def _walk_to(c, goal):
    out = []
    x, y = c
    while (x, y) != goal:
        if x != goal[0]:
            x += 1 if goal[0] > x else -1
        else:
            y += 1 if goal[1] > y else -1
        out.append((x, y))
    return out


def reference(problem, sol):
    """Static pairs {(a, b, t)} and dynamic {(a, b, t+1)} as the docs define them."""
    sub = problem.subproblems[0]
    drs = sol.subproblems[0].droplets
    nets = sub.nets
    horizon = max(len(d.route) for d in drs)
    at = [lambda t, r=d.route: r[min(t, len(r) - 1)] for d in drs]
    labels = [droplet_label(d.net, d.source) for d in drs]

    def exempt(a, b, ca, cb):
        na, nb = nets[a], nets[b]
        return (
            na.to_waste
            and nb.to_waste
            and na.sink == nb.sink
            and in_box(ca, na.sink)
            and in_box(cb, nb.sink)
        )

    static = set()
    n = len(drs)
    for t in range(horizon + 1):
        for a in range(n):
            for b in range(a + 1, n):
                ca, cb = at[a](t), at[b](t)
                if close(ca, cb) and not exempt(a, b, ca, cb):
                    static.add((a, b, t))

    def is_static(a, b, t):
        return (min(a, b), max(a, b), t) in static

    dynamic = set()
    for t in range(horizon):
        for a in range(n):
            for b in range(n):
                if a == b:
                    continue
                ca, cb = at[a](t + 1), at[b](t)
                if not close(ca, cb) or exempt(a, b, ca, cb):
                    continue
                if at[a](t + 1) == at[a](t) and is_static(a, b, t):
                    continue
                if at[b](t + 1) == at[b](t) and is_static(a, b, t + 1):
                    continue
                dynamic.add((labels[a], labels[b], t + 1))
    static_l = {(labels[a], labels[b], t) for a, b, t in static}
    return static_l, dynamic


@settings(max_examples=120, deadline=None)
@given(walks())
def test_fluidic_reports_match_the_scalar_reference(inst):
    problem, sol = inst
    vs = validate(problem, sol)
    got_static = {(*v.droplets, v.cycle) for v in vs if v.rule == "static"}
    got_dynamic = {(*v.droplets, v.cycle) for v in vs if v.rule == "dynamic"}
    want_static, want_dynamic = reference(problem, sol)
    assert got_static == want_static
    assert got_dynamic == want_dynamic
    assert len([v for v in vs if v.rule == "static"]) == len(want_static)  # no duplicates
    assert {v.rule for v in vs} <= {"static", "dynamic", "left-sink"}
