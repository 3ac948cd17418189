"""Scheduling bounds against brute force, the replay simulator, and end-to-end flows."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from dmfb.actuation import Actuation, read_actuation_text, replay, write_actuation_text
from dmfb.bioassay import Assay, Operation
from dmfb.flowcheck import check_flow
from dmfb.formats.bioassay_json import load_architecture, load_assay
from scheduler.synthesis import cpsat_schedule, list_schedule, lower_bounds, synthesize


def _brute_force_makespan(assay, arch, horizon):
    """Smallest makespan over all start-time vectors (tiny assays only), same rules."""
    from dmfb.bioassay import Schedule, Slot
    from scheduler.synthesis import bind, candidates, durations

    d = durations(assay, arch)
    cand = candidates(assay, arch)
    ids = [op.id for op in assay.ops()]
    best = None
    for starts in itertools.product(range(horizon + 1), repeat=len(ids)):
        s = dict(zip(ids, starts, strict=True))
        if any(s[c] < s[p] + d[p] for p, c in assay.graph.edges):
            continue
        mk = max(s[n] + d[n] for n in ids)
        if best is not None and mk >= best:
            continue
        hold = {n: s[n] + 1 if assay.op(n).kind == "OUTPUT" else
                max(s[c] for c in assay.children(n)) for n in ids}
        try:
            chosen = bind(assay, arch, s, hold, cand)
        except Exception:
            continue
        slots = {n: Slot(n, s[n], s[n] + d[n], hold[n], chosen[n]) for n in ids}
        sched = Schedule(assay.name, arch.name, slots)
        from dmfb.flowcheck import _check_schedule

        if not _check_schedule(assay, arch, sched):
            best = mk
    return best


def test_cpsat_matches_brute_force_on_a_tiny_assay():
    # kcl twice from its one reservoir: the second waits until the first droplet has left.
    a = Assay("tiny2")
    for op in [Operation("1", "DISPENSE", fluid="kcl"), Operation("2", "DISPENSE", fluid="bsa"),
               Operation("3", "MIX", 2), Operation("4", "DISPENSE", fluid="kcl"),
               Operation("5", "MIX", 1), Operation("6", "OUTPUT")]:
        a.add(op)
    for u, v in [("1", "3"), ("2", "3"), ("3", "5"), ("4", "5"), ("5", "6")]:
        a.connect(u, v)
    arch = load_architecture("pcr")
    want = _brute_force_makespan(a, arch, 6)
    s = cpsat_schedule(a, arch)
    assert s.makespan == want == 5
    assert lower_bounds(a, arch)["best"] <= want


def test_two_droplets_of_one_reservoir_are_refused():
    a = Assay("same")
    for op in [Operation("1", "DISPENSE", fluid="kcl"), Operation("2", "DISPENSE", fluid="kcl"),
               Operation("3", "MIX", 2), Operation("4", "OUTPUT")]:
        a.add(op)
    for u, v in [("1", "3"), ("2", "3"), ("3", "4")]:
        a.connect(u, v)
    from dmfb.errors import InputError

    with pytest.raises(InputError, match="1 reservoir"):
        list_schedule(a, load_architecture("pcr"))


@pytest.mark.parametrize("name", ["pcr", "ivd_2x2", "ivd_2x3", "ivd_3x3"])
def test_schedules_proven_optimal(name):
    a = load_assay(name)
    arch = load_architecture(a.arch)
    lst = list_schedule(a, arch)
    opt = cpsat_schedule(a, arch)
    assert opt.status == "optimal" and opt.makespan <= lst.makespan
    assert lower_bounds(a, arch)["best"] <= opt.makespan
    from dmfb.flowcheck import _check_schedule

    assert _check_schedule(a, arch, opt) == [] and _check_schedule(a, arch, lst) == []


def test_replay_moves_splits_merges_and_flags():
    on = np.zeros((4, 1, 5), dtype=np.uint8)
    on[0, 0, 1] = 1          # (0,0) -> (1,0)
    on[1, 0, 2] = 1          # -> (2,0)
    on[2, 0, [1, 3]] = 1     # split into (1,0) and (3,0)
    on[3, 0, [1, 3]] = 1
    r = replay(Actuation(5, 1, on, dispenses=[(0, (0, 0))]))
    assert r.errors == [] and r.positions[2] == [(1, 0), (3, 0)]
    on = np.zeros((2, 1, 5), dtype=np.uint8)
    on[0, 0, [0, 4]] = 1
    on[1, 0, [1, 4]] = 1     # the first droplet is pulled both ways? no: moves to (1,0)
    r = replay(Actuation(5, 1, on, dispenses=[(0, (0, 0)), (0, (4, 0))]))
    assert r.errors == [] and r.positions[-1] == [(1, 0), (4, 0)]
    on = np.zeros((1, 1, 5), dtype=np.uint8)
    r = replay(Actuation(5, 1, on, dispenses=[(0, (2, 0))]))
    assert "unheld" in r.errors[0]
    on = np.zeros((1, 3, 3), dtype=np.uint8)
    on[0, 1, 0] = on[0, 0, 1] = 1  # two non-opposite neighbours of (1, 1)
    r = replay(Actuation(3, 3, on, dispenses=[(0, (1, 1))]))
    assert "ambiguous" in r.errors[0]
    act = Actuation(3, 3, on, dispenses=[(0, (1, 1))], phases=[(0, 1, "route t=0")])
    back = read_actuation_text(write_actuation_text(act))
    assert np.array_equal(back.on, act.on) and back.dispenses == act.dispenses


@pytest.mark.parametrize("name", ["pcr", "ivd_2x2"])
def test_end_to_end_flow_is_valid_and_checker_catches_tampering(name):
    a = load_assay(name)
    arch = load_architecture(a.arch)
    # The list schedule is optimal on both (its bound proves it) and fast to route.
    r = synthesize(a, arch, scheduler="list", router="astar")
    assert r.violations == []
    assert r.schedule.makespan == r.schedule.lower_bound
    assert r.routing_cycles == sum(s.latest_arrival for s in r.solution.subproblems)
    # A shifted start breaks the schedule; a flipped electrode breaks the replay.
    sched = r.schedule
    first = next(n for n, v in sched.slots.items() if a.op(n).kind == "MIX")
    sched.slots[first].start -= 1
    assert any("expected" in v or "before" in v for v in
               check_flow(a, arch, sched, r.problem, r.solution, r.times, r.actuation))
    sched.slots[first].start += 1
    act = r.actuation
    phase = next(p for p in act.phases if p[0] > 0 and p[1] > 0 and p[2].startswith("route"))
    g = phase[0]
    ys, xs = np.nonzero(act.on[g])
    act.on[g, ys[0], xs[0]] = 0
    assert check_flow(a, arch, sched, r.problem, r.solution, r.times, act)


def test_cli_synth_json(tmp_path, capsys):
    from dmfb.cli import main

    code = main(["synth", "pcr", "--router", "astar", "-o", str(tmp_path), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and doc["violations"] == []
    for key in ("assay", "arch", "makespan_s", "makespan_lower_bound_s", "routing_cycles",
                "used_cells", "violations", "files"):
        assert key in doc
    for key in ("schedule", "problem", "solution", "actuation", "bio"):
        assert (tmp_path / doc["files"][key].split("/")[-1]).exists()
    from dmfb.io import load_problem, load_solution
    from dmfb.validate import validate

    p = load_problem(doc["files"]["problem"])
    assert validate(p, load_solution(doc["files"]["solution"])) == []
    on = np.load(doc["files"]["actuation_npy"])
    assert on.shape == (doc["actuation_cycles"], 19, 15)


def test_cli_synth_bad_input(capsys):
    from dmfb.cli import main

    assert main(["synth", "no_such_assay"]) == 2
    err = capsys.readouterr().err
    assert "error" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("name", ["ivd_4x4", "protein"])
def test_list_schedules_of_the_big_assays_are_legal(name):
    from dmfb.flowcheck import _check_schedule
    from scheduler.synthesis import routing_steps

    a = load_assay(name)
    arch = load_architecture(a.arch)
    s = list_schedule(a, arch)
    assert _check_schedule(a, arch, s) == []
    assert s.makespan >= lower_bounds(a, arch)["best"] == s.lower_bound
    steps = routing_steps(a, arch, s)
    # Every consumer's inputs are moved in exactly one step, at its start.
    moved = sorted(net.name for _, sub in steps for net in sub.nets
                   if net.name.startswith("to_"))
    assert moved == sorted(f"to_{op.id}" for op in a.ops() if op.kind != "DISPENSE")


def test_droplets_of_one_step_share_the_output_port():
    a = load_assay("ivd_2x2")
    arch = load_architecture(a.arch)
    r = synthesize(a, arch, router="astar")
    assert r.violations == []
    shared = [sub for sub in r.problem.subproblems
              if sum(1 for n in sub.nets if n.to_waste) >= 2]
    assert shared, "the aligned schedule sends several droplets to the port in one step"
    # Each droplet leaves at the cycle after its arrival (two that arrive together merged on
    # the port and leave together); keeping one on the chip is caught.
    act = r.actuation
    assert len(act.outputs) == 4
    ports = {arch.port(x) for x in arch.reservoirs if x.kind == "output"}
    assert all(cell in ports for _, cell in act.outputs)
    act.outputs = act.outputs[1:]
    assert check_flow(a, arch, r.schedule, r.problem, r.solution, r.times, act)


def test_replay_lets_droplets_that_merged_on_a_port_leave_together():
    on = np.zeros((3, 1, 3), dtype=np.uint8)
    on[0, 0, 1] = 1
    on[1, 0, 1] = 1
    r = replay(Actuation(3, 1, on, dispenses=[(0, (0, 0)), (0, (2, 0))],
                         outputs=[(2, (1, 0)), (2, (1, 0))]))
    assert r.errors == [] and r.positions[0] == [(1, 0)] and r.positions[-1] == []
    r = replay(Actuation(3, 1, on, dispenses=[(0, (0, 0))], outputs=[(1, (2, 0))]))
    assert any("no droplet" in e for e in r.errors)


def test_cpsat_proves_the_ivd_4x4_makespan():
    from dmfb.flowcheck import _check_schedule

    a = load_assay("ivd_4x4")
    arch = load_architecture(a.arch)
    s = cpsat_schedule(a, arch, wait_pass=False)
    assert s.status == "optimal" and s.makespan == s.lower_bound
    assert _check_schedule(a, arch, s) == []
    assert lower_bounds(a, arch)["best"] <= s.makespan <= list_schedule(a, arch).makespan


def test_a_droplet_that_stays_is_a_blockage_for_the_router():
    from dmfb.model import Net, Problem, Solution, Subproblem
    from dmfb.validate import validate
    from scheduler.synthesis.driver import _routable, _route_one

    arch = load_architecture("pcr")
    sub = Subproblem(1, (), (Net("go", ((0, 5),), (8, 5)), Net("stay", ((4, 7),), (4, 7))))
    core, stays = _routable(sub, arch.width, arch.height)
    assert [n.name for n in core.nets] == ["go"] and stays[0].route == [(4, 7)]
    assert any(b.contains((5, 6)) and b.contains((3, 8)) for b in core.blocks)
    ss, limit = _route_one("t", arch, sub, "astar", 0, False, 1.0)
    p = Problem("t", arch.width, arch.height, (sub,), limit)
    assert ss.routed and validate(p, Solution("t", [ss])) == []
    assert ss.latest_arrival == 8 and limit == 20


def test_a_split_droplet_that_leaves_takes_the_port():
    from scheduler.synthesis import place

    a = load_assay("protein")
    arch = load_architecture(a.arch)
    s = list_schedule(a, arch)
    out, _ = place(a, arch, s)
    sites = {t.name: t for t in arch.sites}
    checked = 0
    for op in a.ops():
        kids = a.children(op.id)
        if op.kind != "SPLIT":
            continue
        here = [c for c in kids if s.slots[c].resource == s.slots[op.id].resource]
        if len(here) == 1:
            site = sites[s.slots[op.id].resource]
            away = next(c for c in kids if c not in here)
            assert out[op.id, here[0]] == site.io2 and out[op.id, away] == site.io
            checked += 1
    assert checked
