"""Route a bundled assay, check it, print its figures and draw one subproblem.

python examples/route_assay.py [ASSAY] [--router astar|iaca|cpsat] [-o PICTURE.png]
"""

from __future__ import annotations

import argparse

from dmfb.io import load_problem
from dmfb.metrics import benchmark_metrics, format_table
from dmfb.plots import save_show
from dmfb.validate import validate
from scheduler import route

parser = argparse.ArgumentParser(description="route, validate, measure and draw an assay")
parser.add_argument("assay", nargs="?", default="in-vitro_1")
parser.add_argument("--router", default="astar", choices=("astar", "iaca", "cpsat"))
parser.add_argument("-o", "--picture", default="route_assay.png")
args = parser.parse_args()

problem = load_problem(args.assay)  # a bundled name or a file path
solution = route(problem, router=args.router, seed=0)
violations = validate(problem, solution)
print(f"{problem.name}: {len(problem.subproblems)} subproblems, {len(violations)} violations")

metrics = benchmark_metrics(solution, problem)
print(format_table(metrics.per_subproblem, style="plain"))
print(format_table([metrics], style="plain"))

# Draw the subproblem with the latest arrival.
worst = max(solution.subproblems, key=lambda s: s.latest_arrival if s.routed else -1)
save_show(problem, worst.index, args.picture, solution)
print(f"wrote {args.picture} (subproblem {worst.index}, latest arrival {worst.latest_arrival})")
