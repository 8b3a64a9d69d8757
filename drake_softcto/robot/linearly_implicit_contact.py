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

from drake_softcto.autodiff import ops
from drake_softcto.contact.force_model import (
    ContactParameters,
    safe_contact_state,
)
from drake_softcto.robot.tool_contact_step import _StepProblem

_ZERO3 = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def linearly_implicit_force(F: tuple, v_start: tuple, v_pred: tuple,
                            mobility_dt: tuple, kappa, dt: float,
                            contact: ContactParameters,
                            N: tuple = (0.0, 0.0, 1.0)) -> tuple:
    """``(F+, S, Phi_v)`` of the step (module docstring).

    ``F`` the force at the start, ``v_start`` the tip velocity at the
    start (the depth implied by the force uses its rate), ``v_pred`` the
    predicted end-of-step tip velocity ``v_p``, ``mobility_dt`` the 3x3
    ``dt Lambda`` (plain values: its derivatives are the caller's).
    Returns ``F+`` and the plain-valued ``S`` and ``Phi'(v_p)``.
    """
    active, F_s, rate_s = safe_contact_state(ops.dot(N, F),
                                             ops.dot(N, v_start), contact)
    depth0 = contact.normal_model.depth_from_force(F_s, rate_s)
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
