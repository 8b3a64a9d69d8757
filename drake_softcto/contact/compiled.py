"""The linearly implicit contact step compiled (numba), with its partials.

The step of :mod:`drake_softcto.robot.linearly_implicit_contact`::

    F+ = F + S^-1 (Phi(v_p) - F),   S = I - dt Phi'(v_p) Lambda,

``Phi(v) = contact_force(F_z(d0 - dt N.v, -N.v), v)`` (paper Eq. contact
model, :mod:`~drake_softcto.contact.force_model`), ``d0`` the depth the
start force implies. The three normal laws of
:mod:`~drake_softcto.contact.normal_models` are coded by number
(:func:`law_parameters`). Derivatives are exact: ``Phi`` and the closed
form ``-Phi'`` are evaluated on forward-mode jets in the four variables
``theta = (v_p, d0)`` (value and four partials as a 5-tuple, so nothing
is allocated per operation), which gives ``dPhi/dtheta`` and the
curvature ``dPhi'/dtheta`` the Newton step's ``dS`` needs::

    d delta = S^-1 (dPhi - dF - dPhi'[.] (-dt Lambda) delta),

and ``d0(F_z, rate)`` by jets in ``(F_z, rate)``. The mobility ``dt
Lambda`` enters as plain values: its derivative is the caller's (it
contracts ``S^-1 Phi'`` with ``d(dt Lambda) delta``). Tested equal to
the scalar-generic step under BatchDual and Drake AutoDiff.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drake_softcto.contact.force_model import ContactParameters
from drake_softcto.contact.normal_models import (
    HertzModel,
    HuntCrossleyModel,
    KelvinVoigtModel,
)

HERTZ, KELVIN_VOIGT, HUNT_CROSSLEY = 0, 1, 2
#: Rows of :func:`law_parameters`.
NUM_PARAMETERS = 10


def law_parameters(contact: ContactParameters) -> np.ndarray:
    """``[law, a, b, c, mu, k_d, nu, R, m, eps]`` of ``contact``: ``a,
    b, c`` = ``E*, R_law, 0`` (Hertz), ``K, D, 0`` (Kelvin-Voigt), ``K,
    n, lambda`` (Hunt-Crossley)."""
    law = contact.normal_model
    if isinstance(law, HertzModel):
        head = (HERTZ, law.reduced_modulus, law.radius, 0.0)
    elif isinstance(law, KelvinVoigtModel):
        head = (KELVIN_VOIGT, law.stiffness_coefficient,
                law.damping_coefficient, 0.0)
    elif isinstance(law, HuntCrossleyModel):
        head = (HUNT_CROSSLEY, law.stiffness_coefficient, law.exponent,
                law.damping_coefficient)
    else:
        raise ValueError(f"contact.normal_model: no compiled form of "
                         f"{type(law).__name__} (valid: hertz, "
                         "kelvin_voigt, hunt_crossley)")
    return np.array(head + (contact.friction_coefficient, contact.damping,
                            contact.poisson_ratio, contact.radius,
                            contact.tool_mass,
                            contact.speed_regularization), dtype=float)


# -- jets: (value, d/dtheta_0..3) ------------------------------------------
@njit(cache=True, inline="always")
def _c(x):
    return (x, 0.0, 0.0, 0.0, 0.0)


@njit(cache=True, inline="always")
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4])


@njit(cache=True, inline="always")
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3], a[4] - b[4])


@njit(cache=True, inline="always")
def _sc(s, a):
    return (s * a[0], s * a[1], s * a[2], s * a[3], s * a[4])


@njit(cache=True, inline="always")
def _mul(a, b):
    x, y = a[0], b[0]
    return (x * y, x * b[1] + y * a[1], x * b[2] + y * a[2],
            x * b[3] + y * a[3], x * b[4] + y * a[4])


@njit(cache=True, inline="always")
def _chain(a, f, df):
    """``f(a)`` with ``f'(a) = df``."""
    return (f, df * a[1], df * a[2], df * a[3], df * a[4])


@njit(cache=True, inline="always")
def _div(a, b):
    return _mul(a, _chain(b, 1.0 / b[0], -1.0 / (b[0] * b[0])))


@njit(cache=True, inline="always")
def _sqrt(a):
    r = math.sqrt(a[0])
    return _chain(a, r, 0.5 / r)


@njit(cache=True, inline="always")
def _pow(a, p):
    r = a[0] ** p
    return _chain(a, r, p * a[0] ** (p - 1.0))


# -- the normal laws --------------------------------------------------------
@njit(cache=True)
def law_in_contact(prm, force, rate):
    """:func:`~drake_softcto.contact.normal_models.in_contact`."""
    law = int(prm[0])
    if not force > 0.0:
        return False
    if law == KELVIN_VOIGT:
        return force - prm[2] * rate > 0.0
    if law == HUNT_CROSSLEY:
        return prm[1] + prm[3] * rate > 0.0
    return True


@njit(cache=True)
def _depth_from_force(prm, f, r):
    law = int(prm[0])
    if law == HERTZ:
        return _pow(_sc(9.0 / (16.0 * prm[1] ** 2 * prm[2]), _mul(f, f)),
                    1.0 / 3.0)
    if law == KELVIN_VOIGT:
        return _sc(1.0 / prm[1], _sub(f, _sc(prm[2], r)))
    return _pow(_div(f, _add(_c(prm[1]), _sc(prm[3], r))), 1.0 / prm[2])


@njit(cache=True)
def _law(prm, d, r):
    """``(f, df/dd, df/d rate)`` at depth ``d`` and rate ``r`` (jets)."""
    law = int(prm[0])
    if law == HERTZ:
        E, R = prm[1], prm[2]
        sd = _sqrt(d)
        return (_sc(4.0 / 3.0 * E * math.sqrt(R), _mul(d, sd)),
                _sc(2.0 * E * math.sqrt(R), sd), _c(0.0))
    if law == KELVIN_VOIGT:
        return (_add(_sc(prm[1], d), _sc(prm[2], r)), _c(prm[1]),
                _c(prm[2]))
    K, n, lam = prm[1], prm[2], prm[3]
    dn = _pow(d, n)
    gain = _add(_c(K), _sc(lam, r))
    return (_mul(dn, gain), _sc(n, _mul(_pow(d, n - 1.0), gain)),
            _sc(lam, dn))


@njit(cache=True)
def depth_with_partials(prm, F_z, rate):
    """``(d0, dd0/dF_z, dd0/d rate)`` (the depth the force implies)."""
    d = _depth_from_force(prm, (F_z, 1.0, 0.0, 0.0, 0.0),
                          (rate, 0.0, 1.0, 0.0, 0.0))
    return d[0], d[1], d[2]


@njit(cache=True)
def _phi(prm, v0, v1, v2, depth0, N, dt, kappa, minus_jac):
    """``Phi`` (3 jets), and with ``minus_jac`` ``-Phi'`` (9 jets, row
    major) in closed form (as :func:`~drake_softcto.robot.
    linearly_implicit_contact.linearly_implicit_force_float`); None
    when the end-of-step depth or force is not positive."""
    n0, n1, n2 = N[0], N[1], N[2]
    v_n = _add(_add(_sc(n0, v0), _sc(n1, v1)), _sc(n2, v2))
    depth = _sub(depth0, _sc(dt, v_n))
    zero = _c(0.0)
    zero9 = (zero, zero, zero, zero, zero, zero, zero, zero, zero)
    if not depth[0] > 0.0:
        return False, (zero, zero, zero), zero9
    rate = _sc(-1.0, v_n)
    F_z, k, c = _law(prm, depth, rate)
    if not F_z[0] > 0.0:
        return False, (zero, zero, zero), zero9
    mu, kd, nu, R, m, eps = prm[4], prm[5], prm[6], prm[7], prm[8], prm[9]
    phi_slope = (2.0 * nu - 1.0) * 0.3 / R
    phi = _add(_c(1.0), _sc(phi_slope, depth))
    t0 = _sub(v0, _sc(n0, v_n))
    t1 = _sub(v1, _sc(n1, v_n))
    t2 = _sub(v2, _sc(n2, v_n))
    vt2 = _add(_add(_mul(t0, t0), _mul(t1, t1)), _mul(t2, t2))
    inv_v = _div(_c(1.0), _sqrt(_add(vt2, _c(eps * eps))))
    muFphi = _sc(mu, _mul(F_z, phi))
    s = _add(_mul(muFphi, inv_v), _c(kd))
    w = _mul(vt2, inv_v)
    l0 = _sub(_sc(n1, t2), _sc(n2, t1))
    l1 = _sub(_sc(n2, t0), _sc(n0, t2))
    l2 = _sub(_sc(n0, t1), _sc(n1, t0))
    lat = m * kappa
    lw = _sc(lat, w)
    Phi = (_add(_sub(_sc(n0, F_z), _mul(s, t0)), _mul(lw, l0)),
           _add(_sub(_sc(n1, F_z), _mul(s, t1)), _mul(lw, l1)),
           _add(_sub(_sc(n2, F_z), _mul(s, t2)), _mul(lw, l2)))
    if not minus_jac:
        return True, Phi, zero9
    inv_v3 = _mul(inv_v, _mul(inv_v, inv_v))
    gamma = _mul(muFphi, inv_v3)
    depth_term = _div(_sc(mu * phi_slope, _mul(F_z, inv_v)), k)
    zeta = _sub(_sc(2.0, inv_v), _mul(vt2, inv_v3))
    a = _add(_sc(mu, _mul(phi, inv_v)), depth_term)
    k_v = _add(_sc(dt, k), c)
    c_n = _sub(k_v, s)
    c_r = _sub(_mul(depth_term, c), _mul(k_v, a))
    r = (_sub(_sc(n0, c_r), _mul(gamma, t0)),
         _sub(_sc(n1, c_r), _mul(gamma, t1)),
         _sub(_sc(n2, c_r), _mul(gamma, t2)))
    c_g = _sc(-lat, zeta)
    c_x = lw
    t = (t0, t1, t2)
    ll = (l0, l1, l2)
    nn = (n0, n1, n2)
    # s I - m kappa w [N]x, row by row.
    sk = ((s, _sc(n2, c_x), _sc(-n1, c_x)),
          (_sc(-n2, c_x), s, _sc(n0, c_x)),
          (_sc(n1, c_x), _sc(-n0, c_x), s))
    P = []
    for i in range(3):
        cn, cg = _sc(nn[i], c_n), _mul(c_g, ll[i])
        for j in range(3):
            P.append(_add(_add(_add(_sc(nn[j], cn), _mul(t[i], r[j])),
                               _mul(cg, t[j])), sk[i][j]))
    return True, Phi, (P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7],
                       P[8])


@njit(cache=True)
def _inverse3(S, inv):
    """``inv = S^-1`` (3x3) by cofactors."""
    c00 = S[1, 1] * S[2, 2] - S[1, 2] * S[2, 1]
    c01 = S[1, 2] * S[2, 0] - S[1, 0] * S[2, 2]
    c02 = S[1, 0] * S[2, 1] - S[1, 1] * S[2, 0]
    det = S[0, 0] * c00 + S[0, 1] * c01 + S[0, 2] * c02
    inv[0, 0], inv[1, 0], inv[2, 0] = c00 / det, c01 / det, c02 / det
    inv[0, 1] = (S[0, 2] * S[2, 1] - S[0, 1] * S[2, 2]) / det
    inv[1, 1] = (S[0, 0] * S[2, 2] - S[0, 2] * S[2, 0]) / det
    inv[2, 1] = (S[0, 1] * S[2, 0] - S[0, 0] * S[2, 1]) / det
    inv[0, 2] = (S[0, 1] * S[1, 2] - S[0, 2] * S[1, 1]) / det
    inv[1, 2] = (S[0, 2] * S[1, 0] - S[0, 0] * S[1, 2]) / det
    inv[2, 2] = (S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]) / det


@njit(cache=True)
def contact_step(prm, F, v_E, v_p, mob_dt, kappa, dt, N, dF_dy,
                 S_inv_phi, derivatives, N_start, depth_loss, dF_dd0,
                 d0_partials):
    """``F+`` (3,) of the step; with ``derivatives`` also ``dF+/dy`` into
    ``dF_dy`` (3, 9), ``y = (v_E, F, v_p)``, ``S^-1 Phi'`` into
    ``S_inv_phi`` (3, 3), ``dF+/dd0`` into ``dF_dd0`` (3,) and ``(dd0/dF_z,
    dd0/d rate)`` into ``d0_partials`` (2,) (all zero where contact is
    lost). The start depth is the force's along ``N_start`` less
    ``depth_loss``; ``Phi`` and ``S`` use ``N`` (on the plane both
    normals are ``N`` and the loss 0; on a curved surface,
    :mod:`~drake_softcto.welded.dynamics`, the tip's normal at the
    start and at the predicted end, and the loss that makes the end depth
    the geometric one). Returns ``(F+, keep)``."""
    F_next = np.zeros(3)
    if derivatives:
        dF_dy[:] = 0.0
        S_inv_phi[:] = 0.0
        dF_dd0[:] = 0.0
        d0_partials[:] = 0.0
    F_z = N_start[0] * F[0] + N_start[1] * F[1] + N_start[2] * F[2]
    rate = -(N_start[0] * v_E[0] + N_start[1] * v_E[1]
             + N_start[2] * v_E[2])
    if not law_in_contact(prm, F_z, rate):
        return F_next, False
    d0, d0_F, d0_r = depth_with_partials(prm, F_z, rate)
    d0 -= depth_loss
    pressing, Phi, P = _phi(
        prm, (v_p[0], 1.0, 0.0, 0.0, 0.0), (v_p[1], 0.0, 1.0, 0.0, 0.0),
        (v_p[2], 0.0, 0.0, 1.0, 0.0), (d0, 0.0, 0.0, 0.0, 1.0), N, dt,
        kappa, True)
    if not pressing:
        return F_next, False
    S = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                acc += P[3 * i + k][0] * mob_dt[k, j]
            S[i, j] = acc + (1.0 if i == j else 0.0)
    inv = np.empty((3, 3))
    _inverse3(S, inv)
    r0, r1, r2 = Phi[0][0] - F[0], Phi[1][0] - F[1], Phi[2][0] - F[2]
    delta = np.empty(3)
    for i in range(3):
        delta[i] = inv[i, 0] * r0 + inv[i, 1] * r1 + inv[i, 2] * r2
        F_next[i] = F[i] + delta[i]
    if not N[0] * F_next[0] + N[1] * F_next[1] + N[2] * F_next[2] > 0.0:
        F_next[:] = 0.0
        return F_next, False
    if not derivatives:
        return F_next, True
    # d delta / d theta = S^-1 (dPhi - dP (dt Lambda) delta).
    Md = np.empty(3)
    for k in range(3):
        Md[k] = (mob_dt[k, 0] * delta[0] + mob_dt[k, 1] * delta[1]
                 + mob_dt[k, 2] * delta[2])
    rhs = np.empty((3, 4))
    for i in range(3):
        for m in range(4):
            acc = Phi[i][m + 1]
            for k in range(3):
                acc -= P[3 * i + k][m + 1] * Md[k]
            rhs[i, m] = acc
    for i in range(3):
        d_th = np.zeros(4)
        for m in range(4):
            d_th[m] = (inv[i, 0] * rhs[0, m] + inv[i, 1] * rhs[1, m]
                       + inv[i, 2] * rhs[2, m])
        for j in range(3):
            # v_E (through d0's rate), F (direct and through d0), v_p.
            dF_dy[i, j] = -d_th[3] * d0_r * N_start[j]
            dF_dy[i, 3 + j] = ((1.0 if i == j else 0.0) - inv[i, j]
                               + d_th[3] * d0_F * N_start[j])
            dF_dy[i, 6 + j] = d_th[j]
            # S^-1 Phi' = -S^-1 P.
            S_inv_phi[i, j] = -(inv[i, 0] * P[j][0] + inv[i, 1] * P[3 + j][0]
                                + inv[i, 2] * P[6 + j][0])
        dF_dd0[i] = d_th[3]
    d0_partials[0], d0_partials[1] = d0_F, d0_r
    return F_next, True
