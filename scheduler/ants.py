"""The IACA per-droplet router: an ant colony on the time-expanded graph of one droplet.

The improved ant colony algorithm (IACA) of "Smooth Path Planning of Mobile Robot Based on
Improved Ant Colony Algorithm" searches a static grid. Here the ants walk the time-expanded
graph instead: a state is ``(cell, t)``, a move is one of the four orthogonal steps or a
stall, and a state is open iff the :class:`~scheduler.view.Reservations` allow it and the
cell is passable. All ants of an iteration step in lock-step (every ant is at the same
cycle), so one numpy operation moves the whole colony one cycle.

* Heuristic, eq. (6): ``eta = phi + gamma`` on the five moves. ``phi = d_ig / (d_ij + d_jg)``
  with ``d_ij = 1`` (one cycle, for a step and a stall alike) and ``d`` the *time-to-go*: the
  BFS distance around blockages to the sink (reservations ignored), or, when the goal is a
  net-mate's route, the earliest cycle at which that route can be met. By default ``phi`` is
  raised to the power ``d_ig`` (``direction="power"``, as in :class:`aco.iaca.IACA`): eq.
  (7)'s ratio tends to 1 far from the goal, where it would no longer tell a step towards the
  goal from one away from it. ``gamma`` is the turning term on the 4-connected labels N=1,
  E=3, S=5, W=7.
* The stall keeps the heading (``gamma = 1``) and costs one cycle like a step; its ``eta`` is
  scaled by ``stall_heuristic`` (< 1) so an ant stalls mainly when the way on is closed.
* Window: a forward sweep over the open states (one bit-parallel dilation per cycle) finds
  the earliest cycle ``T*`` any walk reaches the goal, within a window above the lower bound
  ``t0 + d(start)`` that is doubled while the sweep finds no way through; the walk is bounded
  by ``T*``. Lookahead instead of a tabu list (``t`` grows, so states never repeat): an ant
  only enters states from which the goal is reachable by ``T*`` (a backward sweep), so every
  ant arrives at ``T*``, the routes arrive as early as A*'s (``optimal``) and a None proves
  that no route exists by the deadline (``complete``). The sweeps never choose a move; the
  ants choose among the earliest-arrival routes.
* Tables cut to the reach: a walk to a fixed sink by the window's end only visits cells
  ``c`` with ``|c - start| + |c - sink| <= window`` (Manhattan), so the open states, sweeps,
  weights and pheromone cover that box (:func:`_box`), and once ``T*`` is known ``T*``'s; the
  ants' choices are those of the whole chip's tables. A sweep that dies out inside the box
  proves nothing (a walk leaving it might arrive later): the whole chip is swept then. A
  droplet leaving its start module or merging with a mate's route gets whole-chip tables.
* The best route of an iteration is the least (arrival, cells no other route uses, turns).
  Deposit ``Q / (x L + y T)`` (eqs. 8-9), ``L`` the cycles used and ``T`` the turns;
  evaporation ``rho``; MMAS clamp (eq. 10) with ``tau_max = Q / (rho S_best)`` and
  ``tau_min = tau_ratio * tau_max``. A call stops when the best arrival equals the lower
  bound, which on the window ``T*`` the first iteration always reaches: so a call is one
  iteration of ``n_ants`` walks, and the pheromone is never laid (``n_iterations``,
  ``patience`` and the deposit only bound a call that would go on).
* ``greedy_stop`` (off by default): the greedy ant walks alone first and the call ends when
  it reaches ``T*``, which it always does: faster, but then no stochastic ant runs (the
  colony gives fewer used cells; measured in docs/ants.md).
* No clock: the same seed gives the same routes under any load.

Work (``router.work``, :mod:`scheduler.budget` units, ~1 us of the reference machine): per
call 310 (35 when answered from the memo), per lock-step colony step 41 + n_ants / 8, per
step of the greedy ant alone 9, and one per 1000 table cells built (masks, sweeps, distance,
heuristic and pheromone tables; the distance maps and the weights they give are built for the
whole chip, once per sink, the rest on the box a walk can reach). Fitted by weighted
least squares to the CPU time of the calls the prioritised scheduler makes (16 ants) on
protein_1, in-vitro_1, Suite I's 12_12_2, 24_24_1, 24_24_4, 32_32_1, 32_32_4 and 48_48_2 and
dense 32 to 128 chips (``benchmarks/scale.py``) on the project VM (2-core AMD EPYC); the ants'
share of a step and the greedy step come from an earlier fit with 4, 16 and 64 ants and
greedy_stop on and off. ``work / 1e6`` is then about the calls' CPU seconds on every Suite I
file and dense chip of the fit, and less on the assays, whose 3-pin merges' time-to-go maps
cost more than their cells (``benchmarks/calibrate_work.py`` refits and prints the ratios;
``benchmarks/results/calibrate_work.md``).

>>> from dmfb.model import Net, Problem, Subproblem
>>> from scheduler.base import Goal
>>> from scheduler.view import Reservations, TimeExpandedView
>>> sub = Subproblem(1, (), (Net("a", ((0, 0),), (4, 2)),))
>>> view = TimeExpandedView(Problem("p", 6, 6, (sub,), 20), sub)
>>> path = AntRouter(seed=1)(view, Reservations(view), 0, (0, 0), 0, Goal((4, 2)), 20)
>>> len(path) - 1, path[0], path[-1]
(6, (0, 0), (4, 2))
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass

import numpy as np
from numba import njit

from aco.heuristics import TURN_MODES, direction_term, path_score, turning_term
from dmfb.model import Cell
from scheduler.base import Goal
from scheduler.view import Reservations, TimeExpandedView

# Move k: 0 stall, then E, W, N, S in chip coordinates (y grows upwards), as view.STEPS.
_LABEL = np.array([0, 3, 7, 1, 5], dtype=np.int64)
"""Turn label of each step (1..8 clockwise from north, as in :mod:`aco.heuristics`)."""

PHEROMONE_MODES = ("edge", "edge-time")
DIRECTION_MODES = ("power", "paper")

_INF = np.float64(np.inf)

# Work units (scheduler.budget: ~1 us of the reference machine each), calibrated in the
# module docstring.
_W_CALL = 310
"""A call that is not answered from the memo (set-up, seeding, choice of the best ant)."""
_W_MEMO = 35
"""A call answered from the memo."""
_W_STEP = 41
"""One lock-step colony step (numpy on the whole colony) ..."""
_ANTS_PER_UNIT = 8
"""... plus one unit per this many ants."""
_W_GREEDY = 9
"""One step of the greedy ant walking alone."""
_CELLS_PER_UNIT = 1000
"""Table cells built (masks, sweeps, distance and heuristic tables, pheromone) per unit."""


def _pad(a: np.ndarray, value) -> np.ndarray:
    """``a`` with a one-cell border of ``value`` on the two last axes (no bounds checks)."""
    out = np.full(a.shape[:-2] + (a.shape[-2] + 2, a.shape[-1] + 2), value, dtype=a.dtype)
    out[..., 1:-1, 1:-1] = a
    return out


@dataclass
class AntStats:
    """Counters over all calls of one :class:`AntRouter` (for benchmarks and reports)."""

    calls: int = 0
    failures: int = 0
    """Calls that returned None (no ant reached the goal by the deadline)."""
    lower_bound_hits: int = 0
    """Calls whose best arrival equals the unconstrained lower bound (stopped early)."""
    iterations: int = 0
    greedy_best: int = 0
    """Calls whose best route is the greedy ant's first one (the colony found no better)."""
    infeasible: int = 0
    """Failures the sweeps proved: no sequence of open states reaches the goal in time."""
    improved: int = 0
    """Calls where the stochastic ants improved on the greedy ant's arrival or found one."""
    cached: int = 0
    """Calls answered from the memo (the same state asked again)."""
    colony_steps: int = 0
    """Lock-step colony steps (one numpy step moves every ant one cycle)."""
    greedy_steps: int = 0
    """Steps of the greedy ant walking alone (``greedy_stop``)."""
    sweep_cycles: int = 0
    """Cycles of the forward and backward sweeps (one bit-parallel dilation each)."""
    cells: int = 0
    """Cells of the per-call tables built (masks, sweeps, time-to-go maps)."""


def _check_params(p: dict) -> None:
    """Raise ``ValueError`` naming the first bad constructor parameter in ``p``."""
    for name in ("n_ants", "n_iterations", "patience"):
        v = p[name]
        if isinstance(v, bool) or not isinstance(v, int | float) or int(v) != v or v < 1:
            raise ValueError(f"{name} must be a positive integer, not {v!r}")
    for name, allowed in (
        ("turn_mode", TURN_MODES), ("direction", DIRECTION_MODES), ("pheromone", PHEROMONE_MODES)
    ):
        if p[name] not in allowed:
            raise ValueError(f"{name} must be one of {allowed}, not {p[name]!r}")
    if not 0.0 < float(p["tau_ratio"]) < 1.0:
        raise ValueError(f"tau_ratio (tau_min / tau_max) must lie in (0, 1), not {p['tau_ratio']}")
    if not 0.0 < float(p["rho"]) <= 1.0:
        raise ValueError(f"rho must lie in (0, 1], not {p['rho']}")


class AntRouter:
    """IACA on the time-expanded graph of one droplet; implements ``DropletRouter``.

    Parameters (keyword-only, the names of :class:`aco.iaca.IACA` where they mean the same;
    defaults in brackets, ``docs/ants.md`` has the measurements behind them):

    * ``n_ants`` [16], ``n_iterations`` [12]: colony size and the most iterations per call.
    * ``alpha`` [1], ``beta`` [6], ``rho`` [0.1], ``Q`` [10], ``x`` [1], ``y`` [1]: the paper's
      pheromone/heuristic exponents, evaporation, deposit strength and eq. (9) weights.
    * ``turn_mode`` ['circular']: eq. (7) by turning angle; 'paper' is the formula as printed
      (which scores a left turn from north, labels 1 -> 7, as 1/4 but a right turn as 3/4).
    * ``direction`` ['power']: ``phi ** d_ig``; 'paper': eq. (7)'s ratio as printed.
    * ``pheromone`` ['edge']: trails per directed edge of the chip, (cell, move), shared by
      all cycles; or 'edge-time': per (cycle, cell, move), the edges of the time-expanded
      graph.
    * ``tau_ratio`` [0.05]: MMAS ``tau_min / tau_max``, in (0, 1).
    * ``stall_heuristic`` [0.6]: factor on a stall's ``eta``. ``reuse`` [1.25]: factor on the
      ``eta`` of a step onto a cell another route (or a pin) already uses, for fewer cells.
    * ``greedy_ant`` [True]: ant 0 of the first iteration takes the best-weighted move each
      cycle instead of sampling it (ACS's pseudo-random rule with q0 = 1).
    * ``greedy_stop`` [False]: the greedy ant walks alone first (a scalar walk); it always
      reaches the window's end, so the call ends there without the stochastic ants.
    * ``patience`` [3]: stop after this many iterations without a better route (with the
      iteration cap, the only bound on a call: no clock is read).
    * ``seed`` [0]: the calls' generators are seeded from it and the call's state (None: not
      reproducible).

    The colony stops when its best arrival equals the lower bound, which with the window cut
    to the earliest arrival is the first iteration's. A None means no route exists by the
    deadline (``stats.failures`` counts these, ``stats.infeasible`` those the sweeps proved).
    Bad values raise ``ValueError`` naming the parameter.
    """

    name = "iaca"

    complete = True
    """The lookahead keeps every ant on states from which the goal is reachable in time, so a
    None means no route exists by the deadline (the scheduler need not try start stalls)."""

    optimal = True
    """The window ends at the earliest cycle any walk over open states reaches the goal, and
    the lookahead makes every ant arrive there: each route arrives as early as the
    reservations allow (its cells are the colony's choice)."""

    def __init__(
        self,
        *,
        n_ants: int = 16,
        n_iterations: int = 12,
        alpha: float = 1.0,
        beta: float = 6.0,
        rho: float = 0.1,
        Q: float = 10.0,
        x: float = 1.0,
        y: float = 1.0,
        turn_mode: str = "circular",
        direction: str = "power",
        pheromone: str = "edge",
        tau_ratio: float = 0.05,
        stall_heuristic: float = 0.6,
        reuse: float = 1.25,
        greedy_ant: bool = True,
        greedy_stop: bool = False,
        patience: int = 3,
        seed: int | None = 0,
    ):
        _check_params(locals())
        self.n_ants = int(n_ants)
        self.n_iterations = int(n_iterations)
        self.alpha = float(alpha)
        self.beta = float(beta)
        self.rho = float(rho)
        self.Q = float(Q)
        self.x = float(x)
        self.y = float(y)
        self.turn_mode = turn_mode
        self.direction = direction
        self.pheromone = pheromone
        self.tau_ratio = float(tau_ratio)
        self.stall_heuristic = float(stall_heuristic)
        self.reuse = float(reuse)
        self.greedy_ant = bool(greedy_ant)
        self.greedy_stop = bool(greedy_stop)
        self.patience = int(patience)
        self.seed = seed
        self.stats = AntStats()
        self.work = 0
        """Work of all calls so far, in :mod:`scheduler.budget` units (module doc)."""
        # gamma[h, k]: turning term of move k after heading h (the last step's move index,
        # 0 = none yet); a stall keeps the heading, so it never turns.
        gamma = turning_term(_LABEL[:, None], _LABEL[None, :], turn_mode)
        gamma[:, 0] = 1.0
        self._gamma = gamma
        self._dist_cache: dict = {}
        self._w_cache: dict = {}
        self._memo: dict = {}

    def get_params(self) -> dict:
        """The constructor parameters (scikit-learn style)."""
        return {n: getattr(self, n) for n in inspect.signature(AntRouter).parameters}

    def _counts(self) -> tuple[int, int, int, int]:
        st = self.stats
        return (st.colony_steps, st.greedy_steps, st.sweep_cycles, st.cells)

    def _units(self, before: tuple[int, int, int, int]) -> int:
        """Work units of the counts added since ``before`` (the calibration: module doc)."""
        steps, greedy, _, cells = (
            a - b for a, b in zip(self._counts(), before, strict=True)
        )
        return (
            _W_CALL
            + steps * _W_STEP
            + steps * self.n_ants // _ANTS_PER_UNIT
            + greedy * _W_GREEDY
            + cells // _CELLS_PER_UNIT
        )

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"AntRouter({args})"

    # -- distances -----------------------------------------------------------------------

    def _distances(self, view: TimeExpandedView, free: np.ndarray, cell: Cell) -> np.ndarray:
        """BFS time-to-go map to ``cell`` on ``free`` (cached by free mask and cell)."""
        ck = (free.shape, free.tobytes(), cell)
        dist = self._dist_cache.get(ck)
        if dist is None:
            if len(self._dist_cache) > 512:
                self._dist_cache.clear()
            ok = free.reshape(-1).copy()
            ok[cell[0] * view.height + cell[1]] = True  # a merge cell may lie in a module
            flat = np.array(view.bfs(ok, None, cell[0] * view.height + cell[1]), dtype=float)
            dist = np.where(flat < 0, _INF, flat).reshape(free.shape)
            self.stats.cells += 4 * free.size
            self._dist_cache[ck] = dist
        return dist

    def _time_to_go(self, view, free, goal: Goal, t0: int, bound: int) -> np.ndarray:
        """``H[t - t0, x, y]``: a lower bound on the cycles from ``(x, y)`` at ``t`` to the goal.

        For a sink it is the BFS distance (the same for every cycle). For a merge with a
        mate's route ``f`` it is ``min {t' - t : t' >= t, dist(f[t'], (x, y)) <= t' - t}``,
        the earliest interception, with the mate parked at ``f[-1]`` after its route.
        """
        if goal.follow is None:
            return self._distances(view, free, goal.cell)[None]
        follow = goal.follow
        last = len(follow) - 1
        d_last = self._distances(view, free, follow[last])
        out = np.empty((bound - t0 + 1, view.width, view.height))
        for t in range(t0, bound + 1):
            best = np.maximum(d_last, max(last - t, 0))
            worst = best[np.isfinite(best)].max(initial=0.0)
            for tp in range(t, min(last, bound + 1)):
                k = tp - t
                if k >= worst:  # no cell can meet the mate sooner than this
                    break
                dk = self._distances(view, free, follow[tp])
                best = np.where(dk <= k, np.minimum(best, k), best)
                self.stats.cells += dk.size
            out[t - t0] = best
        return out

    # -- the router ----------------------------------------------------------------------

    def __call__(
        self,
        view: TimeExpandedView,
        res: Reservations,
        d: int,
        start: Cell,
        t0: int,
        goal: Goal,
        deadline: int,
    ) -> list[Cell] | None:
        """Route droplet ``d`` from ``(start, t0)`` to ``goal`` by ``deadline``, or None."""
        self.stats.calls += 1
        start, t0, deadline = tuple(start), int(t0), int(deadline)
        # A call is a pure function of its state (the seed comes from it too), and the
        # scheduler's restarts repeat many states: answer those from a memo.
        parked = res.parked
        key = (
            view.problem.name, view.sub.index, view.horizon, view.blocked.tobytes(),
            d, start, t0, goal, deadline,
            tuple(sorted((j, tuple(r), parked[j]) for j, r in res.routes.items())),
        )
        if key in self._memo:
            self.stats.cached += 1
            path = self._memo[key]
            self.work += _W_MEMO
        else:
            before = self._counts()
            path = self._route(view, res, d, start, t0, goal, deadline)
            self.work += self._units(before)
            if len(self._memo) >= 4096:
                self._memo.clear()
            self._memo[key] = path
        if path is None:
            self.stats.failures += 1
            return None
        return list(path)

    def _rng(self, view: TimeExpandedView, res: Reservations, d: int, start: Cell, t0: int):
        # Seeded from the call's own data, not a running stream, so a subproblem gets the same
        # routes whichever process routes it and whatever was routed before it. (A tuple of
        # ints hashes the same in every Python process.)
        if self.seed is None:
            return np.random.default_rng()
        held = sum(len(r) * (j + 1) for j, r in res.routes.items())
        key = hash((int(self.seed), view.sub.index, d, t0, *start, len(res.routes), held))
        return np.random.Generator(np.random.PCG64(key & 0x7FFF_FFFF_FFFF_FFFF))

    def _route(self, view, res, d, start, t0, goal, deadline) -> list[Cell] | None:
        if goal.reached(res, d, start, t0):
            return [start]
        # The view's horizon caps the search (the suites' nominal bounds of 500-2000 cycles
        # would only let lost ants walk longer).
        cap = min(int(deadline), max(view.horizon, t0 + 1))
        if cap <= t0:
            return None
        col = self._window(view, res, d, start, t0, goal, cap)
        if col is None:
            return None
        known = col.crop(_known_cells(view, res))
        if self.reuse != 1.0 and col.W is not None:
            # Steps onto cells already used cost no new cell: their eta is scaled by reuse.
            cand = np.clip(np.arange(col.n_cells)[:, None] + col.off, 0, col.n_cells - 1)
            bonus = np.where(known[cand], self.reuse**self.beta, 1.0)
            bonus[:, 0] = 1.0
            col.W = col.W * bonus
        best, greedy_key = self._iterate(col, known, self._rng(view, res, d, start, t0))
        if best is None:
            return None
        if greedy_key is not None and best[0] == greedy_key:
            self.stats.greedy_best += 1
        elif greedy_key is None or best[0][0] < greedy_key[0]:
            self.stats.improved += 1
        return [col.cell(i) for i in best[1]]

    def _window(self, view, res, d, start, t0, goal, cap) -> _Colony | None:
        """The colony's tables on the window ``t0..T*``, ``T*`` the earliest arrival (module
        doc), or None if no walk reaches the goal by ``cap``."""
        smask = view.start_block(d)
        free = ~view.blocked
        H = self._time_to_go(view, free if smask is None else free | smask, goal, t0, cap)
        lb = t0 + H[0][start]
        if not np.isfinite(lb) or lb > cap:
            return None
        lb = int(lb)
        # Search a window of cycles first, doubled while the forward sweep finds no way
        # through it: short windows keep the sweeps small.
        bound = min(cap, lb + max(4, (lb - t0) // 2))
        while True:
            hb = H if H.shape[0] == 1 else H[: bound - t0 + 1]
            box = _box(view, start, goal, t0, bound) if smask is None else None
            col = _Colony(self, view, res, d, start, t0, goal, bound, hb, smask, free, box)
            # The earliest cycle any ant can arrive at (a forward sweep over the open states):
            # the window shrinks to it, so the lookahead keeps every ant on states of
            # earliest-arrival routes and the colony chooses among those.
            first = col.earliest()
            if first == -1 and box is not None:
                # Died out inside the box: a walk leaving it might still arrive later,
                # so only the whole chip can prove that none ever does.
                box = None
                col = _Colony(self, view, res, d, start, t0, goal, bound, hb, smask, free)
                first = col.earliest()
            if first is not None and first >= 0:
                tight = None if box is None else _box(view, start, goal, t0, t0 + first)
                if tight is not None and tight != box:
                    # The walks end at T*: their box is the tighter one of that window.
                    col = _Colony(self, view, res, d, start, t0, goal, t0 + first, hb,
                                  smask, free, tight)
                col.bound = t0 + first
                return col
            if first == -1 or bound >= cap:
                self.stats.infeasible += 1
                return None
            bound = min(cap, t0 + 2 * (bound - t0))

    def _iterate(self, col: _Colony, known: np.ndarray, rng) -> tuple:
        """The colony's iterations on ``col``'s window: ``(best, greedy_key)``, ``best`` the
        ``(key, flat path)`` of the least (arrival, new cells, turns), or None."""
        t0, lb = col.t0, col.bound
        bound = lb
        tau = None  # uniform until the first deposit
        tau_max = self.Q / (self.rho * path_score(max(lb - t0, 1), 0, self.x, self.y))
        best = greedy_key = None
        stale = 0
        for it in range(self.n_iterations):
            self.stats.iterations += 1
            greedy = self.greedy_ant and it == 0
            if greedy and self.greedy_stop:
                # The greedy ant walks alone first (a scalar walk, far cheaper than a
                # lock-step colony step); it reaches the window's end, and the call ends.
                walked = col.walk_greedy(bound)
                if walked is not None and t0 + walked[2].shape[0] <= lb:
                    _, paths, moves = walked
                    greedy_key = (t0 + moves.shape[0], int(_new_cells(paths, known)[0]),
                                  int(_turns(moves)[0]))
                    self.stats.lower_bound_hits += 1
                    return (greedy_key, paths[:, 0].copy()), greedy_key
            walked = col.walk(bound, tau, rng, greedy)
            improved = False
            if walked is not None:
                ants, paths, moves = walked
                arrival = t0 + moves.shape[0]
                new_cells = _new_cells(paths, known)
                turns = _turns(moves)
                a = np.lexsort((turns, new_cells))[0]
                key = (arrival, int(new_cells[a]), int(turns[a]))
                if greedy and ants[0] == 0:
                    greedy_key = (arrival, int(new_cells[0]), int(turns[0]))
                if best is None or key < best[0]:
                    best = (key, paths[:, a].copy())
                    improved = True
                bound = min(bound, best[0][0])
                tau_max = self.Q / (
                    self.rho * path_score(best[0][0] - t0, best[0][2], self.x, self.y)
                )
            if best is not None and best[0][0] <= lb:
                self.stats.lower_bound_hits += 1
                break
            stale = 0 if improved else stale + 1
            if stale >= self.patience:
                break
            tau = self._deposit(tau, walked, turns if walked else None, col, t0, bound, tau_max)
        return best, greedy_key

    def _deposit(self, tau, walked, turns, col, t0, bound, tau_max):
        """Evaporate, add ``Q / (x L + y T)`` along each arrived ant's moves, clamp (MMAS)."""
        tau_min = tau_max * self.tau_ratio
        if tau is None:
            n = col.n_cells
            shape = (n, 5) if self.pheromone == "edge" else (bound - t0 + 1, n, 5)
            tau = np.full(shape, tau_max)
        else:
            tau *= 1.0 - self.rho
        if walked is not None:
            _, paths, moves = walked
            amount = self.Q / path_score(moves.shape[0], turns, self.x, self.y)
            amounts = np.broadcast_to(amount[None, :], moves.shape)
            if self.pheromone == "edge":
                np.add.at(tau, (paths[:-1], moves), amounts)
            else:
                steps = np.broadcast_to(np.arange(moves.shape[0])[:, None], moves.shape)
                keep = steps < tau.shape[0]
                np.add.at(tau, (steps[keep], paths[:-1][keep], moves[keep]), amounts[keep])
        np.clip(tau, tau_min, tau_max, out=tau)
        self.stats.cells += 2 * tau.size
        return tau


_NO_BLOCK = np.zeros((0, 0), dtype=np.bool_)
_NO_INSIDE = np.zeros(0, dtype=np.bool_)
_NO_TAU = np.ones((1, 1, 5))


@njit(cache=True, nogil=True)
def _power(x, alpha):  # pragma: no cover - compiled (the tests run it)
    """``x ** alpha`` as numpy's ``power`` computes it: its exponents 1, 2, 0.5, -1 and 0 by
    their own operations (``pow`` differs from them in the last bit), others by ``pow``."""
    if alpha == 1.0:
        return x
    if alpha == 2.0:
        return x * x
    if alpha == 0.5:
        return np.sqrt(x)
    if alpha == -1.0:
        return 1.0 / x
    if alpha == 0.0:
        return 1.0
    return x**alpha


@njit(cache=True, nogil=True)
def _lockstep(open_, block_open, inside, W, tau, has_tau, alpha, start, off, rand, greedy):
    """:meth:`_Colony.walk` with the static heuristic's weights ``W[heading, cell, move]``,
    compiled: ``(hist_pos, hist_k)`` of every ant. Each ant draws its move by roulette over
    ``W x open x tau^alpha`` (the greedy ant 0 takes the best); one with no open move dies,
    parked on padding cell 0. ``tau`` is ``(cycles, cells, 5)`` (one cycle: per edge)."""
    steps, m = rand.shape
    pos = np.full(m, start, dtype=np.int64)
    heading = np.zeros(m, dtype=np.int64)
    hist_pos = np.empty((steps + 1, m), dtype=np.int64)
    hist_k = np.empty((steps, m), dtype=np.int64)
    hist_pos[0] = pos
    weight = np.empty(5)
    cum = np.empty(5)
    blocks = block_open.shape[0] > 0
    last_tau = tau.shape[0] - 1
    for s in range(steps):
        st = min(s, last_tau)
        for a in range(m):
            p, hd = pos[a], heading[a]
            total = 0.0
            for j in range(5):
                c = p + off[j]
                ok = open_[s + 1, c]
                if blocks and not ok:
                    ok = block_open[s + 1, c] and inside[p]
                w = W[hd, p, j] * (1.0 if ok else 0.0)
                if has_tau:
                    w = w * _power(tau[st, p, j], alpha)
                weight[j] = w
                total = w if j == 0 else total + w
                cum[j] = total
            thr = rand[s, a] * total
            k = 0
            for j in range(5):
                if cum[j] <= thr:
                    k += 1
            if greedy and a == 0 and total > 0:
                k = int(np.argmax(weight))
            if total <= 0:
                pos[a] = 0  # no open move: dead, on padding cell 0
            elif k < 5:
                pos[a] = p + off[k]
            if 1 <= k <= 4:
                heading[a] = k
            hist_pos[s + 1, a] = pos[a]
            hist_k[s, a] = k
    return hist_pos, hist_k


def _new_cells(paths: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Per ant (column): distinct cells of its path that no reserved route or pin uses."""
    srt = np.sort(paths, axis=0)
    first = np.ones(srt.shape, dtype=bool)
    first[1:] = srt[1:] != srt[:-1]
    return (first & ~known[srt]).sum(axis=0)


def _known_cells(view: TimeExpandedView, res: Reservations) -> np.ndarray:
    """Padded mask of the cells that do not count as new: reserved routes' cells, pins (a
    hold's one cell is a source, so the routes' used counts tell the rest)."""
    known = np.zeros((view.width + 2, view.height + 2), dtype=bool)
    np.logical_or(res.used_counts > 0, view.pin_mask(), out=known[1:-1, 1:-1])
    return known


def _box(
    view: TimeExpandedView, start: Cell, goal: Goal, t0: int, bound: int
) -> tuple[int, int, int, int] | None:
    """The cells ``(x0, x1, y0, y1)`` a walk from ``(start, t0)`` to a fixed sink by
    ``bound`` can visit, or None for the whole chip (a merge with a mate's route).

    Such a walk's cells ``c`` have ``|c - start| + |c - sink| <= bound - t0`` (Manhattan
    distances), so they lie in the two pins' bounding box widened by half the slack.
    """
    if goal.follow is not None:
        return None
    (sx, sy), (gx, gy) = start, goal.cell
    m = max(0, (bound - t0 - abs(sx - gx) - abs(sy - gy)) // 2)
    x0, x1 = max(0, min(sx, gx) - m), min(view.width - 1, max(sx, gx) + m)
    y0, y1 = max(0, min(sy, gy) - m), min(view.height - 1, max(sy, gy) + m)
    if x0 == 0 and y0 == 0 and x1 == view.width - 1 and y1 == view.height - 1:
        return None
    return x0, x1, y0, y1


def _turns(moves: np.ndarray) -> np.ndarray:
    """Per ant (column): heading changes of its moves (0 stall, 1..4 steps); stalls keep it."""
    steps = np.arange(moves.shape[0])[:, None]
    last = np.maximum.accumulate(np.where(moves > 0, steps, -1), axis=0)
    heading = np.where(last >= 0, np.take_along_axis(moves, np.maximum(last, 0), axis=0), 0)
    prev = np.zeros_like(heading)
    prev[1:] = heading[:-1]
    return ((moves > 0) & (prev > 0) & (moves != prev)).sum(axis=0)


class _Colony:
    """The per-call tables of one droplet's search, on a flat padded grid.

    The grid is the chip or, with ``box`` (see :func:`_box`), the cells a walk can visit by
    ``bound``: cell ``(x, y)`` is index ``(x - x0 + 1) * (h + 2) + (y - y0 + 1)``; the one-cell
    border is never open, so neighbour lookups need no bounds checks. A walk keeps inside the
    box, so the tables, the sweeps' answers within the window and every ant's choices are
    those of the whole chip.
    """

    def __init__(self, router, view, res, d, start, t0, goal, bound, H, smask, free, box=None):
        self.r = router
        if box is None:
            self.x0 = self.y0 = 0
            w, h = view.width, view.height
        else:
            self.x0, self.y0 = box[0], box[2]
            w, h = box[1] - box[0] + 1, box[3] - box[2] + 1
        crop = (slice(self.x0, self.x0 + w), slice(self.y0, self.y0 + h))
        self._crop = crop
        self.h2 = h + 2
        self.n_cells = (w + 2) * (h + 2)
        self.off = np.array([0, self.h2, -self.h2, 1, -1], dtype=np.int64)  # stall E W N S
        self.t0 = t0
        self.bound = bound
        """The window's last cycle; :meth:`AntRouter._window` cuts it to the earliest arrival."""
        self.start = self.flat(start)
        cycles = np.minimum(np.arange(t0, bound + 1), res.cycles - 1)
        n = bound - t0 + 1
        if smask is None and bound < res.cycles:
            # The common case built in place: the window's masks written straight into the
            # padded table (a big chip's temporaries cost more than the sweeps using them).
            opened = np.zeros((n, w + 2, h + 2), dtype=bool)
            inner = opened[:, 1:-1, 1:-1]
            res.allowed_into(d, t0, bound + 1, inner, crop)  # exemptions included
            allowed = None
            inner &= free[crop][None]
            self.open = opened.reshape(n, -1)
        else:
            allowed = res.allowed_at(d, cycles)[(slice(None), *crop)]  # exemptions included
            self.open = _pad(allowed & free[crop][None], False).reshape(n, -1)
        router.stats.cells += self.open.size
        if smask is None:
            self.block_open = self.inside = None
        else:
            self.block_open = _pad(allowed & smask[None], False).reshape(n, -1)
            self.inside = _pad(smask, False).reshape(-1)
        self.H = _pad(H[(slice(None), *crop)], _INF).reshape(H.shape[0], -1)
        self.static_h = H.shape[0] == 1
        self.sink = self.flat(goal.cell)
        if goal.follow is None:
            sx, sy = goal.cell
            if not goal.park:
                self.goal_open = (allowed[:, sx - self.x0, sy - self.y0].copy()
                                  if allowed is not None
                                  else res.allowed_column(d, goal.cell)[cycles])
            else:
                self.goal_open = res.park_column(d, goal.cell)[cycles]
            self.target = np.full(n, self.sink, dtype=np.int64)
            self.sink_open = self.goal_open
        else:
            self.target = np.array([self.flat(goal.target(t)) for t in range(t0, bound + 1)])
            self.goal_open = np.ones(n, dtype=bool)
            self.sink_open = self.target == self.sink
        if start != goal.cell:
            # A droplet may enter its sink only to stay (the validator's left-sink rule).
            self.open[~self.sink_open, self.sink] = False
        self._masks = None
        self.col_factor = np.array([router.stall_heuristic**router.beta, 1, 1, 1, 1])
        self.gamma = router._gamma
        self.W = None
        if self.static_h:
            # Heuristic weights eta^beta per (heading, cell, move): one lookup per step. They
            # depend on the distance map only, so the whole chip's are cached by it and cut.
            self.W = self._weights(view, H[0])
            if box is not None:
                px = np.arange(w + 2)[:, None] + self.x0
                py = np.arange(h + 2)[None, :] + self.y0
                self.W = self.W[:, (px * (view.height + 2) + py).reshape(-1)]
                router.stats.cells += self.W.size
        last = res.cycles - 1 if goal.follow is None else max(res.cycles, len(goal.follow)) - 1
        self.static_from = max(0, last - t0)
        """From this step on the open states and the goal no longer change."""

    def _weights(self, view: TimeExpandedView, dist: np.ndarray) -> np.ndarray:
        """``eta^beta`` per (heading, flat padded cell of the chip, move) for the time-to-go
        map ``dist`` (cached by it)."""
        router = self.r
        hs = _pad(dist, _INF).reshape(-1)
        h2 = view.height + 2
        wk = (h2, hs.tobytes())
        W = router._w_cache.get(wk)
        if W is None:
            off = np.array([0, h2, -h2, 1, -1], dtype=np.int64)
            cand = np.clip(np.arange(hs.size)[:, None] + off, 0, hs.size - 1)
            W = self._eta_beta(hs[:, None], hs[cand]) ** router.beta * self.col_factor
            router.stats.cells += 25 * W.size
            if len(router._w_cache) > 256:
                router._w_cache.clear()
            router._w_cache[wk] = W
        return W

    def flat(self, cell: Cell) -> int:
        """The flat padded index of ``cell``."""
        return (cell[0] - self.x0 + 1) * self.h2 + cell[1] - self.y0 + 1

    def cell(self, i: int) -> Cell:
        """The cell of flat padded index ``i``."""
        return (int(i) // self.h2 - 1 + self.x0, int(i) % self.h2 - 1 + self.y0)

    def crop(self, padded: np.ndarray) -> np.ndarray:
        """The flat table of this grid cut from a padded table of the whole chip."""
        x, y = self._crop
        return padded[x.start : x.stop + 2, y.start : y.stop + 2].reshape(-1)

    def earliest(self) -> int | None:
        """The fewest cycles after ``t0`` in which a walk over open states reaches the goal
        within the colony's window (a forward sweep, one dilation per cycle); None if none
        does within it, -1 if none ever can (the reachable set died out or stopped changing
        after the reservations' and the mate's last cycle)."""
        # Bit-parallel: a cycle's states as one Python int (bit i = flat cell i), so a
        # dilation is five shifts and ors; the padded border is never open, so nothing wraps.
        h2 = self.h2
        pk = np.packbits(self.open, axis=1, bitorder="little")
        bk = None
        if self.block_open is not None:
            bk = np.packbits(self.block_open, axis=1, bitorder="little")
            ins = int.from_bytes(np.packbits(self.inside, bitorder="little").tobytes(), "little")
        goal_open = self.goal_open.tolist()
        target = self.target.tolist()
        cur = 1 << self.start
        st = self.r.stats
        for s in range(1, pk.shape[0]):
            st.sweep_cycles += 1
            st.cells += self.n_cells
            nxt = (cur | cur << h2 | cur >> h2 | cur << 1 | cur >> 1) & int.from_bytes(
                pk[s].tobytes(), "little"
            )
            if bk is not None:
                ib = cur & ins
                if ib:
                    # Inside its start block a droplet may step to a free or a block cell.
                    nxt |= (ib | ib << h2 | ib >> h2 | ib << 1 | ib >> 1) & int.from_bytes(
                        bk[s].tobytes(), "little"
                    )
            if goal_open[s] and nxt >> target[s] & 1:
                return s
            if not nxt:
                return -1
            if s > self.static_from and nxt == cur:
                return -1  # a fixed point of cycles that no longer change: never
            cur = nxt
        return None

    def masks(self, bound: int) -> tuple[np.ndarray, np.ndarray | None]:
        """The open states (free cells, start-block cells) an ant may enter, for ``bound``.

        The lookahead: open and co-reachable, i.e. some sequence of open states leads from it
        to the goal by ``bound`` (a backward sweep, one dilation per cycle); an ant then never
        walks into a dead end.
        """
        if self._masks is not None and self._masks[0] == bound:
            return self._masks[1], self._masks[2]
        open_, block_open = self._coreach(bound - self.t0 + 1)
        self._masks = (bound, open_, block_open)
        return open_, block_open

    def _coreach(self, steps: int) -> tuple[np.ndarray, np.ndarray | None]:
        # Bit-parallel as in :meth:`earliest`: one Python int per cycle, unpacked at the end.
        h2, n = self.h2, self.n_cells
        nbytes = (n + 7) // 8

        def ints(a: np.ndarray) -> list[int]:
            pk = np.packbits(a[:steps], axis=1, bitorder="little")
            return [int.from_bytes(row.tobytes(), "little") for row in pk]

        def unpack(rows: list[int]) -> np.ndarray:
            raw = b"".join(r.to_bytes(nbytes, "little") for r in rows)
            flat = np.frombuffer(raw, dtype=np.uint8).reshape(steps, nbytes)
            # 0/1 bytes read as bools: no copy of a table of steps x cells.
            return np.unpackbits(flat, axis=1, count=n, bitorder="little").view(bool)

        opens = ints(self.open)
        blocks = None if self.inside is None else ints(self.block_open)
        goal_open = self.goal_open.tolist()
        target = self.target.tolist()
        co = [0] * steps
        co_block = None if blocks is None else [0] * steps
        nf = nb = 0  # co-reachable free / start-block cells at s + 1
        st = self.r.stats
        st.sweep_cycles += steps
        st.cells += 3 * steps * n
        for s in range(steps - 1, -1, -1):
            o = opens[s]
            here = (nf | nf << h2 | nf >> h2 | nf << 1 | nf >> 1) & o
            if goal_open[s]:
                g = 1 << target[s]
                here = here | g if o & g else here & ~g
            co[s] = here
            if co_block is not None:
                # Inside its start block a droplet may step to a free or a block cell.
                u = nf | nb
                nb = co_block[s] = (u | u << h2 | u >> h2 | u << 1 | u >> 1) & blocks[s]
            nf = here
        return unpack(co), None if co_block is None else unpack(co_block)

    def _eta_beta(self, hi: np.ndarray, hj: np.ndarray, heading=None) -> np.ndarray:
        """``eta^beta`` (eq. 6) of the moves ``hj`` from ``hi``, after ``heading`` (one per
        row) or, if None, for every heading (a leading axis of 5)."""
        r = self.r
        fin = np.isfinite(hi) & np.isfinite(hj)
        hi0 = np.where(fin, hi, 0.0)
        phi = direction_term(hi0, 1.0, np.where(fin, hj, 0.0))
        if r.direction == "power":
            phi **= hi0
        phi = np.where(fin, phi, 0.0)
        gamma = self.gamma[:, None, :] if heading is None else self.gamma[heading]
        return (phi if heading is not None else phi[None]) + gamma

    def walk_greedy(self, bound):
        """The greedy ant alone (ant 0 of :meth:`walk` with ``greedy``, the same route):
        the best-weighted open move each cycle. Same return as :meth:`walk`, or None."""
        t0 = self.t0
        open_, block_open = self.masks(bound)
        off = self.off
        W = self.W
        pos, heading = self.start, 0
        path, ks = [pos], []
        st = self.r.stats
        for s in range(bound - t0):
            st.greedy_steps += 1
            cand = pos + off
            ok = open_[s + 1][cand]
            if block_open is not None and self.inside[pos]:
                ok = ok | block_open[s + 1][cand]
            if W is not None:
                weight = W[heading, pos] * ok
            else:
                hj = self.H[s + 1][cand]
                hi = self.H[s][pos : pos + 1][:, None]
                eta = self._eta_beta(hi, hj[None], np.array([heading]))[0]
                weight = eta**self.r.beta * self.col_factor * ok
            k = int(weight.argmax())
            if weight[k] <= 0:
                return None
            pos = pos + int(off[k])
            if k > 0:
                heading = k
            path.append(pos)
            ks.append(k)
            if pos == self.target[s + 1]:
                break
        if pos != self.target[len(ks)]:
            return None
        return np.zeros(1, dtype=np.int64), np.array(path)[:, None], np.array(ks)[:, None]

    def walk(self, bound, tau, rng, greedy, numpy_steps=False):
        """One iteration: the ants walk in lock-step to the window's end ``bound``.

        The window ends at the earliest arrival and the ants walk on co-reachable states, so
        every ant arrives exactly there. Returns None if no ant arrived, else ``(ants, paths,
        moves)``: the indices of the ants that arrived, their flat cells ``paths[step, i]``
        and moves ``moves[step, i]``. An ant with no open move (none, on co-reachable states)
        would be dead: parked on padding cell 0, whose moves are all closed. With the static
        heuristic the walk runs compiled (:func:`_lockstep`), unless ``numpy_steps`` (the
        reference it is tested against).
        """
        r = self.r
        m = r.n_ants
        t0 = self.t0
        open_, block_open = self.masks(bound)
        rand = rng.random((bound - t0, m))
        if self.W is not None and not numpy_steps:
            # The static heuristic's walk, compiled: the same arithmetic in the same order, so
            # the same routes as the numpy steps (which the time-dependent one takes).
            r.stats.colony_steps += bound - t0
            if block_open is None:
                block_open, inside = _NO_BLOCK, _NO_INSIDE
            else:
                inside = self.inside
            if tau is None:
                tr3, has_tau = _NO_TAU, False
            else:
                tr3, has_tau = (tau[None] if tau.ndim == 2 else tau), True
            hist_pos, hist_k = _lockstep(open_, block_open, inside, self.W, tr3, has_tau,
                                         r.alpha, self.start, self.off, rand, greedy)
        else:
            hist_pos, hist_k = self._steps(open_, block_open, tau, rand, greedy)
        ants = np.nonzero(hist_pos[-1] == self.target[bound - t0])[0]
        if ants.size == 0:
            return None
        return ants, hist_pos[:, ants], hist_k[:, ants]

    def _steps(self, open_, block_open, tau, rand, greedy):
        """:meth:`walk`'s lock-step in numpy, all ants a step at a time: ``(hist_pos,
        hist_k)`` of every ant, as :func:`_lockstep` returns them."""
        r = self.r
        m = r.n_ants
        pos = np.full(m, self.start, dtype=np.int64)
        heading = np.zeros(m, dtype=np.int64)
        off6 = np.append(self.off, 0)  # k = 5: a dead ant's "move"
        newhead = np.tile(np.arange(5)[:, None], (1, 6))  # heading after move k
        newhead[:, 1:5] = np.arange(1, 5)
        W = self.W
        cell_tau = tau is not None and tau.ndim == 2
        hist_pos = [pos]
        hist_k = []
        st = r.stats
        for s in range(rand.shape[0]):
            st.colony_steps += 1
            cand = pos[:, None] + self.off
            ok = open_[s + 1][cand]
            if block_open is not None:
                ok |= block_open[s + 1][cand] & self.inside[pos][:, None]
            if W is not None:
                weight = W[heading, pos]
            else:
                hj = self.H[s + 1][cand]
                hi = self.H[s][pos][:, None]
                weight = self._eta_beta(hi, hj, heading) ** r.beta * self.col_factor
            weight = weight * ok
            if tau is not None:
                tr = tau[pos] if cell_tau else tau[min(s, tau.shape[0] - 1), pos]
                weight *= tr if r.alpha == 1.0 else tr**r.alpha
            cum = np.cumsum(weight, axis=1)
            total = cum[:, -1]
            k = (cum <= (rand[s] * total)[:, None]).sum(axis=1)
            if greedy and total[0] > 0:
                k[0] = int(np.argmax(weight[0]))
            alive = total > 0
            pos = np.where(alive, pos + off6[k], 0)
            heading = newhead[heading, k]
            hist_pos.append(pos)
            hist_k.append(k)
        return np.stack(hist_pos), np.array(hist_k, dtype=np.int64).reshape(-1, m)
