"""``dmfb route`` end to end: report lines, JSON keys, the ``-o`` file, exit codes."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from dmfb.cli import main
from dmfb.io import load_problem, load_solution, save_problem
from dmfb.model import Net, Problem, Subproblem
from dmfb.validate import validate

pytestmark = pytest.mark.filterwarnings("ignore")


def test_bundled_assay_routes_writes_and_validates(tmp_path, capsys):
    out = tmp_path / "sol.json"
    code = main(["route", "in-vitro_2", "--router", "astar", "--json", "-o", str(out)])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0
    assert set(doc) >= {"problem", "router", "seed", "subproblems", "total", "violations", "output"}
    assert doc["problem"] == "in-vitro_2" and doc["router"] == "astar" and doc["violations"] == []
    assert len(doc["subproblems"]) == 15 and doc["total"]["all_routed"] is True
    row = doc["subproblems"][0]
    assert set(row) >= {"index", "routed", "latest_arrival", "used_cells", "cpu_time", "reason"}
    assert all(r["latest_arrival"] <= 20 for r in doc["subproblems"])
    assert doc["total"]["latest_arrival_max"] == max(
        r["latest_arrival"] for r in doc["subproblems"]
    )
    assert doc["output"] == str(out)
    problem = load_problem("in-vitro_2")
    assert validate(problem, load_solution(out)) == []


def test_text_report_one_subproblem(capsys):
    code = main(["route", "protein_1", "-r", "astar", "--subproblem", "3", "--seed", "2"])
    text = capsys.readouterr().out.strip().splitlines()
    assert code == 0
    assert text[0].startswith("subproblem 3: routed, latest arrival ")
    assert "1 of 1 subproblems routed" in text[-1]


def test_failed_subproblem_exit_1_and_no_file(tmp_path, capsys):
    subs = (
        Subproblem(1, (), (Net("ok", ((0, 0),), (2, 0)),)),
        Subproblem(2, (), (Net("far", ((0, 0),), (7, 7)),)),
    )
    path = tmp_path / "late.json"
    save_problem(Problem("late", 8, 8, subs, timing_constraint=10), path)
    out = tmp_path / "sol.json"
    code = main(["route", str(path), "-r", "astar", "-o", str(out)])
    text = capsys.readouterr().out
    assert code == 1 and not out.exists()
    assert "subproblem 1: routed" in text and "subproblem 2: FAILED: " in text
    assert "not written" in text
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind either


def test_bad_input_exit_2(capsys):
    assert main(["route", "in-vitro_2", "-r", "astar", "-k", "99"]) == 2
    assert main(["route", "in-vitro_2", "-r", "astar", "-p", "nonsense"]) == 2
    assert main(["route", "in-vitro_2", "-r", "astar", "-p", "bogus=1"]) == 2
    assert main(["route", "in-vitro_2", "-r", "astar", "--time-limit", "0"]) == 2
    assert main(["route", "no-such-benchmark", "-r", "astar"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("dmfb route: error:") == 5


def test_installed_command_runs(tmp_path):
    out = tmp_path / "s.json"
    cmd = [sys.executable, "-m", "dmfb", "route", "suite2/benchmark_1_minsik", "-r", "astar"]
    done = subprocess.run([*cmd, "-o", str(out)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "1 of 1 subproblems routed" in done.stdout and out.exists()
    assert "routing [" not in done.stderr  # no progress bar when stderr is not a terminal


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["-p", "seed=3"], ["'seed'", "--seed"]),
        (["-p", "time_limit=1"], ["'time_limit'", "--time-limit"]),
        (["-p", "nonsense=1"], ["'nonsense'", "valid:"]),
        (["-p", "n_ants=-5"], ["n_ants"]),
        (["-p", "n_ants=2.5"], ["'n_ants'", "int"]),
        (["-p", "greedy_stop=maybe"], ["'greedy_stop'", "bool"]),
        (["--time-limit", "nan"], ["time limit"]),
        (["--time-limit", "inf"], ["time limit"]),
    ],
)
def test_bad_solver_parameters_one_line_exit_2(extra, words, capsys, tmp_path):
    out = tmp_path / "x.json"
    code = main(["route", "in-vitro_2", "-k", "1", *extra, "-o", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "Traceback" not in err[0] and not out.exists()
    for w in words:
        assert w in err[0]


def test_unknown_router_exit_2(capsys):
    assert main(["route", "in-vitro_2", "--router", "foo"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'foo'" in err[0] and "iaca" in err[0]


def test_text_output_says_constraint_unit_gap_and_validity(capsys):
    assert main(["route", "in-vitro_2", "-k", "1", "-r", "astar"]) == 0
    text = capsys.readouterr().out
    assert "cycles (timing constraint 20)" in text and "optimal (lower bound" in text
    assert "all valid (checked by the validator)" in text


def test_json_carries_bound_gap_and_valid_false_when_unrouted(tmp_path, capsys):
    subs = (Subproblem(1, (), (Net("far", ((0, 0),), (7, 7)),)),)
    path = tmp_path / "late.json"
    save_problem(Problem("late", 8, 8, subs, timing_constraint=10), path)
    assert main(["route", str(path), "-r", "astar", "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["total"]["valid"] is False and doc["total"]["all_routed"] is False
    assert main(["route", "in-vitro_2", "-k", "2", "-r", "astar", "--json"]) == 0
    row = json.loads(capsys.readouterr().out)["subproblems"][0]
    assert row["lower_bound"] is not None and row["gap"] == 0.0
