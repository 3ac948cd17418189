"""The plain result object of one planning run (ant colony or exact search).

>>> r = PlanResult("iaca", [(0, 0), (0, 1), (1, 2)], seed=3)
>>> round(r.length, 3), r.turns, round(r.score, 3)
(2.414, 1, 3.414)
>>> sorted(r.to_dict())[:4]
['abandoned_ants', 'abandoned_per_iteration', 'algorithm', 'best_length_per_iteration']
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from aco.heuristics import count_turns, path_length, path_score


@dataclass
class PlanResult:
    """One run: the best path found and how the search got there.

    ``length`` L, ``turns`` T and ``score`` S = x*L + y*T describe ``path`` (a list of
    ``(row, col)`` cells, start first). The ``*_per_iteration`` lists hold the best-so-far
    values after each iteration (1-based iteration ``i`` at index ``i - 1``).
    ``converged_iteration`` is the iteration at which the final best path was first found
    (Table 1's "minimum number of iterations"); 0 for exact searches. ``iterations`` is the
    number of iterations run and ``stop_reason`` why the run ended: ``"n_iterations"`` (all
    ran) or ``"patience"`` (``patience`` iterations without a better path; the last best was
    found at ``converged_iteration``). ``preset`` names the preset of the planner, if any.
    ``trapped_per_iteration`` counts the ants that hit a dead end during each iteration (and
    backtracked out of it, or were abandoned); ``abandoned_per_iteration`` the ants that never
    reached the goal.
    """

    algorithm: str
    path: list[tuple[int, int]]
    x: float = 1.0
    y: float = 1.0
    seed: int | None = None
    iterations: int = 0
    converged_iteration: int = 0
    best_length_per_iteration: list[float] = field(default_factory=list)
    best_turns_per_iteration: list[int] = field(default_factory=list)
    best_score_per_iteration: list[float] = field(default_factory=list)
    iteration_mean_length: list[float] = field(default_factory=list)
    trapped_per_iteration: list[int] = field(default_factory=list)
    abandoned_per_iteration: list[int] = field(default_factory=list)
    elapsed_s: float = 0.0
    params: dict[str, Any] = field(default_factory=dict)
    preset: str | None = None
    stop_reason: str = ""

    @property
    def length(self) -> float:
        """Path length L (1 per orthogonal, sqrt(2) per diagonal step)."""
        return path_length(self.path) if self.path else float("inf")

    @property
    def turns(self) -> int:
        """Number of heading changes T."""
        return count_turns(self.path)

    @property
    def score(self) -> float:
        """S = x*L + y*T, eq. (9)."""
        return float(path_score(self.length, self.turns, self.x, self.y))

    @property
    def trapped_ants(self) -> int:
        """Total dead-end encounters over the run (ants counted once per iteration)."""
        return int(sum(self.trapped_per_iteration))

    @property
    def abandoned_ants(self) -> int:
        """Total ants that never reached the goal, over the run."""
        return int(sum(self.abandoned_per_iteration))

    @classmethod
    def from_dict(cls, doc: dict[str, Any]) -> PlanResult:
        """The result back from its :meth:`to_dict` (``None`` in a curve: no path yet);
        ``iteration_mean_length`` is not in the dict and comes back empty."""

        def curve(values: list) -> list[float]:
            return [float("inf") if v is None else v for v in values]

        return cls(
            algorithm=doc["algorithm"],
            path=[(int(r), int(c)) for r, c in doc["path"]],
            x=doc["x"],
            y=doc["y"],
            seed=doc["seed"],
            iterations=doc["iterations"],
            converged_iteration=doc["converged_iteration"],
            best_length_per_iteration=curve(doc["best_length_per_iteration"]),
            best_turns_per_iteration=list(doc["best_turns_per_iteration"]),
            best_score_per_iteration=curve(doc["best_score_per_iteration"]),
            trapped_per_iteration=list(doc["trapped_per_iteration"]),
            abandoned_per_iteration=list(doc["abandoned_per_iteration"]),
            elapsed_s=doc["elapsed_s"],
            params=dict(doc["params"]),
            preset=doc.get("preset"),
            stop_reason=doc.get("stop_reason", ""),
        )

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (paths as lists of ``[row, col]``)."""
        return {
            "algorithm": self.algorithm,
            "path": [[int(r), int(c)] for r, c in self.path],
            "length": round(self.length, 6) if self.path else None,
            "turns": self.turns,
            "score": round(self.score, 6) if self.path else None,
            "x": self.x,
            "y": self.y,
            "converged_iteration": self.converged_iteration,
            "iterations": self.iterations,
            "stop_reason": self.stop_reason,
            "preset": self.preset,
            "trapped_ants": self.trapped_ants,
            "abandoned_ants": self.abandoned_ants,
            "trapped_per_iteration": list(self.trapped_per_iteration),
            "abandoned_per_iteration": list(self.abandoned_per_iteration),
            "best_length_per_iteration": [_num(v) for v in self.best_length_per_iteration],
            "best_turns_per_iteration": list(self.best_turns_per_iteration),
            "best_score_per_iteration": [_num(v) for v in self.best_score_per_iteration],
            "seed": self.seed,
            "elapsed_s": round(self.elapsed_s, 6),
            "params": dict(self.params),
        }


def _num(v: float) -> float | None:
    """A JSON-safe number: ``None`` for inf/nan (no path yet), else rounded."""
    return round(v, 6) if v == v and abs(v) != float("inf") else None
