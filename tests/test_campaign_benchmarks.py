"""The project's benchmarks as campaigns: their figures from campaign rows equal those of a
direct run in this process, and their copied reference figures equal ``../shared``'s."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "benchmarks" / "data"
SHARED = ROOT.parent / "shared"
sys.path.insert(0, str(ROOT / "benchmarks"))

import aco_robustness  # noqa: E402
import dmfb_tables  # noqa: E402
import table1  # noqa: E402

from dmfb.io import load_problem  # noqa: E402
from scheduler import campaign as cp  # noqa: E402


def _key(figures: dict) -> tuple:
    subs = [(s["index"], s["routed"], s["T"], s["cells"], s["cellset"], s["pinset"], s["bound"])
            for s in figures["subs"]]
    return subs, figures["violations"]


def test_dmfb_tables_rows_give_the_direct_runs_figures(tmp_path):
    name = "examples/entropy_fig1"
    tasks = dmfb_tables.campaign_tasks([name], 3, {})
    assert [t.label for t in tasks] == list(dmfb_tables.ROUTERS)
    res = cp.run_campaign(tasks, tmp_path / "rows.jsonl", workers=0,
                          solutions=tmp_path / "sol", progress=False)
    runs = dmfb_tables.runs_from_rows(res.rows)[name]
    problem = load_problem(name)
    for router in dmfb_tables.ROUTERS:
        direct = dmfb_tables.run_router(problem, router, 3)
        assert _key(runs[router]) == _key(direct), router
        assert runs[router]["subs"][0]["routed"]


def test_dmfb_tables_cpsat_task_gives_the_recorded_optimum(tmp_path):
    """A benchmark without a cached CP-SAT record gets a CP-SAT task in the campaign; its
    figures equal those ``benchmarks/cpsat_optimum.py`` recorded (T, bound, fewest cells)."""
    from _common import cpsat_optima

    name = "suite2/benchmark_1_minsik"
    tasks = dmfb_tables.campaign_tasks([name], 0, {}, cpsat=[name], cpsat_limit=5.0)
    assert [t.label for t in tasks] == [*dmfb_tables.ROUTERS, "cpsat"]
    res = cp.run_campaign(tasks[-1:], tmp_path / "rows.jsonl", workers=0,
                          solutions=tmp_path / "sol", progress=False)
    problem = load_problem(name)
    got = dmfb_tables.cpsat_from_run(problem, dmfb_tables.runs_from_rows(res.rows)[name]["cpsat"])
    want = dmfb_tables.cached_cpsat(problem, cpsat_optima()[name])
    keys = ("index", "status", "routed", "T", "bound", "cells", "lb")  # the cell sets may differ
    assert [{k: g[k] for k in keys} for g in got] == [{k: w[k] for k in keys} for w in want]
    assert got[0]["status"] == "optimal" and got[0]["violations"] == []


def test_dmfb_tables_compare_finds_a_changed_figure(tmp_path, capsys):
    def record(t):
        return {"routers": {"iaca": {"violations": [], "subs": [
            {"index": 1, "routed": True, "T": t, "cells": 9, "bound": 5}]}}}

    assert dmfb_tables.compare({"a": record(7)}, {"a": record(7)}) == 0
    assert dmfb_tables.compare({"a": record(7)}, {"a": record(8)}) == 1
    assert "differs: a / iaca" in capsys.readouterr().out


def test_table1_campaign_runs_equal_direct_runs(tmp_path):
    name = "g20_classic_weilei001"
    planned, engine = table1.plan_campaign([name], [0, 1], 4, workers=0, scheduler=None)
    assert engine.startswith("sequential")
    from aco.grid import default_endpoints, load_map

    grid = load_map(name)
    start, goal = default_endpoints(grid)
    specs = table1.algorithm_specs(4)
    for (row, _, _, _), (_, _, planner) in zip(specs, table1.algorithms(4), strict=True):
        got = planned[(name, row)]
        for seed, r in zip((0, 1), got, strict=True):
            want = planner.plan(grid, start, goal, seed=seed)
            assert r.path == [tuple(map(int, c)) for c in want.path], row
            assert (r.length, r.turns, r.converged_iteration, r.iterations, r.abandoned_ants) \
                == (want.length, want.turns, want.converged_iteration, want.iterations,
                    want.abandoned_ants)
            assert r.best_turns_per_iteration == want.best_turns_per_iteration


def test_robustness_campaign_runs_equal_direct_runs():
    import numpy as np

    from aco.iaca import IACA

    rng = np.random.default_rng(5)
    maps = []
    for kind in ("blocky", "scattered"):
        grid, _ = aco_robustness.draw_map(12, kind, rng)
        maps.append({"size": 12, "kind": kind, "index": 0, "grid": grid})
    plan = aco_robustness.variants([12], ["robust", "paper"], 100, True)
    got, engine = aco_robustness.plan_runs(maps, plan, [0, 1], workers=0, scheduler=None)
    assert engine.startswith("sequential")
    assert len(got) == len(maps) * len(plan) * 2
    for label, params, _ in plan:
        for m in maps:
            for seed in (0, 1):
                r, cpu = got[label, aco_robustness.map_name(m), seed]
                want = IACA(**params).plan(m["grid"], seed=seed)
                assert r.path == [tuple(map(int, c)) for c in want.path], label
                assert (r.score, r.iterations, r.stop_reason) == (
                    want.score, want.iterations, want.stop_reason)
                assert cpu is not None and cpu >= 0


# --------------------------------------------------------------- copies of ../shared

needs_shared = pytest.mark.skipif(not SHARED.is_dir(), reason="../shared not present")


def _num(text: str):
    text = text.strip()
    return float(text) if "." in text else int(text)


@needs_shared
def test_paper_table1_copy():
    text = (SHARED / "paper.md").read_text()
    found, size = {}, None
    for line in text.split("Table 1: Comparison", 1)[1].splitlines():
        m = re.match(r"\|\s*(\$[^|]*\$)?\s*\|\s*(AS|ACS|IACA)\s*\|(.*)\|\s*$", line)
        if not m:
            continue
        if m.group(1):
            size = "x".join(re.findall(r"\d+", m.group(1)))
        found[(size, m.group(2))] = tuple(_num(v) for v in m.group(3).split("|"))
    assert len(found) == 9
    assert table1.paper_table() == found


@needs_shared
def test_mfsim_copy():
    text = (SHARED / "benchmarks" / "synthesis" / "README.md").read_text()
    doc = json.loads((DATA / "mfsim_synthesis.json").read_text())["assays"]
    names = {"PCR": "pcr", "Protein": "protein"}
    seen = 0
    for line in text.splitlines():
        m = re.match(r"\| (PCR|IVD\((\d),(\d)\)|Protein) \| (\d+) \((\d+)\) \|(.*)\|$", line)
        if not m:
            continue
        key = names.get(m.group(1)) or f"ivd_{m.group(2)}x{m.group(3)}"
        cells = [c.strip() for c in m.group(6).split("|")]
        want = {"steps": int(m.group(4)), "steps_with_routing": int(m.group(5))}
        for col, text_ in zip(("roy", "bioroute", "chopan"), cells, strict=True):
            nums = [int(n) for n in re.findall(r"\d+", text_)]
            want[col] = nums[0] if nums else None
            if col != "roy":
                want[col + "_fails"] = (nums[1] if len(nums) > 1 else 0) if nums else None
        assert doc[key] == want, key
        seen += 1
    assert seen == len(doc) == 7


@needs_shared
def test_peers_copy():
    text = (SHARED / "benchmarks" / "dmfb" / "peers.md").read_text()
    peers = json.loads((DATA / "peers.json").read_text())["peers"]
    want = {}
    for m in re.finditer(r"\| (\d+_\d+_\d+) \| (\d+) \| ([\d.]+) \| (\d+) \| (\d+) \|", text):
        want[f"suite1/test_{m.group(1)}"] = {"best_T": int(m.group(2)), "avg_T": float(m.group(3)),
                                            "cells": int(m.group(4)),
                                            "s_per_run": float(m.group(5))}
    for m in re.finditer(r"b(\d+) (\d+)/([\d.]+)/(\d+)/([\d.]+)", text):
        want[f"suite2/benchmark_{m.group(1)}_minsik"] = {
            "best_T": int(m.group(2)), "avg_T": float(m.group(3)), "cells": int(m.group(4)),
            "s_per_run": float(m.group(5))}
    for m in re.finditer(r"(in-vitro_\d|protein_\d) (\d+) / ([\d.]+) / (\d+)", text):
        want[m.group(1)] = {"max_T": int(m.group(2)), "avg_T": float(m.group(3)),
                            "cells": int(m.group(4))}
    assert len(want) == 21 + 10 + 4
    assert {k: {f: v for f, v in peers[k].items() if f in want[k]} for k in want} == want
    assert set(peers) == set(want)


def test_plan_tasks_take_a_grid_drawn_in_memory(tmp_path):
    """How a benchmark that draws its maps (the robustness benchmark) becomes a campaign: the
    same grid in memory and in a file give the same row."""
    import numpy as np

    from dmfb.errors import InputError

    grid = np.zeros((8, 8), dtype=bool)
    grid[2:6, 3] = True
    path = tmp_path / "m.txt"
    path.write_text("\n".join("".join("1" if v else "0" for v in row) for row in grid) + "\n")
    solvers = [("iaca", {"n_ants": 4, "n_iterations": 3})]
    mem = cp.plan_tasks([("drawn", grid)], solvers, [0])
    disk = cp.plan_tasks([str(path)], solvers, [0])
    assert mem[0].problem == "drawn" and mem[0].problem_sha256 == disk[0].problem_sha256
    a, b = cp.run_task(mem[0]), cp.run_task(disk[0])
    assert a["status"] == "ok" and a["routes_sha256"] == b["routes_sha256"]
    assert a["optimum"] == b["optimum"] and a["score"] >= a["optimum"]
    with pytest.raises(InputError, match=r"bad: map values must be 0 \(free\) or 1"):
        cp.plan_tasks([("bad", np.full((3, 3), 0.5))], solvers, [0])
    with pytest.raises(InputError, match="bad: a map must be a non-empty 2-D array"):
        cp.plan_tasks([("bad", np.zeros(4))], solvers, [0])


def test_later_cpsat_records_replace_earlier_ones(tmp_path):
    from _common import merged_cpsat_optima

    first, second = tmp_path / "a.json", tmp_path / "b.json"
    first.write_text(json.dumps({"runs": {"x": {"T": 9}, "y": {"T": 5}}}))
    second.write_text(json.dumps({"runs": {"x": {"T": 8}}}))
    got = merged_cpsat_optima([first, "", second, tmp_path / "missing.json"])
    assert got == {"x": {"T": 8}, "y": {"T": 5}}
