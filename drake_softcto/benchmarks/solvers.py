"""Solver benchmark: DDP-ADMM against its peers (the SQP on Drake's QP
solvers, IPOPT, SNOPT, Crocoddyl's BoxFDDP, mim-solvers' CSQP;
``planning.SOLVERS``), and the Crocoddyl reaching check (a script, not a
test: ``softcto benchmark --only solvers``).

In one process and one run:

* a suite of cases (:mod:`drake_softcto.benchmarks.cases`: ``tasks``, the
  paper's three; ``constrained``, the binding-constraint variants), each
  at every horizon of ``horizons`` (the case's duration fixed, ``dt = T
  / N``); one problem of the config's model (the default: welded) per
  case, shared by the solvers, each from the same initial guess
  (``hold``: the start state held still; the solver must find the
  motion);
* **the KKT judge** on every returned iterate (``kkt``, ``kkt_passed``;
  ``own_test_passed``: the solver's own test, before the judge) and on
  the traced iterates up to the first that passes
  (``time_to_kkt_accuracy_s``, null when none did); per solve
  ``time_per_iteration_s``, and against the case's best certified solve
  ``cost_gap_to_certified_best_pct`` and ``input_distance_to_best``
  (inf-norm in the inputs' units): a different local minimum is seen as
  one; ``<peer>_over_admm_kkt`` per case (a lower bound when the peer
  never passed before its cap, ``<peer>_never_kkt`` when it stopped by
  its own test without passing);
* a **trace** per solve: every iterate the solver reports (ADMM: each
  iteration and the returned one; IPOPT: each iteration; SNOPT: each
  function evaluation, line-search trial points included, which can
  only make its times shorter), at most one per :data:`TRACE_INTERVAL`
  (or 1 % of the time elapsed) of wall time, copied during the solve
  and judged after it by :func:`~drake_softcto.solvers.evaluation.
  evaluate_solution` (cost and max violation, the dynamics included):
  judging costs no solver time;
* **accuracy**, one criterion for all: max violation <=
  :data:`ACCURACY_VIOLATION` (1e-4) and cost within
  :data:`ACCURACY_COST_RELATIVE` (0.1 %) of the best cost known for the
  case (the lowest over the solvers' returned iterates that meet the
  violation bound; a transient iterate may lie below the optimum), or
  within :data:`ACCURACY_COST_ABSOLUTE` (1e-6) when that best is ~0
  (two-sided). Per solve ``time_to_accuracy_s`` (the first traced time
  at which the iterate is accurate; null when never),
  ``reached_accuracy``, ``final_accurate`` (the returned iterate). The
  ADMM's own promise is tied to it: its ``solver.coupling_tolerance``
  (path constraints, 1e-3 by default) is lowered to, and its
  ``solver.violation_tolerance`` (every set, none by default) set at,
  :data:`ACCURACY_VIOLATION`, so that it does not stop as ``converged``
  short of the accuracy judged here (measured: its relative residual
  tolerance let the centripetal-friction case at N = 100 stop at
  1.1e-4); the NLP solvers keep their feasibility tolerance (1e-2 of the
  config's coupling tolerance, 1e-5);
* ``ratios``: time to accuracy of each peer over the ADMM's. When
  the other solver never reached the accuracy, its whole solve time over
  the ADMM's is a lower bound (``*_over_admm_lower_bound``, written
  "> x"); when the ADMM did not, there is no ratio;
* ``scaling_exponent``: per solver, the slope of log(time to accuracy)
  against log(N) over the circle's horizons, **only over runs that
  reached the accuracy** (at least two; ``scaling_runs`` says how many);
* ``warm_start`` (optional; the cases then run on the paper model,
  whose 29 states ``perturbed_start`` moves, without the per-knot peers
  BoxFDDP and CSQP): per case, the problem one knot later
  (:meth:`~drake_softcto.paper.problem.SoftContactProblem.shift`: the
  reference advanced, its end held) and the ADMM's converged plan shifted
  by one knot (its last input repeated, the last knot rolled out), the
  initial state moved 0.5 mm along the path's tangent plane (arm posture
  and tool state kept consistent) and 0.1 N in normal force; every
  solver re-solves from that guess (``admm_duals``: the ADMM with its
  splitting, duals and penalties, shifted the same way, which the NLP
  solvers through Drake cannot take), the ADMM also cold from ``hold``:
  ``warm_start_time_s`` per solver and the ADMM's cold / warm ratios,
  against the cold solve of the shifted problem and against the case's
  own cold solve;
* ``reaching``: :mod:`drake_softcto.benchmarks.reaching` at N = 100, 200.

Written: ``benchmark.json`` (section ``solvers``, traces included),
``benchmark.md`` (tables), ``solve_time_vs_horizon.png`` and one
``convergence_<case>_n<N>.png`` per case (cost gap and violation
against time, every solver).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

from drake_softcto.benchmarks.cases import case_config, suite_cases
from drake_softcto.paper import layout as L
from drake_softcto.paper.problem import SoftContactProblem
from drake_softcto.planning import (
    CROCODDYL_SOLVERS,
    SOLVERS,
    kkt_tolerances,
    make_problem,
    plan,
)
from drake_softcto.problem.config import load_config
from drake_softcto.solvers.admm import shift_knots
from drake_softcto.solvers.evaluation import evaluate_solution
from drake_softcto.solvers.kkt import kkt_report, supports_kkt

#: The peers of the DDP-ADMM (``planning.SOLVERS``, every one by default).
PEERS = tuple(s for s in SOLVERS if s != "admm")
HORIZONS = (50, 100, 200)
#: The accuracy criterion (module docstring).
ACCURACY_VIOLATION = 1e-4
ACCURACY_COST_RELATIVE = 1e-3
ACCURACY_COST_ABSOLUTE = 1e-6
#: Least wall time between two traced iterates: TRACE_INTERVAL [s] or
#: TRACE_RELATIVE of the time elapsed (a log-spaced trace: a time to
#: accuracy is known to within 1 %, and judging a 600 s trace stays cheap).
TRACE_INTERVAL = 0.05
TRACE_RELATIVE = 0.01
#: The warm start's perturbation: tip displacement [m], normal force [N].
WARM_SHIFT_M = 5e-4
WARM_FORCE_N = 0.1


class IterateRecorder:
    """Copies of the iterates a solver reports (``on_iterate``), at
    most one per ``max(interval, relative * elapsed)`` seconds; the last
    one reported is always kept (the returned iterate)."""

    def __init__(self, interval: float = TRACE_INTERVAL,
                 relative: float = TRACE_RELATIVE):
        self.interval, self.relative = interval, relative
        self.points: list = []
        self._last = None

    def __call__(self, elapsed: float, x: np.ndarray, u: np.ndarray
                 ) -> None:
        self._last = (float(elapsed), np.array(x), np.array(u))
        gap = max(self.interval, self.relative * elapsed)
        if not self.points or elapsed - self.points[-1][0] >= gap:
            self.points.append(self._last)
            self._last = None

    def judged(self, problem, tolerances=None) -> dict:
        """The trace: time, cost and max violation of every iterate, and
        ``kkt_passed`` (the KKT judge, :mod:`~drake_softcto.solvers.kkt`)
        of every iterate up to the first that passes (None after it, and
        for an iterate outside the feasibility tolerance, which cannot
        pass: False without judging)."""
        points = self.points + ([self._last] if self._last else [])
        trace = {"time": [], "cost": [], "max_violation": [],
                 "kkt_passed": []}
        judge = supports_kkt(problem)
        passed = False
        for t, x, u in points:
            q = evaluate_solution(problem, x, u)
            trace["time"].append(t)
            trace["cost"].append(float(q.cost))
            trace["max_violation"].append(float(q.max_constraint_violation))
            verdict = None
            if judge and not passed:
                verdict = bool(
                    q.max_constraint_violation <= ACCURACY_VIOLATION
                    and kkt_report(problem, x, u, tolerances).passed)
                passed = verdict
            trace["kkt_passed"].append(verdict)
        return trace


def _solve(config, solver, problem, log, label, warm=None,
           duals=None) -> dict:
    log(f"  {label} {solver}{' (+ duals)' if duals else ''} ...")
    if solver == "admm":
        config = admm_config(config)
    recorder = IterateRecorder()
    result = plan(config, solver, problem=problem, warm_start=warm,
                  on_iterate=recorder, duals=duals)
    summary = result.summary()
    log(f"    {result.status}, {result.solve_time:.2f} s, "
        f"{result.iterations} iterations, cost {result.cost:.6e}, "
        f"violation {result.max_constraint_violation:.1e}")
    trace = recorder.judged(problem, kkt_tolerances(config))
    kkt = result.kkt.as_dict() if result.kkt is not None else None
    first = next((t for t, ok in zip(trace["time"], trace["kkt_passed"],
                                     strict=True) if ok), None)
    if first is None and kkt is not None and kkt["passed"]:
        first = float(result.solve_time)
    iterations = max(int(result.iterations), 1)
    return {
        "solver": solver,
        "status": result.status,
        "converged": result.converged,
        # The solver's own test (before the KKT judge's verdict).
        "own_test_passed": result.status in ("converged", "not_certified"),
        "kkt": kkt,
        "kkt_passed": bool(kkt and kkt["passed"]),
        "time_to_kkt_accuracy_s": first,
        "time_per_iteration_s": float(result.solve_time) / iterations,
        "message": result.message,
        "solve_time_s": float(result.solve_time),
        "iterations": int(result.iterations),
        "cost": float(result.cost),
        "max_constraint_violation": float(result.max_constraint_violation),
        "normal_force_rmse_N": summary["normal_force_rmse_N"],
        "path_rmse_m": summary["path_rmse_m"],
        "trace": trace,
        "_plan": (result.model_x, result.model_u, result.duals),
    }


def admm_config(config):
    """``config`` with the ADMM's violation tolerances at most the
    accuracy's violation bound (module docstring)."""
    s = config.solver
    return dataclasses.replace(config, solver=dataclasses.replace(
        s, coupling_tolerance=min(s.coupling_tolerance, ACCURACY_VIOLATION),
        violation_tolerance=min(s.violation_tolerance or math.inf,
                                ACCURACY_VIOLATION)))


def perturbed_start(problem: SoftContactProblem, x: np.ndarray,
                    shift: float = WARM_SHIFT_M,
                    force: float = WARM_FORCE_N) -> np.ndarray:
    """State ``x`` (29) with the tool tip moved by ``shift`` along the
    path's tangent (in the surface plane, normal to the tip velocity)
    through the arm's posture (minimum-norm joint step, the tool state
    recomputed from the arm), and the normal force changed by ``force``
    (:func:`~drake_softcto.robot.kinematics.consistent_state`)."""
    from drake_softcto.robot.kinematics import consistent_state

    robot, plant = problem.robot, problem.robot.plant
    context = plant.CreateDefaultContext()
    q, qdot = x[L.Q].copy(), x[L.V].copy()
    N = problem.sets.normal
    v = x[L.V_E] - (x[L.V_E] @ N) * N
    direction = (np.cross(N, v) if np.linalg.norm(v) > 1e-9
                 else np.array([1.0, 0.0, 0.0]))
    direction /= np.linalg.norm(direction)

    def tip(q_):
        return consistent_state(robot, problem.contact, q_, qdot, 1.0,
                                context=context, dt=problem.dt)[L.P_E]

    h = 1e-6
    J = np.column_stack([(tip(q + h * e) - tip(q - h * e)) / (2 * h)
                         for e in np.eye(7)])
    for _ in range(3):  # Newton on the tip position
        error = x[L.P_E] + shift * direction - tip(q)
        q = q + np.linalg.pinv(J) @ error
    F_z = float(x[L.F] @ N) + force
    return consistent_state(robot, problem.contact, q, qdot, F_z,
                            float(problem.reference.kappa[0]),
                            context=context, dt=problem.dt)


def _shifted(problem, x: np.ndarray, u: np.ndarray, x0: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """The plan one knot later (last input repeated, its knot rolled
    out), starting at ``x0``."""
    x_s = shift_knots(x, 1)
    x_s[-1] = problem.step(x[-1], u[-1], problem.horizon - 1)
    x_s[0] = x0
    return x_s, shift_knots(u, 1)


def _stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def _case(name: str, horizon: int, solvers, time_limit: float,
          initial_guess: str, warm_start: bool, log
          ) -> tuple[list, dict | None, str | None]:
    """The case's solves, its warm-start group (or None) and why it was
    not run (or None); ``log`` None: progress lines on stderr (a
    worker's)."""
    log = log or _stderr
    # The warm start moves the paper model's 29 states (perturbed_start).
    config = load_config(text=case_config(
        name, horizon, f", time_limit: {time_limit}, initial_guess: "
        f"{initial_guess}") + ("model: {kind: paper}\n" if warm_start
                               else ""))
    label = f"{name} N={horizon}"
    try:
        problem = make_problem(config)
    except ValueError as error:  # e.g. dt past the model's stability
        log(f"  {label}: not run ({error})")
        return [], None, str(error)
    rows, warm = [], None
    try:
        x_init, u_init = problem.initial_guess()
        initial_cost = float(problem.calc(x_init, u_init)[0])
        for solver in solvers:
            row = _solve(config, solver, problem, log, label)
            row.update(task=name, horizon=int(horizon),
                       initial_cost=initial_cost)
            rows.append(row)
        mark_accuracy(rows)
        _distances(rows, problem)
        admm = next((r for r in rows if r["solver"] == "admm"), None)
        if warm_start and admm is not None and admm["final_accurate"]:
            warm = _warm_start(config, problem, admm, solvers, label, log)
    finally:
        problem.close()
    for row in rows:
        row.pop("_plan", None)
    return rows, warm, None


def _distances(rows: list[dict], problem) -> None:
    """Per solve, the distance of its returned inputs to those of the
    best KKT-certified solve of the case (inf-norm in the inputs' units,
    ``input_distance_to_best``) and its cost's gap to that solve's
    (``cost_gap_to_certified_best_pct``): a different local minimum is
    seen as one, not as slower. None without a certified solve."""
    certified = [r for r in rows if r.get("kkt_passed")]
    best = min(certified, key=lambda r: r["cost"]) if certified else None
    unit = (np.asarray(problem.variable_scale()[1], dtype=float)
            if hasattr(problem, "variable_scale") else 1.0)
    for r in rows:
        if best is None:
            r["input_distance_to_best"] = None
            r["cost_gap_to_certified_best_pct"] = None
            continue
        u, u_best = r["_plan"][1], best["_plan"][1]
        r["input_distance_to_best"] = float(np.max(np.abs(
            (u - u_best) / unit)))
        r["cost_gap_to_certified_best_pct"] = float(
            (r["cost"] - best["cost"]) / abs(best["cost"]) * 100.0)
        r["certified_best_solver"] = best["solver"]


def _warm_start(config, problem, admm: dict, solvers, label, log) -> dict:
    """The warm-start case of one converged ADMM plan (module
    docstring)."""
    x, u, duals = admm["_plan"]
    x0 = perturbed_start(problem, x[1])
    guess = _shifted(problem, x, u, x0)
    problem.shift(1, x0)
    cold = _solve(config, "admm", problem, log, label + " cold")
    cold.update(task="cold", horizon=problem.horizon)
    rows = []
    for solver in solvers:
        row = _solve(config, solver, problem, log, label + " warm",
                     warm=guess)
        row.update(task="warm", horizon=problem.horizon)
        rows.append(row)
    if "admm" in solvers and duals is not None:
        # The ADMM's own warm start: its splitting shifted too.
        row = _solve(config, "admm", problem, log, label + " warm",
                     warm=guess, duals=duals.shifted(1))
        row.update(task="warm", horizon=problem.horizon,
                   solver="admm_duals")
        rows.append(row)
    out = {"perturbation": {"tip_m": WARM_SHIFT_M,
                            "normal_force_N": WARM_FORCE_N,
                            "shift_knots": 1},
           "cold_admm": _public(cold),
           "solvers": {row["solver"]: _public(row) for row in rows}}
    _judge_warm(out, admm["time_to_accuracy_s"])
    return out


def _judge_warm(warm: dict, case_cold: float | None) -> None:
    """Accuracy of a warm-start group and the ADMM's cold / warm ratios:
    against the cold solve of the shifted problem and against the case's
    own cold solve ``case_cold`` (the unshifted problem from its
    guess)."""
    rows = list(warm["solvers"].values())
    _accuracy(rows + [warm["cold_admm"]])
    for row in rows:
        row["warm_start_time_s"] = row["time_to_accuracy_s"]
    c = warm["cold_admm"]["time_to_accuracy_s"]
    warm["cold_admm_case_time_to_accuracy_s"] = case_cold
    for name in ("admm", "admm_duals"):
        w = warm["solvers"].get(name, {}).get("warm_start_time_s")
        warm[f"{name}_cold_over_warm"] = (c / w if w and c else None)
        warm[f"{name}_case_cold_over_warm"] = (
            case_cold / w if w and case_cold else None)


def rejudge(section: dict) -> dict:
    """A saved section judged again from its traces (accuracy, ratios,
    exponents, warm starts): what a changed criterion would report,
    without solving again."""
    cases = section["cases"]
    out = _section(cases, section["initial_guess"], section["time_limit_s"],
                   section.get("suite", "tasks"), section.get("warm_start"),
                   section.get("skipped"))
    for warm in out["warm_start"]:
        admm = next((c for c in cases if c["task"] == warm["task"]
                     and c["horizon"] == warm["horizon"]
                     and c["solver"] == "admm"), {})
        _judge_warm(warm, admm.get("time_to_accuracy_s"))
    if "reaching" in section:
        out["reaching"] = section["reaching"]
    return out


def _public(row: dict) -> dict:
    return {k: v for k, v in row.items() if not k.startswith("_")}


def _accuracy(group: list[dict]) -> None:
    """Accuracy of one case's solves against their common best (module
    docstring); sets ``best_cost``, ``time_to_accuracy_s``,
    ``reached_accuracy`` and ``final_accurate``.

    The best is over the solvers' *returned* iterates: a transient
    iterate within the violation bound may lie below the optimum (seen:
    1 % below it at a violation of 7.5e-5), so it is neither the best nor
    accurate (the cost test is two-sided).
    """
    costs = [c["cost"] for c in group
             if c["cost"] is not None
             and c["max_constraint_violation"] is not None
             and c["max_constraint_violation"] <= ACCURACY_VIOLATION
             and math.isfinite(c["cost"])]
    best = min(costs) if costs else math.nan
    slack = max(ACCURACY_COST_RELATIVE * abs(best), ACCURACY_COST_ABSOLUTE)

    def accurate(cost, violation):
        # Saved results write non-finite values as null.
        if cost is None or violation is None:
            return False
        return bool(costs) and violation <= ACCURACY_VIOLATION and (
            abs(cost - best) <= slack)

    for c in group:
        trace = c.get("trace") or {}
        first = None
        for t, j, v in zip(trace.get("time", []), trace.get("cost", []),
                           trace.get("max_violation", []), strict=True):
            if accurate(j, v):
                first = float(t)
                break
        final = accurate(c["cost"], c["max_constraint_violation"])
        if first is None and final:
            first = float(c["solve_time_s"])
        c["best_cost"] = best
        c["final_accurate"] = final
        c["reached_accuracy"] = first is not None
        c["time_to_accuracy_s"] = first


def mark_accuracy(cases: list[dict]) -> None:
    """:func:`_accuracy` per case (task and horizon)."""
    for task, horizon in {(c["task"], c["horizon"]) for c in cases}:
        _accuracy([c for c in cases
                   if c["task"] == task and c["horizon"] == horizon])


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
        t_admm = admm["time_to_accuracy_s"]
        row = {"task": task, "horizon": horizon,
               "admm_reached_accuracy": admm["reached_accuracy"],
               "admm_time_to_accuracy_s": t_admm}
        t_kkt = admm.get("time_to_kkt_accuracy_s")
        row["admm_time_to_kkt_accuracy_s"] = t_kkt
        for other in PEERS:
            if other not in by:
                continue
            o = by[other]
            # The same, on the KKT judge's accuracy (the issue's measure).
            # A peer that stopped short of its caps without the judge's
            # pass never reaches it: no ratio, not a bound ("never").
            t_o = o.get("time_to_kkt_accuracy_s")
            never = t_o is None and o["status"] not in ("time_limit",
                                                        "max_iterations")
            row[f"{other}_over_admm_kkt"] = (
                (t_o if t_o is not None else o["solve_time_s"]) / t_kkt
                if t_kkt and not never else None)
            row[f"{other}_over_admm_kkt_lower_bound"] = t_o is None
            row[f"{other}_never_kkt"] = never
            # No ratio without an accurate ADMM; a lower bound (its whole
            # solve) when the other solver never reached the accuracy.
            t_other = (o["time_to_accuracy_s"] if o["reached_accuracy"]
                       else o["solve_time_s"])
            row[f"{other}_over_admm"] = (t_other / t_admm if t_admm
                                         else None)
            row[f"{other}_over_admm_lower_bound"] = not o["reached_accuracy"]
            row[f"{other}_cost_gap_pct"] = (
                (o["cost"] - admm["cost"]) / abs(admm["cost"]) * 100.0)
        best = admm["best_cost"]
        row["cost_gap_abs"] = admm["cost"] - best
        row["cost_gap_pct"] = ((admm["cost"] - best) / abs(best) * 100.0
                               if math.isfinite(best) and best else None)
        row["cost_gap_of_initial_pct"] = ((admm["cost"] - best)
                                          / abs(admm["initial_cost"]) * 100.0)
        out.append(row)
    return out


def _scaling(cases: list[dict], task: str = "circle"
             ) -> tuple[dict, dict]:
    """Slopes of log time to accuracy against log N over the accurate
    runs, and the number of runs each used."""
    out, used = {}, {}
    for solver in sorted({c["solver"] for c in cases}):
        rows = sorted((c["horizon"], c["time_to_accuracy_s"]) for c in cases
                      if c["solver"] == solver and c["task"] == task
                      and c.get("reached_accuracy"))
        used[solver] = len(rows)
        if len({n for n, _ in rows}) >= 2:
            n, t = np.array(rows, dtype=float).T
            out[solver] = float(np.polyfit(np.log(n), np.log(t), 1)[0])
    return out, used


def _section(cases: list[dict], initial_guess: str,
             time_limit: float, suite: str = "tasks",
             warm: list | None = None, skipped: list | None = None
             ) -> dict:
    ratios = _ratios(cases)
    exponents, used = _scaling(cases)
    return {"suite": suite, "initial_guess": initial_guess,
            "time_limit_s": time_limit,
            "accuracy": {"max_violation": ACCURACY_VIOLATION,
                         "cost_relative": ACCURACY_COST_RELATIVE,
                         "cost_absolute": ACCURACY_COST_ABSOLUTE,
                         "trace_interval_s": TRACE_INTERVAL},
            "cases": cases, "ratios": ratios,
            "scaling_exponent": exponents, "scaling_runs": used,
            "warm_start": warm or [], "skipped": skipped or []}


def run(suite: str = "tasks", horizons=HORIZONS, solvers=SOLVERS,
        reaching_horizons=(100, 200), time_limit: float = 600.0,
        initial_guess: str = "hold", cases=None, warm_start: bool = False,
        log=None, on_progress=None, executor: str | None = None,
        workers: int = 1, address: str | None = None) -> dict:
    """Run the benchmark (module docstring) and return its section.

    ``cases``: a subset of the suite's (default all). ``on_progress(
    section)``, if given, receives the partial section after every case
    (the CLI writes it, so an interrupted run keeps its cases).
    ``executor`` (``local``: a pool of ``workers`` processes; ``ray``):
    the (task, horizon) cases run through :func:`~drake_softcto.
    benchmarks.executors.run_unordered`, ``workers`` at a time, so that
    their times are those of a machine running that many solves; None
    (default): one at a time here. The section keeps the suite's order
    either way and says how it ran (``executor``).
    """
    log = log or _stderr
    per_knot = [s for s in CROCODDYL_SOLVERS if s in solvers]
    if warm_start and per_knot:
        raise ValueError(f"--warm-start runs on the paper model (model.kind"
                         f": paper); the per-knot peers ({', '.join(per_knot)}"
                         ") need the welded model's protocol: leave them out"
                         " of --solvers")
    names = suite_cases(suite)
    if cases:
        unknown = sorted(set(cases) - set(names))
        if unknown:
            raise ValueError(f"--cases: {', '.join(unknown)} not in suite "
                             f"{suite} ({', '.join(names)})")
        names = tuple(n for n in names if n in cases)
    grid = [(name, int(n)) for name in names for n in horizons]
    results: list = [None] * len(grid)

    def collect() -> tuple[list, list, list]:
        rows, warm, skipped = [], [], []
        for (name, n), result in zip(grid, results, strict=True):
            if result is None:
                continue
            case_rows, case_warm, why = result
            rows += case_rows
            if why is not None:
                skipped.append({"task": name, "horizon": n, "skipped": why})
            if case_warm is not None:
                warm.append(dict(task=name, horizon=n, **case_warm))
        return rows, warm, skipped

    arguments = [(name, n, tuple(solvers), time_limit, initial_guess,
                  warm_start, None) for name, n in grid]
    if executor is None:
        done = ((i, _case(*args[:-1], log))
                for i, args in enumerate(arguments))
    else:
        from drake_softcto.benchmarks.executors import run_unordered

        done = run_unordered(_case, arguments, executor, workers, address)
    for i, result in done:
        results[i] = result
        if on_progress is not None:
            rows, warm, skipped = collect()
            on_progress(_section(rows, initial_guess, time_limit, suite,
                                 warm, skipped))
    rows, warm, skipped = collect()
    section = _section(rows, initial_guess, time_limit, suite, warm,
                       skipped)
    section["executor"] = ({"kind": "in process", "workers": 1}
                           if executor is None else
                           {"kind": executor, "workers": int(workers)})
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
    lines = [f"# Solver benchmark (suite: {section.get('suite', 'tasks')})",
             "",
             "| case | N | solver | status | time to accuracy [s] | "
             "solve time [s] | iterations | cost | max violation | "
             "F_n RMSE [N] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for c in section["cases"]:
        lines.append(
            f"| {c['task']} | {c['horizon']} | {c['solver']} | {c['status']}"
            f" | {_fmt(c.get('time_to_accuracy_s'), '.2f')}"
            f" | {_fmt(c['solve_time_s'], '.2f')} | {c['iterations']} | "
            f"{_fmt(c['cost'], '.6e')} | "
            f"{_fmt(c['max_constraint_violation'], '.1e')} | "
            f"{_fmt(c['normal_force_rmse_N'], '.2e')} |")
    lines += ["", "## The KKT judge (one test for every solver)", "",
              "| case | N | solver | own test | KKT | time to KKT "
              "accuracy [s] | iterations | time / iteration [s] | cost "
              "gap to certified best % | input distance to best | "
              "stationarity | feasibility |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in section["cases"]:
        k = c.get("kkt") or {}
        lines.append(
            f"| {c['task']} | {c['horizon']} | {c['solver']} | "
            f"{'passed' if c.get('own_test_passed') else c['status']} | "
            f"{'passed' if c.get('kkt_passed') else 'failed'} | "
            f"{_fmt(c.get('time_to_kkt_accuracy_s'), '.2f')} | "
            f"{c['iterations']} | "
            f"{_fmt(c.get('time_per_iteration_s'), '.3g')} | "
            f"{_fmt(c.get('cost_gap_to_certified_best_pct'), '.3g')} | "
            f"{_fmt(c.get('input_distance_to_best'), '.2g')} | "
            f"{_fmt(k.get('stationarity'), '.1e')} | "
            f"{_fmt(k.get('feasibility'), '.1e')} |")
    peers = [o for o in PEERS if any(f"{o}_over_admm_kkt" in r
                                     for r in section["ratios"])]
    if peers:
        lines += ["", "Time to KKT accuracy over the ADMM's (\"> x\": the "
                  "peer never passed the judge before its cap, its whole "
                  "solve time, a lower bound; \"never\": it stopped by "
                  "its own test or a failure without passing; \"-\": the "
                  "ADMM did not pass):", "",
                  "| case | N | ADMM [s] | " + " | ".join(
                      f"{o} / ADMM" for o in peers) + " |",
                  "|---|---|---|" + "---|" * len(peers)]
        for r in section["ratios"]:
            cells = []
            for o in peers:
                text = _fmt(r.get(f"{o}_over_admm_kkt"), ".2g")
                if text != "-" and r.get(f"{o}_over_admm_kkt_lower_bound"):
                    text = "> " + text
                if r.get(f"{o}_never_kkt"):
                    text = "never"
                cells.append(text)
            lines.append(f"| {r['task']} | {r['horizon']} | "
                         f"{_fmt(r.get('admm_time_to_kkt_accuracy_s'), '.2f')}"
                         f" | " + " | ".join(cells) + " |")
    lines += ["", "| case | N | ADMM time to accuracy [s] | IPOPT / ADMM | "
              "SNOPT / ADMM | IPOPT cost gap % | SNOPT cost gap % | "
              "ADMM gap to best, % of initial cost |",
              "|---|---|---|---|---|---|---|---|"]
    for r in section["ratios"]:
        lines.append(
            f"| {r['task']} | {r['horizon']} | "
            f"{_fmt(r.get('admm_time_to_accuracy_s'), '.2f')} | "
            f"{_ratio(r, 'ipopt')} | {_ratio(r, 'snopt')} | "
            f"{_fmt(r.get('ipopt_cost_gap_pct'), '.3g')} | "
            f"{_fmt(r.get('snopt_cost_gap_pct'), '.3g')} | "
            f"{_fmt(r.get('cost_gap_of_initial_pct'), '.2g')} |")
    a = section.get("accuracy", {})
    lines += ["", f"Accuracy: max violation <= {a.get('max_violation')}"
              f" and cost within {a.get('cost_relative')} (relative) or "
              f"{a.get('cost_absolute')} (absolute) of the case's best "
              "(over the solvers' returned iterates). Ratios are of "
              "times to accuracy; \"> x\": the other solver never reached "
              "it (its whole solve time: a lower bound); \"-\": the ADMM "
              "did not. A cost gap of a solver that did not reach the "
              "accuracy compares an unfinished iterate."]
    for case in section.get("skipped", []):
        lines += ["", f"Not run: {case['task']} at N = {case['horizon']}: "
                  f"{case['skipped']}"]
    runs = section.get("scaling_runs", {})
    lines += ["", "Scaling exponent (slope of log time to accuracy vs log "
              "N, circle, accurate runs only): "
              + (", ".join(f"{k} {v:.2f} ({runs.get(k, '?')} runs)"
                           for k, v in section["scaling_exponent"].items())
                 or "none (fewer than two accurate runs per solver)")]
    warm = section.get("warm_start") or []
    if warm:
        lines += ["", "## Warm start (plan shifted one knot, start moved "
                  f"{WARM_SHIFT_M * 1e3:g} mm and {WARM_FORCE_N:g} N)", "",
                  "Times to accuracy [s] of the shifted problem: cold (the "
                  "ADMM from the configured guess) and warm (from the "
                  "shifted plan).", "",
                  "| case | N | solver | warm [s] | status | cost | "
                  "max violation |", "|---|---|---|---|---|---|---|"]
        for w in warm:
            c = w["cold_admm"]
            lines.append(
                f"| {w['task']} | {w['horizon']} | admm, cold | "
                f"{_fmt(c.get('time_to_accuracy_s'), '.2f')} | "
                f"{c['status']} | {_fmt(c['cost'], '.6e')} | "
                f"{_fmt(c['max_constraint_violation'], '.1e')} |")
            for name, r in w["solvers"].items():
                lines.append(
                    f"| {w['task']} | {w['horizon']} | {name} | "
                    f"{_fmt(r.get('warm_start_time_s'), '.2f')} "
                    f"| {r['status']} | {_fmt(r['cost'], '.6e')} | "
                    f"{_fmt(r['max_constraint_violation'], '.1e')} |")
        lines += ["", "Speed-up of the warm start (cold time / warm time; "
                  "\"-\" where either never reached the accuracy):", "",
                  "| case | N | solver | shifted problem cold / warm | "
                  "case's own cold / warm |", "|---|---|---|---|---|"]
        for w in warm:
            for name in ("admm", "admm_duals"):
                if name not in w["solvers"]:
                    continue
                lines.append(
                    f"| {w['task']} | {w['horizon']} | {name} | "
                    f"{_fmt(w.get(name + '_cold_over_warm'), '.1f')} | "
                    f"{_fmt(w.get(name + '_case_cold_over_warm'), '.1f')} |")
            if w["cold_admm"]["status"] != "converged":
                lines.append(
                    f"\nThe cold solve of the shifted {w['task']} (N = "
                    f"{w['horizon']}) did not converge "
                    f"({w['cold_admm']['status']}, "
                    f"{w['cold_admm']['iterations']} iterations): its "
                    "ratio is against an unfinished solve.")
    reach = section.get("reaching")
    if reach:
        lines += ["", f"## Peer check: {reach['task']}", "",
                  "| N | Crocoddyl actuation | joint damping | ours "
                  "(backend) | ours [s] | ours it | Crocoddyl [s] | "
                  "Crocoddyl it | cost difference | ours / Crocoddyl | "
                  "ours at our defaults / Crocoddyl |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in reach["cases"]:
            # (Rows saved before the actuation label: the damped one.)
            gap = (r["ours_cost"] - r["crocoddyl_cost"]
                   if "crocoddyl_cost" in r else None)
            lines.append(
                f"| {r['horizon']} | "
                f"{r.get('crocoddyl_actuation', 'python')} | "
                f"{'yes' if r.get('joint_damping', True) else 'no'} | "
                f"{r.get('ours_backend', 'drake_autodiff')} | "
                f"{_fmt(r['ours_time_s'], '.4f')} | "
                f"{r['ours_iterations']} | "
                f"{_fmt(r.get('crocoddyl_time_s'), '.4f')} | "
                f"{r.get('crocoddyl_iterations', '-')} | "
                f"{_fmt(gap, '.1e')} | "
                f"{_fmt(r.get('ours_over_crocoddyl_time'), '.2f')} | "
                f"{_fmt(r.get('ours_default_over_crocoddyl_time'), '.2f')}"
                " |")
        lines.append("\nThe comparison at Crocoddyl's best is the C++ "
                     "row (ours with Crocoddyl's first regularization and "
                     "threshold, `ours_settings: crocoddyl`; the last "
                     "column ours at our defaults); the Python row "
                     "carries a Python actuation callback on Crocoddyl's "
                     "side (joint damping). Iterations count "
                     "linearizations on both sides.")
        if not reach["crocoddyl"]:
            lines.append("\nCrocoddyl is not installed (pip install "
                         "'drake-softcto[bench]').")
    return "\n".join(lines) + "\n"


def plot(section: dict, path: Path) -> Path:
    """Log-log time to accuracy against horizon (the circle, else the
    first task that ran); hollow: the solve time of a run that never
    reached the accuracy (a lower bound)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = [c["task"] for c in section["cases"]]
    if not tasks:
        raise ValueError("no case ran: nothing to plot")
    task = "circle" if "circle" in tasks else tasks[0]
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for solver in sorted({c["solver"] for c in section["cases"]}):
        rows = sorted((c["horizon"], c["time_to_accuracy_s"]
                       if c.get("reached_accuracy") else c["solve_time_s"],
                       bool(c.get("reached_accuracy")))
                      for c in section["cases"]
                      if c["solver"] == solver and c["task"] == task)
        if not rows:
            continue
        n, t, _ = zip(*rows, strict=True)
        slope = section["scaling_exponent"].get(solver)
        line, = ax.loglog(n, t, "-", label=solver + (
            f" (slope {slope:.2f}, accurate runs)" if slope is not None
            else " (no slope: < 2 accurate runs)"))
        for ni, ti, oi in rows:
            ax.loglog(ni, ti, "o", color=line.get_color(),
                      markerfacecolor=line.get_color() if oi else "none")
    ax.set_xlabel("horizon N")
    ax.set_ylabel("time to accuracy [s]")
    ax.set_title(f"{task} (hollow: never accurate, solve time)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_convergence(section: dict, folder: Path) -> list[Path]:
    """Per case, cost gap to the case's best and max violation against
    wall time for every solver (from the traces), the accuracy bounds
    dashed; one ``convergence_<case>_n<N>.png`` each."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for task, horizon in sorted({(c["task"], c["horizon"])
                                 for c in section["cases"]}):
        group = [c for c in section["cases"]
                 if c["task"] == task and c["horizon"] == horizon]
        best = group[0].get("best_cost", math.nan)
        fig, (top, bottom) = plt.subplots(2, 1, figsize=(6, 5.5),
                                          sharex=True)
        for c in group:
            tr = c.get("trace") or {}
            if not tr.get("time"):
                continue
            t = np.maximum(np.asarray(tr["time"]), 1e-3)
            # (Saved results hold null for non-finite values.)
            cost = np.array(tr["cost"], dtype=float)
            violation = np.array(tr["max_violation"], dtype=float)
            gap = np.abs(cost - best)
            scale = max(abs(best), ACCURACY_COST_ABSOLUTE / (
                ACCURACY_COST_RELATIVE)) if math.isfinite(best) else 1.0
            line, = top.loglog(t, np.maximum(gap / scale, 1e-12), "-",
                               label=c["solver"])
            bottom.loglog(t, np.maximum(violation, 1e-14), "-",
                          color=line.get_color())
            tta = c.get("time_to_accuracy_s")
            if tta is not None:
                top.axvline(tta, color=line.get_color(), ls=":", lw=1)
        top.axhline(ACCURACY_COST_RELATIVE, color="k", ls="--", lw=0.8)
        bottom.axhline(ACCURACY_VIOLATION, color="k", ls="--", lw=0.8)
        top.set_ylabel("|J - J_best| / |J_best|")
        bottom.set_ylabel("max violation")
        bottom.set_xlabel("wall time [s]")
        top.set_title(f"{task}, N = {horizon} (dotted: time to accuracy)")
        top.legend(fontsize=8)
        for ax in (top, bottom):
            ax.grid(alpha=0.3, which="both")
        fig.tight_layout()
        path = Path(folder) / f"convergence_{task}_n{horizon}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths
