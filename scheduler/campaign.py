"""Campaigns: problems x solvers (with parameters) x seeds, run on ``dask.distributed``.

A campaign is a list of :class:`Task`. :func:`run_campaign` runs them on an embedded
``LocalCluster`` (one single-threaded worker process per core, the default), on an existing
cluster (``scheduler_address="tcp://HOST:PORT"``) or, with ``workers=0``, one after another in
this process. Each task runs in a forked child of its worker, so a wall-clock cap or a memory
cap can stop it and its CPU time and peak memory are its own; the solution is checked by the
independent validator (:mod:`dmfb.validate`) there, before its row is kept. Rows are appended
to a JSON-lines file as tasks finish; a rerun skips the tasks that already have a row, so a
killed campaign loses only the tasks in flight. A task that raises, runs past its cap or is
killed is a row with that ``status``, never the end of the campaign. On dask, a big task of
several subproblems runs as pieces of whole subproblems (merged into the same row, see
:func:`merge_parts`).

>>> tasks = routing_tasks(["examples/entropy_fig1"], [("astar", {})], [0])
>>> [(t.problem, t.solver, t.seed) for t in tasks]
[('examples/entropy_fig1', 'astar', 0)]
>>> row = run_task(tasks[0])
>>> row["status"], row["latest_arrival_max"] > 0, len(row["routes_sha256"])
('ok', True, 64)
"""

from __future__ import annotations

import csv
import ctypes
import glob
import hashlib
import io
import json
import math
import os
import pickle
import re
import select
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from dmfb.errors import InputError

__all__ = [
    "GROUPS",
    "MEASURED_KEYS",
    "PLAN_SOLVERS",
    "STATUSES",
    "CampaignResult",
    "Task",
    "batch",
    "comparable",
    "dask_setup",
    "expand_problems",
    "load_campaign_file",
    "merge_parts",
    "plan_tasks",
    "read_rows",
    "routing_tasks",
    "run_campaign",
    "run_task",
    "write_csv",
]

GROUPS = ("assays", "suite1", "suite2", "examples")
"""Names that stand for a group of bundled benchmarks (``all`` is every group)."""

PLAN_SOLVERS = ("iaca", "as", "acs")
"""The single-robot planners a ``plan`` task may name (the keys of :data:`aco.PLANNERS`)."""

STATUSES = {
    "ok": "every subproblem routed (or a path found) and the validator accepts it",
    "unrouted": "the router gave up on a subproblem (no path, for plan tasks)",
    "invalid": "the validator found a broken rule in the router's output",
    "error": "the task raised (the reason names the exception)",
    "timeout": "the task ran past the wall-clock cap (a safety net, not a budget)",
    "memory": "the task ran past the memory cap",
    "killed": "the task's process or its worker died",
}
"""Every ``status`` a row may have."""

MEASURED_KEYS = frozenset({"cpu_s", "wall_s", "plan_cpu_s", "peak_rss_mb", "worker", "finished"})
"""Row keys that measure the run rather than its result (left out by :func:`comparable`)."""

CSV_KEYS = (
    "task", "kind", "problem", "suite", "problem_sha256", "solver", "label", "params", "seed",
    "version", "status", "reason", "subproblems", "routed", "latest_arrival",
    "latest_arrival_sum", "latest_arrival_max", "lower_bound", "gap", "cells", "cells_sum",
    "violations", "length", "turns", "score", "optimum", "converged_iteration",
    "cpu_s", "wall_s", "peak_rss_mb", "routes_sha256", "worker",
)


@dataclass(frozen=True)
class Task:
    """One unit of work: route ``problem`` (or plan on a map) with ``solver`` and ``seed``.

    ``payload`` carries what the worker needs (the problem's text, or the map's grid), so a
    worker on another machine needs the package but not the files.
    """

    kind: str
    problem: str
    problem_sha256: str
    solver: str
    params: dict
    seed: int
    label: str = ""
    suite: str = ""
    time_limit: float | None = None
    payload: dict = field(default_factory=dict, repr=False, compare=False)
    cost: float = 0.0

    @property
    def id(self) -> str:
        """A stable id: the same problem content, solver, parameters and seed give the same."""
        doc = [self.kind, self.problem, self.problem_sha256, self.solver, self.params,
               self.seed, self.time_limit]
        return hashlib.sha256(_canon(doc).encode()).hexdigest()[:20]


def _canon(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("dmfb-aco")
    except Exception:  # noqa: BLE001 - a source checkout without metadata
        return "unknown"


# --------------------------------------------------------------------------- problems


def _natural(name: str) -> list:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def _suite_of(name: str) -> str:
    head = name.split("/", 1)[0]
    return head if head in GROUPS and "/" in name else "assays"


def expand_problems(specs: Iterable[str]) -> list[tuple[str, str]]:
    """``(name, suite)`` for every problem named: bundled names, groups (``suite1``, ``all``),
    globs over bundled names or files, folders (their files) and files; duplicates dropped."""
    from dmfb.io import bundled_names, bundled_resource

    bundled = bundled_names()
    out: list[tuple[str, str]] = []
    seen: set[str] = set()

    def add(name: str, suite: str) -> None:
        if name not in seen:
            seen.add(name)
            out.append((name, suite))

    for spec in specs:
        spec = str(spec)
        if spec == "all" or spec in GROUPS:
            groups = GROUPS if spec == "all" else (spec,)
            for n in bundled:
                if _suite_of(n) in groups:
                    add(n, _suite_of(n))
        elif os.path.isdir(spec):
            files = sorted((p for p in Path(spec).iterdir() if p.is_file()
                            and not p.name.startswith(".")
                            and p.suffix.lower() not in (".txt", ".md", ".png", ".csv")),
                           key=lambda p: _natural(p.name))
            if not files:
                raise InputError("the folder holds no problem files", file=spec)
            for p in files:
                add(str(p), "file")
        elif os.path.exists(spec):
            add(spec, "file")
        elif bundled_resource(spec) is not None:
            key = spec.removesuffix(".in").removeprefix("assays/")
            add(key, _suite_of(key))
        elif any(ch in spec for ch in "*?["):
            import fnmatch

            hits = [n for n in bundled if fnmatch.fnmatchcase(n, spec)]
            files = sorted(glob.glob(spec), key=_natural)
            if not hits and not files:
                raise InputError("the pattern matches no bundled problem and no file", file=spec)
            for n in hits:
                add(n, _suite_of(n))
            for f in files:
                if os.path.isfile(f):
                    add(f, "file")
        else:
            raise InputError("no such file, folder, group or bundled problem "
                             f"(groups: all, {', '.join(GROUPS)})", file=spec)
    return out


def _problem_payload(name: str) -> tuple[dict, str, float]:
    """The text the worker parses, the problem's content hash and a rough cost estimate."""
    from dmfb.formats.jsonfmt import write_problem_json
    from dmfb.io import bundled_resource, load_problem, read_text

    problem = load_problem(name)
    if os.path.exists(name):
        text = read_text(name)
    else:
        text = bundled_resource(name).read_text("utf-8")
    sha = _sha(write_problem_json(problem))
    subs = [(s.index, float(max(1, len(s.nets)) ** 1.5 * problem.width * problem.height))
            for s in problem.subproblems]
    payload = {"text": text, "name": problem.name, "file": name, "subs": subs}
    return payload, sha, sum(c for _, c in subs)


def routing_tasks(
    problems: Iterable[str],
    solvers: Sequence[tuple[str, dict]] | Sequence[tuple[str, dict, str]],
    seeds: Iterable[int],
    *,
    time_limit: float | None = None,
) -> list[Task]:
    """Problems (any spec :func:`expand_problems` takes) x ``(router, params[, label])`` x
    seeds, problem-major."""
    from scheduler.api import ROUTERS

    seeds = [int(s) for s in seeds]
    norm = []
    for s in solvers:
        name, params = s[0], dict(s[1])
        label = s[2] if len(s) > 2 and s[2] else _label(name, params)
        if name not in ROUTERS:
            raise InputError(f"unknown router {name!r} (choose from {', '.join(ROUTERS)})")
        norm.append((name, params, label))
    out = []
    for name, suite in expand_problems(problems):
        payload, sha, cost = _problem_payload(name)
        for router, params, label in norm:
            for seed in seeds:
                out.append(Task("route", name, sha, router, params, seed, label, suite,
                                time_limit, payload, cost))
    return out


def plan_tasks(
    maps: Iterable[str | tuple[str, Any]],
    solvers: Sequence[tuple[str, dict]] | Sequence[tuple[str, dict, str]],
    seeds: Iterable[int],
    *,
    start: tuple[int, int] | None = None,
    goal: tuple[int, int] | None = None,
) -> list[Task]:
    """Single-robot sweeps: maps (bundled names, files, or ``(name, grid)`` pairs of a name
    and a 0/1 array drawn in memory) x ``(planner, params[, label])`` x seeds; planners are
    :data:`PLAN_SOLVERS`, params go to their constructor."""
    import numpy as np

    from aco.grid import MapError, as_grid, check_endpoints, default_endpoints, load_map

    seeds = [int(s) for s in seeds]
    out = []
    for m in maps:
        try:
            if isinstance(m, tuple):
                m, grid = m
                grid = as_grid(grid).astype(np.int8)
            else:
                grid = load_map(m)
            d_start, d_goal = default_endpoints(grid)
            a = tuple(start) if start is not None else d_start
            b = tuple(goal) if goal is not None else d_goal
            check_endpoints(grid, a, b)
        except MapError as exc:
            raise InputError(exc.message, file=exc.file or str(m), line=exc.line) from None
        cells = np.asarray(grid).astype(int).tolist()
        sha = _sha(_canon({"grid": cells, "start": list(a), "goal": list(b)}))
        payload = {"grid": cells, "start": list(a), "goal": list(b)}
        for s in solvers:
            name, params = s[0], dict(s[1])
            label = s[2] if len(s) > 2 and s[2] else _label(name, params)
            if name not in PLAN_SOLVERS:
                raise InputError(f"unknown planner {name!r} (choose from "
                                 f"{', '.join(PLAN_SOLVERS)})")
            for seed in seeds:
                out.append(Task("plan", str(m), sha, name, params, seed, label, "maps",
                                None, payload, float(len(cells) * len(cells[0]))))
    return out


def _label(name: str, params: dict) -> str:
    if not params:
        return name
    return name + "[" + ",".join(f"{k}={params[k]}" for k in sorted(params)) + "]"


# --------------------------------------------------------------------------- one task


def _routes_sha(solution) -> str:
    doc = [[ss.index, ss.routed, [[d.net, list(d.source), [list(c) for c in d.route]]
                                  for d in ss.droplets]] for ss in solution.subproblems]
    return _sha(_canon(doc))


def _parse(task: Task):
    from dmfb.formats import read_problem_text

    p = task.payload
    return read_problem_text(p["text"], name=p["name"], file=p["file"])


def _route_part(task: Task, subs: list[int] | None):
    """Route (some subproblems of) the task's problem; the solution and the violations."""
    from dmfb.validate import ILLEGAL_RULES, validate
    from scheduler import route

    problem = _parse(task)
    solution = route(problem, router=task.solver, seed=task.seed, time_limit=task.time_limit,
                     subproblems=subs, **dict(task.params))
    violations = [str(v) for v in validate(problem, solution, subs) if v.rule in ILLEGAL_RULES]
    return problem, solution, violations


def _route_row(task: Task, keep_solution: bool) -> dict:
    problem, solution, violations = _route_part(task, None)
    return _route_figures(problem, solution, violations, keep_solution)


def _route_figures(problem, solution, violations: list[str], keep_solution: bool) -> dict:
    """The row's figures of a whole solution (also for one merged from parts)."""
    from dmfb.metrics import benchmark_metrics

    m = benchmark_metrics(solution, problem)
    bounds = []
    for ss in solution.subproblems:
        b = getattr(ss, "lower_bound", None)
        if b is None:
            b = getattr(ss, "bound", None)
        bounds.append(b)
    lower = sum(bounds) if bounds and all(b is not None for b in bounds) else None
    unrouted = [ss for ss in solution.subproblems if not ss.routed]
    status = "invalid" if violations else ("unrouted" if unrouted else "ok")
    reason = ""
    if violations:
        reason = f"{len(violations)} violations, first: {violations[0]}"
    elif unrouted:
        reason = f"subproblem {unrouted[0].index}: {unrouted[0].reason}"
    row = {
        "subproblems": m.subproblems,
        "routed": m.routed,
        "status": status,
        "reason": reason,
        "latest_arrival": m.latest_arrival_sum if m.all_routed else None,
        "latest_arrival_sum": m.latest_arrival_sum if m.all_routed else None,
        "latest_arrival_max": m.latest_arrival_max if m.all_routed else None,
        "lower_bound": lower,
        "gap": (m.latest_arrival_sum - lower) if (lower is not None and m.all_routed) else None,
        "cells": m.used_cells_distinct if m.all_routed else None,
        "cells_sum": m.used_cells_sum if m.all_routed else None,
        "violations": len(violations),
        "routes_sha256": _routes_sha(solution),
    }
    if keep_solution:
        from dmfb.formats.jsonfmt import write_solution_json

        row["_solution"] = write_solution_json(solution)
    return row


def _part_doc(task: Task, subs: list[int]) -> dict:
    from dmfb.formats.jsonfmt import solution_to_dict

    _, solution, violations = _route_part(task, subs)
    return {"_part": solution_to_dict(solution), "_violations": violations}


def merge_parts(task: Task, parts: Sequence[dict], keep_solution: bool = False) -> dict:
    """The task's row from the rows of its subproblem parts (see :func:`run_task`)."""
    from dmfb.formats.jsonfmt import solution_from_dict
    from dmfb.model import Solution

    row = _base_row(task)
    bad = [p for p in parts if "_part" not in p]
    if bad:
        row.update(status=bad[0].get("status") or "error",
                   reason=f"subproblems {bad[0].get('_subproblems')}: {bad[0].get('reason')}")
    else:
        problem = _parse(task)
        order = {s.index: k for k, s in enumerate(problem.subproblems)}
        subs = []
        for p in parts:
            subs.extend(solution_from_dict(p["_part"]).subproblems)
        subs.sort(key=lambda ss: order.get(ss.index, len(order)))
        first = parts[0]["_part"]
        solution = Solution(first["problem"], subs, router=first.get("router", ""),
                            seed=first.get("seed"))
        violations = [v for p in parts for v in p["_violations"]]
        row.update(_route_figures(problem, solution, violations, keep_solution))
    row.update(cpu_s=round(sum(p.get("cpu_s") or 0 for p in parts), 3),
               wall_s=round(sum(p.get("wall_s") or 0 for p in parts), 3),
               peak_rss_mb=max((p.get("peak_rss_mb") or 0 for p in parts), default=None),
               worker=" ".join(sorted({str(p.get("worker")) for p in parts})))
    return row


def _plan_row(task: Task, keep_solution: bool) -> dict:
    import numpy as np

    from aco import PLANNERS, exact

    p = task.payload
    grid = np.asarray(p["grid"], dtype=np.int8)
    start, goal = tuple(p["start"]), tuple(p["goal"])
    cls = PLANNERS[task.solver]
    try:
        planner = cls(**dict(task.params))
    except (TypeError, ValueError) as exc:
        raise InputError(f"bad parameter for planner {task.solver!r}: {exc}") from None
    cpu0 = time.process_time()
    r = planner.plan(grid, start, goal, seed=task.seed)
    plan_cpu = time.process_time() - cpu0
    moves = {k: task.params[k] for k in ("corner_cutting", "connectivity") if k in task.params}
    x, y = float(task.params.get("x", 1.0)), float(task.params.get("y", 1.0))
    opt = exact.min_score_path(grid, start, goal, x=x, y=y, **moves).score
    found = bool(r.path)
    row = {
        "status": "ok" if found else "unrouted",
        "reason": "" if found else "no ant reached the goal",
        "length": round(r.length, 6) if found else None,
        "turns": r.turns if found else None,
        "score": round(r.score, 6) if found else None,
        "optimum": round(opt, 6),
        "lower_bound": round(opt, 6),
        "gap": round(r.score - opt, 6) if found else None,
        "converged_iteration": r.converged_iteration,
        "routes_sha256": _sha(_canon([list(map(int, c)) for c in r.path])),
        "plan_cpu_s": round(plan_cpu, 4),
    }
    if keep_solution:
        row["_solution"] = json.dumps(r.to_dict())
    return row


def _compute(task: Task, keep_solution: bool, subs: list[int] | None = None) -> dict:
    try:
        if task.kind == "plan":
            return _plan_row(task, keep_solution)
        if subs is not None:
            return _part_doc(task, subs)
        return _route_row(task, keep_solution)
    except MemoryError:
        return {"status": "memory", "reason": "MemoryError (over the memory cap)"}
    except Exception as exc:  # noqa: BLE001 - any failure is a row, not the end
        return {"status": "error", "reason": f"{type(exc).__name__}: {exc}"}


_WARM = False


def _preload() -> None:
    """Import and warm up the routers once per process, before forking, so that each task's
    child does not pay for it again (the forked child shares the parent's imports)."""
    global _WARM
    if _WARM:
        return
    _WARM = True
    import dmfb.metrics  # noqa: F401
    import dmfb.validate  # noqa: F401
    from dmfb.model import Net, Problem, Subproblem
    from scheduler import route

    tiny = Problem("warm-up", 4, 4, (Subproblem(1, (), (Net("a", ((0, 0),), (3, 0)),)),), 20)
    for router in ("astar", "iaca"):
        try:
            route(tiny, router=router, seed=0)
        except Exception:  # noqa: BLE001, S112 - a missing router fails in its own task
            continue


def dask_setup(worker=None) -> None:
    """The hook of ``dask worker ADDR --preload scheduler.campaign``: warm up the routers
    while the worker starts, not in its first task."""
    _preload()


def _die_with_parent() -> None:
    """Linux: the child gets SIGKILL when its worker dies (no orphan keeps a core busy)."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover
            pass


def _run_forked(task: Task, keep_solution: bool, cap_s: float | None,
                memory_mb: float | None, subs: list[int] | None) -> tuple[dict, float, float]:
    """Run the task in a forked child; ``(row part, cpu seconds, peak RSS MB)``."""
    rfd, wfd = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: compute, send, exit without running the parent's handlers
        code = 0
        try:
            os.close(rfd)
            _die_with_parent()
            if memory_mb:
                import resource

                limit = int(memory_mb * 2**20)
                resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
            data = pickle.dumps(_compute(task, keep_solution, subs))
            view = memoryview(data)
            while view:
                view = view[os.write(wfd, view):]
        except BaseException:  # noqa: BLE001 - the parent reports the missing result
            code = 1
        finally:
            os._exit(code)
    os.close(wfd)
    chunks = []
    deadline = None if cap_s is None else time.monotonic() + cap_s
    timed_out = False
    try:
        while True:
            wait = None if deadline is None else max(0.0, deadline - time.monotonic())
            ready, _, _ = select.select([rfd], [], [], wait)
            if not ready:
                timed_out = True
                os.kill(pid, signal.SIGKILL)
                break
            chunk = os.read(rfd, 1 << 20)
            if not chunk:
                break
            chunks.append(chunk)
    except BaseException:
        os.kill(pid, signal.SIGKILL)
        os.wait4(pid, 0)
        raise
    finally:
        os.close(rfd)
    _, status, usage = os.wait4(pid, 0)
    cpu = usage.ru_utime + usage.ru_stime
    rss = usage.ru_maxrss / 1024.0  # kB on Linux
    if timed_out:
        return {"status": "timeout", "reason": f"over the wall-clock cap of {cap_s:g} s"}, cpu, rss
    if chunks and os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0:
        return pickle.loads(b"".join(chunks)), cpu, rss
    if os.WIFSIGNALED(status):
        sig = signal.Signals(os.WTERMSIG(status)).name
        why = "memory" if memory_mb and os.WTERMSIG(status) == signal.SIGKILL else "killed"
        return {"status": why, "reason": f"the task's process died ({sig})"}, cpu, rss
    return {"status": "error", "reason": f"the task's process exited with {status}"}, cpu, rss


def run_task(task: Task, *, keep_solution: bool = False, cap_s: float | None = None,
             memory_mb: float | None = None, isolate: bool = True,
             subproblems: list[int] | None = None) -> dict:
    """Run one task and return its row (never raises for a failing task).

    ``isolate``: in a forked child (POSIX), which makes ``cap_s`` (wall seconds) and
    ``memory_mb`` enforceable and CPU/peak memory the task's own. ``subproblems``: route only
    those (1-based) and return a *part* for :func:`merge_parts` instead of a row.
    """
    if isolate and hasattr(os, "fork"):
        _preload()
    t0 = time.perf_counter()
    if isolate and hasattr(os, "fork"):
        part, cpu, rss = _run_forked(task, keep_solution, cap_s, memory_mb, subproblems)
    else:
        import resource

        c0 = time.process_time()
        part = _compute(task, keep_solution, subproblems)
        cpu = time.process_time() - c0
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    row = _base_row(task) if subproblems is None else {"_subproblems": subproblems}
    row.update(part)
    row.update(cpu_s=round(cpu, 3), wall_s=round(time.perf_counter() - t0, 3),
               peak_rss_mb=round(rss, 1), worker=_worker_name())
    return row


def _units(task: Task, piece: float | None) -> list[tuple[list[int] | None, float]]:
    """The pieces a task runs as, with their costs: the whole task, or (when its estimated
    cost exceeds ``piece``) contiguous groups of its subproblems of about that cost each."""
    subs = task.payload.get("subs") if task.kind == "route" else None
    if piece is None or not subs or len(subs) < 2 or task.cost <= piece:
        return [(None, task.cost)]
    k = min(len(subs), math.ceil(task.cost / piece))
    share = task.cost / k
    out: list[tuple[list[int] | None, float]] = []
    group: list[int] = []
    acc = 0.0
    for n, (index, cost) in enumerate(subs):
        group.append(index)
        acc += cost
        left = len(subs) - n - 1
        if (acc >= share and len(out) < k - 1 and left) or not left:
            out.append((group, acc))
            group, acc = [], 0.0
    return out


def _base_row(task: Task) -> dict:
    return {
        "task": task.id,
        "kind": task.kind,
        "problem": task.problem,
        "suite": task.suite,
        "problem_sha256": task.problem_sha256,
        "solver": task.solver,
        "label": task.label,
        "params": dict(task.params),
        "seed": task.seed,
        "time_limit": task.time_limit,
        "version": _version(),
        "status": "",
        "reason": "",
        "latest_arrival": None,
        "lower_bound": None,
        "gap": None,
        "cells": None,
        "routes_sha256": None,
    }


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except Exception:  # noqa: BLE001 - not on a dask worker
        return f"local:{os.getpid()}"


# --------------------------------------------------------------------------- results file


def read_rows(path: str | os.PathLike) -> list[dict]:
    """The rows of a JSON-lines results file (a torn last line is ignored; the last row of a
    task wins)."""
    rows: dict[str, dict] = {}
    try:
        with open(path, encoding="utf-8") as fh:
            lines = fh.read().split("\n")
    except FileNotFoundError:
        return []
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", file=os.fspath(path)) from None
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            if n == len(lines):  # torn by a kill while writing: the task reruns
                continue
            raise InputError("not a JSON row", file=os.fspath(path), line=n) from None
        if not isinstance(row, dict) or "task" not in row:
            raise InputError("not a campaign row (no 'task' key)", file=os.fspath(path), line=n)
        rows.pop(row["task"], None)
        rows[row["task"]] = row
    return list(rows.values())


def _repair_tail(path: Path) -> None:
    """Cut a torn last line (no newline at the end) so that appended rows start clean."""
    if not path.exists() or path.stat().st_size == 0:
        return
    with open(path, "rb+") as fh:
        fh.seek(-1, os.SEEK_END)
        if fh.read(1) == b"\n":
            return
        data = fh.seek(0) or fh.read()
        fh.truncate(data.rfind(b"\n") + 1)


def comparable(row: dict) -> dict:
    """The row without what measures the run (CPU, wall, memory, worker)."""
    return {k: v for k, v in row.items() if k not in MEASURED_KEYS}


def write_csv(rows: Iterable[dict], path: str | os.PathLike) -> None:
    """Write rows as CSV (the :data:`CSV_KEYS` columns, params as JSON), atomically."""
    from dmfb.io import atomic_write_text

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_KEYS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        r = dict(r)
        r["params"] = _canon(r.get("params") or {})
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in CSV_KEYS})
    atomic_write_text(path, buf.getvalue())


# --------------------------------------------------------------------------- the engine


@dataclass
class CampaignResult:
    """What a campaign run did: every row of the campaign (old and new), in task order."""

    rows: list[dict]
    ran: int
    skipped: int
    failed: int
    wall_s: float
    workers: int
    output: str | None = None

    def as_dict(self) -> dict:
        """A JSON-ready summary (without the rows)."""
        d = asdict(self)
        d.pop("rows")
        return d


class _Progress:
    """A one-line progress bar on a terminal: done, running, failed, ETA."""

    def __init__(self, total: int, workers: int, stream=None):
        self.stream = stream if stream is not None else sys.stderr
        self.on = hasattr(self.stream, "isatty") and self.stream.isatty() and total > 0
        self.total, self.workers = total, max(1, workers)
        self.done = self.failed = 0
        self.t0 = time.monotonic()

    def __call__(self, row: dict) -> None:
        self.done += 1
        self.failed += row.get("status") not in ("ok", "unrouted")
        if not self.on:
            return
        spent = time.monotonic() - self.t0
        left = self.total - self.done
        eta = spent / self.done * left if self.done else 0.0
        running = min(left, self.workers)
        bar = "#" * (24 * self.done // self.total) + "." * (24 - 24 * self.done // self.total)
        self.stream.write(f"\rbatch [{bar}] {self.done}/{self.total} done, {running} running, "
                          f"{self.failed} failed, ETA {eta:5.0f} s ")
        if not left:
            self.stream.write("\n")
        self.stream.flush()


def _default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        return os.cpu_count() or 1


def run_campaign(
    tasks: Sequence[Task],
    output: str | os.PathLike | None = None,
    *,
    workers: int | None = None,
    scheduler_address: str | None = None,
    cap_s: float | None = None,
    memory_mb: float | None = None,
    resume: bool = True,
    retry: Iterable[str] = (),
    solutions: str | os.PathLike | None = None,
    csv_path: str | os.PathLike | None = None,
    on_row: Callable[[dict], None] | None = None,
    progress: bool = True,
    split: bool | None = None,
) -> CampaignResult:
    """Run ``tasks``; stream rows to ``output`` (JSON lines) and write ``csv_path``.

    * ``workers``: worker processes of the embedded ``LocalCluster`` (None: one per core;
      0: no dask, one task after another in this process);
    * ``scheduler_address``: join that cluster instead (``workers`` is then ignored);
    * ``cap_s`` / ``memory_mb``: per-task wall-clock and memory caps (status rows when hit);
    * ``resume``: skip tasks that already have a row in ``output`` (those whose status is
      in ``retry`` run again);
    * ``solutions``: a folder to write each task's solution JSON into;
    * ``on_row(row)``: called with each new row as it arrives;
    * ``split``: on dask, run a task that would hold up the end of the campaign (an assay of
      many subproblems) as several pieces of whole subproblems (default); the row is the
      same (the routers treat subproblems independently), with ``cpu_s``/``wall_s`` the sum
      over the pieces and ``cap_s`` applying per piece.

    Ctrl-C cancels the tasks in flight and re-raises ``KeyboardInterrupt``; every finished
    row is already in ``output``.
    """
    t0 = time.perf_counter()
    out_path = Path(output) if output is not None else None
    if out_path is not None and not (out_path.parent if str(out_path.parent) else Path(".")
                                     ).is_dir():
        raise InputError("no such directory for the results file", file=os.fspath(out_path))
    sol_dir = Path(solutions) if solutions is not None else None
    if sol_dir is not None:
        sol_dir.mkdir(parents=True, exist_ok=True)
    ids = [t.id for t in tasks]
    if len(set(ids)) != len(ids):
        dup = next(t for t in tasks if ids.count(t.id) > 1)
        raise InputError(f"the campaign holds a task twice ({dup.problem}, {dup.label}, "
                         f"seed {dup.seed})")
    have: dict[str, dict] = {}
    if out_path is not None and out_path.exists():
        if not resume:
            out_path.unlink()
        else:
            retry = set(retry)
            have = {r["task"]: r for r in read_rows(out_path) if r.get("status") not in retry}
            _repair_tail(out_path)
    todo = [t for t in tasks if t.id not in have]
    new: dict[str, dict] = {}
    fh = open(out_path, "a", encoding="utf-8") if out_path is not None else None  # noqa: SIM115
    n_workers = 0
    bar = _Progress(len(todo), workers or 1)

    def keep(row: dict) -> None:
        text = row.pop("_solution", None)
        if text is not None and sol_dir is not None:
            from dmfb.io import atomic_write_text

            safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{row['problem']}__{row['label']}")
            name = f"{safe}__s{row['seed']}.json"
            atomic_write_text(sol_dir / name, text)
            row["solution"] = os.fspath(sol_dir / name)
        row["finished"] = round(time.time(), 3)
        if fh is not None:
            fh.write(json.dumps(row, allow_nan=False) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        new[row["task"]] = row
        if progress:
            bar(row)
        if on_row is not None:
            on_row(row)

    kw = dict(keep_solution=sol_dir is not None, cap_s=cap_s, memory_mb=memory_mb)
    try:
        if todo and workers == 0 and scheduler_address is None:
            n_workers = 1
            for t in todo:
                keep(run_task(t, **kw))
        elif todo:
            n_workers = _run_dask(todo, keep, kw, workers, scheduler_address, bar,
                                  True if split is None else split)
    finally:
        if fh is not None:
            fh.close()
        done = [have.get(i) or new.get(i) for i in ids]
        rows = [r for r in done if r is not None]
        if csv_path is not None and out_path is not None:
            write_csv(rows, csv_path)
    failed = sum(r["status"] not in ("ok", "unrouted") for r in new.values())
    return CampaignResult(rows, len(new), len(tasks) - len(todo), failed,
                          round(time.perf_counter() - t0, 3), n_workers,
                          os.fspath(out_path) if out_path is not None else None)


_LEAN = {
    "distributed.worker.profile.enabled": False,
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.admin.system-monitor.gil.enabled": False,
    "distributed.admin.tick.interval": "1s",
}
"""Dask settings for the embedded cluster. Its defaults (a 10 ms profiler in every worker, a
100 ms memory monitor, a 20 ms event-loop tick) cost an idle 2-worker cluster about 15% of a
core, measured; with these about 2%. Our tasks run in forked children with their own limits,
so the worker-side profiler and memory monitor have nothing to add."""


def _run_dask(todo: Sequence[Task], keep: Callable[[dict], None], kw: dict,
              workers: int | None, address: str | None, bar: _Progress, split: bool) -> int:
    """Submit every task (or its subproblems), longest first; keep the rows as they finish."""
    import logging

    import dask
    from distributed import Client, LocalCluster, as_completed
    from distributed.client import FutureCancelledError

    cluster = None
    if address is None:
        n = workers if workers is not None else _default_workers()
        if n < 1:
            raise InputError(f"--workers must be a positive number, not {n}")
        # The workers ignore Ctrl-C (they inherit the ignored SIGINT across spawn): this
        # process cancels their tasks and closes them, without a traceback from each.
        main = threading.current_thread() is threading.main_thread()
        old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            with dask.config.set(_LEAN):  # read when the scheduler and workers start
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=logging.CRITICAL)
                client = Client(cluster)
        finally:
            if main:
                signal.signal(signal.SIGINT, old)
    else:
        try:
            client = Client(address, timeout=20)
        except (OSError, TimeoutError) as exc:
            raise InputError(f"cannot reach the dask scheduler: {exc}", file=address) from None
    try:
        n_workers = len(client.scheduler_info().get("workers", {}))
        bar.workers = max(1, n_workers)
        by_key: dict[str, tuple[Task, int]] = {}
        parts: dict[str, list[dict | None]] = {}
        futures = []
        # a piece of about a quarter of a worker's fair share of the campaign: enough pieces
        # to balance the tail, few enough that their overhead (fork, parse, merge) is noise
        piece = sum(t.cost for t in todo) / (4 * max(1, n_workers)) if split else None
        for t in todo:
            units = _units(t, piece)
            parts[t.id] = [None] * len(units)
            for j, (subs, cost) in enumerate(units):
                key = f"dmfb-{t.id}" + ("" if subs is None else f"-{j}")
                f = client.submit(run_task, t, key=key, pure=False, priority=int(cost),
                                  subproblems=subs, **kw)
                by_key[f.key] = (t, j)
                futures.append(f)
        for fut in as_completed(futures):
            t, j = by_key[fut.key]
            try:
                row = fut.result()
            except FutureCancelledError:
                continue
            except Exception as exc:  # noqa: BLE001 - KilledWorker and the like
                row = _base_row(t) if len(parts[t.id]) == 1 else {"_subproblems": j}
                status = "killed" if type(exc).__name__ == "KilledWorker" else "error"
                row.update(status=status, reason=f"{type(exc).__name__}: {exc}",
                           cpu_s=None, wall_s=None, peak_rss_mb=None, worker=None)
            fut.release()
            mine = parts[t.id]
            mine[j] = row
            if len(mine) > 1:
                if any(p is None for p in mine):
                    continue
                row = merge_parts(t, mine, kw["keep_solution"])
            del parts[t.id]
            keep(row)
    except KeyboardInterrupt:
        if cluster is None:  # a shared cluster: stop our queued tasks there (ours just closes)
            client.cancel(futures)
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return n_workers


# --------------------------------------------------------------------------- front ends


def batch(
    problems: Iterable[str],
    solvers: Iterable[str | tuple[str, dict]] = ("iaca",),
    seeds: Iterable[int] = (0,),
    output: str | os.PathLike | None = None,
    *,
    time_limit: float | None = None,
    **options,
) -> CampaignResult:
    """The one-call API: route ``problems`` with ``solvers`` (names or ``(name, params)``)
    for every seed; ``options`` go to :func:`run_campaign`."""
    specs = [(s, {}) if isinstance(s, str) else tuple(s) for s in solvers]
    tasks = routing_tasks(list(problems), specs, list(seeds), time_limit=time_limit)
    return run_campaign(tasks, output, **options)


def load_campaign_file(path: str | os.PathLike) -> tuple[list[Task], dict]:
    """Tasks and run options from a TOML or JSON campaign file (see ``docs/campaigns.md``)."""
    from dmfb.io import read_text

    text = read_text(path)
    fname = os.fspath(path)
    try:
        if fname.endswith(".toml"):
            import tomllib

            doc = tomllib.loads(text)
        else:
            doc = json.loads(text)
    except (ValueError, TypeError) as exc:
        raise InputError(f"not a campaign file: {exc}", file=fname) from None
    if not isinstance(doc, dict):
        raise InputError("a campaign file holds one table/object", file=fname)
    known = {"problems", "maps", "solvers", "seeds", "time_limit", "start", "goal", "workers",
             "scheduler", "cap", "memory_mb"}
    extra = sorted(set(doc) - known)
    if extra:
        raise InputError(f"unknown key {extra[0]!r} (known: {', '.join(sorted(known))})",
                         file=fname)
    seeds = doc.get("seeds", [0])
    if not isinstance(seeds, list) or not all(isinstance(s, int) for s in seeds):
        raise InputError("'seeds' must be a list of integers", file=fname)
    solvers = []
    for k, s in enumerate(doc.get("solvers", [{"name": "iaca"}])):
        if isinstance(s, str):
            s = {"name": s}
        if not isinstance(s, dict) or "name" not in s:
            raise InputError(f"solvers[{k}] needs a 'name'", file=fname)
        params = s.get("params", {})
        if not isinstance(params, dict):
            raise InputError(f"solvers[{k}].params must be a table", file=fname)
        solvers.append((s["name"], params, s.get("label", "")))
    if ("problems" in doc) == ("maps" in doc):
        raise InputError("give either 'problems' (routing) or 'maps' (plan sweep)", file=fname)
    if "maps" in doc:
        tasks = plan_tasks(doc["maps"], solvers, seeds, start=doc.get("start"),
                           goal=doc.get("goal"))
    else:
        tasks = routing_tasks(doc["problems"], solvers, seeds, time_limit=doc.get("time_limit"))
    opts = {k: doc[k] for k in ("workers", "cap", "memory_mb") if k in doc}
    if "scheduler" in doc:
        opts["scheduler_address"] = doc["scheduler"]
    if "cap" in opts:
        opts["cap_s"] = opts.pop("cap")
    return tasks, opts
