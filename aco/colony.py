"""The vectorised ant walk shared by IACA, AS and ACS, and their common planner skeleton.

All ants of one iteration move together: each step gathers, for every ant still walking,
the eight candidate cells of its current cell from a neighbour table, masks those in its
tabu list (cells it has visited) or illegal, weighs the rest by ``tau^alpha * eta^beta``
(eq. (3)) and draws one by roulette (or, for ACS, greedily with probability ``q0``).

Trapped ants. An ant whose cell has no allowed neighbour is in a dead end. By default
(``trap="backtrack"``) it steps back to the previous cell of its path; the dead-end cell stays
in its tabu list, so it never re-enters it. This is a depth-first search, so an ant reaches the
goal whenever the goal is reachable, and its path (the stack) stays a simple path. With
``trap="abandon"`` the ant is dropped for the iteration instead (classic AS behaviour). Either
way the ant is counted in ``trapped`` for that iteration.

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

from aco.exact import Unreachable, is_reachable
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
        return [env.cell(i) for i in self.cells[ant, : self.depth[ant]]]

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

    A backtracking ant returns in one step to the deepest cell of its path that still has an
    allowed neighbour: the same outcome as stepping back cell by cell, without the steps.
    """
    if trap not in TRAP_MODES:
        raise ValueError(f"trap must be one of {TRAP_MODES}, not {trap!r}")
    if local_update is not None and (heading_dependent or tau.ndim == 1):
        raise ValueError("the local update needs edge pheromone and a heading-free eta")
    n = env.n_cells
    nbr = env.nbr
    start, goal = env.flat(env.start), env.flat(env.goal)
    weights = edge_weights(tau, eta, nbr, alpha, heading_dependent)
    if not heading_dependent:
        weights = np.repeat(weights, 9, axis=0)  # same row for every previous heading
    maxlen = int((~env.grid).sum()) + 1
    cells = np.zeros((n_ants, maxlen), dtype=np.int64)
    cells[:, 0] = start
    moves = np.full((n_ants, maxlen), -1, dtype=np.int64)
    cells_flat, moves_flat = cells.reshape(-1), moves.reshape(-1)
    visited = np.zeros((n_ants, n + 1), dtype=bool)
    visited[:, n] = True  # the sentinel: illegal moves look like visited cells
    visited[:, start] = True
    vis = visited.reshape(-1)
    depth = np.ones(n_ants, dtype=np.int64)
    arrived = np.zeros(n_ants, dtype=bool)
    trapped = np.zeros(n_ants, dtype=bool)
    lanes8 = np.arange(n_ants) * 8
    # the state of the ants still walking, row by row in step with ``act``
    act = np.arange(n_ants) if start != goal else np.arange(0)
    arrived[:] = start == goal
    pos = np.full(act.size, start, dtype=np.int64)
    ph = pos * 9  # row of ``weights``: cell * 9 + previous label (0 = first step)
    d = np.ones(act.size, dtype=np.int64)
    row = act * (n + 1)  # offset of each ant's row in ``vis``
    base = act * maxlen  # offset of each ant's row in ``cells`` / ``moves``
    plen = np.zeros(act.size)  # length of each walking ant's path so far
    prefix = np.zeros((n_ants, maxlen))  # path length up to each depth (for backtracking)
    prefix_flat = prefix.reshape(-1)
    bounded = bound is not None
    bound = np.inf if bound is None else float(bound)
    # the weights row an ant uses after move k from cell i: nbr[i, k] * 9 + label k + 1
    nbr_ph = nbr * 9 + np.arange(1, 9)[None, :]
    shrink = 1.0 - 1e-12  # keeps the roulette draw strictly below the total (see below)
    limit = max_steps if max_steps is not None else 2 * maxlen + 1
    steps = 0
    while act.size and steps < limit:
        steps += 1
        cand = nbr[pos]
        cand_ph = nbr_ph[pos]
        w = weights[ph]
        np.putmask(w, vis[row[:, None] + cand], 0.0)
        cum = w.cumsum(axis=1)
        total = cum[:, 7]
        if not total.all():
            # dead ends: backtrack to the deepest cell of the path with an open neighbour
            si = np.flatnonzero(total == 0.0)
            sa = act[si]
            trapped[sa] = True
            if trap == "backtrack":
                ds = d[si]
                dm = int(ds.max())
                stacks = cells[sa, :dm]
                open_ = ~vis[row[si][:, None, None] + nbr[stacks]]
                open_ = open_.any(axis=2) & (np.arange(dm)[None, :] < ds[:, None])
                ok = open_.any(axis=1)
                j = dm - 1 - np.argmax(open_[:, ::-1], axis=1)
                back, sb, jb = si[ok], sa[ok], j[ok]
                if back.size:
                    d[back] = jb + 1
                    plen[back] = prefix[sb, jb]
                    pos[back] = cells[sb, jb]
                    ph[back] = pos[back] * 9 + moves[sb, jb] + 1
                    cand[back] = nbr[pos[back]]
                    cand_ph[back] = nbr_ph[pos[back]]
                    wb = weights[ph[back]]
                    np.putmask(wb, vis[row[back][:, None] + cand[back]], 0.0)
                    w[back] = wb
                    cum[back] = wb.cumsum(axis=1)
                    total = cum[:, 7]
                dead = si[~ok]  # an ant back at the start with nothing open: abandoned
            else:
                dead = si
            if dead.size:
                depth[act[dead]] = d[dead]
                keep = np.ones(act.size, dtype=bool)
                keep[dead] = False
                act, pos, ph, d, row, base, plen = (
                    act[keep], pos[keep], ph[keep], d[keep], row[keep], base[keep], plen[keep]
                )
                cand, cand_ph, w, cum, total = (
                    cand[keep], cand_ph[keep], w[keep], cum[keep], total[keep]
                )
                if not act.size:
                    break
        # u < total strictly, so the first cumulative weight above u has a positive weight
        u = rng.uniform(0.0, shrink, act.size)
        u *= total
        k = np.argmax(cum > u[:, None], axis=1)
        if q0 > 0.0:
            greedy = rng.random(act.size) < q0
            k = np.where(greedy, np.argmax(w, axis=1), k)
        pick = lanes8[: act.size] + k
        new = cand.reshape(-1)[pick]
        if local_update is not None:
            xi, tau0 = local_update
            tau[pos, k] = (1.0 - xi) * tau[pos, k] + xi * tau0
            weights[pos * 9 + np.arange(9)[:, None], k] = eta[pos, k] * (
                tau[pos, k] if alpha == 1.0 else tau[pos, k] ** alpha
            )
        at = base + d
        cells_flat[at] = new
        moves_flat[at] = k
        vis[row + new] = True
        d += 1
        pos = new
        ph = cand_ph.reshape(-1)[pick]
        done = new == goal
        if bounded:  # path lengths are only needed for the bound
            plen += STEP_COST[k]
            prefix_flat[at] = plen
            done |= plen > bound
        if done.any():
            fin = act[done]
            arrived[fin] = new[done] == goal
            depth[fin] = d[done]
            go = ~done
            act, pos, ph, d, row, base, plen = (
                act[go], pos[go], ph[go], d[go], row[go], base[go], plen[go]
            )
    depth[act] = d  # ants out of steps: abandoned, their partial paths kept for inspection
    return Walks(cells, moves, depth, arrived, trapped, steps)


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
    ):
        if int(n_ants) < 1 or int(n_iterations) < 1:
            raise ValueError("n_ants and n_iterations must be positive")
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
        return {k: v for k, v in vars(self).items() if not k.startswith("_")}

    # hooks ------------------------------------------------------------------------------
    def _heuristic(self, env: Environment) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _initial_tau(self, env: Environment) -> np.ndarray:
        return np.ones((env.n_cells, 8))

    def _walk_options(self, env: Environment) -> dict:
        return {}

    def _update(self, env, tau, walks, length, turns, score, best) -> None:  # pragma: no cover
        raise NotImplementedError

    # the run ----------------------------------------------------------------------------
    def plan(
        self, grid, start: Cell | None = None, goal: Cell | None = None, seed: int | None = None
    ) -> PlanResult:
        """Run the colony from start to goal (defaults: top-left, bottom-right)."""
        t0 = time.perf_counter()
        env = environment(
            grid, start, goal, corner_cutting=self.corner_cutting, connectivity=self.connectivity
        )
        if not is_reachable(
            env.grid, env.start, env.goal,
            corner_cutting=self.corner_cutting, connectivity=self.connectivity,
        ):
            raise Unreachable(f"goal {env.goal} is unreachable from start {env.start}")
        result = PlanResult(self.name, [], x=self.x, y=self.y, seed=seed, params=self.get_params())
        if env.start == env.goal:  # nothing to search (and S = 0 would break Q / S)
            result.path = [env.start]
            result.elapsed_s = time.perf_counter() - t0
            return result
        rng = np.random.default_rng(seed)
        eta = self._heuristic(env)
        tau = self._initial_tau(env)
        options = self._walk_options(env)
        best = _Best()
        for it in range(1, self.n_iterations + 1):
            walks = walk(
                env, tau, eta, self.n_ants, rng, alpha=self.alpha,
                heading_dependent=self.heading_dependent, trap=self.trap,
                max_steps=self.step_limit(env.grid), bound=self._bound(best), **options,
            )
            length, turns = walks.lengths_and_turns()
            score = self.x * length + self.y * turns
            key = score if self.minimise == "score" else length
            if walks.arrived.any():
                a = int(np.argmin(key))
                if key[a] < best.key - 1e-9:
                    best.key, best.iteration = float(key[a]), it
                    best.path = walks.path(a, env)
                    best.edges = walks.edge_index(np.array([a]))[0]
                    best.length, best.turns, best.score = (
                        float(length[a]), int(turns[a]), float(score[a])
                    )
            self._update(env, tau, walks, length, turns, score, best)
            result.best_length_per_iteration.append(best.length)
            result.best_turns_per_iteration.append(best.turns)
            result.best_score_per_iteration.append(best.score)
            arrived = walks.arrived
            result.iteration_mean_length.append(
                float(length[arrived].mean()) if arrived.any() else float("inf")
            )
            result.trapped_per_iteration.append(int(walks.trapped.sum()))
            result.abandoned_per_iteration.append(int((~arrived).sum()))
        result.path = best.path or []
        result.iterations = self.n_iterations
        result.converged_iteration = best.iteration
        result.elapsed_s = time.perf_counter() - t0
        return result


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
