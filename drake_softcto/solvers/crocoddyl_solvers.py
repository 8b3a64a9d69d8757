"""Crocoddyl's BoxFDDP and mim-solvers' CSQP on the project's problems
(peers of the DDP-ADMM on the same soft-contact problem; no robot
knowledge here).

The problem becomes a ``crocoddyl.ShootingProblem`` of per-knot action
models (:class:`KnotActionModel`, Crocoddyl's model/data split), so that
every solver pays the same model:

* ``calc(data, x, u)`` at knot ``k``: ``problem.knot_terms(x, u, k)``,
  the step ``x_next``, the knot's cost term and its path rows (the
  problem's own per-knot code: one compiled step, then the cost and the
  rows in numpy); the terminal model ``knot_terms(x, None, N)``;
* ``calcDiff``: the derivatives of one batch ``problem.calc_diff(X, U)``
  (``F_x``, ``F_u``, the Gauss-Newton ``l_xx``, ``l_uu``, ``l_ux``, the
  path rows' Jacobians) of the trajectory the last ``calc`` sweep
  visited, shared by the knots (``_Sweep``); a knot whose ``(x, u)`` is
  not that sweep's raises (never met: both solvers call ``calcDiff`` on
  the iterate they last evaluated).

Constraints (``g_lb <= g(x, u) <= g_ub`` per knot, CSQP only): the
state boxes of ``variable_bounds()`` (knots 1..N), the input boxes, and
the path rows of ``path_constraint_bounds()`` split by the problem's
``jacobian_structure()``: rows that read only the next state (the
contact rows) are put at the knot of that state (1..N), rows that read
the interval's start and input (the wrench) at the interval's knot.
BoxFDDP takes the input boxes as its control limits and nothing else:
on a case where another set binds, its answer is infeasible by
construction (the judge says so).

Stopping tests, each solver's own: BoxFDDP ``th_stop`` on its expected
improvement (``stop_tolerance``); CSQP ``termination_tolerance`` on its
KKT residual (the inf-norm of the Lagrangian's gradient, the gaps and
the constraint violation), its QP (an ADMM) to ``eps_abs``/``eps_rel``;
its line search mim-solvers' default (a filter of size 1; a full filter
memory was measured: better on the force-cap case, not certified
either, ``docs/results/benchmark.md``).
``status``: ``converged`` when the solver's own test passed,
``max_iterations`` at the iteration cap, ``time_limit`` (CSQP's
``max_solve_time``; BoxFDDP is stopped between iterations by its
callback's clock: Crocoddyl callbacks cannot stop a solve, so the cap
is the iteration cap there), ``numerical_failure`` when it stopped
otherwise (e.g. the regularization at its maximum). The caller's KKT
judge decides whether "converged" is certified.

Crocoddyl must be imported before mim-solvers (its library path; the
other order fails to load ``libboost_atomic``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from drake_softcto.solvers.evaluation import SolveResult

SOLVER_NAMES = ("boxfddp", "csqp")


@dataclass
class PeerOptions:
    max_iterations: int = 500
    time_limit: float = 600.0
    #: BoxFDDP ``th_stop`` (expected improvement).
    stop_tolerance: float = 1e-9
    #: CSQP ``termination_tolerance`` (its KKT residual, inf-norm).
    kkt_tolerance: float = 1e-6
    #: CSQP's QP (an ADMM): tolerances and iteration cap.
    qp_tolerance: float = 1e-8
    qp_iterations: int = 1000


@dataclass
class PeerResult(SolveResult):
    """What a peer solve returned."""

    trace: dict = field(default_factory=dict)
    solver: str = ""
    #: Wall time inside the model's calc/calcDiff (the problem's code).
    model_time: float = 0.0


def linearizations(solver, max_iterations: int) -> int:
    """Iterations a Crocoddyl or mim-solvers solver did: ``solver.iter``
    is the 0-based index of the last one (they stop inside the loop, FDDP
    after that iteration's step), so ``iter + 1`` unless the loop ran
    out."""
    return min(int(solver.iter) + 1, int(max_iterations))


class _TimeCapReached(Exception):
    """Raised by the iteration callback past the time cap (it stops a
    Crocoddyl solve between iterations)."""


class _Sweep:
    """The trajectory the last ``calc`` calls visited, and the batch
    derivatives of it (computed at the first ``calcDiff`` after a
    change)."""

    def __init__(self, problem):
        n = problem.horizon
        self.problem = problem
        self.X = np.zeros((n + 1, problem.nx))
        self.U = np.zeros((n, problem.nu))
        self.diff = None
        self.model_time = 0.0

    def visit(self, k: int, x: np.ndarray, u: np.ndarray | None) -> None:
        self.X[k] = x
        if u is not None:
            self.U[k] = u
        self.diff = None

    def derivatives(self, k: int, x: np.ndarray, u: np.ndarray | None):
        if not (np.array_equal(self.X[k], x) and (
                u is None or np.array_equal(self.U[k], u))):
            raise RuntimeError(f"calcDiff at knot {k} away from the last "
                               "calc sweep")
        if self.diff is None:
            model, _, (c_x, c_u) = self.problem.calc_diff(self.X, self.U)
            s = np.asarray(self.problem.path_scale, dtype=float)
            self.diff = (model, c_x * s[None, :, None],
                         c_u * s[None, :, None])
        return self.diff


class _Rows:
    """Which constraint rows a knot holds (module docstring)."""

    def __init__(self, problem, k: int, with_constraints: bool):
        n = problem.horizon
        self.k, self.terminal = k, k == n
        x_lo, x_up, u_lo, u_up = (np.asarray(b, dtype=float)
                                  for b in problem.variable_bounds())
        p_lo, p_up = (np.asarray(b, dtype=float)
                      for b in problem.path_constraint_bounds())
        _, _, g_x, g_start, g_u = problem.jacobian_structure()
        step = np.asarray(g_start).any(axis=1) | np.asarray(g_u).any(axis=1)
        if np.any(step & np.asarray(g_x).any(axis=1)):
            raise ValueError("a path row reads both the next state and the "
                             "interval's start: no per-knot layout")
        empty = np.zeros(0, dtype=int)
        self.x_sel = self.u_sel = self.p_state = self.p_step = empty
        if with_constraints:
            if k >= 1:
                self.x_sel = np.flatnonzero(np.isfinite(x_lo[k])
                                            | np.isfinite(x_up[k]))
                self.p_state = np.flatnonzero(~step & (
                    np.isfinite(p_lo) | np.isfinite(p_up)))
            if not self.terminal:
                self.u_sel = np.flatnonzero(np.isfinite(u_lo[k])
                                            | np.isfinite(u_up[k]))
                self.p_step = np.flatnonzero(step & (
                    np.isfinite(p_lo) | np.isfinite(p_up)))
        x_b = (x_lo[min(k, n)], x_up[min(k, n)])
        u_b = (u_lo[min(k, n - 1)], u_up[min(k, n - 1)])
        self.lower = np.concatenate([x_b[0][self.x_sel], u_b[0][self.u_sel],
                                     p_lo[self.p_state], p_lo[self.p_step]])
        self.upper = np.concatenate([x_b[1][self.x_sel], u_b[1][self.u_sel],
                                     p_up[self.p_state], p_up[self.p_step]])
        self.u_bounds = u_b

    @property
    def size(self) -> int:
        return self.lower.size

    def values(self, x, u, g_path) -> np.ndarray:
        parts = [x[self.x_sel], g_path[self.p_state], g_path[self.p_step]]
        if u is not None:
            parts.insert(1, u[self.u_sel])
        return np.concatenate(parts)

    def jacobians(self, nx: int, nu: int, c_x: np.ndarray,
                  c_u: np.ndarray | None) -> tuple:
        G_x = np.zeros((self.size, nx))
        G_u = np.zeros((self.size, nu))
        a = self.x_sel.size
        G_x[np.arange(a), self.x_sel] = 1.0
        b = a + self.u_sel.size
        G_u[np.arange(a, b), self.u_sel] = 1.0
        c = b + self.p_state.size
        G_x[b:c] = c_x[self.p_state]
        G_x[c:] = c_x[self.p_step]
        if c_u is not None:
            G_u[c:] = c_u[self.p_step]
        return G_x, G_u


def _action_model_class():
    import crocoddyl

    class KnotActionModel(crocoddyl.ActionModelAbstract):
        """Knot ``k`` of ``problem`` (module docstring); ``k = N``: the
        terminal model."""

        def __init__(self, problem, k: int, sweep: _Sweep,
                     constraints: bool, control_limits: bool):
            rows = _Rows(problem, k, constraints)
            nu = problem.nu
            crocoddyl.ActionModelAbstract.__init__(
                self, crocoddyl.StateVector(problem.nx), nu, 1, rows.size,
                0)
            self.problem, self.k, self.sweep, self.rows = (problem, k,
                                                           sweep, rows)
            self.terminal = k == problem.horizon
            if rows.size:
                self.g_lb, self.g_ub = rows.lower, rows.upper
            if control_limits and not self.terminal:
                self.u_lb, self.u_ub = rows.u_bounds

        def calc(self, data, x, u=None):
            start = time.perf_counter()
            x = np.asarray(x)
            u = None if self.terminal or u is None else np.asarray(u)
            t = self.problem.knot_terms(x, u, self.k)
            self.sweep.visit(self.k, x, u)
            data.cost = t["cost"]
            if not self.terminal:
                data.xnext[:] = t["x_next"]
            if self.rows.size:
                data.g[:] = self.rows.values(x, u, t["g"])
            self.sweep.model_time += time.perf_counter() - start

        def calcDiff(self, data, x, u=None):  # noqa: N802 (Crocoddyl's)
            start = time.perf_counter()
            x = np.asarray(x)
            u = None if self.terminal or u is None else np.asarray(u)
            model, c_x, c_u = self.sweep.derivatives(self.k, x, u)
            k = self.k
            data.Lx[:] = model.l_x[k]
            data.Lxx[:, :] = model.l_xx[k]
            if not self.terminal:
                data.Fx[:, :] = model.F_x[k]
                data.Fu[:, :] = model.F_u[k]
                data.Lu[:] = model.l_u[k]
                data.Luu[:, :] = model.l_uu[k]
                data.Lxu[:, :] = model.l_ux[k].T
            if self.rows.size:
                G_x, G_u = self.rows.jacobians(
                    self.problem.nx, self.problem.nu, c_x[k],
                    None if self.terminal else c_u[k])
                data.Gx[:, :] = G_x
                if not self.terminal:
                    data.Gu[:, :] = G_u
            self.sweep.model_time += time.perf_counter() - start

    return KnotActionModel


def shooting_problem(problem, constraints: bool, control_limits: bool
                     ) -> tuple:
    """``(crocoddyl.ShootingProblem, sweep)`` of ``problem``."""
    import crocoddyl

    Model = _action_model_class()
    sweep = _Sweep(problem)
    n = problem.horizon
    running = [Model(problem, k, sweep, constraints, control_limits)
               for k in range(n)]
    terminal = Model(problem, n, sweep, constraints, control_limits)
    shooting = crocoddyl.ShootingProblem(np.asarray(problem.x0, dtype=float),
                                         running, terminal)
    # Keep the Python models alive as long as the problem.
    shooting._softcto_models = (running, terminal)
    return shooting, sweep


def solve_with_crocoddyl(problem, solver: str, x_init: np.ndarray,
                         u_init: np.ndarray,
                         options: PeerOptions | None = None,
                         callback: Callable | None = None,
                         on_iterate: Callable | None = None) -> PeerResult:
    """``problem`` solved by BoxFDDP or CSQP from ``(x_init, u_init)``
    (module docstring). ``callback(iteration, cost, violation,
    elapsed)`` and ``on_iterate(elapsed, x, u)`` as in :func:`~drake_
    softcto.solvers.mathematical_program.
    solve_with_mathematical_program`."""
    if solver not in SOLVER_NAMES:
        raise ValueError(f"solver must be one of {', '.join(SOLVER_NAMES)} "
                         f"(got {solver!r})")
    import crocoddyl

    o = options or PeerOptions()
    csqp = solver == "csqp"
    if csqp:
        import mim_solvers

        base = mim_solvers.CallbackAbstract
    else:
        base = crocoddyl.CallbackAbstract
    shooting, sweep = shooting_problem(problem, constraints=csqp,
                                       control_limits=not csqp)
    if csqp:
        s = mim_solvers.SolverCSQP(shooting)
        s.termination_tolerance = o.kkt_tolerance
        s.eps_abs = s.eps_rel = o.qp_tolerance
        s.max_qp_iters = int(o.qp_iterations)
        s.max_solve_time = float(o.time_limit)
    else:
        s = crocoddyl.SolverBoxFDDP(shooting)
        s.th_stop = o.stop_tolerance
    trace = {"cost": [], "primal_residual": [], "time": []}
    start = time.perf_counter()

    class Recorder(base):
        def __init__(self):
            base.__init__(self)

        def __call__(self, solver_, solver_type=None):
            now = time.perf_counter() - start
            x = np.array(solver_.xs)
            u = np.array(solver_.us)
            trace["cost"].append(float(solver_.cost))
            trace["primal_residual"].append(float(
                getattr(solver_, "constraint_norm", 0.0) or 0.0)
                + float(solver_.gap_norm if csqp else solver_.ffeas))
            trace["time"].append(now)
            if on_iterate is not None:
                on_iterate(now, x, u)
            if callback is not None:
                callback(len(trace["cost"]), float(solver_.cost),
                         math.nan, now)
            if now > o.time_limit:
                raise _TimeCapReached

    s.setCallbacks([Recorder()])
    xs = [np.asarray(v, dtype=float) for v in x_init]
    us = [np.asarray(v, dtype=float) for v in u_init]
    failure, capped = None, False
    try:
        ok = bool(s.solve(xs, us, int(o.max_iterations), False))
    except _TimeCapReached:
        ok, capped = False, True
    except RuntimeError as error:  # raised through the solver
        ok, failure = False, str(error).strip().splitlines()[0]
    solve_time = time.perf_counter() - start
    x, u = np.array(s.xs), np.array(s.us)
    last = int(s.iter)
    iterations = linearizations(s, o.max_iterations)
    if ok:
        status, message = "converged", (
            f"{solver}: its own stopping test passed")
    elif failure is not None:
        status, message = "numerical_failure", f"{solver} failed: {failure}"
    elif capped or (csqp and s.max_solve_time_reached):
        status, message = "time_limit", (f"{solver}: stopped at the "
                                         f"{o.time_limit:g} s cap")
    elif last >= o.max_iterations - 1:
        status, message = "max_iterations", (
            f"{solver}: {o.max_iterations} iterations")
    else:
        status, message = "numerical_failure", (
            f"{solver} stopped at iteration {iterations} without passing "
            "its test (regularization at its maximum or no step found)")
    if on_iterate is not None:
        on_iterate(solve_time, x, u)
    primal = (float(s.constraint_norm) + float(s.gap_norm) if csqp
              else float(s.ffeas))
    dual = float(s.KKT) if csqp else float(abs(s.stoppingCriteria()))
    message += (f"; {sweep.model_time:.2f} s of {solve_time:.2f} s in the "
                "model's calc/calcDiff")
    return PeerResult(x, u, status, message, iterations, solve_time,
                      float(s.cost), primal, dual, trace, solver,
                      sweep.model_time)
