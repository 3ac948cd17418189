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


def _summary(r, exact) -> str:
    """A human-readable block for one result."""
    lines = [
        f"{r.algorithm}: length {r.length:.3f}, turns {r.turns}, score {r.score:.3f} "
        f"(x={r.x:g}, y={r.y:g}), {r.elapsed_s:.3f} s",
    ]
    if r.iterations:
        lines.append(
            f"  best first found at iteration {r.converged_iteration} of {r.iterations}; "
            f"trapped ants {r.trapped_ants}, abandoned {r.abandoned_ants}; seed {r.seed}"
        )
    if not r.path:
        return f"{r.algorithm}: no ant reached the goal ({r.elapsed_s:.3f} s)"
    lines.append(
        f"  exact optimum: min score {exact.score:.3f} (gap {r.score - exact.score:+.3f})"
    )
    lines.append("  path: " + " ".join(f"{a},{b}" for a, b in r.path))
    return "\n".join(lines)


def _run_all(names, grid, start, goal, reference, args) -> dict:
    """Run each named algorithm; ``{name: PlanResult}``."""
    from aco import exact as ex
    from aco.baselines import AntColonySystem, AntSystem
    from aco.iaca import IACA

    moves = {"corner_cutting": args.corner_cutting, "connectivity": args.connectivity}
    common = dict(
        n_ants=args.ants, n_iterations=args.iterations, alpha=args.alpha, beta=args.beta,
        rho=args.rho, Q=args.Q, x=args.x, y=args.y,
        max_steps="auto" if args.max_steps is None else (args.max_steps or None),
        prune=args.prune, **moves,
    )
    results = {}
    for name in names:
        if name == "iaca":
            planner = IACA(turn_mode=args.turn_mode, direction=args.direction,
                           deposit=args.deposit, **common)
            results[name] = planner.plan(grid, start, goal, seed=args.seed)
        elif name == "as":
            planner = AntSystem(heuristic=args.heuristic, **common)
            results[name] = planner.plan(grid, start, goal, seed=args.seed)
        elif name == "acs":
            planner = AntColonySystem(heuristic=args.heuristic, **common)
            results[name] = planner.plan(grid, start, goal, seed=args.seed)
        elif name == "astar":
            sp = ex.shortest_path(grid, start, goal, **moves)
            results[name] = _exact_result("astar", sp, args.x, args.y, args.seed)
        else:
            results[name] = _exact_result("exact", reference, args.x, args.y, args.seed)
    return results


def run(args: argparse.Namespace) -> int:
    """Plan a path and print it (or its JSON), optionally writing the figure."""
    from aco import exact as ex
    from aco.grid import MapError, check_endpoints, default_endpoints, load_map, parse_cell
    from dmfb.errors import InputError

    for flag, value in (("--ants", args.ants), ("--iterations", args.iterations)):
        if value < 1:
            raise InputError(f"{flag} must be a positive integer, not {value}")
    if args.max_steps is not None and args.max_steps < 0:
        raise InputError(f"--max-steps must be 0 (unbounded) or positive, not {args.max_steps}")
    try:
        grid = load_map(args.map)
        d_start, d_goal = default_endpoints(grid)
        start = parse_cell(args.start, "--start") if args.start else d_start
        goal = parse_cell(args.goal, "--goal") if args.goal else d_goal
        check_endpoints(grid, start, goal)
    except MapError as exc:
        raise InputError(exc.message, file=exc.file, line=exc.line) from None
    if args.plot and not args.plot.lower().endswith(".png"):
        raise InputError("the figure is a PNG: name it FILE.png", file=args.plot)
    if args.y < 0 or args.x <= 0:
        raise InputError("need --x > 0 and --y >= 0")
    moves = {"corner_cutting": args.corner_cutting, "connectivity": args.connectivity}
    try:
        reference = ex.min_score_path(grid, start, goal, x=args.x, y=args.y, **moves)
    except ex.Unreachable:
        raise InputError(
            f"goal {goal[0]},{goal[1]} is unreachable from start {start[0]},{start[1]} "
            f"({'with' if args.corner_cutting else 'without'} corner cutting, "
            f"{args.connectivity}-connected; exact search)",
            file=args.map,
        ) from None
    names = ("as", "acs", "iaca") if args.algorithm == "all" else (args.algorithm,)
    try:
        results = _run_all(names, grid, start, goal, reference, args)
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
            optimum={"score": round(reference.score, 6), "length": round(reference.length, 6),
                     "turns": reference.turns},
        )
        if args.algorithm == "all":
            out["algorithms"] = {n: r.to_dict() for n, r in results.items()}
        print(json.dumps(out))
    else:
        print(f"map {args.map} ({grid.shape[0]}x{grid.shape[1]}), start {start}, goal {goal}")
        for r in results.values():
            print(_summary(r, reference))
        if args.plot:
            print(f"wrote {args.plot}")
    failed = [n for n, r in results.items() if not r.path]
    if failed:
        from dmfb.errors import RoutingError

        raise RoutingError(
            f"no ant of {', '.join(failed)} reached the goal in {args.iterations} iterations "
            "(more --ants/--iterations, --max-steps 0 or --heuristic goal may help)"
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
    p.add_argument("--ants", type=int, default=50, metavar="N", help="(default 50)")
    p.add_argument("--iterations", type=int, default=200, metavar="N",
                   help="(default 200)")
    p.add_argument("--max-steps", type=int, metavar="N",
                   help="step budget of an ant walk; 0 = unbounded (default 2*(rows+cols))")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--corner-cutting", action="store_true",
                   help="allow a diagonal step past an obstacle corner")
    p.add_argument("--connectivity", type=int, choices=(4, 8), default=8,
                   help="4 or 8 neighbours (default 8)")
    p.add_argument("--turn-mode", choices=("paper", "circular"), default="paper",
                   help="IACA's turn term: |N_pi - N_ij| as printed, or the circular "
                   "angle difference (default paper)")
    p.add_argument("--direction", choices=("paper", "power", "progress"), default="paper",
                   help="IACA's direction term: d_ig/(d_ij+d_jg) as printed, that to the power "
                   "d_ig, or the progress (1 + (d_ig - d_jg)/d_ij)/2 (default paper)")
    p.add_argument("--deposit", choices=("all", "iteration_best", "best_so_far"), default="all",
                   help="IACA: which ants deposit pheromone (default all, as eq. (5))")
    p.add_argument("--prune", action="store_true",
                   help="stop ants once they can no longer beat the best path so far")
    p.add_argument("--heuristic", choices=("distance", "goal"), default="distance",
                   help="AS/ACS heuristic: 1/d_ij as in the paper, or 1/d_jg (default "
                   "distance)")
    p.add_argument("--alpha", type=float, default=1.0, help="(default 1)")
    p.add_argument("--beta", type=float, default=6.0, help="(default 6)")
    p.add_argument("--rho", type=float, default=0.1, help="(default 0.1)")
    p.add_argument("--Q", type=float, default=10.0, help="(default 10)")
    p.add_argument("--x", type=float, default=1.0, help="length weight of S (default 1)")
    p.add_argument("--y", type=float, default=1.0, help="turns weight of S (default 1)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE.png", help="write the paths and curves figure")
    p.set_defaults(func=run)
