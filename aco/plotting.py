"""Figures like the paper's Figs 4-6: the map with paths, the convergence and the turns curves.

matplotlib is imported inside the functions (``aco`` stays importable without a display).
Several algorithms share one set of axes: pass ``{name: PlanResult}``.

>>> import numpy as np
>>> from aco.result import PlanResult
>>> r = PlanResult("iaca", [(0, 0), (1, 1)], best_length_per_iteration=[1.5, 1.41],
...                best_turns_per_iteration=[1, 0], iterations=2)
>>> fig = plan_figure(np.zeros((2, 2), dtype=bool), {"IACA": r})
>>> len(fig.axes)
3
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from aco.result import PlanResult

COLOURS = {"as": "tab:blue", "acs": "tab:green", "iaca": "tab:red", "exact": "k", "astar": "k",
           "robust": "tab:purple"}


def _colour(name: str, i: int) -> str:
    key = name.lower().split()[0].split("(")[0]
    return COLOURS.get(key, f"C{i}")


def plot_map(ax, grid: np.ndarray, paths: Mapping[str, list], title: str = "") -> None:
    """Draw the map (black = obstacle) and each path through cell centres."""
    h, w = grid.shape
    ax.imshow(grid, cmap="gray_r", vmin=0, vmax=1.6, extent=(-0.5, w - 0.5, h - 0.5, -0.5))
    ax.set_xticks(np.arange(-0.5, w, 1), minor=True)
    ax.set_yticks(np.arange(-0.5, h, 1), minor=True)
    ax.grid(which="minor", color="0.85", linewidth=0.3)
    ax.tick_params(which="minor", length=0)
    for i, (name, path) in enumerate(paths.items()):
        if path:
            rows, cols = zip(*path, strict=True)
            ax.plot(cols, rows, "-", color=_colour(name, i), linewidth=1.6, label=name)
    first = next((p for p in paths.values() if p), None)
    if first:
        ax.plot(first[0][1], first[0][0], "o", color="tab:orange", markersize=6,
                linestyle="none", label="start")
        ax.plot(first[-1][1], first[-1][0], "*", color="tab:orange", markersize=9,
                linestyle="none", label="goal")
    ax.set_title(title or "paths")
    # below the map, never over it: a legend inside would hide obstacles and path cells
    n = sum(1 for p in paths.values() if p) + (2 if first else 0)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.04), ncol=min(max(n, 1), 6),
              fontsize=7, frameon=False)


def plot_convergence(ax, results: Mapping[str, PlanResult], title: str = "") -> None:
    """Length of the best-so-far path per iteration (the paper's convergence curve).

    IACA's best is the path of least S, so its length may rise when S falls.
    """
    for i, (name, r) in enumerate(results.items()):
        if r.best_length_per_iteration:
            its = np.arange(1, len(r.best_length_per_iteration) + 1)
            ax.plot(its, r.best_length_per_iteration, color=_colour(name, i), label=name)
    ax.set_xlabel("iteration")
    ax.set_ylabel("best path length")
    ax.set_title(title or "convergence curve")
    ax.legend(fontsize=7)


def plot_turns(ax, results: Mapping[str, PlanResult], title: str = "") -> None:
    """Turns of the best-so-far path per iteration (the paper's turns curve)."""
    for i, (name, r) in enumerate(results.items()):
        if r.best_turns_per_iteration:
            its = np.arange(1, len(r.best_turns_per_iteration) + 1)
            turns = np.array(r.best_turns_per_iteration, dtype=float)
            # before the first ant arrives there is no best path, hence no turn count
            turns[~np.isfinite(np.array(r.best_length_per_iteration, dtype=float))] = np.nan
            ax.step(its, turns, where="post", color=_colour(name, i), label=name)
    ax.set_xlabel("iteration")
    ax.set_ylabel("turns of best path")
    ax.set_title(title or "turns curve")
    ax.legend(fontsize=7)


def plan_figure(grid: np.ndarray, results: Mapping[str, PlanResult], title: str = ""):
    """One figure with three panels: (a) paths, (b) turns curve, (c) convergence curve."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8))
    plot_map(axes[0], grid, {n: r.path for n, r in results.items()}, f"(a) paths {title}")
    plot_turns(axes[1], results, f"(b) turns curve {title}")
    plot_convergence(axes[2], results, f"(c) convergence curve {title}")
    fig.tight_layout()
    return fig


def save_figure(fig, path: str | Path, dpi: int = 120) -> None:
    """Save a figure as PNG atomically (temp file in the same folder, then ``os.replace``)."""
    import matplotlib.pyplot as plt

    path = Path(path)
    fd, tmp = tempfile.mkstemp(suffix=".png", dir=path.parent or ".")
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=dpi, format="png")
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # mkstemp makes 0600; the PNG is for everyone to read
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
        plt.close(fig)
