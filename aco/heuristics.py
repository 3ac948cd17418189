"""The formulas of the improved ant colony algorithm (IACA), as plain numpy functions.

Equation numbers refer to "Smooth Path Planning of Mobile Robot Based on Improved Ant Colony
Algorithm". Every function accepts scalars or numpy arrays (element-wise), so one call serves
a whole iteration's ants.

Turn labels (the paper's Figure 2 is not published). The eight moves carry labels 1..8
clockwise from north, in grid terms ``(drow, dcol)`` with row 0 at the top::

    8 1 2        label 1 = N (-1, 0), 2 = NE (-1, 1), 3 = E (0, 1), 4 = SE (1, 1),
    7 . 3        5 = S (1, 0), 6 = SW (1, -1), 7 = W (0, -1), 8 = NW (-1, -1)
    6 5 4

>>> round(float(direction_term(5.0, 1.0, 4.0)), 3)
1.0
>>> float(turning_term(1, 8)), float(turning_term(1, 8, mode="circular"))
(0.125, 0.875)
>>> count_turns([(0, 0), (0, 1), (0, 2), (1, 3), (2, 3)])
2
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

MOVES8: np.ndarray = np.array(
    [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)], dtype=np.int64
)
"""The eight moves ``(drow, dcol)``; move ``k`` has turn label ``k + 1``."""

MOVES4_INDEX: tuple[int, ...] = (0, 2, 4, 6)
"""Indices into :data:`MOVES8` of the four orthogonal moves (N, E, S, W)."""

TURN_MODES = ("paper", "circular")


def turn_label(drow: int, dcol: int) -> int:
    """The turn label 1..8 of a unit move ``(drow, dcol)``."""
    for k, (r, c) in enumerate(MOVES8):
        if r == drow and c == dcol:
            return k + 1
    raise ValueError(f"({drow}, {dcol}) is not one of the eight unit moves")


def direction_term(d_ig, d_ij, d_jg):
    """Direction information phi = d_ig / (d_ij + d_jg) of eq. (7); 1 when j lies on the way."""
    return np.asarray(d_ig, dtype=float) / (np.asarray(d_ij, dtype=float) + d_jg)


def turning_term(prev_label, next_label, mode: str = "paper"):
    """Turning information gamma = 1 - |N_pi - N_ij| / 8 of eq. (7).

    ``mode="paper"`` is the formula as printed: labels 8 and 1 (a 45 degree turn) score
    1/8, as badly as a reversal would. ``mode="circular"`` uses the turning angle instead,
    1 - min(d, 8 - d) / 8, so straight on scores 1, 45 degrees 7/8, a reversal 1/2.
    A label of 0 stands for "no previous move" (the first step) and scores 1.
    """
    prev = np.asarray(prev_label)
    nxt = np.asarray(next_label)
    d = np.abs(prev - nxt)
    if mode == "circular":
        d = np.minimum(d, 8 - d)
    elif mode != "paper":
        raise ValueError(f"turn mode must be one of {TURN_MODES}, not {mode!r}")
    return np.where(prev == 0, 1.0, 1.0 - d / 8.0)


def improved_heuristic(d_ig, d_ij, d_jg, prev_label, next_label, mode: str = "paper"):
    """eta = phi + gamma, eq. (6): direction plus turning information."""
    return direction_term(d_ig, d_ij, d_jg) + turning_term(prev_label, next_label, mode)


def path_score(length, turns, x: float = 1.0, y: float = 1.0):
    """The path evaluation S = x*L + y*T of eq. (9)."""
    return x * np.asarray(length, dtype=float) + y * np.asarray(turns, dtype=float)


def count_turns(path: Sequence[tuple[int, int]]) -> int:
    """The number of heading changes along a path of cells (T of eq. (9))."""
    turns = 0
    prev = None
    for (r0, c0), (r1, c1) in zip(path, path[1:], strict=False):
        step = (r1 - r0, c1 - c0)
        if prev is not None and step != prev:
            turns += 1
        prev = step
    return turns


def path_length(path: Sequence[tuple[int, int]]) -> float:
    """The Euclidean length of a path of cells: 1 per orthogonal, sqrt(2) per diagonal step."""
    total = 0.0
    for (r0, c0), (r1, c1) in zip(path, path[1:], strict=False):
        total += math.sqrt(2.0) if (r0 != r1 and c0 != c1) else 1.0
    return total
