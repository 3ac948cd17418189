"""Benchmark tables for the multi-droplet routers: IACA, prioritised A*, and the CP-SAT optimum.

For each benchmark (the four assays, Suite I, Suite II) every router's solution is checked by
the independent validator before it is counted. CP-SAT's figures per subproblem (the optimal
latest arrival T, proven, and at that T the fewest used cells) come from
``benchmarks/cpsat_optimum.py``'s records (``results/cpsat_optimum.json``, then Suite I's
proofs from the A* + LNS start in ``results/cpsat_optimum_astar.json``), or, for a benchmark
missing there (or with ``--cpsat-results ''``), from a CP-SAT task in the same campaign
started from the A* + LNS solution; its proven bound gives every router's gap to the
optimum. Published peer figures (the evolutionary router of Polaris-Yang/DMFB_tool,
``benchmarks/data/peers.json``) stand beside ours.

The routing runs are a campaign on :mod:`scheduler.campaign` (one task per benchmark and
router, each validated on its worker): by default on an embedded Dask ``LocalCluster`` with one
worker per core, ``--workers N`` for N workers, ``--scheduler tcp://HOST:PORT`` on an existing
cluster, ``--workers 0`` one task after another without Dask (the reference for determinism:
every budget counts work, not seconds, so the T, cell and validity figures are the same on any
number of workers; ``--compare FILE.json`` checks them against an earlier run).

Usage::

    python benchmarks/dmfb_tables.py                      # everything (tens of minutes)
    python benchmarks/dmfb_tables.py --only assays        # the four assays
    python benchmarks/dmfb_tables.py --only suite2 --cpsat-limit 10
    python benchmarks/dmfb_tables.py --only assays --workers 0 --compare earlier.json

Writes ``benchmarks/results/dmfb_tables.md`` and ``dmfb_tables.json`` (all raw figures) and
prints the tables with the seed and the machine.
"""

from __future__ import annotations

import argparse
import ast
import json
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from dmfb.io import atomic_write_text, bundled_names, load_problem, load_solution
from dmfb.metrics import subproblem_metrics
from dmfb.model import Solution, SubproblemSolution
from dmfb.validate import ILLEGAL_RULES, validate
from scheduler import route
from scheduler.bounds import lower_bound

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import (  # noqa: E402
    campaign_options,
    engine_line,
    machine,
    merged_cpsat_optima,
    speed_probe,
)

HERE = Path(__file__).resolve().parent
ASSAYS = ("in-vitro_1", "in-vitro_2", "protein_1", "protein_2")
GROUPS = {
    "assays": list(ASSAYS),
    "suite1": [n for n in bundled_names() if n.startswith("suite1/")],
    "suite2": [n for n in bundled_names() if n.startswith("suite2/")],
}
ROUTERS = ("iaca", "astar", "iaca, no improve")
"""Rows: the default (IACA router, improved by LNS), A* router with LNS, and the IACA
prioritised scheduler alone (``--no-improve``), which shows what the LNS stage adds."""


def run_router(problem, router: str, seed: int, params: dict | None = None) -> dict:
    """Route with ``router`` (``"NAME"`` or ``"NAME, no improve"``) in this process; validate;
    per-subproblem figures (T None where not routed)."""
    name, _, rest = router.partition(",")
    wall = time.perf_counter()
    sol = route(problem, router=name, seed=seed, improve=not rest, **(params or {}))
    wall = time.perf_counter() - wall
    violations = [str(v) for v in validate(problem, sol) if v.rule in ILLEGAL_RULES]
    return figures(problem, sol, violations, wall)


def figures(problem, sol: Solution, violations: list[str], wall: float) -> dict:
    """The per-subproblem figures of one router's solution (what the tables are made of)."""
    subs = []
    for ss in sol.subproblems:
        m = subproblem_metrics(ss, problem.subproblem(ss.index))
        subs.append(
            {
                "index": ss.index,
                "routed": ss.routed,
                "T": m.latest_arrival,
                "cells": m.used_cells,
                "cellset": sorted(m.cells),
                "pinset": _visited(ss),
                "cpu": ss.cpu_time,
                "work": ss.work,
                "bound": ss.bound,
                "reason": ss.reason,
            }
        )
    return {"wall": wall, "violations": violations, "subs": subs, "sol": sol}


CPSAT = ("cpsat", {"objective": "cells", "hint": "astar"}, "cpsat")
"""The CP-SAT task of a benchmark with no cached optimum: optimal T, then fewest cells there,
started from the A* + LNS solution."""


def campaign_tasks(
    names: list[str], seed: int, params: dict, cpsat: Sequence[str] = (),
    cpsat_limit: float = 20.0,
) -> list:
    """One campaign task per benchmark and router (:data:`ROUTERS`, labelled so), in order,
    then a :data:`CPSAT` task of ``cpsat_limit`` seconds for each benchmark in ``cpsat``."""
    from scheduler.campaign import routing_tasks

    solvers = []
    for router in ROUTERS:
        name, _, rest = router.partition(",")
        p = dict(params.get(name) or {})
        if rest:
            p["improve"] = False
        solvers.append((name, p, router))
    tasks = routing_tasks(names, solvers, [seed])
    if cpsat:
        tasks += routing_tasks(list(cpsat), [CPSAT], [seed], time_limit=cpsat_limit)
    return tasks


def cpsat_from_run(problem, run: dict) -> list[dict]:
    """The CP-SAT figures (as :func:`cached_cpsat` gives them) of a :data:`CPSAT` task's run."""
    status = {ss.index: ss.status for ss in run["sol"].subproblems}
    return [
        {**{k: v for k, v in s.items() if k not in ("work", "reason")},
         "status": status.get(s["index"], "unknown"),
         "violations": list(run["violations"]),
         "lb": lower_bound(problem, problem.subproblem(s["index"]))}
        for s in run["subs"]
    ]


def runs_from_rows(rows: list[dict]) -> dict[str, dict[str, dict]]:
    """``{benchmark: {router: figures}}`` from campaign rows written with their solutions.

    The worker validated each solution already (``violations`` counts the broken rules); the
    messages are recomputed here only where there are some. A task that failed (error, cap,
    killed) counts as routing none of its subproblems, with the row's reason.
    """
    out: dict[str, dict[str, dict]] = {}
    problems: dict[str, object] = {}
    for row in rows:
        name = row["problem"]
        problem = problems.get(name) or problems.setdefault(name, load_problem(name))
        if row.get("solution") and row["status"] in ("ok", "unrouted", "invalid"):
            sol = load_solution(row["solution"])
            bad = []
            if row.get("violations"):
                bad = [str(v) for v in validate(problem, sol) if v.rule in ILLEGAL_RULES]
            one = figures(problem, sol, bad, row["wall_s"] or 0.0)
        else:
            print(
                f"warning: {name} {row['label']}: {row['status']}: {row['reason']}", file=sys.stderr
            )
            sol = Solution(problem.name, [], router=row["solver"], seed=row["seed"])
            subs = [
                {
                    "index": s.index,
                    "routed": False,
                    "T": None,
                    "cells": None,
                    "cellset": [],
                    "pinset": [],
                    "cpu": 0.0,
                    "work": 0.0,
                    "bound": None,
                    "reason": f"{row['status']}: {row['reason']}",
                }
                for s in problem.subproblems
            ]
            one = {
                "wall": row.get("wall_s") or 0.0,
                "violations": [],
                "subs": subs,
                "sol": sol,
                "status": row["status"],
            }
        out.setdefault(name, {})[row["label"]] = one
    return out


def route_campaign(
    names: list[str],
    seed: int,
    params: dict,
    *,
    workers: int | None,
    scheduler: str | None,
    keep: str | None,
    cpsat: Sequence[str] = (),
    cpsat_limit: float = 20.0,
) -> tuple[dict, str]:
    """Route every benchmark with every router (and CP-SAT for those in ``cpsat``) as a
    campaign; the runs and the engine's name.

    ``keep``: a JSON-lines file to keep the rows in (a rerun resumes from it; the solutions go
    to a folder beside it); None: a temporary folder.
    """
    from scheduler.campaign import run_campaign

    tasks = campaign_tasks(names, seed, params, cpsat, cpsat_limit)
    with tempfile.TemporaryDirectory(prefix="dmfb_tables_") as tmp:
        rows_path = Path(keep) if keep else Path(tmp) / "rows.jsonl"
        rows_path.parent.mkdir(parents=True, exist_ok=True)
        sols = rows_path.with_name(rows_path.stem + "_solutions")
        res = run_campaign(
            tasks,
            rows_path,
            workers=workers,
            scheduler_address=scheduler,
            solutions=sols,
            progress=sys.stderr.isatty(),
        )
        runs = runs_from_rows(res.rows)
    engine = engine_line(res, workers, scheduler, "task")
    if res.skipped:
        engine += f", {res.skipped} of {len(tasks)} rows resumed from {keep}"
    return {n: runs[n] for n in dict.fromkeys(t.problem for t in tasks)}, engine


def _visited(ss: SubproblemSolution) -> list:
    """Every cell a route visits, sources and sinks included (how the peer counts cells)."""
    return sorted({tuple(c) for d in ss.droplets for c in d.route})


def _distinct(subs: list[dict], key: str = "cellset") -> int:
    return len({tuple(c) for s in subs for c in s[key]})


def cached_cpsat(problem, record: dict) -> list[dict]:
    """CP-SAT figures from a ``benchmarks/cpsat_optimum.py`` record (wall s, both stages)."""
    out = []
    for r in record["subproblems"]:
        sub = problem.subproblem(r["index"])
        pins = {c for n in sub.nets for c in (*n.sources, n.sink)}
        cells = [tuple(c) for c in r.get("cellset") or []]
        out.append(
            {
                "index": r["index"],
                "status": r["status"],
                "routed": r["routed"],
                "T": r["T"] if r["routed"] else None,
                "bound": r["bound"],
                "cells": r.get("cells"),
                "cellset": sorted(cells),
                "pinset": sorted(set(cells) | pins) if r["routed"] else [],
                "cpu": (r.get("wall") or 0.0) + (r.get("cells_wall") or 0.0),
                "violations": r.get("violations", []),
                "lb": r["lb"],
            }
        )
    return out


def _pct(a: float, b: float) -> str:
    return "-" if not b else f"{100.0 * (a - b) / b:+.1f}%"


def summarize(name: str, runs: dict, opt: list[dict], peers: dict) -> list[dict]:
    """One row per router for benchmark ``name``."""
    proven = {
        o["index"]: o["T"]
        for o in opt
        if o["routed"] and o["bound"] is not None and o["bound"] >= o["T"]
    }
    best_cells = {o["index"]: o["cells"] for o in opt if o["routed"]}
    lbs = {o["index"]: o["lb"] for o in opt}
    rows = []
    for router, r in runs.items():
        subs = r["subs"]
        done = [s for s in subs if s["routed"]]
        t_sum = sum(s["T"] for s in done)
        on_opt = [s for s in done if s["index"] in proven]
        hits = sum(1 for s in on_opt if s["T"] == proven[s["index"]])
        t_opt = sum(s["T"] for s in on_opt)
        opt_sum = sum(proven[s["index"]] for s in on_opt)
        with_cells = [s for s in done if best_cells.get(s["index"]) is not None]
        lb_sum = sum(lbs[s["index"]] or 0 for s in done)
        rows.append(
            {
                "benchmark": name,
                "router": router,
                "routed": f"{len(done)}/{len(subs)}",
                "valid": "yes" if not r["violations"] else f"NO ({len(r['violations'])})",
                "sum T": t_sum,
                "max T": max((s["T"] for s in done), default="-"),
                "=opt": f"{hits}/{len(on_opt)}" if on_opt else "-",
                "gap opt": _pct(t_opt, opt_sum) if on_opt else "-",
                "gap LB": _pct(t_sum, lb_sum),
                "cells": sum(s["cells"] or 0 for s in done),
                "distinct cells": _distinct(done),
                "distinct+pins": _distinct(done, "pinset"),
                "cells vs CP-SAT": _pct(
                    sum(s["cells"] or 0 for s in with_cells),
                    sum(best_cells[s["index"]] for s in with_cells),
                )
                if with_cells
                else "-",
                "CPU s": f"{sum(s['cpu'] for s in subs):.2f}",
                "max CPU s": f"{max((s['cpu'] for s in subs), default=0):.2f}",
            }
        )
    done = [o for o in opt if o["routed"]]
    rows.append(
        {
            "benchmark": name,
            "router": "cpsat",
            "routed": f"{len(done)}/{len(opt)}",
            "valid": "yes" if not any(o["violations"] for o in opt) else "NO",
            "sum T": sum(o["T"] for o in done),
            "max T": max((o["T"] for o in done), default="-"),
            "=opt": f"{len(proven)} proven",
            "gap opt": "-",
            "gap LB": _pct(sum(o["T"] for o in done), sum(o["lb"] or 0 for o in done)),
            "cells": sum(o["cells"] or 0 for o in done),
            "distinct cells": _distinct(done),
            "distinct+pins": _distinct(done, "pinset"),
            "cells vs CP-SAT": "-",
            "CPU s": f"{sum(o['cpu'] for o in opt):.2f}",
            "max CPU s": f"{max((o['cpu'] for o in opt), default=0):.2f}",
        }
    )
    peer = peers.get(name)
    if peer:
        t = peer.get("best_T", peer.get("max_T"))
        rows.append(
            {
                "benchmark": name,
                "router": "peer (EA)",
                "max T": t,
                "distinct+pins": peer["cells"],
                "CPU s": peer.get("s_per_run", "-"),
            }
        )
    return rows


def suite_summary(group: str, raw: dict, peers: dict) -> list[dict]:
    """Per router over a suite's files: routed, valid, vs peer, vs optimum, vs lower bound."""
    names = [n for n in raw if n.startswith(group + "/")]
    rows = []
    for router in (*ROUTERS, "cpsat"):
        routed = valid = peer_ok = peer_n = opt_ok = opt_n = lb_ok = lb_n = opt_eq = 0
        t_sum, cpu, walls = 0, [], []
        for n in names:
            o = raw[n]["cpsat"][0]
            if router == "cpsat":
                s, bad = o, o["violations"]
            else:
                s, bad = (
                    raw[n]["routers"][router]["subs"][0],
                    raw[n]["routers"][router]["violations"],
                )
            cpu.append(s["cpu"])
            if router != "cpsat":
                walls.append(raw[n]["routers"][router].get("wall", 0.0))
            if not s["routed"]:
                continue
            routed += 1
            valid += not bad
            t_sum += s["T"]
            best = peers.get(n, {}).get("best_T")
            if best is not None:
                peer_n += 1
                peer_ok += s["T"] <= best
            if o["routed"] and o["bound"] is not None and o["bound"] >= o["T"]:
                opt_n += 1
                opt_ok += s["T"] <= 1.05 * o["T"]
                opt_eq += s["T"] <= o["T"]
            else:
                lb = max(o["lb"] or 0, o["bound"] or 0)
                lb_n += 1
                lb_ok += s["T"] <= 1.15 * lb
        rows.append(
            {
                "suite": group,
                "router": router,
                "files routed": f"{routed}/{len(names)}",
                "valid": f"{valid}/{routed}",
                "sum T": t_sum,
                "<= peer best": f"{peer_ok}/{peer_n}",
                "<= opt +5%": f"{opt_ok}/{opt_n}",
                "= opt": f"{opt_eq}/{opt_n}",
                "<= LB +15% (no opt)": f"{lb_ok}/{lb_n}",
                "max s per file": f"{max(cpu, default=0):.2f}",
                "max wall s": f"{max(walls):.2f}" if walls else "-",
            }
        )
    return rows


SUMMARY_COLUMNS = (
    "suite",
    "router",
    "files routed",
    "valid",
    "sum T",
    "<= peer best",
    "<= opt +5%",
    "= opt",
    "<= LB +15% (no opt)",
    "max s per file",
    "max wall s",
)

COLUMNS = (
    "benchmark",
    "router",
    "routed",
    "valid",
    "sum T",
    "max T",
    "=opt",
    "gap opt",
    "gap LB",
    "cells",
    "distinct cells",
    "distinct+pins",
    "cells vs CP-SAT",
    "CPU s",
    "max CPU s",
)


def markdown(rows: list[dict], columns: tuple[str, ...] = COLUMNS) -> str:
    """Rows as a markdown table over ``columns``."""
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for r in rows:
        lines.append("| " + " | ".join(str(r.get(c, "")) for c in columns) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks named on the command line; print and write the tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=list(GROUPS), help="assays suite1 suite2 or names")
    ap.add_argument("--seed", type=int, default=0)
    campaign_options(
        ap, "task", "check T, cells and validity against an earlier dmfb_tables.json "
        "(exit 1 if not)"
    )
    ap.add_argument(
        "--campaign",
        metavar="ROWS.jsonl",
        help="keep the campaign's rows here (a rerun resumes; default: a temporary folder)",
    )
    ap.add_argument("--cpsat-limit", type=float, default=20.0,
                    help="CP-SAT deterministic seconds per subproblem (both stages)")
    ap.add_argument("--out", default=str(HERE / "results" / "dmfb_tables"))
    ap.add_argument(
        "--iaca-params",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="IACA router parameters, e.g. greedy_stop=True (Python literals)",
    )
    ap.add_argument("--from-json", help="only re-summarise the suites of a dmfb_tables.json")
    ap.add_argument(
        "--cpsat-results",
        nargs="*",
        default=[str(HERE / "results" / "cpsat_optimum.json"),
                 str(HERE / "results" / "cpsat_optimum_astar.json")],
        help="reuse CP-SAT figures written by benchmarks/cpsat_optimum.py, a later file's record "
             "of a benchmark replacing an earlier one's ('' or none: solve here)",
    )
    args = ap.parse_args(argv)
    peers = json.loads((HERE / "data" / "peers.json").read_text())["peers"]
    # Read the earlier run first: --compare may name the file --out replaces, and a bad file
    # must stop the run before it starts, not after.
    earlier = _raw(args.compare, "--compare") if args.compare else None
    if args.from_json:
        raw = _raw(args.from_json, "--from-json")
        for group in ("suite1", "suite2"):
            print(markdown(suite_summary(group, raw, peers), SUMMARY_COLUMNS) + "\n")
        return compare(raw, earlier, args.compare) if earlier is not None else 0
    names: list[str] = []
    for item in args.only:
        names += GROUPS.get(item, [item])
    iaca = {k: ast.literal_eval(v) for k, v in (kv.split("=", 1) for kv in args.iaca_params)}
    params = {"iaca": iaca}
    files = [f for f in args.cpsat_results if f]
    cache = merged_cpsat_optima(files)
    missing = [n for n in names if n not in cache]
    where = f"CP-SAT from {', '.join(files)}" if cache else ""
    if missing:
        where += ("; " if where else "") + (
            f"CP-SAT on the engine for {len(missing)} benchmark(s), limit {args.cpsat_limit}s")
    if iaca:
        where += f"; IACA {iaca}"
    print(f"# seed {args.seed}; {where}; {machine()}", flush=True)
    speed = [speed_probe()]
    print(f"# speed probe: {speed[0]:.2f} CPU s per reference s of work", flush=True)
    results, engine = route_campaign(
        names,
        args.seed,
        params,
        workers=args.workers,
        scheduler=args.scheduler,
        keep=args.campaign,
        cpsat=missing,
        cpsat_limit=args.cpsat_limit,
    )
    print(f"# routed on: {engine}", flush=True)
    speed.append(speed_probe())
    rows, raw = [], {}
    for name, runs in results.items():
        problem = load_problem(name)
        if name in cache:
            opt = cached_cpsat(problem, cache[name])
        else:
            opt = cpsat_from_run(problem, runs.pop("cpsat"))
        mine = summarize(name, runs, opt, peers)
        rows += mine
        raw[name] = {
            "routers": {r: {k: v for k, v in x.items() if k != "sol"} for r, x in runs.items()},
            "cpsat": opt,
        }
        for r in mine:
            print(" ".join(f"{c}={r.get(c, '')}" for c in COLUMNS), flush=True)
    table = markdown(rows)
    for group in ("suite1", "suite2"):
        if any(n.startswith(group + "/") for n in raw):
            table += "\n\n" + markdown(suite_summary(group, raw, peers), SUMMARY_COLUMNS)
    for record in raw.values():  # the cell lists served the distinct counts; keep files small
        for x in [*record["cpsat"], *(s for r in record["routers"].values() for s in r["subs"])]:
            x.pop("cellset", None)
            x.pop("pinset", None)
    header = (f"seed {args.seed}, {where}, {machine()}; routed on: {engine}; speed probe "
              f"{speed[0]:.2f} before, {speed[1]:.2f} after (CPU s per reference s of work: "
              "a budget-bound run's wall scales with it)")
    print("\n" + table)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out.with_suffix(".md"), f"{header}\n\n{table}\n")
    atomic_write_text(
        out.with_suffix(".json"), json.dumps({"header": header, "raw": raw}, indent=1)
    )
    if earlier is not None:
        return compare(raw, earlier, args.compare)
    return 0


def _raw(path: str, flag: str) -> dict:
    """The ``raw`` records of a dmfb_tables.json; exit 2 with one line naming ``flag`` and the
    file if it is not one."""
    try:
        record = json.loads(Path(path).read_text())
        raw = record.get("raw") if isinstance(record, dict) else None
        if not isinstance(raw, dict) or not all(
                isinstance(r, dict) and isinstance(r.get("routers"), dict) for r in raw.values()):
            raise ValueError("no benchmark records under 'raw'")
        return raw
    except (OSError, ValueError) as exc:
        print(f"dmfb_tables.py: {flag} {path}: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def _key_figures(record: dict) -> dict:
    """What must not depend on where the routes ran: per router and subproblem, routed, T,
    cells and the bound the router proved, and whether the validator accepted the solution."""
    return {
        router: {
            "valid": not r["violations"],
            "subs": [
                (s["index"], s["routed"], s["T"], s["cells"], s.get("bound")) for s in r["subs"]
            ],
        }
        for router, r in record["routers"].items()
    }


def compare(raw: dict, earlier: dict, where: str = "the earlier run") -> int:
    """Print whether every benchmark's key figures equal those of ``earlier``; 0 if so."""
    common = [n for n in raw if n in earlier]
    diffs = []
    for name in common:
        a, b = _key_figures(raw[name]), _key_figures(earlier[name])
        diffs += [f"{name} / {r}" for r in a if r in b and a[r] != b[r]]
        diffs += [f"{name} / {r} (not in {where})" for r in a if r not in b]
    bad = len({d.split(" / ")[0] for d in diffs})
    missing = [n for n in raw if n not in earlier]
    print(
        f"routed / T / cells / bound / valid identical to {where}: "
        f"{'yes' if not diffs else 'NO'} ({len(common) - bad} of {len(common)} benchmarks)"
        + (f"; not in it: {', '.join(missing)}" if missing else "")
    )
    for d in diffs:
        print(f"  differs: {d}")
    return 1 if diffs or missing else 0


if __name__ == "__main__":
    sys.exit(main())
