"""``dmfb info PROBLEM [--json]``: chip size, subproblems, nets, droplets, blockages, deadline.

>>> import argparse
>>> sub = argparse.ArgumentParser().add_subparsers()
>>> register(sub)
>>> summarize(__import__("dmfb.io").io.load_problem("in-vitro_2"))["three_pin_nets"]
6
"""

from __future__ import annotations

import argparse
import json

from dmfb.model import Problem


def summarize(problem: Problem) -> dict:
    """The facts ``dmfb info`` prints, as a JSON-ready dict."""
    subs = problem.subproblems
    per = []
    for s in subs:
        drops = s.droplets()
        per.append({
            "index": s.index,
            "nets": len(s.nets),
            "droplets": len(drops),
            "three_pin_nets": sum(n.is_three_pin for n in s.nets),
            "blockages": len(s.blocks),
            "blocked_cells": len({c for b in s.blocks for c in b.cells()}),
            "waste_nets": sum(n.to_waste for n in s.nets),
            "waiting_droplets": sum(d.source == d.sink for d in drops),
            "timing_constraint": problem.deadline(s),
        })
    total = lambda key: sum(p[key] for p in per)  # noqa: E731
    return {
        "name": problem.name,
        "source": problem.source,
        "width": problem.width,
        "height": problem.height,
        "subproblems": len(subs),
        "nets": total("nets"),
        "droplets": total("droplets"),
        "three_pin_nets": total("three_pin_nets"),
        "max_nets_per_subproblem": max((p["nets"] for p in per), default=0),
        "blockages": total("blockages"),
        "waste_nets": total("waste_nets"),
        "waiting_droplets": total("waiting_droplets"),
        "timing_constraint": problem.timing_constraint,
        "per_subproblem": per,
    }


def _cycles(value: int | None) -> str:
    return "none" if value is None else f"{value} cycles"


def format_text(info: dict, per_subproblem: bool = False) -> str:
    """The human-readable ``dmfb info`` report."""
    lines = [
        f"{info['name']}: {info['width']} x {info['height']} electrode array",
        f"  subproblems          {info['subproblems']}",
        f"  nets                 {info['nets']} ({info['three_pin_nets']} 3-pin, "
        f"{info['waste_nets']} to waste; at most {info['max_nets_per_subproblem']} "
        "per subproblem)",
        f"  droplets             {info['droplets']} ({info['waiting_droplets']} waiting in place)",
        f"  blockages            {info['blockages']}",
        f"  timing constraint    {_cycles(info['timing_constraint'])}",
    ]
    if per_subproblem:
        lines.append("")
        lines.append("  subproblem  nets  3-pin  droplets  blockages  blocked cells  deadline")
        for p in info["per_subproblem"]:
            deadline = "-" if p["timing_constraint"] is None else p["timing_constraint"]
            lines.append(f"  {p['index']:>10}  {p['nets']:>4}  {p['three_pin_nets']:>5}  "
                         f"{p['droplets']:>8}  {p['blockages']:>9}  {p['blocked_cells']:>13}  "
                         f"{deadline:>8}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Print the facts about ``args.problem``."""
    from dmfb.io import load_problem

    info = summarize(load_problem(args.problem))
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        print(format_text(info, args.per_subproblem))
    return 0


def register(subparsers) -> None:
    """Add the ``info`` subcommand."""
    p = subparsers.add_parser(
        "info", help="describe a problem: chip, subproblems, nets, droplets, blockages",
        description="Describe a problem (a bundled name such as in-vitro_1 or "
        "suite1/test_24_24_3, or a file in the assay, suite or JSON format).")
    p.add_argument("problem", metavar="PROBLEM", help="bundled benchmark name or file")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument("--per-subproblem", action="store_true",
                   help="also print one line per subproblem")
    p.set_defaults(func=run)
