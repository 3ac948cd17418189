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
    assert err == ""  # our bundled copies carry no typos


def test_typo_in_a_users_copy_is_read_with_one_warning(tmp_path, capsys):
    from dmfb.io import bundled_resource

    text = bundled_resource("in-vitro_1").read_text("utf-8").splitlines(keepends=True)
    assert text[247] == "BEGIN SUBPROBLEM 9\n"
    text[247] = "BEGIN SIBPROBLEM 9\n"  # the original file's typo
    copy = tmp_path / "in-vitro_1.in"
    copy.write_text("".join(text))
    assert main(["info", str(copy), "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["subproblems"] == 11
    assert err == (f"dmfb info: warning: {copy}:248: 'BEGIN SIBPROBLEM' read as "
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
    said = capsys.readouterr()
    assert said.out.startswith(f"wrote {out} (BioViz .bio: suite2/benchmark_2_minsik subproblem 1")
    # the fixture's routes jump from source to sink: exported, with one warning
    assert said.err.count("\n") == 1 and "warning: subproblem 1: the routes break" in said.err
    assert "first move" in said.err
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
    assert err.endswith(f"dmfb export: error: {routed}: the solution is for problem "
                        "'suite2/benchmark_2_minsik', not 'in-vitro_1'\n")
    assert main(["export", "suite2/benchmark_2_minsik", str(routed), "-o", str(tmp_path)]) == 2
    assert capsys.readouterr().err == f"dmfb export: error: {tmp_path}: is a directory, " \
        "expected a file name\n"
    assert main(["export", "suite2/benchmark_2_minsik", str(routed), "-o", "x.png"]) == 2
    assert "unsupported extension '.png'" in capsys.readouterr().err
    assert not out.exists()
