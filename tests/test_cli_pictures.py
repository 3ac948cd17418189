"""``dmfb show`` and ``dmfb animate`` write images; bad requests exit 2 and write nothing."""

from __future__ import annotations

from PIL import Image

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
        (Net("a", ((0, 0),), (4, 0)), Net("b", ((0, 5),), (4, 5), sink_name="W")),
    )
    s2 = Subproblem(2, (), (Net("c", ((0, 0),), (2, 0)),))
    return Problem("toy", 6, 6, (s1, s2), timing_constraint=20)


def good():
    routes = [
        DropletRoute("a", (0, 0), (4, 0), [(x, 0) for x in range(5)]),
        DropletRoute("b", (0, 5), (4, 5), [(0, 5), (0, 5), *[(x, 5) for x in range(1, 5)]]),
    ]
    return Solution("toy", [SubproblemSolution(1, True, routes)])


def test_show_and_animate(tmp_path, capsys):
    p, s = tmp_path / "toy.json", tmp_path / "sol.json"
    save_problem(problem(), p, "json")
    save_solution(good(), s)
    bare, routed, gif = tmp_path / "bare.png", tmp_path / "routed.png", tmp_path / "a.gif"
    assert main(["show", str(p), "-o", str(bare), "--dpi", "60"]) == 0
    assert main(["show", str(p), "-k", "1", "--solution", str(s), "-o", str(routed)]) == 0
    assert (
        main(["animate", str(p), str(s), "--subproblem", "1", "-o", str(gif), "--dpi", "40"]) == 0
    )
    assert "wrote" in capsys.readouterr().out
    for f in (bare, routed):
        with Image.open(f) as im:
            assert im.format == "PNG" and f.stat().st_size > 5000
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.n_frames >= 5


def test_bad_picture_requests(tmp_path, capsys):
    p, s = tmp_path / "toy.json", tmp_path / "sol.json"
    save_problem(problem(), p, "json")
    save_solution(good(), s)
    assert main(["show", str(p), "-o", str(tmp_path / "x.txt")]) == 2
    assert main(["show", str(p), "-k", "7", "-o", str(tmp_path / "x.png")]) == 2
    assert main(["animate", str(p), str(s), "-o", str(tmp_path / "x.gif")]) == 2  # which one?
    assert main(["animate", str(p), str(s), "-k", "1", "-o", str(tmp_path / "x.mp4")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(line.startswith("dmfb ") for line in err)
    assert sorted(f.name for f in tmp_path.iterdir()) == ["sol.json", "toy.json"]


def test_pictures_cross_check_the_solution(tmp_path, capsys):
    p, s = tmp_path / "toy.json", tmp_path / "sol.json"
    save_problem(problem(), p, "json")
    other = good()
    other.problem = "protein_1"
    save_solution(other, s)
    out = tmp_path / "x.png"
    assert main(["show", str(p), "-s", str(s), "-o", str(out)]) == 2
    assert capsys.readouterr().err == (f"dmfb show: error: {s}: the solution is for problem "
                                       "'protein_1', not 'toy'\n")
    wide = good()  # same name, but a route runs off the 6x6 array: another chip
    wide.subproblems[0].droplets[0].route += [(6, 0), (7, 0)]
    wide.subproblems[0].droplets[0].sink = (7, 0)
    save_solution(wide, s)
    for argv in (["show", str(p), "-s", str(s), "-o", str(out)],
                 ["animate", str(p), str(s), "-k", "1", "-o", str(tmp_path / "x.gif")]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "does not fit toy (6x6" in err
    jump = good()  # a route that teleports: drawn, with one warning
    jump.subproblems[0].droplets[0].route = [(0, 0), (4, 0)]
    save_solution(jump, s)
    assert main(["show", str(p), "-s", str(s), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.startswith("dmfb show: warning: subproblem 1: the routes break 1 rule(s), first "
                          "move at cycle 1") and err.count("\n") == 1
    assert sorted(f.name for f in tmp_path.iterdir()) == ["sol.json", "toy.json", "x.png"]


def test_picture_options_are_bounded(tmp_path, capsys):
    p, s = tmp_path / "toy.json", tmp_path / "sol.json"
    save_problem(problem(), p, "json")
    save_solution(good(), s)
    gif = str(tmp_path / "a.gif")
    for argv in (["show", str(p), "--dpi", "0", "-o", str(tmp_path / "x.png")],
                 ["show", str(p), "--dpi", "5000", "-o", str(tmp_path / "x.png")],
                 ["show", str(p), "-o", str(tmp_path)],
                 ["show", str(p), "-o", str(tmp_path / "no" / "x.png")],
                 ["animate", str(p), str(s), "-k", "1", "--fps", "nan", "-o", gif],
                 ["animate", str(p), str(s), "-k", "1", "--fps", "0", "-o", gif],
                 ["animate", str(p), str(s), "-k", "1", "--dpi", "601", "-o", gif]):
        assert main(argv) == 2, argv
    err = capsys.readouterr().err
    assert "--dpi: must be between 10 and 600, got 5000" in err
    assert "--fps: must be between 0.1 and 50, got nan" in err
    assert "is a directory" in err and "no such directory" in err
    assert "Traceback" not in err
    assert sorted(f.name for f in tmp_path.iterdir()) == ["sol.json", "toy.json"]


def test_animation_length_is_bounded(tmp_path, capsys, monkeypatch):
    import dmfb.commands.animate as animate

    monkeypatch.setattr(animate, "MAX_FRAMES", 5)
    p, s = tmp_path / "toy.json", tmp_path / "sol.json"
    save_problem(problem(), p, "json")
    save_solution(good(), s)
    assert main(["animate", str(p), str(s), "-k", "1", "-o", str(tmp_path / "a.gif")]) == 2
    assert capsys.readouterr().err.endswith(
        "subproblem 1 lasts 5 cycles: an animation of one frame per cycle is limited to 5 "
        "frames\n")
    assert sorted(f.name for f in tmp_path.iterdir()) == ["sol.json", "toy.json"]
