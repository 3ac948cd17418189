"""``dmfb plan``: the JSON keys, the figure, and one clear line for every bad input."""

from __future__ import annotations

import json

import pytest

from dmfb.cli import main

KEYS = {"path", "length", "turns", "score", "converged_iteration", "iterations",
        "trapped_ants", "seed", "elapsed_s"}
FAST = ["--ants", "6", "--iterations", "4", "--max-steps", "0"]


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("algorithm", ["iaca", "as", "acs", "astar", "exact"])
def test_json_keys(capsys, algorithm):
    rc, out, err = run(capsys, "plan", "g20_classic_weilei001", "-a", algorithm, "--json", *FAST)
    assert rc == 0, err
    data = json.loads(out)
    assert KEYS <= set(data)
    assert data["path"][0] == [0, 0] and data["path"][-1] == [19, 19]
    assert data["seed"] == 0
    if algorithm in ("exact",):
        assert data["score"] == pytest.approx(data["optimum"]["score"])


def test_all_with_plot_and_options(capsys, tmp_path):
    png = tmp_path / "fig.png"
    rc, out, err = run(
        capsys, "plan", "g20_classic_weilei001", "-a", "all", "--json", "--plot", str(png),
        "--turn-mode", "circular", "--corner-cutting", "--seed", "3", "--deposit",
        "iteration_best", "--prune", "--direction", "progress", *FAST,
    )
    assert rc == 0, err
    data = json.loads(out)
    assert KEYS <= set(data) and set(data["algorithms"]) == {"as", "acs", "iaca"}
    assert data["seed"] == 3 and data["params"]["turn_mode"] == "circular"
    assert data["params"]["deposit"] == "iteration_best" and data["params"]["prune"] is True
    assert data["params"]["direction"] == "progress"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert list(tmp_path.iterdir()) == [png]  # no temp file left behind


def test_human_summary_and_file_map(capsys, tmp_path):
    m = tmp_path / "m.txt"
    m.write_text("0 0 0\n0 1 0\n0 0 0\n")
    rc, out, _ = run(capsys, "plan", str(m), "--start", "0,0", "--goal", "2,2", *FAST)
    assert rc == 0 and "iaca [preset robust]: length 4.000, turns 1" in out
    assert "path:" not in out
    rc, out, _ = run(capsys, "plan", str(m), "--path", *FAST)
    assert rc == 0 and ("path: 0,0 1,0 2,0 2,1 2,2" in out or "path: 0,0 0,1 0,2 1,2 2,2" in out)


@pytest.mark.parametrize(
    "content, args, message",
    [
        (None, [], "no such map"),
        ("0 0\n0\n", [], "ragged"),
        ("0 0\n0 2\n", [], "not 0 or 1"),
        ("", [], "empty map"),
        ("0 0\n0 0\n", ["--start", "5,0"], "start (5,0) is off"),
        ("0 1\n0 0\n", ["--goal", "0,1"], "goal (0,1) is on an obstacle"),
        ("0 1\n0 0\n", ["--start=-1,0"], "off the"),
        ("0 0\n0 0\n", ["--max-steps", "-1"], "--max-steps"),
        ("0 1\n1 0\n", [], "unreachable"),
        ("0 1\n1 0\n", ["--no-optimum"], "unreachable"),
        ("0 0\n0 0\n", ["--ants", "0"], "--ants must be a positive integer"),
        ("0 0\n0 0\n", ["--iterations", "-3"], "--iterations must be a positive integer"),
        ("0 0\n0 0\n", ["--start", "x"], "ROW,COL"),
        ("0 0\n0 0\n", ["--rho", "2"], "rho"),
        ("0 0\n0 0\n", ["--plot", "a.jpg"], "extension"),
        ("0 0\n0 0\n", ["--plot", "missing/x.png"], "no such directory"),
        ("0 0\n0 0\n", ["--patience", "-1"], "--patience"),
    ],
)
def test_bad_input_one_line_exit_2(capsys, tmp_path, content, args, message):
    m = tmp_path / "map.txt"
    if content is not None:
        m.write_text(content)
    rc, out, err = run(capsys, "plan", str(m), *args)
    assert rc == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], err


def test_no_ant_arrives_is_a_routing_failure(capsys):
    rc, out, err = run(capsys, "plan", "paperlike_30x30", *FAST, "--max-steps", "3")
    assert rc == 1 and "no ant of iaca reached the goal" in err


def test_unreadable_map_file(capsys, tmp_path):
    m = tmp_path / "bin.txt"
    m.write_bytes(b"\xff\xfe\x00")
    rc, _, err = run(capsys, "plan", str(m))
    assert rc == 2 and "cannot read map" in err and len(err.strip().splitlines()) == 1


def test_no_optimum_skips_the_exact_search(capsys):
    rc, out, err = run(capsys, "plan", "g20_classic_weilei001", "--json", "--no-optimum", *FAST)
    data = json.loads(out)
    assert rc == 0 and data["optimum"] is None and data["path"][-1] == [19, 19]
