"""``dmfb synth ASSAY [--arch ARCH] [-o DIR] [--json]``: synthesise a bioassay end to end.

Schedules the sequencing graph (CP-SAT or list scheduler), binds and places it on the
chip's module sites, routes every step's transfers, builds the electrode actuation and
checks the whole flow with :mod:`dmfb.flowcheck`. With ``-o DIR`` it writes the schedule
(JSON and a Gantt PNG), one placement PNG per routing step, the routing subproblems
(classic assay format) and their solution (JSON), the actuation (text and ``.npy``) and
BioViz ``.bio`` files. Exit status 0 when the flow validator accepts, 1 otherwise.

>>> import argparse
>>> sub = argparse.ArgumentParser().add_subparsers()
>>> register(sub)
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from dmfb.errors import InputError


def _save_png(fig, path: Path) -> None:
    import tempfile

    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".png")
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=90)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def gantt(result, path: Path) -> None:
    """A Gantt chart of the schedule: one row per resource, one bar per operation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sched, assay = result.schedule, result.assay
    rows = [r.name for r in result.arch.reservoirs] + [s.name for s in result.arch.sites]
    used = [r for r in rows if any(v.resource == r for v in sched.slots.values())]
    colours = {"DISPENSE": "#8ab6d6", "MIX": "#f4a261", "SPLIT": "#e9c46a", "DILUTE": "#e76f51",
               "DETECT": "#2a9d8f", "HEAT": "#d62828", "OUTPUT": "#6c757d"}
    fig, ax = plt.subplots(figsize=(10, 0.35 * len(used) + 1.5))
    for n, v in sched.slots.items():
        y = used.index(v.resource)
        kind = assay.op(n).kind
        width = max(v.end - v.start, 0.3)
        ax.barh(y, width, left=v.start, color=colours[kind], edgecolor="black", lw=0.4)
        if v.hold > v.end and kind != "OUTPUT":
            ax.barh(y, v.hold - v.end, left=v.end, color="none", edgecolor="grey", hatch="//",
                    lw=0.3)
    ax.set_yticks(range(len(used)), used, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("time (s); hatched: droplet waiting on the resource")
    ax.set_title(f"{assay.name} on {result.arch.name}: makespan {sched.makespan} s "
                 f"(lower bound {sched.lower_bound} s, {sched.status})")
    from matplotlib.patches import Patch

    ax.legend(handles=[Patch(color=c, label=k) for k, c in colours.items()
                       if any(assay.op(n).kind == k for n in sched.slots)], fontsize=7,
              loc="lower right")
    fig.tight_layout()
    _save_png(fig, path)
    plt.close(fig)


def placement(result, k: int, path: Path) -> None:
    """The chip at routing step ``k``: sites (running ones filled), ports, the routes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    arch = result.arch
    sub = result.problem.subproblem(k)
    ss = next(s for s in result.solution.subproblems if s.index == k)
    t = result.times[k - 1]
    fig, ax = plt.subplots(figsize=(4.2, 5))
    for b in sub.blocks:
        ax.add_patch(Rectangle((b.x1 - 0.5, b.y1 - 0.5), b.x2 - b.x1 + 1, b.y2 - b.y1 + 1,
                               color="#cccccc"))
    for s in arch.sites:
        r = s.rect
        ax.add_patch(Rectangle((r.x1 - 0.5, r.y1 - 0.5), r.x2 - r.x1 + 1, r.y2 - r.y1 + 1,
                               fill=False, edgecolor="#555555", lw=1))
        ax.text(r.x1, r.y2, s.name, fontsize=6, va="top")
    for res in arch.reservoirs:
        x, y = arch.port(res)
        ax.plot(x, y, marker="s", color="#1d3557" if res.kind == "input" else "#e63946", ms=6)
    for d in ss.droplets:
        xs, ys = zip(*d.route, strict=True)
        ax.plot(xs, ys, lw=1.2)
        ax.plot(xs[0], ys[0], "o", ms=3, color="black")
        ax.plot(xs[-1], ys[-1], "x", ms=5, color="black")
    ax.set_xlim(-0.5, arch.width - 0.5)
    ax.set_ylim(-0.5, arch.height - 0.5)
    ax.set_aspect("equal")
    ax.set_xticks(range(arch.width))
    ax.set_yticks(range(arch.height))
    ax.tick_params(labelsize=5)
    ax.grid(lw=0.2)
    ax.set_title(f"t = {t} s, step {k}: {ss.latest_arrival} cycles", fontsize=8)
    fig.tight_layout()
    _save_png(fig, path)
    plt.close(fig)


def write_outputs(result, folder: Path) -> dict[str, str]:
    """Write every file of ``result`` under ``folder``; returns key -> path."""
    from dmfb.actuation import save_actuation_npy, write_actuation_text
    from dmfb.formats.assay import write_assay
    from dmfb.formats.bio import write_bio
    from dmfb.formats.jsonfmt import write_solution_json
    from dmfb.io import atomic_write_text

    folder.mkdir(parents=True, exist_ok=True)
    files: dict[str, str] = {}
    doc = result.schedule.to_dict()
    doc["violations"] = list(result.violations)
    path = folder / "schedule.json"
    atomic_write_text(path, json.dumps(doc, indent=1) + "\n")
    files["schedule"] = str(path)
    path = folder / "gantt.png"
    gantt(result, path)
    files["gantt"] = str(path)
    path = folder / "problem.in"
    atomic_write_text(path, write_assay(result.problem))
    files["problem"] = str(path)
    path = folder / "solution.json"
    atomic_write_text(path, write_solution_json(result.solution))
    files["solution"] = str(path)
    (folder / "placement").mkdir(exist_ok=True)
    (folder / "bio").mkdir(exist_ok=True)
    for sub in result.problem.subproblems:
        placement(result, sub.index, folder / "placement" / f"step_{sub.index:02d}.png")
        ss = next(s for s in result.solution.subproblems if s.index == sub.index)
        if ss.routed:
            atomic_write_text(folder / "bio" / f"step_{sub.index:02d}.bio",
                              write_bio(result.problem, result.solution, sub.index))
    files["placement"] = str(folder / "placement")
    files["bio"] = str(folder / "bio")
    if result.actuation is not None:
        path = folder / "actuation.txt"
        atomic_write_text(path, write_actuation_text(result.actuation))
        files["actuation"] = str(path)
        save_actuation_npy(result.actuation, folder / "actuation.npy")
        files["actuation_npy"] = str(folder / "actuation.npy")
    return files


def summary(result, files: dict[str, str]) -> dict:
    """The ``--json`` object of a synthesis."""
    s = result.schedule
    return {
        "assay": result.assay.name,
        "arch": result.arch.name,
        "scheduler": s.method,
        "schedule_status": s.status,
        "router": result.router,
        "seed": result.seed,
        "makespan_s": s.makespan,
        "makespan_lower_bound_s": s.lower_bound,
        "bounds": s.bounds,
        "routing_steps": len(result.problem.subproblems),
        "routing_cycles": result.routing_cycles,
        "steps_over_20_cycles": result.over_limit,
        "steps_over_20_cycles_unproven": result.over_limit_unproven,
        "used_cells": result.used_cells,
        "actuation_cycles": result.actuation.cycles if result.actuation is not None else None,
        "cpu_s": {k: round(v, 3) for k, v in result.cpu.items()},
        "violations": list(result.violations),
        "files": files,
    }


def run(args: argparse.Namespace) -> int:
    """Synthesise ``args.assay``; 0 when the flow validator accepts the result."""
    from dmfb.formats.bioassay_json import load_architecture, load_assay
    from scheduler.synthesis import synthesize

    assay = load_assay(args.assay)
    arch_name = args.arch or assay.arch
    if not arch_name:
        raise InputError(f"assay {assay.name} names no architecture; give --arch")
    arch = load_architecture(arch_name)
    if not args.max_time > 0 or args.max_time == float("inf"):
        raise InputError(f"--max-time must be a positive finite number, not {args.max_time:g}")
    if not 0 <= args.seed < 2**31:
        raise InputError(f"--seed must be an integer in 0..{2**31 - 1}, not {args.seed}")
    result = synthesize(assay, arch, scheduler=args.scheduler, router=args.router,
                        seed=args.seed, max_time=args.max_time, improve=args.improve)
    files = write_outputs(result, Path(args.output)) if args.output else {}
    doc = summary(result, files)
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        s = result.schedule
        print(f"{assay.name} on {arch.name}: makespan {s.makespan} s (lower bound "
              f"{s.lower_bound} s, {s.method} {s.status}); {doc['routing_steps']} routing "
              f"steps, {doc['routing_cycles']} cycles ({doc['steps_over_20_cycles']} over 20, "
              f"{doc['steps_over_20_cycles_unproven']} of them not proven needed), "
              f"{doc['used_cells']} used cells")
        print("CPU: " + ", ".join(f"{k} {v:.2f} s" for k, v in result.cpu.items()))
        for v in result.violations:
            print(f"violation: {v}")
        print("flow: valid" if not result.violations else
              f"flow: {len(result.violations)} violation(s)")
        for key, path in files.items():
            print(f"wrote {key}: {path}")
    return 0 if not result.violations else 1


def register(subparsers) -> None:
    """Add the ``synth`` subcommand."""
    p = subparsers.add_parser(
        "synth",
        help="synthesise a bioassay: schedule, placement, routes, electrode actuation",
        description="Schedule, bind, place and route a sequencing graph on a chip, build "
        "its electrode actuation and check the whole flow. ASSAY is a bundled name (pcr, "
        "ivd_2x2 ... ivd_4x4, protein) or a dmfb-bioassay/1 JSON or MFSim DAG file.",
    )
    p.add_argument("assay", metavar="ASSAY", help="bundled assay name or file")
    p.add_argument("--arch", metavar="ARCH", help="architecture name or file (default: the "
                   "assay's own)")
    p.add_argument("-o", "--output", metavar="DIR", help="write every output file here")
    p.add_argument("--scheduler", choices=("cpsat", "list"), default="cpsat",
                   help="scheduler (default: cpsat)")
    p.add_argument("--router", choices=("iaca", "astar", "cpsat"), default="iaca",
                   help="router for the steps (default: iaca)")
    p.add_argument("--improve", action="store_true",
                   help="let the router improve its first routes (slower)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    p.add_argument("--max-time", type=float, default=3.0, metavar="T",
                   help="CP-SAT deterministic time budget (work units, default 3)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)
