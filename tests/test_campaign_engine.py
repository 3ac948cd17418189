"""The campaign engine: rows checked against the validator, resume, status rows, local cluster."""

from __future__ import annotations

import json
import os
import signal
import time
from dataclasses import replace

import pytest

from dmfb.cli import main
from dmfb.io import load_problem, load_solution, save_problem
from dmfb.metrics import benchmark_metrics
from dmfb.validate import validate
from scheduler import campaign as cp

PROBLEM = "examples/entropy_fig1"
FAST = {"improve": False}


@pytest.fixture(scope="module")
def twice(tmp_path_factory):
    """A problem file with entropy_fig1's subproblem twice (so that tasks can be split)."""
    p = load_problem(PROBLEM)
    sub = p.subproblems[0]
    path = tmp_path_factory.mktemp("twice") / "twice.json"
    save_problem(replace(p, subproblems=(sub, replace(sub, index=2))), path)
    return str(path)


def _tasks(seeds=(0, 1), problems=(PROBLEM,)):
    return cp.routing_tasks(list(problems), [("astar", FAST), ("iaca", FAST)], list(seeds),
                            time_limit=0.5)


def _same(row):
    """What two runs of a task must agree on."""
    return {k: v for k, v in cp.comparable(row).items() if k not in ("solution", "finished")}


@pytest.fixture(scope="module")
def sequential(tmp_path_factory):
    """The campaign run one task after another, with its solutions written out."""
    d = tmp_path_factory.mktemp("seq")
    result = cp.run_campaign(_tasks(), d / "rows.jsonl", workers=0, solutions=d / "sol",
                             csv_path=d / "rows.csv", progress=False)
    return d, result


def test_rows_agree_with_the_validator_and_the_solution_files(sequential):
    d, result = sequential
    problem = load_problem(PROBLEM)
    files = sorted((d / "sol").glob("*.json"))
    assert len(result.rows) == len(files) == 4
    for row in result.rows:
        assert row["status"] == "ok", row["reason"]
        sol = load_solution(row["solution"])
        assert validate(problem, sol) == []  # checked again here, independently of the worker
        m = benchmark_metrics(sol, problem)
        assert row["latest_arrival_max"] == m.latest_arrival_max
        assert row["latest_arrival_sum"] == m.latest_arrival_sum
        assert row["cells"] == m.used_cells_distinct
        assert row["routes_sha256"] == cp._routes_sha(sol)
        assert row["cpu_s"] > 0 and row["wall_s"] >= 0 and row["peak_rss_mb"] > 1
    header = (d / "rows.csv").read_text().splitlines()[0].split(",")
    for key in ("problem", "solver", "seed", "status", "latest_arrival", "lower_bound", "gap",
                "wall_s", "routes_sha256"):
        assert key in header


def test_resume_reruns_only_the_missing_and_torn_rows(sequential, tmp_path):
    d, first = sequential
    lines = (d / "rows.jsonl").read_text().splitlines()
    out = tmp_path / "rows.jsonl"
    # a kill while writing row 3: two whole rows and a torn one
    out.write_text("\n".join(lines[:2]) + "\n" + lines[2][: len(lines[2]) // 2])
    result = cp.run_campaign(_tasks(), out, workers=0, progress=False)
    assert (result.ran, result.skipped) == (2, 2)
    rows = [json.loads(x) for x in out.read_text().splitlines()]
    assert sorted(r["task"] for r in rows) == sorted(t.id for t in _tasks())
    assert [_same(r) for r in result.rows] == [_same(r) for r in first.rows]
    again = cp.run_campaign(_tasks(), out, workers=0, progress=False)
    assert again.ran == 0 and len(out.read_text().splitlines()) == 4


def test_failures_are_rows_with_their_status(tmp_path, monkeypatch):
    [bad] = cp.routing_tasks([PROBLEM], [("astar", {"no_such_parameter": 1})], [0])
    rows = {}
    result = cp.run_campaign([bad], tmp_path / "a.jsonl", workers=0, progress=False)
    rows["error"] = result.rows[0]
    [task] = cp.routing_tasks([PROBLEM], [("astar", {})], [0])
    # the task's child is forked from this process, so these stand-ins run in it
    monkeypatch.setattr(cp, "_route_row", lambda *a: time.sleep(30))
    rows["timeout"] = cp.run_task(task, cap_s=0.2)
    monkeypatch.setattr(cp, "_route_row", lambda *a: bytearray(4 << 30))
    rows["memory"] = cp.run_task(task, memory_mb=2000, cap_s=30)
    monkeypatch.setattr(cp, "_route_row", lambda *a: os.kill(os.getpid(), signal.SIGKILL))
    rows["killed"] = cp.run_task(task, cap_s=30)
    for status, row in rows.items():
        assert row["status"] == status, row
        assert row["reason"]
    assert "no_such_parameter" in rows["error"]["reason"]
    assert rows["timeout"]["wall_s"] < 10


def test_split_parts_merge_into_the_whole_tasks_row(twice):
    for task in _tasks((0,), (twice,)):
        whole = cp.run_task(task)
        parts = [cp.run_task(task, subproblems=[k]) for k in (1, 2)]
        merged = cp.merge_parts(task, parts)
        assert whole["status"] == "ok" and whole["subproblems"] == 2
        assert _same(merged) == _same(whole)


def test_local_cluster_interrupted_then_resumed_gives_the_same_rows(twice, tmp_path):
    tasks = _tasks((0,), (PROBLEM, twice))
    first = cp.run_campaign(tasks, None, workers=0, progress=False)
    out = tmp_path / "rows.jsonl"
    seen = []

    def interrupt(row):
        seen.append(row)
        raise KeyboardInterrupt  # as Ctrl-C would, after the first finished row

    with pytest.raises(KeyboardInterrupt):
        cp.run_campaign(tasks, out, workers=2, on_row=interrupt, progress=False)
    kept = [json.loads(x) for x in out.read_text().splitlines()]
    assert [r["task"] for r in kept] == [seen[0]["task"]]
    result = cp.run_campaign(tasks, out, workers=2, progress=False)  # split into subproblems
    assert result.workers == 2 and result.skipped == 1 and result.ran == 3
    rows = [json.loads(x) for x in out.read_text().splitlines()]
    assert sorted(r["task"] for r in rows) == sorted(t.id for t in tasks)
    assert all(r["worker"].startswith("tcp://") for r in rows[1:])  # ran on dask workers
    assert [_same(r) for r in result.rows] == [_same(r) for r in first.rows]


def test_plan_sweep_runs_through_the_same_engine():
    tasks = cp.plan_tasks(["g20_classic_weilei001"], [("iaca", {"n_ants": 5, "n_iterations": 3})],
                          [0, 1])
    result = cp.run_campaign(tasks, None, workers=0, progress=False)
    for row in result.rows:
        assert row["kind"] == "plan" and row["status"] == "ok"
        assert row["score"] >= row["optimum"] - 1e-9 and row["gap"] >= -1e-9


def test_cli_bad_input_is_one_line_exit_2(tmp_path, capsys):
    assert main(["batch", "no_such_problem_x", "-o", str(tmp_path / "r.jsonl")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no_such_problem_x" in err[0]
    assert main(["batch", PROBLEM, "--seeds", "a", "-o", str(tmp_path / "r.jsonl")]) == 2
    assert not (tmp_path / "r.jsonl").exists()


def test_progress_bar_on_a_terminal_only():
    import io

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty, pipe = Tty(), io.StringIO()
    for stream in (tty, pipe):
        bar = cp._Progress(3, 2, stream)
        for status in ("ok", "error", "unrouted"):
            bar({"status": status})
    assert pipe.getvalue() == ""
    text = tty.getvalue()
    assert "1/3 done, 2 running, 0 failed" in text and "2/3 done, 1 running, 1 failed" in text
    assert "3/3 done, 0 running, 1 failed" in text and "ETA" in text and text.endswith("\n")


def test_campaign_file_names_problems_solvers_and_seeds(tmp_path):
    from dmfb.errors import InputError

    f = tmp_path / "c.toml"
    f.write_text('problems = ["examples"]\nseeds = [0, 1, 2]\ncap = 60\n'
                 '[[solvers]]\nname = "astar"\n'
                 '[[solvers]]\nname = "iaca"\nlabel = "iaca-8"\nparams = { ants = 8 }\n')
    tasks, opts = cp.load_campaign_file(f)
    assert len(tasks) == 2 * 2 * 3 and opts == {"cap_s": 60}
    assert {t.label for t in tasks} == {"astar", "iaca-8"}
    assert {t.problem for t in tasks} == {"examples/entropy_fig1", "examples/high_performance_fig5"}
    assert len({t.id for t in tasks}) == len(tasks)
    f.write_text('problems = ["examples"]\nsolver = "astar"\n')
    with pytest.raises(InputError, match="unknown key 'solver'"):
        cp.load_campaign_file(f)


def test_lean_cluster_settings_name_real_dask_keys():
    """Every setting the embedded cluster starts with is a key dask knows (a renamed or
    misspelt key would silently leave the costly default on)."""
    import dask
    import distributed  # noqa: F401 - registers the distributed.* defaults

    for key, value in cp._LEAN.items():
        default = dask.config.get(key)  # KeyError for an unknown key
        assert type(default) is type(value), key
    with dask.config.set(cp._LEAN):
        assert dask.config.get("distributed.worker.profile.enabled") is False


def test_plan_solver_names_are_the_aco_planners():
    """A campaign accepts exactly the planners ``aco.PLANNERS`` names."""
    from aco import PLANNERS

    assert set(cp.PLAN_SOLVERS) == set(PLANNERS)
