"""Whole-flow synthesis of the 7 standard assays, against MFSim's figures.

Every result is checked by :func:`dmfb.flowcheck.check_flow` (through ``synthesize``) before
it is counted; the peer figures are MFSim's routers on the same chips, on this machine
(``../shared/benchmarks/synthesis/README.md``, read from its copy in
``benchmarks/data/mfsim_synthesis.json``). Run::

    .venv/bin/python benchmarks/synthesis_tables.py [--router iaca] [--seed 0]
        [--assays pcr ivd_2x2 ...] [--max-time 3] [-o benchmarks/results/synthesis_iaca]

writes ``<out>.json`` and ``<out>.md`` (atomically) and prints the table.

>>> PEERS["pcr"]["best"], PEERS["protein"]["steps"]
(44, 108)
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from benchmarks._common import machine  # noqa: E402
from dmfb.formats.bioassay_json import bundled_assays, load_architecture, load_assay  # noqa: E402
from dmfb.io import atomic_write_text  # noqa: E402


def _peers() -> dict[str, dict]:
    """MFSim's figures per assay (``benchmarks/data/mfsim_synthesis.json``, copied from
    ``../shared/benchmarks/synthesis/README.md``): schedule steps and the summed routing cycles
    of its Roy maze router, BioRoute and Cho & Pan; ``best`` the least of them."""
    data = json.loads((HERE / "data" / "mfsim_synthesis.json").read_text())["assays"]
    out = {}
    for name, rec in data.items():
        row = {k: rec[k] for k in ("steps", "roy", "bioroute", "chopan")}
        row["best"] = min(v for k, v in row.items() if k != "steps" and v is not None)
        out[name] = row
    return out


PEERS = _peers()


def run_one(name: str, router: str, seed: int, max_time: float, scheduler: str) -> dict:
    """Synthesise one bundled assay; the measured figures as a dict."""
    from scheduler.synthesis import synthesize

    assay = load_assay(name)
    arch = load_architecture(assay.arch)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    r = synthesize(assay, arch, scheduler=scheduler, router=router, seed=seed,
                   max_time=max_time)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    s = r.schedule
    return {
        "assay": name, "arch": arch.name, "makespan_s": s.makespan,
        "lower_bound_s": s.lower_bound, "status": s.status, "bounds": s.bounds,
        "steps_with_routing": len(r.problem.subproblems),
        "routing_cycles": r.routing_cycles if not r.violations else None,
        "over_20": r.over_limit,
        # Over 20 cycles without a proof (bound > 20) that the step's schedule forces it.
        "over_20_unproven": r.over_limit_unproven,
        "max_step": max((x.latest_arrival for x in
                                                 r.solution.subproblems), default=0),
        "used_cells": r.used_cells, "violations": r.violations,
        "actuation_cycles": r.actuation.cycles if r.actuation is not None else None,
        "cpu_s": {k: round(v, 3) for k, v in r.cpu.items()}, "cpu_total_s": round(cpu, 3),
        "wall_s": round(wall, 3), "peer": PEERS.get(name),
    }


def table(rows: list[dict]) -> str:
    """The Markdown table of ``rows``."""
    out = ["| assay | makespan s (LB, status) | steps w/ routing | routing cycles | "
           "MFSim best (Roy) | steps > 20 cycles (not proven needed) | used cells | violations | "
           "CPU s | wall s |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        peer = r["peer"] or {}
        cyc = "-" if r["routing_cycles"] is None else str(r["routing_cycles"])
        mark = ""
        if r["routing_cycles"] is not None and peer.get("best") is not None:
            mark = " (<=)" if r["routing_cycles"] <= peer["best"] else " (>)"
        out.append(
            f"| {r['assay']} | {r['makespan_s']} ({r['lower_bound_s']}, {r['status']}) | "
            f"{r['steps_with_routing']} | {cyc}{mark} | {peer.get('best', '-')} "
            f"({peer.get('steps', '-')} steps) | {r['over_20']} ({r['over_20_unproven']}; "
            f"max {r['max_step']}) | "
            f"{r['used_cells']} | {len(r['violations'])} | {r['cpu_total_s']:.2f} | "
            f"{r['wall_s']:.2f} |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    """Run the table; exit 0 if every assay was synthesised with zero violations."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--router", default="iaca")
    ap.add_argument("--scheduler", default="cpsat", choices=("cpsat", "list"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-time", type=float, default=3.0)
    ap.add_argument("--assays", nargs="*", default=None)
    ap.add_argument("-o", "--output", default=None, help="write OUT.json and OUT.md")
    args = ap.parse_args(argv)
    names = args.assays or bundled_assays()
    head = (f"synthesis, router {args.router}, scheduler {args.scheduler} (CP-SAT deterministic "
            f"budget {args.max_time}), seed {args.seed}; {machine()}")
    print(head, flush=True)
    rows = []
    for name in names:
        rows.append(run_one(name, args.router, args.seed, args.max_time, args.scheduler))
        r = rows[-1]
        print(f"{name}: makespan {r['makespan_s']} (LB {r['lower_bound_s']}, {r['status']}), "
              f"cycles {r['routing_cycles']}, violations {len(r['violations'])}, "
              f"wall {r['wall_s']:.2f} s", flush=True)
    text = table(rows)
    print(text)
    if args.output:
        doc = {"machine": head, "router": args.router, "seed": args.seed,
               "max_time": args.max_time, "scheduler": args.scheduler, "rows": rows,
               "finished": f"load after: {machine()}"}
        atomic_write_text(f"{args.output}.json", json.dumps(doc, indent=1) + "\n")
        atomic_write_text(f"{args.output}.md", f"{head}\n\n{text}\n")
    return 0 if all(not r["violations"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
