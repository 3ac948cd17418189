"""Replay the bad-input list of issue 11 against the real ``dmfb`` command line.

Each case runs ``python -m dmfb ...`` in a fresh temporary folder (signals are sent where a
case says so) and the script prints, per case: the exit status and the one expected, whether
a traceback was printed, the files left behind (temp files included), whether anything was
destroyed (``/dev/null`` still a device, a symlink still a link), and the first line of
stderr. A case is ``clean`` when all of these hold. The last line counts the clean cases;
the exit status is 0 only if every case is clean.

Run: ``.venv/bin/python benchmarks/bad_inputs.py [--only SUBSTRING] [--skip-slow]``
(about a minute; the signal cases wait a few seconds each). Nothing random is involved;
the routers run with their default seed 0.

>>> [c.name for c in cases(Path("."))][:2]
['route -p seed=3', 'route -p time_limit=1']
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass
class Case:
    """One command line, what it must end with, and extra checks of its outcome."""

    name: str
    argv: list[str]
    expect: tuple[int, ...] = (2,)
    owner: str = "cli"
    signal_after: tuple[int, float] | None = None
    """(signal, seconds after start) to send, e.g. Ctrl-C during a long run."""
    must_say: str = ""
    """A substring the stderr (or, for exit 0, stdout+stderr) must contain."""
    check: Callable[[Path, subprocess.CompletedProcess], str] | None = None
    """Returns '' if fine, else what went wrong (e.g. '/dev/null replaced')."""
    keep: tuple[str, ...] = ()
    """Files the case may leave (its requested output, on success)."""
    as_nobody: bool = False
    slow: bool = False
    timeout: float = 180.0
    fixtures: set[str] = field(default_factory=set)


def _fixtures(folder: Path) -> None:
    """The input files the cases need, written into ``folder``."""
    from dmfb.io import load_problem, save_problem, save_solution
    from dmfb.model import DropletRoute, Net, Problem, Solution, Subproblem, SubproblemSolution

    (folder / "huge.in").write_text("grid 10000 10000 50\nnets 1\nnet 0 0 0 0 7 7 1\n")
    (folder / "t0.in").write_text("grid 8 8 0\nnets 1\nnet 0 0 0 0 7 7 1\n")
    (folder / "same_sink.in").write_text(
        "grid 8 8 50\nnets 2\nnet 0 0 0 0 5 5 1\nnet 1 7 0 0 5 5 1\n")
    (folder / "start_blocked.txt").write_text("1 0 0\n0 0 0\n0 0 0\n")
    (folder / "goal_walled.txt").write_text("0 1 0\n1 1 0\n0 0 0\n")
    (folder / "overlap.in").write_text(
        "grid 8 8 50\nnets 2\nnet 0 0 0 0 5 5 1\nnet 1 1 1 0 7 7 1\n")
    (folder / "tight.in").write_text("grid 8 8 3\nnets 1\nnet 0 0 0 0 5 5 10\n")
    (folder / "malformed.in").write_text("grid 8 8 50\nnets 1\nnet 0 0 0 0 5\n")
    (folder / "walled.in").write_text("grid 8 8 50\nblock 4 0 4 7\nnets 1\nnet 0 0 0 0 7 7 1\n")
    save_solution(Solution("protein_1", [SubproblemSolution(1, True, [])]),
                  folder / "protein_1_sol.json")
    p = load_problem("in-vitro_2")
    jump = [DropletRoute(d.net.name, d.source, d.sink, [d.source, d.sink])
            for d in p.subproblems[0].droplets()]
    save_solution(Solution(p.name, [SubproblemSolution(1, True, jump)]), folder / "jump.json")
    long = Problem("long", 40, 40, (Subproblem(1, (), (Net("a", ((0, 0),), (39, 0)),)),),
                   timing_constraint=400)
    save_problem(long, folder / "long.json")
    route = [(0, 0)] * 300 + [(x, 0) for x in range(1, 40)]
    save_solution(Solution("long", [SubproblemSolution(1, True, [
        DropletRoute("a", (0, 0), (39, 0), route)])]), folder / "long_sol.json")
    (folder / "adir").mkdir()
    (folder / "locked").mkdir(mode=0o555)
    (folder / "real.json").write_text("keep\n")
    (folder / "link.json").symlink_to(folder / "real.json")


def _still_devnull(_folder: Path, _proc) -> str:
    return "" if stat.S_ISCHR(os.stat(os.devnull).st_mode) else "/dev/null was replaced"


def _link_kept(folder: Path, proc) -> str:
    link = folder / "link.json"
    if not link.is_symlink():
        return "the symlink was replaced by a file"
    if proc.returncode == 0 and (folder / "real.json").read_text() == "keep\n":
        return "the symlink's target was not written"
    return ""


def _strict_json(_folder: Path, proc) -> str:
    if proc.returncode != 0:
        return ""
    try:
        json.loads(proc.stdout, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
    except ValueError as exc:
        return f"--json output is not strict JSON ({exc})"
    return ""


def _no_warning(_folder: Path, proc) -> str:
    return f"stderr not empty: {proc.stderr.strip()[:60]}" if proc.stderr.strip() else ""


def cases(folder: Path) -> list[Case]:
    """The issue's bad-input list (and the newcomer's first impressions), as cases."""
    r = ["route", "in-vitro_2", "-k", "1"]
    o = str(folder / "x.json")
    cases = [
        Case("route -p seed=3", [*r, "-p", "seed=3"], owner="lead", must_say="seed"),
        Case("route -p time_limit=1", [*r, "-p", "time_limit=1"], owner="lead",
             must_say="time_limit"),
        Case("route -p nonsense=1", [*r, "-p", "nonsense=1"], owner="lead", must_say="nonsense"),
        Case("route -p ants=-5", [*r, "-p", "ants=-5"], owner="lead", must_say="ants"),
        Case("route -p ants=2.5", [*r, "-p", "ants=2.5"], owner="lead", must_say="ants"),
        Case("route -p iterations=0", [*r, "-p", "iterations=0"], owner="lead",
             must_say="iterations"),
        Case("route -p improve=maybe", [*r, "-p", "improve=maybe"], owner="lead",
             must_say="improve"),
        Case("route --time-limit nan", [*r, "--time-limit", "nan", "--json"], owner="lead",
             must_say="time limit", check=_strict_json),
        Case("route --time-limit inf", [*r, "--time-limit", "inf", "--json"], owner="lead",
             must_say="time limit", check=_strict_json),
        Case("route --router foo", [*r, "--router", "foo"], owner="lead", must_say="foo"),
        Case("route -o an existing directory", [*r, "-o", str(folder / "adir")],
             owner="lead", must_say="directory"),
        Case("route -o into an unwritable directory", [*r, "-o", str(folder / "locked/x.json")],
             owner="lead", must_say="locked", as_nobody=True),
        Case("route -o into a missing directory", [*r, "-o", str(folder / "missing/x.json")],
             owner="lead", must_say="missing"),
        Case("route -o /dev/null", [*r, "-r", "astar", "-o", os.devnull], expect=(0,),
             owner="lead", check=_still_devnull),
        Case("route -o a symlink", [*r, "-r", "astar", "-o", str(folder / "link.json")],
             expect=(0,), owner="lead", check=_link_kept),
        Case("route an unreachable sink", ["route", str(folder / "walled.in")],
             must_say="net 0"),
        Case("route two nets with the same sink", ["route", str(folder / "same_sink.in")],
             must_say="same cell"),
        Case("route a timing constraint of 0", ["route", str(folder / "t0.in")],
             must_say="timing constraint 0"),
        Case("route a 10000 x 10000 grid", ["route", str(folder / "huge.in")],
             must_say="10000x10000", timeout=60),
        Case("info a 10000 x 10000 grid", ["info", str(folder / "huge.in")],
             must_say="100,000,000 cells", timeout=60),
        Case("plan --plot missing/x.png", ["plan", "rps_test1_20x20",
                                           "--plot", str(folder / "missing/x.png")],
             owner="plan", must_say="missing"),
        Case("README: a malformed file", ["info", str(folder / "malformed.in")],
             must_say="malformed.in:3"),
        Case("README: overlapping droplets", ["route", str(folder / "overlap.in")],
             must_say="static fluidic constraint"),
        Case("README: a start on an obstacle", ["plan", str(folder / "start_blocked.txt")],
             owner="plan", must_say="start"),
        Case("README: an unreachable goal", ["plan", str(folder / "goal_walled.txt")],
             owner="plan", must_say="goal"),
        Case("README: a subproblem that cannot be routed (exit 1, the reason)",
             ["route", str(folder / "tight.in"), "-o", str(folder / "t.json")], expect=(1,),
             owner="lead", must_say="timing constraint"),
        Case("plan with start == goal", ["plan", "rps_test1_20x20", "--goal", "0,0"],
             expect=(0, 2), owner="plan"),
        Case("info /dev/zero (an endless input)", ["info", "/dev/zero"], must_say="too large"),
        Case("export -o an existing directory", ["export", "in-vitro_2",
                                                 str(folder / "jump.json"), "-k", "1",
                                                 "-o", str(folder / "adir")],
             must_say="directory"),
        Case("show --dpi 0", ["show", "in-vitro_2", "--dpi", "0", "-o", str(folder / "a.png")],
             must_say="--dpi"),
        Case("show --dpi 5000", ["show", "in-vitro_2", "--dpi", "5000",
                                 "-o", str(folder / "a.png")], must_say="--dpi"),
        Case("show another problem's solution", ["show", "in-vitro_1", "-s",
                                                 str(folder / "protein_1_sol.json"),
                                                 "-o", str(folder / "a.png")],
             must_say="protein_1"),
        Case("show a teleporting route (warns)", ["show", "in-vitro_2", "-s",
                                                  str(folder / "jump.json"),
                                                  "-o", str(folder / "a.png")],
             expect=(0,), must_say="warning: subproblem 1", keep=("a.png",)),
        Case("export a teleporting route (warns, says what it wrote)",
             ["export", "in-vitro_2", str(folder / "jump.json"), "-k", "1",
              "-o", str(folder / "a.bio")], expect=(0,), must_say="wrote", keep=("a.bio",)),
        Case("export another problem's solution", ["export", "in-vitro_1",
                                                   str(folder / "protein_1_sol.json"), "-k", "1",
                                                   "-o", str(folder / "a.bio")],
             must_say="protein_1"),
        Case("stats -o-less, another problem", ["stats", str(folder / "protein_1_sol.json"),
                                                "--problem", "in-vitro_1"],
             must_say="protein_1"),
        Case("info in-vitro_1 (bundled file, no typo warning)", ["info", "in-vitro_1"],
             expect=(0,), check=_no_warning),
        Case("info protein_1 (bundled file, no typo warning)", ["info", "protein_1"],
             expect=(0,), check=_no_warning),
        Case("dmfb --version", ["--version"], expect=(0,), must_say="dmfb "),
        Case("SIGTERM during animate", ["animate", str(folder / "long.json"),
                                        str(folder / "long_sol.json"), "--dpi", "100",
                                        "-o", str(folder / "b.gif")],
             expect=(143,), signal_after=(signal.SIGTERM, 4.0), must_say="interrupted",
             slow=True),
        Case("Ctrl-C during animate", ["animate", str(folder / "long.json"),
                                       str(folder / "long_sol.json"), "--dpi", "100",
                                       "-o", str(folder / "b.gif")],
             expect=(130,), signal_after=(signal.SIGINT, 4.0), must_say="interrupted",
             slow=True),
        Case("Ctrl-C during route protein_1 --router cpsat -o", [
            "route", "protein_1", "--router", "cpsat", "-o", o], expect=(130,), owner="lead",
            signal_after=(signal.SIGINT, 2.5), must_say="interrupted", slow=True),
        Case("SIGTERM during route protein_1 --router cpsat -o", [
            "route", "protein_1", "--router", "cpsat", "-o", o], expect=(143,), owner="lead",
            signal_after=(signal.SIGTERM, 2.5), must_say="interrupted", slow=True),
        # A run that lasts well past the signal: protein_1 now routes in about a second.
        Case("Ctrl-C during route suite1/test_48_48_7 (iaca) -o", [
            "route", "suite1/test_48_48_7", "-o", o], expect=(130,), owner="lead",
            signal_after=(signal.SIGINT, 2.5), must_say="interrupted", slow=True),
    ]
    return cases


def _nobody() -> list[str]:
    """A prefix that runs a command as an unprivileged user (root ignores permissions)."""
    if os.geteuid() != 0 or not shutil.which("setpriv"):
        return []
    return ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]


def run_case(case: Case, folder: Path) -> dict:
    """Run one case; returns what was observed."""
    before = {p.name for p in folder.iterdir()}
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLCONFIGDIR=str(folder / ".mpl"),
               DMFB_PROGRESS="0")
    prefix = _nobody() if case.as_nobody else []
    cmd = [*prefix, sys.executable, "-m", "dmfb", *case.argv]
    start = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=folder, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    sent_at = None
    try:
        if case.signal_after is not None:
            sig, after = case.signal_after
            try:
                proc.wait(timeout=after)
            except subprocess.TimeoutExpired:
                proc.send_signal(sig)
                sent_at = time.monotonic()
        out, err = proc.communicate(timeout=case.timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        err += "\n(killed: timeout)"
    wall = time.monotonic() - start
    done = subprocess.CompletedProcess(cmd, proc.returncode, out, err)
    shutil.rmtree(folder / ".mpl", ignore_errors=True)
    after = {p.name for p in folder.iterdir()}
    left = sorted(after - before - set(case.keep))
    problems = []
    if case.signal_after is not None and sent_at is None:
        problems.append("ended before the signal was sent: inconclusive")
    if proc.returncode not in case.expect:
        problems.append(f"exit {proc.returncode}, expected {'/'.join(map(str, case.expect))}")
    traceback = "Traceback" in err
    if traceback:
        problems.append("traceback")
    if "internal error" in err:
        problems.append("internal error (a bug)")
    if left:
        problems.append(f"left {', '.join(left)}")
    said = err if proc.returncode == 2 else out + err  # exit 1 gives its reason on stdout
    if case.must_say and case.must_say not in said:
        problems.append(f"does not say {case.must_say!r}")
    if proc.returncode == 2 and err.strip().count("\n") > 0 and "warning" not in err:
        problems.append("more than one line")
    if case.check is not None:
        extra = case.check(folder, done)
        if extra:
            problems.append(extra)
    for name in case.keep:
        (folder / name).unlink(missing_ok=True)
    for name in left:
        target = folder / name
        shutil.rmtree(target) if target.is_dir() else target.unlink(missing_ok=True)
    if (folder / "real.json").read_text() != "keep\n":
        (folder / "real.json").write_text("keep\n")
    first = next((ln for ln in err.splitlines() if ln.strip()), "")
    return {
        "case": case.name,
        "owner": case.owner,
        "exit": proc.returncode,
        "expected": "/".join(map(str, case.expect)),
        "traceback": traceback,
        "left": left,
        "wall_s": round(wall, 2),
        "after_signal_s": None if sent_at is None else round(time.monotonic() - sent_at, 2),
        "clean": not problems,
        "problems": problems,
        "stderr": first[:110],
    }


def main(argv: list[str] | None = None) -> int:
    """Run every case and print the table; exit 0 only if all are clean."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", default="", help="run only cases whose name contains this")
    parser.add_argument("--skip-slow", action="store_true", help="skip the signal cases")
    parser.add_argument("--json", action="store_true", help="print JSON lines, not a table")
    parser.add_argument("--markdown", action="store_true", help="print a markdown table")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    print(f"# bad_inputs: {platform.node()} {platform.platform()}, Python "
          f"{platform.python_version()}, {os.cpu_count()} CPUs, load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}, "
          f"{time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}, euid {os.geteuid()}"
          + (" (the unwritable-folder case runs as nobody)" if _nobody() else ""))
    with tempfile.TemporaryDirectory(prefix="dmfb-bad-") as tmp:
        folder = Path(tmp)
        os.chmod(folder, 0o777)  # nobody (the unwritable-folder case) must reach it
        _fixtures(folder)
        results = []
        if args.markdown:
            print("\n| case | owner | exit (wanted) | traceback | leftovers | verdict |")
            print("|---|---|---|---|---|---|")
        for case in cases(folder):
            if args.only not in case.name or (args.skip_slow and case.slow):
                continue
            res = run_case(case, folder)
            results.append(res)
            if args.json:
                print(json.dumps(res))
            elif args.markdown:
                verdict = "clean" if res["clean"] else "**not clean**: " + "; ".join(
                    res["problems"])
                print(f"| {res['case']} | {res['owner']} | {res['exit']} ({res['expected']}) | "
                      f"{'yes' if res['traceback'] else 'no'} | {len(res['left'])} | {verdict} |")
            else:
                mark = "clean" if res["clean"] else "NOT CLEAN: " + "; ".join(res["problems"])
                sig = "" if res["after_signal_s"] is None else \
                    f", ended {res['after_signal_s']:.1f} s after the signal"
                print(f"{res['case']:<52} exit {res['exit']:>3} (want {res['expected']}) "
                      f"traceback {'yes' if res['traceback'] else 'no '} leftovers "
                      f"{len(res['left'])}  {res['wall_s']:.1f} s{sig}  [{res['owner']}] {mark}")
                if res["stderr"]:
                    print(f"    stderr: {res['stderr']}")
        (folder / "locked").chmod(0o755)
    clean = sum(r["clean"] for r in results)
    print(f"# {clean} of {len(results)} cases clean")
    return 0 if clean == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
