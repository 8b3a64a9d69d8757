"""Local minima of a task and the friction law's regularization.

Plans the task from the default guess, then again from starts whose
inputs are the plan's plus Gaussian noise (``--scale`` N m per joint and
knot), each solved by the ADMM to the KKT judge, and groups the
converged answers into distinct minima (costs more than ``--distinct``
apart, relative: answers in one flat valley, e.g. the arm's
self-motion, are one minimum; their inputs' distance to the default
plan is in each row). Run once per
``material.friction_regularization_speed``::

    python examples/friction_minima.py --task circle --speeds 1e-3 1e-2

Writes ``minima.json`` (every start's status, cost, distance to the
default plan, the minima found) into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from drake_softcto import planning
from drake_softcto.problem import config as cfg
from drake_softcto.provenance import provenance
from drake_softcto.solvers.admm import ADMMSolver
from drake_softcto.welded.problem import WeldedSoftContactProblem


def minima(task: str, speed: float, starts: int, scales: list[float],
           distinct: float = 1e-4, seed: int = 0) -> dict:
    """The default plan and ``starts`` perturbed starts (module doc)."""
    config = cfg.load_config(text=f"task: {{path: {task}}}\nmaterial: "
                                  f"{{friction_regularization_speed: "
                                  f"{speed!r}}}\n")
    problem = WeldedSoftContactProblem(config)
    default = planning.plan(config, problem=problem)
    if default.status != "converged":
        raise RuntimeError(f"the default plan did not converge "
                           f"({default.status})")
    u_star = default.model_u
    found = [float(default.cost)]
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(starts):
        scale = scales[i % len(scales)]
        u0 = u_star + scale * rng.standard_normal(u_star.shape)
        x0 = problem.dynamics.rollout(problem.x0, u0)
        result = ADMMSolver(problem, planning.admm_options(config)).solve(
            u0, x0)
        row = {"scale_N_m": scale, "status": result.status,
               "iterations": int(result.iterations)}
        if result.status == "converged":
            cost = float(problem.calc(result.x_trj, result.u_trj)[0])
            row["cost"] = cost
            row["input_distance_to_default_N_m"] = float(
                np.max(np.abs(result.u_trj - u_star)))
            if all(abs(cost - c) > distinct * abs(c) for c in found):
                found.append(cost)
        rows.append(row)
        print(f"{task}, eps {speed:g}: start {i + 1}/{starts} "
              f"(noise {scale:g} N m): {result.status}"
              + (f", cost {row['cost']:.5f}" if "cost" in row else ""),
              file=sys.stderr, flush=True)
    converged = [r for r in rows if r["status"] == "converged"]
    return {"task": task, "friction_regularization_speed": speed,
            "default_cost": float(default.cost),
            "default_iterations": int(default.iterations),
            "starts": rows,
            "converged_starts": len(converged),
            "minima_costs": sorted(found),
            "starts_at_the_default": sum(
                abs(r["cost"] - default.cost) <= distinct * default.cost
                for r in converged)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="circle",
                        choices=("line", "circle", "eight"))
    parser.add_argument("--speeds", type=float, nargs="+",
                        default=[1e-3, 1e-2])
    parser.add_argument("--starts", type=int, default=16)
    parser.add_argument("--scale", type=float, nargs="+",
                        default=[0.3, 1.0])
    parser.add_argument("--distinct", type=float, default=1e-4,
                        help="costs further apart (relative): another "
                             "minimum")
    parser.add_argument("--out", type=Path, default=Path("runs/minima"))
    args = parser.parse_args()
    if args.starts < 1:
        parser.error(f"--starts must be >= 1 (got {args.starts})")
    if args.out.is_file():
        parser.error(f"--out is a file: {args.out}")
    runs = [minima(args.task, s, args.starts, args.scale, args.distinct)
            for s in args.speeds]
    for r in runs:
        print(f"eps {r['friction_regularization_speed']:g}: default cost "
              f"{r['default_cost']:.5f}; {r['converged_starts']} of "
              f"{len(r['starts'])} starts converged, "
              f"{r['starts_at_the_default']} at the default plan; minima "
              + ", ".join(f"{c:.5f}" for c in r["minima_costs"]))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "minima.json").write_text(json.dumps(
        {"runs": runs, "provenance": provenance()}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
