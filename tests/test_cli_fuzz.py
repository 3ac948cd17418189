"""Fuzzing the command line in-process: random argument lists and corrupted files.

Property: ``dmfb.cli.main`` returns 0, 1, 2 or 130 (never 70, the "internal error" of an
unexpected exception), prints no traceback, and leaves no file behind but the output it was
asked for, when it succeeded. Inputs are small so that each run takes milliseconds (pictures
a little more); the examples are bounded to keep the whole file well under 40 s.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from dmfb.cli import main
from dmfb.io import save_problem, save_solution
from dmfb.model import DropletRoute, Net, Problem, Rect, Solution, Subproblem, SubproblemSolution

ALLOWED = {0, 1, 2, 130}
EXAMPLES = int(os.environ.get("DMFB_FUZZ_EXAMPLES", "120"))
"""Examples per test; raise it for a longer hunt (``DMFB_FUZZ_EXAMPLES=3000 pytest ...``)."""


def _problem() -> Problem:
    s1 = Subproblem(1, (Rect(2, 2, 3, 3, "M1"),),
                    (Net("a", ((0, 0),), (4, 0)), Net("b", ((0, 5),), (4, 5), sink_name="W")))
    s2 = Subproblem(2, (), (Net("c", ((0, 0),), (2, 0)),))
    return Problem("toy", 6, 6, (s1, s2), timing_constraint=20)


def _solution() -> Solution:
    routes = [DropletRoute("a", (0, 0), (4, 0), [(x, 0) for x in range(5)]),
              DropletRoute("b", (0, 5), (4, 5), [(0, 5), *[(x, 5) for x in range(5)]])]
    return Solution("toy", [SubproblemSolution(1, True, routes),
                            SubproblemSolution(2, True, [DropletRoute("c", (0, 0), (2, 0),
                                                                      [(0, 0), (1, 0), (2, 0)])])])


_FIXED = Path(tempfile.mkdtemp(prefix="dmfb-fuzz-"))
PROBLEM = _FIXED / "toy.json"
SUITE = _FIXED / "toy.in"
ASSAY = _FIXED / "toy.assay"
SOLUTION = _FIXED / "sol.json"
save_problem(_problem(), PROBLEM, "json")
save_problem(_problem(), ASSAY, "assay")
save_problem(Problem("toy", 6, 6, (_problem().subproblems[1],), 20), SUITE, "suite")
save_solution(_solution(), SOLUTION)
TEXTS = {p: p.read_text() for p in (PROBLEM, SUITE, ASSAY, SOLUTION)}


def run(argv: list[str]) -> tuple[int, str, str]:
    """``main(argv)`` with stdout and stderr captured; returns (status, stderr, stdout)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, err.getvalue(), out.getvalue()


def check(argv: list[str], workdir: Path, before: set[str]) -> None:
    """The property, for one run whose outputs may only land in ``workdir``."""
    code, err, out = run(argv)
    event(f"{argv[0]} exit {code}")  # --hypothesis-show-statistics: what the runs reached
    assert code in ALLOWED, (argv, code, err)
    assert "Traceback" not in err and "internal error" not in err, (argv, err)
    if code == 2:
        assert err.strip(), (argv, "bad input must be named on stderr")
    if code == 1:
        assert (err + out).strip(), (argv, "a failure must say why")
    left = {p.name for p in workdir.iterdir()} - before
    outputs = {Path(a).name for a in argv if str(workdir) in a}
    allowed = outputs if code == 0 else set()
    assert left <= allowed, (argv, code, left)
    assert not any(n.startswith(".") for n in left), (argv, left)


COMMANDS = {
    "info": ["--json", "--per-subproblem"],
    "validate": ["--json", "-k"],
    "stats": ["--json", "--problem", "--format"],
    "show": ["-k", "--solution", "-o", "--dpi"],
    "animate": ["-k", "-o", "--fps", "--dpi"],
    "export": ["-k", "-o", "--format", "--no-pad"],
}

VALUES = st.sampled_from([
    "1", "2", "0", "-1", "3", "99999999999999999999", "2.5", "nan", "inf", "-inf", "", " ",
    "x", "markdown", "plain", "bio", "1e400", "--", "-", "in-vitro_2", "no-such-bench",
])


def _paths(workdir: Path) -> st.SearchStrategy[str]:
    names = ["o.png", "o.gif", "o.bio", "o.txt", "o.svg", "o", "o.PNG", "sub/o.png", ""]
    return st.one_of(
        st.sampled_from([str(PROBLEM), str(SUITE), str(ASSAY), str(SOLUTION), str(_FIXED),
                         str(workdir), os.devnull, str(_FIXED / "missing.json")]),
        st.sampled_from([str(workdir / n) for n in names]),
    )


@st.composite
def argument_lists(draw, workdir: Path) -> list[str]:
    command = draw(st.sampled_from(sorted(COMMANDS)))
    paths = _paths(workdir)
    argv = [command]
    positional = {"info": 1, "show": 1, "stats": 1, "validate": 2, "animate": 2, "export": 2}
    for _ in range(draw(st.integers(0, positional[command] + 1))):
        argv.append(draw(paths))
    for _ in range(draw(st.integers(0, 4))):
        flag = draw(st.sampled_from(COMMANDS[command] + ["--bogus", "-h"]))
        argv.append(flag)
        if flag in ("-o", "--solution", "--problem"):
            argv.append(draw(paths))
        elif flag not in ("--json", "--per-subproblem", "--no-pad", "-h") and draw(st.booleans()):
            argv.append(draw(VALUES))
    if draw(st.booleans()):
        argv = [argv[0], *draw(st.permutations(argv[1:]))]
    return argv


@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(st.data())
def test_random_argument_lists(data):
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        argv = data.draw(argument_lists(workdir))
        check(argv, workdir, set())


_NUMBER = re.compile(r"-?\d+")
_REPLACEMENTS = ["99999999999999999999999", "-7", "0", "1e400", "NaN", "Infinity", "null",
                 "true", '"x"', "[]", "{}", "2.5", "-99999999999999999999", "1000000"]


@st.composite
def corrupted(draw) -> tuple[str, str]:
    """(which file, its corrupted text): truncated, bit-flipped, or a number replaced."""
    path = draw(st.sampled_from(sorted(TEXTS, key=str)))
    text = TEXTS[path]
    how = draw(st.sampled_from(["truncate", "flip", "number", "number"]))
    if how == "truncate":
        text = text[: draw(st.integers(0, len(text) - 1))]
    elif how == "flip":
        raw = bytearray(text.encode())
        i = draw(st.integers(0, len(raw) - 1))
        raw[i] ^= 1 << draw(st.integers(0, 7))
        text = raw.decode("utf-8", errors="replace") if draw(st.booleans()) else raw.decode(
            "latin-1")
    else:
        spots = list(_NUMBER.finditer(text))
        for _ in range(draw(st.integers(1, 3))):
            m = draw(st.sampled_from(spots))
            text = text[: m.start()] + draw(st.sampled_from(_REPLACEMENTS)) + text[m.end():]
            spots = list(_NUMBER.finditer(text))
            if not spots:
                break
    return str(path), text


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(corrupted(), st.sampled_from(["info", "validate", "stats", "export", "show"]))
def test_corrupted_files(bad, command):
    which, text = bad
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        broken = workdir / Path(which).name
        broken.write_bytes(text.encode("utf-8", errors="surrogateescape"))
        is_solution = which == str(SOLUTION)
        prob, sol = (str(PROBLEM), str(broken)) if is_solution else (str(broken), str(SOLUTION))
        argv = {
            "info": ["info", prob],
            "validate": ["validate", prob, sol],
            "stats": ["stats", sol, "--problem", prob],
            "export": ["export", prob, sol, "-k", "1", "-o", str(workdir / "o.bio")],
            "show": ["show", prob, "-k", "1", "--solution", sol, "-o", str(workdir / "o.png"),
                     "--dpi", "20"],
        }[command]
        check(argv, workdir, {broken.name})


MAP = _FIXED / "map.txt"
MAP.write_text("0 0 0 0\n0 1 1 0\n0 0 0 0\n")
ROUTE_PARAMS = st.sampled_from([
    "ants=2", "ants=-5", "ants=2.5", "improve=maybe", "improve=false", "seed=3",
    "time_limit=1", "nonsense=1", "iterations=0", "iterations=2", "=", "x", "ants=nan",
])
ROUTE_VALUES = {
    "--router": st.sampled_from(["iaca", "astar", "cpsat", "foo", ""]),
    "-k": st.sampled_from(["1", "2", "0", "-3", "x"]),
    "--seed": st.sampled_from(["0", "7", "-1", "x", "99999999999999999999"]),
    "--time-limit": st.sampled_from(["2", "0", "-1", "nan", "inf", "1e400", "x"]),
    "-p": ROUTE_PARAMS,
}
PLAN_VALUES = {
    "--ants": st.sampled_from(["2", "0", "-1", "x"]),
    "--iterations": st.sampled_from(["2", "0", "-5", "2.5"]),
    "--seed": st.sampled_from(["0", "-1", "x"]),
    "--start": st.sampled_from(["0,0", "1,1", "9,9", "x", "-1,0"]),
    # not "0,0" (the default start): start == goal is a known bug of the planner, replayed by
    # benchmarks/bad_inputs.py until it is fixed
    "--goal": st.sampled_from(["2,3", "1,2", "1,0", "5,5"]),
    "--algorithm": st.sampled_from(["iaca", "as", "acs", "astar", "exact", "all", "foo"]),
}


@st.composite
def route_or_plan(draw, workdir: Path) -> list[str]:
    if draw(st.booleans()):
        argv = ["route", draw(st.sampled_from([str(SUITE), str(PROBLEM), str(SOLUTION)]))]
        values, flags = ROUTE_VALUES, ["--json", "--no-improve", "-o"]
        outputs = ["s.json", "s.txt", "sub/s.json", ""]
    else:
        argv = ["plan", draw(st.sampled_from([str(MAP), str(SUITE), "no-such-map"]))]
        values, flags = PLAN_VALUES, ["--json", "--path", "--plot"]
        outputs = ["m.png", "m.txt", "sub/m.png"]
        argv += ["--ants", "2", "--iterations", "2"]  # keep each run short
    for _ in range(draw(st.integers(0, 4))):
        flag = draw(st.sampled_from(sorted(values) + flags))
        argv.append(flag)
        if flag in values:
            argv.append(draw(values[flag]))
        elif flag in ("-o", "--plot"):
            argv.append(str(workdir / draw(st.sampled_from(outputs))))
    return argv


@settings(max_examples=max(EXAMPLES // 3, 10), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_route_and_plan_argument_lists(data):
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        check(data.draw(route_or_plan(workdir)), workdir, set())


def test_the_fixture_files_are_good():
    """The uncorrupted files pass, so the fuzz tests do exercise the success paths too."""
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        for argv in (["info", str(PROBLEM)], ["info", str(SUITE)], ["info", str(ASSAY)],
                     ["validate", str(PROBLEM), str(SOLUTION)],
                     ["export", str(PROBLEM), str(SOLUTION), "-k", "2",
                      "-o", str(workdir / "o.bio")]):
            assert run(argv)[0] == 0, argv
        assert {p.name for p in workdir.iterdir()} == {"o.bio"}
