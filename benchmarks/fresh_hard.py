"""Quality on chips nobody tuned on: fresh Suite-I-like hard chips against CP-SAT's optimum.

Each seed draws ``scale.hard_chip(n, seed)`` (N nets on N x N, modules of up to N/3 a side
with one-cell lanes, sinks far from their sources, some by other nets' sources), proves its
optimum with CP-SAT (hinted with A* + LNS, in a child process under a memory cap), then
routes it with each solver at the default budget; every solution is validated before it
counts. Prints and writes the mean, spread and worst gap to the optimum per solver.

    python benchmarks/fresh_hard.py                          # n 24, seeds 9001-9012
    python benchmarks/fresh_hard.py --n 24 --seeds 9101-9112 --out /tmp/fresh
    python benchmarks/fresh_hard.py --from-json benchmarks/results/fresh_hard.json
    python benchmarks/fresh_hard.py --optima benchmarks/results/fresh_hard.json  # reuse proofs

Writes ``benchmarks/results/fresh_hard.{md,json}`` (the figures, seeds and machine). The
seeds used to choose the LNS defaults were 101-130; pick others for a claim.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402

HERE = Path(__file__).resolve().parent

SOLVERS = {
    "iaca + LNS": ("iaca", {}),
    "astar + LNS": ("astar", {}),
    "iaca, no squeeze": ("iaca", {"squeeze_rounds": 0}),
    "iaca, prioritised only": ("iaca", {"improve": False}),
}
MEMORY_CAP = 8 * 1024**3
"""Bytes of address space a CP-SAT child may take (a 48x48 model has passed 17 GB)."""


def _child(n: int, seed: int, what: str, limit: float) -> None:
    """One chip: CP-SAT (``what == "cpsat"``) or one solver's run, printed as JSON."""
    from scale import hard_chip

    from dmfb.validate import ILLEGAL_RULES, validate
    from scheduler import route
    from scheduler.cpsat import CPSATSolver

    problem = hard_chip(n, seed)
    sub = problem.subproblems[0]
    t0 = time.perf_counter()
    if what == "cpsat":
        hint = route(problem, router="astar", seed=0).subproblems[0]
        got = CPSATSolver(seed=0, time_limit=limit).solve(problem, sub, hint=hint)
        row = {"T": got.latest_arrival if got.routed else None, "bound": got.bound,
               "status": got.status}
    else:
        router, params = SOLVERS[what]
        sol = route(problem, router=router, seed=0, **params)
        ss = sol.subproblems[0]
        bad = [v for v in validate(problem, sol) if v.rule in ILLEGAL_RULES] if ss.routed else []
        row = {"T": ss.latest_arrival if ss.routed else None, "bound": ss.bound,
               "routed": ss.routed, "valid": not bad, "cpu_s": round(ss.cpu_time, 2)}
    row["wall_s"] = round(time.perf_counter() - t0, 2)
    row["peak_rss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
    print(json.dumps(row))


def _run(n: int, seed: int, what: str, limit: float) -> dict:
    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))

    cmd = [sys.executable, __file__, "--child", str(n), str(seed), what, str(limit)]
    done = subprocess.run(cmd, capture_output=True, text=True, preexec_fn=cap)
    if done.returncode != 0:
        return {"T": None, "error": (done.stderr.strip().splitlines() or ["?"])[-1]}
    return json.loads(done.stdout.strip().splitlines()[-1])


def _seeds(text: str) -> list[int]:
    a, _, b = text.partition("-")
    return list(range(int(a), int(b or a) + 1))


def main(argv: list[str] | None = None) -> int:
    """Prove each chip's optimum, route it with every solver, print and write the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=24)
    ap.add_argument("--seeds", default="9001-9012", help="a range, e.g. 9001-9012")
    ap.add_argument("--cpsat-limit", type=float, default=120.0,
                    help="CP-SAT's deterministic seconds per chip")
    ap.add_argument("--out", default=str(HERE / "results" / "fresh_hard"))
    ap.add_argument("--from-json", help="only re-summarise the rows of a fresh_hard.json")
    ap.add_argument("--optima", metavar="FILE.json",
                    help="reuse the optima an earlier fresh_hard.json proved for these chips "
                         "(an optimum does not depend on the code; the others are solved)")
    ap.add_argument("--child", nargs=4, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        n, seed, what, limit = args.child
        _child(int(n), int(seed), what, float(limit))
        return 0
    if args.from_json and args.optima:
        print("fresh_hard.py: --optima solves nothing with --from-json (it only re-summarises)",
              file=sys.stderr)
        return 2
    if args.from_json:
        record = _record(args.from_json, "--from-json")
        head, rows = record["header"], record["rows"]
    else:
        known = _optima(args.optima, args.n, _seeds(args.seeds)) if args.optima else {}
        head = f"hard_chip({args.n}, seed) for seeds {args.seeds}, default budgets; {machine()}"
        if known:
            head += f"; CP-SAT optima of {len(known)} chips from {args.optima}"
        print(f"# {head}", flush=True)
        rows = []
        for seed in _seeds(args.seeds):
            cp = dict(known[seed], reused=True) if seed in known else _run(
                args.n, seed, "cpsat", args.cpsat_limit)
            row = {"seed": seed, "cpsat": cp}
            for name in SOLVERS:
                row[name] = _run(args.n, seed, name, 0)
            rows.append(row)
            print(json.dumps(row), flush=True)
    table, foot = _report(rows)
    print(f"\n{head}\n\n{table}\n\n{foot}")
    from dmfb.io import atomic_write_text

    out = Path(args.out)
    atomic_write_text(out.with_suffix(".md"), f"{head}\n\n{table}\n\n{foot}\n")
    atomic_write_text(out.with_suffix(".json"),
                      json.dumps({"header": head, "rows": rows}, indent=1))
    return 0


def _record(path: str, flag: str) -> dict:
    """A fresh_hard.json record (``header`` text, ``rows`` of dicts with a ``cpsat`` dict);
    exit 2 with one line naming ``flag`` and the file if it is not one."""
    try:
        record = json.loads(Path(path).read_text())
        ok = (isinstance(record, dict) and isinstance(record.get("header"), str)
              and isinstance(record.get("rows"), list)
              and all(isinstance(r, dict) and isinstance(r.get("seed"), int)
                      and isinstance(r.get("cpsat"), dict) for r in record["rows"]))
        if not ok:
            raise ValueError("not a fresh_hard.json record (header, rows with seed and cpsat)")
        return record
    except (OSError, ValueError) as exc:
        print(f"fresh_hard.py: {flag} {path}: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def _optima(path: str, n: int, seeds: list[int]) -> dict[int, dict]:
    """The proven CP-SAT rows, by seed among ``seeds``, of an earlier record of
    ``hard_chip(n, ...)``; exit 2 with one line if the file is not one of those chips."""
    record = _record(path, "--optima")
    if not record["header"].startswith(f"hard_chip({n}, seed)"):
        print(f"fresh_hard.py: --optima {path}: its chips are not hard_chip({n}, seed)",
              file=sys.stderr)
        raise SystemExit(2)
    known = {}
    for r in record["rows"]:
        cp = r["cpsat"]
        if r["seed"] in seeds and cp.get("status") == "optimal":
            if not isinstance(cp.get("T"), int):
                print(f"fresh_hard.py: --optima {path}: seed {r['seed']}: an optimum without "
                      "an integer T", file=sys.stderr)
                raise SystemExit(2)
            known[r["seed"]] = {k: v for k, v in cp.items() if k != "reused"}
    return known


def _report(rows: list[dict]) -> tuple[str, str]:
    """The table per solver and the CP-SAT footer of ``rows``."""
    lines = ["| solver | routed + valid | at the optimum | within 5 % | mean gap | gap spread "
             "(min-max) | worst | max CPU s |", "|---|---|---|---|---|---|---|---|"]
    proven = [r for r in rows if r["cpsat"].get("status") == "optimal"]
    for name in SOLVERS:
        ok = [r for r in proven if r[name].get("routed") and r[name].get("valid")]
        gaps = [r[name]["T"] / r["cpsat"]["T"] - 1 for r in ok]
        worst = max(ok, key=lambda r: r[name]["T"] / r["cpsat"]["T"]) if ok else None
        cpu = max((r[name].get("cpu_s", 0) for r in rows), default=0)
        if gaps:
            lines.append(
                f"| {name} | {len(ok)}/{len(proven)} | {sum(g == 0 for g in gaps)} | "
                f"{sum(g <= 0.05 + 1e-9 for g in gaps)} | {100 * statistics.mean(gaps):.1f}% | "
                f"{100 * min(gaps):.1f}-{100 * max(gaps):.1f}% | seed {worst['seed']}: "
                f"{worst[name]['T']} vs {worst['cpsat']['T']} | {cpu:.2f} |")
        else:
            lines.append(f"| {name} | 0/{len(proven)} | - | - | - | - | - | {cpu:.2f} |")
    opt = sum(r["cpsat"]["T"] for r in proven)
    # The scheduler's lower bound (the prioritised-only row reports it unraised).
    base = "iaca, prioritised only"
    at_lb = sum(r["cpsat"]["T"] == r[base].get("bound") for r in proven)
    cp_wall = max((r["cpsat"].get("wall_s", 0) for r in rows), default=0)
    cp_rss = max((r["cpsat"].get("peak_rss_mb", 0) for r in rows), default=0)
    reused = sum(bool(r["cpsat"].get("reused")) for r in rows)
    foot = (f"CP-SAT proved {len(proven)} of {len(rows)} optima (summed {opt}; {at_lb} equal to "
            f"the scheduler's lower bound), slowest {cp_wall} s wall, peak RSS {cp_rss} MB"
            + (f"; {reused} of them reused from an earlier run, with that run's wall and "
               "memory." if reused else "."))
    return "\n".join(lines), foot


if __name__ == "__main__":
    sys.exit(main())
