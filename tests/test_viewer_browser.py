"""The viewer page in a real headless Chromium: open at a cycle, step with the keys, read the
droplets back from the DOM and compare them with the solution file; write a screenshot."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from dmfb.cli import main
from dmfb.io import load_solution, save_problem, save_solution
from dmfb.model import DropletRoute, Net, Problem, Rect, Solution, Subproblem, SubproblemSolution
from dmfb.validate import validate

CHROMIUM = next((p for p in ("/usr/bin/chromium", shutil.which("chromium") or "",
                             shutil.which("chromium-browser") or "") if p and Path(p).exists()),
                None)
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         "--virtual-time-budget=3000"]
SHOTS = os.environ.get("DMFB_SCREENSHOT_DIR")
"""Where the screenshot goes to be looked at (default: the test's temporary folder)."""


def _case() -> tuple[Problem, Solution]:
    """Two subproblems on a 9x7 chip; the routes are legal (the test checks that too)."""
    s1 = Subproblem(1, (Rect(3, 2, 5, 4, "M1"),), (
        Net("a", ((0, 0),), (8, 0)),
        Net("b", ((8, 6),), (6, 6)),
        Net("m", ((0, 3), (2, 6)), (3, 5)),
    ))
    a = [(x, 0) for x in range(9)]
    b = [(8, 6), (8, 6), (8, 6), (7, 6), (6, 6)]
    m1 = [(0, 3), (1, 3), (2, 3), (2, 4), (2, 5), (3, 5)]
    m2 = [(2, 6), (2, 6), (2, 6), (2, 5), (3, 5)]
    sol1 = SubproblemSolution(1, True, [
        DropletRoute("a", (0, 0), (8, 0), a),
        DropletRoute("b", (8, 6), (6, 6), b),
        DropletRoute("m", (0, 3), (3, 5), m1),
        DropletRoute("m", (2, 6), (3, 5), m2),
    ])
    s2 = Subproblem(2, (), (Net("c", ((8, 3),), (0, 3)),))
    sol2 = SubproblemSolution(2, True, [
        DropletRoute("c", (8, 3), (0, 3), [(x, 3) for x in range(8, -1, -1)])])
    return Problem("viewcase", 9, 7, (s1, s2), 30), Solution("viewcase", [sol1, sol2], "hand")


def _chromium(args: list[str], profile: Path) -> subprocess.CompletedProcess:
    cmd = [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=60)


def _droplets(dom: str) -> list[dict]:
    out = []
    for tag in re.findall(r"<circle [^>]*class=\"droplet[^>]*>", dom):
        attrs = dict(re.findall(r'([\w-]+)="([^"]*)"', tag))
        out.append(attrs)
    return out


def _expected(solution: Solution, k: int, t: int) -> list[tuple[str, int, int]]:
    ss = next(s for s in solution.subproblems if s.index == k)
    return sorted((d.net, *d.at(t)) for d in ss.droplets)


def _seen(dom: str) -> list[tuple[str, int, int]]:
    return sorted((d["data-net"], int(d["data-x"]), int(d["data-y"])) for d in _droplets(dom))


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    if CHROMIUM is None:
        pytest.skip("no chromium binary (.ci/run installs the Debian package)")
    d = tmp_path_factory.mktemp("view")
    problem, solution = _case()
    assert validate(problem, solution) == []
    save_problem(problem, d / "p.json")
    save_solution(solution, d / "s.json")
    assert main(["view", str(d / "p.json"), str(d / "s.json"), "-o", str(d / "v.html")]) == 0
    probe = _chromium(["--dump-dom", "about:blank"], d / "profile0")
    if probe.returncode != 0 or "<html" not in probe.stdout:
        pytest.skip(f"chromium cannot run here: {probe.stderr.strip()[-200:]}")
    return d, load_solution(d / "s.json")


@pytest.mark.parametrize("k,t", [(1, 0), (1, 4), (1, 7), (1, 99), (2, 5)])
def test_hash_opens_the_cycle_and_the_dom_holds_the_solution_positions(page, k, t):
    d, solution = page
    out = _chromium(["--dump-dom", f"file://{d / 'v.html'}#sub={k}&t={t}"], d / f"p{k}{t}")
    assert f'data-subproblem="{k}"' in out.stdout
    tmax = max(len(x.route) - 1 for x in solution.subproblems[k - 1].droplets)
    assert f'data-cycle="{min(t, tmax)}"' in out.stdout
    assert _seen(out.stdout) == _expected(solution, k, t)


def test_step_keys_slider_and_zone_toggle_drive_the_page(page):
    d, solution = page
    html = (d / "v.html").read_text()
    # real key events into the page's own handler: 3 x right, 1 x left, z; then the slider
    script = """<script>
    function key(k) { document.dispatchEvent(new KeyboardEvent("keydown", {key: k})); }
    key("ArrowRight"); key("ArrowRight"); key("ArrowRight"); key("ArrowLeft"); key("z");
    var marks = document.createElement("pre"); marks.id = "after-keys";
    marks.textContent = Array.prototype.map.call(document.querySelectorAll("circle.droplet"),
      function (e) { return e.dataset.net + "," + e.dataset.x + "," + e.dataset.y; }).join(";");
    document.body.appendChild(marks);
    var s = document.getElementById("slider"); s.value = 6;
    s.dispatchEvent(new Event("input"));
    document.getElementById("droplet-0").dispatchEvent(new MouseEvent("mouseenter"));
    var hover = document.createElement("pre"); hover.id = "hover";
    hover.textContent = document.getElementById("info").textContent;
    document.body.appendChild(hover);
    key("PageDown");
    var after = document.createElement("pre"); after.id = "after-pagedown";
    after.textContent = document.getElementById("chip").getAttribute("data-subproblem") + " " +
      document.getElementById("chip").getAttribute("data-cycle");
    document.body.appendChild(after);
    key("PageUp");
    </script></body>"""
    (d / "keys.html").write_text(html.replace("</body>", script))
    out = _chromium(["--dump-dom", f"file://{d / 'keys.html'}#sub=1&t=0"], d / "pk")
    marks = re.search(r'<pre id="after-keys">([^<]*)</pre>', out.stdout).group(1)
    after_keys = sorted((n, int(x), int(y)) for n, x, y in
                        (m.split(",") for m in marks.split(";")))
    assert after_keys == _expected(solution, 1, 2)
    assert _seen(out.stdout) == _expected(solution, 1, 6)  # after the slider (and PageUp)
    hover = re.search(r'<pre id="hover">([^<]*)</pre>', out.stdout).group(1)
    d0 = solution.subproblems[0].droplets[0]
    x, y = d0.at(6)
    assert f"net {d0.net}" in hover and f"at ({x},{y}) in cycle 6" in hover
    assert f"arrival cycle {d0.arrival}" in hover
    # PageDown: subproblem 2 (one net, arrival 8), same cycle
    assert re.search(r'<pre id="after-pagedown">2 6</pre>', out.stdout)
    assert re.search(r'<g id="zones-layer"( class="")?>', out.stdout)  # z turned the zones on


def test_screenshot_is_written(page):
    d, _ = page
    folder = Path(SHOTS) if SHOTS else d
    folder.mkdir(parents=True, exist_ok=True)
    shot = folder / "viewer.png"
    out = _chromium(["--window-size=1000,700", f"--screenshot={shot}",
                     f"file://{d / 'v.html'}#sub=1&t=4"], d / "ps")
    assert out.returncode == 0, out.stderr[-300:]
    assert shot.stat().st_size > 5000 and shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
