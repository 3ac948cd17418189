"""Exact routing with OR-Tools CP-SAT: a whole subproblem, or a few freed droplets (LNS repair).

The model is a boolean occupancy ``x[d, t, c]`` per droplet, cycle and cell, kept only inside
the droplet's space-time cone: the states it can reach from its source and from which it can
still park at its sink by its deadline, around blockages and (for a repair) around the fixed
droplets' exclusion zones. Flow links consecutive cycles, a droplet that reaches its sink stays
there, and the fluidic rules become one at-most-one per 2x2 window and cycle pair (two cells
within one step of each other always share a 2x2 window, and two cells of a window always are
within one step). The index arithmetic is numpy, and the clauses are written in CP-SAT's text
format and parsed in bulk (:class:`_Text`), not handed over one API call each (the objectives
go through the API).
``docs/cpsat.md`` derives the encoding and shows the measured figures.

API (``time_limit`` is always a budget in CP-SAT *deterministic seconds*, plus a fixed charge
per modelled state for building, :data:`BUILD_COST`; so the same seed and parameters give the
same answer under any load; ``wall_cap`` is a wall-clock safety net, reported when it fires):

* :class:`CPSATSolver` ``(*, seed=0, time_limit=10.0, workers=1, objective="latest",
  strategy="deepening", horizon=None, hint=None, wall_cap=None)`` with ``get_params()`` and
  ``solve(problem, sub, *, hint=None) -> SubproblemSolution`` (the solver seam);
  :func:`solve_subproblem` is a thin function over it.
* :func:`repair_result` ``(problem, sub, routes, free, horizon=None, *, seed=0,
  time_limit=1.0, objective="latest", view=None, workers=1) -> RepairResult``: re-route the droplets
  ``free`` (view droplet indices; both droplets of a 3-pin net are freed together) with every
  other route of ``routes`` fixed, minimising the freed droplets' latest arrival, then the sum
  of their arrivals (``objective="sum"``: the sum only), all by ``horizon``. Its ``routes``
  are all routes (the fixed ones unchanged), never worse than ``routes`` in that objective,
  or None when no solution was found; with them the status, bound and work.
* :func:`lower_bound`, :func:`droplet_distances`: re-exported from :mod:`scheduler.bounds`.

>>> from dmfb.model import Net, Problem, Subproblem
>>> sub = Subproblem(1, (), (Net("a", ((0, 0),), (3, 0)), Net("b", ((3, 3),), (0, 3))))
>>> sol = CPSATSolver(time_limit=5).solve(Problem("p", 4, 4, (sub,), 20), sub)
>>> sol.status, sol.latest_arrival, sol.bound
('optimal', 3, 3)
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from ortools.sat.python import cp_model

from dmfb.model import Cell, DropletRoute, Problem, Subproblem, SubproblemSolution
from dmfb.validate import validate_subproblem
from scheduler.bounds import UNREACHABLE, droplet_distances, lower_bound
from scheduler.view import STEPS, Reservations, TimeExpandedView

__all__ = [
    "BUILD_COST",
    "CPSATSolver",
    "RepairResult",
    "UNREACHABLE",
    "droplet_distances",
    "lower_bound",
    "repair_result",
    "solve_subproblem",
]

STATUS_NAMES = {
    cp_model.OPTIMAL: "optimal",
    cp_model.FEASIBLE: "feasible",
    cp_model.INFEASIBLE: "infeasible",
    cp_model.UNKNOWN: "unknown",
    cp_model.MODEL_INVALID: "unknown",
}

BUILD_COST = 5e-6
"""Deterministic seconds charged per modelled state (an occupancy variable) for building a
model, so that ``time_limit`` also bounds the building without reading a clock. A rough
figure, below the cost: the builder takes 12-13 microseconds of CPU a state (the models of
Suite I's 12 x 12 and 16 x 16 chips at their optimum T, built alone on the 2-core reference VM;
23-30 when each item went through the Python API, measured the same way, and 40-54 inside the
LNS's exact stage, where the VM also ran slower); charging 40 microseconds lost optima there
(README, *5 s per case*)."""

SOLVER_PARAMETERS: dict[str, object] = {
    "cp_model_presolve": False,
    "linearization_level": 0,
    "use_sat_inprocessing": False,
}
"""CP-SAT parameters of the feasibility solves (per latest arrival T) and of repairs. Measured
(``benchmarks/cpsat_optimum.py``): the presolve's probing costs seconds on these small, tightly
pruned models and finds little, and an LP relaxation does not help a pure feasibility model.
Without the SAT inprocessing the whole-chip models of Suite I's ten 12 x 12 / 16 x 16 files
took 6.5 deterministic s in all to their proven optima against 15.6, and 15.6 CPU s against
26.4; on fresh ``hard_chip`` 16 x 16 and 12 x 12 chips (seeds 9701-9712, not tuned on) the
default solver's summed latest arrival came out 317 / 233 against 323 / 235, no chip worse.
No probing as well (``cp_model_probing_level=0``) was worse on those chips (320)."""

CELLS_PARAMETERS: dict[str, object] = {"cp_model_presolve": True, "linearization_level": 2}
"""CP-SAT parameters of the used-cells minimisation: here the LP (with the level cuts of
:func:`_add_cells_objective`) gives the lower bound; with several workers one is ``max_lp``."""


# ---------------------------------------------------------------------------------------------
# Space-time cones.


def _dilate(a: np.ndarray) -> np.ndarray:
    """Stall or one orthogonal step, over the last two axes."""
    out = a.copy()
    out[..., 1:, :] |= a[..., :-1, :]
    out[..., :-1, :] |= a[..., 1:, :]
    out[..., :, 1:] |= a[..., :, :-1]
    out[..., :, :-1] |= a[..., :, 1:]
    return out


@dataclass
class _Space:
    """The modelled droplets' states: ``live[i, t, x, y]`` for droplet ``drops[i]``."""

    view: TimeExpandedView
    drops: list[int]
    horizon: int
    live: np.ndarray
    block: np.ndarray
    """``block[i]``: the blockage droplet ``drops[i]`` starts in (it may leave it, not enter)."""
    sinks: np.ndarray
    """``sinks[i] = (x, y)``."""

    @property
    def size(self) -> int:
        """The number of states (occupancy variables)."""
        return int(self.live.sum())

    def subset(self, keep: Sequence[int]) -> _Space:
        """The space of the droplets ``drops[i]`` for ``i`` in ``keep`` only."""
        keep = list(keep)
        return _Space(
            self.view,
            [self.drops[i] for i in keep],
            self.horizon,
            self.live[keep],
            self.block[keep],
            self.sinks[keep],
        )


def _relaxation(space: _Space, cap: int) -> _Space | None:
    """The droplets with the least slack (smallest cones first among equals), as many as fit in
    ``cap`` states: if they cannot all be parked by the horizon, nor can all droplets (fewer
    droplets, fewer constraints). None if fewer than two fit or all of them would."""
    n = len(space.drops)
    sizes = space.live.reshape(n, -1).sum(axis=1)
    # A droplet's states per cycle grow with its slack: the mean layer size orders them.
    order = np.lexsort((-sizes, sizes / (space.horizon + 1)))
    total = np.cumsum(sizes[order])
    k = int(np.searchsorted(total, cap, side="right"))
    if k < 2 or k >= n:
        return None
    return space.subset(sorted(order[:k].tolist()))


def _space(
    view: TimeExpandedView,
    drops: Sequence[int],
    horizon: int,
    deadline: int | None = None,
    allowed: np.ndarray | None = None,
) -> _Space:
    """The states from which each droplet of ``drops`` can be at its sink by ``deadline``
    (default ``horizon``) and stay there until ``horizon``, reachable from its source.

    ``allowed[i, t]`` (optional) masks the states the fixed droplets leave droplet
    ``drops[i]``; blockages are the view's (a droplet may leave its start module only).
    """
    drops = list(drops)
    n, w, h = len(drops), view.width, view.height
    deadline = horizon if deadline is None else min(deadline, horizon)
    block = np.zeros((n, w, h), dtype=bool)
    for i, d in enumerate(drops):
        sb = view.start_block(d)
        if sb is not None:
            block[i] = sb
    outside = ~view.blocked[None]
    sinks = np.array([view.droplets[d].sink for d in drops], dtype=np.int64).reshape(n, 2)
    srcs = np.array([view.droplets[d].source for d in drops], dtype=np.int64).reshape(n, 2)
    ar = np.arange(n)
    sink_mask = np.zeros((n, w, h), dtype=bool)
    sink_mask[ar, sinks[:, 0], sinks[:, 1]] = True
    ok = np.broadcast_to(outside | block, (horizon + 1, n, w, h)).transpose(1, 0, 2, 3).copy()
    if allowed is not None:
        ok &= allowed
    ok[:, deadline:] &= sink_mask[:, None]
    reach = np.zeros((n, horizon + 1, w, h), dtype=bool)
    reach[ar, 0, srcs[:, 0], srcs[:, 1]] = ok[ar, 0, srcs[:, 0], srcs[:, 1]]
    for t in range(1, horizon + 1):
        prev = reach[:, t - 1]
        at_sink = prev[ar, sinks[:, 0], sinks[:, 1]]
        mov = prev.copy()
        mov[ar, sinks[:, 0], sinks[:, 1]] = False  # rule 10: no leaving the sink
        new = (_dilate(mov) & outside) | (_dilate(mov & block) & block)
        new[ar, sinks[:, 0], sinks[:, 1]] |= at_sink
        reach[:, t] = new & ok[:, t]
    live = np.zeros_like(reach)
    live[:, horizon] = reach[:, horizon] & sink_mask
    for t in range(horizon - 1, -1, -1):
        nxt = live[:, t + 1]
        cand = _dilate(nxt & ~block) | (_dilate(nxt & block) & block)
        cand[ar, sinks[:, 0], sinks[:, 1]] = nxt[ar, sinks[:, 0], sinks[:, 1]]
        live[:, t] = reach[:, t] & cand
    return _Space(view, drops, horizon, live, block, sinks)


# ---------------------------------------------------------------------------------------------
# The model.


_VAR = "variables{domain:[0,1]}"


class _Text:
    """Model items written in CP-SAT's text format and parsed in one call per :meth:`flush`:
    the Python API costs about 10 us an item, the parse about 3 us. Literals are the proto's:
    variable ``k`` is ``k``, its negation ``-k - 1``. Create it after the model's last API
    variable, and flush before the API adds another (it numbers the variables itself)."""

    def __init__(self, model: cp_model.CpModel):
        self.model = model
        self.parts: list[str] = []
        self.n_vars = len(model.proto.variables)

    def new_vars(self, count: int) -> int:
        """``count`` new 0-1 variables; the index of the first."""
        first = self.n_vars
        self.parts.append(_VAR * count)
        self.n_vars += count
        return first

    def new_named(self, name: str) -> int:
        """A new 0-1 variable named ``name``; its index."""
        self.parts.append(f'variables{{name:"{name}" domain:[0,1]}}')
        self.n_vars += 1
        return self.n_vars - 1

    def add(self, kind: str, lits: Sequence[int], *enforce: int) -> None:
        """One ``kind`` constraint (``bool_or``, ``bool_and``, ``at_most_one``, ...) over
        ``lits``, enforced by the literals ``enforce``."""
        on = "".join(f"enforcement_literal:{e} " for e in enforce)
        self.parts.append(f"constraints{{{on}{kind}{{literals:[{','.join(map(str, lits))}]}}}}")

    def add_groups(
        self, kind: str, flat: np.ndarray, starts: Sequence[int], enforce: Sequence[int] = ()
    ) -> None:
        """One ``kind`` constraint per group ``flat[starts[j]:starts[j + 1]]``, enforced by
        ``enforce[j]`` where given (all groups at once: the bulk of a model)."""
        s = list(map(str, flat.tolist()))
        b = list(starts)
        pairs = zip(b[:-1], b[1:], strict=True)
        if len(enforce):
            self.parts.extend(
                f"constraints{{enforcement_literal:{e} {kind}{{literals:[{','.join(s[a:c])}]}}}}"
                for e, (a, c) in zip(enforce, pairs, strict=True)
            )
        else:
            self.parts.extend(
                f"constraints{{{kind}{{literals:[{','.join(s[a:c])}]}}}}" for a, c in pairs
            )

    def add_true(self, var: int) -> None:
        """Fix ``var`` to 1 (the API's ``model.add(var == 1)``)."""
        self.parts.append(f"constraints{{linear{{vars:{var} coeffs:1 domain:[1,1]}}}}")

    def flush(self) -> None:
        """Hand the written items to the model."""
        if self.parts:
            self.model.proto.merge_text_format("".join(self.parts))
            self.parts = []


def _groups(key: np.ndarray) -> np.ndarray:
    """The starts of the runs of equal values in ``key``, and its length at the end."""
    if len(key) == 0:
        return np.zeros(1, dtype=np.int64)
    return np.append(np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]])), len(key))


@dataclass
class _Model:
    """A CP-SAT model over the states of a :class:`_Space`."""

    space: _Space
    model: cp_model.CpModel = field(default_factory=cp_model.CpModel)
    n_x: int = 0
    """The states' variables are ``0 .. n_x - 1`` (states in ``np.nonzero(live)`` order)."""
    idx: np.ndarray | None = None
    """``idx[i, t, x, y]``: the state's number, or -1."""
    sd: np.ndarray | None = None
    st: np.ndarray | None = None
    sx: np.ndarray | None = None
    sy: np.ndarray | None = None
    preds: np.ndarray | None = None
    """``preds[k]``: the states that may precede state k (stall first; -1: none)."""
    q: list = field(default_factory=list)
    """Window-presence variables (indices) and their member states (for the hint)."""
    q_members: list = field(default_factory=list)
    empty: str = ""
    """Why the model is trivially infeasible (some droplet has no path), or ''."""
    stats: dict[str, int] = field(default_factory=dict)

    def var(self, k: int) -> cp_model.IntVar:
        """The Python API's variable of index ``k``."""
        return self.model.get_bool_var_from_proto_index(int(k))


def _build(
    space: _Space,
    objective: str | None = None,
    cells: bool = False,
    dists: list | None = None,
) -> _Model:
    """Flow, sink, merge and fluidic constraints over ``space``; ``objective`` ``"latest"``
    (then the sum of arrivals) or ``"sum"``; ``cells``: minimise the used cells."""
    m = _Model(space)
    view, live = space.view, space.live
    n = len(space.drops)
    per = live.reshape(n, -1).any(axis=1)
    if not per.all():
        i = int(np.flatnonzero(~per)[0])
        drop = view.droplets[space.drops[i]]
        m.empty = (
            f"droplet {space.drops[i]} of net {drop.net.name} cannot reach its sink "
            f"{drop.sink} by cycle {space.horizon}"
        )
        return m
    sd, st, sx, sy = np.nonzero(live)
    size = len(sd)
    m.sd, m.st, m.sx, m.sy = sd, st, sx, sy
    idx = np.full(live.shape, -1, dtype=np.int64)
    idx[sd, st, sx, sy] = np.arange(size)
    m.idx = idx
    text = _Text(m.model)
    m.n_x = size
    text.new_vars(size)
    _flow(m, text)
    _merges(m, text)
    n_win = _fluidic(m, text)
    text.flush()
    if objective is not None:
        _arrival_objective(m, objective)
    if cells:
        _add_cells_objective(m, dists)
    m.stats = {"x": size, "windows": n_win}
    return m


def _flow(m: _Model, text: _Text) -> None:
    """Each droplet is at its sink at the last cycle, each occupied state has a legal
    predecessor occupied, and a sink once occupied stays so.

    No "exactly one cell per cycle": every rule between droplets only forbids occupancy, so
    extra occupied states (copies) can only make a solution harder, and :func:`_extract`
    follows one chain of predecessors back from the sink, a legal route at least as good.
    Dropping the per-cycle at-most-ones (tens to hundreds of literals each, which CP-SAT
    turns into binary implications) keeps millions of clauses out of the solver. The two
    droplets of a 3-pin net keep them (their merge is stated on whole layers).
    """
    sp = m.space
    n, horizon = len(sp.drops), sp.horizon
    w, h = sp.view.width, sp.view.height
    sd, st, sx, sy, idx = m.sd, m.st, m.sx, m.sy, m.idx
    view = sp.view
    counts = sp.live.reshape(n * (horizon + 1), -1).sum(axis=1)
    bounds = np.concatenate([[0], np.cumsum(counts)]).tolist()
    for i, d in enumerate(sp.drops):
        if view.droplets[d].net.is_three_pin:
            for t in range(horizon + 1):
                a, b = bounds[i * (horizon + 1) + t], bounds[i * (horizon + 1) + t + 1]
                text.add("exactly_one", range(a, b))
        text.add("bool_or", [int(idx[i, horizon, sp.sinks[i, 0], sp.sinks[i, 1]])])
    later = np.flatnonzero(st > 0)
    ld, lt, lx, ly = sd[later], st[later], sx[later], sy[later]
    kx, ky = sp.sinks[ld, 0], sp.sinks[ld, 1]
    at_sink = (lx == kx) & (ly == ky)
    in_block = sp.block[ld, lx, ly]
    preds = np.full((len(later), len(STEPS)), -1, dtype=np.int64)
    for j, (dx, dy) in enumerate(STEPS):
        px, py = lx - dx, ly - dy
        ok = (px >= 0) & (px < w) & (py >= 0) & (py < h)
        pxc, pyc = np.clip(px, 0, w - 1), np.clip(py, 0, h - 1)
        p = np.where(ok, idx[ld, lt - 1, pxc, pyc], -1)
        # Entering the start module from outside, or leaving the sink, is no legal move.
        bad = in_block & ~sp.block[ld, pxc, pyc]
        bad |= (pxc == kx) & (pyc == ky) & ~at_sink
        preds[:, j] = np.where(bad, -1, p)
    m.preds = np.full((len(sd), len(STEPS)), -1, dtype=np.int64)
    m.preds[later] = preds
    # Per occupied later state: not it, or one of its predecessors.
    lits = np.column_stack([-later - 1, preds])
    keep = lits != -1  # state 0 (cycle 0) is no later state: -1 here is "no predecessor"
    keep[:, 0] = True
    text.add_groups("bool_or", lits[keep], np.concatenate([[0], np.cumsum(keep.sum(axis=1))]))
    # Rule 10, stated directly for propagation (the predecessors above imply it).
    ar = np.arange(n)
    sink_idx = idx[ar, :, sp.sinks[:, 0], sp.sinks[:, 1]]  # (n, horizon + 1)
    on = sink_idx[:, :-1] >= 0
    text.add_groups(
        "bool_and", sink_idx[:, 1:][on], np.arange(int(on.sum()) + 1), sink_idx[:, :-1][on].tolist()
    )


def _merges(m: _Model, text: _Text) -> None:
    """3-pin nets: the two droplets may share cells; once they meet they move as one."""
    sp = m.space
    view = sp.view
    by_net: dict[int, list[int]] = {}
    for i, d in enumerate(sp.drops):
        by_net.setdefault(view.droplets[d].net_index, []).append(i)
    for net, pair in by_net.items():
        if len(pair) != 2:
            continue
        ia, ib = (m.idx[i] for i in pair)
        merged = [text.new_named(f"merged{net}_{t}") for t in range(sp.horizon + 1)]
        for t in range(sp.horizon):
            text.add("bool_and", [merged[t + 1]], merged[t])
        text.add_true(merged[-1])
        both = (ia >= 0) & (ib >= 0)
        for t, x, y in zip(*np.nonzero(both), strict=True):
            va, vb = int(ia[t, x, y]), int(ib[t, x, y])
            text.add("bool_or", [-va - 1, -vb - 1, merged[t]])
            text.add("bool_and", [vb], va, merged[t])
            text.add("bool_and", [va], vb, merged[t])
        for arr, other in ((ia, ib), (ib, ia)):
            for t, x, y in zip(*np.nonzero((arr >= 0) & (other < 0)), strict=True):
                text.add("bool_and", [-int(arr[t, x, y]) - 1], merged[int(t)])


def _fluidic(m: _Model, text: _Text) -> int:
    """Static and dynamic fluidic rules as one at-most-one per 2x2 window and cycle pair.

    For window W and cycles (t, t+1), ``q[W, t, n]``: net n has a droplet in W at t or t+1
    (one enforced clause: not q -> none of those states). At most one net may be present.
    Droplets bound for the same waste reservoir are exempt from each other while both are in
    the 3x3 box around it: in the windows that touch such a box the group counts as one entity
    and, within the group, only a presence outside the box excludes the other nets. Returns
    the number of at-most-ones added.
    """
    sp = m.space
    view = sp.view
    w, h, horizon = view.width, view.height, sp.horizon
    nets = np.array([view.droplets[d].net_index for d in sp.drops], dtype=np.int64)
    if len(set(nets.tolist())) < 2:
        return 0
    n_nets = int(nets.max()) + 1
    nwx, nwy = max(w - 1, 1), max(h - 1, 1)
    n_pairs = max(horizon, 1)
    sd, st, sx, sy = m.sd, m.st, m.sx, m.sy
    sn = nets[sd]
    keys, states = [], []
    for ox in (0, 1):
        wx = sx - ox
        for oy in (0, 1):
            wy = sy - oy
            for ot in (0, 1):
                t0 = st - ot
                ok = (wx >= 0) & (wx < nwx) & (wy >= 0) & (wy < nwy) & (t0 >= 0) & (t0 < n_pairs)
                wk = (t0[ok] * nwx + wx[ok]) * nwy + wy[ok]
                keys.append(wk * n_nets + sn[ok])
                states.append(np.flatnonzero(ok))
    key = np.concatenate(keys)
    state = np.concatenate(states)
    # Only windows (and cycle pairs) where two nets can both be present need a constraint.
    ukey = np.unique(key)
    uwk, n_in = np.unique(ukey // n_nets, return_counts=True)
    keep = np.isin(key // n_nets, uwk[n_in >= 2])
    key, state = key[keep], state[keep]
    order = np.argsort(key, kind="stable")
    key, state = key[order], state[order]
    if len(key) == 0:
        return 0
    bounds = _groups(key).tolist()
    ukey = key[bounds[:-1]]
    members = [state[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    q0 = text.new_vars(len(ukey))
    q = list(range(q0, q0 + len(ukey)))
    text.add_groups("bool_and", -state - 1, bounds, [-k - 1 for k in q])
    m.q, m.q_members = q, members

    # Waste groups: nets bound for one waste reservoir, with the windows touching its box.
    groups: dict[Cell, set[int]] = {}
    for d in sp.drops:
        drop = view.droplets[d]
        if drop.net.to_waste:
            groups.setdefault(drop.sink, set()).add(drop.net_index)
    special = {g: nets_g for g, nets_g in groups.items() if len(nets_g) >= 2}

    uw = ukey // n_nets
    unet = (ukey % n_nets).tolist()
    wb = _groups(uw).tolist()
    if not special:
        text.add_groups("at_most_one", np.asarray(q, dtype=np.int64), wb)
        return len(wb) - 1
    count = 0
    for a, b in zip(wb[:-1], wb[1:], strict=True):
        wk = int(uw[a])
        wxy = wk % (nwx * nwy)
        wx, wy = divmod(wxy, nwy)
        touched = [
            g
            for g in special
            if g[0] - 2 <= wx <= g[0] + 1
            and g[1] - 2 <= wy <= g[1] + 1
            and sum(unet[k] in special[g] for k in range(a, b)) >= 2
        ]
        if not touched:
            text.add("at_most_one", q[a:b])
            count += 1
            continue
        entities = []
        grouped: dict[Cell, list[int]] = {g: [] for g in touched}
        for k in range(a, b):
            g = next((g for g in touched if unet[k] in special[g]), None)
            if g is None:
                entities.append(q[k])
            else:
                grouped[g].append(k)
        for g, ks in grouped.items():
            ent = text.new_vars(1)
            text.add("bool_and", [-q[k] - 1 for k in ks], -ent - 1)
            entities.append(ent)
            for ka in ks:
                mem = members[ka]
                out = mem[(np.abs(sx[mem] - g[0]) > 1) | (np.abs(sy[mem] - g[1]) > 1)]
                if len(out) == 0:
                    continue
                if len(out) == len(mem):
                    q_out = q[ka]
                else:
                    q_out = text.new_vars(1)
                    text.add("bool_and", (-out - 1).tolist(), -q_out - 1)
                for kb in ks:
                    if unet[kb] != unet[ka]:
                        text.add("bool_or", [-q_out - 1, -q[kb] - 1])
        if len(entities) >= 2:
            text.add("at_most_one", entities)
            count += 1
    return count


def _arrival_objective(m: _Model, objective: str) -> None:
    """Maximise the cycles spent parked: ``"latest"`` (weighted first, through one 'all
    arrived by t' literal per cycle) then the sum of arrivals, or ``"sum"`` only."""
    sp, model = m.space, m.model
    n, horizon = len(sp.drops), sp.horizon
    ar = np.arange(n)
    sink_idx = m.idx[ar, :, sp.sinks[:, 0], sp.sinks[:, 1]]  # (n, horizon + 1)
    terms = sink_idx[sink_idx >= 0].tolist()
    coeffs = [1] * len(terms)
    if objective == "latest":
        text = _Text(model)
        big = n * (horizon + 1) + 1
        prev = None
        for t in np.flatnonzero((sink_idx >= 0).all(axis=0)).tolist():
            a = text.new_named(f"arrived{t}")
            for k in sink_idx[:, t].tolist():
                text.add("bool_and", [k], a)
            if prev is not None:
                text.add("bool_and", [a], prev)
            prev = a
            terms.append(a)
            coeffs.append(big)
        text.flush()
    model.maximize(cp_model.LinearExpr.weighted_sum([m.var(k) for k in terms], coeffs))


def _add_cells_objective(m: _Model, dists: list | None) -> None:
    """Minimise the used cells (sources and sinks of the subproblem's nets not counted).

    ``visit[d, c]``: droplet d occupies c at some cycle; ``used[c]``: some droplet does. A
    route must cross every BFS distance level between its source and its sink, so each level
    holds a visited cell: these cuts give the LP relaxation a usable lower bound.
    """
    sp, model = m.space, m.model
    view = sp.view
    pins = {c for net in view.sub.nets for c in (*net.sources, net.sink)}
    used_by: dict[Cell, list] = {}
    for i, d in enumerate(sp.drops):
        drop = view.droplets[d]
        sel = np.flatnonzero(m.sd == i)
        cells_i = sorted({(int(x), int(y)) for x, y in zip(m.sx[sel], m.sy[sel], strict=True)})
        visit: dict[Cell, object] = {}
        for c in cells_i:
            if c in pins:
                continue
            ks = m.idx[i, :, c[0], c[1]]
            vis = visit[c] = model.new_bool_var("")
            model.add_bool_and([m.var(k).negated() for k in ks[ks >= 0].tolist()]).only_enforce_if(
                vis.negated()
            )
            used_by.setdefault(c, []).append(vis)
        if dists is None:
            continue
        fwd, bwd = dists[d]
        total = int(fwd[drop.sink])
        for dist in (fwd, bwd):
            levels: dict[int, list[Cell]] = {}
            for c in cells_i:
                k = int(dist[c])
                if 0 < k < total:
                    levels.setdefault(k, []).append(c)
            for cells in levels.values():
                if any(c in pins for c in cells):
                    continue  # a pin may serve as the crossing, free of charge
                model.add(sum(visit[c] for c in cells) >= 1)
    used = []
    for vis in used_by.values():
        u = model.new_bool_var("")
        model.add_bool_and([v.negated() for v in vis]).only_enforce_if(u.negated())
        used.append(u)
    model.minimize(sum(used))


def _hint(m: _Model, routes: dict[int, Sequence[Cell]]) -> int:
    """Hint the routes of the modelled droplets (a dict by view droplet index) that lie in the
    model's states; returns how many were hinted."""
    sp = m.space
    on = np.zeros(m.n_x, dtype=bool)
    hinted = np.zeros(m.n_x, dtype=bool)
    t_all = np.arange(sp.horizon + 1)
    count = 0
    for i, d in enumerate(sp.drops):
        r = routes.get(d)
        if r is None:
            continue
        pos = np.asarray(r, dtype=np.int64).reshape(-1, 2)
        pos = pos[np.minimum(t_all, len(pos) - 1)]
        k = m.idx[i, t_all, pos[:, 0], pos[:, 1]]
        if (k < 0).any():
            continue
        on[k] = True
        hinted[m.sd == i] = True
        count += 1
    if count == 0:
        return 0
    ks = np.flatnonzero(hinted)
    hint = m.model.proto.solution_hint
    hint.vars.extend(ks.tolist())
    hint.values.extend(on[ks].astype(np.int64).tolist())
    if count == len(sp.drops):
        hint.vars.extend(m.q)
        hint.values.extend([int(on[mem].any()) for mem in m.q_members])
    return count


def _extract(m: _Model, solver: cp_model.CpSolver) -> dict[int, list[Cell]]:
    """The routes (by view droplet index) of the solver's solution, each up to its arrival."""
    sp = m.space
    vals = np.asarray(solver.response_proto.solution, dtype=np.int64)[: m.n_x]
    out: dict[int, list[Cell]] = {}
    ar = np.arange(len(sp.drops))
    sink_idx = m.idx[ar, :, sp.sinks[:, 0], sp.sinks[:, 1]]
    for i, d in enumerate(sp.drops):
        # Back from the sink at the last cycle, staying as long as the sink is occupied (the
        # earliest arrival), then through any occupied predecessor (stall first).
        k = int(sink_idx[i, sp.horizon])
        chain = [k]
        for _ in range(sp.horizon):
            k = next(p for p in m.preds[k].tolist() if p >= 0 and vals[p])
            chain.append(k)
        chain.reverse()
        cells = list(zip(m.sx[chain].tolist(), m.sy[chain].tolist(), strict=True))
        sink = tuple(sp.sinks[i].tolist())
        out[d] = cells[: cells.index(sink) + 1]
    return out


# ---------------------------------------------------------------------------------------------
# Budgets and solves.


class _Clock:
    """The deterministic budget (CP-SAT deterministic seconds plus build charges) and the
    wall-clock safety cap."""

    def __init__(self, seconds: float, wall_cap: float | None):
        self.left = max(float(seconds), 0.0)
        self.spent = 0.0
        self.wall_end = None if wall_cap is None else time.perf_counter() + wall_cap
        self.wall_cap = wall_cap
        self.wall_fired = False

    def charge(self, seconds: float) -> None:
        """Spend ``seconds`` of deterministic time."""
        self.spent += seconds
        self.left = max(self.left - seconds, 0.0)

    def wall_left(self) -> float:
        """Seconds of wall time left under the cap (infinite without one)."""
        return math.inf if self.wall_end is None else self.wall_end - time.perf_counter()

    def out(self) -> bool:
        """True once the budget or the cap is spent (noting when it was the cap)."""
        if self.wall_left() <= 0:
            self.wall_fired = True
        return self.left <= 0 or self.wall_fired


def _solver(clock: _Clock, workers: int, seed: int, params: dict) -> cp_model.CpSolver:
    solver = cp_model.CpSolver()
    p = solver.parameters
    p.max_deterministic_time = max(clock.left, 1e-6)
    wall = clock.wall_left()
    if math.isfinite(wall):
        p.max_time_in_seconds = max(wall, 0.01)
    p.num_workers = workers
    if workers > 1:
        p.interleave_search = True  # deterministic with several workers
    p.random_seed = seed
    p.catch_sigint_signal = False  # Ctrl-C reaches Python
    for key, value in params.items():
        setattr(p, key, value)
    if workers > 1 and params is CELLS_PARAMETERS:
        p.subsolvers.append("max_lp")
    return solver


def _run(m: _Model, clock: _Clock, workers: int, seed: int, params: dict):
    """Solve ``m`` within the clock; returns ``(status, solver)`` and charges its time."""
    solver = _solver(clock, workers, seed, params)
    status = STATUS_NAMES[solver.solve(m.model)]
    clock.charge(solver.deterministic_time)
    if status == "unknown" and clock.wall_left() <= 0:
        clock.wall_fired = True
    return status, solver


@dataclass
class _Outcome:
    status: str
    routes: dict[int, list[Cell]] | None
    bound: int | None
    cells: int | None = None
    cells_bound: int | None = None
    log: list[str] = field(default_factory=list)


def _out_of(clock: _Clock) -> str:
    if clock.wall_fired:
        return f"wall-clock safety cap of {clock.wall_cap:g} s fired"
    return "out of budget"


def _solve_at(
    view: TimeExpandedView,
    horizon: int,
    clock: _Clock,
    workers: int,
    seed: int,
    hint: dict[int, list[Cell]] | None,
    cells: bool = False,
    objective: str | None = None,
    space: _Space | None = None,
) -> _Outcome:
    """Is there a routing with every droplet parked by ``horizon``? (fewest cells with
    ``cells``; earliest arrivals with ``objective``; ``space``: of some droplets only)."""
    drops = list(range(len(view.droplets)))
    if space is None:
        space = _space(view, drops, horizon)
    cost = BUILD_COST * space.size
    if cost > clock.left or clock.out():
        clock.charge(clock.left)
        return _Outcome("unknown", None, None, log=[f"T={horizon}: {_out_of(clock)} (model)"])
    dists = [droplet_distances(view, d) for d in drops] if cells else None
    m = _build(space, objective=objective, cells=cells, dists=dists)
    clock.charge(cost)
    if m.empty:
        return _Outcome("infeasible", None, None, log=[f"T={horizon}: {m.empty}"])
    if hint is not None:
        _hint(m, hint)
    params = CELLS_PARAMETERS if cells else SOLVER_PARAMETERS
    st, solver = _run(m, clock, workers, seed, params)
    out = _Outcome(st, _extract(m, solver) if st in ("optimal", "feasible") else None, None)
    if cells and out.routes is not None:
        out.cells = round(solver.objective_value)
        out.cells_bound = round(solver.best_objective_bound)
    what = st if st != "unknown" else f"unknown, {_out_of(clock)}"
    some = "" if len(space.drops) == len(drops) else f" of {len(space.drops)} droplets"
    out.log.append(
        f"T={horizon}{some}: {what} ({solver.deterministic_time:.2f} det s, {m.stats['x']} x-vars)"
    )
    return out


def _deepening(view, lb, ub, clock, workers, seed, hint, known=None, max_states=None) -> _Outcome:
    """Feasibility per latest arrival T = lb, lb+1, ..., ub; the first feasible T is optimal.

    ``known``: legal routes (checked by the validator) with latest arrival ``ub``, e.g. the
    hint; once every T below ``ub`` is proven infeasible they are optimal, with no solve at ub.
    Where the model of T would exceed ``max_states`` states, the least-slack droplets alone
    are tried first (:func:`_relaxation`): infeasible for them proves T infeasible.
    """
    log: list[str] = []
    drops = list(range(len(view.droplets)))
    for t in range(lb, ub + 1):
        if t == ub and known is not None:
            log.append(f"T={t}: the hint (legal, checked by the validator)")
            return _Outcome("optimal", known, t, log=log)
        if clock.out():
            log.append(f"T={t}: {_out_of(clock)}")
            return _Outcome("unknown", None, t, log=log)
        space = _space(view, drops, t)
        part = None
        if max_states is not None and space.size > max_states:
            part = _relaxation(space, max_states // 2)
        if part is not None:
            out = _solve_at(view, t, clock, workers, seed, hint, space=part)
            log += out.log
            if out.status == "infeasible":
                continue
            if clock.out():
                log.append(f"T={t}: {_out_of(clock)}")
                return _Outcome("unknown", None, t, log=log)
        out = _solve_at(view, t, clock, workers, seed, hint, space=space)
        log += out.log
        if out.status == "infeasible":
            continue
        if out.routes is not None:
            return _Outcome("optimal", out.routes, t, log=log)
        return _Outcome("unknown", None, t, log=log)
    return _Outcome("infeasible", None, ub + 1, log=log)


def _direct(view, lb, ub, clock, workers, seed, hint, known=None, max_states=None) -> _Outcome:
    """One model with horizon ``ub`` that minimises the latest arrival (then their sum)."""
    out = _solve_at(view, ub, clock, workers, seed, hint, objective="latest")
    if out.status == "infeasible":
        out.bound = ub + 1
        return out
    if out.routes is None:
        out.bound = lb
        return out
    latest = max(len(r) - 1 for r in out.routes.values())
    out.bound = latest if out.status == "optimal" else lb
    return out


def _routes_by_index(view: TimeExpandedView, sol: SubproblemSolution | None):
    """A routed solution's routes by view droplet index (matched by net name and source)."""
    if sol is None or not sol.routed:
        return None
    by_key = {(r.net, tuple(r.source)): list(map(tuple, r.route)) for r in sol.droplets}
    out = {}
    for d, drop in enumerate(view.droplets):
        r = by_key.get((drop.net.name, drop.source))
        if r is None:
            return None
        out[d] = r
    return out


def _astar_hint(problem: Problem, sub: Subproblem, seed: int) -> SubproblemSolution | None:
    """The default A* solution of ``sub``, A* + LNS (None if it finds none)."""
    from scheduler.api import route  # the scheduler imports this module lazily

    sol = route(problem, router="astar", seed=seed, subproblems=[sub.index]).subproblems[0]
    return sol if sol.routed else None


class CPSATSolver:
    """The exact router: minimal latest arrival T (then, with ``objective="cells"``, the fewest
    used cells at that T), proven by CP-SAT.

    * ``seed``: CP-SAT's random seed;
    * ``time_limit``: the budget in CP-SAT deterministic seconds over all solves, plus
      :data:`BUILD_COST` per modelled state for building (default 10);
    * ``workers``: CP-SAT workers (default 1; with more, ``interleave_search`` keeps the
      answer deterministic);
    * ``objective``: ``"latest"`` or ``"cells"`` (then fewest cells, sources and sinks not
      counted, as the benchmarks count);
    * ``strategy``: ``"deepening"`` (feasibility per T from the lower bound up; measured
      faster) or ``"direct"`` (one model that minimises T);
    * ``horizon``: the last cycle considered (default: the view's, i.e. the timing constraint,
      or ``4 * (width + height)`` where that is looser); ``latest``: take T <= ``latest`` as
      given and skip the first stage (with ``objective="cells"``);
    * ``hint``: ``"astar"`` to start from the A* + LNS solution (an upper bound and a
      solution hint), or None;
    * ``wall_cap``: a wall-clock safety net in seconds (default ``60 + 10 * time_limit``);
      when it fires the result's ``reason`` says so and the answer may depend on the machine;
    * ``max_states``: where the model of a latest arrival T would hold more occupancy states,
      the droplets with the least slack are tried alone first (half as many states): if they
      cannot make T, nor can all (None: never).

    ``solve`` returns a :class:`~dmfb.model.SubproblemSolution` whose ``status`` is "optimal",
    "feasible" (a solution, not proven), "infeasible" (none within the horizon) or "unknown",
    whose ``bound`` is the proven lower bound on T and ``work`` the deterministic seconds spent.
    """

    name = "cpsat"

    def __init__(
        self,
        *,
        seed: int = 0,
        time_limit: float = 10.0,
        workers: int = 1,
        objective: str = "latest",
        strategy: str = "deepening",
        horizon: int | None = None,
        latest: int | None = None,
        hint: str | None = None,
        wall_cap: float | None = None,
        max_states: int | None = 300_000,
    ):
        if objective not in ("latest", "cells"):
            raise ValueError(f"objective must be 'latest' or 'cells', not {objective!r}")
        if strategy not in ("deepening", "direct"):
            raise ValueError(f"strategy must be 'deepening' or 'direct', not {strategy!r}")
        if hint not in (None, "astar"):
            raise ValueError(f"hint must be None or 'astar', not {hint!r}")
        if not time_limit >= 0:
            raise ValueError(f"time_limit must be >= 0, not {time_limit}")
        if workers < 1:
            raise ValueError(f"workers must be >= 1, not {workers}")
        self.seed = seed
        self.time_limit = float(time_limit)
        self.workers = workers
        self.objective = objective
        self.strategy = strategy
        self.horizon = horizon
        self.latest = latest
        self.hint = hint
        self.wall_cap = wall_cap
        self.max_states = max_states

    def get_params(self) -> dict:
        """The constructor parameters (scikit-learn style)."""
        names = "seed time_limit workers objective strategy horizon latest hint wall_cap max_states"
        return {k: getattr(self, k) for k in names.split()}

    def solve(
        self, problem: Problem, sub: Subproblem, *, hint: SubproblemSolution | None = None
    ) -> SubproblemSolution:
        """Route ``sub`` exactly; ``hint``: a routed solution to start from (overrides the
        ``hint`` parameter)."""
        cpu0 = time.process_time()
        cap = 60.0 + 10.0 * self.time_limit if self.wall_cap is None else self.wall_cap
        clock = _Clock(self.time_limit, cap)
        pre = ""
        if hint is None and self.hint == "astar":
            hint = _astar_hint(problem, sub, self.seed)
            pre = f"A* hint T={hint.latest_arrival}" if hint is not None else "no A* hint"
        out = self._solve(problem, sub, clock, hint)
        if pre:
            out.reason = f"{pre}; {out.reason}" if out.reason else pre
        out.cpu_time = time.process_time() - cpu0
        out.work = round(clock.spent, 6)
        return out

    def _solve(self, problem, sub, clock: _Clock, hint) -> SubproblemSolution:
        view = TimeExpandedView(problem, sub, self.horizon)
        cap = view.horizon
        lb = lower_bound(problem, sub, view)
        workers, seed = self.workers, self.seed

        def result(status, routes, bound, reason="") -> SubproblemSolution:
            droplets = []
            if routes is not None:
                for d, drop in enumerate(view.droplets):
                    droplets.append(DropletRoute(drop.net.name, drop.source, drop.sink, routes[d]))
            return SubproblemSolution(
                index=sub.index,
                routed=routes is not None,
                droplets=droplets,
                reason=reason,
                status=status,
                bound=bound,
            )

        if lb is None:
            return result("infeasible", None, None, "some droplet cannot reach its sink at all")
        if self.latest is not None:
            cap = min(cap, self.latest)
        if lb > cap:
            return result(
                "infeasible", None, lb, f"a droplet needs {lb} cycles; the horizon is {cap}"
            )
        ub = cap
        hint_routes = _routes_by_index(view, hint)
        known = None
        if hint_routes is not None and lb <= hint.latest_arrival <= cap:
            ub = hint.latest_arrival
            if not validate_subproblem(problem, sub, hint.droplets):
                known = hint_routes

        if self.latest is not None and self.objective == "cells":
            out = _Outcome("optimal", None, None)
            t_opt, t_status, t_bound = self.latest, "given", None
        else:
            run = _deepening if self.strategy == "deepening" else _direct
            out = run(view, lb, ub, clock, workers, seed, hint_routes, known, self.max_states)
            if out.routes is None and ub < cap and out.status == "infeasible":
                # Nothing up to the hint's latest arrival: the hint breaks a rule. Search on.
                more = run(view, ub + 1, cap, clock, workers, seed, None, None, self.max_states)
                more.log = [*out.log, "the hint is not a legal routing", *more.log]
                out = more
            if out.routes is None and out.status == "unknown" and known is not None:
                # Out of budget, but the hint is a legal routing: better than nothing, honest.
                log = [*out.log, "returned the hint (checked by the validator)"]
                out = _Outcome("feasible", known, out.bound, log=log)
            reason = "; ".join(out.log)
            if out.routes is None:
                if out.status == "infeasible":
                    reason = f"no routing with latest arrival <= {cap}: " + reason
                return result(out.status, None, out.bound, reason)
            if self.objective == "latest":
                return result(out.status, out.routes, out.bound, reason)
            t_opt = max(len(r) - 1 for r in out.routes.values())
            t_status, t_bound = out.status, out.bound
            hint_routes = out.routes

        cells_out = _solve_at(view, t_opt, clock, workers, seed, hint_routes, cells=True)
        log = [*out.log, *(f"cells {s}" for s in cells_out.log)]
        if cells_out.routes is None:
            if t_status == "given":
                return result(cells_out.status, None, None, "; ".join(log))
            return result("feasible", out.routes, t_bound, "; ".join(log))
        proven = cells_out.status == "optimal" and t_status in ("optimal", "given")
        status = "optimal" if proven else "feasible"
        log.append(f"cells {cells_out.cells} (bound {cells_out.cells_bound})")
        return result(status, cells_out.routes, t_bound, "; ".join(log))


def solve_subproblem(
    problem: Problem,
    sub: Subproblem,
    *,
    time_limit: float = 10.0,
    horizon: int | None = None,
    objective: str = "latest",
    latest: int | None = None,
    workers: int = 1,
    seed: int = 0,
    hint: SubproblemSolution | None = None,
    strategy: str = "deepening",
    wall_cap: float | None = None,
    max_states: int | None = 300_000,
) -> SubproblemSolution:
    """Route ``sub`` exactly with a :class:`CPSATSolver` of these parameters (``hint``: a
    routed solution to start from)."""
    solver = CPSATSolver(
        seed=seed,
        time_limit=time_limit,
        workers=workers,
        objective=objective,
        strategy=strategy,
        horizon=horizon,
        latest=latest,
        wall_cap=wall_cap,
        max_states=max_states,
    )
    return solver.solve(problem, sub, hint=hint)


# ---------------------------------------------------------------------------------------------
# Exact repair of a neighbourhood (large-neighbourhood search).


@dataclass
class RepairResult:
    """What :func:`repair_result` found.

    ``routes``: all routes (fixed ones unchanged) or None; ``status``: CP-SAT's verdict on the
    neighbourhood ("optimal": no better placement of the freed droplets exists, "feasible",
    "infeasible", "unknown"); ``bound``: the proven lower bound on the freed droplets' latest
    arrival (None if not known); ``work``: deterministic seconds spent; ``states``: the
    occupancy variables modelled.
    """

    routes: dict[int, list[Cell]] | None
    status: str
    bound: int | None = None
    work: float = 0.0
    states: int = 0
    reason: str = ""


def _global_key(routes: dict[int, Sequence[Cell]]) -> tuple[int, int, int]:
    arr = [len(r) - 1 for r in routes.values()]
    latest = max(arr)
    return latest, arr.count(latest), sum(arr)


def _repair_key(routes: dict[int, Sequence[Cell]], free: Sequence[int], objective: str):
    arr = [len(routes[d]) - 1 for d in free]
    return (max(arr), sum(arr)) if objective == "latest" else (sum(arr),)


def repair_result(
    problem: Problem,
    sub: Subproblem,
    routes: dict[int, list[Cell]],
    free: Sequence[int],
    horizon: int | None = None,
    *,
    seed: int = 0,
    time_limit: float = 1.0,
    objective: str = "latest",
    view: TimeExpandedView | None = None,
    workers: int = 1,
) -> RepairResult:
    """Re-route the droplets ``free`` around the fixed others, exactly (module doc).

    ``"latest"``: feasibility models with the freed droplets' deadline one below the best
    found, until one is infeasible (the latest arrival is then proven) or the budget ends;
    then, at that latest arrival, the sum of arrivals minimised (hinted with the best). The
    answer is never worse than ``routes`` in the freed droplets' (latest, sum), nor in the
    whole routing's (latest arrival, droplets at it, sum of arrivals); else ``routes`` is
    returned unchanged.
    """
    if objective not in ("latest", "sum"):
        raise ValueError(f"objective must be 'latest' or 'sum', not {objective!r}")
    if view is None:
        view = TimeExpandedView(problem, sub)
    drops = view.droplets
    freed = set(free)
    for d in list(freed):  # a 3-pin net is freed whole
        freed |= {j for j, o in enumerate(drops) if o.net_index == drops[d].net_index}
    freed_l = sorted(freed)
    if horizon is None:
        horizon = max(len(r) - 1 for r in routes.values())
    fixed = [d for d in range(len(drops)) if d not in freed]
    last = max([horizon, *(len(routes[d]) - 1 for d in fixed)])
    clock = _Clock(time_limit, 60.0 + 10.0 * time_limit)
    res = Reservations(TimeExpandedView(problem, sub, horizon=last))
    for d in fixed:
        res.reserve(d, routes[d])
    allowed = np.empty((len(freed_l), last + 1, view.width, view.height), dtype=bool)
    for i, d in enumerate(freed_l):
        masks = res.allowed_masks(d)
        allowed[i] = masks[np.minimum(np.arange(last + 1), masks.shape[0] - 1)]

    current = {d: routes[d] for d in freed_l}
    cur_latest = max(len(r) - 1 for r in current.values())
    best = current if cur_latest <= horizon else None
    log: list[str] = []
    states = 0

    def attempt(deadline: int, obj: str | None, hint: dict | None):
        """One model: ``(status, routes or None)``; charges the clock."""
        nonlocal states
        space = _space(view, freed_l, last, deadline=deadline, allowed=allowed)
        states = max(states, space.size)
        cost = BUILD_COST * space.size
        if cost > clock.left or clock.out():
            clock.charge(clock.left)
            log.append(f"T<={deadline}: {_out_of(clock)} (model)")
            return "unknown", None
        m = _build(space, objective=obj)
        clock.charge(cost)
        if m.empty:
            log.append(f"T<={deadline}: no path")
            return "infeasible", None
        if hint is not None:
            _hint(m, hint)
        st, solver = _run(m, clock, workers, seed, SOLVER_PARAMETERS)
        log.append(
            f"T<={deadline}{' ' + obj if obj else ''}: {st} "
            f"({solver.deterministic_time:.3f} det s, {space.size} x-vars)"
        )
        if st in ("optimal", "feasible"):
            return st, _extract(m, solver)
        return st, None

    bound = None
    status = "unknown"
    if objective == "latest":
        target = min(horizon, cur_latest - 1) if best is not None else horizon
        while True:
            st, got = attempt(target, None, best)
            if got is not None:
                best = got
                target = max(len(r) - 1 for r in got.values()) - 1
                continue
            if st == "infeasible":
                bound = target + 1
            break
        if best is None:
            status = "infeasible" if bound is not None else "unknown"
            return RepairResult(None, status, bound, clock.spent, states, "; ".join(log))
    latest = max(len(r) - 1 for r in best.values()) if best is not None else horizon
    st, got = attempt(latest, "sum", best)
    if got is not None and (
        best is None or _repair_key(got, freed_l, "sum") <= _repair_key(best, freed_l, "sum")
    ):
        best = got
    if best is None:
        status = st if st in ("infeasible", "unknown") else "unknown"
        return RepairResult(None, status, bound, clock.spent, states, "; ".join(log))
    proven_latest = objective == "sum" or bound is not None and bound >= latest
    status = "optimal" if st == "optimal" and proven_latest else "feasible"
    if _repair_key(best, freed_l, objective) > _repair_key(routes, freed_l, objective):
        best = current  # never worse than what came in (CP-SAT's answer should not be)
    out = dict(routes)
    out.update(best)
    if _global_key(out) > _global_key(routes):
        out = dict(routes)  # nor worse in (latest, droplets at the latest, sum) overall
    return RepairResult(out, status, bound, clock.spent, states, "; ".join(log))
