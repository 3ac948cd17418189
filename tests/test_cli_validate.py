"""``dmfb validate`` and ``dmfb stats`` end to end: exit codes, one line per violation, JSON."""

from __future__ import annotations

import json

import pytest

from dmfb.cli import main
from dmfb.io import save_problem, save_solution
from dmfb.model import (
    DropletRoute,
    Net,
    Problem,
    Rect,
    Solution,
    Subproblem,
    SubproblemSolution,
)


def problem():
    s1 = Subproblem(
        1,
        (Rect(2, 2, 3, 3, "M1"),),
        (Net("a", ((0, 0),), (4, 0)), Net("b", ((0, 5),), (4, 5))),
    )
    s2 = Subproblem(2, (), (Net("c", ((0, 0),), (2, 0)),))
    return Problem("toy", 6, 6, (s1, s2), timing_constraint=20)


def good():
    return Solution(
        "toy",
        [
            SubproblemSolution(
                1,
                True,
                [
                    DropletRoute("a", (0, 0), (4, 0), [(x, 0) for x in range(5)]),
                    DropletRoute("b", (0, 5), (4, 5), [(x, 5) for x in range(5)]),
                ],
                cpu_time=0.5,
            ),
            SubproblemSolution(
                2, True, [DropletRoute("c", (0, 0), (2, 0), [(0, 0), (1, 0), (2, 0)])]
            ),
        ],
        router="hand",
    )


@pytest.fixture
def files(tmp_path):
    p = tmp_path / "toy.json"
    save_problem(problem(), p, "json")
    ok = tmp_path / "ok.json"
    save_solution(good(), ok)
    bad_sol = good()
    a = bad_sol.subproblems[0].droplets[0]
    a.route = [(0, 0), (1, 1), (2, 1), (3, 1), (4, 1), (4, 0)]  # diagonal, then into b's way
    bad_sol.subproblems[0].droplets[1].route = [(0, 5), (1, 5), (2, 4), (3, 4), (4, 4), (4, 5)]
    bad_sol.subproblems[1].routed = False
    bad = tmp_path / "bad.json"
    save_solution(bad_sol, bad)
    return p, ok, bad


def test_valid_exit_0(files, capsys):
    p, ok, _ = files
    assert main(["validate", str(p), str(ok)]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out == ["toy: valid: 2 of 2 subproblems routed, no violations"]


def test_invalid_exit_1_every_violation_one_line(files, capsys):
    p, _, bad = files
    assert main(["validate", str(p), str(bad)]) == 1
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-1].startswith("toy: INVALID: ") and "1 of 2 subproblems not routed" in lines[-1]
    body = lines[:-1]
    assert any("move" in ln and "cycle 1" in ln for ln in body)
    assert sum(": move: " in ln for ln in body) == 2
    assert any(": unrouted: " in ln and ln.startswith("subproblem 2") for ln in body)
    assert all(ln.startswith("subproblem ") for ln in body)


def test_json_and_subproblem_filter(files, capsys):
    p, _, bad = files
    assert main(["validate", str(p), str(bad), "--json", "-k", "2"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["valid"] is False and doc["counts"] == {"unrouted": 1}
    assert doc["subproblems_checked"] == 1 and doc["violations"][0]["subproblem"] == 2
    assert main(["validate", str(p), str(bad), "--json", "-k", "1"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert "unrouted" not in doc["counts"] and doc["counts"]["move"] == 2


def test_bad_input_exit_2(files, tmp_path, capsys):
    p, ok, _ = files
    assert main(["validate", str(p), str(tmp_path / "missing.json")]) == 2
    junk = tmp_path / "junk.json"
    junk.write_text("{not json")
    assert main(["validate", str(p), str(junk)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "junk.json" in err
    assert main(["validate", str(p), str(ok), "-k", "9"]) == 2


def test_stats_table_and_json(files, capsys):
    p, ok, _ = files
    assert main(["stats", str(ok), "--problem", str(p)]) == 0
    out = capsys.readouterr().out
    assert "latest T" in out and "distinct cells" in out and "validator: valid" in out
    assert main(["stats", str(ok), "--problem", str(p), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["latest_arrival_max"] == 4 and doc["routed"] == 2 and doc["violations"] == 0
    assert doc["used_cells_sum"] == 3 + 3 + 1 and doc["cpu_time"] == 0.5
    assert main(["stats", str(ok), "--problem", str(p), "--format", "markdown"]) == 0
    assert capsys.readouterr().out.startswith("| sub |")


def test_stats_loads_the_problem_the_solution_names(tmp_path, capsys):
    sub = SubproblemSolution(1, True, [DropletRoute("n0", (0, 0), (0, 0), [(0, 0)])], cpu_time=0.0)
    s = Solution("no-such-problem-anywhere", [sub])
    f = tmp_path / "s.json"
    save_solution(s, f)
    assert main(["stats", str(f)]) == 0  # the problem cannot be found: a warning, no check
    captured = capsys.readouterr()
    assert "warning" in captured.err and "validator" not in captured.out


def test_stats_by_bundled_name_counts_unrouted(tmp_path, capsys):
    s = Solution("in-vitro_1", [SubproblemSolution(k, False) for k in range(1, 12)])
    f = tmp_path / "s.json"
    save_solution(s, f)
    assert main(["stats", str(f)]) == 0
    out = capsys.readouterr().out
    assert "validator: 0 rule violations, 11 subproblems not routed" in out
