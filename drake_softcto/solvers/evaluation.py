"""One measure for every solver's answer.

:func:`evaluate_solution` judges any ``(x_trj, u_trj)``, whichever solver
returned it, by the problem's own cost and the largest violation of every
constraint in natural units, *including the dynamics*: DDP-ADMM returns
rollouts (no defect), a transcription may not. Used by
:func:`drake_softcto.planning.plan` and the solver benchmark.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class SolveResult:
    """The fields every solver's result has (what ``planning.plan``
    reads; ADMMResult has them too)."""

    x_trj: np.ndarray
    u_trj: np.ndarray
    status: str
    message: str
    iterations: int
    solve_time: float
    cost: float
    primal_residual: float
    dual_residual: float


@dataclass
class SolutionQuality:
    cost: float
    max_constraint_violation: float
    violations: dict


def dynamics_defect(problem, x_trj: np.ndarray, u_trj: np.ndarray) -> float:
    """``max |x[k+1] - F(x[k], u[k])|`` and ``|x[0] - x0|``."""
    worst = float(np.max(np.abs(x_trj[0] - problem.x0)))
    for k in range(u_trj.shape[0]):
        x_next = problem.step(x_trj[k], u_trj[k], k)
        worst = max(worst, float(np.max(np.abs(x_trj[k + 1] - x_next))))
    return worst


def evaluate_solution(problem, x_trj: np.ndarray, u_trj: np.ndarray
                      ) -> SolutionQuality:
    """Cost and violations of a trajectory (module docstring).

    The problem provides ``calc(x, u) -> (cost, ...)``, ``step`` and
    ``violations(x, u) -> dict``; ``dynamics`` is added to the dict.
    """
    x_trj = np.asarray(x_trj, dtype=float)
    u_trj = np.asarray(u_trj, dtype=float)
    if not (np.all(np.isfinite(x_trj)) and np.all(np.isfinite(u_trj))):
        return SolutionQuality(np.inf, np.inf, {"finite": np.inf})
    cost = problem.calc(x_trj, u_trj)
    cost = float(cost[0] if isinstance(cost, tuple) else cost)
    violations = dict(problem.violations(x_trj, u_trj))
    try:
        violations["dynamics"] = dynamics_defect(problem, x_trj, u_trj)
    except (ArithmeticError, RuntimeError, ValueError):
        violations["dynamics"] = np.inf
    return SolutionQuality(cost, float(max(violations.values())),
                           violations)
