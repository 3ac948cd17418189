"""``dmfb batch PROBLEM... [--solvers iaca,astar] [--seeds 0,1,2] -o RESULTS.jsonl``: a campaign.

Problems are bundled names, groups (``assays``, ``suite1``, ``suite2``, ``examples``, ``all``),
globs, folders or files; with ``--plan`` they are maps for single-robot sweeps. Tasks run on
``dask.distributed`` (an embedded cluster, one worker per core; ``--scheduler ADDR`` joins an
existing one; ``--workers 0`` runs them here one after another). Rows stream to the JSON-lines
file and a CSV beside it; rerunning skips the tasks already there. Exit status 0 when no
task failed (error, invalid, timeout, memory, killed), 1 otherwise, 2 on bad input.

>>> import argparse
>>> sub = argparse.ArgumentParser().add_subparsers()
>>> register(sub)
>>> parse_seeds("0,2,5-7")
[0, 2, 5, 6, 7]
>>> solver_specs("iaca,astar", ["iaca:ants=8", "improve=false"])
[('iaca', {'ants': 8, 'improve': False}), ('astar', {'improve': False})]
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

from dmfb.errors import InputError


def parse_seeds(text: str) -> list[int]:
    """``"0,1,2"`` or ``"0-4"`` (or a mix) as a list of seeds."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d+)\s*-\s*(\d+)", part)
        if m:
            out.extend(range(int(m[1]), int(m[2]) + 1))
        elif re.fullmatch(r"-?\d+", part):
            out.append(int(part))
        elif part:
            raise InputError(f"--seeds expects numbers or ranges like 0,1,5-9, not {text!r}")
    if not out:
        raise InputError("--seeds is empty")
    return out


def solver_specs(names: str, params: list[str] | None) -> list[tuple[str, dict]]:
    """``(solver, params)`` per name; ``-p KEY=VALUE`` goes to all, ``-p NAME:KEY=VALUE`` to one."""
    from dmfb.commands.route import parse_params

    solvers = [n.strip() for n in names.split(",") if n.strip()]
    if not solvers:
        raise InputError("--solvers is empty")
    out = []
    for s in solvers:
        mine = []
        for item in params or []:
            head, sep, rest = item.partition(":")
            if sep and "=" not in head:
                if head.strip() == s:
                    mine.append(rest)
                elif head.strip() not in solvers:
                    raise InputError(f"-p {item!r} names a solver not in --solvers")
            else:
                mine.append(item)
        out.append((s, parse_params(mine)))
    return out


def run(args: argparse.Namespace) -> int:
    """Run the campaign and print one summary line per solver; 1 if any task failed."""
    from scheduler import campaign as cp

    if args.config:
        tasks, opts = cp.load_campaign_file(args.config)
        if args.problems:
            raise InputError("give problems on the command line or in --config, not both")
    else:
        if not args.problems:
            raise InputError("name at least one problem (or map with --plan), or --config FILE")
        solvers = solver_specs(args.solvers or ("iaca" if args.plan else "iaca,astar"),
                               args.param)
        seeds = parse_seeds(args.seeds)
        if args.plan:
            tasks = cp.plan_tasks(args.problems, solvers, seeds)
        else:
            tasks = cp.routing_tasks(args.problems, solvers, seeds, time_limit=args.time_limit)
        opts = {}
    for flag, value in (("--cap", args.cap), ("--memory-mb", args.memory_mb),
                        ("--time-limit", args.time_limit)):
        if value is not None and value <= 0:
            raise InputError(f"{flag} must be positive, not {value:g}")
    if args.workers is not None:
        if args.workers < 0:
            raise InputError(f"--workers must be 0 (no dask) or positive, not {args.workers}")
        opts["workers"] = args.workers
    if args.scheduler:
        opts["scheduler_address"] = args.scheduler
    if args.cap is not None:
        opts["cap_s"] = args.cap
    if args.memory_mb is not None:
        opts["memory_mb"] = args.memory_mb
    out = Path(args.output)
    csv_path = Path(args.csv) if args.csv else out.with_suffix(".csv")
    if csv_path == out:
        raise InputError("the CSV would overwrite the results file; name it with --csv",
                         file=str(out))
    retry = [s.strip() for s in (args.retry or "").split(",") if s.strip()]
    bad = [s for s in retry if s not in cp.STATUSES]
    if bad:
        raise InputError(f"--retry: unknown status {bad[0]!r} (known: {', '.join(cp.STATUSES)})")
    result = cp.run_campaign(tasks, out, resume=not args.fresh, retry=retry,
                             solutions=args.solutions, csv_path=csv_path,
                             split=False if args.whole else None, **opts)
    if args.json:
        doc = result.as_dict()
        doc["csv"] = str(csv_path)
        doc["statuses"] = _counts(result.rows)
        print(json.dumps(doc))
    else:
        by_label: dict[str, list[dict]] = {}
        for r in result.rows:
            by_label.setdefault(r["label"], []).append(r)
        for label, rows in by_label.items():
            counts = _counts(rows)
            print(f"{label}: {len(rows)} tasks, "
                  + ", ".join(f"{k} {v}" for k, v in counts.items()))
        print(f"{len(result.rows)} rows in {out} ({result.ran} run now, {result.skipped} kept "
              f"from before, {result.failed} failed) and {csv_path}; {result.wall_s:.1f} s on "
              f"{result.workers} worker{'s' if result.workers != 1 else ''}")
    return 1 if any(r["status"] not in ("ok", "unrouted") for r in result.rows) else 0


def _counts(rows: list[dict]) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in rows:
        out[r["status"]] = out.get(r["status"], 0) + 1
    return out


def register(subparsers) -> None:
    """Add the ``batch`` subcommand."""
    p = subparsers.add_parser(
        "batch",
        help="a campaign: problems x solvers x seeds on dask, rows to JSON lines + CSV",
        description="Run every problem with every solver and seed on dask.distributed (an "
        "embedded local cluster by default, or --scheduler ADDR), check each solution with the "
        "validator on the worker and stream one row per task to RESULTS.jsonl (and a CSV). "
        "Rerunning the same campaign skips the tasks already in the file.",
    )
    p.add_argument("problems", nargs="*", metavar="PROBLEM",
                   help="bundled name, group (assays, suite1, suite2, examples, all), glob, "
                   "folder or file; maps with --plan")
    p.add_argument("--config", metavar="FILE.toml",
                   help="a TOML/JSON campaign file (problems or maps, solvers, seeds)")
    p.add_argument("--plan", action="store_true",
                   help="single-robot sweeps: PROBLEMs are maps, solvers iaca/as/acs")
    p.add_argument("--solvers", "-s", metavar="A,B",
                   help="comma-separated routers (default iaca,astar; with --plan: iaca)")
    p.add_argument("--seeds", default="0", metavar="0,1,2", help="seeds or ranges (default 0)")
    p.add_argument("--param", "-p", action="append", metavar="[SOLVER:]KEY=VALUE",
                   help="a solver parameter for all solvers, or one (repeatable)")
    p.add_argument("--time-limit", type=float, metavar="S",
                   help="the routers' per-subproblem budget (default: each router's)")
    p.add_argument("-o", "--output", required=True, metavar="RESULTS.jsonl",
                   help="JSON-lines results (appended; resumed from)")
    p.add_argument("--csv", metavar="FILE.csv", help="CSV copy (default: beside -o)")
    p.add_argument("--workers", "-j", type=int, metavar="N",
                   help="local worker processes (default: one per core; 0: no dask)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="join this dask scheduler")
    p.add_argument("--cap", type=float, metavar="S",
                   help="wall-clock safety cap per task; over it the row says timeout")
    p.add_argument("--memory-mb", type=float, metavar="MB", help="memory cap per task")
    p.add_argument("--solutions", metavar="DIR", help="write every solution JSON here")
    p.add_argument("--fresh", action="store_true", help="start over instead of resuming")
    p.add_argument("--whole", action="store_true",
                   help="on dask, run each task in one piece (default: one per subproblem)")
    p.add_argument("--retry", metavar="STATUS,...",
                   help="on resume, rerun the tasks whose row has one of these statuses")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)
