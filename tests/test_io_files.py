"""load_problem/load_solution on files, bad inputs, and atomic saves."""

from __future__ import annotations

import os
import warnings

import pytest

from dmfb.errors import InputError
from dmfb.formats import FormatWarning
from dmfb.io import (
    atomic_write_text,
    load_problem,
    load_solution,
    save_problem,
    save_solution,
)
from dmfb.model import DropletRoute, Solution, SubproblemSolution

pytestmark = pytest.mark.filterwarnings("ignore::dmfb.formats.FormatWarning")


def test_missing_file_and_unknown_name(tmp_path):
    missing = tmp_path / "nope.in"
    with pytest.raises(InputError, match="no such file") as err:
        load_problem(missing)
    assert err.value.file == str(missing)
    with pytest.raises(InputError, match="no such file or bundled problem") as err:
        load_problem("suite1/test_99_99_1")
    assert err.value.file == "suite1/test_99_99_1"
    with pytest.raises(InputError, match="no such file"):
        load_solution(tmp_path / "none.json")
    with pytest.raises(InputError, match="is a directory"):
        load_problem(tmp_path)


def test_empty_and_unknown_files(tmp_path):
    empty = tmp_path / "empty.txt"
    empty.write_text("")
    with pytest.raises(InputError, match="empty file") as err:
        load_problem(empty)
    assert (err.value.file, err.value.line) == (str(empty), 1)
    odd = tmp_path / "odd.txt"
    odd.write_text("\n\nhello world\n")
    with pytest.raises(InputError, match="unknown format") as err:
        load_problem(odd)
    assert (err.value.file, err.value.line) == (str(odd), 3)
    binary = tmp_path / "bin.dat"
    binary.write_bytes(b"\xff\xfe\x00grid")
    with pytest.raises(InputError, match="UTF-8"):
        load_problem(binary)


@pytest.mark.parametrize("fmt", ["json", "assay", "suite"])
def test_save_then_load_detects_format(tmp_path, fmt):
    p = load_problem("suite2/benchmark_3_minsik" if fmt == "suite" else "in-vitro_2")
    path = tmp_path / f"p.{fmt}"
    save_problem(p, path, format=fmt)
    q = load_problem(path)
    # JSON keeps the problem's own name; the benchmark formats have none, so the file's
    assert q.source == str(path) and q.name == (p.name if fmt == "json" else f"p.{fmt}")
    assert q.subproblems == p.subproblems and q.width == p.width
    assert q.timing_constraint == p.timing_constraint
    assert sorted(os.listdir(tmp_path)) == [f"p.{fmt}"]


def test_save_problem_bad_format(tmp_path):
    with pytest.raises(InputError, match="unknown problem format"):
        save_problem(load_problem("in-vitro_1"), tmp_path / "x", format="xml")
    assert os.listdir(tmp_path) == []


def test_solution_file_round_trip(tmp_path):
    sol = Solution("in-vitro_1", [SubproblemSolution(1, True, [
        DropletRoute("a", (0, 0), (0, 2), [(0, 0), (0, 1), (0, 2)])], cpu_time=0.25)],
        router="x", seed=3)
    path = tmp_path / "s.json"
    save_solution(sol, path)
    assert load_solution(path) == sol
    assert load_problem("in-vitro_1").name == sol.problem


def test_atomic_write_keeps_old_file_on_failure(tmp_path, monkeypatch):
    path = tmp_path / "out.txt"
    atomic_write_text(path, "old\n")

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(InputError, match="cannot write: disk full"):
        atomic_write_text(path, "new\n")
    monkeypatch.undo()
    assert path.read_text() == "old\n" and os.listdir(tmp_path) == ["out.txt"]
    atomic_write_text(path, "new\n")
    assert path.read_text() == "new\n"
    with pytest.raises(InputError, match="no such directory"):
        atomic_write_text(tmp_path / "sub" / "x.txt", "x")


def test_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "b.in"
    bad.write_text("grid 5 5 9\nnets 1\nnet 0 0 0 0 9 9 1\n")
    with pytest.raises(InputError) as err:
        load_problem(bad)
    assert str(err.value).startswith(f"{bad}:3: net 0: sink (9, 9) is off the 5x5 array")


def test_warning_names_file_and_line(tmp_path):
    f = tmp_path / "w.in"
    f.write_text("grid 5 5 9\nblock 0 0 1 1\nnets 1\nnet 0 0 0 0 4 4 8\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_problem(f)
    assert [str(w.message) for w in caught if w.category is FormatWarning] == [
        f"{f}:4: net 0: source (0, 0) lies inside block 0; the droplet must leave it"]


def test_input_size_is_bounded_and_bom_crlf_accepted(tmp_path, monkeypatch):
    import dmfb.io

    monkeypatch.setattr(dmfb.io, "MAX_INPUT_BYTES", 1000)
    with pytest.raises(InputError, match="/dev/zero: file too large: more than 1,000 bytes"):
        load_problem("/dev/zero")
    crlf = tmp_path / "w.in"
    crlf.write_bytes(b"\xef\xbb\xbfgrid 6 5 50\r\nnets 1\r\nnet 0 0 0 0 5 4 9\r\n")
    p = load_problem(crlf)
    assert (p.width, p.height, p.subproblems[0].nets[0].sink) == (6, 5, (5, 4))
