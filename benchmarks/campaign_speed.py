"""The campaign engine's speed-up: the same tasks one after another, then on a local cluster.

Runs the campaign ``PROBLEMS x SOLVERS x SEEDS`` twice through :mod:`scheduler.campaign`:
``--workers 0`` (no dask, one task after another in this process, each task in its forked
child exactly as on a worker) and on an embedded ``LocalCluster`` of ``--workers N`` processes
(cluster start-up included in the time). It prints both wall times, their ratio, the summed
task CPU seconds, whether every row agrees (all but the measured keys: CPU, wall, memory,
worker), the load average before, between and after, and the machine. "Cores busy" is the
tasks' CPU seconds over the wall time: on a machine shared with other users' sessions (Linux
shares CPU fairly between sessions, not processes, when autogroup is on) it shows what share
the campaign actually got.

Usage::

    python benchmarks/campaign_speed.py                         # all bundled, iaca+astar, 3 seeds
    python benchmarks/campaign_speed.py assays suite2 --seeds 0,1,2
    python benchmarks/campaign_speed.py assays --order parallel-first
    python benchmarks/campaign_speed.py assays suite2 --whole       # no split assays

Writes ``benchmarks/results/campaign_speed.json`` (``--out`` to change).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

from dmfb.io import atomic_write_text
from scheduler import campaign as cp

HERE = Path(__file__).resolve().parent
QUIET = 1.5
"""A 1-minute load average below this at the start counts as a quiet machine."""


def machine() -> dict:
    """The machine and its load (1, 5, 15 min) now."""
    return {"node": platform.node(), "machine": platform.machine(),
            "cpus": os.cpu_count(), "python": platform.python_version(),
            "load": [round(x, 2) for x in os.getloadavg()]}


def _same(row: dict) -> dict:
    return {k: v for k, v in cp.comparable(row).items() if k not in ("solution",)}


def main() -> None:
    """Run the comparison and print/write the figures."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("problems", nargs="*", default=["all"])
    ap.add_argument("--solvers", default="iaca,astar")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--order", choices=("sequential-first", "parallel-first"),
                    default="sequential-first")
    ap.add_argument("--whole", action="store_true",
                    help="on the cluster, run every task in one piece (no split assays)")
    ap.add_argument("--out", default=str(HERE / "results" / "campaign_speed.json"))
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    solvers = [(s, {}) for s in args.solvers.split(",")]
    tasks = cp.routing_tasks(args.problems, solvers, seeds)
    print(f"{len(tasks)} tasks: {' '.join(args.problems)} x {args.solvers} x seeds {seeds}; "
          f"machine {machine()}")
    load0 = machine()["load"][0]
    quiet = load0 < QUIET
    if not quiet:
        print(f"warning: load average {load0} >= {QUIET}: other processes "
              "share the cores, so the ratio measures them too")
    loads = {"before": machine()["load"]}
    runs = {}
    order = ["sequential", "parallel"]
    if args.order == "parallel-first":
        order.reverse()
    with tempfile.TemporaryDirectory() as tmp:
        for mode in order:
            workers = 0 if mode == "sequential" else args.workers
            t0 = time.perf_counter()
            res = cp.run_campaign(tasks, Path(tmp) / f"{mode}.jsonl", workers=workers,
                                  progress=False, split=not args.whole)
            wall = time.perf_counter() - t0
            runs[mode] = {"wall_s": round(wall, 2), "workers": res.workers,
                          "task_cpu_s": round(sum(r["cpu_s"] or 0 for r in res.rows), 2),
                          "task_wall_s": round(sum(r["wall_s"] or 0 for r in res.rows), 2),
                          "cores_busy": round(sum(r["cpu_s"] or 0 for r in res.rows) / wall, 2),
                          "statuses": _counts(res.rows), "rows": res.rows}
            loads[f"after {mode}"] = machine()["load"]
            print(f"{mode}: {wall:.1f} s wall, {runs[mode]['task_cpu_s']:.1f} task CPU s "
                  f"({runs[mode]['cores_busy']:.2f} cores busy on average), "
                  f"{res.workers} worker(s), statuses {runs[mode]['statuses']}, "
                  f"load {loads[f'after {mode}']}")
    seq, par = runs["sequential"], runs["parallel"]
    diffs = [(a["problem"], a["label"], a["seed"]) for a, b in zip(seq["rows"], par["rows"],
                                                                    strict=True)
             if _same(a) != _same(b)]
    ratio = par["wall_s"] / seq["wall_s"]
    shown = f": {diffs[:5]}" if diffs else ""
    print(f"ratio parallel/sequential wall: {ratio:.3f} (target <= 0.6); rows identical: "
          f"{not diffs} ({len(diffs)} of {len(tasks)} differ{shown})")
    doc = {"problems": args.problems, "solvers": args.solvers, "seeds": seeds,
           "tasks": len(tasks), "workers": args.workers, "order": args.order,
           "split": not args.whole, "quiet_at_start": quiet,
           "machine": machine(), "loads": loads, "ratio": round(ratio, 3),
           "identical_rows": not diffs, "differing": diffs,
           "sequential": {k: v for k, v in seq.items() if k != "rows"},
           "parallel": {k: v for k, v in par.items() if k != "rows"}}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(doc, indent=1) + "\n")
    print(f"wrote {args.out}")


def _counts(rows: list[dict]) -> dict:
    out: dict[str, int] = {}
    for r in rows:
        out[r["status"]] = out.get(r["status"], 0) + 1
    return out


if __name__ == "__main__":
    main()
