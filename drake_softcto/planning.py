"""Plan a task: the library entry point behind ``softcto plan``.

    from drake_softcto.planning import plan
    from drake_softcto.problem.config import load_config

    result = plan(load_config(text="task: {path: eight}"))
    print(result.status, result.summary()["normal_force_rmse_N"])

:func:`plan` builds the :class:`~.paper.problem.SoftContactProblem`, solves
it with DDP-ADMM (or, with ``solver="ipopt"``/``"snopt"``, through
Drake's ``MathematicalProgram``), and returns a :class:`PlanResult` with
the trajectory, the solver's traces and the measured quality.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from drake_softcto.paper import layout as L
from drake_softcto.paper.problem import SoftContactProblem
from drake_softcto.problem import config as cfg
from drake_softcto.problem.feasibility import sliding_window
from drake_softcto.provenance import package_version
from drake_softcto.solvers.admm import ADMMOptions, ADMMSolver
from drake_softcto.solvers.crocoddyl_solvers import (
    SOLVER_NAMES as CROCODDYL_SOLVERS,
)
from drake_softcto.solvers.evaluation import evaluate_solution
from drake_softcto.solvers.kkt import (
    KKTReport,
    KKTTolerances,
    kkt_report,
    supports_kkt,
)
from drake_softcto.welded.problem import WeldedSoftContactProblem

SCHEMA_VERSION = 1
#: ``sqp``: Gauss-Newton SQP with Clarabel QPs, ``sqp_osqp`` with OSQP
#: (:mod:`~drake_softcto.solvers.sqp`); ``boxfddp``, ``csqp``: Crocoddyl
#: and mim-solvers (:mod:`~drake_softcto.solvers.crocoddyl_solvers`).
SQP_SOLVERS = ("sqp", "sqp_osqp")
SOLVERS = ("admm", *SQP_SOLVERS, "ipopt", "snopt", *CROCODDYL_SOLVERS)


@dataclass
class PlanResult:
    """A plan and how it was obtained."""

    config: cfg.Config
    solver: str
    status: str
    message: str
    x_trj: np.ndarray
    u_trj: np.ndarray
    times: np.ndarray
    iterations: int
    ddp_iterations: int
    solve_time: float
    cost: float
    primal_residual: float
    dual_residual: float
    max_constraint_violation: float
    violations: dict
    metrics: dict
    reference: object
    trace: dict = field(default_factory=dict)
    stopping_rule: str = ""
    ddp_statuses: dict = field(default_factory=dict)
    active_constraints: dict = field(default_factory=dict)
    limits: dict = field(default_factory=dict)
    #: The trajectory in the planner's own layout (``model.kind``);
    #: ``x_trj``/``u_trj`` are always the paper's 29 states/13 inputs.
    model_x: np.ndarray | None = None
    model_u: np.ndarray | None = None
    #: The ADMM's splitting at its last iteration (a dual warm start).
    duals: object = None
    #: The KKT judge's report of the returned plan (every solver's).
    kkt: KKTReport | None = None
    #: The DDP feedback gains of the last DDP solve (N, nu, nx) in the
    #: planner's layout (ADMM), for executing the plan with them.
    feedback_gains: np.ndarray | None = None
    #: IPOPT's or SNOPT's own output (``<solver>.log`` beside the plan).
    solver_log: str = ""

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    def summary(self) -> dict:
        """The ``summary.json`` content (schema version 1)."""
        return {
            "schema_version": SCHEMA_VERSION,
            "drake_version": package_version("drake"),
            "config": cfg.config_to_dict(self.config),
            "task": self.config.task.path,
            "solver": self.solver,
            "status": self.status,
            "message": self.message,
            "stopping_rule": self.stopping_rule,
            "iterations": int(self.iterations),
            "ddp_iterations": int(self.ddp_iterations),
            "ddp_statuses": dict(self.ddp_statuses),
            "active_constraints": dict(self.active_constraints),
            "solve_time_s": float(self.solve_time),
            "cost": float(self.cost),
            "primal_residual": float(self.primal_residual),
            "dual_residual": float(self.dual_residual),
            "max_constraint_violation": float(self.max_constraint_violation),
            "constraint_violations": {k: float(v)
                                      for k, v in self.violations.items()},
            "normal_force_rmse_N": self.metrics["normal_force_rmse_N"],
            "path_rmse_m": self.metrics["path_rmse_m"],
            "max_normal_force_N": self.metrics["max_normal_force_N"],
            "min_normal_force_N": self.metrics["min_normal_force_N"],
            **({"chatter": {
                "tip_speed": self.metrics["tip_speed_chatter"],
                "rolling": self.metrics["rolling_chatter"]}}
               if "tip_speed_chatter" in self.metrics else {}),
            "horizon": int(self.config.solver.horizon),
            "dt": float(self.config.solver.dt),
            "model": self.config.model.kind,
            "kkt": self.kkt.as_dict() if self.kkt is not None else None,
            **({"surface": {k: v for k, v in self.metrics.items()
                            if k in SURFACE_METRICS}}
               if "tool_axis_max_angle_deg" in self.metrics else {}),
        }


#: The plan's metrics on a curved surface (``summary.json``'s
#: ``surface``; :func:`~drake_softcto.welded.problem.surface_metrics`).
SURFACE_METRICS = ("path_max_error_on_surface_m", "tool_axis_max_angle_deg",
                   "max_depth_error_m")


def make_problem(config: cfg.Config, workers: int | None = None):
    """The planning problem of ``config.model.kind``."""
    if config.model.kind == "welded":
        return WeldedSoftContactProblem(config, workers)
    return SoftContactProblem(config, workers)


def admm_options(config: cfg.Config) -> ADMMOptions:
    s = config.solver
    return ADMMOptions(
        max_iterations=s.max_iterations, ddp_iterations=s.ddp_iterations,
        ddp_tolerance=s.ddp_tolerance,
        absolute_tolerance=s.absolute_tolerance,
        relative_tolerance=s.relative_tolerance,
        coupling_tolerance=s.coupling_tolerance,
        violation_tolerance=s.violation_tolerance, rho=s.rho,
        coupling_penalty=s.coupling_penalty,
        residual_balancing=s.residual_balancing,
        balancing_ratio=s.balancing_ratio,
        balancing_hold=s.balancing_hold, time_limit=s.time_limit,
        second_order=s.second_order, polish=s.polish,
        polish_iterations=s.polish_iterations, kkt=kkt_tolerances(config))


def kkt_tolerances(config: cfg.Config) -> KKTTolerances:
    """The KKT judge's tolerances of ``config`` (``solver.kkt_*``)."""
    s = config.solver
    return KKTTolerances(stationarity=s.kkt_stationarity_tolerance,
                         feasibility=s.kkt_feasibility_tolerance,
                         complementarity=s.kkt_complementarity_tolerance)


def transcription_options(config: cfg.Config):
    """IPOPT/SNOPT settings matched to the ADMM's (see
    :mod:`drake_softcto.solvers.mathematical_program`)."""
    from drake_softcto.solvers.mathematical_program import (
        TranscriptionOptions,
    )

    s = config.solver
    return TranscriptionOptions(
        max_iterations=s.nlp_max_iterations, time_limit=s.time_limit,
        optimality_tolerance=s.relative_tolerance,
        feasibility_tolerance=1e-2 * s.coupling_tolerance)


def sqp_options(config: cfg.Config, solver: str = "sqp"):
    """The SQP's settings: the config's iteration and time caps
    (``solver.nlp_max_iterations``, ``time_limit``) and KKT judge."""
    from drake_softcto.solvers.sqp import SQPOptions

    s = config.solver
    return SQPOptions(qp_solver="osqp" if solver == "sqp_osqp"
                      else "clarabel", max_iterations=s.nlp_max_iterations,
                      time_limit=s.time_limit, kkt=kkt_tolerances(config))


def peer_options(config: cfg.Config):
    """BoxFDDP's and CSQP's caps (``solver.nlp_max_iterations``,
    ``time_limit``); their stopping tests their own."""
    from drake_softcto.solvers.crocoddyl_solvers import PeerOptions

    s = config.solver
    return PeerOptions(max_iterations=s.nlp_max_iterations,
                       time_limit=s.time_limit)


def plan(config: cfg.Config, solver: str = "admm", callback=None,
         problem: SoftContactProblem | None = None,
         warm_start: tuple[np.ndarray, np.ndarray] | None = None,
         on_iterate=None, duals=None, warn=None) -> PlanResult:
    """Solve the task of ``config`` (module docstring).

    ``warm_start = (x_trj, u_trj)`` (e.g. a saved plan's, same task and
    horizon) replaces the configured initial guess: started at another
    solver's answer, IPOPT or SNOPT certifies it (or finds a lower
    cost). ``on_iterate(elapsed, x, u)``: every iterate the solver
    reports, and the returned one (the benchmark's traces). ``duals``
    (ADMM only): a previous plan's :attr:`PlanResult.duals`, shifted to
    this problem, as the dual side of a warm start. ``warn(message)``,
    if given, hears before the solve when the limits leave no sliding
    normal force at the path's speed (:mod:`drake_softcto.problem.
    feasibility`).
    """
    if solver not in SOLVERS:
        raise ValueError(f"--solver must be one of {', '.join(SOLVERS)} "
                         f"(got {solver!r})")
    own = problem is None
    problem = problem or make_problem(config)
    window = sliding_window(config, problem.reference)
    if window.empty and warn is not None:
        warn(window.message())
    try:
        if warm_start is not None:
            x_init, u_init = check_warm_start(problem, *warm_start)
        else:
            x_init, u_init = problem.initial_guess()
        if solver == "admm":
            result = ADMMSolver(problem, admm_options(config)).solve(
                u_init, x_init, callback=callback, initial_is_rollout=False,
                on_iterate=on_iterate, duals=duals)
            trace = dataclasses.asdict(result.trace)
        elif solver in SQP_SOLVERS:
            from drake_softcto.solvers.sqp import solve_sqp

            result = solve_sqp(problem, x_init, u_init,
                               sqp_options(config, solver),
                               callback=callback, on_iterate=on_iterate)
            trace = result.trace
        elif solver in CROCODDYL_SOLVERS:
            from drake_softcto.solvers.crocoddyl_solvers import (
                solve_with_crocoddyl,
            )

            result = solve_with_crocoddyl(
                problem, solver, x_init, u_init, peer_options(config),
                callback=callback, on_iterate=on_iterate)
            trace = result.trace
        else:
            from drake_softcto.solvers.mathematical_program import (
                solve_with_mathematical_program,
            )

            result = solve_with_mathematical_program(
                problem, solver, x_init, u_init, callback=callback,
                options=transcription_options(config), on_iterate=on_iterate)
            trace = result.trace
        x, u = result.x_trj, result.u_trj
        if x is None:
            x, u = x_init, u_init
        quality = evaluate_solution(problem, x, u)
        status, message = result.status, result.message
        kkt = getattr(result, "kkt", None)
        if kkt is None and supports_kkt(problem):
            kkt = kkt_report(problem, x, u, kkt_tolerances(config))
        if status == "converged" and kkt is not None and not kkt.passed:
            # One judge for every solver: its own test is not enough.
            status = "not_certified"
            message += ("; the KKT judge refused the iterate: "
                        + "; ".join(kkt.failures()))
        if window.empty and status != "converged":
            message += f"; {window.message()}"
        metrics = problem.metrics(x, u)
        if "tip_speed_chatter" in metrics and status != "converged":
            line = problem.chatter_message(metrics["tip_speed_chatter"],
                                           metrics["rolling_chatter"])
            if line is not None:
                message += f"; {line}"
        model_x, model_u = x, u
        if hasattr(problem, "to_paper_layout"):
            # Every consumer of a plan reads the paper's layout.
            x, u = problem.to_paper_layout(x, u)
        return PlanResult(
            config, solver, status, message, x, u,
            problem.reference.times, result.iterations,
            getattr(result, "ddp_iterations", 0), result.solve_time,
            quality.cost, result.primal_residual, result.dual_residual,
            quality.max_constraint_violation, quality.violations,
            metrics, problem.reference, trace,
            getattr(result, "stopping_rule", "") or result.status,
            getattr(result, "ddp_statuses", {}),
            problem.sets.active_counts(x, u), problem.sets.limits(),
            model_x, model_u, getattr(result, "duals", None), kkt,
            getattr(result, "feedback_gains", None),
            getattr(result, "log", ""))
    finally:
        if own:
            problem.close()


def _state_component(problem, i: int) -> tuple[str, str]:
    """Name and unit of state ``i`` of ``problem``'s layout (the welded
    model's ``[q, qdot, F]``, else the paper's 29 states)."""
    if problem.nx == 17:
        kind, j = divmod(i, 7) if i < 14 else (2, i - 14)
        return ((f"q{j + 1}", "rad"), (f"qdot{j + 1}", "rad/s"),
                ("F_" + "xyz"[j], "N"))[kind]
    name = L.STATE_NAMES[i]
    base = name.split("_")[0]
    if name.startswith("F_"):
        return name, "N"
    linear = base in ("x", "y", "z", "xdot", "ydot", "zdot")
    unit = ("m" if linear else "rad") + ("/s" if "dot" in base else "")
    return name, unit


def check_warm_start(problem: SoftContactProblem, x_trj: np.ndarray,
                     u_trj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A warm start's arrays, checked against the problem's shapes and
    initial state (``ValueError`` naming what differs)."""
    x_trj = np.asarray(x_trj, dtype=float)
    u_trj = np.asarray(u_trj, dtype=float)
    n = problem.horizon
    if x_trj.shape != (n + 1, problem.nx) or u_trj.shape != (n,
                                                             problem.nu):
        raise ValueError(
            f"--warm-start: the plan has states {x_trj.shape} and inputs "
            f"{u_trj.shape}, the problem needs ({n + 1}, {problem.nx}) and "
            f"({n}, {problem.nu}) (same task.path, horizon and duration)")
    differences = np.abs(x_trj[0] - problem.x0)
    i = int(np.argmax(differences))
    if differences[i] > 1e-6:
        name, unit = _state_component(problem, i)
        raise ValueError(
            f"--warm-start: the plan starts away from this problem's "
            f"initial state: its {name} differs by {differences[i]:.2g} "
            f"{unit} (a plan of another task or config)")
    return x_trj, u_trj
