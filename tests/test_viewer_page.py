"""The viewer page without a browser: its data against the solution, no network, bad input."""

from __future__ import annotations

import re

from dmfb.cli import main
from dmfb.io import save_solution
from dmfb.model import DropletRoute, Net, Problem, Solution, Subproblem, SubproblemSolution
from dmfb.viewer import render_html, viewer_data


def _case():
    sub = Subproblem(1, (), (Net("a", ((0, 0),), (3, 0)), Net("b", ((0, 3),), (3, 3))))
    sol = Solution("t", [SubproblemSolution(1, True, [
        DropletRoute("a", (0, 0), (3, 0), [(0, 0), (1, 0), (2, 0), (3, 0)]),
        DropletRoute("b", (0, 3), (3, 3), [(0, 3), (1, 2), (2, 3), (3, 3)])])])  # a diagonal
    return Problem("t", 4, 4, (sub, Subproblem(2, (), ())), 10), sol


def test_data_holds_every_route_and_the_validators_verdict():
    problem, sol = _case()
    data = viewer_data(problem, sol)
    s1, s2 = data["subproblems"]
    assert [d["route"] for d in s1["droplets"]] == [
        [list(c) for c in d.route] for d in sol.subproblems[0].droplets]
    assert [d["arrival"] for d in s1["droplets"]] == [3, 3] and s1["tmax"] == 3
    assert {v["rule"] for v in s1["violations"]} == {"move"}
    assert s2["missing"] and s2["droplets"] == []


def test_page_is_self_contained():
    problem, sol = _case()
    page = render_html(problem, sol)
    assert not re.search(r"""(src|href)\s*=\s*["'](https?:|//)""", page)
    assert "@import" not in page and "url(" not in page
    assert "</script>" not in page.split('id="dmfb-data"')[1].split("</script>")[0][:-1]


def test_cli_writes_the_page_and_rejects_bad_input(tmp_path, capsys):
    problem, sol = _case()
    save_solution(sol, tmp_path / "s.json")
    from dmfb.io import save_problem

    save_problem(problem, tmp_path / "p.json")
    out = tmp_path / "v.html"
    assert main(["view", str(tmp_path / "p.json"), str(tmp_path / "s.json"), "-o", str(out),
                 "-k", "1", "-t", "2"]) == 0
    assert "#sub=1&t=2" in out.read_text()
    capsys.readouterr()
    assert main(["view", str(tmp_path / "p.json"), str(tmp_path / "s.json"), "-o",
                 str(tmp_path / "v.png")]) == 2
    assert main(["view", str(tmp_path / "p.json"), str(tmp_path / "s.json"), "-o",
                 str(tmp_path / "w.html"), "-k", "9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and not (tmp_path / "w.html").exists()
