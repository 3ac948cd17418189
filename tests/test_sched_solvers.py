"""The solver seam: the factory's parameter checks and determinism under load."""

from __future__ import annotations

import subprocess
import sys

import pytest

from dmfb.errors import InputError
from dmfb.formats.jsonfmt import write_solution_json
from dmfb.io import load_problem
from dmfb.validate import validate
from scheduler import make_solver, route
from scheduler.lns import LNSSolver
from scheduler.prioritized import PrioritizedScheduler
from scheduler.solvers import solver_params


@pytest.mark.parametrize(
    ("params", "words"),
    [
        ({"seed": 3}, ["'seed'", "--seed"]),
        ({"time_limit": 1}, ["'time_limit'", "--time-limit"]),
        ({"nonsense": 1}, ["'nonsense'", "valid:", "n_ants"]),
        ({"n_ants": -5}, ["n_ants"]),
        ({"n_ants": 2.5}, ["'n_ants'", "int"]),
        ({"post_pass": "maybe"}, ["'post_pass'", "bool"]),
        ({"max_size": 0}, ["max_size"]),
    ],
)
def test_bad_parameters_name_themselves(params, words):
    with pytest.raises(InputError) as exc:
        make_solver("iaca", params=params)
    for w in words:
        assert w in str(exc.value)


@pytest.mark.parametrize("limit", [0, -1, float("nan"), float("inf")])
def test_bad_time_limits(limit):
    with pytest.raises(InputError, match="time limit"):
        make_solver("astar", time_limit=limit)


def test_unknown_solver_lists_the_valid_ones():
    with pytest.raises(InputError, match="iaca, astar, cpsat"):
        make_solver("foo")


def test_every_parameter_reaches_its_constructor():
    # Each name the factory advertises is accepted by the layer it maps to, with its default.
    for name in ("iaca", "astar"):
        solver = make_solver(name, seed=4, time_limit=2.0)
        assert isinstance(solver, LNSSolver) and solver.seed == 4
        assert solver.scheduler.seed == 4 and solver.time_limit == 2.0
        layers = {"router": solver.scheduler.router, "scheduler": solver.scheduler,
                  "improve": solver}
        for key, owners in solver_params(name).items():
            for owner in owners:
                assert key in layers[owner].get_params(), (name, key, owner)
    plain = make_solver("astar", improve=False, params={"max_rips": 2})
    assert isinstance(plain, PrioritizedScheduler) and plain.max_rips == 2


def test_integral_floats_become_ints_and_ints_floats():
    s = make_solver("iaca", params={"n_ants": 8.0, "rho": 1})
    assert s.scheduler.router.n_ants == 8 and isinstance(s.scheduler.router.rho, float)


_BUSY = "import time\nt = time.time()\nwhile time.time() - t < 60: pass\n"


@pytest.mark.parametrize("name", ["astar", "iaca", "cpsat"])
def test_same_seed_same_bytes_under_load(name):
    """Budgets count work, not seconds: a busy second process changes nothing."""
    cases = [("in-vitro_2", [1, 2]), ("suite1/test_12_12_1", None)]
    limit = 0.5 if name != "cpsat" else 1.0

    def run() -> list[str]:
        out = []
        for prob, subs in cases:
            p = load_problem(prob)
            sol = route(p, router=name, seed=3, time_limit=limit, subproblems=subs)
            assert all(v.rule not in ("static", "dynamic") for v in validate(p, sol, subs))
            out.append(write_solution_json(sol, timings=False))
        return out

    quiet = run()
    busy = [subprocess.Popen([sys.executable, "-c", _BUSY]) for _ in range(2)]
    try:
        loaded = run()
    finally:
        for b in busy:
            b.kill()
    assert quiet == loaded


@pytest.mark.parametrize("seed", [-1, 2**31, 99999999999999999999, True])
def test_seeds_out_of_range(seed):
    with pytest.raises(InputError, match="seed"):
        make_solver("cpsat", seed=seed)
