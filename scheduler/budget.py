"""Deterministic budgets: work counted by the solvers, not seconds read from a clock.

Every router counts the work it does in *units* (A* counts expansions, the ant colony counts
ant steps, the scheduler counts the masks it builds, each scaled to roughly one microsecond
of the project's reference machine, a 2-core AMD EPYC VM). A budget of ``time_limit``
seconds is ``time_limit * WORK_PER_SECOND`` units: the same problem, seed and parameters
give the same answer on any machine and under any load, and one budget second is roughly
one second of CPU on the reference machine. CP-SAT's budget is its own deterministic time,
which OR-Tools calibrates to about a second too, so ``time_limit`` means one thing for
every solver: *reference seconds of work*.

A wall-clock cap (``wall_cap`` seconds) is only a safety net for a pathological call; when
it fires the result says so (the answer may then depend on the machine).

>>> b = Budget(0.001)              # 1000 units
>>> b.charge(600); b.left
400
>>> b.charge(600)
Traceback (most recent call last):
...
scheduler.budget.OutOfBudget: work budget of 0.001 s (1000 units) spent
"""

from __future__ import annotations

import time

__all__ = ["DEFAULT_SECONDS", "WORK_PER_SECOND", "Budget", "OutOfBudget", "default_seconds"]

WORK_PER_SECOND = 1_000_000
"""Work units per budget second (one unit is about a microsecond on the reference machine)."""


DEFAULT_SECONDS = 4.5
"""The default budget of the routing solvers for a subproblem of up to 48 x 48 cells with 48
droplets (every bundled benchmark)."""


def default_seconds(width: int, height: int, droplets: int, base: float = DEFAULT_SECONDS) -> float:
    """``base`` grown linearly with cells x droplets past 48 x 48 x 48, so that a big chip is
    not refused for being big (N nets on N x N: 36 s at 96, 85 s at 128, 288 s at 192; a
    search that meets the lower bound stops long before)."""
    return base * max(1.0, width * height * droplets / 48**3)


class OutOfBudget(Exception):
    """Raised by :meth:`Budget.charge` when the work (or the wall-clock cap) is spent."""


class Budget:
    """``seconds`` of reference work, with an optional wall-clock safety cap.

    ``charge(units)`` adds work and raises :class:`OutOfBudget` once the total passes the
    limit; ``spent`` and ``left`` report it; ``wall_fired`` tells if the cap ended it.
    ``share(fraction)`` is a child budget over the next ``fraction`` of what is left that
    charges this one too.
    """

    def __init__(
        self,
        seconds: float,
        wall_cap: float | None = None,
        *,
        _parent: Budget | None = None,
    ):
        self.seconds = float(seconds)
        self.limit = int(round(self.seconds * WORK_PER_SECOND))
        self.spent = 0
        self.wall_cap = wall_cap
        self.wall_fired = False
        self._parent = _parent
        self._t0 = time.perf_counter()

    @property
    def left(self) -> int:
        """Units left (never negative)."""
        return max(0, self.limit - self.spent)

    @property
    def exhausted(self) -> bool:
        """True once the work or the wall-clock cap is spent."""
        return self.spent >= self.limit or self.wall_fired

    def charge(self, units: int | float) -> None:
        """Add ``units`` of work; raise :class:`OutOfBudget` when the budget is spent."""
        units = int(units)
        self.spent += units
        if self._parent is not None:
            self._parent.charge(units)
        if self.spent > self.limit:
            raise OutOfBudget(
                f"work budget of {self.seconds:g} s ({self.limit} units) spent"
            )
        if self.wall_cap is not None and time.perf_counter() - self._t0 > self.wall_cap:
            self.wall_fired = True
            raise OutOfBudget(f"wall-clock safety cap of {self.wall_cap:g} s reached")

    def check(self) -> None:
        """Raise :class:`OutOfBudget` if the budget is already spent."""
        self.charge(0)

    def until(self, fraction: float) -> Budget:
        """A child budget that ends when this one has spent ``fraction`` of its limit."""
        units = max(0, int(fraction * self.limit) - self.spent)
        child = Budget(units / WORK_PER_SECOND, self.wall_cap, _parent=self)
        child._t0 = self._t0
        return child

    def share(self, fraction: float) -> Budget:
        """A child budget of ``fraction`` of the units left; its charges count here too."""
        child = Budget(fraction * self.left / WORK_PER_SECOND, self.wall_cap, _parent=self)
        child._t0 = self._t0
        return child
