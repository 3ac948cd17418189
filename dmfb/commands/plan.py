"""``dmfb plan MAP``: single-robot path planning with IACA, AS, ACS or an exact search.

MAP is a 0/1 text matrix file or the name of a bundled map (``aco/data/maps``). Start and goal
default to the top-left and bottom-right cells. ``--json`` prints one JSON object; with
``--algorithm all`` it carries the IACA result at the top level and every algorithm's result
under ``"algorithms"``.

>>> import argparse
>>> sub = argparse.ArgumentParser().add_subparsers()
>>> register(sub)
"""

from __future__ import annotations

import argparse
import json

ALGORITHMS = ("iaca", "as", "acs", "astar", "exact", "all")


def _exact_result(name: str, exact, x: float, y: float, seed):
    """Wrap an :class:`aco.exact.ExactResult` as a :class:`aco.result.PlanResult`."""
    from aco.result import PlanResult

    return PlanResult(name, list(exact.path), x=x, y=y, seed=seed, elapsed_s=exact.elapsed_s)


def _summary(r, exact, show_path: bool) -> str:
    """A short human-readable block for one result (the cells only with ``show_path``)."""
    if not r.path:
        return f"{r.algorithm}: no ant reached the goal ({r.elapsed_s:.3f} s)"
    preset = f" [preset {r.preset}]" if r.preset else ""
    lines = [
        f"{r.algorithm}{preset}: length {r.length:.3f}, turns {r.turns}, score {r.score:.3f} "
        f"(x={r.x:g}, y={r.y:g}), {r.elapsed_s:.3f} s",
    ]
    if r.iterations:
        why = {"patience": "stopped early (patience)", "n_iterations": "all iterations"}
        lines.append(
            f"  best first found at iteration {r.converged_iteration}, ran {r.iterations} "
            f"({why.get(r.stop_reason, r.stop_reason)}); abandoned ants {r.abandoned_ants}; "
            f"seed {r.seed}"
        )
    if exact is not None:
        gap = r.score - exact.score
        pct = f", {100 * gap / exact.score:+.1f}%" if exact.score > 0 else ""
        lines.append(f"  exact optimum: min score {exact.score:.3f} (gap {gap:+.3f}{pct})")
    if show_path:
        lines.append("  path: " + " ".join(f"{a},{b}" for a, b in r.path))
    return "\n".join(lines)


def _run_all(names, grid, start, goal, reference, args) -> dict:
    """Run each named algorithm; ``{name: PlanResult}``."""
    from aco import exact as ex
    from aco.baselines import AntColonySystem, AntSystem
    from aco.iaca import IACA
    from dmfb.progress import progress

    moves = {"corner_cutting": args.corner_cutting, "connectivity": args.connectivity}
    given = dict(
        n_ants=args.ants, n_iterations=args.iterations, alpha=args.alpha, beta=args.beta,
        rho=args.rho, Q=args.Q,
    )
    steps = "preset" if args.max_steps is None else (args.max_steps or None)
    patience = "preset" if args.patience is None else (args.patience or None)
    iaca = IACA(
        preset=args.preset, turn_mode=args.turn_mode, direction=args.direction,
        deposit=args.deposit, x=args.x, y=args.y, max_steps=steps, patience=patience,
        prune=args.prune or None, local_search=False if args.no_local_search else None,
        **given, **moves,
    )
    # AS and ACS: the paper's settings (those of the paper preset) unless given
    paper = IACA.paper().get_params()
    common = {k: (paper[k] if v is None else v) for k, v in given.items()}
    common.update(
        x=args.x, y=args.y, prune=args.prune, patience=args.patience or None,
        max_steps="auto" if args.max_steps is None else (args.max_steps or None), **moves,
    )
    results = {}
    for name in names:
        if name in ("iaca", "as", "acs"):
            if name == "iaca":
                planner = iaca
            elif name == "as":
                planner = AntSystem(heuristic=args.heuristic, **common)
            else:
                planner = AntColonySystem(heuristic=args.heuristic, **common)
            with progress(planner.n_iterations, f"{name} iterations") as bar:
                planner.progress = lambda it, total, score, bar=bar: bar.advance(
                    note=f"best S {score:.2f}"
                )
                results[name] = planner.plan(grid, start, goal, seed=args.seed)
        elif name == "astar":
            sp = ex.shortest_path(grid, start, goal, **moves)
            results[name] = _exact_result("astar", sp, args.x, args.y, args.seed)
        else:
            results[name] = _exact_result("exact", reference, args.x, args.y, args.seed)
    return results


def run(args: argparse.Namespace) -> int:
    """Plan a path and print it (or its JSON), optionally writing the figure."""
    from dmfb.errors import InputError
    from dmfb.io import check_output_path

    if args.plot:  # before any work: a missing folder or a wrong extension fails at once
        check_output_path(args.plot, (".png",))
    for flag, value in (("--ants", args.ants), ("--iterations", args.iterations)):
        if value is not None and value < 1:
            raise InputError(f"{flag} must be a positive integer, not {value}")
    for flag, value in (("--max-steps", args.max_steps), ("--patience", args.patience)):
        if value is not None and value < 0:
            raise InputError(f"{flag} must be 0 (off) or positive, not {value}")

    from aco import exact as ex
    from aco.grid import MapError, check_endpoints, default_endpoints, load_map, parse_cell

    try:
        grid = load_map(args.map)
        d_start, d_goal = default_endpoints(grid)
        start = parse_cell(args.start, "--start") if args.start else d_start
        goal = parse_cell(args.goal, "--goal") if args.goal else d_goal
        check_endpoints(grid, start, goal)
    except MapError as exc:
        raise InputError(exc.message, file=exc.file, line=exc.line) from None
    if args.y < 0 or args.x <= 0:
        raise InputError("need --x > 0 and --y >= 0")
    moves = {"corner_cutting": args.corner_cutting, "connectivity": args.connectivity}
    unreachable = InputError(
        f"goal {goal[0]},{goal[1]} is unreachable from start {start[0]},{start[1]} "
        f"({'with' if args.corner_cutting else 'without'} corner cutting, "
        f"{args.connectivity}-connected)",
        file=args.map,
    )
    names = ("as", "acs", "iaca") if args.algorithm == "all" else (args.algorithm,)
    reference = None
    if not args.no_optimum or "exact" in names:
        try:
            reference = ex.min_score_path(grid, start, goal, x=args.x, y=args.y, **moves)
        except ex.Unreachable:
            raise unreachable from None
    try:
        results = _run_all(names, grid, start, goal, reference, args)
    except ex.Unreachable:  # found by the planners' distance field (no exact search ran)
        raise unreachable from None
    except ValueError as exc:  # a parameter out of range, e.g. --rho 2
        raise InputError(str(exc)) from None
    main = results["iaca"] if args.algorithm == "all" else results[names[0]]
    if args.plot:
        from aco.plotting import plan_figure, save_figure

        label = {"as": "AS", "acs": "ACS", "iaca": "IACA", "astar": "A*", "exact": "exact"}
        shown = {label[n]: r for n, r in results.items()}
        title = f"({grid.shape[0]}x{grid.shape[1]})"
        save_figure(plan_figure(grid, shown, title), args.plot)
    if args.json:
        out = main.to_dict()
        out.update(
            map=str(args.map),
            start=list(start),
            goal=list(goal),
            optimum=None if reference is None else {
                "score": round(reference.score, 6), "length": round(reference.length, 6),
                "turns": reference.turns,
            },
        )
        if args.algorithm == "all":
            out["algorithms"] = {n: r.to_dict() for n, r in results.items()}
        print(json.dumps(out))
    else:
        print(f"map {args.map} ({grid.shape[0]}x{grid.shape[1]}), start {start}, goal {goal}")
        for r in results.values():
            print(_summary(r, reference, args.path))
        if args.plot:
            print(f"wrote {args.plot}")
    failed = [n for n, r in results.items() if not r.path]
    if failed:
        from dmfb.errors import RoutingError

        raise RoutingError(
            f"no ant of {', '.join(failed)} reached the goal in "
            f"{results[failed[0]].iterations} iterations "
            "(more --ants/--iterations, --max-steps 0, --preset robust or --heuristic goal "
            "may help)"
        )
    return 0


def register(subparsers) -> None:
    """Add the ``plan`` subcommand."""
    p = subparsers.add_parser(
        "plan",
        help="single-robot grid path planning (IACA, AS, ACS, A*, exact)",
        description="Plan a path on a 0/1 grid map (1 = obstacle, row 0 = first line) from "
        "start (default top-left) to goal (default bottom-right) with the improved ant colony "
        "algorithm (IACA), Ant System, Ant Colony System, A* (shortest) or the exact minimum "
        "of x*L + y*T.",
    )
    p.add_argument("map", metavar="MAP", help="map file or bundled map name")
    p.add_argument("--start", metavar="ROW,COL", help="0-based start cell (default 0,0)")
    p.add_argument("--goal", metavar="ROW,COL", help="0-based goal cell (default bottom-right)")
    p.add_argument("--algorithm", "-a", choices=ALGORITHMS, default="iaca",
                   help="all = AS, ACS and IACA on the same axes (default iaca)")
    p.add_argument("--preset", choices=("robust", "paper"), default="robust",
                   help="IACA's settings: robust (default; distance-field heuristic, local "
                   "search, stop after 30 iterations without a better path) or paper "
                   "(section 5 as printed); the options below override single values")
    p.add_argument("--n-ants", "--ants", dest="ants", type=int, metavar="N",
                   help="n_ants (default 50)")
    p.add_argument("--n-iterations", "--iterations", dest="iterations", type=int, metavar="N",
                   help="n_iterations (default 200)")
    p.add_argument("--patience", type=int, metavar="N",
                   help="stop after N iterations without a better path; 0 = off (robust "
                   "preset: 30; paper: off)")
    p.add_argument("--max-steps", type=int, metavar="N",
                   help="step budget of an ant walk; 0 = unbounded (default 2*(rows+cols))")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--corner-cutting", action="store_true",
                   help="allow a diagonal step past an obstacle corner")
    p.add_argument("--connectivity", type=int, choices=(4, 8), default=8,
                   help="4 or 8 neighbours (default 8)")
    p.add_argument("--turn-mode", choices=("paper", "circular"),
                   help="IACA's turn term: |N_pi - N_ij| as printed, or the circular "
                   "angle difference (robust: circular)")
    p.add_argument("--direction", choices=("paper", "power", "progress", "field"),
                   help="IACA's direction term: d_ig/(d_ij+d_jg) as printed, that to the power "
                   "d_ig, the Euclidean progress (1 + (d_ig - d_jg)/d_ij)/2, or the same with "
                   "the obstacle-aware distance field (robust: field)")
    p.add_argument("--deposit", choices=("all", "iteration_best", "best_so_far"),
                   help="IACA: which ants deposit pheromone (paper: all, as eq. (5); robust: "
                   "iteration_best)")
    p.add_argument("--no-local-search", action="store_true",
                   help="IACA: no straightening of the iteration-best paths (robust preset)")
    p.add_argument("--prune", action="store_true",
                   help="stop ants once they can no longer beat the best path so far")
    p.add_argument("--heuristic", choices=("distance", "goal"), default="distance",
                   help="AS/ACS heuristic: 1/d_ij as in the paper, or 1/d_jg (default "
                   "distance)")
    p.add_argument("--alpha", type=float, help="(default 1)")
    p.add_argument("--beta", type=float, help="(paper 6, robust 8)")
    p.add_argument("--rho", type=float, help="(default 0.1)")
    p.add_argument("--Q", type=float, help="(default 10)")
    p.add_argument("--x", type=float, default=1.0, help="length weight of S (default 1)")
    p.add_argument("--y", type=float, default=1.0, help="turns weight of S (default 1)")
    p.add_argument("--path", action="store_true", help="also print the path's cells")
    p.add_argument("--no-optimum", action="store_true",
                   help="skip the exact search for the optimum (its gap is not shown; on "
                   "large maps it takes longer than the colony)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE.png", help="write the paths and curves figure")
    p.set_defaults(func=run)
