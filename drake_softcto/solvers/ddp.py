"""Differential dynamic programming (iLQR by default).

The solver knows nothing about robots. A problem provides (Crocoddyl's
split of model and data):

* ``x0``, ``horizon``, ``nx``, ``nu``;
* ``step(x, u, i) -> x_next`` (may raise to reject a trial);
* optionally ``rollout_closed_loop(x0, u_ff, x_bar, K, bounds) -> (x,
  u)`` or None: the forward pass ``u[i] = clip(u_ff[i] + K[i] (x[i] -
  x_bar[i]))`` (no feedback when ``K`` is None) in one call, for a
  problem whose steps are compiled (else ``step`` is called per knot);
* ``calc(x_trj, u_trj) -> cost`` of a trajectory (states 0..N, inputs
  0..N-1);
* ``calc_diff(x_trj, u_trj) -> QuadraticModel``: dynamics Jacobians and
  the cost's gradient and (Gauss-Newton) Hessian at every knot;
* optionally ``input_bounds -> (lower, upper)`` (nu,) each, ``+-inf``
  where free: box limits on the inputs, handled inside DDP as in
  control-limited DDP (Tassa, Mansard, Todorov 2014): the backward pass
  solves the box QP ``min 1/2 k' H k + Q_u' k`` s.t. ``lower <= u_bar +
  k <= upper`` per knot by projected Newton (Bertsekas 1982), the
  feedback ``K`` acts on the free inputs only (clamped rows zero), and
  every rollout saturates ``u`` to the box. An input at its limit with
  the gradient pushing outward is then exactly at the limit, with no
  splitting residual;
* optionally ``dynamics_hessians(x_trj, u_trj) -> (F_xx, F_ux, F_uu)``,
  the second derivatives of every step, shapes ``(N, nx, nx, nx)``,
  ``(N, nx, nu, nx)`` and ``(N, nx, nu, nu)``, for full DDP
  (``options.second_order``): the backward pass adds ``V_x' . F_xx``
  etc. (the tensor terms of Mayne's DDP, Tassa et al. 2012 Eq. 5).

Iteration (Tassa, Erez, Todorov 2012; Li, Todorov 2004):

1. backward pass ``Q_uu + mu S^-2`` (Levenberg-Marquardt regularization
   in the scaled inputs ``u / s``, ``S = diag(s)`` from the problem's
   optional ``regularization_scale`` (nu,), else 1: the same ``mu``
   means the same for a 0.1 N m wrench torque and a 60 N m joint
   torque); when it is not positive definite, ``mu`` grows and the pass
   restarts;
2. forward pass ``u = u_bar + alpha k + K (x - x_bar)`` from ``x0`` with
   a backtracking line search on the actual cost, accepting when the
   actual reduction is at least ``armijo`` times the expected one and
   the problem's optional domain test ``admissible(x_bar, x)`` passes
   (a refused trial is backtracked like a failed one: the welded model
   refuses a trial that loses contact at a knot in contact, where its
   local model has no gradient back);
3. ``mu`` shrinks after an accepted step and grows after a rejected one;
   after a rejected line search the backward pass is redone with the
   larger ``mu`` on the same local model (no new ``calc_diff``: the point
   did not move).

Every result carries ``expected_reduction`` ``-(dV1 + dV2)`` of a
backward pass at the returned iterate (a Newton decrement: affine
invariant, zero exactly at a stationary point, where ``Q_u = 0`` at
every knot), taken at ``min_regularization`` (grown tenfold only while
``Q_uu`` is not positive definite), never at the ``mu`` the line
searches left, and ``stationary``: whether it is below the convergence
threshold ``tolerance |J| + absolute_tolerance`` (with input bounds,
the box QP's decrement). This is the
stationarity test a caller can apply to any returned iterate, whatever
stopped the solve. Two measures that were tried and are not used: the
largest scaled ``|Q_u|`` (with input scales from 0.1 to 10 and ``Q_uu``
up to ~1e6 it is ~1 where the decrement is 1e-7 of the cost), and the
open-loop gradient (the adjoint recursion without the feedback ``K``),
which along an unstable mode (the free tool's tilt) grows like the mode,
~1e24 over a 100-knot horizon.

Stopping conditions (``DDPResult.status``):

* ``converged``: the expected reduction is below ``tolerance * |J| +
  absolute_tolerance`` (relative: the soft-contact costs are ~1e-5, where
  a ``1 + |J|`` form would stop at once) at the current ``mu`` and at the
  least regularization (above), or (``stop_on_cost_change``) an
  accepted step changed the cost by less than that (``stationary`` then
  says whether the decrement agrees);
* ``max_iterations``: ``max_iterations`` iterations done;
* ``stalled``: ``mu`` exceeded ``max_regularization`` without a step
  that reduced the cost (the iterate is kept);
* ``diverged``: the cost or the trajectory became non-finite, or
  ``Q_uu`` stayed indefinite up to ``max_regularization``;
* ``numerical_failure``: no finite initial rollout, or the local model
  (``calc_diff``) could not be computed at an iterate (e.g. an implicit
  step without solution there): the last iterate is returned;
* ``time_limit``: ``time_limit`` seconds passed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import lapack

from drake_softcto.solvers import riccati


@dataclass
class QuadraticModel:
    """Local model of a trajectory (N knots of dynamics, N+1 of cost)."""

    F_x: np.ndarray  # (N, nx, nx)
    F_u: np.ndarray  # (N, nx, nu)
    l_x: np.ndarray  # (N+1, nx)
    l_u: np.ndarray  # (N, nu)
    l_xx: np.ndarray  # (N+1, nx, nx)
    l_uu: np.ndarray  # (N, nu, nu)
    l_ux: np.ndarray  # (N, nu, nx)


@dataclass
class DDPOptions:
    max_iterations: int = 50
    tolerance: float = 1e-6
    absolute_tolerance: float = 1e-12
    initial_regularization: float = 1e-6
    min_regularization: float = 1e-9
    max_regularization: float = 1e10
    regularization_factor: float = 10.0
    line_search_steps: int = 10
    armijo: float = 1e-4
    #: The line search's first trial step: ``min(1, step_growth *
    #: alpha_prev)`` with ``alpha_prev`` the solver's last accepted step
    #: (kept across solves; Nocedal and Wright 2006, Sec. 3.5, "initial
    #: step length"), doubled while accepted (up to 1), halved while
    #: refused; the largest accepted of those is taken. With a power of
    #: 2 here and Armijo acceptance monotone in the step, that is the
    #: step of the plain search (the largest accepted power of 1/2),
    #: found with fewer rollouts. 0: the plain backtracking search.
    step_growth: float = 0.0
    #: With ``step_growth``: whether an accepted trial below 1 is doubled
    #: while accepted (above). False: the first accepted trial is taken
    #: (one rollout when the first trial is accepted), and the next
    #: search starts from ``step_growth`` times it when it was the first
    #: trial, from it again when trials were refused (a trust-region
    #: rule for the step; for receding-horizon updates, one DDP
    #: iteration each with the step carried across them).
    expand_steps: bool = True
    second_order: bool = False
    time_limit: float = math.inf
    verbose: bool = False
    #: The backward pass compiled (:mod:`~drake_softcto.solvers.riccati`,
    #: equal to the Python pass to round-off); full DDP's tensor terms
    #: always take the Python pass.
    compiled_backward: bool = True
    #: Measure stationarity at the returned iterate when the iteration
    #: limit stops the solve (one more local model; without it such a
    #: result is never ``stationary``).
    measure_stationarity: bool = True
    #: Stop (``converged``) when an accepted step changed the cost by
    #: less than the threshold. False: only the decrement stops it (in a
    #: linear tail the cost changes by less than a loose threshold
    #: while the decrement is still above it).
    stop_on_cost_change: bool = True


@dataclass
class DDPTrace:
    """One row per iteration."""

    cost: list = field(default_factory=list)
    regularization: list = field(default_factory=list)
    step_size: list = field(default_factory=list)
    expected_reduction: list = field(default_factory=list)
    actual_reduction: list = field(default_factory=list)
    time: list = field(default_factory=list)


@dataclass
class DDPResult:
    x_trj: np.ndarray
    u_trj: np.ndarray
    cost: float
    status: str
    iterations: int
    message: str
    k_trj: np.ndarray
    K_trj: np.ndarray
    trace: DDPTrace
    regularization: float
    expected_reduction: float = math.inf
    stationary: bool = False


class DDPSolver:
    """iLQR/DDP on a problem with ``step``, ``calc`` and ``calc_diff``."""

    def __init__(self, problem, options: DDPOptions | None = None):
        self.problem = problem
        self.options = options or DDPOptions()
        self.regularization = self.options.initial_regularization
        scale = getattr(problem, "regularization_scale", None)
        scale = (np.ones(problem.nu) if scale is None
                 else np.asarray(scale, dtype=float))
        #: ``S^-2``: the regularization's metric on the inputs.
        self.regularization_metric = np.diag(1.0 / scale**2)
        self.expected_reduction = math.inf  # of the last backward pass
        #: The first trial of the next line search (``step_growth``).
        self.next_step = 1.0
        bounds = getattr(problem, "input_bounds", None)
        if bounds is not None:
            lower, upper = (np.asarray(b, dtype=float) for b in bounds)
            if np.all(np.isinf(lower)) and np.all(np.isinf(upper)):
                bounds = None
            else:
                bounds = (lower, upper)
        self.bounds = bounds

    # -- rollouts -----------------------------------------------------------
    def rollout(self, x0, u_bar, x_bar=None, k=None, K=None, alpha=0.0):
        """Closed-loop rollout; returns ``(x, u)`` or ``None`` on failure."""
        p = self.problem
        n = u_bar.shape[0]
        u_ff = u_bar if k is None else u_bar + alpha * k
        closed_loop = getattr(p, "rollout_closed_loop", None)
        if closed_loop is not None:
            try:
                return closed_loop(x0, u_ff, x_bar if k is not None else None,
                                   K if k is not None else None, self.bounds)
            except (ArithmeticError, RuntimeError, ValueError):
                return None
        x = np.empty((n + 1, p.nx))
        u = np.empty_like(u_bar)
        x[0] = x0
        try:
            for i in range(n):
                if k is None:
                    u[i] = u_ff[i]
                else:
                    u[i] = u_ff[i] + K[i] @ (x[i] - x_bar[i])
                if self.bounds is not None:
                    u[i] = np.clip(u[i], *self.bounds)
                x[i + 1] = p.step(x[i], u[i], i)
                if not math.isfinite(x[i + 1].sum()):
                    return None
        except (ArithmeticError, RuntimeError, ValueError):
            return None
        return x, u

    def _cost(self, x, u) -> float:
        try:
            cost = float(self.problem.calc(x, u))
        except (ArithmeticError, RuntimeError, ValueError):
            return math.inf
        return cost if math.isfinite(cost) else math.inf

    # -- backward pass ------------------------------------------------------
    def backward_pass(self, model: QuadraticModel, hessians=None,
                      u_bar: np.ndarray | None = None):
        """Riccati-like recursion; ``None`` when Q_uu + mu I is not PD.

        ``hessians = (F_xx, F_ux, F_uu)`` adds the dynamics curvature
        contracted with the next value gradient (full DDP). ``u_bar``, the
        inputs the model is taken at, is needed with ``input_bounds``.
        """
        if hessians is None and self.options.compiled_backward:
            return self._backward_pass_compiled(model, u_bar)
        n, nx = model.F_x.shape[0], model.F_x.shape[1]
        nu = model.F_u.shape[2]
        mu = self.regularization
        V_x = model.l_x[n].copy()
        V_xx = model.l_xx[n].copy()
        k = np.zeros((n, nu))
        K = np.zeros((n, nu, nx))
        dV1 = dV2 = 0.0
        eye = self.regularization_metric
        self.expected_reduction = math.inf
        # One product per knot: with z = (x, u) and the columns (1, x, u),
        # Q = L + F_z^T [V_x, V_xx F_z] holds (Q_x, Q_xx, Q_ux^T; Q_u,
        # Q_ux, Q_uu), L the cost's blocks likewise, F_z = [F_x, F_u].
        F_z_T = np.concatenate([model.F_x, model.F_u], axis=2).transpose(
            0, 2, 1).copy()
        L = np.empty((n, nx + nu, 1 + nx + nu))
        L[:, :nx, 0], L[:, nx:, 0] = model.l_x[:n], model.l_u
        L[:, :nx, 1:1 + nx], L[:, nx:, 1 + nx:] = model.l_xx[:n], model.l_uu
        L[:, nx:, 1:1 + nx] = model.l_ux
        L[:, :nx, 1 + nx:] = np.transpose(model.l_ux, (0, 2, 1))
        right = np.empty((nx, 1 + nx + nu))
        for i in range(n - 1, -1, -1):
            right[:, 0] = V_x
            np.matmul(V_xx, F_z_T[i].T, out=right[:, 1:])
            Q = L[i] + F_z_T[i] @ right
            Q_x, Q_xx = Q[:nx, 0], Q[:nx, 1:1 + nx]
            Q_g = Q[nx:, :1 + nx]  # [Q_u, Q_ux]
            Q_u, Q_ux, Q_uu = Q_g[:, 0], Q_g[:, 1:], Q[nx:, 1 + nx:]
            if hessians is not None:
                Q_xx += np.tensordot(V_x, hessians[0][i], axes=1)
                Q_ux += np.tensordot(V_x, hessians[1][i], axes=1)
                Q_uu += np.tensordot(V_x, hessians[2][i], axes=1)
            H = Q_uu + mu * eye
            # The Cholesky factor is the positive-definiteness test and
            # solves for both gains (LAPACK's potrf/potrs called directly:
            # numpy's and scipy's wrappers cost 5x more at 7x7).
            factor, info = lapack.dpotrf(H, lower=False, clean=False)
            if info != 0:
                return None
            G, info = lapack.dpotrs(factor, Q_g, lower=False)  # -[k, K]
            if info != 0 or not math.isfinite(G.sum()):
                return None
            np.negative(G, out=G)
            if self.bounds is not None and u_bar is not None:
                lower = self.bounds[0] - u_bar[i]
                upper = self.bounds[1] - u_bar[i]
                if np.any(G[:, 0] < lower) or np.any(G[:, 0] > upper) \
                        or np.any(lower >= 0.0) or np.any(upper <= 0.0):
                    G[:, 0], free = box_qp(H, Q_u, lower, upper, G[:, 0])
                    G[:, 1:] = 0.0
                    if free.any():
                        H_ff = H[np.ix_(free, free)]
                        G[free, 1:] = -np.linalg.solve(H_ff, Q_ux[free])
            k[i], K[i] = G[:, 0], G[:, 1:]
            QG = Q_uu @ G
            # V = Q_xx + K^T Q_uu K + K^T Q_ux + Q_ux^T K (and its
            # gradient in the first column), from the augmented blocks.
            A = G.T @ (QG + Q_g) + Q_g.T @ G
            V_x = Q_x + A[1:, 0]
            V_xx = Q_xx + A[1:, 1:]
            V_xx = 0.5 * (V_xx + V_xx.T)
            dV1 += G[:, 0] @ Q_u
            dV2 += 0.5 * G[:, 0] @ QG[:, 0]
        self.expected_reduction = -(dV1 + dV2)
        return k, K, dV1, dV2

    def _backward_pass_compiled(self, model: QuadraticModel, u_bar):
        """:meth:`backward_pass` by :func:`~drake_softcto.solvers.
        riccati.backward_pass`."""
        n, nx = model.F_x.shape[0], model.F_x.shape[1]
        nu = model.F_u.shape[2]
        k = np.zeros((n, nu))
        K = np.zeros((n, nu, nx))
        bounded = self.bounds is not None and u_bar is not None
        lower, upper = (self.bounds if self.bounds is not None
                        else (np.zeros(nu), np.zeros(nu)))
        c = np.ascontiguousarray
        self.expected_reduction = math.inf
        ok, dV1, dV2 = riccati.backward_pass(
            c(model.F_x, dtype=float), c(model.F_u, dtype=float),
            c(model.l_x, dtype=float), c(model.l_u, dtype=float),
            c(model.l_xx, dtype=float), c(model.l_uu, dtype=float),
            c(model.l_ux, dtype=float), float(self.regularization),
            c(self.regularization_metric), bounded, c(lower), c(upper),
            c(u_bar if u_bar is not None else np.zeros((n, nu)),
              dtype=float), k, K)
        if not ok:
            return None
        self.expected_reduction = -(dV1 + dV2)
        return k, K, dV1, dV2

    # -- main loop ------------------------------------------------------------
    def solve(self, u_init: np.ndarray, x_init: np.ndarray | None = None,
              callback: Callable | None = None,
              initial_is_rollout: bool = True) -> DDPResult:
        """Solve from an initial input trajectory (and its rollout).

        ``x_init`` may be given when it is the rollout of ``u_init`` (a
        warm start), which saves one rollout. With ``initial_is_rollout =
        False``, ``(x_init, u_init)`` is a reference that need not satisfy
        the dynamics (e.g. of an unstable system): the first iteration
        linearizes around it and rolls out ``u = u_init + alpha k + K (x -
        x_init)`` from ``x0``, an LQR-stabilized rollout, accepting the
        largest ``alpha`` with a finite cost.
        """
        o, p = self.options, self.problem
        start = time.perf_counter()
        trace = DDPTrace()
        if not self.regularization <= o.max_regularization:
            # A solve that stalled left mu past its cap; a later solve of
            # the same solver (the ADMM's next DDP block) starts afresh
            # (it once grew by 10x per block to inf and said 'diverged').
            self.regularization = o.initial_regularization
        u = np.array(u_init, dtype=float)
        if not initial_is_rollout:
            started = self._stabilized_start(np.array(x_init, dtype=float),
                                             u)
            if started is None:
                return self._result(None, u, math.inf, "numerical_failure",
                                    0, "no stabilized rollout around the "
                                    "initial reference", trace)
            x_init, u = started
        if x_init is None:
            rolled = self.rollout(p.x0, u)
            if rolled is None:
                return self._result(None, u, math.inf, "numerical_failure",
                                    0, "the initial rollout failed", trace)
            x = rolled[0]
        else:
            x = np.array(x_init, dtype=float)
        cost = self._cost(x, u)
        if not math.isfinite(cost):
            return self._result(x, u, cost, "numerical_failure", 0,
                                "the initial trajectory has no finite cost",
                                trace)
        k = np.zeros_like(u)
        K = np.zeros((u.shape[0], u.shape[1], p.nx))
        status, message = "max_iterations", "iteration limit reached"
        iteration = 0
        model = None  # the local model at (x, u), once computed
        measured = False  # expected_reduction is the decrement at model
        for iteration in range(1, o.max_iterations + 1):
            if time.perf_counter() - start > o.time_limit:
                status, message = "time_limit", "time limit reached"
                iteration -= 1
                break
            if model is None:
                try:
                    model, hessians = self._local_model(x, u)
                except (ArithmeticError, RuntimeError, ValueError) as error:
                    return self._result(
                        x, u, cost, "numerical_failure", iteration,
                        f"the local model failed: {error}", trace, k, K)
            while True:
                backward = self.backward_pass(model, hessians, u)
                if backward is not None:
                    break
                self._increase()
                if self.regularization > o.max_regularization:
                    return self._result(x, u, cost, "diverged", iteration,
                                        "Q_uu stayed indefinite", trace, k,
                                        K)
            k, K, dV1, dV2 = backward
            expected_full = -(dV1 + dV2)
            # At the least regularization this pass is the decrement's
            # own (:meth:`_decrement`): not computed twice.
            measured = self.regularization <= o.min_regularization
            if (expected_full < self._threshold(cost)
                    and (measured or self._decrement(model, hessians, u)
                         < self._threshold(cost))):
                measured = True
                status, message = "converged", "expected reduction below " \
                    "tolerance"
                self._record(trace, cost, 0.0, expected_full, 0.0, start)
                break
            best = self._line_search(x, u, k, K, cost, dV1, dV2)
            if best is None:
                self._record(trace, cost, 0.0, expected_full, 0.0, start)
                self._increase()
                if self.regularization > o.max_regularization:
                    status, message = "stalled", (
                        "no step reduced the cost (a minimum to round-off, "
                        "or a wrong model)")
                    break
                if callback is not None:
                    callback(iteration, cost, self.regularization, 0.0)
                continue
            (x, u), new_cost, alpha, expected, actual = best
            model = None
            self._record(trace, new_cost, alpha, expected, actual, start)
            self._decrease()
            old_cost, cost = cost, new_cost
            if callback is not None:
                callback(iteration, cost, self.regularization, alpha)
            if (o.stop_on_cost_change
                    and abs(old_cost - cost) < self._threshold(cost)):
                status, message = "converged", "cost change below tolerance"
                break
        # The measure at the returned iterate (a stop on the cost change
        # has no model there yet).
        if (status != "converged" or model is None) and x is not None \
                and math.isfinite(cost) and o.measure_stationarity:
            try:
                if model is None:
                    model, hessians = self._local_model(x, u)
            except (ArithmeticError, RuntimeError, ValueError):
                model = None  # no measure: not stationary
            if model is not None:
                self._decrement(model, hessians, u)
        elif model is not None and not measured:
            self._decrement(model, hessians, u)
        return self._result(x, u, cost, status, iteration, message, trace, k,
                            K, measured=model is not None)

    def _decrement(self, model: QuadraticModel, hessians=None,
                   u_bar: np.ndarray | None = None) -> float:
        """The Newton decrement at the local model with the least
        regularization that makes ``Q_uu`` positive definite, from
        ``min_regularization`` up (tenfold steps); sets
        :attr:`expected_reduction` and leaves the solver's own ``mu``
        unchanged. A decrement taken at a ``mu`` grown by failed line
        searches shrinks like 1/mu and certifies nothing (a sign-flipped
        gradient 'converged' at mu = 1e8 that way); this one does not.
        With input bounds it is the box QP's (``u_bar``)."""
        o = self.options
        saved = self.regularization
        self.regularization = o.min_regularization
        try:
            while self.backward_pass(model, hessians, u_bar) is None:
                self.regularization *= o.regularization_factor
                if self.regularization > o.max_regularization:
                    self.expected_reduction = math.inf
                    break
        finally:
            self.regularization = saved
        return self.expected_reduction

    def _line_search(self, x, u, k, K, cost, dV1, dV2):
        """``(rolled, cost, alpha, expected, actual)`` of the Armijo
        search along ``alpha`` (see ``step_growth``, ``expand_steps``);
        None if no step was accepted. Sets :attr:`next_step`."""
        o, p = self.options, self.problem
        admissible = getattr(p, "admissible", None)
        first = alpha = self.next_step if o.step_growth > 0.0 else 1.0
        expanding = alpha < 1.0 and o.expand_steps
        best = None
        for _ in range(o.line_search_steps):
            rolled = self.rollout(p.x0, u, x, k, K, alpha)
            ok = False
            if rolled is not None and admissible is not None and (
                    not admissible(x, rolled[0])):
                rolled = None  # outside the problem's domain: backtrack
            if rolled is not None:
                new_cost = self._cost(*rolled)
                expected = -(alpha * dV1 + alpha**2 * dV2)
                actual = cost - new_cost
                ok = actual > o.armijo * expected and actual > 0.0
            if ok:
                best = (rolled, new_cost, alpha, expected, actual)
                if not expanding or alpha >= 1.0:
                    break
                alpha = min(1.0, 2.0 * alpha)
            elif best is not None:
                break  # the larger step failed: keep the last accepted
            else:
                expanding = False
                alpha *= 0.5
        if best is not None and o.step_growth > 0.0:
            alpha = best[2]
            grow = o.expand_steps or alpha == first
            self.next_step = min(1.0, o.step_growth * alpha) if grow \
                else alpha
        return best

    def _local_model(self, x, u):
        """``(calc_diff, dynamics Hessians or None)`` at ``(x, u)``."""
        p = self.problem
        model = p.calc_diff(x, u)
        return model, (p.dynamics_hessians(x, u)
                       if self.options.second_order else None)

    def _threshold(self, cost: float) -> float:
        o = self.options
        return o.tolerance * abs(cost) + o.absolute_tolerance

    def _stabilized_start(self, x_ref, u_ref):
        """First rollout closed around an (infeasible) reference.

        The step size with the lowest cost is kept. When no step size
        gives a finite rollout, ``mu`` grows (smaller, more conservative
        feedback gains) and the pass is repeated.
        """
        p, o = self.problem, self.options
        try:
            model = p.calc_diff(x_ref, u_ref)
        except (ArithmeticError, RuntimeError, ValueError):
            return None
        while self.regularization <= o.max_regularization:
            backward = self.backward_pass(model, u_bar=u_ref)
            if backward is not None:
                k, K, _, _ = backward
                best, best_cost = None, math.inf
                for j in range(o.line_search_steps):
                    rolled = self.rollout(p.x0, u_ref, x_ref, k, K, 0.5**j)
                    if rolled is not None:
                        cost = self._cost(*rolled)
                        if cost < best_cost:
                            best, best_cost = rolled, cost
                if best is not None:
                    return best
            self._increase()
        return None

    def _record(self, trace, cost, alpha, expected, actual, start):
        trace.cost.append(cost)
        trace.regularization.append(self.regularization)
        trace.step_size.append(alpha)
        trace.expected_reduction.append(expected)
        trace.actual_reduction.append(actual)
        trace.time.append(time.perf_counter() - start)

    def _increase(self):
        self.regularization = max(self.options.min_regularization,
                                  self.regularization
                                  * self.options.regularization_factor)

    def _decrease(self):
        self.regularization = max(self.options.min_regularization,
                                  self.regularization
                                  / self.options.regularization_factor)

    def _result(self, x, u, cost, status, iterations, message, trace,
                k=None, K=None, measured=False):
        reduction = self.expected_reduction if measured else math.inf
        return DDPResult(x, u, cost, status, iterations, message,
                         k if k is not None else np.zeros_like(u),
                         K if K is not None else np.zeros((0,)), trace,
                         self.regularization, reduction,
                         bool(reduction < self._threshold(cost)))


def box_qp(H: np.ndarray, g: np.ndarray, lower: np.ndarray,
           upper: np.ndarray, k0: np.ndarray, max_iterations: int = 50
           ) -> tuple[np.ndarray, np.ndarray]:
    """``min 1/2 k' H k + g' k`` s.t. ``lower <= k <= upper`` (H positive
    definite) by projected Newton (Bertsekas 1982, as in Tassa et al.
    2014): Newton steps on the free set, a projected Armijo search, the
    clamped set being the components at a bound with the gradient pushing
    out. Returns the minimizer and the free-set mask (compiled:
    :func:`~drake_softcto.solvers.riccati.box_qp`, which both backward
    passes use; tested against a generic QP solver)."""
    c = np.ascontiguousarray
    return riccati.box_qp(c(H, dtype=float), c(g, dtype=float),
                          c(lower, dtype=float), c(upper, dtype=float),
                          c(k0, dtype=float), max_iterations)
