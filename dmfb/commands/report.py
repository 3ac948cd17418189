"""``dmfb report RESULTS.jsonl [...] -o report.html``: a campaign's tables and plots, one file.

Per suite and solver: tasks, routed, failed, the sum of latest arrivals over the tasks that
routed every subproblem, the gap to the lower bound (or optimum), CPU and wall time; then per
problem and solver over the seeds; then single-robot sweeps. The matplotlib plots are
embedded as PNG data, so the page needs nothing else.

>>> rows = [{"kind": "route", "suite": "assays", "label": "astar", "problem": "p", "seed": 0,
...          "status": "ok", "latest_arrival": 30, "lower_bound": 28, "gap": 2, "cpu_s": 1.0,
...          "wall_s": 1.5}]
>>> summary(rows)[0]["sum T"], summary(rows)[0]["gap %"]
(30, 7.1)
"""

from __future__ import annotations

import argparse
import base64
import html
import io
import statistics
from collections.abc import Sequence

FAILED = ("error", "invalid", "timeout", "memory", "killed")


def _group(rows: Sequence[dict], *keys: str) -> dict[tuple, list[dict]]:
    out: dict[tuple, list[dict]] = {}
    for r in rows:
        out.setdefault(tuple(r.get(k) for k in keys), []).append(r)
    return out


def summary(rows: Sequence[dict]) -> list[dict]:
    """One line per (suite, solver label) of the routing rows."""
    out = []
    routing = [r for r in rows if r.get("kind", "route") == "route"]
    for (suite, label), rs in _group(routing, "suite", "label").items():
        ok = [r for r in rs if r["status"] == "ok"]
        bounded = [r for r in ok if r.get("lower_bound") is not None]
        lb = sum(r["lower_bound"] for r in bounded)
        gap = sum(r["gap"] for r in bounded)
        out.append({
            "suite": suite, "solver": label, "tasks": len(rs), "routed": len(ok),
            "unrouted": sum(r["status"] == "unrouted" for r in rs),
            "failed": sum(r["status"] in FAILED for r in rs),
            "sum T": sum(r["latest_arrival"] for r in ok),
            "gap %": round(100.0 * gap / lb, 1) if lb else None,
            "at bound": sum(r.get("gap") == 0 for r in bounded),
            "CPU s": round(sum(r.get("cpu_s") or 0 for r in rs), 1),
            "mean wall s": round(statistics.fmean([r.get("wall_s") or 0 for r in rs]), 2),
        })
    return sorted(out, key=lambda d: (str(d["suite"]), str(d["solver"])))


def per_problem(rows: Sequence[dict]) -> list[dict]:
    """One line per (problem, solver label): latest arrival over the seeds."""
    out = []
    routing = [r for r in rows if r.get("kind", "route") == "route"]
    for (problem, label), rs in _group(routing, "problem", "label").items():
        ts = [r["latest_arrival"] for r in rs if r["status"] == "ok"]
        out.append({
            "problem": problem, "solver": label, "seeds": len(rs), "routed": len(ts),
            "min T": min(ts) if ts else None,
            "mean T": round(statistics.fmean(ts), 2) if ts else None,
            "max T": max(ts) if ts else None,
            "bound": next((r["lower_bound"] for r in rs if r.get("lower_bound") is not None),
                          None),
            "cells": round(statistics.fmean([r["cells"] for r in rs if r.get("cells")]), 1)
            if any(r.get("cells") for r in rs) else None,
            "statuses": ", ".join(sorted({r["status"] for r in rs})),
        })
    return sorted(out, key=lambda d: (str(d["problem"]), str(d["solver"])))


def plan_table(rows: Sequence[dict]) -> list[dict]:
    """One line per (map, planner label) of the plan rows."""
    out = []
    plans = [r for r in rows if r.get("kind") == "plan"]
    for (m, label), rs in _group(plans, "problem", "label").items():
        found = [r for r in rs if r["status"] == "ok"]
        out.append({
            "map": m, "planner": label, "seeds": len(rs), "found": len(found),
            "mean score": round(statistics.fmean([r["score"] for r in found]), 3)
            if found else None,
            "optimum": rs[0].get("optimum"),
            "mean gap": round(statistics.fmean([r["gap"] for r in found]), 3) if found else None,
            "mean CPU s": round(statistics.fmean([r.get("cpu_s") or 0 for r in rs]), 3),
        })
    return out


def _table(title: str, lines: list[dict]) -> str:
    if not lines:
        return ""
    keys = list(lines[0])
    head = "".join(f"<th>{html.escape(k)}</th>" for k in keys)
    body = "".join(
        "<tr>" + "".join(f"<td>{'' if r[k] is None else html.escape(str(r[k]))}</td>"
                         for k in keys) + "</tr>" for r in lines)
    return f"<h2>{html.escape(title)}</h2><table><tr>{head}</tr>{body}</table>"


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    data = base64.b64encode(buf.getvalue()).decode()
    return f'<img alt="plot" src="data:image/png;base64,{data}">'


def plots(rows: Sequence[dict]) -> list[str]:
    """The embedded figures: sum T per suite and solver, gap and CPU time per solver."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = []
    lines = summary(rows)
    if lines:
        suites = sorted({str(d["suite"]) for d in lines})
        solvers = sorted({str(d["solver"]) for d in lines})
        fig, ax = plt.subplots(figsize=(7, 3.2))
        width = 0.8 / max(len(solvers), 1)
        for i, s in enumerate(solvers):
            vals = [next((d["sum T"] for d in lines if str(d["suite"]) == su
                          and str(d["solver"]) == s), 0) for su in suites]
            ax.bar([j + i * width for j in range(len(suites))], vals, width, label=s)
        ax.set_xticks([j + width * (len(solvers) - 1) / 2 for j in range(len(suites))], suites)
        ax.set_ylabel("sum of latest arrivals (routed tasks)")
        ax.legend(fontsize=8)
        out.append(_png(fig))
        routing = [r for r in rows if r.get("kind", "route") == "route"]
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.2))
        groups = _group(routing, "label")
        names = sorted(groups, key=str)
        gaps = [[r["gap"] for r in groups[n] if r.get("gap") is not None] or [0] for n in names]
        cpus = [[r.get("cpu_s") or 0 for r in groups[n]] for n in names]
        labels = [str(n[0]) for n in names]
        a1.boxplot(gaps, tick_labels=labels)
        a1.set_ylabel("gap to the bound (cycles)")
        a2.boxplot(cpus, tick_labels=labels)
        a2.set_ylabel("CPU s per task")
        a2.set_yscale("log")
        out.append(_png(fig))
    return out


def render(rows: Sequence[dict], title: str = "Campaign report") -> str:
    """The whole report page."""
    from collections import Counter

    counts = Counter(r["status"] for r in rows)
    versions = sorted({str(r.get("version")) for r in rows})
    parts = [
        f"<h1>{html.escape(title)}</h1>",
        f"<p>{len(rows)} rows; statuses: "
        + ", ".join(f"{html.escape(k)} {v}" for k, v in sorted(counts.items()))
        + f"; package version {html.escape(', '.join(versions))}.</p>",
        _table("Per suite and solver", summary(rows)),
        *plots(rows),
        _table("Per problem and solver (over the seeds)", per_problem(rows)),
        _table("Single-robot sweeps", plan_table(rows)),
    ]
    failed = [r for r in rows if r["status"] in FAILED]
    if failed:
        parts.append(_table("Failed tasks", [
            {"problem": r["problem"], "solver": r.get("label"), "seed": r.get("seed"),
             "status": r["status"], "reason": r.get("reason", "")} for r in failed]))
    style = ("body{font:14px/1.4 system-ui,sans-serif;margin:16px;color:#222}"
             "table{border-collapse:collapse;margin:6px 0 14px}"
             "td,th{border:1px solid #ccc;padding:2px 7px;text-align:right}"
             "th{background:#eee}td:first-child,td:nth-child(2){text-align:left}"
             "h2{font-size:16px;margin-top:18px}img{margin:6px 12px 6px 0}")
    return (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>'
            f"{html.escape(title)}</title><style>{style}</style></head><body>"
            + "\n".join(p for p in parts if p) + "</body></html>\n")


def run(args: argparse.Namespace) -> int:
    """Read the rows and write the report."""
    from pathlib import Path

    from dmfb.errors import InputError
    from dmfb.io import atomic_write_text
    from scheduler.campaign import read_rows

    if Path(args.output).suffix.lower() not in (".html", ".htm"):
        raise InputError("the report is an HTML page: name it FILE.html", file=args.output)
    rows = []
    for path in args.results:
        if not Path(path).is_file():
            raise InputError("no such results file", file=path)
        rows.extend(read_rows(path))
    if not rows:
        raise InputError("no rows in the results", file=args.results[0])
    atomic_write_text(args.output, render(rows, args.title or "Campaign report"))
    print(f"wrote {args.output} ({len(rows)} rows)")
    return 0


def register(subparsers) -> None:
    """Add the ``report`` subcommand."""
    p = subparsers.add_parser(
        "report",
        help="HTML report (tables + plots) of campaign results",
        description="Summarise dmfb batch results: per suite and solver, per problem, plan "
        "sweeps and failed tasks, with embedded plots, in one self-contained HTML file.",
    )
    p.add_argument("results", nargs="+", metavar="RESULTS.jsonl", help="dmfb batch output")
    p.add_argument("-o", "--output", required=True, metavar="report.html", help="page to write")
    p.add_argument("--title", help="page title")
    p.set_defaults(func=run)
