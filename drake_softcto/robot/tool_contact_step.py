"""One time step of the tool + contact block (15 states).

The contact is stiff (``k = dF/dd = 1.5 F/d``, several kN/m at the default
force, against a tool of a few hundred grams: ``omega = sqrt(k/m) ~ 90
rad/s``), and the regularized friction ``-s v_t`` acts like a damper of
``s ~ mu F_z / eps`` near rest whose direction turns with the velocity.
An explicit step would need ``dt < 2/omega ~ 20 ms``, and freezing the
friction direction over a step makes the lateral-friction/roll mode
spuriously unstable even at 5 ms when the tip accelerates. The step is
therefore implicit in the contact force, with positions semi-implicit:

* the tip acceleration is affine in the contact force, ``a_E = A F + b``
  (:mod:`drake_softcto.robot.tool_dynamics`; pose and angular velocity at
  the start of the step), so ``v_E+ = v_E + dt a_E(F+)``;
* the normal force is the normal law at the end of the step: the depth
  implied by the force state, advanced with the end-of-step velocity,
  ``F_z+ = f(d + dt dd+/dt, dd+/dt)``, ``dd/dt = -N.v`` (backward Euler on
  the Hertz spring, integrating ``dF_z = k dd`` exactly along the step);
* the tangential and lateral components are the friction model
  (:func:`~drake_softcto.contact.force_model.contact_force`) at the
  end-of-step ``F_z+`` and velocity. Along every exact solution of paper
  Eq. (contact model) from a consistent state those components *are* that
  function (the equation is its time derivative), so this is backward
  Euler on the index-reduced equation, with no drift and no frozen
  direction;
* the three equations in ``F+`` are solved by Newton's method with a
  backtracking line search on the residual, to :data:`NEWTON_TOLERANCE`
  (started from the current force);
* orientation rates follow from ``w_dot(F+)``; positions are updated
  with the end-of-step velocities (semi-implicit Euler), exactly as the
  arm block is, so that the arm and the tool can stay coupled at every
  knot;
* contact is lost when ``N.F <= 0`` at the start, or when the tool
  leaves the pad within the step (``F_z+ <= 0`` even with ``F+ = 0``):
  then ``F+ = 0``. (The paper's viscous friction ``k_d v`` does not vanish
  with ``F_z``, so the force jumps there; the planners keep
  ``F_z >= F_min > 0``.)

Because the depth implied by the force advances with the same end-of-step
velocity as the tip, the force state stays consistent with the geometric
depth to round-off (no drift of the redundant state).

The function is scalar-generic: floats for rollouts, BatchDual for the
batch Jacobians (derivatives are carried through the Newton iterations,
with one more iteration after the values converge so that they converge
too), AutoDiffXd for the reference derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_softcto.autodiff import ops
from drake_softcto.contact.force_model import (
    ContactParameters,
    contact_force,
    contact_force_rate_coefficients,
    contact_force_with_partials,
    safe_contact_state,
)
from drake_softcto.robot.tool_dynamics import (
    ToolInertia,
    mobilities,
    rpy_accelerations,
    tool_accelerations,
    tool_kinematics,
)

#: The robust (convex) phase stops when the residual of the step equation
#: is below this, relative to its largest term; exact Newton steps on the
#: step equation then square the error (one for values, two more when
#: derivatives are carried).
SOLVER_TOLERANCE = 1e-7
MAX_OUTER_ITERATIONS = 30
MAX_NEWTON_ITERATIONS = 50
MAX_BACKTRACKS = 40

_ZERO = (0.0, 0.0, 0.0)


class ContactStepError(RuntimeError):
    """The implicit contact step did not converge."""


def _inverse3(m: tuple) -> tuple:
    """``m^-1`` by the adjugate (the same values as :func:`ops.solve3`
    on the unit vectors: its rows are the cofactor columns over the
    determinant)."""
    c = (ops.cross(m[1], m[2]), ops.cross(m[2], m[0]),
         ops.cross(m[0], m[1]))
    inv_det = 1.0 / ops.dot(m[0], c[0])
    return tuple(tuple(c[j][i] * inv_det for j in range(3))
                 for i in range(3))


def _knot_max(vec):
    """Per-knot max-abs of a 3-vector of plain values (float or array)."""
    return ops.maximum(ops.maximum(abs(vec[0]), abs(vec[1])), abs(vec[2]))


@dataclass
class _StepProblem:
    """The end-of-step equation ``H0 (v+ - v_f) = F(v+)`` (see module).

    ``H0 = A^-1 / dt``; the normal force is the normal law at the
    end-of-step depth ``d0 - dt N.v+`` and rate ``-N.v+`` (zero when not
    pressing); ``F(v) = contact_force(F_z(v), v)``.
    """

    H0: tuple
    v_f: tuple
    depth0: object
    dt: float
    N: tuple
    kappa: object
    contact: ContactParameters

    def _normal(self, v: tuple):
        law = self.contact.normal_model
        v_n = ops.dot(self.N, v)
        depth = self.depth0 - self.dt * v_n
        deep = ops.value_of(depth) > 0.0
        depth_safe = ops.where(deep, depth, 1e-3 + 0.0 * depth)
        force = law.force(depth_safe, -v_n)
        pressing = deep & (ops.value_of(force) > 0.0)
        return force, depth_safe, v_n, pressing

    def normal_force(self, v: tuple):
        force, _, _, pressing = self._normal(v)
        return ops.where(pressing, force, 0.0 * force)

    def normal_stiffness(self, v: tuple):
        """``-dF_z/dv_n = dt df/dd + df/d(dd/dt)`` (zero off contact)."""
        law = self.contact.normal_model
        _, depth, v_n, pressing = self._normal(v)
        k = self.dt * law.stiffness(depth, -v_n) + law.damping(depth, -v_n)
        return ops.where(pressing, k, 0.0 * k)

    def force(self, v: tuple) -> tuple:
        return contact_force(self.normal_force(v), v, self.N, self.kappa,
                             self.contact)

    def residual(self, v: tuple) -> tuple:
        return ops.sub(ops.matvec(self.H0, ops.sub(v, self.v_f)),
                       self.force(v))

    def jacobian(self, v: tuple) -> tuple:
        return self.force_and_jacobian(v)[1]

    def force_and_jacobian(self, v: tuple) -> tuple[tuple, tuple]:
        """``(F(v), d residual / dv)`` from one evaluation of the normal
        law and the friction model's common terms."""
        law = self.contact.normal_model
        force, depth, v_n, pressing = self._normal(v)
        F_z = ops.where(pressing, force, 0.0 * force)
        k = self.dt * law.stiffness(depth, -v_n) + law.damping(depth, -v_n)
        k = ops.where(pressing, k, 0.0 * k)
        F, d_dFz, d_dv = contact_force_with_partials(F_z, v, self.N,
                                                     self.kappa, self.contact)
        return F, tuple(tuple(self.H0[i][j] + k * d_dFz[i] * self.N[j]
                              - d_dv[i][j] for j in range(3))
                        for i in range(3))


def _plain(x):
    """The value of ``x`` as a float (scalar) or a float array (batch)."""
    value = ops.value_of(x)
    if isinstance(value, np.ndarray):
        return float(value) if value.ndim == 0 else value.astype(float)
    return float(value)


def _plain_problem(problem: _StepProblem) -> _StepProblem:
    """The same problem on plain values (floats or arrays); the problem
    itself when it is one float knot already (the rollouts')."""
    if type(problem.v_f[0]) is float:
        return problem
    return _StepProblem(
        tuple(tuple(_plain(e) for e in row) for row in problem.H0),
        tuple(_plain(e) for e in problem.v_f), _plain(problem.depth0),
        problem.dt, tuple(float(x) for x in problem.N),
        _plain(problem.kappa), problem.contact)


def _newton_end_velocity(values: _StepProblem, v_start: tuple):
    """Plain Newton on the step equation from ``v_start``.

    Returns the solution (to round-off) when Newton converges from there
    (the usual case: the state is nearly quasi-static, or ``v_start`` is a
    warm start), else ``None`` (the residual grew, or too many steps).
    """
    v = tuple(_plain(e) for e in v_start)
    scale = ops.maximum(1.0 + 0.0 * v[0], _knot_max(
        ops.matvec(values.H0, values.v_f)))
    previous = None
    for _ in range(10):
        residual = values.residual(v)
        r = _knot_max(residual)
        if ops.all_true(r <= 1e-12 * scale):
            return v
        if not ops.all_true(np.isfinite(r)) or (
                previous is not None and not ops.all_true(
                    r <= 0.9 * previous)):
            return None
        previous = r
        v = ops.sub(v, ops.solve3(values.jacobian(v), residual))
    return None


def _solve_end_velocity(problem: _StepProblem, v_start: tuple,
                        v_safe: tuple | None = None
                        ) -> tuple[tuple, bool]:
    """Values of ``v+`` solving the step equation (floats or arrays), and
    whether they are exact to round-off.

    Plain Newton from ``v_start`` (a warm start), then from ``v_safe``
    (the start-of-step velocity), when it converges quadratically;
    otherwise the globally convergent method below from ``v_safe``, to
    :data:`SOLVER_TOLERANCE`. (From a warm start that lifts the tip off
    the pad the outer fixed point can cycle between pressing and
    released; from the start velocity, in contact, it does not.)

    Outer fixed point on the normal force ``F_bar`` and the lateral force;
    inner Newton on the strictly convex function (friction magnitude and
    lateral force frozen)::

        l(v) = 1/2 (v - v_f)' H0 (v - v_f) + Psi_n(v_n)
               + mu_bar sqrt(|v_t|^2 + eps^2) + 1/2 k_d |v_t|^2 - F_lat . v

    with ``Psi_n' = -F_z(v_n)`` (the unilateral normal force, decreasing
    in ``v_n``, so ``Psi_n`` is convex), whose gradient is the residual
    with friction ``-(mu_bar / v_eps + k_d) v_t``: the regularized friction
    is the gradient of a convex potential. Where the normal force vanishes
    the friction terms are switched off, as in the contact model. Newton
    steps are followed by an exact line search (a safeguarded Newton
    iteration on the directional derivative of ``l``), as in Drake's SAP
    solver: with a backtracking search the iterates bounce across the
    steep stick region instead of entering it.
    """
    values = _plain_problem(problem)
    v_safe = v_start if v_safe is None else v_safe
    for guess in ((v_start,) if v_safe is v_start else (v_start, v_safe)):
        quick = _newton_end_velocity(values, guess)
        if quick is not None:
            return quick, True
    c = problem.contact
    N, H0, v_f, kappa = values.N, values.H0, values.v_f, values.kappa
    eps2 = c.speed_regularization**2
    k_d, m, law = c.damping, c.tool_mass, c.normal_model
    phi_slope = (2.0 * c.poisson_ratio - 1.0) * 0.3 / c.radius

    def split(v):
        v_n = ops.dot(N, v)
        return v_n, ops.sub(v, ops.scale(v_n, N))

    def frozen(v):
        """Friction magnitude, viscous coefficient and lateral force at v.

        All are zero when the normal force at v is not positive: the
        contact model (and with it the viscous friction) switches off.
        """
        v_n, v_t = split(v)
        F_bar = values.normal_force(v)
        touching = ops.value_of(F_bar) > 0.0
        F_safe = ops.where(touching, F_bar, 1.0 + 0.0 * v_n)
        rate = ops.where(touching, -v_n, 0.0 * v_n)
        depth = law.depth_from_force(F_safe, rate)
        mu_bar = c.friction_coefficient * F_bar * (1.0 + phi_slope * depth)
        vt2 = ops.dot(v_t, v_t)
        magnitude = ops.where(touching,
                              m * kappa * vt2 / ops.sqrt(vt2 + eps2),
                              0.0 * vt2)
        viscous = ops.where(touching, k_d + 0.0 * vt2, 0.0 * vt2)
        return (mu_bar, viscous, ops.scale(magnitude, ops.cross(N, v_t)))

    def gradient(v, frozen_terms):
        mu_bar, viscous, lateral = frozen_terms
        _, v_t = split(v)
        inv_v = 1.0 / ops.sqrt(ops.dot(v_t, v_t) + eps2)
        g = ops.add(ops.matvec(H0, ops.sub(v, v_f)),
                    ops.scale(-values.normal_force(v), N),
                    ops.scale(mu_bar * inv_v + viscous, v_t),
                    ops.scale(-1.0, lateral))
        return g, v_t, inv_v, values.normal_stiffness(v)

    def hessian(v_t, inv_v, b, frozen_terms):
        mu_bar, viscous, _ = frozen_terms
        s = mu_bar * inv_v + viscous
        gamma = mu_bar * inv_v**3
        return tuple(tuple(
            H0[i][j] + b * N[i] * N[j]
            + s * ((1.0 if i == j else 0.0) - N[i] * N[j])
            - gamma * v_t[i] * v_t[j] for j in range(3)) for i in range(3))

    def slope_and_curvature(v, step, t, frozen_terms):
        trial = ops.add(v, ops.scale(t, step))
        g, v_t, inv_v, pressing = gradient(trial, frozen_terms)
        H = hessian(v_t, inv_v, pressing, frozen_terms)
        return ops.dot(g, step), ops.dot(step, ops.matvec(H, step))

    def line_search(v, step, frozen_terms, slope0):
        """Minimizer of l(v + t step) over t in (0, 1]."""
        d, dd = slope_and_curvature(v, step, 1.0, frozen_terms)
        full = ops.value_of(d) <= 0.0
        if ops.all_true(full):
            return 1.0
        lo, hi, t = 0.0 * d, 1.0 + 0.0 * d, 1.0 + 0.0 * d
        for _ in range(MAX_BACKTRACKS):
            hi = ops.where(d > 0.0, t, hi)
            lo = ops.where(d > 0.0, lo, t)
            newton = t - d / ops.where(dd > 0.0, dd, 1.0 + 0.0 * dd)
            inside = (dd > 0.0) & (newton > lo) & (newton < hi)
            t = ops.where(inside, newton, 0.5 * (lo + hi))
            d, dd = slope_and_curvature(v, step, t, frozen_terms)
            if ops.all_true(full | (abs(d) <= 1e-12 * abs(slope0))
                            | (hi - lo <= 1e-15)):
                break
        return ops.where(full, 1.0 + 0.0 * t, t)

    # Residuals are forces; their round-off floor is set by the largest
    # term of the equation, so the tolerance is relative to it.
    v = tuple(_plain(e) for e in v_safe)
    if not ops.all_true(np.isfinite(_knot_max(v))):
        v = values.v_f
    F_start = values.normal_force(v)
    scale = ops.maximum(ops.maximum(1.0 + 0.0 * F_start, F_start),
                        _knot_max(ops.matvec(H0, v_f)))
    tolerance = SOLVER_TOLERANCE * scale
    for _ in range(MAX_OUTER_ITERATIONS):
        frozen_terms = frozen(v)
        for _ in range(MAX_NEWTON_ITERATIONS):
            g, v_t, inv_v, pressing = gradient(v, frozen_terms)
            if ops.all_true(_knot_max(g) <= 0.1 * tolerance):
                break
            H = hessian(v_t, inv_v, pressing, frozen_terms)
            step = ops.scale(-1.0, ops.solve3(H, g))
            t = line_search(v, step, frozen_terms, ops.dot(g, step))
            v = ops.add(v, ops.scale(t, step))
        else:
            raise ContactStepError(
                "the contact step's inner Newton did not converge "
                f"(gradient {float(np.max(_knot_max(g))):.3g} N)")
        converged = _knot_max(values.residual(v)) <= tolerance
        if ops.all_true(converged):
            return v, False
    # No fixed point: the paper's viscous friction k_d v does not vanish
    # with F_z, so near lift-off the force can jump between pressing and
    # released. Where the free flight is consistent (the spring would be
    # in tension at v_f) the tool is released; anywhere else, fail.
    released = ops.value_of(values.normal_force(v_f)) <= 0.0
    if not ops.all_true(converged | released):
        raise ContactStepError(
            "the implicit contact step did not converge in "
            f"{MAX_OUTER_ITERATIONS} outer iterations (residual "
            f"{float(np.max(_knot_max(values.residual(v)))):.3g} N)")
    return tuple(ops.where(converged, v[i], v_f[i]) for i in range(3)), False


def tool_contact_step(p_E: tuple, rpy: tuple, v_E: tuple, rpy_dot: tuple,
                      F: tuple, tau_B: tuple, f_B: tuple, kappa, kappa_rate,
                      dt: float, tool: ToolInertia,
                      contact: ContactParameters,
                      N: tuple = (0.0, 0.0, 1.0),
                      v_guess: tuple | None = None,
                      linearly_implicit: bool = False) -> tuple:
    """``(p_E, rpy, v_E, rpy_dot, F)`` after one step of length ``dt``.

    ``v_guess`` (plain values) warm-starts the solve for the end-of-step
    tip velocity, e.g. the solution of the same step in the last rollout;
    the result does not depend on it. ``kappa_rate`` is unused by the step
    (the friction model is algebraic in the curvature) and kept for
    symmetry with the continuous model.

    ``linearly_implicit``: instead of solving the step equation, one
    Newton step on it from the velocity predicted with the current force,
    ``v_p = v_f + dt A F`` (:mod:`drake_softcto.robot.
    linearly_implicit_contact`, with the free tool's mobility ``A``), and
    ``F+ = (v+ - v_f) / (dt A)``: one 3x3 solve, no loop, no fallback.
    """
    kin = tool_kinematics(rpy, rpy_dot, tool)
    b_E, b_w = tool_accelerations(kin, tool, tau_B, f_B, _ZERO)
    A, A_w = mobilities(kin, tool)
    law = contact.normal_model
    active, F_s, rate_s = safe_contact_state(ops.dot(N, F), ops.dot(N, v_E),
                                             contact)
    v_f = ops.add(v_E, ops.scale(dt, b_E))
    problem = _StepProblem(
        tuple(tuple(e / dt for e in row) for row in _inverse3(A)), v_f,
        law.depth_from_force(F_s, rate_s), dt, N, kappa, contact)
    if linearly_implicit:
        v_pred = ops.add(v_f, ops.scale(dt, ops.matvec(A, F)))
        v_next = ops.sub(v_pred, ops.solve3(problem.jacobian(v_pred),
                                            problem.residual(v_pred)))
        F_next = ops.matvec(problem.H0, ops.sub(v_next, v_f))
        keep = np.asarray(ops.value_of(active), dtype=bool) & (
            np.asarray(ops.value_of(ops.dot(N, F_next))) > 0.0)
        if keep.ndim == 0:
            keep = bool(keep)
    else:
        v_next, keep = _implicit_end_velocity(problem, active, v_f, v_E,
                                              v_guess)
        F_next = problem.force(v_next)
    v_next = tuple(ops.where(keep, v_next[i], v_f[i]) for i in range(3))
    F_next = tuple(ops.where(keep, e, 0.0 * e) for e in F_next)

    w_dot = ops.add(ops.matvec(A_w, F_next), b_w)
    rpy_ddot = rpy_accelerations(rpy, kin, w_dot)
    rpy_dot_next = ops.add(rpy_dot, ops.scale(dt, rpy_ddot))
    p_next = ops.add(p_E, ops.scale(dt, v_next))
    rpy_next = ops.add(rpy, ops.scale(dt, rpy_dot_next))
    return p_next, rpy_next, v_next, rpy_dot_next, F_next


def _implicit_end_velocity(problem: _StepProblem, active, v_f, v_E,
                           v_guess):
    """The implicit step's end-of-step velocity and contact mask."""
    v_star, exact = _solve_end_velocity(
        problem, v_E if v_guess is None else v_guess, v_E)
    keep = np.asarray(ops.value_of(active), dtype=bool) & (
        np.asarray(ops.value_of(problem.normal_force(v_star))) > 0.0)
    if keep.ndim == 0:
        keep = bool(keep)
    # Exact Newton steps on the step equation from the robust solution.
    # The first squares the value error; with derivatives carried by the
    # inputs, each step makes them the implicit-function derivatives at
    # the current point, so a second one makes them exact at the solution.
    carried = not isinstance(v_f[0], (float, np.ndarray))
    v_next = v_star
    for _ in range(3 if carried else (0 if exact else 1)):
        v_next = ops.sub(v_next, ops.solve3(problem.jacobian(v_next),
                                            problem.residual(v_next)))
    return v_next, keep


def tool_contact_derivatives(p_E: tuple, rpy: tuple, v_E: tuple,
                             rpy_dot: tuple, F: tuple, tau_B: tuple,
                             f_B: tuple, kappa, kappa_rate,
                             tool: ToolInertia, contact: ContactParameters,
                             N: tuple = (0.0, 0.0, 1.0)) -> tuple:
    """Continuous time derivatives of the 15 tool + contact states.

    ``(v_E, rpy_dot, a_E, rpy_ddot, dF/dt)`` with the contact force
    applied to the tool only while in contact (what the ``ToolDynamics``
    and ``HertzContact`` systems compute together).
    """
    kin = tool_kinematics(rpy, rpy_dot, tool)
    G_a, G_n, g_0, active = contact_force_rate_coefficients(
        ops.dot(N, F), v_E, N, kappa, kappa_rate, contact)
    F_applied = tuple(ops.where(active, c, 0.0 * c) for c in F)
    a_E, w_dot = tool_accelerations(kin, tool, tau_B, f_B, F_applied)
    rpy_ddot = rpy_accelerations(rpy, kin, w_dot)
    F_dot = ops.add(ops.matvec(G_a, a_E), ops.scale(ops.dot(N, v_E), G_n),
                    g_0)
    return v_E, rpy_dot, a_E, rpy_ddot, F_dot
