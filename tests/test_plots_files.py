"""Pictures: PNGs and GIFs are written (atomically, non-empty) for problems and solutions."""

from __future__ import annotations

import os

import pytest
from PIL import Image

from dmfb.errors import InputError
from dmfb.model import (
    DropletRoute,
    Net,
    Problem,
    Rect,
    Solution,
    Subproblem,
    SubproblemSolution,
)

plots = pytest.importorskip("dmfb.plots")


def small():
    sub = Subproblem(
        1,
        (Rect(2, 2, 3, 3, "M1"),),
        (
            Net("a", ((0, 0),), (5, 0)),
            Net("m", ((0, 5), (5, 5)), (2, 5)),
            Net("w", ((5, 2),), (5, 3), sink_name="W"),
        ),
    )
    p = Problem("small", 6, 6, (sub,), timing_constraint=20)
    routes = [
        DropletRoute("a", (0, 0), (5, 0), [(0, 0), (1, 0), (1, 0), (2, 0), (3, 0), (4, 0), (5, 0)]),
        DropletRoute("m", (0, 5), (2, 5), [(0, 5), (1, 5), (2, 5)]),
        DropletRoute("m", (5, 5), (2, 5), [(5, 5), (4, 5), (3, 5), (2, 5)]),
        DropletRoute("w", (5, 2), (5, 3), [(5, 2), (5, 3)]),
    ]
    return p, Solution("small", [SubproblemSolution(1, True, routes)])


def test_png_of_problem_and_of_solution(tmp_path):
    p, s = small()
    bare, routed = tmp_path / "bare.png", tmp_path / "routed.png"
    plots.save_show(p, 1, bare)
    plots.save_show(p, 1, routed, s)
    for f in (bare, routed):
        assert f.stat().st_size > 5000
        with Image.open(f) as im:
            assert im.format == "PNG" and im.size[0] > 300
    assert sorted(os.listdir(tmp_path)) == ["bare.png", "routed.png"]  # no temp files left


def test_route_picture_has_one_line_per_droplet_and_cycle_marks():
    p, s = small()
    ax = plots.draw_problem(p, 1, s)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["a: 6", "m from (0,5): 2", "m from (5,5): 3", "w: 1"]
    texts = [t.get_text() for t in ax.texts]
    assert {"2", "4", "M1", "W"} <= set(texts)  # cycle marks (arrivals are in the legend)
    # every source and every sink carries its net id
    assert texts.count("a") == 2 and texts.count("m") == 3 and texts.count("w") == 2
    assert "origin (0, 0) at the bottom left" in ax.get_xlabel()
    # routes over the same cells are drawn apart: consecutive droplets have other offsets
    lines = [ln for ln in ax.get_lines() if ln.get_label().startswith(("a:", "m ", "w:"))]
    routes = s.subproblems[0].droplets
    starts = [ln.get_xdata()[0] - r.route[0][0] for ln, r in zip(lines, routes, strict=True)]
    assert all(abs(u - v) >= 0.1 for u, v in zip(starts, starts[1:], strict=False))


def test_styles_stay_distinct_past_20_droplets():
    styles = plots.droplet_styles(80)
    assert len({(c, str(d)) for c, d in styles}) == 80
    assert len({c for c, _ in styles[:20]}) == 20  # 20 colours first, then line styles
    from matplotlib.colors import to_rgb

    for color, _ in styles:  # every net id is written in a colour readable on white
        r, g, b = to_rgb(plots._ink(color))
        assert 0.299 * r + 0.587 * g + 0.114 * b <= 0.5 + 1e-9


def test_many_nets_picture_labels_every_pin():
    nets = tuple(Net(str(i), ((2 * (i % 8), 2 * (i // 8)),), (2 * (i % 8) + 1, 15 - 2 * (i // 8)))
                 for i in range(24))
    p = Problem("many", 16, 16, (Subproblem(1, (), nets),), timing_constraint=40)
    ax = plots.draw_problem(p, 1)
    texts = [t.get_text() for t in ax.texts]
    assert all(texts.count(str(i)) == 2 for i in range(24))
    assert len(ax.get_legend().get_texts()) == 24


def test_gif_one_frame_per_cycle(tmp_path):
    p, s = small()
    out = tmp_path / "anim.gif"
    n = plots.save_animation(p, s, 1, out, hold=0, dpi=40)
    assert n == 7  # cycles 0..6
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames >= 6
    frame = tmp_path / "f.png"
    plots.save_frame(p, s, 1, 3, frame)
    assert frame.stat().st_size > 3000


def test_frame_draws_merged_droplet_once_and_zones():
    p, s = small()
    ax = plots.draw_frame(p, s, 1, 3)
    from matplotlib.patches import Circle

    discs = [c for c in ax.patches if isinstance(c, Circle)]
    assert len(discs) == 3  # a, the merged m, w
    assert "cycle 3 of 6" in ax.get_title()
    # the GIF's key: a legend of the droplets and what the marks mean
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "a: moving", "m: arrived", "w: arrived"]
    assert any("exclusion zone" in t.get_text() for t in ax.texts)


def test_bad_requests(tmp_path):
    p, s = small()
    with pytest.raises(InputError):
        plots.save_show(p, 9, tmp_path / "x.png")
    with pytest.raises(InputError):
        plots.save_show(p, 1, tmp_path / "nodir" / "x.png")
    with pytest.raises(InputError):
        plots.save_animation(
            p, Solution("small", [SubproblemSolution(1, False)]), 1, tmp_path / "x.gif"
        )
    assert not list(tmp_path.iterdir())


def test_huge_subproblems_are_refused_and_big_ones_lose_only_the_legend(monkeypatch):
    nets = tuple(Net(str(i), ((2 * (i % 10), 2 * (i // 10)),), (2 * (i % 10) + 1, 19))
                 for i in range(30))
    p = Problem("many", 20, 20, (Subproblem(1, (), nets),), timing_constraint=40)
    monkeypatch.setattr(plots, "MAX_LEGEND", 20)
    ax = plots.draw_problem(p, 1)
    assert ax.get_legend() is None
    assert any("30 droplets: no legend past 20" in t.get_text() for t in ax.texts)
    monkeypatch.setattr(plots, "MAX_DROPLETS", 29)
    with pytest.raises(InputError, match="subproblem 1 has 30 droplets: too many to draw"):
        plots.draw_problem(p, 1)
