"""Anytime figure: Suite I's summed gap to the best known bound against the budget per case.

For each budget (reference seconds of work per case, the same on any machine) and each
solver, every Suite I file is routed, validated, and its latest arrival compared with the
larger of the BFS lower bound and the bound CP-SAT proved (``benchmarks/cpsat_optimum.py``'s
results, where present). Solvers: the LNS stage with the IACA router (the default), with A*,
and the prioritised scheduler alone with IACA (``--no-improve``), which is what the stage adds
to.

    python benchmarks/anytime.py                       # budgets 0.5 1 2 5 20
    python benchmarks/anytime.py --budgets 0.5 1 2 --jobs 2
    python benchmarks/anytime.py --budgets 20 --keep   # add a budget to the saved sweep

Writes ``benchmarks/results/anytime.{json,md,png}``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import cpsat_optima, machine  # noqa: E402

from dmfb.io import atomic_output, atomic_write_text, bundled_names, load_problem  # noqa: E402
from dmfb.validate import ILLEGAL_RULES, validate  # noqa: E402

HERE = Path(__file__).resolve().parent
SOLVERS = (("iaca", True), ("astar", True), ("iaca", False))


def _label(router: str, improve: bool) -> str:
    return f"{router} + LNS" if improve else f"{router}, prioritised only"


def _one(job: tuple) -> dict:
    """Route one file with one solver and budget; its T, bound and validity."""
    name, router, improve, budget, seed = job
    from scheduler import route

    problem = load_problem(name)
    sol = route(problem, router=router, seed=seed, time_limit=budget, improve=improve)
    ss = sol.subproblems[0]
    bad = [v for v in validate(problem, sol) if v.rule in ILLEGAL_RULES] if ss.routed else []
    return {"name": name, "router": router, "improve": improve, "budget": budget,
            "routed": ss.routed and not bad, "T": ss.latest_arrival if ss.routed else None,
            "bound": ss.bound, "work": ss.work}


def main(argv: list[str] | None = None) -> int:
    """Run the sweep; write the table and the plot."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budgets", type=float, nargs="*", default=[0.5, 1, 2, 5, 20])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default=str(HERE / "results" / "anytime"))
    ap.add_argument("--keep", action="store_true",
                    help="keep the saved rows of the other budgets (and their machine line)")
    args = ap.parse_args(argv)
    names = [n for n in bundled_names() if n.startswith("suite1/")]
    head = f"seed {args.seed}; {machine()}"
    print(f"# {head}", flush=True)
    jobs = [(n, r, imp, b, args.seed) for b in args.budgets for r, imp in SOLVERS for n in names]
    if args.jobs > 1:
        import multiprocessing

        with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
            rows = pool.map(_one, jobs, chunksize=1)
    else:
        rows = [_one(j) for j in jobs]
    saved = Path(args.out).with_suffix(".json")
    runs = {f"{b:g}": head for b in args.budgets}  # the machine line of each budget's run
    if args.keep and saved.exists():
        old = json.loads(saved.read_text())
        kept = [r for r in old["rows"] if r["budget"] not in args.budgets]
        rows = kept + rows
        # A file from before the per-budget lines: its header's own machine line for all.
        before = {f"{r['budget']:g}": old["header"].split("; budgets ")[0] for r in kept}
        before.update(old.get("runs", {}))
        runs = {**{k: v for k, v in before.items() if float(k) not in args.budgets}, **runs}
        args.budgets = sorted({r["budget"] for r in rows})
    lines: dict[str, list[str]] = {}
    for b in sorted(runs, key=float):
        lines.setdefault(runs[b], []).append(b)
    head = "; ".join(f"{', '.join(bs)} s: {line}" for line, bs in lines.items())
    optima = cpsat_optima()
    best = {}
    for n in names:
        rec = optima.get(n, {}).get("subproblems", [{}])[0]
        cands = [r["bound"] for r in rows if r["name"] == n and r["bound"] is not None]
        best[n] = max([*cands, rec.get("bound") or 0, rec.get("lb") or 0])
    table = ["| solver | " + " | ".join(f"{b:g} s" for b in args.budgets) + " |",
             "|---|" + "---|" * len(args.budgets)]
    series = {}
    for r, imp in SOLVERS:
        cells, ys = [], []
        for b in args.budgets:
            mine = [x for x in rows if x["router"] == r and x["improve"] == imp
                    and x["budget"] == b]
            routed = [x for x in mine if x["routed"]]
            gap = sum(x["T"] - best[x["name"]] for x in routed)
            total = sum(best[x["name"]] for x in routed)
            pct = 100 * gap / total if total else float("nan")
            cells.append(f"{pct:.1f}% ({len(routed)}/{len(mine)} routed)")
            ys.append(pct)
        series[_label(r, imp)] = ys
        table.append(f"| {_label(r, imp)} | " + " | ".join(cells) + " |")
    text = "\n".join(table)
    print(f"\nSummed gap of the latest arrival to the best bound, Suite I ({len(names)} files); "
          f"{head}, finished {machine()}\n\n{text}")
    out = Path(args.out)
    atomic_write_text(out.with_suffix(".md"),
                      f"Summed gap to the best bound over Suite I; {head}\n\n{text}\n")
    atomic_write_text(out.with_suffix(".json"), json.dumps(
        {"header": head, "runs": runs, "best_bound": best, "rows": rows}, indent=1))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for label, ys in series.items():
        ax.plot(args.budgets, ys, marker="o", label=label)
    ax.set_xscale("log")
    ax.set_xlabel("budget per case (reference seconds of work)")
    ax.set_ylabel("Suite I summed gap to the best bound (%)")
    ax.set_title("Anytime quality (files routed and valid only)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    with atomic_output(out.with_suffix(".png")) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
