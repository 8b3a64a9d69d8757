"""The contact-force vector and its dynamics (paper Eq. contact model).

The force the pad exerts on the tool, in world (see
:mod:`drake_softcto.conventions`), is

    F_e = F_z N  -  s v_t  +  m kappa |v_t|^2 (N x v_t) / v_eps,
    s   = mu F_z phi(d) / v_eps + k_d,
    phi = 1 + (2 nu - 1) 3 d / (10 R)     (paper Eq. friction_model),

with ``v_t`` the tangential velocity of the contact point,
``v_eps = sqrt(|v_t|^2 + eps^2)`` a regularized speed (friction is
smooth at rest, and ``|F_t| = mu F_z phi + k_d v`` once ``v >> eps``),
``kappa`` the signed path curvature (positive when the path turns left
about ``N``, so the lateral term points at the centre: paper Eq.
friction_dyn_orthogonal with ``F_r = m v^2 kappa``).

Its time derivative (paper Eq. contact model) is the exact derivative of
that expression. Besides the paper's terms it carries the rotation of the
tangent frame, ``-s a_t`` and ``m kappa w (N x a_t)`` (the paper's
``F_t dn_v/dt`` and ``F_r dn_perp/dt``, which it drops: without them the
friction stops opposing the velocity on a curved path), and
``dF_z/dt = (df/dd) dd/dt + (df/dd') d^2d/dt^2``, ``dd/dt = -N.v``
(the paper's ``dd/dt = N.v`` has the wrong sign for a depth).

The derivative is affine in the contact-point acceleration ``a`` and in
the normal velocity ``v_n = N.v``::

    dF_e/dt = G_a a + G_n v_n + g_0,

with coefficients that depend on ``(F_z, v_t, kappa, dkappa/dt)`` only.
The discrete dynamics use this to treat the stiff couplings implicitly.

Lost contact: when ``F_z <= 0`` (or the law admits no positive depth) the
force and its rate are zero. ``F_z = 0`` is a fixed point of the Hertz
dynamics ``dF_z/dt = (6 E*^2 R F_z)^(1/3) dd/dt`` and its gain
``d(dF_z/dt)/dF_z ~ F_z^(-2/3)`` is unbounded there, so the model cannot
re-establish contact by itself: planners keep ``F_z >= F_min > 0``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from drake_softcto.autodiff import ops
from drake_softcto.contact.normal_models import (
    HertzModel,
    NormalForceModel,
    in_contact,
)
from drake_softcto.validation import (
    require_finite_positive,
    require_nonnegative,
    require_poisson_ratio,
)


@dataclass(frozen=True)
class ContactParameters:
    """Parameters of the tool–pad contact.

    Attributes:
        normal_model: the normal law (Hertz by default).
        friction_coefficient: Coulomb coefficient mu [-].
        damping: tangential viscous coefficient k_d [N s/m].
        poisson_ratio: of the pad, nu in (-1, 0.5].
        radius: tool tip radius R [m].
        tool_mass: m [kg], in the lateral (centripetal) force.
        speed_regularization: eps [m/s] of ``v_eps``.
    """

    normal_model: NormalForceModel
    friction_coefficient: float
    damping: float
    poisson_ratio: float
    radius: float
    tool_mass: float
    speed_regularization: float = 1e-3

    def __post_init__(self) -> None:
        require_nonnegative("friction_coefficient", self.friction_coefficient)
        require_nonnegative("damping", self.damping)
        require_poisson_ratio("poisson_ratio", self.poisson_ratio)
        require_finite_positive("radius", self.radius)
        require_finite_positive("tool_mass", self.tool_mass)
        require_finite_positive("speed_regularization",
                                self.speed_regularization)

    @classmethod
    def hertz(cls, reduced_modulus: float, poisson_ratio: float,
              radius: float, friction_coefficient: float, damping: float,
              tool_mass: float,
              speed_regularization: float = 1e-3) -> ContactParameters:
        return cls(HertzModel(reduced_modulus, radius), friction_coefficient,
                   damping, poisson_ratio, radius, tool_mass,
                   speed_regularization)


def _split_velocity(v, N):
    v_n = ops.dot(N, v)
    v_t = ops.sub(v, ops.scale(v_n, N))
    return v_n, v_t


def safe_contact_state(F_z, v_n, params):
    """``(active, F_z_safe, depth_rate_safe)``: the contact mask, and
    values that keep the unused branch of a masked computation finite."""
    active = in_contact(params.normal_model, F_z, -v_n)
    F_s = ops.where(active, F_z, 1.0)
    rate_s = ops.where(active, -v_n, 0.0 * v_n)
    return active, F_s, rate_s


def _mask(active, vec):
    if isinstance(active, bool):  # one float knot: no selection needed
        return tuple(vec) if active else tuple(0.0 * c for c in vec)
    return tuple(ops.where(active, c, 0.0 * c) for c in vec)


def model_depth(F_z: Any, v_n: Any, params: ContactParameters) -> Any:
    """Depth implied by the force state: ``d = f^-1(F_z, -v_n)``."""
    active, F_s, rate_s = safe_contact_state(F_z, v_n, params)
    d = params.normal_model.depth_from_force(F_s, rate_s)
    return ops.where(active, d, 0.0 * d)


def contact_force(F_z: Any, v: tuple, N: tuple, kappa: Any,
                  params: ContactParameters) -> tuple:
    """The algebraic force ``F_e(F_z, v_t, kappa)`` (module docstring)."""
    v_n, v_t = _split_velocity(v, N)
    active, F_s, rate_s = safe_contact_state(F_z, v_n, params)
    d = params.normal_model.depth_from_force(F_s, rate_s)
    phi = 1.0 + (2.0 * params.poisson_ratio - 1.0) * 0.3 * d / params.radius
    vt2 = ops.dot(v_t, v_t)
    v_eps = ops.sqrt(vt2 + params.speed_regularization**2)
    s = params.friction_coefficient * F_s * phi / v_eps + params.damping
    lateral = params.tool_mass * kappa * vt2 / v_eps
    F = ops.add(ops.scale(F_s, N), ops.scale(-s, v_t),
                ops.scale(lateral, ops.cross(N, v_t)))
    return _mask(active, F)


def contact_force_with_partials(F_z: Any, v: tuple, N: tuple, kappa: Any,
                                params: ContactParameters
                                ) -> tuple[tuple, tuple, tuple]:
    """``(F_e, dF_e/dF_z, dF_e/dv)``: :func:`contact_force` and its exact
    partials from one evaluation of their common terms.

    ``F_e`` depends on ``F_z`` directly and through the depth
    ``d = f^-1(F_z, -N.v)`` in the friction factor (``dd/dF_z = 1/k``,
    ``dd/dv = (c/k) N`` with ``k = df/dd``, ``c = df/d(dd/dt)``), and on
    the velocity through ``v_t``, ``v_eps`` and that depth.
    """
    v_n, v_t = _split_velocity(v, N)
    active, F_s, rate_s = safe_contact_state(F_z, v_n, params)
    law = params.normal_model
    d = law.depth_from_force(F_s, rate_s)
    k = law.stiffness(d, rate_s)
    c = law.damping(d, rate_s)
    mu, m = params.friction_coefficient, params.tool_mass
    phi_slope = (2.0 * params.poisson_ratio - 1.0) * 0.3 / params.radius
    phi = 1.0 + phi_slope * d
    vt2 = ops.dot(v_t, v_t)
    v_eps = ops.sqrt(vt2 + params.speed_regularization**2)
    inv_v = 1.0 / v_eps
    s = mu * F_s * phi * inv_v + params.damping
    gamma = mu * F_s * phi * inv_v**3
    depth_term = mu * F_s * phi_slope * inv_v / k  # -(d s/d d) / k
    n_lat = ops.cross(N, v_t)
    w = vt2 * inv_v
    zeta = 2.0 * inv_v - vt2 * inv_v**3
    skew_N = ops.skew(N)
    d_dFz = ops.sub(N, ops.scale(mu * phi * inv_v + depth_term, v_t))
    # d(F_tan + F_lat)/dv_t, then times P_t because v_t = P_t v.
    d_dvt = tuple(tuple(
        (-s if i == j else 0.0) + gamma * v_t[i] * v_t[j]
        + m * kappa * (zeta * n_lat[i] * v_t[j] + w * skew_N[i][j])
        for j in range(3)) for i in range(3))
    P_t = tuple(tuple((1.0 if i == j else 0.0) - N[i] * N[j]
                      for j in range(3)) for i in range(3))
    d_dv = ops.mat_add(ops.matmul(d_dvt, P_t),
                       ops.outer(ops.scale(-depth_term * c, v_t), N))
    rows = tuple(_mask(active, row) for row in d_dv)
    F = ops.add(ops.scale(F_s, N), ops.scale(-s, v_t),
                ops.scale(m * kappa * w, n_lat))
    return _mask(active, F), _mask(active, d_dFz), rows


def contact_force_rate_coefficients(
        F_z: Any, v: tuple, N: tuple, kappa: Any, kappa_rate: Any,
        params: ContactParameters) -> tuple[tuple, tuple, tuple, Any]:
    """``(G_a, G_n, g_0, active)`` with ``dF/dt = G_a a + G_n v_n + g_0``.

    ``G_a`` is a 3x3 tuple of rows, ``G_n`` and ``g_0`` are 3-vectors and
    ``active`` is the contact mask (all coefficients are zero without
    contact). Derivation in the module docstring.
    """
    v_n, v_t = _split_velocity(v, N)
    active, F_s, rate_s = safe_contact_state(F_z, v_n, params)
    law = params.normal_model
    d = law.depth_from_force(F_s, rate_s)
    k = law.stiffness(d, rate_s)
    c = law.damping(d, rate_s)
    mu, R, m = params.friction_coefficient, params.radius, params.tool_mass
    phi_slope = (2.0 * params.poisson_ratio - 1.0) * 0.3 / R
    phi = 1.0 + phi_slope * d
    vt2 = ops.dot(v_t, v_t)
    v_eps = ops.sqrt(vt2 + params.speed_regularization**2)
    inv_v = 1.0 / v_eps
    s = mu * F_s * phi * inv_v + params.damping
    alpha = mu * phi * inv_v
    beta = mu * F_s * phi_slope * inv_v
    gamma = mu * F_s * phi * inv_v**3
    n_lat = ops.cross(N, v_t)
    w = vt2 * inv_v
    zeta = 2.0 * inv_v - vt2 * inv_v**3

    G_n = ops.add(ops.scale(-k, N), ops.scale(alpha * k + beta, v_t))
    row_t = ops.add(ops.scale(alpha * c, N), ops.scale(gamma, v_t))
    skew_N = ops.skew(N)
    G_a = []
    for i in range(3):
        row = []
        for j in range(3):
            p_t = (1.0 if i == j else 0.0) - N[i] * N[j]
            row.append(-c * N[i] * N[j] + v_t[i] * row_t[j] - s * p_t
                       + m * kappa * (zeta * n_lat[i] * v_t[j]
                                      + w * skew_N[i][j]))
        G_a.append(_mask(active, row))
    g_0 = ops.scale(m * kappa_rate * w, n_lat)
    return tuple(G_a), _mask(active, G_n), _mask(active, g_0), active


def contact_force_rate(F_z: Any, v: tuple, a: tuple, N: tuple, kappa: Any,
                       kappa_rate: Any, params: ContactParameters) -> tuple:
    """``dF_e/dt`` for contact-point velocity ``v`` and acceleration ``a``."""
    G_a, G_n, g_0, _ = contact_force_rate_coefficients(
        F_z, v, N, kappa, kappa_rate, params)
    v_n = ops.dot(N, v)
    return ops.add(ops.matvec(G_a, a), ops.scale(v_n, G_n), g_0)
