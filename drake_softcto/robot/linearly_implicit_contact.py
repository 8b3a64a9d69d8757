"""The linearly implicit contact step: one 3x3 linear solve per knot.

The end-of-step contact force ``F+`` of the implicit step (the normal law
at the end-of-step depth ``d0 - dt N.v+`` and rate, the friction model at
the end-of-step tip velocity ``v+``; see
:mod:`drake_softcto.robot.tool_contact_step`) solves::

    R(F+) = F+ - Phi(v_f + dt Lambda F+) = 0,

with ``v_f`` the tip's end-of-step velocity without contact force,
``Lambda = J M^-1 J^T`` the tip's mobility (the welded arm's operational
space inverse inertia; the free tool's ``A`` in the paper's model) and
``Phi(v) = contact_force(F_z(d0 - dt N.v, -N.v), v)``. The linearly
implicit (Rosenbrock-Euler) step takes one Newton step on it from the
current force, i.e. linearizes ``Phi`` at the velocity predicted with
the current force, ``v_p = v_f + dt Lambda F``::

    F+ = F + S^-1 (Phi(v_p) - F),   S = I - dt Phi'(v_p) Lambda,

no loop and no fallback. Contact is lost (``F+ = 0``) when ``N.F <= 0``
at the start or ``N.F+ <= 0``.

Stability. For a linear normal law and a frozen friction direction the
step is backward Euler on the contact (spring and dampers implicit
against the mobility), stable at any ``dt``; the nonlinear laws add an
error of second order in ``Phi'' (v+ - v_p)^2`` per step (the step's own
definition, which the derivatives differentiate). It converges to the
implicit step as ``dt -> 0`` (tested against the Newton solution).

Scalar-generic through :mod:`drake_softcto.autodiff.ops`: float arrays
over knots for values, BatchDual for derivatives.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from drake_softcto.autodiff import ops
from drake_softcto.contact.force_model import (
    ContactParameters,
    safe_contact_state,
)
from drake_softcto.contact.normal_models import in_contact
from drake_softcto.robot.tool_contact_step import _StepProblem

_ZERO3 = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
_EYE = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def linearly_implicit_force(F: tuple, v_start: tuple, v_pred: tuple,
                            mobility_dt: tuple, kappa, dt: float,
                            contact: ContactParameters,
                            N: tuple = (0.0, 0.0, 1.0),
                            depth_loss=None, N_start=None) -> tuple:
    """``(F+, S, Phi_v)`` of the step (module docstring).

    ``F`` the force at the start, ``v_start`` the tip velocity at the
    start (the depth implied by the force uses its rate), ``v_pred`` the
    predicted end-of-step tip velocity ``v_p``, ``mobility_dt`` the 3x3
    ``dt Lambda`` (plain values: its derivatives are the caller's).
    On a curved surface (:mod:`~drake_softcto.welded.dynamics`)
    the start depth is the force's along ``N_start`` (the normal at the
    start) less ``depth_loss``, and ``N`` the normal at the predicted
    end (``None``, 0: ``N`` and no loss, the plane).
    Returns ``F+`` and the plain-valued ``S`` and ``Phi'(v_p)``.
    """
    N0 = N if N_start is None else N_start
    active, F_s, rate_s = safe_contact_state(ops.dot(N0, F),
                                             ops.dot(N0, v_start), contact)
    depth0 = contact.normal_model.depth_from_force(F_s, rate_s)
    if depth_loss is not None:
        depth0 = depth0 - depth_loss
    problem = _StepProblem(_ZERO3, v_pred, depth0, dt, N, kappa, contact)
    # With H0 = 0 the step problem's Jacobian is -Phi'.
    phi, minus_phi_v = problem.force_and_jacobian(v_pred)
    S = ops.mat_add(((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
                    ops.matmul(minus_phi_v, mobility_dt))
    delta = ops.solve3(S, ops.sub(phi, F))
    F_next = ops.add(F, delta)
    keep = active & (ops.value_of(ops.dot(N, F_next)) > 0.0)
    if type(keep) is bool:  # one float knot (the rollouts' hot path)
        return (F_next if keep else (0.0, 0.0, 0.0)), S, tuple(
            (-a, -b, -c) for a, b, c in minus_phi_v), keep
    F_next = tuple(ops.where(keep, c, 0.0 * c) for c in F_next)
    plain = tuple(tuple(ops.value_of(e) for e in row) for row in S)
    phi_v = tuple(tuple(-ops.value_of(e) for e in row)
                  for row in minus_phi_v)
    return F_next, plain, phi_v, keep


def linearly_implicit_force_float(F: Sequence[float],
                                  v_start: Sequence[float],
                                  v_pred: Sequence[float],
                                  mobility_dt: Sequence[Sequence[float]],
                                  kappa: float, dt: float,
                                  contact: ContactParameters,
                                  N: tuple = (0.0, 0.0, 1.0),
                                  depth_loss: float = 0.0,
                                  N_start: tuple | None = None) -> tuple:
    """``F+`` of :func:`linearly_implicit_force` at one knot in Python
    floats, the rollouts' hot path (~4x faster than the generic code on
    floats; equal to it to round-off, tested).

    The same step written out: the depth implied by ``F`` (lost contact:
    ``F+ = 0``); the normal law at the end-of-step depth ``d0 - dt N.v_p``
    and rate ``-N.v_p``, pressing or ``F+ = 0``; ``Phi(v_p)`` and ``Phi'
    = dPhi/dv - (dt k + c) (dPhi/dF_z) N^T`` from :func:`~drake_softcto.
    contact.force_model.contact_force_with_partials` (with ``(dPhi/dv_t)
    P_t`` expanded: ``v_t`` and ``N x v_t`` are normal to ``N``); one
    3x3 solve by Cramer's rule. Vectors as 3 floats (tuples or lists),
    ``mobility_dt`` as rows of ``dt Lambda``; ``depth_loss`` and
    ``N_start`` as in :func:`linearly_implicit_force`.
    """
    law = contact.normal_model
    s0, s1, s2 = N if N_start is None else N_start
    F_z = s0 * F[0] + s1 * F[1] + s2 * F[2]
    rate = -(s0 * v_start[0] + s1 * v_start[1] + s2 * v_start[2])
    n0, n1, n2 = N
    if not in_contact(law, F_z, rate):
        return (0.0, 0.0, 0.0)
    depth0 = law.depth_from_force(F_z, rate) - depth_loss
    v0, v1, v2 = v_pred
    v_n = n0 * v0 + n1 * v1 + n2 * v2
    depth = depth0 - dt * v_n
    if not depth > 0.0:
        return (0.0, 0.0, 0.0)
    F_z = law.force(depth, -v_n)
    if not F_z > 0.0:  # pressing (then each law admits the depth)
        return (0.0, 0.0, 0.0)
    # The friction model at (F_z, v_p) and its partials; its depth
    # f^-1(F_z) is ``depth`` (to round-off).
    k, c = law.stiffness(depth, -v_n), law.damping(depth, -v_n)
    k_v = dt * k + c
    mu, m = contact.friction_coefficient, contact.tool_mass
    phi_slope = (2.0 * contact.poisson_ratio - 1.0) * 0.3 / contact.radius
    phi = 1.0 + phi_slope * depth
    t0, t1, t2 = v0 - v_n * n0, v1 - v_n * n1, v2 - v_n * n2
    vt2 = t0 * t0 + t1 * t1 + t2 * t2
    inv_v = 1.0 / math.sqrt(vt2 + contact.speed_regularization**2)
    s = mu * F_z * phi * inv_v + contact.damping
    gamma = mu * F_z * phi * inv_v**3
    depth_term = mu * F_z * phi_slope * inv_v / k
    w = vt2 * inv_v
    zeta = 2.0 * inv_v - vt2 * inv_v**3
    l0, l1, l2 = n1 * t2 - n2 * t1, n2 * t0 - n0 * t2, n0 * t1 - n1 * t0
    lateral = m * kappa
    a = mu * phi * inv_v + depth_term  # -(dPhi/dF_z) along v_t
    phi_F = (F_z * n0 - s * t0 + lateral * w * l0,
             F_z * n1 - s * t1 + lateral * w * l1,
             F_z * n2 - s * t2 + lateral * w * l2)
    # -Phi' = -(dPhi/dv) + k_v (dPhi/dF_z) N^T
    #       = s I + (k_v - s) N N^T + v_t r^T + n_lat g^T - m kappa w [N]x,
    # r = (depth_term c - k_v a) N - gamma v_t, g = -m kappa zeta v_t.
    c_n, c_r = k_v - s, depth_term * c - k_v * a
    r0, r1, r2 = c_r * n0 - gamma * t0, c_r * n1 - gamma * t1, \
        c_r * n2 - gamma * t2
    c_g, c_x = -lateral * zeta, lateral * w
    P = []  # rows of -Phi'; sk: those of s I - m kappa w [N]x
    for ni, ti, li, sk in ((n0, t0, l0, (s, c_x * n2, -c_x * n1)),
                           (n1, t1, l1, (-c_x * n2, s, c_x * n0)),
                           (n2, t2, l2, (c_x * n1, -c_x * n0, s))):
        cn, cg = c_n * ni, c_g * li
        P.append((cn * n0 + ti * r0 + cg * t0 + sk[0],
                  cn * n1 + ti * r1 + cg * t1 + sk[1],
                  cn * n2 + ti * r2 + cg * t2 + sk[2]))
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = mobility_dt
    S = tuple((p0 * m00 + p1 * m10 + p2 * m20 + e0,
               p0 * m01 + p1 * m11 + p2 * m21 + e1,
               p0 * m02 + p1 * m12 + p2 * m22 + e2)
              for (p0, p1, p2), (e0, e1, e2) in zip(P, _EYE, strict=True))
    delta = ops.solve3(S, (phi_F[0] - F[0], phi_F[1] - F[1],
                           phi_F[2] - F[2]))
    F_next = (F[0] + delta[0], F[1] + delta[1], F[2] + delta[2])
    if not n0 * F_next[0] + n1 * F_next[1] + n2 * F_next[2] > 0.0:
        return (0.0, 0.0, 0.0)
    return F_next
