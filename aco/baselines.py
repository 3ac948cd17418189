"""The baselines of the paper's Table 1: Ant System (AS) and Ant Colony System (ACS).

Both walk with the shared vectorised colony (:mod:`aco.colony`), the same tabu list, dead-end
backtracking and step budget as IACA, and keep the path of least *length* L as their best.

* **AS** (Dorigo 1992; the paper's eqs. (3)-(5)): roulette over ``tau^alpha * eta^beta``;
  every ant that reached the goal deposits ``Q / L_k`` after evaporation ``(1 - rho)``; no
  pheromone limits; initial pheromone 1.
* **ACS** (Dorigo & Gambardella 1997): with probability ``q0`` (0.9) an ant takes the best
  edge ``argmax tau * eta^beta``, otherwise the roulette; each used edge gets the local update
  ``tau <- (1 - xi) tau + xi tau0`` (xi = 0.1); after the iteration only the best-so-far path
  gets ``tau <- (1 - rho) tau + rho Q / L_best``. ``tau0`` defaults to
  ``Q / (n_free * L_oct)`` (the ACS rule ``1 / (n L_nn)`` with the octile distance from start
  to goal for ``L_nn`` and the deposit scaled by Q like the others).

Heuristic. The paper's ``eta = 1 / d_ij`` (``heuristic="distance"``) only separates
orthogonal (1) from diagonal (1 / sqrt 2) steps, so ants walk almost blind. Published ACO
path-planning codes nearly all use the distance of the next cell to the goal instead:
``heuristic="goal"`` gives ``eta = 1 / d_jg`` (Euclidean, with 0.5 at the goal itself), a much
stronger baseline. Table 1's benchmark names the variant of every row.

>>> import numpy as np
>>> grid = np.zeros((5, 5), dtype=bool); grid[2, 1:4] = True
>>> r = AntSystem(n_ants=8, n_iterations=5, heuristic="goal").plan(grid, seed=0)
>>> r.path[0], r.path[-1]
((0, 0), (4, 4))
>>> AntColonySystem(n_ants=8, n_iterations=5).plan(grid, seed=0).path[-1]
(4, 4)
"""

from __future__ import annotations

import numpy as np

from aco.colony import AntPlanner, euclid_table
from aco.grid import Environment, octile

HEURISTICS = ("distance", "goal")


def _eta(env: Environment, heuristic: str, beta: float) -> np.ndarray:
    """``eta^beta`` per edge for the chosen heuristic (0 on illegal edges)."""
    d_ij, d_jg, _ = euclid_table(env)
    if heuristic == "distance":
        eta = 1.0 / d_ij
    elif heuristic == "goal":
        eta = 1.0 / np.maximum(d_jg, 0.5)
    else:
        raise ValueError(f"heuristic must be one of {HEURISTICS}, not {heuristic!r}")
    return np.where(env.nbr < env.n_cells, eta, 0.0) ** beta


class AntSystem(AntPlanner):
    """Dorigo's Ant System with the paper's settings (m=50, NC=200, alpha=1, beta=6, rho=0.1,
    Q=10); ``heuristic`` is ``"distance"`` (eq. (4)) or ``"goal"`` (see module doc)."""

    name = "as"

    def __init__(self, *, heuristic: str = "distance", tau0: float = 1.0, **kwargs):
        super().__init__(**kwargs)
        if heuristic not in HEURISTICS:
            raise ValueError(f"heuristic must be one of {HEURISTICS}, not {heuristic!r}")
        self.heuristic = heuristic
        self.tau0 = float(tau0)

    def _heuristic(self, env: Environment) -> np.ndarray:
        return _eta(env, self.heuristic, self.beta)

    def _initial_tau(self, env: Environment) -> np.ndarray:
        return np.full((env.n_cells, 8), self.tau0)

    def _update(self, env, tau, walks, length, turns, score, best, elite=None) -> None:
        """Evaporation and the deposit Q / L_k of every arrived ant, eq. (5)."""
        tau *= 1.0 - self.rho
        ants = np.flatnonzero(walks.arrived)
        if ants.size:
            edges, owner = walks.edge_index(ants)
            amount = (self.Q / length[ants])[owner]
            tau += np.bincount(edges, weights=amount, minlength=tau.size).reshape(tau.shape)


class AntColonySystem(AntPlanner):
    """Ant Colony System: pseudo-random proportional rule (``q0``), local update (``xi``,
    ``tau0``; ``None`` = ``Q / (n_free * octile(start, goal))``) and the global-best update."""

    name = "acs"

    def __init__(
        self,
        *,
        heuristic: str = "distance",
        q0: float = 0.9,
        xi: float = 0.1,
        tau0: float | None = None,
        **kwargs,
    ):
        super().__init__(**kwargs)
        if heuristic not in HEURISTICS:
            raise ValueError(f"heuristic must be one of {HEURISTICS}, not {heuristic!r}")
        if not 0.0 <= q0 <= 1.0 or not 0.0 <= xi <= 1.0:
            raise ValueError("q0 and xi must lie in [0, 1]")
        self.heuristic = heuristic
        self.q0 = float(q0)
        self.xi = float(xi)
        self.tau0 = tau0

    def _tau0(self, env: Environment) -> float:
        if self.tau0 is not None:
            return float(self.tau0)
        n_free = int((~env.grid).sum())
        return self.Q / (n_free * max(octile(env.start, env.goal), 1.0))

    def _heuristic(self, env: Environment) -> np.ndarray:
        return _eta(env, self.heuristic, self.beta)

    def _initial_tau(self, env: Environment) -> np.ndarray:
        return np.full((env.n_cells, 8), self._tau0(env))

    def _walk_options(self, env: Environment) -> dict:
        return {"q0": self.q0, "local_update": (self.xi, self._tau0(env))}

    def _update(self, env, tau, walks, length, turns, score, best, elite=None) -> None:
        """Global update on the best-so-far path only: ``(1 - rho) tau + rho Q / L_best``."""
        if best.edges is not None:
            e = np.unique(best.edges)
            flat = tau.reshape(-1)
            flat[e] = (1.0 - self.rho) * flat[e] + self.rho * self.Q / best.length
