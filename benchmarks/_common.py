"""What every benchmark script shares: the machine record, the proven CP-SAT optima, the
campaign options and the runner of single-robot planning campaigns.

>>> "cores" in machine()
True
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from collections.abc import Sequence
from pathlib import Path

HERE = Path(__file__).resolve().parent
OPTIMA = HERE / "results" / "cpsat_optimum.json"


def machine() -> str:
    """One line naming the machine the figures were measured on (its CPU model where Linux
    says it), with its load now."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (
        f"{platform.node()} {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"
    )


SPEED_PROBE = ("suite1/test_24_24_1", "iaca", 2.0)
"""The speed probe: this bundled file, the default solver and a budget it always spends
whole (the file never reaches its bound). Both kinds of code run in it: the colony and the
bookkeeping in Python, whose speed on the reference VM moves most, and the compiled sweeps."""


def speed_probe() -> float:
    """CPU seconds this machine takes now for one reference second of routing work.

    About 1 where the work charges were fitted (``benchmarks/calibrate_work.py``); the walls of
    a budget-bound run scale with it, so a table that prints it says how fast the machine was.

    >>> 0.2 < speed_probe() < 20
    True
    """
    from dmfb.io import load_problem
    from scheduler import route

    name, router, seconds = SPEED_PROBE
    problem = load_problem(name)
    route(problem, router=router, time_limit=0.05)  # compiles the kernels outside the timing
    cpu = time.process_time()
    sol = route(problem, router=router, time_limit=seconds)
    cpu = time.process_time() - cpu
    return cpu / max(s.work for s in sol.subproblems)


def cpsat_optima(path: str | os.PathLike = OPTIMA) -> dict:
    """The per-benchmark CP-SAT records written by ``benchmarks/cpsat_optimum.py`` ({} if
    the file is missing)."""
    p = Path(path)
    if not p.exists():
        return {}
    return json.loads(p.read_text())["runs"]


def merged_cpsat_optima(paths: Sequence[str | os.PathLike]) -> dict:
    """:func:`cpsat_optima` of several files, a later file's record of a benchmark replacing
    an earlier one's (empty names skipped)."""
    out: dict = {}
    for path in paths:
        if str(path):
            out.update(cpsat_optima(path))
    return out


def campaign_options(ap: argparse.ArgumentParser, unit: str, compare_help: str) -> None:
    """Add ``--workers`` (alias ``--jobs``), ``--scheduler`` and ``--compare`` to ``ap``: how a
    benchmark runs its ``unit``s on :mod:`scheduler.campaign`."""
    ap.add_argument(
        "--workers",
        "--jobs",
        type=int,
        default=None,
        help=f"local Dask workers (default: one per core; 0: no Dask, one {unit} after another)",
    )
    ap.add_argument("--scheduler", help="run on an existing Dask cluster (tcp://HOST:PORT)")
    ap.add_argument("--compare", metavar="FILE.json", help=compare_help)


def engine_line(res, workers: int | None, scheduler: str | None, unit: str = "run") -> str:
    """Where a benchmark's campaign ran (``res`` a :class:`scheduler.campaign.CampaignResult`),
    and its wall time."""
    if scheduler:
        engine = f"dask cluster {scheduler} ({res.workers} workers)"
    elif workers == 0:
        engine = f"sequential (no dask, one {unit} after another)"
    else:
        engine = f"dask LocalCluster, {res.workers} workers"
    return f"{engine}, campaign wall {res.wall_s:.1f} s"


def plan_campaign_results(tasks: list, workers: int | None, scheduler: str | None,
                          prefix: str) -> tuple[list, str]:
    """Run single-robot ``plan`` tasks as a campaign (in a temporary folder): each row with
    the :class:`aco.result.PlanResult` it kept, in task order, and :func:`engine_line`; a
    row without a result ends the benchmark with its status."""
    import sys
    import tempfile

    from aco.result import PlanResult
    from scheduler.campaign import run_campaign

    with tempfile.TemporaryDirectory(prefix=prefix) as tmp:
        res = run_campaign(tasks, Path(tmp) / "rows.jsonl", workers=workers,
                           scheduler_address=scheduler, solutions=Path(tmp) / "solutions",
                           progress=sys.stderr.isatty())
        out = []
        for row in res.rows:
            if not row.get("solution"):
                raise SystemExit(f"{row['problem']} {row['label']} seed {row['seed']}: "
                                 f"{row['status']}: {row['reason']}")
            doc = json.loads(Path(row["solution"]).read_text())
            out.append((row, PlanResult.from_dict(doc)))
    return out, engine_line(res, workers, scheduler)
