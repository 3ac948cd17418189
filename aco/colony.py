"""The vectorised ant walk shared by IACA, AS and ACS, and their common planner skeleton.

All ants of one iteration move together. The state of an ant is ``cell * 9 + label`` (the
label of the move that brought it there, 0 at the start), so a step is a fixed sequence of
about fifteen numpy calls on preallocated ``(n_ants, 8)`` buffers: gather the ant's row of
``tau^alpha * eta^beta`` (eq. (3); for IACA its eta row by state times its cell's tau row)
and its cell's row of a static table (indexed by ``state // 9``: the tabu offsets of its eight
neighbours and its next states), mask the
neighbours in its tabu list (a flat ``free`` array indexed ``cell * n_ants + ant``; illegal
moves hit an always-zero sentinel block), draw one by roulette (one cumulative sum, one
comparison with a uniform number scaled by the total, and a popcount of the eight comparison
bytes), and look its next state up (for ACS, with probability ``q0`` the best move instead).
Ants that are done are not compacted out: they are parked in a state whose only move leads
back to itself, so the arrays keep their size and nothing is reallocated. Random numbers
are drawn for up to 256 steps in one call.

Trapped ants. An ant whose cell has no allowed neighbour is in a dead end. By default
(``trap="backtrack"``) it jumps back, in one step, to the deepest cell of its path that still
has an open neighbour; the dead-end cells stay in its tabu list, so it never re-enters them.
This is a depth-first search, so an ant reaches the goal whenever the goal is reachable (and
its step budget lasts), and its path (the stack) stays a simple path. With ``trap="abandon"``
the ant is dropped for the iteration instead (classic AS behaviour). Either way the ant is
counted in ``trapped`` for that iteration. Dead ends, arrivals and the bound are the rare
cases of a step; they are handled per ant, outside the vectorised part.

Ants that cannot arrive. Every 8 steps, an ant whose cell is more moves from the goal (a
breadth-first distance, ignoring its tabu list) than the steps left in the budget is stopped:
it would be abandoned anyway, and since the random numbers are drawn per (step, ant slot),
the other ants' walks do not change. It is counted as abandoned, not as trapped.

>>> import numpy as np
>>> from aco.grid import environment
>>> env = environment(np.zeros((3, 3), dtype=bool))
>>> tau = np.ones((9, 8)); eta = np.ones((9, 8))
>>> w = walk(env, tau, eta, 4, np.random.default_rng(0))
>>> bool(w.arrived.all()), int(w.cells[0, 0]), int(w.cells[0, w.depth[0] - 1])
(True, 0, 8)
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from aco.exact import Unreachable
from aco.grid import SQRT2, STEP_COST, Cell, Environment, environment
from aco.result import PlanResult

TRAP_MODES = ("backtrack", "abandon")


@dataclass
class Walks:
    """The paths of one iteration's ants, as padded arrays.

    ``cells[a, :depth[a]]`` are ant ``a``'s flat cell indices from the start; ``moves[a, t]``
    is the move index ``k`` (0..7, label ``k + 1``) of the step into ``cells[a, t]`` (``-1`` at
    ``t = 0``). ``arrived`` marks ants at the goal; ``trapped`` ants that met a dead end.
    """

    cells: np.ndarray
    moves: np.ndarray
    depth: np.ndarray
    arrived: np.ndarray
    trapped: np.ndarray
    steps: int

    def lengths_and_turns(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-ant path length L and turns T (inf and 0 for ants that did not arrive)."""
        dmax = int(self.depth.max())
        mv = self.moves[:, 1:dmax]
        valid = np.arange(1, dmax)[None, :] < self.depth[:, None]
        diag = (mv % 2 == 1) & valid  # odd move indices are the diagonals
        n_steps = self.depth - 1
        n_diag = diag.sum(axis=1)
        length = (n_steps - n_diag) + n_diag * SQRT2
        turns = ((mv[:, 1:] != mv[:, :-1]) & valid[:, 1:]).sum(axis=1)
        length = np.where(self.arrived, length, np.inf)
        return length, np.where(self.arrived, turns, 0)

    def path(self, ant: int, env: Environment) -> list[Cell]:
        """Ant ``ant``'s path as ``(row, col)`` cells."""
        return _as_cells(env, self.cells[ant, : self.depth[ant]])

    def edge_index(self, ants: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat edge indices ``cell * 8 + k`` of the given ants' steps, and which ant each is."""
        dmax = int(self.depth[ants].max())
        src = self.cells[ants, : dmax - 1]
        mv = self.moves[ants, 1:dmax]
        valid = np.arange(1, dmax)[None, :] < self.depth[ants][:, None]
        owner = np.broadcast_to(np.arange(len(ants))[:, None], src.shape)
        return (src * 8 + mv)[valid], owner[valid]


def edge_weights(
    tau: np.ndarray, eta: np.ndarray, nbr: np.ndarray, alpha: float, heading_dependent: bool
) -> np.ndarray:
    """The numerators of eq. (3), ``tau^alpha * eta^beta``, for every edge (and heading).

    Computed once per iteration (pheromone only changes between iterations, except for ACS's
    local update), so a walk step gathers one row per ant instead of computing products.
    """
    t = tau[nbr] if tau.ndim == 1 else tau
    if alpha != 1.0:
        t = t**alpha
    if heading_dependent:
        n = nbr.shape[0]
        return (eta.reshape(n, 9, 8) * t[:, None, :]).reshape(n * 9, 8)
    return eta * t


_TABLES: dict = {}


def _tables(env: Environment, n_ants: int) -> tuple[np.ndarray, ...]:
    """The walk's static tables for ``env`` and ``n_ants`` ants (cached for the last few).

    States are ``cell * 9 + label`` (label 0 = no previous move, else move ``k + 1``), plus
    the parked state ``Z = n_cells * 9`` of ants that are done; the tables are per *cell*
    (every label of a cell has the same row), indexed by ``state // 9`` (``n_cells`` for Z).
    Row ``c`` of the returned ``(n_cells + 1, 18)`` table is ``tabu[c]`` then ``nxt[c]``;
    the second table returned is ``tabu[:, :8]``, the third the least number of moves from
    each cell to the goal (-1 for Z), the fourth the walk's ``free`` buffer (bool).
    ``nxt[c, k]`` is the state after move ``k`` from cell ``c``: ``GOAL = Z + 1`` into the
    goal, ``DEAD = Z + 2`` for the pseudo-move ``k = 8`` (no allowed move), ``Z`` from ``Z``.
    ``tabu[c]`` holds the offsets into the per-walk ``free`` array (layout ``cell * n_ants +
    ant``, ant added at run time) of the eight neighbours and, in column 8, of the cell itself.
    """
    key = (id(env), n_ants)
    hit = _TABLES.get(key)
    if hit is not None and hit[0] is env:
        return hit[1:]
    n, a = env.n_cells, n_ants
    z = n * 9
    nbr = env.nbr
    goal = env.flat(env.goal)
    table = np.empty((n + 1, 18), dtype=np.int64)  # tabu then nxt: one gather serves both
    table[:n, :8] = nbr * a  # the sentinel cell n maps to an always-zero block
    table[:n, 8] = np.arange(n) * a
    nxt = table[:n, 9:17]
    nxt[:] = nbr * 9 + np.arange(1, 9)[None, :]
    nxt[nbr == goal] = z + 1
    nxt[nbr == n] = z + 2  # illegal: weight 0, never drawn
    table[:n, 17] = z + 2
    table[n, :8] = (n + 1) * a  # parked ants: a block of ones (their one move stays open)
    table[n, 8] = (n + 2) * a  # ... and a scratch block for their "visited" marks
    table[n, 9:] = z
    if len(_TABLES) >= 8:
        _TABLES.clear()
    tabu8 = np.ascontiguousarray(table[:, :8])  # for the backtracking scans
    togo = np.append(moves_to_goal(env), -1)  # parked ants: never doomed
    free = np.ones((n + 3) * a, dtype=bool)  # the tabu buffer, refilled by each walk
    _TABLES[key] = (env, table, tabu8, togo, free)
    return table, tabu8, togo, free


def moves_to_goal(env: Environment) -> np.ndarray:
    """The least number of moves from each cell to the goal (breadth-first search from the
    goal); ``n_cells`` (more than any path has) where the goal is unreachable.

    Legal moves are symmetric (as :func:`aco.grid.distance_field` uses), so the predecessors
    of a cell are its neighbours; each level looks only at the neighbours of the level before,
    so the search is linear in the cells.
    """
    n = env.n_cells
    nbr = env.nbr
    dist = np.full(n + 1, n, dtype=np.int64)
    dist[n] = -1  # the sentinel: never a new cell
    goal = env.flat(env.goal)
    dist[goal] = 0
    frontier = np.array([goal], dtype=np.int64)
    level = 0
    while frontier.size:
        level += 1
        cand = nbr[frontier].ravel()
        cand = np.unique(cand[dist[cand] == n])
        dist[cand] = level
        frontier = cand
    return dist[:n]


def walk(
    env: Environment,
    tau: np.ndarray,
    eta: np.ndarray,
    n_ants: int,
    rng: np.random.Generator,
    *,
    alpha: float = 1.0,
    heading_dependent: bool = False,
    q0: float = 0.0,
    local_update: tuple[float, float] | None = None,
    trap: str = "backtrack",
    max_steps: int | None = None,
    bound: float | None = None,
) -> Walks:
    """Let ``n_ants`` ants walk from ``env.start`` until each arrives or is abandoned.

    ``tau`` is the pheromone, per edge ``(n_cells, 8)`` or per cell ``(n_cells + 1,)`` (the
    extra entry is for the sentinel of :func:`aco.grid.neighbour_table`). ``eta`` is the
    heuristic *already raised to beta*: ``(n_cells, 8)``, or with ``heading_dependent`` a
    ``(n_cells * 9, 8)`` table indexed by ``cell * 9 + previous_label`` (label 0 = first step).
    ``q0 > 0`` turns on ACS's pseudo-random proportional rule; ``local_update=(xi, tau0)``
    applies ACS's local update ``tau <- (1 - xi) tau + xi tau0`` to each edge as it is used
    (edge pheromone, heading-independent eta only). ``tau`` is modified in place only by it.

    ``max_steps`` bounds the number of vectorised steps (moves and backtracks) of the
    iteration; ants still walking then are abandoned (``None``: no bound).

    ``bound``: an ant whose path is already longer than ``bound`` is abandoned (it can no
    longer beat a best-so-far path of length or score ``bound``); ``None``: no bound.

    A trapped ant (no allowed move) spends its step jumping back to the deepest cell of its
    path that still has an allowed neighbour, and draws its next move from there in the next
    step: the same outcome as stepping back cell by cell, in one step. (Before the speed-up
    the jump and the next move shared a step.)

    Roulette: the draw is ``u * total`` with ``u`` uniform in ``[0, 1 - 1e-12)`` and the move
    is the number of cumulative weights ``<= u * total``, the first index whose cumulative
    weight exceeds the draw, as a classic roulette wheel.
    """
    if trap not in TRAP_MODES:
        raise ValueError(f"trap must be one of {TRAP_MODES}, not {trap!r}")
    if local_update is not None and (heading_dependent or tau.ndim == 1):
        raise ValueError("the local update needs edge pheromone and a heading-free eta")
    n, na = env.n_cells, int(n_ants)
    z = n * 9
    goal_state_base = env.flat(env.goal) * 9 + 1  # state of the goal after move k: + k
    start = env.flat(env.start)
    tables = _tables(env, na)
    table, togo, free = tables[0], tables[2], tables[3]
    # heading-dependent eta without a local update (IACA): the walk gathers an ant's eta row
    # and its cell's tau row per step and multiplies them, instead of building the whole
    # (n_cells * 9, 8) table of products every iteration (that was most of an iteration's
    # setup on large maps)
    split = heading_dependent and local_update is None
    if split:
        weights = _padded_eta(eta)
        tau_rows = tau[env.nbr] if tau.ndim == 1 else tau
        if alpha != 1.0:
            tau_rows = tau_rows**alpha
        tau_rows = np.concatenate([tau_rows, np.ones((1, 8))])
    else:
        weights = edge_weights(tau, eta, env.nbr, alpha, heading_dependent)
        if not heading_dependent:
            weights = np.repeat(weights, 9, axis=0)  # same row for every previous heading
        park = np.zeros((1, 8))
        park[0, 0] = 1.0  # a parked ant always "moves" by k = 0 from Z to Z
        weights = np.concatenate([weights, park])
    maxlen = int((~env.grid).sum()) + 1
    limit = max_steps if max_steps is not None else 2 * maxlen + 1
    width = limit + 3  # a parked ant keeps writing one slot further per step
    states = np.zeros((na, width), dtype=np.int64)
    states[:, 0] = start * 9
    sflat = states.reshape(-1)
    free.fill(True)
    free[n * na:(n + 1) * na] = False  # the sentinel: illegal moves look like visited cells
    lanes = np.arange(na)
    lane_col = lanes[:, None]
    base = lanes * width
    depth = np.ones(na, dtype=np.int64)
    arrived = np.zeros(na, dtype=bool)
    trapped = np.zeros(na, dtype=bool)
    alive = np.ones(na, dtype=bool)
    ph = np.full(na, start * 9, dtype=np.int64)
    at = base + 1  # where each ant's next state goes in ``sflat``
    if start == env.flat(env.goal):
        arrived[:] = True
        alive[:] = False
        ph[:] = z
    n_alive = int(alive.sum())
    bounded = bound is not None
    bound = np.inf if bound is None else float(bound)
    cost9 = np.append(STEP_COST, 0.0)  # k = 8 (the dead-end pseudo-move) costs nothing
    plen = np.zeros(na)
    prefix = np.zeros((na, width)) if bounded else None
    pflat = prefix.reshape(-1) if bounded else None
    # preallocated buffers and views: a step is a fixed sequence of numpy calls writing into
    # them (``take`` with mode="clip" writes straight into ``out``; "raise" would buffer)
    w = np.empty((na, 8))
    cum = np.empty((na, 8))
    total = cum[:, 7]
    row = np.empty((na, 18), dtype=np.int64)  # the gathered table rows
    row_flat = row.reshape(-1)
    tb = row[:, :9]
    own = row[:, 8]
    mask = np.empty((na, 9), dtype=bool)
    mask8 = mask[:, :8]
    u = np.empty(na)
    u_col = u[:, None]
    le = np.empty((na, 8), dtype=bool)
    le64 = le.view(np.uint64)  # the 8 comparison bytes of an ant as one word
    kb = np.empty((na, 1), dtype=np.uint8)
    k = kb.reshape(-1)
    lane_nxt = lanes * 18 + 9
    idx = np.empty(na, dtype=np.int64)
    new = np.empty(na, dtype=np.int64)
    chunk = min(limit, 256)
    shrink = 1.0 - 1e-12  # keeps the roulette draw strictly below the total (see below)
    draws = np.empty((0, na))
    greedy = None
    # bound methods and ufuncs: a step is short enough for attribute lookups to show
    maxred, accumulate = np.maximum.reduce, np.add.accumulate
    multiply, less_equal, popcount, add = np.multiply, np.less_equal, np.bitwise_count, np.add
    take_w, take_row, take_free, take_next = weights.take, table.take, free.take, row_flat.take
    cidx = np.empty(na, dtype=np.int64)  # the ants' cells, state // 9 (n_cells for Z)
    floor_divide = np.floor_divide
    if split:
        tw = np.empty((na, 8))
        take_tau = tau_rows.take
    backtrack = trap == "backtrack"
    steps = 0
    while n_alive and steps < limit:
        t = steps % chunk
        if t == 0:  # random numbers for many steps in one call
            draws = rng.random((chunk, na))
            draws *= shrink
            if q0 > 0.0:
                greedy = rng.random((chunk, na)) < q0
        steps += 1
        take_w(ph, 0, w, "clip")
        floor_divide(ph, 9, cidx)
        if split:
            take_tau(cidx, 0, tw, "clip")
            w *= tw
        take_row(cidx, 0, row, "clip")
        tb += lane_col
        free[own] = False  # the ant's own cell joins its tabu list
        take_free(tb, None, mask, "clip")
        w *= mask8
        accumulate(w, 1, None, cum)  # the cumulative weights (cumsum has a Python wrapper)
        multiply(draws[t], total, u)
        # roulette: k = number of cumulative weights <= u < total, so w[k] > 0; an ant with
        # no allowed move has total 0 and gets k = 8, the dead-end pseudo-move
        less_equal(cum, u_col, le)
        popcount(le64, kb)
        if greedy is not None:
            kk = np.where(greedy[t] & (total > 0.0), w.argmax(axis=1), k)
        else:
            kk = k
        add(lane_nxt, kk, idx)
        take_next(idx, None, new, "clip")
        if local_update is not None:
            _local_update(tau, weights, eta, ph, kk, z, alpha, *local_update)
        if bounded:
            plen += cost9[kk]
        if maxred(new) > z or (bounded and maxred(plen) > bound):  # about every other step
            n_alive -= _events(
                new, kk, at, base, states, depth, arrived, trapped, alive, free, tables,
                plen, prefix, bound, z, goal_state_base, backtrack,
            )
        sflat[at] = new
        if bounded:
            pflat[at] = plen
        at += 1
        ph, new = new, ph
        if steps % 8 == 0 and steps < limit:
            # ants that cannot reach the goal in the steps left will be abandoned anyway:
            # stop them now (the other ants' draws do not depend on who is walking)
            doomed = (togo.take(ph // 9) > limit - steps).nonzero()[0]
            if doomed.size:
                depth[doomed] = at[doomed] - base[doomed]
                alive[doomed] = False
                ph[doomed] = z
                plen[doomed] = -np.inf
                n_alive -= int(doomed.size)
    live = np.flatnonzero(alive)  # ants out of steps: abandoned, their partial paths kept
    depth[live] = at[live] - base[live]
    cells, moves = np.divmod(states, 9)
    moves -= 1
    return Walks(cells, moves, depth, arrived, trapped, steps)


_PADDED: dict = {}

_PARK_ROW = np.eye(1, 8)[0]
_PARK_ROW.flags.writeable = False
"""The parked state's heuristic row: a parked ant always "moves" by k = 0 from Z to Z."""


def eta_buffer(rows: int) -> np.ndarray:
    """An uninitialised ``(rows, 8)`` heuristic array whose buffer already holds the parked
    state's row after it, so that :func:`_padded_eta` uses it without a copy."""
    buf = np.empty((rows + 1, 8))
    buf[rows] = _PARK_ROW
    return buf[:rows]


def _padded_eta(eta: np.ndarray) -> np.ndarray:
    """``eta`` with the parked state's row ``[1, 0, ..., 0]`` appended (cached per array; no
    copy when ``eta`` is a view of such a padded buffer without its last row)."""
    base = eta.base
    if (
        isinstance(base, np.ndarray) and base.shape == (eta.shape[0] + 1, 8)
        and base.dtype == eta.dtype and base.flags.c_contiguous and eta.flags.c_contiguous
        and base.ctypes.data == eta.ctypes.data and (base[-1] == _PARK_ROW).all()
    ):
        return base  # eta is already the head of a padded buffer (IACA's heuristic)
    hit = _PADDED.get(id(eta))
    if hit is not None and hit[0] is eta:
        return hit[1]
    out = np.concatenate([eta, _PARK_ROW[None]])
    if len(_PADDED) >= 4:
        _PADDED.clear()
    _PADDED[id(eta)] = (eta, out)
    return out


def _local_update(tau, weights, eta, ph, k, z, alpha, xi, tau0) -> None:
    """ACS's local update on the edges just used (not by parked or trapped ants)."""
    used = (ph < z) & (k < 8)
    pos, kk = ph[used] // 9, k[used].astype(np.int64)
    tau[pos, kk] = (1.0 - xi) * tau[pos, kk] + xi * tau0
    weights[pos * 9 + np.arange(9)[:, None], kk] = eta[pos, kk] * (
        tau[pos, kk] if alpha == 1.0 else tau[pos, kk] ** alpha
    )


def _events(
    new, k, at, base, states, depth, arrived, trapped, alive, free, table,
    plen, prefix, bound, z, goal_state_base, backtrack,
) -> int:
    """The rare cases of a step: arrivals, dead ends, ants over the bound. Returns how many
    ants stopped; edits the state arrays in place (a stopped ant is parked in state Z).

    Usually one or two ants per step, so they are handled one by one with scalar indexing.
    """
    sflat = states.reshape(-1)
    width = states.shape[1]
    tabu8 = table[1]
    stopped = 0
    if prefix is not None:
        ants = ((new > z) | ((plen > bound) & (new < z))).nonzero()[0]
    else:
        ants = (new > z).nonzero()[0]
    for a in ants.tolist():
        s = int(new[a])
        if s == z + 1:  # arrived: record the goal state here, then park the ant
            sflat[at[a]] = goal_state_base + int(k[a])
            at[a] += 1
        elif s == z + 2:  # no allowed move
            trapped[a] = True
            if backtrack:
                # the deepest cell of the path (the stack, less its dead-end top) with an open
                # neighbour: usually one of the last few, so look there first, then at the rest
                b0 = a * width
                top = int(at[a]) - 1 - b0
                stack = sflat[b0:b0 + top]
                j = -1
                for lo, hi in ((max(top - 4, 0), top), (0, max(top - 4, 0))):
                    if hi > lo:
                        rows = tabu8.take(stack[lo:hi] // 9, 0, None, "clip")
                        rows += a
                        nz = free.take(rows.reshape(-1), None, None, "clip").nonzero()[0]
                        if nz.size:  # open (cell, move) pairs; the deepest cell is the last
                            j = lo + int(nz[-1]) // 8
                            break
                if j >= 0:  # resume from depth j: its state is rewritten, the next goes after
                    new[a] = stack[j]
                    at[a] = b0 + j
                    if prefix is not None:
                        plen[a] = prefix[a, j]
                    continue
        else:  # over the bound after this move: keep the move, then stop
            sflat[at[a]] = s
            at[a] += 1
        depth[a] = at[a] - base[a]
        arrived[a] = s == z + 1
        new[a] = z
        alive[a] = False
        plen[a] = -np.inf  # parked ants never trip the bound again
        stopped += 1
    return stopped


def euclid_table(env: Environment) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per edge ``(cell, k)``: ``d_ij`` (1 or sqrt 2), ``d_jg`` and ``d_ig`` (Euclidean).

    Illegal edges get ``d_jg = d_ig = inf``; callers mask them anyway.
    """
    n = env.n_cells
    d_goal = np.append(env.dist_goal, np.inf)  # the sentinel is infinitely far
    d_ij = np.broadcast_to(np.array([1.0, SQRT2] * 4), (n, 8))
    d_jg = d_goal[env.nbr]
    d_ig = np.broadcast_to(env.dist_goal[:, None], (n, 8))
    return d_ij, d_jg, d_ig


class AntPlanner:
    """The skeleton shared by :class:`aco.iaca.IACA`, :class:`aco.baselines.AntSystem` and
    :class:`aco.baselines.AntColonySystem`: parameters in the constructor, ``plan()`` runs.

    Subclasses set :attr:`name` and implement ``_heuristic`` (eta^beta table),
    ``_initial_tau`` and ``_update`` (evaporation, deposit, limits), and say whether the
    best path is the one of least score S (IACA) or least length L (AS, ACS).
    """

    name = "ants"
    heading_dependent = False
    minimise = "length"  # or "score"

    def __init__(
        self,
        *,
        n_ants: int = 50,
        n_iterations: int = 200,
        alpha: float = 1.0,
        beta: float = 6.0,
        rho: float = 0.1,
        Q: float = 10.0,
        x: float = 1.0,
        y: float = 1.0,
        corner_cutting: bool = False,
        connectivity: int = 8,
        trap: str = "backtrack",
        max_steps: int | str | None = "auto",
        prune: bool = False,
        patience: int | None = None,
    ):
        if int(n_ants) < 1 or int(n_iterations) < 1:
            raise ValueError("n_ants and n_iterations must be positive")
        if patience is not None and int(patience) < 1:
            raise ValueError("patience must be a positive integer or None")
        if not 0.0 < rho < 1.0:
            raise ValueError("rho must lie in (0, 1)")
        if trap not in TRAP_MODES:
            raise ValueError(f"trap must be one of {TRAP_MODES}, not {trap!r}")
        self.n_ants = int(n_ants)
        self.n_iterations = int(n_iterations)
        self.alpha = float(alpha)
        self.beta = float(beta)
        self.rho = float(rho)
        self.Q = float(Q)
        self.x = float(x)
        self.y = float(y)
        self.corner_cutting = bool(corner_cutting)
        self.connectivity = int(connectivity)
        self.trap = trap
        if not (max_steps is None or max_steps == "auto" or int(max_steps) >= 1):
            raise ValueError("max_steps must be a positive integer, 'auto' or None")
        self.max_steps = max_steps
        self.prune = bool(prune)
        self.patience = None if patience is None else int(patience)

    def step_limit(self, grid: np.ndarray) -> int | None:
        """The walk's step budget: ``"auto"`` is ``2 * (rows + cols)``, ``None`` unbounded.

        The paper says nothing about ants that wander; with the improved heuristic far from the
        goal (phi close to 1 in every direction, gamma favouring straight on) an unbounded
        backtracking ant can cover most of a 50x50 map, and the slowest ant sets the time of
        an iteration. The budget abandons such ants (they are counted) and keeps an iteration
        at a few hundred vectorised steps.
        """
        if self.max_steps is None:
            return None
        if self.max_steps == "auto":
            return 2 * (grid.shape[0] + grid.shape[1])
        return int(self.max_steps)

    def _bound(self, best) -> float | None:
        """With ``prune``, the length beyond which an ant can no longer beat the best so far.

        For IACA (least S = x L + y T >= x L) that is ``S_best / x``; for AS and ACS
        ``L_best``. Such ants are stopped and count as abandoned. The paper is silent; this is
        the usual bound of ACO codes. Off by default: with IACA's deposit by every ant it
        starves the pheromone (see docs/aco.md); with ``deposit="iteration_best"`` it roughly
        halves the time on 50x50.
        """
        if not self.prune or best.path is None:
            return None
        return best.key / self.x if self.minimise == "score" else best.key

    def get_params(self) -> dict:
        """The constructor parameters (scikit-learn style)."""
        return {
            k: v for k, v in vars(self).items() if not k.startswith("_") and k != "progress"
        }

    # hooks ------------------------------------------------------------------------------
    def _heuristic(self, env: Environment) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _initial_tau(self, env: Environment) -> np.ndarray:
        return np.ones((env.n_cells, 8))

    def _walk_options(self, env: Environment) -> dict:
        return {}

    def _update(self, env, tau, walks, length, turns, score, best, elite=None) -> None:
        """Evaporate and deposit (``elite``: (edges, score) of an improved iteration-best)."""
        raise NotImplementedError  # pragma: no cover

    def _improve_many(self, env: Environment, paths: list[np.ndarray]) -> list | None:
        """An optional local search on the iteration's best paths (flat cells, best first):
        the improved paths, or None = off."""
        return None

    # the run ----------------------------------------------------------------------------
    def plan(
        self, grid, start: Cell | None = None, goal: Cell | None = None, seed: int | None = None
    ) -> PlanResult:
        """Run the colony from start to goal (defaults: top-left, bottom-right)."""
        t0 = time.perf_counter()
        env = environment(
            grid, start, goal, corner_cutting=self.corner_cutting, connectivity=self.connectivity
        )
        if not np.isfinite(env.field[env.flat(env.start)]):  # the distance field, not A*
            raise Unreachable(f"goal {env.goal} is unreachable from start {env.start}")
        result = PlanResult(
            self.name, [], x=self.x, y=self.y, seed=seed, params=self.get_params(),
            preset=getattr(self, "preset", None),
        )
        if env.start == env.goal:  # nothing to search (and S = 0 would break Q / S)
            result.path = [env.start]
            result.stop_reason = "start is the goal"
            result.elapsed_s = time.perf_counter() - t0
            return result
        rng = np.random.default_rng(seed)
        eta = self._heuristic(env)
        tau = self._initial_tau(env)
        options = self._walk_options(env)
        best = _Best()
        result.stop_reason = "n_iterations"
        it = 0
        for it in range(1, self.n_iterations + 1):
            walks = walk(
                env, tau, eta, self.n_ants, rng, alpha=self.alpha,
                heading_dependent=self.heading_dependent, trap=self.trap,
                max_steps=self.step_limit(env.grid), bound=self._bound(best), **options,
            )
            length, turns = walks.lengths_and_turns()
            score = self.x * length + self.y * turns
            key = score if self.minimise == "score" else length
            elite = None
            if walks.arrived.any():
                a = int(np.argmin(key))
                cand_cells = walks.cells[a, : walks.depth[a]]  # (cells) only if it is best
                cand = (float(key[a]), float(length[a]), int(turns[a]), float(score[a]))
                cand_edges = None
                n_ls = min(getattr(self, "ls_ants", 1), int(walks.arrived.sum()))
                ls_ants = np.argsort(key, kind="stable")[:n_ls].tolist()
                improved = self._improve_many(
                    env, [walks.cells[b, : walks.depth[b]] for b in ls_ants]
                )
                for better in improved or ():
                    cells = np.asarray(better, dtype=np.int64)
                    b_len, b_turns, b_edges = _path_stats(env, cells)
                    b_score = self.x * b_len + self.y * b_turns
                    b_key = b_score if self.minimise == "score" else b_len
                    if b_key < cand[0] - 1e-9:
                        cand = (b_key, b_len, b_turns, b_score)
                        cand_cells = cells
                        cand_edges = b_edges
                        elite = (b_edges, b_score)
                if cand[0] < best.key - 1e-9:
                    best.key, best.iteration = cand[0], it
                    best.path = _as_cells(env, cand_cells)
                    best.edges = (
                        cand_edges if cand_edges is not None
                        else walks.edge_index(np.array([a]))[0]
                    )
                    best.length, best.turns, best.score = cand[1], cand[2], cand[3]
            self._update(env, tau, walks, length, turns, score, best, elite)
            result.best_length_per_iteration.append(best.length)
            result.best_turns_per_iteration.append(best.turns)
            result.best_score_per_iteration.append(best.score)
            arrived = walks.arrived
            result.iteration_mean_length.append(
                float(length[arrived].mean()) if arrived.any() else float("inf")
            )
            result.trapped_per_iteration.append(int(walks.trapped.sum()))
            result.abandoned_per_iteration.append(int((~arrived).sum()))
            if self.progress is not None:
                self.progress(it, self.n_iterations, best.score)
            if (
                self.patience is not None and best.path is not None
                and it - best.iteration >= self.patience
            ):
                result.stop_reason = "patience"
                break
        result.path = best.path or []
        result.iterations = it
        result.converged_iteration = best.iteration
        result.elapsed_s = time.perf_counter() - t0
        return result

    progress = None
    """An optional callback ``progress(iteration, n_iterations, best_score)`` per iteration
    (set on the instance; not a parameter: it does not change the result)."""


def _as_cells(env: Environment, flat: np.ndarray) -> list[Cell]:
    """Flat cell indices as ``(row, col)`` tuples of Python ints."""
    r, c = np.divmod(np.asarray(flat, dtype=np.int64), env.grid.shape[1])
    return list(zip(r.tolist(), c.tolist(), strict=True))


def _path_stats(env: Environment, cells: np.ndarray) -> tuple[float, int, np.ndarray]:
    """Length L, turns T and the flat edge indices ``cell * 8 + k`` of a path of flat cells."""
    w = env.grid.shape[1]
    r, c = np.divmod(cells, w)
    dr, dc = r[1:] - r[:-1], c[1:] - c[:-1]
    code = (dr + 1) * 3 + (dc + 1)
    k = _CODE_TO_K[code]
    diag = (dr != 0) & (dc != 0)
    length = float((~diag).sum() + diag.sum() * SQRT2)
    turns = int((k[1:] != k[:-1]).sum())
    return length, turns, cells[:-1] * 8 + k


_CODE_TO_K = np.full(9, -1, dtype=np.int64)
for _k, (_dr, _dc) in enumerate(((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1),
                                 (-1, -1))):
    _CODE_TO_K[(_dr + 1) * 3 + (_dc + 1)] = _k


@dataclass
class _Best:
    """The best-so-far path of a run."""

    key: float = float("inf")
    iteration: int = 0
    path: list | None = None
    edges: np.ndarray | None = None
    length: float = float("inf")
    turns: int = 0
    score: float = float("inf")
