"""A Gauss-Newton SQP whose QPs are solved through Drake's
``MathematicalProgram`` (Clarabel or OSQP, both in the Drake wheel); no
robot knowledge here.

Multiple shooting on the transcription protocol of :mod:`.kkt`: the
iterate is ``(x, u)`` with ``x[0] = x0`` and the other states free. Per
iteration, from one linearization (``evaluate_block(x, u, 0)``: the
steps, their Jacobians and the path rows; ``calc_diff``: the cost's
gradient and Gauss-Newton Hessian), the QP in the step ``(dx, du)``,
written in the problem's units (``variable_scale()``, ``path_scale``):

    min  sum_k 1/2 [dx; du]_k' [l_xx l_xu; l_ux l_uu]_k [dx; du]_k
             + l_x[k] dx_k + l_u[k] du_k  (+ the terminal knot's terms)
             + mu/2 |du / u_unit|^2
    s.t. dx_0 = 0,  dx_{k+1} = F_x dx_k + F_u du_k + (F(x_k, u_k) - x_{k+1})
         the boxes of variable_bounds() on x + dx and u + du,
         lower <= g_k + g_x dx_{k+1} + g_x_start dx_k + g_u du_k <= upper,

one sparse linear equality (the dynamics), one sparse linear constraint
(the path rows; when that QP fails, e.g. a linearization far from the
solution with no feasible step, again elastic: a slack on each row at
the prices ``elastic_penalties`` per unit, SNOPT's elastic mode; a price
of 1e4 made both QP solvers fail numerically on the wrench case), one
bounding box, a quadratic cost per knot; built
afresh each iteration (a few ms) and solved by Clarabel (an interior
point method, default) or OSQP (ADMM, ``eps`` 1e-7 and polishing).

Globalization (``line_search``), backtracking by halves down to
``min_step``, a refused full step first corrected once by the same QP
with the constraints' values at the trial point (a second-order
correction, ``second_order_correction``; Nocedal and Wright, Sec. 18.3;
the stiff contact's defects are the Maratos effect's curvature):

* ``filter`` (default): Waechter and Biegler's filter on (cost, ``V``),
  ``V`` the l1 norm of every constraint's violation in its unit
  (defects, boxes, path rows): a trial is accepted when, against every
  filter entry and the current point, it lowers ``V`` or the cost by a
  margin; while nearly feasible (``V <= switching_violation``) and the
  QP promises a cost decrease, the Armijo decrease of the cost is
  required instead (an f-type step); other accepted steps enter the
  filter; ``V`` is capped at 1e4 times its start;
* ``merit``: the l1 merit ``phi = J + nu V`` with ``nu >= 2 max
  |lambda|`` of the QP's multipliers, Armijo on ``D = grad J . p - nu
  V`` (Nocedal and Wright, Thm. 18.2). Measured on the circle (N = 50,
  from ``hold``): the stiff contact's defects at a full step are so
  large against ``nu`` that steps of 1e-3 were taken for 80 iterations
  (cost 2434 -> 2378; the filter converged, 230 iterations).

``rollout_restoration`` (off by default) replaces the states by the
inputs' rollout after a step when the filter accepts it; on the wrench
case (N = 20) it left the iterate at violation 0.57 after 150 iterations
against 0.05 without it (neither converged).

A step below 0.1 raises a proximal regularization ``mu/2 |(dx,
du)|^2`` tenfold (Levenberg-Marquardt), a step of 0.5 or more lowers it.

Stopping conditions (``status``):

* ``converged``: the iterate passes the KKT judge (:mod:`.kkt`, the
  same test as the DDP-ADMM's; checked whenever the largest violation
  is within the judge's feasibility tolerance);
* ``max_iterations`` / ``time_limit``: the caps of :class:`SQPOptions`;
* ``numerical_failure``: the QP solver failed, or the line search
  reached ``min_step`` without the Armijo decrease (a stalled
  iterate), or the step went non-finite.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from drake_softcto.solvers.evaluation import SolveResult
from drake_softcto.solvers.kkt import KKTReport, KKTTolerances, kkt_report

QP_SOLVERS = ("clarabel", "osqp")


@dataclass
class SQPOptions:
    qp_solver: str = "clarabel"
    max_iterations: int = 300
    time_limit: float = 600.0
    #: Proximal regularization ``mu/2 |(dx, du)|^2`` of the QP (the
    #: variables' units): its least value, its growth (x10 after a step
    #: below ``step_to_raise``, /10 after a step of 0.5 or more), its cap.
    regularization: float = 1e-8
    regularization_factor: float = 10.0
    step_to_raise: float = 0.1
    max_regularization: float = 1e8
    #: ``merit`` (l1 merit, Armijo) or ``filter`` (module docstring).
    line_search: str = "filter"
    armijo: float = 1e-4
    #: The filter's margin and the violation below which a step that
    #: promises a cost decrease must deliver it (f-type).
    filter_margin: float = 1e-5
    switching_violation: float = 1e-4
    min_step: float = 2.0 ** -20
    kkt: KKTTolerances = field(default_factory=KKTTolerances)
    #: A refused full step is corrected once (module docstring).
    second_order_correction: bool = True
    #: After each step, the inputs' rollout replaces the states when the
    #: filter accepts it (module docstring; off: measured worse).
    rollout_restoration: bool = False
    #: Prices of a unit of elastic slack on a path row, tried in turn
    #: when the QP with hard rows fails (module docstring).
    elastic_penalties: tuple = (1e3, 1e2)
    #: OSQP's ``eps_abs``/``eps_rel``; Clarabel's gap and feasibility
    #: tolerances.
    qp_tolerance: float = 1e-8


@dataclass
class SQPResult(SolveResult):
    trace: dict = field(default_factory=dict)
    kkt: KKTReport | None = None
    solver: str = ""
    #: Wall time in the QP solves (Drake's program build included).
    qp_time: float = 0.0


class _Layout:
    """Indices and units of the QP's variables and rows."""

    def __init__(self, problem):
        n, nx, nu = problem.horizon, problem.nx, problem.nu
        self.n, self.nx, self.nu = n, nx, nu
        x_unit, u_unit = (np.asarray(a, dtype=float)
                          for a in problem.variable_scale())
        self.x_unit, self.u_unit = x_unit, u_unit
        m = problem.path_constraint_bounds()[0].size
        self.p_unit = np.asarray(getattr(problem, "path_scale", np.ones(m)),
                                 dtype=float)
        self.nX = (n + 1) * nx
        self.size = self.nX + n * nu
        self.bounds = tuple(np.asarray(b, dtype=float)
                            for b in problem.variable_bounds())
        self.p_lower, self.p_upper = (np.asarray(b, dtype=float) for b in
                                      problem.path_constraint_bounds())
        self.p_rows = np.flatnonzero(np.isfinite(self.p_lower)
                                     | np.isfinite(self.p_upper))

    def xi(self, k: int) -> np.ndarray:
        return k * self.nx + np.arange(self.nx)

    def ui(self, k: int) -> np.ndarray:
        return self.nX + k * self.nu + np.arange(self.nu)

    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Natural-unit ``(dx, du)`` of the scaled QP solution."""
        dx = z[:self.nX].reshape(self.n + 1, self.nx) * self.x_unit
        du = z[self.nX:].reshape(self.n, self.nu) * self.u_unit
        return dx, du

    def violation(self, x, u, values) -> tuple[float, float]:
        """``(l1 sum, max)`` of every violation in its unit."""
        x_lo, x_up, u_lo, u_up = self.bounds
        parts = [np.abs(values["x_next"] - x[1:]) / self.x_unit,
                 np.maximum(0, np.maximum(x_lo - x, x - x_up)) / self.x_unit,
                 np.maximum(0, np.maximum(u_lo - u, u - u_up)) / self.u_unit,
                 np.maximum(0, np.maximum(self.p_lower - values["g"],
                                          values["g"] - self.p_upper))
                 / self.p_unit]
        parts = [np.nan_to_num(p, nan=np.inf) for p in parts]
        return (float(sum(np.sum(p) for p in parts)),
                float(max(np.max(p, initial=0.0) for p in parts)))


def _qp(layout: _Layout, x, u, block, model, mu: float) -> tuple:
    """The QP's matrices (module docstring): ``(Q blocks, b blocks,
    A_eq, b_eq, A_in, lo_in, hi_in, lo_box, hi_box)``, variables in
    units."""
    L = layout
    n, nx, nu = L.n, L.nx, L.nu
    sx, su = L.x_unit, L.u_unit
    # Dynamics: y_{k+1} - (F_x sx / sx) y_k - (F_u su / sx) v_k = d / sx.
    rows, cols, vals = [], [], []
    b_eq = np.empty(n * nx)
    for k in range(n):
        r = k * nx + np.arange(nx)
        A = model.F_x[k] * sx[None, :] / sx[:, None]
        B = model.F_u[k] * su[None, :] / sx[:, None]
        for M, c in ((A, L.xi(k)), (B, L.ui(k))):
            rr, cc = np.nonzero(M)
            rows.append(r[rr])
            cols.append(c[cc])
            vals.append(-M[rr, cc])
        rows.append(r)
        cols.append(L.xi(k + 1))
        vals.append(np.ones(nx))
        b_eq[r] = (block["x_next"][k] - x[k + 1]) / sx
    A_eq = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                 np.concatenate(cols))),
                         shape=(n * nx, L.size))
    # Path rows at knot k+1 (finite ones), per unit.
    p = L.p_rows
    m = p.size
    rows, cols, vals = [], [], []
    lo_in = np.empty(n * m)
    hi_in = np.empty(n * m)
    g_start = block.get("g_x_start")
    g_u = block.get("g_u")
    for k in range(n):
        r = k * m + np.arange(m)
        unit = L.p_unit[p][:, None]
        parts = [(block["g_x"][k][p] * sx[None, :] / unit, L.xi(k + 1))]
        if g_start is not None:
            parts.append((g_start[k][p] * sx[None, :] / unit, L.xi(k)))
        if g_u is not None:
            parts.append((g_u[k][p] * su[None, :] / unit, L.ui(k)))
        for M, c in parts:
            rr, cc = np.nonzero(M)
            rows.append(r[rr])
            cols.append(c[cc])
            vals.append(M[rr, cc])
        g = block["g"][k][p]
        lo_in[r] = (L.p_lower[p] - g) / L.p_unit[p]
        hi_in[r] = (L.p_upper[p] - g) / L.p_unit[p]
    A_in = sp.csc_matrix((np.concatenate(vals) if vals else np.zeros(0),
                          (np.concatenate(rows) if rows else np.zeros(0),
                           np.concatenate(cols) if cols else np.zeros(0))),
                         shape=(n * m, L.size))
    # Boxes on x + dx, u + du (dx_0 = 0).
    x_lo, x_up, u_lo, u_up = L.bounds
    lo_x = (x_lo - x) / sx
    hi_x = (x_up - x) / sx
    lo_x[0] = hi_x[0] = 0.0
    lo_box = np.concatenate([lo_x.reshape(-1), ((u_lo - u) / su).reshape(-1)])
    hi_box = np.concatenate([hi_x.reshape(-1), ((u_up - u) / su).reshape(-1)])
    # Cost blocks on [y_k, v_k] and the terminal y_N.
    Q, b = [], []
    S = np.concatenate([sx, su])
    for k in range(n):
        H = np.block([[model.l_xx[k], model.l_ux[k].T],
                      [model.l_ux[k], model.l_uu[k]]]) * np.outer(S, S)
        H = 0.5 * (H + H.T)
        H += mu * np.eye(nx + nu)
        Q.append(H)
        b.append(np.concatenate([model.l_x[k], model.l_u[k]]) * S)
    H = model.l_xx[n] * np.outer(sx, sx)
    Q.append(0.5 * (H + H.T) + mu * np.eye(nx))
    b.append(model.l_x[n] * sx)
    return Q, b, A_eq, b_eq, A_in, lo_in, hi_in, lo_box, hi_box


def _corrected(layout: _Layout, parts: tuple, z: np.ndarray,
               x_t: np.ndarray, trial: dict) -> tuple:
    """The QP's parts for a second-order correction of the step ``z``
    (scaled) to the trial point with ``trial`` values: the defects'
    right-hand side ``h(z) + h(z + p)`` and the path rows' bounds moved
    by their values at the trial point less their linear change."""
    Q, b, A_eq, b_eq, A_in, lo_in, hi_in, lo_box, hi_box = parts
    L = layout
    h_t = ((trial["x_next"] - x_t[1:]) / L.x_unit).reshape(-1)
    p = L.p_rows
    if p.size:
        # The rows' value at the trial point less their linear change
        # replaces g(z): bounds (bound - g(z + p)) / unit + A p.
        g_t = trial["g"][:, p]
        unit = L.p_unit[p]
        g_lin = A_in @ z
        lo_in = ((L.p_lower[p] - g_t) / unit).reshape(-1) + g_lin
        hi_in = ((L.p_upper[p] - g_t) / unit).reshape(-1) + g_lin
    return (Q, b, A_eq, b_eq + h_t, A_in, lo_in, hi_in, lo_box, hi_box)


def _solve_qp(layout: _Layout, parts: tuple, options: SQPOptions,
              elastic: float | None = None
              ) -> tuple[np.ndarray | None, float, str]:
    """``(z, max |multiplier|, message)`` of the QP (z None on
    failure)."""
    from pydrake.solvers import (
        ClarabelSolver,
        MathematicalProgram,
        OsqpSolver,
        SolverOptions,
    )

    Q, b, A_eq, b_eq, A_in, lo_in, hi_in, lo_box, hi_box = parts
    L = layout
    prog = MathematicalProgram()
    z = prog.NewContinuousVariables(L.size, "z")
    for k in range(L.n):
        prog.AddQuadraticCost(Q[k], b[k], np.concatenate(
            [z[L.xi(k)], z[L.ui(k)]]), is_convex=True)
    prog.AddQuadraticCost(Q[L.n], b[L.n], z[L.xi(L.n)], is_convex=True)
    eq = prog.AddLinearEqualityConstraint(A_eq, b_eq, z)
    bindings = [eq]
    m = A_in.shape[0]
    if m and elastic is None:
        bindings.append(prog.AddLinearConstraint(A_in, lo_in, hi_in, z))
    elif m:
        # Elastic rows: A z + s - t within the bounds, s, t >= 0 at an
        # l1 price (a linearization far from the solution may have no
        # feasible step; SNOPT's elastic mode).
        st = prog.NewContinuousVariables(2 * m, "s")
        eye = sp.identity(m, format="csc")
        bindings.append(prog.AddLinearConstraint(
            sp.hstack([A_in, eye, -eye], format="csc"), lo_in, hi_in,
            np.concatenate([z, st])))
        prog.AddBoundingBoxConstraint(0.0, np.inf, st)
        prog.AddLinearCost(np.full(2 * m, elastic), 0.0, st)
    bindings.append(prog.AddBoundingBoxConstraint(lo_box, hi_box, z))
    opts = SolverOptions()
    tol = options.qp_tolerance
    if options.qp_solver == "osqp":
        solver = OsqpSolver()
        for key, value in (("eps_abs", tol), ("eps_rel", tol),
                           ("max_iter", 50000), ("polishing", 1),
                           ("verbose", 0)):
            opts.SetOption(solver.solver_id(), key, value)
    else:
        solver = ClarabelSolver()
        for key, value in (("tol_gap_abs", tol), ("tol_gap_rel", tol),
                           ("tol_feas", tol), ("max_iter", 200)):
            opts.SetOption(solver.solver_id(), key, value)
    result = solver.Solve(prog, None, opts)
    if not result.is_success():
        return None, math.nan, (f"{options.qp_solver}: "
                                f"{result.get_solution_result()}")
    lam = max((float(np.max(np.abs(result.GetDualSolution(bd)),
                             initial=0.0)) for bd in bindings), default=0.0)
    return np.asarray(result.GetSolution(z)), lam, ""


@dataclass
class _LineSearch:
    """One iteration's acceptance test of a trial point (module
    docstring: the filter or the merit)."""

    o: SQPOptions
    layout: _Layout
    values: Callable
    cost: float
    V: float
    phi: float
    slope: float
    g_dir: float
    f_type: bool
    nu_merit: float
    V_max: float
    filter_: list

    def acceptable(self, x_t, u_t, a: float) -> tuple[bool, dict]:
        o = self.o
        trial = self.values(x_t, u_t)
        V_t, _ = self.layout.violation(x_t, u_t, trial)
        cost_t = float(trial["cost"])
        phi_t = cost_t + self.nu_merit * V_t
        if not math.isfinite(phi_t):
            return False, trial
        if o.line_search == "merit":
            return (phi_t <= self.phi + o.armijo * a * min(self.slope, 0.0),
                    trial)
        # Waechter and Biegler's filter: acceptable to every entry and the
        # current point; an f-type step (the QP promises a cost decrease
        # and the point is nearly feasible) needs the Armijo decrease of
        # the cost.
        ok = V_t <= self.V_max and _filter_accepts(
            o, cost_t, V_t, self.filter_ + [(self.cost, self.V)])
        if ok and self.f_type:
            ok = cost_t <= self.cost + o.armijo * a * self.g_dir
        return ok, trial


def _filter_accepts(o: SQPOptions, cost: float, V: float, entries
                    ) -> bool:
    """Whether ``(cost, V)`` is acceptable to every filter entry: lower
    in violation or in cost, by the filter's margin."""
    return all(V <= (1 - o.filter_margin) * V_j
               or cost <= c_j - o.filter_margin * V_j
               for c_j, V_j in entries)


def _rollout(problem, x0: np.ndarray, u: np.ndarray) -> np.ndarray | None:
    """The states of ``u`` from ``x0`` (None where a step fails)."""
    x = np.empty((u.shape[0] + 1, x0.size))
    x[0] = x0
    try:
        for k in range(u.shape[0]):
            x[k + 1] = problem.step(x[k], u[k], k)
    except (ArithmeticError, ValueError):
        return None
    return x if np.all(np.isfinite(x)) else None


def solve_sqp(problem, x_init: np.ndarray, u_init: np.ndarray,
              options: SQPOptions | None = None,
              callback: Callable | None = None,
              on_iterate: Callable | None = None) -> SQPResult:
    """Solve ``problem`` from ``(x_init, u_init)`` (module docstring).
    ``callback(iteration, cost, violation, elapsed)`` and
    ``on_iterate(elapsed, x, u)`` as the other solvers'."""
    o = options or SQPOptions()
    if o.qp_solver not in QP_SOLVERS:
        raise ValueError(f"qp_solver must be one of {', '.join(QP_SOLVERS)}"
                         f" (got {o.qp_solver!r})")
    L = _Layout(problem)
    x = np.array(x_init, dtype=float)
    u = np.array(u_init, dtype=float)
    x[0] = problem.x0
    values_of = getattr(problem, "evaluate_values", None)

    def values(x_, u_) -> dict:
        if values_of is not None:
            return values_of(x_, u_)
        return problem.evaluate_block(x_, u_, 0)

    start = time.perf_counter()
    trace = {"cost": [], "primal_residual": [], "step": [], "time": [],
             "merit_penalty": [], "regularization": []}
    nu_merit = 1.0
    elastic_steps = restorations = corrections = 0
    mu = o.regularization
    filter_: list = []
    V_max = math.inf
    qp_time = 0.0
    status, message, kkt = "max_iterations", "", None
    iteration = 0
    # The values of the iterate (the accepted trial's, carried over).
    current = values(x, u)
    for iteration in range(o.max_iterations + 1):  # noqa: B007
        elapsed = time.perf_counter() - start
        V, worst = L.violation(x, u, current)
        cost = float(current["cost"])
        trace["cost"].append(cost)
        trace["primal_residual"].append(worst)
        trace["time"].append(elapsed)
        if on_iterate is not None:
            on_iterate(elapsed, x, u)
        if callback is not None:
            callback(iteration, cost, worst, elapsed)
        if iteration == 0:
            V_max = 1e4 * max(1.0, V)
        if not (math.isfinite(cost) and math.isfinite(V)):
            status, message = "numerical_failure", "non-finite iterate"
            break
        if worst <= o.kkt.feasibility:
            kkt = kkt_report(problem, x, u, o.kkt)
            if kkt.passed:
                status, message = "converged", "KKT judge passed"
                break
        if iteration == o.max_iterations:
            message = f"{o.max_iterations} iterations"
            break
        if elapsed > o.time_limit:
            status, message = "time_limit", (f"stopped at the "
                                             f"{o.time_limit:g} s cap")
            break
        block = problem.evaluate_block(x, u, 0)
        diff = problem.calc_diff(x, u)
        model = diff[0] if isinstance(diff, tuple) else diff
        t0 = time.perf_counter()
        parts = _qp(L, x, u, block, model, mu)
        z, lam, why = _solve_qp(L, parts, o)
        for price in o.elastic_penalties:
            if z is not None:
                break
            z, lam, why = _solve_qp(L, parts, o, elastic=price)
            elastic_steps += 1
        qp_time += time.perf_counter() - t0
        if z is None:
            status, message = "numerical_failure", f"the QP failed ({why})"
            break
        dx, du = L.split(z)
        nu_merit = max(nu_merit, 2.0 * lam)
        trace["merit_penalty"].append(nu_merit)
        g_dir = float(np.sum(model.l_x * dx) + np.sum(model.l_u * du))
        slope = g_dir - nu_merit * V
        phi = cost + nu_merit * V
        f_type = (o.line_search == "filter" and g_dir < 0.0
                  and V <= o.switching_violation)
        acceptable = _LineSearch(o, L, values, cost, V, phi, slope, g_dir,
                                 f_type, nu_merit, V_max,
                                 filter_).acceptable
        a = 1.0
        x_t, u_t = x + dx, u + du
        accept, trial = acceptable(x_t, u_t, 1.0)
        if not accept and o.second_order_correction:
            # The full step refused: the same QP with the constraints'
            # values at the trial point (Nocedal and Wright, Sec. 18.3).
            t0 = time.perf_counter()
            z_c, _, _ = _solve_qp(L, _corrected(L, parts, z, x_t, trial), o)
            qp_time += time.perf_counter() - t0
            if z_c is not None:
                dx_c, du_c = L.split(z_c)
                ok, trial_c = acceptable(x + dx_c, u + du_c, 1.0)
                if ok:
                    accept, corrections = True, corrections + 1
                    x_t, u_t, trial = x + dx_c, u + du_c, trial_c
        while not accept:
            a *= 0.5
            if a < o.min_step:
                break
            x_t, u_t = x + a * dx, u + a * du
            accept, trial = acceptable(x_t, u_t, a)
        trace["step"].append(a)
        trace["regularization"].append(mu)
        # Levenberg-Marquardt: a short step asks for a shorter QP step.
        if a < o.step_to_raise:
            mu = min(mu * o.regularization_factor, o.max_regularization)
        elif a >= 0.5:
            mu = max(mu / o.regularization_factor, o.regularization)
        if (o.line_search == "filter" and a >= o.min_step
                and not f_type):
            filter_.append((cost, V))
        if a < o.min_step:
            status, message = "numerical_failure", (
                "the line search found no decrease of the merit function "
                f"(step below {o.min_step:g})")
            break
        x, u, current = x_t, u_t, trial
        if (o.rollout_restoration
                and (V_t := L.violation(x, u, current)[0])
                > o.kkt.feasibility):
            # Restoration by simulation: the inputs' rollout closes every
            # defect; taken when the filter accepts it (it may leave the
            # path rows' linearization).
            x_r = _rollout(problem, x[0], u)
            if x_r is not None:
                restored = values(x_r, u)
                V_r, _ = L.violation(x_r, u, restored)
                cost_r = float(restored["cost"])
                if (math.isfinite(cost_r) and V_r < V_t
                        and _filter_accepts(o, cost_r, V_r, filter_)):
                    x, current = x_r, restored
                    restorations += 1
    solve_time = time.perf_counter() - start
    V, worst = L.violation(x, u, current)
    if status != "converged":
        kkt = None  # (an earlier iterate's; the caller judges this one)
    if elastic_steps:
        message += f"; {elastic_steps} elastic QP(s)"
    if corrections:
        message += f"; {corrections} second-order correction(s)"
    if restorations:
        message += f"; {restorations} rollout restoration(s)"
    return SQPResult(x, u, status, f"sqp ({o.qp_solver}): {message}",
                     iteration, solve_time, float(current["cost"]), worst,
                     kkt.stationarity if kkt is not None else math.nan,
                     trace, kkt, f"sqp_{o.qp_solver}", qp_time)
