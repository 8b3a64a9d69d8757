"""The welded model's cost (:class:`~drake_softcto.problem.costs.
WeldedTrackingCost`) compiled (numba): its values and Gauss-Newton
derivatives over the knots in one call each, the same terms and
equations as the numpy methods (which stay the reference the tests
compare against). Per knot ``i`` the caller passes the targets already
gathered at that knot (``*_t``), the local frame ``R_d`` (identity on the
plane) and the knot's factor ``kw``; ``ok`` is False when a rotation
error is within 1e-6 of pi (the SO(3) log is not smooth there).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _log_error(R, R_d, theta) -> bool:
    """``theta = log(R R_d')`` (:func:`~drake_softcto.problem.so3.log`)."""
    E = R @ R_d.T
    cos = min(1.0, max(-1.0, (E[0, 0] + E[1, 1] + E[2, 2] - 1.0) / 2.0))
    angle = math.acos(cos)
    if angle > math.pi - 1e-6:
        return False
    if angle < 1e-4:
        factor = 0.5 + angle * angle / 12.0
    else:
        factor = angle / (2.0 * math.sin(angle))
    theta[0] = (E[2, 1] - E[1, 2]) * factor
    theta[1] = (E[0, 2] - E[2, 0]) * factor
    theta[2] = (E[1, 0] - E[0, 1]) * factor
    return True


@njit(cache=True)
def _left_jacobian_inverse(theta, out) -> None:
    """``J_l^-1(theta)`` (:func:`~drake_softcto.problem.so3.
    left_jacobian_inverse`)."""
    angle = math.sqrt(theta[0] ** 2 + theta[1] ** 2 + theta[2] ** 2)
    if angle < 1e-4:
        c = 1.0 / 12.0 + angle * angle / 720.0
    else:
        c = (1.0 / angle**2
             - (1.0 + math.cos(angle)) / (2.0 * angle * math.sin(angle)))
    S = np.zeros((3, 3))
    S[0, 1], S[0, 2] = -theta[2], theta[1]
    S[1, 0], S[1, 2] = theta[2], -theta[0]
    S[2, 0], S[2, 1] = -theta[1], theta[0]
    SS = S @ S
    for a in range(3):
        for b in range(3):
            out[a, b] = (1.0 if a == b else 0.0) - 0.5 * S[a, b] \
                + c * SS[a, b]


@njit(cache=True)
def _force_residual(i, x, force_t, R_d, curved, r_F) -> None:
    """The force residual at row ``i`` into ``r_F`` (in the local frame,
    ``R_d' e``, when ``curved``)."""
    e = np.empty(3)
    for a in range(3):
        e[a] = x[i, 14 + a] - force_t[i, a]
    for a in range(3):
        if curved:
            r_F[a] = R_d[i, 0, a] * e[0] + R_d[i, 1, a] * e[1] \
                + R_d[i, 2, a] * e[2]
        else:
            r_F[a] = e[a]


@njit(cache=True)
def _state_terms(i, x, p_WE, v_WE, w_WT, force_t, p_t, v_t, w_t, q_t, qd_t,
                 R_d, curved, W_F, weights, r_F):
    """The force residual into ``r_F`` (:func:`_force_residual`) and the
    value of the quadratic state terms at row ``i``."""
    w_tp, w_tv, w_tav, w_jp, w_jv = (weights[0], weights[1], weights[2],
                                     weights[3], weights[4])
    _force_residual(i, x, force_t, R_d, curved, r_F)
    value = 0.0
    for a in range(3):
        value += W_F[a] * r_F[a] ** 2
        value += w_tp * (p_WE[i, a] - p_t[i, a]) ** 2
        value += w_tv * (v_WE[i, a] - v_t[i, a]) ** 2
        value += w_tav * (w_WT[i, a] - w_t[i, a]) ** 2
    for j in range(7):
        value += w_jp * (x[i, j] - q_t[i, j]) ** 2
        value += w_jv * (x[i, 7 + j] - qd_t[i, j]) ** 2
    return 0.5 * value


@njit(cache=True)
def cost_values(x, u, p_WE, v_WE, w_WT, R_WT, wrench, force_t, p_t, v_t,
                w_t, q_t, qd_t, u_t, R_d, curved, kw, W_F, weights, pose,
                R_W, R_tau, cost) -> bool:
    """Cost per knot into ``cost`` (:meth:`~drake_softcto.problem.costs.
    WeldedTrackingCost.calc`); ``weights`` = (tip position, tip velocity,
    tool angular velocity, joint posture, joint velocity), ``pose`` =
    (pose tracking, its smoothing delta, orientation weight w_R)."""
    r_F = np.empty(3)
    theta = np.empty(3)
    P, delta, w_R = pose[0], pose[1], pose[2]
    for i in range(x.shape[0]):
        value = _state_terms(i, x, p_WE, v_WE, w_WT, force_t, p_t, v_t,
                             w_t, q_t, qd_t, R_d, curved, W_F, weights, r_F)
        s = 0.0
        for a in range(3):
            s += (p_WE[i, a] - p_t[i, a]) ** 2
        value += P * (math.sqrt(s + delta * delta) - delta)
        if not _log_error(R_WT[i], R_d[i], theta):
            return False
        value += 0.5 * w_R * (theta[0] ** 2 + theta[1] ** 2
                              + theta[2] ** 2)
        value *= kw[i]
        if i < u.shape[0]:
            extra = 0.0
            for a in range(6):
                extra += R_W[a] * (wrench[i, a] - u_t[i, a]) ** 2
            for j in range(7):
                extra += R_tau[j] * (u[i, j] - u_t[i, 6 + j]) ** 2
            value += 0.5 * extra
        cost[i] = value
    return True


@njit(cache=True)
def _add_gauss_newton(J, cols0, r, w, l_x, l_xx, i, rows, ncols):
    """``l_x += J' w r``, ``l_xx += J' w J`` for a residual of ``rows``
    components whose Jacobian ``J`` (rows, ncols) acts on the states
    ``cols0 .. cols0 + ncols - 1``."""
    for a in range(ncols):
        acc = 0.0
        for c in range(rows):
            acc += J[c, a] * w[c] * r[c]
        l_x[i, cols0 + a] += acc
        for b in range(a, ncols):
            acc = 0.0
            for c in range(rows):
                acc += J[c, a] * w[c] * J[c, b]
            l_xx[i, cols0 + a, cols0 + b] += acc
            if b != a:
                l_xx[i, cols0 + b, cols0 + a] += acc


@njit(cache=True)
def cost_derivatives(x, u, p_WE, v_WE, w_WT, R_WT, p_WE_x, V_WE_x, wrench,
                     wrench_x, wrench_u, force_t, p_t, v_t, w_t, q_t, qd_t,
                     u_t, R_d, curved, kw, W_F, weights, pose, R_W, R_tau,
                     l_x, l_u, l_xx, l_uu, l_ux) -> bool:
    """``(l_x, l_u, l_xx, l_uu, l_ux)`` into the (zeroed) outputs
    (:meth:`~drake_softcto.problem.costs.WeldedTrackingCost.calc_diff`:
    Gauss-Newton but for the smooth pose norm's exact Hessian); the
    arguments as in :func:`cost_values`."""
    n1, n = x.shape[0], u.shape[0]
    P, delta, w_R = pose[0], pose[1], pose[2]
    w3 = np.empty(3)
    r = np.empty(3)
    r_F = np.empty(3)
    JF = np.empty((3, 3))
    theta = np.empty(3)
    Jl = np.empty((3, 3))
    J_theta = np.empty((3, 7))
    H_e = np.empty((3, 3))
    HJ = np.empty((3, 14))
    for i in range(n1):
        _force_residual(i, x, force_t, R_d, curved, r_F)
        # The force, in the local frame on a curved surface (R_d').
        for a in range(3):
            for b in range(3):
                JF[a, b] = R_d[i, b, a] if curved else (
                    1.0 if a == b else 0.0)
        _add_gauss_newton(JF, 14, r_F, W_F, l_x, l_xx, i, 3, 3)
        # Tip position and velocity, tool angular velocity.
        for term in range(3):
            for a in range(3):
                if term == 0:
                    r[a] = p_WE[i, a] - p_t[i, a]
                elif term == 1:
                    r[a] = v_WE[i, a] - v_t[i, a]
                else:
                    r[a] = w_WT[i, a] - w_t[i, a]
                w3[a] = weights[term]
            if term == 0:
                _add_gauss_newton(p_WE_x[i], 0, r, w3, l_x, l_xx, i, 3, 14)
            elif term == 1:
                _add_gauss_newton(V_WE_x[i, 3:], 0, r, w3, l_x, l_xx, i, 3,
                                  14)
            else:
                _add_gauss_newton(V_WE_x[i, :3], 0, r, w3, l_x, l_xx, i, 3,
                                  14)
        for j in range(7):
            l_x[i, j] += weights[3] * (x[i, j] - q_t[i, j])
            l_xx[i, j, j] += weights[3]
            l_x[i, 7 + j] += weights[4] * (x[i, 7 + j] - qd_t[i, j])
            l_xx[i, 7 + j, 7 + j] += weights[4]
        # The smooth pose norm (exact Hessian through dp/dx).
        s = 0.0
        for a in range(3):
            r[a] = p_WE[i, a] - p_t[i, a]
            s += r[a] * r[a]
        root = math.sqrt(s + delta * delta)
        for a in range(3):
            for b in range(3):
                H_e[a, b] = P * ((1.0 if a == b else 0.0) / root
                                 - r[a] * r[b] / root**3)
        J = p_WE_x[i]
        for c in range(14):
            acc = 0.0
            for a in range(3):
                acc += J[a, c] * P * r[a] / root
            l_x[i, c] += acc
        for a in range(3):
            for c in range(14):
                acc = 0.0
                for b in range(3):
                    acc += H_e[a, b] * J[b, c]
                HJ[a, c] = acc
        for c in range(14):
            for d in range(14):
                acc = 0.0
                for a in range(3):
                    acc += J[a, c] * HJ[a, d]
                l_xx[i, c, d] += acc
        # Orientation: d log(R R_d') = J_l^-1 J_w dq (Gauss-Newton).
        if not _log_error(R_WT[i], R_d[i], theta):
            return False
        _left_jacobian_inverse(theta, Jl)
        for a in range(3):
            for q in range(7):
                acc = 0.0
                for b in range(3):
                    acc += Jl[a, b] * V_WE_x[i, b, 7 + q]
                J_theta[a, q] = acc
        for q in range(7):
            acc = 0.0
            for a in range(3):
                acc += J_theta[a, q] * theta[a]
            l_x[i, q] += w_R * acc
            for p in range(7):
                acc = 0.0
                for a in range(3):
                    acc += J_theta[a, q] * J_theta[a, p]
                l_xx[i, q, p] += w_R * acc
        for a in range(17):
            l_x[i, a] *= kw[i]
            for b in range(17):
                l_xx[i, a, b] *= kw[i]
        if i >= n:
            continue
        # The effort: the flange wrench (through its Jacobian) and the
        # joint torques.
        e_W = np.empty(6)
        for a in range(6):
            e_W[a] = R_W[a] * (wrench[i, a] - u_t[i, a])
        for c in range(17):
            acc = 0.0
            for a in range(6):
                acc += wrench_x[i, a, c] * e_W[a]
            l_x[i, c] += acc
            for d in range(c, 17):
                acc = 0.0
                for a in range(6):
                    acc += wrench_x[i, a, c] * R_W[a] * wrench_x[i, a, d]
                l_xx[i, c, d] += acc
                if d != c:
                    l_xx[i, d, c] += acc
        for j in range(7):
            acc = R_tau[j] * (u[i, j] - u_t[i, 6 + j])
            for a in range(6):
                acc += wrench_u[i, a, j] * e_W[a]
            l_u[i, j] = acc
            for m in range(7):
                acc = 0.0
                for a in range(6):
                    acc += wrench_u[i, a, j] * R_W[a] * wrench_u[i, a, m]
                l_uu[i, j, m] = acc + (R_tau[j] if j == m else 0.0)
            for c in range(17):
                acc = 0.0
                for a in range(6):
                    acc += wrench_u[i, a, j] * R_W[a] * wrench_x[i, a, c]
                l_ux[i, j, c] = acc
    return True


def warm_up() -> None:
    """Compile (or load from numba's cache) both kernels with the
    argument types of the cost's calls (two knots, one input)."""
    n1, n = 2, 1
    z = np.zeros
    eye = np.broadcast_to(np.eye(3), (n1, 3, 3)).copy()
    values = (z((n1, 17)), z((n, 7)), z((n1, 3)), z((n1, 3)), z((n1, 3)),
              eye)
    rest = (z((n1, 3)), z((n1, 3)), z((n1, 3)), z((n1, 3)), z((n1, 7)),
            z((n1, 7)), z((n, 13)), eye.copy(), False, np.ones(n1),
            np.ones(3), np.ones(5), np.array([1.0, 1e-3, 1.0]), np.ones(6),
            np.ones(7))
    cost_values(*values, z((n, 6)), *rest, z(n1))
    cost_derivatives(*values, z((n1, 3, 14)), z((n1, 6, 14)), z((n, 6)),
                     z((n, 6, 17)), z((n, 6, 7)), *rest, z((n1, 17)),
                     z((n, 7)), z((n1, 17, 17)), z((n, 7, 7)),
                     z((n, 7, 17)))
