"""IACA, the improved ant colony algorithm of the paper (sections 3-4), as a planner class.

One iteration (Steps 3-8 of section 4): all ants walk from start to goal choosing each next
cell by roulette over ``tau^alpha * eta^beta`` (eq. (3)) with the improved heuristic
``eta = phi + gamma`` (eqs. (6)-(7)) among the cells not in their tabu list; then the
pheromone evaporates and each ant deposits ``Q / S_k`` with ``S_k = x L_k + y T_k`` on the
edges it used (eqs. (5), (8), (9)); finally the pheromone is clipped to
``[tau_min, tau_max]`` (eq. (10)). The best path is the one of least S.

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
>>> r.path[0], r.path[-1], r.turns <= 3
((0, 0), (5, 5), True)
"""

from __future__ import annotations

import numpy as np

from aco.colony import AntPlanner, euclid_table
from aco.grid import Environment
from aco.heuristics import TURN_MODES, direction_term, turning_term

DEPOSIT_MODES = ("all", "iteration_best", "best_so_far")
DIRECTION_MODES = ("paper", "power", "progress")
PHEROMONE_MODES = ("edge", "cell")


class IACA(AntPlanner):
    """The improved ant colony algorithm; defaults are the paper's section 5 settings.

    Parameters: ``n_ants`` m = 50, ``n_iterations`` NC_max = 200, ``alpha`` = 1, ``beta`` = 6,
    ``rho`` = 0.1, ``Q`` = 10, ``x`` = 1, ``y`` = 1 (eq. (9)); and the options documented in
    the module docstring: ``turn_mode``, ``direction``, ``pheromone``, ``tau0``, ``deposit``,
    ``tau_ratio``, ``tau_limits``, ``corner_cutting``, ``connectivity``, ``trap``,
    ``max_steps``, ``prune``.
    """

    name = "iaca"
    heading_dependent = True
    minimise = "score"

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
        turn_mode: str = "paper",
        direction: str = "paper",
        pheromone: str = "edge",
        tau0: float = 1.0,
        deposit: str = "all",
        tau_ratio: float = 0.01,
        tau_limits: tuple[float, float] | None = None,
        corner_cutting: bool = False,
        connectivity: int = 8,
        trap: str = "backtrack",
        max_steps: int | str | None = "auto",
        prune: bool = False,
    ):
        super().__init__(
            n_ants=n_ants, n_iterations=n_iterations, alpha=alpha, beta=beta, rho=rho, Q=Q,
            x=x, y=y, corner_cutting=corner_cutting, connectivity=connectivity, trap=trap,
            max_steps=max_steps, prune=prune,
        )
        if turn_mode not in TURN_MODES:
            raise ValueError(f"turn_mode must be one of {TURN_MODES}, not {turn_mode!r}")
        if direction not in DIRECTION_MODES:
            raise ValueError(f"direction must be one of {DIRECTION_MODES}, not {direction!r}")
        if pheromone not in PHEROMONE_MODES:
            raise ValueError(f"pheromone must be one of {PHEROMONE_MODES}, not {pheromone!r}")
        if deposit not in DEPOSIT_MODES:
            raise ValueError(f"deposit must be one of {DEPOSIT_MODES}, not {deposit!r}")
        self.turn_mode = turn_mode
        self.direction = direction
        self.pheromone = pheromone
        self.tau0 = float(tau0)
        self.deposit = deposit
        self.tau_ratio = float(tau_ratio)
        self.tau_limits = tuple(tau_limits) if tau_limits is not None else None

    def _heuristic(self, env: Environment) -> np.ndarray:
        """``(phi + gamma)^beta`` per ``(cell, previous label 0..8, move k)``, flattened.

        phi depends on the edge only; gamma on the previous and the next label only, so the
        table is built once and the walk just gathers from it.
        """
        d_ij, d_jg, d_ig = euclid_table(env)
        with np.errstate(invalid="ignore", divide="ignore"):
            if self.direction == "progress":
                phi = 0.5 * (1.0 + (d_ig - d_jg) / d_ij)
            else:
                phi = direction_term(d_ig, d_ij, d_jg)
                if self.direction == "power":
                    phi = phi ** np.maximum(d_ig, 1.0)
            phi = np.nan_to_num(phi, nan=0.0, posinf=0.0, neginf=0.0)  # (n, 8)
        labels = np.arange(1, 9)
        gamma = turning_term(np.arange(9)[:, None], labels[None, :], self.turn_mode)  # (9, 8)
        eta = phi[:, None, :] + gamma[None, :, :]
        eta = np.where((env.nbr < env.n_cells)[:, None, :], eta, 0.0) ** self.beta
        return eta.reshape(env.n_cells * 9, 8)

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

    def _update(self, env, tau, walks, length, turns, score, best) -> None:
        """Evaporate (eq. (5)), deposit Q/S_k (eq. (8)), clip to [tau_min, tau_max] (eq. (10))."""
        tau *= 1.0 - self.rho
        if self.deposit == "best_so_far":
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
