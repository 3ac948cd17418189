"""``dmfb info`` and ``dmfb export`` through the command line entry point."""

from __future__ import annotations

import json

import pytest

from dmfb.cli import main
from dmfb.io import load_problem, save_solution
from dmfb.model import DropletRoute, Solution, SubproblemSolution


def test_info_json_keys_and_counts(capsys):
    assert main(["info", "in-vitro_1", "--json"]) == 0
    out, err = capsys.readouterr()
    info = json.loads(out)
    assert {k: info[k] for k in ("width", "height", "subproblems", "nets", "droplets",
                                 "three_pin_nets", "timing_constraint",
                                 "max_nets_per_subproblem")} == {
        "width": 16, "height": 16, "subproblems": 11, "nets": 28, "droplets": 34,
        "three_pin_nets": 6, "timing_constraint": 20, "max_nets_per_subproblem": 5}
    assert len(info["per_subproblem"]) == 11 and info["per_subproblem"][0]["nets"] == 3
    assert info["blockages"] == sum(p["blockages"] for p in info["per_subproblem"])
    # the accepted typo is reported once, on one line
    assert err == ("dmfb info: warning: in-vitro_1:248: 'BEGIN SIBPROBLEM' read as "
                   "'BEGIN SUBPROBLEM'\n")


def test_info_text(capsys):
    assert main(["info", "suite1/test_24_24_3", "--per-subproblem"]) == 0
    out = capsys.readouterr().out
    assert "24 x 24 electrode array" in out and "nets                 24 (0 3-pin" in out
    assert "timing constraint    1500" in out and out.count("\n") >= 8


def test_info_bad_input_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.in"
    bad.write_text("grid 5 5 9\nblock 3 3 1 1\nnets 0\n")
    assert main(["info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"dmfb info: error: {bad}:2: block 0: inverted rectangle")
    assert err.count("\n") == 1
    assert main(["info", "no-such-bench"]) == 2


@pytest.fixture
def routed(tmp_path):
    problem = load_problem("suite2/benchmark_2_minsik")
    drops = []
    for d in problem.subproblems[0].droplets():
        drops.append(DropletRoute(d.net.name, d.source, d.sink, [d.source, d.sink]))
    path = tmp_path / "sol.json"
    save_solution(Solution(problem.name, [SubproblemSolution(1, True, drops)]), path)
    return path


def test_export_bio(tmp_path, routed, capsys):
    out = tmp_path / "b2.bio"
    assert main(["export", "suite2/benchmark_2_minsik", str(routed), "--subproblem", "1",
                 "--format", "bio", "-o", str(out)]) == 0
    text = out.read_text()
    assert text.startswith("# suite2/benchmark_2_minsik subproblem 1\ngrid\n(1,1) (13,13)\nend")
    assert "\nroutes\n1 " in text and text.endswith("end\n")
    assert main(["export", "suite2/benchmark_2_minsik", str(routed)]) == 0
    assert capsys.readouterr().out == text


def test_export_errors(tmp_path, routed, capsys):
    out = tmp_path / "x.bio"
    assert main(["export", "in-vitro_1", str(routed), "-o", str(out)]) == 2
    assert "choose one with --subproblem" in capsys.readouterr().err
    assert main(["export", "in-vitro_1", str(routed), "-k", "4", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "is for 'suite2/benchmark_2_minsik'" in err and "no subproblem 4" in err
    assert not out.exists()
