"""Pictures of a subproblem: the array, blockages, pins and routes; GIF animations of a solution.

matplotlib is imported here only (the commands import this module lazily) and only through
its object API with the Agg canvas, so importing it never changes a user's pyplot backend.
Every file is written through :func:`dmfb.io.atomic_output` (no partial file, ever).

>>> from dmfb.model import Net, Problem, Subproblem
>>> p = Problem("tiny", 6, 5, (Subproblem(1, (), (Net("a", ((0, 0),), (5, 4)),)),))
>>> ax = draw_problem(p, 1)
>>> tuple(float(v) for v in ax.get_xlim())
(-0.5, 5.5)
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

from matplotlib.animation import PillowWriter
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from dmfb.errors import InputError
from dmfb.io import atomic_output
from dmfb.model import Cell, DropletRoute, Problem, Solution, Subproblem, SubproblemSolution

_BLOCK_FACE = "#b8b8b8"
_GRID = "#d9d9d9"


_DASHES: tuple = ("-", (0, (5, 2)), (0, (1, 1.6)), (0, (6, 2, 1.5, 2)))
"""Line styles: solid for the first 20 droplets, then dashed, dotted, dash-dotted."""


def droplet_styles(n: int) -> list[tuple[tuple[float, float, float, float], object]]:
    """``n`` (colour, line style) pairs, distinct for up to 80 droplets.

    Up to 10: tab10; up to 20: tab20's ten dark hues, then its ten light ones; beyond 20 the
    same 20 colours again, dashed, then dotted, then dash-dotted. Every pin is also labelled
    with its net, so colour is never the only way to tell droplets apart.

    >>> styles = droplet_styles(45)
    >>> len(set(map(str, styles))), styles[0][1], styles[20][1] != "-"
    (45, '-', True)
    """
    from matplotlib import colormaps

    if n <= 10:
        cmap = colormaps["tab10"]
        return [(cmap(i), "-") for i in range(n)]
    cmap = colormaps["tab20"]
    order = [*range(0, 20, 2), *range(1, 20, 2)]
    return [(cmap(order[i % 20]), _DASHES[(i // 20) % len(_DASHES)]) for i in range(n)]


def droplet_colors(n: int) -> list[tuple[float, float, float, float]]:
    """``n`` colours, one per droplet (the colours of :func:`droplet_styles`)."""
    return [c for c, _ in droplet_styles(n)]


MAX_LEGEND = 80
"""Droplets beyond which the legend is left out (the pins keep their labels)."""
MAX_LABELS = 400
"""Droplets beyond which pins are not labelled (the picture would be all text)."""
MAX_DROPLETS = 2000
"""Droplets beyond which a subproblem is not drawn at all (refused up front)."""


def subproblem(problem: Problem, index: int) -> Subproblem:
    """Subproblem ``index`` of ``problem``, or :class:`InputError` naming the problem.

    Also refuses a subproblem with more than :data:`MAX_DROPLETS` droplets: no picture of it
    could be read, and drawing it would take minutes.
    """
    try:
        sub = problem.subproblem(index)
    except KeyError as exc:
        raise InputError(exc.args[0], file=problem.source or problem.name) from None
    n = sum(len(net.sources) for net in sub.nets)
    if n > MAX_DROPLETS:
        raise InputError(f"subproblem {index} has {n:,} droplets: too many to draw (at most "
                         f"{MAX_DROPLETS:,})", file=problem.source or problem.name)
    return sub


def _routes(solution: Solution | None, index: int) -> SubproblemSolution | None:
    if solution is None:
        return None
    for ss in solution.subproblems:
        if ss.index == index:
            return ss
    raise InputError(
        f"the solution has no subproblem {index} "
        f"(it has {', '.join(str(s.index) for s in solution.subproblems) or 'none'})"
    )


def _side(problem: Problem) -> float:
    """The array's longer side in inches."""
    return min(max(6.0 * max(problem.width, problem.height) / 16, 4.5), 9.0)


def _marker_size(problem: Problem) -> float:
    """Pin marker size in points: 9, smaller once a cell is smaller than the marker."""
    cell_pt = 72 * _side(problem) / max(problem.width, problem.height)
    return min(9.0, 0.7 * cell_pt)


def _new_axes(problem: Problem, extra_width: float = 0.0) -> Axes:
    side = _side(problem)
    scale = side / max(problem.width, problem.height)
    fig = Figure(
        figsize=(problem.width * scale + 0.8 + extra_width, problem.height * scale + 1.1),
        layout="constrained",
    )
    FigureCanvasAgg(fig)
    return fig.add_subplot(1, 1, 1)


def _draw_chip(ax: Axes, problem: Problem, sub: Subproblem) -> None:
    w, h = problem.width, problem.height
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(-0.5, h - 0.5)
    ax.set_aspect("equal")
    for x in range(w + 1):
        ax.plot([x - 0.5, x - 0.5], [-0.5, h - 0.5], color=_GRID, lw=0.6, zorder=0)
    for y in range(h + 1):
        ax.plot([-0.5, w - 0.5], [y - 0.5, y - 0.5], color=_GRID, lw=0.6, zorder=0)
    step = 1 if max(w, h) <= 16 else 2 if max(w, h) <= 32 else 4
    ax.set_xticks(range(0, w, step))
    ax.set_yticks(range(0, h, step))
    ax.tick_params(labelsize=7, length=2)
    ax.set_xlabel("x (electrode column; origin (0, 0) at the bottom left)", fontsize=7)
    ax.set_ylabel("y (electrode row)", fontsize=7)
    for b in sub.blocks:
        ax.add_patch(
            Rectangle(
                (b.x1 - 0.5, b.y1 - 0.5),
                b.x2 - b.x1 + 1,
                b.y2 - b.y1 + 1,
                facecolor=_BLOCK_FACE,
                edgecolor="#707070",
                hatch="//",
                lw=0.8,
                zorder=1,
            )
        )
        if b.name:
            ax.text(
                (b.x1 + b.x2) / 2,
                (b.y1 + b.y2) / 2,
                b.name,
                ha="center",
                va="center",
                fontsize=7,
                color="#303030",
                zorder=2,
                bbox={"facecolor": "white", "alpha": 0.6, "lw": 0, "pad": 0.5},
            )


def _pin_font(n: int) -> float:
    """The font size of net labels; 0 (no labels) past :data:`MAX_LABELS` droplets."""
    return 7.0 if n <= 12 else 6.5 if n <= 30 else 6.0 if n <= MAX_LABELS else 0.0


def _ink(color: object) -> object:
    """``color`` darkened enough to be read as text on white (tab20's light hues are not)."""
    from matplotlib.colors import to_rgb

    r, g, b = to_rgb(color)
    lum = 0.299 * r + 0.587 * g + 0.114 * b
    if lum <= 0.5:
        return (r, g, b)
    f = 0.5 / lum
    return (r * f, g * f, b * f)


def _tag(ax: Axes, cell: Cell, text: str, color: object, size: float, alpha: float,
         where: tuple[float, float]) -> None:
    """A net id in its colour next to a pin, on a white patch so that lines do not hide it."""
    if size <= 0:
        return
    ax.annotate(text, cell, xytext=where, textcoords="offset points", fontsize=size,
                color=_ink(color), fontweight="bold", alpha=alpha, zorder=7, ha="left", va="center",
                bbox={"facecolor": "white", "alpha": 0.75 * alpha, "lw": 0, "pad": 0.2})


def _draw_pins(ax: Axes, problem: Problem, sub: Subproblem, styles: Sequence,
               alpha: float = 1.0) -> None:
    """Sources as circles, sinks as squares (``W`` on the waste reservoir), per net colour;
    each labelled with its net id (nets sharing a sink are listed together)."""
    size = _pin_font(len(styles))
    ms = _marker_size(problem)
    k = 0
    sinks: dict[Cell, list[tuple[str, object]]] = {}
    for net in sub.nets:
        first = styles[k][0]
        for src in net.sources:
            color = styles[k][0]
            ax.plot(*src, marker="o", ms=ms, mfc="white", mec=color, mew=ms / 4, alpha=alpha,
                    zorder=4)
            _tag(ax, src, net.name, color, size, alpha, (5, 5))
            k += 1
        ax.plot(
            *net.sink, marker="s", ms=ms * 1.1, mfc=first, mec="black", mew=1.0, alpha=alpha,
            zorder=4
        )
        sinks.setdefault(tuple(net.sink), []).append((net.name, first))
        if net.to_waste:
            ax.text(
                *net.sink,
                "W",
                ha="center",
                va="center",
                fontsize=6,
                color="white",
                fontweight="bold",
                zorder=5,
                alpha=alpha,
            )
    for cell, names in sinks.items():
        color = names[0][1] if len(names) == 1 else "#303030"
        _tag(ax, cell, ", ".join(n for n, _ in names), color, size, alpha, (5, -6))


def _offsets(n: int) -> list[float]:
    """Per-droplet offsets (in cells) so that routes over the same cells stay apart:
    consecutive droplets differ by at least 0.12 of a cell."""
    cycle = (0.0, 0.12, -0.12, 0.24, -0.24)
    return [cycle[i % len(cycle)] for i in range(max(n, 1))]


def _label(net: str, source: Cell, three_pin: bool) -> str:
    return f"{net} from ({source[0]},{source[1]})" if three_pin else net


def _legend(ax, title: str, handles=None, n: int = 0) -> None:
    """The droplet legend, outside the array on the right (two columns past 24 entries)."""
    if n > MAX_LEGEND:
        ax.text(1.02, 1.0, f"{n} droplets: no legend past {MAX_LEGEND}", fontsize=7,
                transform=ax.transAxes, va="top", ha="left", color="#404040")
        return
    extra = {} if handles is None else {"handles": handles}
    ax.legend(
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize=7 if n <= 24 else 6,
        frameon=False,
        title=title,
        title_fontsize=7,
        ncol=1 if n <= 24 else 2,
        handlelength=2.6,
        **extra,
    )


def _legend_width(n: int) -> float:
    return 2.4 if n <= 24 or n > MAX_LEGEND else 4.2


def _key(ax: Axes, text: str) -> None:
    ax.text(1.02, 0.0, text, transform=ax.transAxes, fontsize=6.5, va="bottom", ha="left",
            color="#404040")


def _auto_marks(n: int) -> int:
    """Cycle numbers per route: fewer as droplets multiply (the legend keeps arrivals)."""
    return 5 if n <= 6 else 3 if n <= 12 else 0


def draw_problem(
    problem: Problem,
    sub_index: int,
    solution: Solution | None = None,
    ax: Axes | None = None,
    *,
    marks: int | None = None,
) -> Axes:
    """Draw subproblem ``sub_index``: grid, blockages, sources (o), sinks (s), and routes.

    Every pin carries its net id. With a solution each droplet's route is a line in its own
    colour and style (:func:`droplet_styles`), offset a little from the others so that
    shared cells stay readable, with its cycle number at about ``marks`` points along it
    (default: 5, fewer for many droplets, none past 12) and its arrival in the legend;
    stalls are rings.
    """
    sub = subproblem(problem, sub_index)
    ss = _routes(solution, sub_index)
    drops = sub.droplets()
    if ax is None:
        ax = _new_axes(problem, extra_width=_legend_width(len(drops)))
    styles = droplet_styles(max(len(drops), 1))
    marks = _auto_marks(len(drops)) if marks is None else marks
    _draw_chip(ax, problem, sub)
    _draw_pins(ax, problem, sub, styles)
    title = f"{problem.name} - subproblem {sub_index}: {len(sub.nets)} nets"
    deadline = problem.deadline(sub)
    if ss is not None and not ss.routed:
        title += " (not routed)"
    if ss is not None and ss.routed:
        title += f", latest arrival {ss.latest_arrival} cycles"
        if deadline is not None:
            title += f" (timing constraint {deadline})"
        order = {(d.net.name, tuple(d.source)): i for i, d in enumerate(drops)}
        routes = sorted(ss.droplets, key=lambda r: order.get((r.net, tuple(r.source)), 99))
        offs = _offsets(len(routes))
        for n, r in enumerate(routes):
            i = order.get((r.net, tuple(r.source)), n)
            three = sum(1 for d in drops if d.net.name == r.net) == 2
            color, dash = styles[i % len(styles)]
            _draw_route(ax, r, color, dash, offs[n], marks, _label(r.net, r.source, three))
        _legend(ax, "droplet: arrival (cycle)", n=len(routes))
        key = ("o source  \u25a0 sink (W: waste reservoir), labelled with the net\n"
               + ("numbers on a route: cycle  " if marks else "") + "rings: stalls")
    else:
        from matplotlib.lines import Line2D

        handles = [
            Line2D(
                [],
                [],
                ls="none",
                marker="o",
                ms=7,
                mfc="white",
                mec=styles[i][0],
                mew=2,
                label=f"{d.net.name}: ({d.source[0]},{d.source[1]}) -> ({d.sink[0]},{d.sink[1]})",
            )
            for i, d in enumerate(drops)
        ]
        if handles:
            _legend(ax, "droplet: source -> sink", handles, n=len(handles))
        key = "o source  \u25a0 sink (W: waste reservoir), labelled with the net"
        if deadline is not None:
            title += f", timing constraint {deadline} cycles"
    _key(ax, key + "\nhatched: blockage")
    ax.set_title(title, fontsize=9)
    return ax


def _draw_route(
    ax: Axes, r: DropletRoute, color: object, dash: object, off: float, marks: int, label: str
) -> None:
    if not r.route:
        return
    xs = [c[0] + off for c in r.route]
    ys = [c[1] + off for c in r.route]
    ax.plot(
        xs,
        ys,
        color=color,
        ls=dash,
        lw=2.0,
        alpha=0.9,
        zorder=3,
        solid_capstyle="round",
        label=f"{label}: {r.arrival}",
    )
    stalls = [t for t in range(1, len(r.route)) if r.route[t] == r.route[t - 1]]
    if stalls:
        ax.plot(
            [xs[t] for t in stalls],
            [ys[t] for t in stalls],
            ls="none",
            marker="o",
            ms=7,
            mfc="none",
            mec=color,
            mew=1.2,
            zorder=3,
        )
    if marks <= 0 or not r.arrival:
        return
    every = max(1, math.ceil(r.arrival / marks))
    # Multiples of `every` short of the arrival (the legend has the arrival; the sink its net).
    shown = [t for t in range(every, r.arrival, every) if r.arrival - t > every / 2]
    for t in shown:
        ax.annotate(
            str(t),
            (xs[t], ys[t]),
            xytext=(3, 3),
            textcoords="offset points",
            fontsize=6.5,
            color=_ink(color),
            fontweight="bold",
            zorder=6,
            bbox={"facecolor": "white", "alpha": 0.7, "lw": 0, "pad": 0.3},
        )


def draw_frame(
    problem: Problem,
    solution: Solution,
    sub_index: int,
    t: int,
    ax: Axes | None = None,
    *,
    conflicts: dict[int, set[str]] | None = None,
) -> Axes:
    """Draw cycle ``t``: each droplet as a disc with its net id, its 3x3 fluidic exclusion
    zone shaded, its path so far; a legend of the droplets and a key beside the array.

    ``conflicts`` maps a cycle to droplet labels in violation then (drawn with a red rim).
    """
    from matplotlib.lines import Line2D

    from dmfb.validate import droplet_label

    sub = subproblem(problem, sub_index)
    ss = _routes(solution, sub_index)
    drops = sub.droplets()
    if ax is None:
        ax = _new_axes(problem, extra_width=_legend_width(len(drops)))
    styles = droplet_styles(max(len(drops), 1))
    size = _pin_font(len(drops))
    _draw_chip(ax, problem, sub)
    _draw_pins(ax, problem, sub, styles, alpha=0.35)
    order = {(d.net.name, tuple(d.source)): i for i, d in enumerate(drops)}
    bad = (conflicts or {}).get(t, set())
    routes = [r for r in (ss.droplets if ss else []) if r.route]
    latest = max((r.arrival for r in routes), default=0)
    drawn: set[tuple[str, Cell]] = set()
    handles = []
    for n, r in enumerate(routes):
        color, dash = styles[order.get((r.net, tuple(r.source)), n) % len(styles)]
        x, y = r.at(t)
        past = r.route[: min(t, r.arrival) + 1]
        ax.plot(
            [c[0] for c in past], [c[1] for c in past], color=color, ls=dash, lw=1.0, alpha=0.6,
            zorder=3
        )
        if (r.net, (x, y)) in drawn:
            continue  # the second droplet of a merged 3-pin net: drawn once, as the first
        drawn.add((r.net, (x, y)))
        ax.add_patch(
            Rectangle(
                (x - 1.5, y - 1.5),
                3,
                3,
                facecolor=color,
                alpha=0.16,
                edgecolor=color,
                lw=0.8,
                ls="--",
                zorder=2,
            )
        )
        hit = droplet_label(r.net, r.source) in bad
        ax.add_patch(
            Circle(
                (x, y),
                0.38,
                facecolor=color,
                edgecolor="red" if hit else "black",
                lw=2.2 if hit else 0.8,
                zorder=5,
            )
        )
        _tag(ax, (x, y), r.net, color, size, 1.0, (6, 6))
        state = "arrived" if t >= r.arrival else "moving"
        handles.append(Line2D([], [], ls=dash, color=color, marker="o", ms=6, mec="black",
                              mew=0.6, label=f"{r.net}: {state}"))
    if handles:
        _legend(ax, "droplet", handles, n=len(handles))
    _key(ax, "disc: droplet at this cycle, with its net\n"
         "dashed square: its 3x3 exclusion zone\n"
         "red rim: breaks a rule at this cycle\n"
         "line: its path so far; faint: sources/sinks\n"
         "hatched: blockage")
    state = "" if t < latest else " (all arrived)"
    ax.set_title(
        f"{problem.name} - subproblem {sub_index}: cycle {t} of {latest}{state}", fontsize=9
    )
    return ax


def save_figure(ax: Axes, path: str | os.PathLike, *, dpi: int = 120) -> None:
    """Write the figure holding ``ax`` to ``path`` (format from its suffix), atomically."""
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    with atomic_output(path) as tmp:
        ax.figure.savefig(tmp, format=fmt, dpi=dpi, bbox_inches="tight")


def save_show(
    problem: Problem,
    sub_index: int,
    path: str | os.PathLike,
    solution: Solution | None = None,
    *,
    dpi: int = 120,
) -> None:
    """Draw subproblem ``sub_index`` (with its routes if ``solution``) and write it to ``path``."""
    save_figure(draw_problem(problem, sub_index, solution), path, dpi=dpi)


def save_frame(
    problem: Problem, solution: Solution, sub_index: int, t: int, path: str | os.PathLike
) -> None:
    """Write one animation frame (cycle ``t``) as a still image."""
    save_figure(draw_frame(problem, solution, sub_index, t), path, dpi=100)


def _conflicts(problem: Problem, solution: Solution, sub_index: int) -> dict[int, set[str]]:
    from dmfb.validate import validate_subproblem

    ss = _routes(solution, sub_index)
    if ss is None or not ss.routed:
        return {}
    out: dict[int, set[str]] = {}
    for v in validate_subproblem(problem, problem.subproblem(sub_index), ss.droplets):
        if v.cycle is not None and v.rule in ("static", "dynamic", "blockage", "off-array"):
            out.setdefault(v.cycle, set()).update(v.droplets)
    return out


def save_animation(
    problem: Problem,
    solution: Solution,
    sub_index: int,
    path: str | os.PathLike,
    *,
    fps: float = 2.0,
    dpi: int = 80,
    hold: int = 2,
) -> int:
    """Write a GIF of subproblem ``sub_index``, one frame per cycle; returns the frame count.

    The last frame is held ``hold`` extra frames; droplets breaking a rule at a cycle get a
    red rim in its frame.
    """
    sub = subproblem(problem, sub_index)
    ss = _routes(solution, sub_index)
    if ss is None or not ss.routed:
        raise InputError(
            f"subproblem {sub.index} is not routed in the solution: nothing to animate"
        )
    latest = ss.latest_arrival
    conflicts = _conflicts(problem, solution, sub_index)
    from dmfb.progress import progress

    ax = _new_axes(problem, extra_width=_legend_width(len(sub.droplets())))
    fig = ax.figure
    frames = [*range(latest + 1), *([latest] * hold)]
    writer = PillowWriter(fps=fps)
    with (atomic_output(path, suffix=".gif") as tmp, writer.saving(fig, tmp, dpi),
          progress(len(frames), "animating") as bar):
        for t in frames:
            ax.clear()
            draw_frame(problem, solution, sub_index, t, ax, conflicts=conflicts)
            writer.grab_frame()
            if fig.get_layout_engine() is not None:
                fig.set_layout_engine("none")  # the first frame's layout serves every frame
            bar.advance(note=f"cycle {t}")
    return len(frames)
