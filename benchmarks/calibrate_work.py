"""Refit the work charges of the IACA colony and of the min-plus sweep to their CPU time.

Budgets are work (``scheduler.budget``): each router counts what it does and a unit should
be about a microsecond of the reference VM. This script measures that on the calls the
default solvers really make and fits the constants again, so a charge can be checked on any
machine:

* ``colony``: every :class:`scheduler.ants.AntRouter` call of the prioritised scheduler
  (``improve=False``, default budget, 16 ants), its CPU time against its counts (a call,
  lock-step colony steps, table cells; the memo's answers, charged apart, left out of the
  fit and kept in the ratios); the model is ``_W_CALL + steps * (_W_STEP + n_ants
  / _ANTS_PER_UNIT) + cells / _CELLS_PER_UNIT`` (``scheduler/ants.py``).
* ``minplus``: every :func:`scheduler.wavefront.cheapest_route` call of the A* + LNS and
  the IACA + LNS solvers (their squeezes and cell polish), its wall time (one thread, a
  quiet machine) against its sweeps, computed cells and box cells; the model is
  ``_W_DP_CALL + _W_DP * sweeps + computed / _CELLS_DP + box / _BOX_DP``
  (``scheduler/wavefront.py``).

* ``scheduler``: the prioritised-only A* and IACA solvers (default budget), per subproblem
  the CPU time outside the router calls against the calls and calls x droplets; the model is
  ``BOOKKEEPING_CALL + BOOKKEEPING_DROPLET * nets`` a call (``scheduler/prioritized.py``).

* ``earliest``: every :func:`scheduler.wavefront.earliest_route` call (the A* wavefront of
  the LNS repairs) of the A* + LNS and the IACA + LNS solvers, its wall time (less its
  masks' units) against its sweeps, the cells of their boxes and the cycles read back; the
  model is ``_W_REACH_CALL + _W_REACH_SWEEP * sweeps + box / _REACH_CELLS + _W_REACH_BACK *
  cycles``.

Each fit is a non-negative least squares weighted by ``1 / sqrt(CPU)`` (numpy only). The
tables print work over CPU per benchmark for the constants in the code and for the fit.

    python benchmarks/calibrate_work.py                       # all parts, default benchmarks
    python benchmarks/calibrate_work.py --part colony --bench protein_1 dense64

``denseN`` is ``scale.dense_chip(N, 727284273)``. Writes ``benchmarks/results/calibrate_work.md``.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402

from dmfb.io import atomic_write_text, load_problem  # noqa: E402

HERE = Path(__file__).resolve().parent
COLONY_BENCH = ["protein_1", "in-vitro_1", "suite1/test_12_12_2", "suite1/test_24_24_1",
                "suite1/test_24_24_4", "suite1/test_32_32_4", "suite1/test_32_32_1",
                "suite1/test_48_48_2", "dense32", "dense64", "dense96", "dense128"]
MINPLUS_BENCH = ["suite1/test_24_24_1", "suite1/test_32_32_4", "suite1/test_48_48_2",
                 "dense64", "dense96", "dense128"]
EARLIEST_BENCH = ["in-vitro_1", "suite1/test_24_24_1", "suite1/test_32_32_4",
                  "suite1/test_32_32_6", "suite1/test_48_48_2", "dense64", "dense96"]
SCHEDULER_BENCH = ["in-vitro_1", "protein_1", "suite1/test_12_12_2", "suite1/test_16_16_3",
                   "suite1/test_24_24_1", "suite1/test_32_32_6", "suite1/test_48_48_2",
                   "suite2/benchmark_6_minsik", "dense64"]


def _problem(name: str):
    """A bundled benchmark, or ``denseN``: the scale table's chip of N nets on N x N."""
    if name.startswith("dense"):
        from scale import dense_chip

        return dense_chip(int(name[5:]), 727284273)
    return load_problem(name)


def nnls(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Least squares ``a x ~ b`` with ``x >= 0``, by trying every subset of the columns (a
    handful of columns here)."""
    best = None
    for k in range(1, a.shape[1] + 1):
        for cols in itertools.combinations(range(a.shape[1]), k):
            x, *_ = np.linalg.lstsq(a[:, cols], b, rcond=None)
            if (x < 0).any():
                continue
            r = float(np.linalg.norm(a[:, cols] @ x - b))
            if best is None or r < best[0]:
                full = np.zeros(a.shape[1])
                full[list(cols)] = x
                best = (r, full)
    return best[1]


def _fit(rows: list[tuple], columns: int) -> np.ndarray:
    """The weighted fit of ``rows`` (name, seconds, counts...) over their first ``columns``."""
    a = np.array([r[2 : 2 + columns] for r in rows], dtype=float)
    y = np.array([r[1] * 1e6 for r in rows])
    w = 1 / np.sqrt(np.maximum(y, 20.0))
    return nnls(a * w[:, None], y * w)


def _ratios(rows: list[tuple], names: list[str], model) -> list[str]:
    """Per benchmark: the model's work over the measured time."""
    out = []
    for n in names:
        rs = [r for r in rows if r[0] == n]
        cpu = sum(r[1] for r in rs)
        out.append(f"{sum(model(r) for r in rs) / 1e6 / cpu:.2f}" if cpu else "-")
    return out


def _head(names: list[str], rows: list[tuple]) -> list[str]:
    """A table's header and its row of call counts per benchmark."""
    return ["| | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|",
            "| calls | " + " | ".join(str(sum(r[0] == n for r in rows)) for n in names) + " |"]


def colony(names: list[str]) -> str:
    """Fit the colony's charges; a markdown section."""
    from scheduler import ants
    from scheduler.solvers import make_solver

    rows: list[tuple] = []
    real = ants.AntRouter.__call__
    current = {"name": ""}

    def timed(self, *args):
        before, memo = self._counts(), self.stats.cached
        t0 = time.process_time()
        out = real(self, *args)
        dt = time.process_time() - t0
        steps, _, _, cells = (b - a for a, b in zip(before, self._counts(), strict=True))
        rows.append((current["name"], dt, 1, steps, cells, self.stats.cached > memo))
        return out

    ants.AntRouter.__call__ = timed
    try:
        for name in names:
            current["name"] = name
            problem = _problem(name)
            for sub in problem.subproblems:
                make_solver("iaca", seed=0, improve=False).solve(problem, sub)
    finally:
        ants.AntRouter.__call__ = real
    c = _fit([r for r in rows if not r[5]], 3)  # a memo answer is charged apart
    n_ants = ants.AntRouter().n_ants
    memo = ants._W_MEMO
    step = ants._W_STEP + n_ants / ants._ANTS_PER_UNIT
    now = (ants._W_CALL, step, 1 / ants._CELLS_PER_UNIT)
    lines = [
        f"## Colony ({len(rows)} calls, {sum(r[5] for r in rows)} of them answered from the "
        f"memo and charged {memo} each; {n_ants} ants)", "",
        f"Fit of the others: {c[0]:.0f} a call, {c[1]:.1f} a colony step, one unit per "
        f"{1 / c[2] if c[2] else float('inf'):.0f} table cells "
        f"(in the code: {now[0]}, {now[1]:g}, {ants._CELLS_PER_UNIT}).", "",
        *_head(names, rows),
        "| work / CPU, the code | " + " | ".join(_ratios(
            rows, names, lambda r: memo if r[5] else now[0] + now[1] * r[3] + now[2] * r[4]))
        + " |",
        "| work / CPU, the fit | " + " | ".join(_ratios(
            rows, names, lambda r: memo if r[5] else c[0] + c[1] * r[3] + c[2] * r[4])) + " |",
    ]
    return "\n".join(lines)


def _wavefront_calls(names: list[str], route_fn: str, spied: tuple[str, ...]) -> list[tuple]:
    """Every call of ``scheduler.astar``'s ``route_fn`` (a wavefront search) in A* + LNS and
    IACA + LNS runs of ``names``: (benchmark, wall seconds, its answer, what each function of
    :mod:`scheduler.wavefront` named in ``spied`` last returned within it); the first call of
    the process (it loads the compiled kernels) left out."""
    from scheduler import route, wavefront

    astar_mod = sys.modules["scheduler.astar"]  # the package exports a function of that name
    real = {f: getattr(wavefront, f) for f in spied}
    real_route = getattr(astar_mod, route_fn)
    calls: list[tuple] = []
    last: dict = {}
    current = {"name": ""}

    def spy(f):
        def wrapped(*args):
            last[f] = out = real[f](*args)
            return out
        return wrapped

    def timed(*args, **kwargs):
        last.clear()
        t0 = time.perf_counter()
        out = real_route(*args, **kwargs)
        calls.append((current["name"], time.perf_counter() - t0, out, dict(last)))
        return out

    for f in spied:
        setattr(wavefront, f, spy(f))
    setattr(astar_mod, route_fn, timed)
    try:
        for name in names:
            for router in ("astar", "iaca"):
                current["name"] = name
                route(_problem(name), router=router, seed=0)
    finally:
        for f in spied:
            setattr(wavefront, f, real[f])
        setattr(astar_mod, route_fn, real_route)
    return calls[1:]


def minplus(names: list[str]) -> str:
    """Fit the min-plus sweep's charges; a markdown section."""
    from scheduler import wavefront

    rows = [(n, dt, *seen["_min_plus"][1:]) for n, dt, _, seen in
            _wavefront_calls(names, "cheapest_route", ("_min_plus",)) if "_min_plus" in seen]
    c = _fit([(n, s, 1, *k) for n, s, *k in rows], 4)
    wc, wd, cd, bd = (wavefront._W_DP_CALL, wavefront._W_DP, wavefront._CELLS_DP,
                      wavefront._BOX_DP)
    lines = [
        f"## Min-plus sweep ({len(rows)} calls)", "",
        f"Fit: {c[0]:.0f} a call, {c[1]:.2f} a sweep, one unit per "
        f"{1 / c[2] if c[2] else float('inf'):.0f} computed cells and per "
        f"{1 / c[3] if c[3] else float('inf'):.0f} box cells (in the code: {wc}, {wd}, {cd}, "
        f"{bd}).", "",
        *_head(names, rows),
        "| work / time, the code | " + " | ".join(_ratios(
            rows, names, lambda r: wc + wd * r[2] + r[3] / cd + r[4] / bd)) + " |",
        "| work / time, the fit | " + " | ".join(_ratios(
            rows, names, lambda r: c[0] + c[1] * r[2] + c[2] * r[3] + c[3] * r[4])) + " |",
    ]
    return "\n".join(lines)


def earliest(names: list[str]) -> str:
    """Fit the A* wavefront's charges; a markdown section."""
    from scheduler import wavefront

    rows: list[tuple] = []
    for n, dt, out, seen in _wavefront_calls(names, "earliest_route", ("_reach", "_check")):
        if "_reach" in seen:
            _, sweeps, boxed = seen["_reach"]
            back = len(out) - 1 if out is not None else 0
            # The masks' units (a rule shared with the heap search) are not refitted here.
            masks = seen["_check"]
            rows.append((n, dt - masks / 1e6, sweeps, boxed, back, masks))
    c = _fit([(n, s, 1, *k[:3]) for n, s, *k in rows], 4)
    wc, ws, cs, wb = (wavefront._W_REACH_CALL, wavefront._W_REACH_SWEEP,
                      wavefront._REACH_CELLS, wavefront._W_REACH_BACK)
    lines = [
        f"## A* wavefront, `earliest_route` ({len(rows)} calls of A* + LNS and IACA + LNS)", "",
        f"Fit: {c[0]:.0f} a call, {c[1]:.2f} a sweep, one unit per "
        f"{1 / c[2] if c[2] else float('inf'):.0f} box cells, {c[3]:.2f} a cycle read back "
        f"(in the code: {wc}, {ws}, {cs}, {wb}).", "",
        *_head(names, rows),
        "| time s | " + " | ".join(
            f"{sum(r[1] for r in rows if r[0] == n):.2f}" for n in names) + " |",
        "| work / time, the code | " + " | ".join(_ratios(
            rows, names, lambda r: wc + ws * r[2] + r[3] / cs + wb * r[4])) + " |",
        "| work / time, the fit | " + " | ".join(_ratios(
            rows, names, lambda r: c[0] + c[1] * r[2] + c[2] * r[3] + c[3] * r[4])) + " |",
    ]
    return "\n".join(lines)


def scheduler_part(names: list[str]) -> str:
    """Fit the prioritised scheduler's bookkeeping per router call; a markdown section."""
    from scheduler import prioritized
    from scheduler.solvers import make_solver

    rows: list[tuple] = []
    real = prioritized.PrioritizedScheduler._call
    inside = {"s": 0.0, "n": 0}

    def timed(self, *args):
        t0 = time.process_time()
        try:
            return real(self, *args)
        finally:
            inside["s"] += time.process_time() - t0
            inside["n"] += 1

    prioritized.PrioritizedScheduler._call = timed
    try:
        for name in names:
            problem = _problem(name)
            for router in ("astar", "iaca"):
                for sub in problem.subproblems:
                    inside.update(s=0.0, n=0)
                    t0 = time.process_time()
                    got = make_solver(router, seed=0, improve=False).solve(problem, sub)
                    cpu = time.process_time() - t0
                    n = sum(len(net.sources) for net in sub.nets)  # droplets
                    # The time outside the router calls against the calls and their droplets.
                    rows.append((name, cpu - inside["s"], inside["n"], inside["n"] * n, 1,
                                 cpu, got.work))
    finally:
        prioritized.PrioritizedScheduler._call = real
    c = _fit(rows, 3)  # the third column: what a subproblem costs once (views, bounds)
    a, b = prioritized.BOOKKEEPING_CALL, prioritized.BOOKKEEPING_DROPLET
    lines = [
        f"## Scheduler bookkeeping per router call ({sum(r[2] for r in rows)} calls of the "
        "A* and IACA prioritised-only solvers)", "",
        f"Fit of the time outside the router calls: {c[0]:.0f} a call, {c[1]:.1f} a call per "
        f"droplet of the subproblem (in the code: {a}, {b}), and {c[2]:.0f} a subproblem "
        "(not charged).", "",
        "| | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|",
        "| calls | " + " | ".join(str(sum(r[2] for r in rows if r[0] == n)) for n in names)
        + " |",
        "| bookkeeping / time outside, the code | " + " | ".join(
            _ratios(rows, names, lambda r: a * r[2] + b * r[3])) + " |",
        "| bookkeeping / time outside, the fit | " + " | ".join(
            _ratios(rows, names, lambda r: c[0] * r[2] + c[1] * r[3] + c[2] * r[4])) + " |",
        "| whole work / CPU, the code | " + " | ".join(
            f"{sum(r[6] for r in rows if r[0] == n) / sum(r[5] for r in rows if r[0] == n):.2f}"
            for n in names) + " |",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--part", choices=("colony", "minplus", "earliest", "scheduler", "all"),
                    default="all")
    ap.add_argument("--bench", nargs="*", help="benchmarks (default: the part's own list)")
    ap.add_argument("--out", default=str(HERE / "results" / "calibrate_work"))
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    parts = [f"# Work charges against CPU time; {machine()}"]
    if args.part in ("colony", "all"):
        parts.append(colony(args.bench or COLONY_BENCH))
        print(parts[-1], flush=True)
    if args.part in ("minplus", "all"):
        parts.append(minplus(args.bench or MINPLUS_BENCH))
        print(parts[-1], flush=True)
    if args.part in ("earliest", "all"):
        parts.append(earliest(args.bench or EARLIEST_BENCH))
        print(parts[-1], flush=True)
    if args.part in ("scheduler", "all"):
        parts.append(scheduler_part(args.bench or SCHEDULER_BENCH))
        print(parts[-1], flush=True)
    atomic_write_text(Path(args.out).with_suffix(".md"), "\n\n".join(parts) + "\n")


if __name__ == "__main__":
    main()
