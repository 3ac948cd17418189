"""IACA, the improved ant colony algorithm of the paper (sections 3-4), as a planner class.

One iteration (Steps 3-8 of section 4): all ants walk from start to goal choosing each next
cell by roulette over ``tau^alpha * eta^beta`` (eq. (3)) with the improved heuristic
``eta = phi + gamma`` (eqs. (6)-(7)) among the cells not in their tabu list; then the
pheromone evaporates and each ant deposits ``Q / S_k`` with ``S_k = x L_k + y T_k`` on the
edges it used (eqs. (5), (8), (9)); finally the pheromone is clipped to
``[tau_min, tau_max]`` (eq. (10)). The best path is the one of least S.

Two presets (``preset=``): ``"paper"`` (:meth:`IACA.paper`) is the algorithm exactly as printed
with section 5's settings, for Table 1; ``"robust"`` (the default) is the best configuration
of ``benchmarks/aco_robustness.py``: ``direction="field"``, ``turn_mode="circular"``,
``deposit="iteration_best"``, ``beta=8``, ``tau_ratio=0.1``, ``local_search=True`` with
``ls_ants=5``, ``lookahead=10`` and ``patience=30``. Parameters passed explicitly override
the preset's values.

Choices where the paper is silent or ambiguous (each is a constructor option):

* **Turn labels** (Figure 2 is missing): 1..8 clockwise from north, see
  :mod:`aco.heuristics`. ``turn_mode="paper"`` uses ``|N_pi - N_ij|`` as printed (so the
  45 degree turn between labels 8 and 1 scores 1/8, like a sharp turn); ``"circular"`` uses
  the turning angle ``min(d, 8 - d)``.
* **Direction term** (not a silent choice, an improvement we offer): far from the goal the
  printed ``phi = d_ig / (d_ij + d_jg)`` is close to 1 for every neighbour (0.96 for a step
  straight away from a goal 50 cells off), so the turning term decides alone and ants keep
  their heading. ``direction="power"`` uses ``phi ** d_ig`` (the same ordering, sharpened
  with the distance: 0.96 ** 50 = 0.13); ``"progress"`` uses ``(1 + (d_ig - d_jg) / d_ij) / 2``,
  the progress towards the goal per unit of step length mapped to [0, 1] (1 straight at the
  goal, 0 straight away), whatever the distance. ``"paper"`` (default) is eq. (7) as printed.
* **First step** (no previous move): gamma = 1 for every move, so only phi and tau decide.
* **Distances** in phi: Euclidean between cell centres (d_ij = 1 or sqrt 2).
* **Pheromone** lives on directed edges ``(i, j)`` (the paper's ``tau_ij``);
  ``pheromone="cell"`` puts it on the target cell instead, as some published codes do.
* **Initial pheromone** ``tau0 = 1`` on every edge (MATLAB codes' ``ones``).
* **Which ants deposit**: ``deposit="all"`` every ant that reached the goal, as eq. (5)
  sums over all ``m`` ants; ``"iteration_best"`` or ``"best_so_far"`` are the MMAS habits.
* **tau_max, tau_min** (eq. (10) gives no values): by default ``tau_max = m_dep * Q /
  (rho * S_best)``, the fixed point of an edge that every depositing ant (``m_dep``: the
  number of ants for ``"all"``, else 1) uses on a best path, recomputed whenever the best
  improves; ``tau_min = tau_ratio * tau_max`` with ``tau_ratio = 0.01``. The limits apply
  from the first update on. ``tau_limits=(lo, hi)`` fixes them instead.
* **Dead ends**: ants backtrack (see :mod:`aco.colony`); ``trap="abandon"`` drops them.
* **Wandering ants**: a walk has a step budget, ``max_steps="auto"`` = 2 (rows + cols);
  ants still walking then are abandoned and counted (``None``: unbounded, see
  :meth:`aco.colony.AntPlanner.step_limit`). ``prune=True`` also stops ants whose path is
  already longer than S_best / x (they cannot win; off by default).

>>> import numpy as np
>>> grid = np.zeros((6, 6), dtype=bool); grid[2:4, 1:5] = True
>>> r = IACA(n_ants=10, n_iterations=10).plan(grid, seed=1)
>>> r.path[0], r.path[-1], r.turns <= 3, r.preset
((0, 0), (5, 5), True, 'robust')
>>> IACA.paper().get_params()["direction"]
'paper'
"""

from __future__ import annotations

import numpy as np

from aco.colony import AntPlanner, eta_buffer, euclid_table
from aco.grid import Environment
from aco.heuristics import TURN_MODES, direction_term, turning_term
from aco.localsearch import rays, straighten_many

DEPOSIT_MODES = ("all", "iteration_best", "best_so_far")
DIRECTION_MODES = ("paper", "power", "progress", "field")
PHEROMONE_MODES = ("edge", "cell")


PAPER = dict(
    n_ants=50, n_iterations=200, alpha=1.0, beta=6.0, rho=0.1, Q=10.0, x=1.0, y=1.0,
    turn_mode="paper", direction="paper", pheromone="edge", tau0=1.0, deposit="all",
    tau_ratio=0.01, tau_limits=None, corner_cutting=False, connectivity=8, trap="backtrack",
    max_steps="auto", prune=False, patience=None, local_search=False, ls_ants=1,
    lookahead=0, lookahead_power=2.0,
)
"""IACA exactly as printed (section 5's settings, eq. (7) as printed), for Table 1."""

ROBUST = dict(
    PAPER, turn_mode="circular", direction="field", deposit="iteration_best", beta=8.0,
    local_search=True, ls_ants=5, patience=30, tau_ratio=0.1, lookahead=10,
)
"""The best configuration of ``benchmarks/aco_robustness.py`` (see docs/aco.md)."""

PRESETS = {"robust": ROBUST, "paper": PAPER}
DEFAULT_PRESET = "robust"


class IACA(AntPlanner):
    """The improved ant colony algorithm; ``preset`` gives the values of the parameters not
    passed (``"robust"``, the default, or ``"paper"``: section 5's settings as printed).

    Parameters: ``n_ants`` m, ``n_iterations`` NC_max, ``alpha``, ``beta``, ``rho``, ``Q``,
    ``x``, ``y`` (eq. (9)); and the options documented in the module docstring:
    ``turn_mode``, ``direction``, ``pheromone``, ``tau0``, ``deposit``, ``tau_ratio``,
    ``tau_limits``, ``corner_cutting``, ``connectivity``, ``trap``, ``max_steps``, ``prune``,
    ``patience``, ``local_search``, ``ls_ants``, ``lookahead``, ``lookahead_power``. See
    :data:`PRESETS`.
    """

    name = "iaca"
    heading_dependent = True
    minimise = "score"

    def __init__(
        self,
        *,
        preset: str = DEFAULT_PRESET,
        n_ants: int | None = None,
        n_iterations: int | None = None,
        alpha: float | None = None,
        beta: float | None = None,
        rho: float | None = None,
        Q: float | None = None,
        x: float | None = None,
        y: float | None = None,
        turn_mode: str | None = None,
        direction: str | None = None,
        pheromone: str | None = None,
        tau0: float | None = None,
        deposit: str | None = None,
        tau_ratio: float | None = None,
        tau_limits: tuple[float, float] | None = None,
        corner_cutting: bool | None = None,
        connectivity: int | None = None,
        trap: str | None = None,
        max_steps: int | str | None = "preset",
        prune: bool | None = None,
        patience: int | None | str = "preset",
        local_search: bool | None = None,
        ls_ants: int | None = None,
        lookahead: int | None = None,
        lookahead_power: float | None = None,
    ):
        if preset not in PRESETS:
            raise ValueError(f"preset must be one of {tuple(PRESETS)}, not {preset!r}")
        given = {k: v for k, v in locals().items() if k not in ("self", "preset", "__class__")}
        p = dict(PRESETS[preset])
        for k, v in given.items():
            # None means "the preset's value", except for the two options where None is a
            # value of its own (unbounded walk, no early stop): there "preset" means that
            if k in ("max_steps", "patience"):
                if v != "preset":
                    p[k] = v
            elif v is not None:
                p[k] = v
        super().__init__(
            n_ants=p["n_ants"], n_iterations=p["n_iterations"], alpha=p["alpha"],
            beta=p["beta"], rho=p["rho"], Q=p["Q"], x=p["x"], y=p["y"],
            corner_cutting=p["corner_cutting"], connectivity=p["connectivity"], trap=p["trap"],
            max_steps=p["max_steps"], prune=p["prune"], patience=p["patience"],
        )
        for name, value, allowed in (
            ("turn_mode", p["turn_mode"], TURN_MODES),
            ("direction", p["direction"], DIRECTION_MODES),
            ("pheromone", p["pheromone"], PHEROMONE_MODES),
            ("deposit", p["deposit"], DEPOSIT_MODES),
        ):
            if value not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, not {value!r}")
        if not 0.0 < float(p["tau_ratio"]) < 1.0:
            raise ValueError("tau_ratio (tau_min / tau_max) must lie in (0, 1)")
        self.preset = preset
        self.turn_mode = p["turn_mode"]
        self.direction = p["direction"]
        self.pheromone = p["pheromone"]
        self.tau0 = float(p["tau0"])
        self.deposit = p["deposit"]
        self.tau_ratio = float(p["tau_ratio"])
        tl = p["tau_limits"]
        self.tau_limits = tuple(tl) if tl is not None else None
        self.local_search = bool(p["local_search"])
        if int(p["ls_ants"]) < 1:
            raise ValueError("ls_ants must be a positive integer")
        self.ls_ants = int(p["ls_ants"])
        if int(p["lookahead"]) < 0 or float(p["lookahead_power"]) < 0:
            raise ValueError("lookahead and lookahead_power must be >= 0")
        self.lookahead = int(p["lookahead"])
        self.lookahead_power = float(p["lookahead_power"])
        self._rays = None
        self._ls_cache: dict = {}

    @classmethod
    def paper(cls, **overrides) -> IACA:
        """IACA exactly as printed (the ``"paper"`` preset), e.g. for Table 1."""
        return cls(preset="paper", **overrides)

    @classmethod
    def robust(cls, **overrides) -> IACA:
        """The default ``"robust"`` preset (distance-field heuristic, local search)."""
        return cls(preset="robust", **overrides)

    def _improve_many(self, env: Environment, paths: list[np.ndarray]) -> list | None:
        """With ``local_search``, the paths straightened together
        (:func:`aco.localsearch.straighten_many`, with a cache of the paths met before)."""
        if not self.local_search:
            return None
        ray = self._ray_table(env)
        return straighten_many(
            [c.tolist() for c in paths], env, ray, self.x, self.y, cache=self._ls_cache
        )

    def _heuristic(self, env: Environment) -> np.ndarray:
        """``(phi + gamma)^beta`` per ``(cell, previous label 0..8, move k)``, flattened.

        phi depends on the edge only; gamma on the previous and the next label only, so the
        table is built once and the walk just gathers from it.
        """
        d_ij, d_jg, d_ig = euclid_table(env)
        with np.errstate(invalid="ignore", divide="ignore"):
            if self.direction == "field":
                field = np.append(env.field, np.inf)
                gain = field[:, None][: env.n_cells] - field[env.nbr]
                phi = np.clip(0.5 * (1.0 + gain / d_ij), 0.0, 1.0)
            elif self.direction == "progress":
                phi = 0.5 * (1.0 + (d_ig - d_jg) / d_ij)
            else:
                phi = direction_term(d_ig, d_ij, d_jg)
                if self.direction == "power":
                    phi = phi ** np.maximum(d_ig, 1.0)
            phi = np.nan_to_num(phi, nan=0.0, posinf=0.0, neginf=0.0)  # (n, 8)
        labels = np.arange(1, 9)
        gamma = turning_term(np.arange(9)[:, None], labels[None, :], self.turn_mode)  # (9, 8)
        n = env.n_cells
        # filled in place in a buffer that has the walk's parked row after it: no (n, 9, 8)
        # temporaries, no copy in the walk
        flat = eta_buffer(n * 9)
        eta = flat.reshape(n, 9, 8)
        np.add(phi[:, None, :], gamma[None, :, :], out=eta)
        np.copyto(eta, 0.0, where=(env.nbr == n)[:, None, :])  # illegal moves
        np.power(eta, self.beta, out=eta)
        if self.lookahead:
            # the straight run a move opens: an ant that enters a long free lane can follow
            # it without turning, so such moves are favoured (up to ``lookahead`` cells)
            run = np.minimum(self._ray_table(env).T, self.lookahead) / self.lookahead
            eta *= ((1.0 + run) ** self.lookahead_power)[:, None, :]
        return flat

    def _ray_table(self, env: Environment) -> np.ndarray:
        """:func:`aco.localsearch.rays` for ``env`` (computed once per map and run)."""
        if self._rays is None or self._rays[0] is not env:
            self._rays = (env, rays(env))
            self._ls_cache = {}
        return self._rays[1]

    def _initial_tau(self, env: Environment) -> np.ndarray:
        if self.pheromone == "cell":
            return np.full(env.n_cells + 1, self.tau0)
        return np.full((env.n_cells, 8), self.tau0)

    def _limits(self, best) -> tuple[float, float]:
        if self.tau_limits is not None:
            return self.tau_limits
        m_dep = self.n_ants if self.deposit == "all" else 1
        hi = m_dep * self.Q / (self.rho * best.score)
        return self.tau_ratio * hi, hi

    def _update(self, env, tau, walks, length, turns, score, best, elite=None) -> None:
        """Evaporate (eq. (5)), deposit Q/S_k (eq. (8)), clip to [tau_min, tau_max] (eq. (10)).

        ``elite``: the iteration-best path after the local search, ``(edges, score)``; it
        deposits in place of the ant it came from.
        """
        tau *= 1.0 - self.rho
        if self.deposit == "iteration_best" and elite is not None:
            self._deposit(env, tau, elite[0], np.full(elite[0].size, self.Q / elite[1]))
        elif self.deposit == "best_so_far":
            if best.edges is not None:
                amount = np.full(best.edges.size, self.Q / best.score)
                self._deposit(env, tau, best.edges, amount)
        else:
            ants = np.flatnonzero(walks.arrived)
            if self.deposit == "iteration_best" and ants.size:
                ants = ants[[int(np.argmin(score[ants]))]]
            if ants.size:
                edges, owner = walks.edge_index(ants)
                self._deposit(env, tau, edges, (self.Q / score[ants])[owner])
        if best.path is not None:
            lo, hi = self._limits(best)
            np.clip(tau, lo, hi, out=tau)

    def _deposit(
        self, env: Environment, tau: np.ndarray, edges: np.ndarray, amount: np.ndarray
    ) -> None:
        if self.pheromone == "cell":
            target = env.nbr.ravel()[edges]  # edge i*8+k leads to cell nbr[i, k]
            tau += np.bincount(target, weights=amount, minlength=tau.size)
        else:
            tau += np.bincount(edges, weights=amount, minlength=tau.size).reshape(tau.shape)
