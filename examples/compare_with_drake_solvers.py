"""The same soft-contact problem through DDP-ADMM and through Drake's
``MathematicalProgram`` (IPOPT, SNOPT), from the same initial guess,
judged by the same function.

Run:  python examples/compare_with_drake_solvers.py [--horizon 4]
      [--duration 0.32] [--time-limit 120]

A short line keeps the general NLP solvers' time reasonable; the solver
benchmark (``softcto benchmark --only solvers``) runs the full tasks.
"""

import argparse

from drake_softcto.paper.problem import SoftContactProblem
from drake_softcto.planning import admm_options
from drake_softcto.problem.config import load_config
from drake_softcto.solvers.admm import ADMMSolver
from drake_softcto.solvers.evaluation import evaluate_solution
from drake_softcto.solvers.mathematical_program import (
    TranscriptionOptions,
    solve_with_mathematical_program,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--horizon", type=int, default=4)
    parser.add_argument("--duration", type=float, default=0.32)
    parser.add_argument("--time-limit", type=float, default=120.0)
    parser.add_argument("--solvers", nargs="+", default=["ipopt", "snopt"])
    args = parser.parse_args()
    config = load_config(text=(
        f"task: {{path: line, duration: {args.duration}, size: 0.005}}\n"
        f"solver: {{horizon: {args.horizon}, initial_guess: hold}}\n"))
    problem = SoftContactProblem(config)
    try:
        x0, u0 = problem.initial_guess()
        print(f"initial guess: cost {problem.calc(x0, u0)[0]:.4e}")
        results = {"admm": ADMMSolver(problem, admm_options(config)).solve(
            u0, x0, initial_is_rollout=False)}
        for name in args.solvers:
            results[name] = solve_with_mathematical_program(
                problem, name, x0, u0, options=TranscriptionOptions(
                    time_limit=args.time_limit))
        for name, r in results.items():
            q = evaluate_solution(problem, r.x_trj, r.u_trj)
            print(f"{name:6s} {r.status:15s} {r.solve_time:8.2f} s "
                  f"{r.iterations:5d} it  cost {q.cost:.4e}  max violation "
                  f"{q.max_constraint_violation:.1e}")
    finally:
        problem.close()


if __name__ == "__main__":
    main()
