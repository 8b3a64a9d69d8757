"""Solver benchmark: DDP-ADMM against IPOPT and SNOPT, and the Crocoddyl
peer check (a script, not a test: ``softcto benchmark --only solvers``).

In one process and one run:

* every solver on each task at the default horizon, and on the circle at
  each horizon of ``horizons`` (task duration fixed, ``dt = T / N``); one
  :class:`~drake_softcto.problem.ocp.SoftContactProblem` per case, shared
  by the solvers, each starting from the same initial guess and judged
  by :func:`~drake_softcto.solvers.evaluation.evaluate_solution`. The
  guess is ``hold`` (the arm holding the tool still at the start, see
  :meth:`~drake_softcto.problem.ocp.SoftContactProblem.initial_guess`):
  the line's and the circle's references are themselves dynamically
  consistent optima, from which every solver stops at once;
* the accuracy criterion, one for all solvers, on each final iterate
  (judged by :func:`~drake_softcto.solvers.evaluation.
  evaluate_solution`): max violation <= :data:`ACCURACY_VIOLATION`
  (1e-4) and cost within :data:`ACCURACY_COST_RELATIVE` (0.1 %) of the
  best cost of the case (the lowest over the solvers' iterates that meet
  the violation bound), or within :data:`ACCURACY_COST_ABSOLUTE` (1e-6)
  when that best is ~0. Per case ``reached_accuracy`` and
  ``accuracy_time_bound_s`` (the solve time when the final iterate is
  accurate: an upper bound on the time to accuracy, which needs traces
  with times of every solver);
* ``ratios``: solve time of IPOPT and SNOPT over the ADMM's. A ratio in
  which the other solver did not reach the accuracy is a lower bound
  (``*_over_admm_lower_bound``, written "> x"); where the ADMM did not,
  there is no ratio. The cost gap ``(J_solver - J_admm) / |J_admm| *
  100`` per case, the ADMM's gap to the best solver relative and
  absolute, and that gap as a percentage of the initial guess's cost;
* ``scaling_exponent``: per solver, the slope of log(time) against log(N)
  over the circle horizons, **only over the runs that reached the
  accuracy** (at least two; ``scaling_runs`` says how many);
* ``reaching``: :mod:`drake_softcto.benchmarks.reaching` at N = 100, 200.

Written: ``benchmark.json`` (section ``solvers``), ``benchmark.md`` (the
same as tables) and ``solve_time_vs_horizon.png``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from drake_softcto.planning import plan
from drake_softcto.problem.config import (
    BUILTIN_PATHS as PATHS,
)
from drake_softcto.problem.config import DEFAULT_HORIZON, load_config
from drake_softcto.problem.ocp import SoftContactProblem

SOLVERS = ("admm", "ipopt", "snopt")
HORIZONS = (50, 100, 200, 400)
#: The accuracy criterion (module docstring).
ACCURACY_VIOLATION = 1e-4
ACCURACY_COST_RELATIVE = 1e-3
ACCURACY_COST_ABSOLUTE = 1e-6


def _case(config_text: str, solvers, log) -> list[dict]:
    config = load_config(text=config_text)
    problem = SoftContactProblem(config)
    rows = []
    try:
        x_init, u_init = problem.initial_guess()
        initial_cost = float(problem.calc(x_init, u_init)[0])
        for solver in solvers:
            log(f"  {config.task.path} N={config.solver.horizon} {solver} "
                "...")
            result = plan(config, solver, problem=problem)
            summary = result.summary()
            rows.append({
                "task": config.task.path,
                "horizon": int(config.solver.horizon),
                "solver": solver,
                "status": result.status,
                "converged": result.converged,
                "message": result.message,
                "solve_time_s": float(result.solve_time),
                "iterations": int(result.iterations),
                "cost": float(result.cost),
                "initial_cost": initial_cost,
                "max_constraint_violation":
                    float(result.max_constraint_violation),
                "normal_force_rmse_N": summary["normal_force_rmse_N"],
                "path_rmse_m": summary["path_rmse_m"],
            })
            log(f"    {result.status}, {result.solve_time:.2f} s, "
                f"{result.iterations} iterations, cost {result.cost:.6e}, "
                f"violation {result.max_constraint_violation:.1e}")
    finally:
        problem.close()
    return rows


def mark_accuracy(cases: list[dict]) -> None:
    """Set ``reached_accuracy``, ``best_cost`` and
    ``accuracy_time_bound_s`` on every case (module docstring)."""
    for task, horizon in {(c["task"], c["horizon"]) for c in cases}:
        group = [c for c in cases
                 if c["task"] == task and c["horizon"] == horizon]
        feasible = [c["cost"] for c in group
                    if c["max_constraint_violation"] <= ACCURACY_VIOLATION
                    and math.isfinite(c["cost"])]
        best = min(feasible) if feasible else math.nan
        slack = max(ACCURACY_COST_RELATIVE * abs(best),
                    ACCURACY_COST_ABSOLUTE)
        for c in group:
            ok = bool(feasible) and (
                c["max_constraint_violation"] <= ACCURACY_VIOLATION
                and c["cost"] <= best + slack)
            c["best_cost"] = best
            c["reached_accuracy"] = ok
            c["accuracy_time_bound_s"] = c["solve_time_s"] if ok else None


def _ratios(cases: list[dict]) -> list[dict]:
    mark_accuracy(cases)
    out = []
    keys = sorted({(c["task"], c["horizon"]) for c in cases})
    for task, horizon in keys:
        by = {c["solver"]: c for c in cases
              if c["task"] == task and c["horizon"] == horizon}
        if "admm" not in by:
            continue
        admm = by["admm"]
        row = {"task": task, "horizon": horizon}
        row["admm_reached_accuracy"] = admm["reached_accuracy"]
        for other in ("ipopt", "snopt"):
            if other in by:
                # No ratio without an accurate ADMM; a lower bound when
                # the other solver stopped short of the accuracy.
                row[f"{other}_over_admm"] = (
                    by[other]["solve_time_s"] / admm["solve_time_s"]
                    if admm["reached_accuracy"] else None)
                row[f"{other}_over_admm_lower_bound"] = not by[other][
                    "reached_accuracy"]
                row[f"{other}_cost_gap_pct"] = (
                    (by[other]["cost"] - admm["cost"]) / abs(admm["cost"])
                    * 100.0)
        best = min(c["cost"] for c in by.values()
                   if c["max_constraint_violation"] <= 1e-3)
        row["cost_gap_pct"] = (admm["cost"] - best) / abs(best) * 100.0
        # Where the optimum is ~0 (an exactly trackable reference) the
        # relative gaps are ratios of round-off; the gap as a fraction of
        # the initial guess's cost says how close to the optimum each got.
        row["cost_gap_abs"] = admm["cost"] - best
        row["cost_gap_of_initial_pct"] = ((admm["cost"] - best)
                                          / abs(admm["initial_cost"]) * 100.0)
        out.append(row)
    return out


def _scaling(cases: list[dict], task: str = "circle"
             ) -> tuple[dict, dict]:
    """Slopes of log time against log N over the accurate runs, and the
    number of runs each used."""
    out, used = {}, {}
    for solver in sorted({c["solver"] for c in cases}):
        rows = sorted((c["horizon"], c["solve_time_s"]) for c in cases
                      if c["solver"] == solver and c["task"] == task
                      and c.get("reached_accuracy"))
        used[solver] = len(rows)
        if len({n for n, _ in rows}) >= 2:
            n, t = np.array(rows, dtype=float).T
            out[solver] = float(np.polyfit(np.log(n), np.log(t), 1)[0])
    return out, used


def _section(cases: list[dict], initial_guess: str,
             time_limit: float) -> dict:
    ratios = _ratios(cases)
    exponents, used = _scaling(cases)
    return {"initial_guess": initial_guess, "time_limit_s": time_limit,
            "accuracy": {"max_violation": ACCURACY_VIOLATION,
                         "cost_relative": ACCURACY_COST_RELATIVE,
                         "cost_absolute": ACCURACY_COST_ABSOLUTE},
            "cases": cases, "ratios": ratios,
            "scaling_exponent": exponents, "scaling_runs": used}


def run(tasks=PATHS, horizons=HORIZONS, solvers=SOLVERS,
        reaching_horizons=(100, 200), time_limit: float = 600.0,
        initial_guess: str = "hold", log=None, on_progress=None) -> dict:
    """Run the benchmark (module docstring) and return its section.

    ``on_progress(section)``, if given, receives the partial section after
    every case (the CLI writes it, so an interrupted run keeps its cases).
    """
    log = log or (lambda text: print(text, file=sys.stderr, flush=True))
    pairs = [(task, DEFAULT_HORIZON) for task in tasks]
    pairs += [("circle", int(n)) for n in horizons]
    cases: list[dict] = []
    for task, n in dict.fromkeys(pairs):  # in order, without repeats
        cases += _case(f"task: {{path: {task}}}\nsolver: {{horizon: {n}, "
                       f"time_limit: {time_limit}, initial_guess: "
                       f"{initial_guess}}}\n", solvers, log)
        if on_progress is not None:
            on_progress(_section(cases, initial_guess, time_limit))
    section = _section(cases, initial_guess, time_limit)
    if reaching_horizons:
        from drake_softcto.benchmarks import reaching

        log("  reaching (our DDP vs Crocoddyl FDDP) ...")
        section["reaching"] = reaching.run(reaching_horizons)
    return section


def _fmt(value, spec: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(
            value)):
        return "-"
    return format(value, spec)


def _ratio(row: dict, other: str) -> str:
    """``x`` or ``> x`` (a lower bound) or ``-`` (no ratio)."""
    text = _fmt(row.get(f"{other}_over_admm"), ".1f")
    if text != "-" and row.get(f"{other}_over_admm_lower_bound"):
        return "> " + text
    return text


def markdown(section: dict) -> str:
    """The section as tables."""
    lines = ["# Solver benchmark", "",
             "| task | N | solver | status | accurate | time [s] | "
             "iterations | cost | max violation | F_n RMSE [N] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for c in section["cases"]:
        lines.append(
            f"| {c['task']} | {c['horizon']} | {c['solver']} | {c['status']}"
            f" | {'yes' if c.get('reached_accuracy') else 'no'}"
            f" | {_fmt(c['solve_time_s'], '.2f')} | {c['iterations']} | "
            f"{_fmt(c['cost'], '.6e')} | "
            f"{_fmt(c['max_constraint_violation'], '.1e')} | "
            f"{_fmt(c['normal_force_rmse_N'], '.2e')} |")
    lines += ["", "| task | N | IPOPT / ADMM time | SNOPT / ADMM time | "
              "IPOPT cost gap % | SNOPT cost gap % | ADMM gap to best % | "
              "ADMM gap to best, % of initial cost |",
              "|---|---|---|---|---|---|---|---|"]
    for r in section["ratios"]:
        lines.append(
            f"| {r['task']} | {r['horizon']} | "
            f"{_ratio(r, 'ipopt')} | {_ratio(r, 'snopt')} | "
            f"{_fmt(r.get('ipopt_cost_gap_pct'), '.3g')} | "
            f"{_fmt(r.get('snopt_cost_gap_pct'), '.3g')} | "
            f"{_fmt(r.get('cost_gap_pct'), '.3g')} | "
            f"{_fmt(r.get('cost_gap_of_initial_pct'), '.2g')} |")
    a = section.get("accuracy", {})
    lines += ["", f"Accuracy: max violation <= {a.get('max_violation')}"
              f" and cost within {a.get('cost_relative')} (relative) or "
              f"{a.get('cost_absolute')} (absolute) of the case's best. "
              "\"> x\": the other solver did not reach it (its time is a "
              "cap or a failure: a lower bound); \"-\": the ADMM did not. "
              "A cost gap of a solver that did not reach the accuracy "
              "compares an unfinished iterate."]
    runs = section.get("scaling_runs", {})
    lines += ["", "Scaling exponent (slope of log time vs log N, circle, "
              "accurate runs only): "
              + (", ".join(f"{k} {v:.2f} ({runs.get(k, '?')} runs)"
                           for k, v in section["scaling_exponent"].items())
                 or "none (fewer than two accurate runs per solver)")]
    reach = section.get("reaching")
    if reach:
        lines += ["", f"## Peer check: {reach['task']}", "",
                  "| N | ours [s] | ours it | ours cost | Crocoddyl [s] | "
                  "Crocoddyl it | Crocoddyl cost | ours / Crocoddyl |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in reach["cases"]:
            lines.append(
                f"| {r['horizon']} | {_fmt(r['ours_time_s'], '.3f')} | "
                f"{r['ours_iterations']} | {_fmt(r['ours_cost'], '.8e')} | "
                f"{_fmt(r.get('crocoddyl_time_s'), '.3f')} | "
                f"{r.get('crocoddyl_iterations', '-')} | "
                f"{_fmt(r.get('crocoddyl_cost'), '.8e')} | "
                f"{_fmt(r.get('ours_over_crocoddyl_time'), '.1f')} |")
        if not reach["crocoddyl"]:
            lines.append("\nCrocoddyl is not installed (pip install "
                         "'drake-softcto[bench]').")
    return "\n".join(lines) + "\n"


def plot(section: dict, path: Path) -> Path:
    """Log-log solve time against horizon (circle); hollow: not
    converged."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4))
    for solver in sorted({c["solver"] for c in section["cases"]}):
        rows = sorted((c["horizon"], c["solve_time_s"], c["converged"])
                      for c in section["cases"]
                      if c["solver"] == solver and c["task"] == "circle")
        if not rows:
            continue
        n, t, ok = zip(*rows, strict=True)
        slope = section["scaling_exponent"].get(solver)
        line, = ax.loglog(n, t, "-", label=solver + (
            f" (slope {slope:.2f}, accurate runs)" if slope is not None
            else " (no slope: < 2 accurate runs)"))
        for ni, ti, oi in rows:
            ax.loglog(ni, ti, "o", color=line.get_color(),
                      markerfacecolor=line.get_color() if oi else "none")
    ax.set_xlabel("horizon N")
    ax.set_ylabel("solve time [s]")
    ax.set_title("circle task (hollow: not converged)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
