"""Scale table: Suite-I-like dense chips of N nets on N x N, N = 32 ... 192, default settings.

``dense_chip(n, seed)`` draws a chip like the Suite I files: N nets on an N x N array, the
sources on the boundary (every second cell), about 20 % of the cells in rectangular
blockages, and the sinks on free cells, every pin at least two cells (Chebyshev) from every
other, every sink reachable from its source. Each size is routed with the default solver
(``scheduler.route(problem)``: the IACA router, LNS, the default budget) in a child process
so that its peak memory can be read; the solution is validated before it counts.

    python benchmarks/scale.py                      # N = 32 48 64 96 128 192
    python benchmarks/scale.py --sizes 32 64 --router astar --seed 1
    python benchmarks/scale.py --sizes 96 128 192 --polish-work 0.25 --out /tmp/scale_p

Writes ``benchmarks/results/scale.{md,json}`` (the figures, seed and machine).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402

from dmfb.model import Net, Problem, Rect, Subproblem  # noqa: E402

HERE = Path(__file__).resolve().parent


def _reach(free: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """4-connected flood fill from ``start`` over ``free`` cells."""
    seen = np.zeros_like(free)
    seen[start] = True
    front = seen.copy()
    while front.any():
        nxt = np.zeros_like(front)
        nxt[1:] |= front[:-1]
        nxt[:-1] |= front[1:]
        nxt[:, 1:] |= front[:, :-1]
        nxt[:, :-1] |= front[:, 1:]
        nxt &= free & ~seen
        seen |= nxt
        front = nxt
    return seen


def dense_chip(
    n: int, seed: int = 0, blocked: float = 0.2, far: float = 0.0, chain: float = 0.0,
    block: int | None = None,
) -> Problem:
    """A Suite-I-like chip: ``n`` nets on ``n`` x ``n``, sources on the boundary (module doc).

    ``far``: each sink at least ``far * n`` moves (Manhattan) from its own source where a
    free cell that far is left; ``chain``: that share of the sinks within two cells of
    another net's source (a droplet must leave before the other may arrive). Both 0 keep
    the original draw; :func:`hard_chip` sets them as Suite I's 24 x 24 and 32 x 32 files
    are (mean source-sink distance 0.85-1.02 n, 22-46 % of the sinks by another source);
    ``block``: blockage sides are drawn from 2 to ``block - 1`` (None: ``n // 6``, at
    least 3)."""
    rng = np.random.default_rng(seed)
    ring = ([(x, 0) for x in range(0, n, 2)] + [(x, n - 1) for x in range(0, n, 2)]
            + [(0, y) for y in range(2, n - 2, 2)] + [(n - 1, y) for y in range(2, n - 2, 2)])
    ring = sorted(set(ring))
    sources = [ring[i] for i in rng.permutation(len(ring))[:n]]
    grid = np.zeros((n, n), dtype=bool)
    blocks: list[Rect] = []
    tries = 0
    while grid.mean() < blocked and tries < 20 * n:
        tries += 1
        top = max(3, n // 6) if block is None else block
        w, h = int(rng.integers(2, top)), int(rng.integers(2, top))
        x, y = int(rng.integers(2, n - 2 - w)), int(rng.integers(2, n - 2 - h))
        # Keep a free lane around every blockage so the chip stays one region.
        if grid[max(0, x - 1): x + w + 1, max(0, y - 1): y + h + 1].any():
            continue
        grid[x: x + w, y: y + h] = True
        blocks.append(Rect(x, y, x + w - 1, y + h - 1))
    free = ~grid
    pins = list(sources)
    reach = _reach(free, sources[0])
    sinks: list[tuple[int, int]] = []
    cand = [(int(x), int(y)) for x, y in np.argwhere(free & reach)]
    if not far and not chain:
        for k in rng.permutation(len(cand)):
            c = cand[k]
            if all(max(abs(c[0] - p[0]), abs(c[1] - p[1])) >= 2 for p in pins):
                sinks.append(c)
                pins.append(c)
            if len(sinks) == n:
                break
    else:
        for i, src in enumerate(sources):
            ok = [c for c in cand
                  if all(max(abs(c[0] - p[0]), abs(c[1] - p[1])) >= 2 for p in pins)]
            if not ok:
                break
            if rng.random() < chain:
                # Next to another net's source (2 cells, Chebyshev).
                by = [c for c in ok if any(max(abs(c[0] - o[0]), abs(c[1] - o[1])) == 2
                                           for j, o in enumerate(sources) if j != i)]
                ok = by or ok
            dist = np.array([abs(c[0] - src[0]) + abs(c[1] - src[1]) for c in ok])
            long = [c for c, m in zip(ok, dist, strict=True) if m >= far * n]
            pool = long or [ok[int(np.argmax(dist))]]
            c = pool[int(rng.integers(len(pool)))]
            sinks.append(c)
            pins.append(c)
    pairs = zip(sources, sinks, strict=False)
    nets = tuple(Net(f"n{i}", (s,), t) for i, (s, t) in enumerate(pairs))
    return Problem(f"dense_{n}_s{seed}", n, n, (Subproblem(1, tuple(blocks), nets),), 20 * n)


def hard_chip(n: int, seed: int = 0) -> Problem:
    """A chip as hard as Suite I's dense files: 30 % blocked by modules of 2 to n / 3 - 1
    a side with one-cell lanes between them, sinks far (at least 0.7 n
    moves) from their sources, 15 % of them placed by another net's source (more come by
    chance; see :func:`dense_chip`)."""
    chip = dense_chip(n, seed, blocked=0.3, far=0.7, chain=0.15, block=max(4, n // 3))
    return Problem(f"hard_{n}_s{seed}", chip.width, chip.height, chip.subproblems,
                   chip.timing_constraint)


def _child(n: int, seed: int, router: str, params: dict) -> None:
    """Route one chip and print its figures as JSON (run in a child process)."""
    from dmfb.metrics import subproblem_metrics
    from dmfb.validate import ILLEGAL_RULES, validate
    from scheduler import route

    problem = dense_chip(n, seed)
    t0 = time.perf_counter()
    sol = route(problem, router=router, seed=seed, **params)
    wall = time.perf_counter() - t0
    ss = sol.subproblems[0]
    bad = [v for v in validate(problem, sol) if v.rule in ILLEGAL_RULES] if ss.routed else []
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({
        "n": n, "seed": seed, "router": router, "routed": ss.routed, "valid": not bad,
        "T": ss.latest_arrival if ss.routed else None, "bound": ss.bound,
        "gap": ss.gap, "wall_s": round(wall, 2), "work_s": round(ss.work, 2),
        "cells": subproblem_metrics(ss, problem.subproblems[0]).used_cells if ss.routed else None,
        "peak_rss_mb": round(rss), "reason": ss.reason, "params": params,
    }))


def main(argv: list[str] | None = None) -> int:
    """Route each size in a child process; print and write the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[32, 48, 64, 96, 128, 192])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--router", default="iaca")
    ap.add_argument("--polish-work", type=float, default=None,
                    help="the LNS's polish_work (default: the solver's own)")
    ap.add_argument("--out", default=str(HERE / "results" / "scale"))
    ap.add_argument("--child", nargs=4, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        _child(int(args.child[0]), int(args.child[1]), args.child[2], json.loads(args.child[3]))
        return 0
    params = {} if args.polish_work is None else {"polish_work": args.polish_work}
    head = (f"seed {args.seed}, router {args.router}, default budget"
            f"{', ' + json.dumps(params) if params else ''}; {machine()}")
    print(f"# {head}", flush=True)
    rows = []
    for n in args.sizes:
        cmd = [sys.executable, __file__, "--child", str(n), str(args.seed), args.router,
               json.dumps(params)]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            row = {"n": n, "routed": False, "reason": done.stderr.strip().splitlines()[-1:]}
        else:
            row = json.loads(done.stdout.strip().splitlines()[-1])
        rows.append(row)
        print(json.dumps(row), flush=True)
    lines = ["| N | routed | valid | T | lower bound | gap | wall s | work s | used cells "
             "| peak RSS MB |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        gap = "-" if r.get("gap") is None else f"{100 * r['gap']:.1f}%"
        lines.append(
            f"| {r['n']} | {r.get('routed')} | {r.get('valid', '-')} | {r.get('T', '-')} | "
            f"{r.get('bound', '-')} | {gap} | {r.get('wall_s', '-')} | {r.get('work_s', '-')} | "
            f"{r.get('cells', '-')} | {r.get('peak_rss_mb', '-')} |"
        )
    table = "\n".join(lines)
    print(f"\n{head} (finished: {machine()})\n\n{table}")
    from dmfb.io import atomic_write_text

    out = Path(args.out)
    atomic_write_text(out.with_suffix(".md"), f"{head}\n\n{table}\n")
    atomic_write_text(out.with_suffix(".json"), json.dumps({"header": head, "rows": rows},
                                                            indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
