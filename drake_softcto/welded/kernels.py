"""The welded model's per-knot arithmetic compiled (numba).

What Pinocchio's C++ does not give in the calls
:class:`~drake_softcto.welded.compiled.CompiledWeldedDynamics`
makes (``crba``, ``nonLinearEffects``, the frame Jacobian; ABA and RNEA
derivatives): the step of :mod:`~drake_softcto.welded.dynamics`
(semi-implicit Euler on the arm, the linearly implicit contact step of
:mod:`~drake_softcto.contact.compiled`), ``dJ/dq`` and the bias
acceleration ``b = Jdot qdot`` of a serial chain of revolute joints in
closed form with their derivatives, and the chain rule of the step's
Jacobians (the same equations as :meth:`~drake_softcto.welded.
dynamics.WeldedDynamics.linearize`). Jacobians here are ``[J_w;
J_v]`` (angular first), from Pinocchio's ``[J_v; J_w]``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from drake_softcto.contact.compiled import NUM_PARAMETERS as LAW_SIZE
from drake_softcto.contact.compiled import contact_step
from drake_softcto.contact.surfaces import frame_at
from drake_softcto.linalg import cho_solve, cholesky


@njit(cache=True, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def angular_first(J_pin, J):
    """``J = [J_w; J_v]`` from Pinocchio's ``[J_v; J_w]`` (6, 7)."""
    for r in range(3):
        for j in range(7):
            J[r, j] = J_pin[3 + r, j]
            J[3 + r, j] = J_pin[r, j]


@njit(cache=True)
def jacobian_derivative(J, J_q):
    """``J_q[r, j, k] = dJ[r, j] / dq_k`` of a revolute chain
    (:func:`~drake_softcto.welded.arm.revolute_jacobian_derivative`):
    ``w_k x J_j`` for ``k < j``, ``(0, w_j x J_v,k)`` for ``k >= j``."""
    for j in range(7):
        for k in range(7):
            if k < j:
                a = _cross(J[0, k], J[1, k], J[2, k], J[0, j], J[1, j],
                           J[2, j])
                b = _cross(J[0, k], J[1, k], J[2, k], J[3, j], J[4, j],
                           J[5, j])
            else:
                a = (0.0, 0.0, 0.0)
                b = _cross(J[0, j], J[1, j], J[2, j], J[3, k], J[4, k],
                           J[5, k])
            for r in range(3):
                J_q[r, j, k] = a[r]
                J_q[3 + r, j, k] = b[r]


@njit(cache=True)
def frame_terms(J_pin, X, J, p_WE, R_WT):
    """The tip's ``J = [J_w; J_v]`` (:func:`angular_first`), ``p_WE`` and
    ``R_WT`` from Pinocchio's frame Jacobian and placement ``X`` (4, 4)."""
    angular_first(J_pin, J)
    for r in range(3):
        p_WE[r] = X[r, 3]
        for c in range(3):
            R_WT[r, c] = X[r, c]


@njit(cache=True)
def frame_partials(J, R_WT, J_q, v, V_WE, p_WE_x, R_WT_x, V_WE_x):
    """The tool frame's velocity ``V_WE = J qdot`` (n, 6) and the partials
    the costs read (:meth:`~drake_softcto.welded.dynamics.WeldedDynamics.
    _kinematics`): ``p_WE_x = [J_v, 0]`` (n, 3, 14), ``R_WT_x`` (n, 9, 14)
    with ``dR/dq_k = [J_w[:, k]]x R``, ``V_WE_x = [dJ/dq qdot, J]`` (n, 6,
    14)."""
    for i in range(J.shape[0]):
        for r in range(6):
            acc = 0.0
            for c in range(7):
                acc += J[i, r, c] * v[i, c]
            V_WE[i, r] = acc
        for r in range(3):
            for k in range(7):
                p_WE_x[i, r, k] = J[i, 3 + r, k]
                p_WE_x[i, r, 7 + k] = 0.0
        for k in range(7):
            w0, w1, w2 = J[i, 0, k], J[i, 1, k], J[i, 2, k]
            for c in range(3):
                d = _cross(w0, w1, w2, R_WT[i, 0, c], R_WT[i, 1, c],
                           R_WT[i, 2, c])
                for a in range(3):
                    R_WT_x[i, 3 * a + c, k] = d[a]
                    R_WT_x[i, 3 * a + c, 7 + k] = 0.0
        for r in range(6):
            for k in range(7):
                acc = 0.0
                for j in range(7):
                    acc += J_q[i, r, j, k] * v[i, j]
                V_WE_x[i, r, k] = acc
                V_WE_x[i, r, 7 + k] = J[i, r, k]


@njit(cache=True)
def _prefix_motion(J, v, Om, U):
    """``Om[j] = sum_{k<j} qdot_k w_k`` (the angular velocity of the
    link before joint j) and ``U[j] = sum_{k>=j} qdot_k J_v,k`` (8, 3
    each) of a revolute chain."""
    for r in range(3):
        Om[0, r] = 0.0
        U[7, r] = 0.0
    for j in range(7):
        for r in range(3):
            Om[j + 1, r] = Om[j, r] + v[j] * J[r, j]
            U[6 - j, r] = U[7 - j, r] + v[6 - j] * J[3 + r, 6 - j]


@njit(cache=True)
def bias(J, v, b):
    """``b = Jdot qdot = sum_jk dJ_j/dq_k qdot_k qdot_j`` (6,) of a
    revolute chain from ``J`` alone (:func:`jacobian_derivative`'s
    columns summed with :func:`_prefix_motion`'s ``Om``, ``U``): ``b =
    sum_j qdot_j (Om_j x w_j, Om_j x J_v,j + w_j x U_j)``."""
    _bias_into(J, v, b, np.empty((8, 3)), np.empty((8, 3)))


@njit(cache=True)
def _bias_into(J, v, b, Om, U):
    """:func:`bias` with its scratch ``Om``, ``U`` (8, 3) given."""
    _prefix_motion(J, v, Om, U)
    for r in range(6):
        b[r] = 0.0
    for j in range(7):
        a = _cross(Om[j, 0], Om[j, 1], Om[j, 2], J[0, j], J[1, j], J[2, j])
        c = _cross(Om[j, 0], Om[j, 1], Om[j, 2], J[3, j], J[4, j], J[5, j])
        d = _cross(J[0, j], J[1, j], J[2, j], U[j, 0], U[j, 1], U[j, 2])
        for r in range(3):
            b[r] += v[j] * a[r]
            b[3 + r] += v[j] * (c[r] + d[r])


@njit(cache=True)
def bias_partials(J, J_q, v, b_x):
    """``db/d(q, qdot)`` (6, 14) of :func:`bias`: with ``A(k, m), B(k,
    m)`` the angular and linear rows of ``dJ_k/dq_m`` (``J_q``), ``dOm_j
    = sum_{k<j} qdot_k A(k, m)`` and ``dU_j = sum_{k>=j} qdot_k B(k,
    m)``, ``db_w/dq_m = sum_j qdot_j (dOm_j x w_j + Om_j x A(j, m))`` and
    ``db_v/dq_m = sum_j qdot_j (dOm_j x J_v,j + Om_j x B(j, m) + A(j, m)
    x U_j + w_j x dU_j)``; ``db/dqdot_m = sum_k (dJ_m/dq_k + dJ_k/dq_m)
    qdot_k``."""
    Om, U = np.empty((8, 3)), np.empty((8, 3))
    _prefix_motion(J, v, Om, U)
    dU = np.empty((8, 3))
    s = np.empty(6)
    for m in range(7):
        for r in range(3):
            dU[7, r] = 0.0
        for j in range(6, -1, -1):
            for r in range(3):
                dU[j, r] = dU[j + 1, r] + v[j] * J_q[3 + r, j, m]
        d0 = d1 = d2 = 0.0  # dOm_j
        s[:] = 0.0
        for j in range(7):
            A0, A1, A2 = J_q[0, j, m], J_q[1, j, m], J_q[2, j, m]
            a = _cross(d0, d1, d2, J[0, j], J[1, j], J[2, j])
            a2 = _cross(Om[j, 0], Om[j, 1], Om[j, 2], A0, A1, A2)
            e = _cross(d0, d1, d2, J[3, j], J[4, j], J[5, j])
            e2 = _cross(Om[j, 0], Om[j, 1], Om[j, 2], J_q[3, j, m],
                        J_q[4, j, m], J_q[5, j, m])
            e3 = _cross(A0, A1, A2, U[j, 0], U[j, 1], U[j, 2])
            e4 = _cross(J[0, j], J[1, j], J[2, j], dU[j, 0], dU[j, 1],
                        dU[j, 2])
            for r in range(3):
                s[r] += v[j] * (a[r] + a2[r])
                s[3 + r] += v[j] * (e[r] + e2[r] + e3[r] + e4[r])
            d0 += v[j] * A0
            d1 += v[j] * A1
            d2 += v[j] * A2
        for r in range(6):
            b_x[r, m] = s[r]
    for r in range(6):
        for m in range(7):
            acc = 0.0
            for k in range(7):
                acc += (J_q[r, m, k] + J_q[r, k, m]) * v[k]
            b_x[r, 7 + m] = acc


def _offsets(*sizes: int) -> tuple[int, ...]:
    """The start of each of consecutive fields of ``sizes`` entries, and
    the total."""
    return tuple(int(v) for v in np.cumsum((0,) + sizes))


#: Columns of a knot's row in the step buffer (:func:`step`): ``J``
#: (6 x 7), ``qddot``, ``qddot+``, the bias, ``F+``, ``p_WE``, ``R_WT``,
#: the keys ``x`` (17) and ``u`` (7), and ``BUF_L`` the lower Cholesky
#: factor of ``M`` (7 x 7, row-major; the upper triangle not written).
(BUF_J, BUF_QDDOT, BUF_QDDOT_NEXT, BUF_BIAS, BUF_F_NEXT, BUF_P, BUF_R,
 BUF_KEY_X, BUF_KEY_U, BUF_L, BUF_WIDTH) = _offsets(
    42, 7, 7, 6, 3, 3, 9, 17, 7, 49)

#: Entries of the step's ``params`` (:func:`step_params`): dt, N,
#: the arm's damping, then the normal law's and the surface's.
P_DT, P_N, P_DAMPING, P_LAW = _offsets(1, 3, 7)[:4]
#: Flags of :func:`step` (bits; the mode in the bits above them).
FEEDBACK, BOUNDED, MODE_SHIFT = 1, 2, 2
#: Entries of the step's scratch ``work`` (:data:`WORK_SIZE`); the
#: predicted end posture and tip first (:func:`step`'s modes 1, 2).
(W_Q_PRED, W_P_PRED, W_RHS, W_VE, W_VP, W_MOB, W_DF, W_SP, W_NK, W_NE,
 W_DNK, W_DNE, W_DD0, W_D0, W_X, W_OM, W_U, WORK_SIZE) = _offsets(
    7, 3, 28, 3, 3, 9, 27, 9, 3, 3, 9, 9, 3, 2, 3, 24, 24)


def step_params(dt: float, N, damping, law: np.ndarray,
                surf: np.ndarray) -> np.ndarray:
    """``[dt, N (3), damping (7), law (:func:`~drake_softcto.contact.
    compiled.law_parameters`), surface (:meth:`~drake_softcto.contact.
    surfaces.Surface.parameters`)]``: :func:`step`'s constants in one
    array (fewer arguments for numba's dispatch)."""
    return np.concatenate([[float(dt)], np.asarray(N, dtype=float),
                           np.asarray(damping, dtype=float), law, surf])


@njit(cache=True)
def step(M, J_pin, X, nle, i, knot, x_trj, u_trj, u_ff, x_bar, K, bounds,
         flags, params, kappa, buf, work):
    """Step ``i`` of a trajectory at ``knot`` (module doc): ``u_trj[i]``
    (``u_ff[i] + K[i] (x_trj[i] - x_bar[i])`` with the ``FEEDBACK``
    flag, then clipped to ``[bounds[0], bounds[1]]`` with ``BOUNDED``;
    else ``u_ff[i]``) and ``x_trj[i + 1]``; the knot's terms (tip
    Jacobian [J_w; J_v], ``qddot`` at the start force, ``qddot+``, the
    bias ``Jdot qdot``, ``F+``, ``p_WE``, ``R_WT``, the Cholesky factor
    of ``M``) and the step cache's keys (``x_trj[i]``, ``u_trj[i]``) into
    row ``knot`` of ``buf`` (:data:`BUF_WIDTH` columns). ``params``:
    :func:`step_params`; ``work``: :data:`WORK_SIZE` scratch entries (no
    allocation here). The mode (``flags >> MODE_SHIFT``) 0: the plane
    (normal ``N``); on a curved surface mode 1 only writes the predicted
    end posture ``q + dt w_pred`` into ``work[W_Q_PRED:]`` (for the
    caller's forward kinematics), mode 2 steps with the tip's predicted
    end in ``work[W_P_PRED:]`` (:func:`surface_step_terms`). False when
    ``M`` is not positive definite or the new state is not finite."""
    x = x_trj[i]
    u = u_trj[i]
    nx = x.shape[0]
    feedback = (flags & FEEDBACK) != 0
    bounded = (flags & BOUNDED) != 0
    mode = flags >> MODE_SHIFT
    for a in range(7):
        acc = u_ff[i, a]
        if feedback:
            for b in range(nx):
                acc += K[i, a, b] * (x[b] - x_bar[i, b])
        if bounded:
            acc = min(max(acc, bounds[0, a]), bounds[1, a])
        u[a] = acc
    row = buf[knot]
    dt = params[P_DT]
    J = row[BUF_J:BUF_J + 42].reshape((6, 7))
    angular_first(J_pin, J)
    L = row[BUF_L:BUF_L + 49].reshape((7, 7))
    if not cholesky(M, L):
        return False
    rhs = work[W_RHS:W_RHS + 28].reshape((7, 4))
    for a in range(7):
        acc = u[a] - params[P_DAMPING + a] * x[7 + a] - nle[a]
        for r in range(3):
            acc += J[3 + r, a] * x[14 + r]
            rhs[a, 1 + r] = J[3 + r, a]
        rhs[a, 0] = acc
    cho_solve(L, rhs)  # [qddot_F, B]
    if mode == 1:
        for a in range(7):
            work[W_Q_PRED + a] = x[a] + dt * (x[7 + a] + dt * rhs[a, 0])
        return True
    v_E, v_p = work[W_VE:W_VE + 3], work[W_VP:W_VP + 3]
    mob = work[W_MOB:W_MOB + 9].reshape((3, 3))
    for r in range(3):
        e = 0.0
        c = 0.0
        for a in range(7):
            e += J[3 + r, a] * x[7 + a]
            c += J[3 + r, a] * (x[7 + a] + dt * rhs[a, 0])
        v_E[r], v_p[r] = e, c
        for s in range(3):
            acc = 0.0
            for a in range(7):
                acc += J[3 + r, a] * rhs[a, 1 + s]
            mob[r, s] = dt * acc
    dF = work[W_DF:W_DF + 27].reshape((3, 9))
    Sp = work[W_SP:W_SP + 9].reshape((3, 3))
    N_k, N_e = work[W_NK:W_NK + 3], work[W_NE:W_NE + 3]
    for r in range(3):
        N_k[r] = N_e[r] = params[P_N + r]
    loss = 0.0
    if mode == 2:
        p = work[W_X:W_X + 3]
        for r in range(3):
            p[r] = X[r, 3]
        loss = surface_step_terms(
            params[P_LAW + LAW_SIZE:], p, work[W_P_PRED:W_P_PRED + 3], v_p,
            dt, N_k, work[W_DNK:W_DNK + 9].reshape((3, 3)), N_e,
            work[W_DNE:W_DNE + 9].reshape((3, 3)))
    F_next, _ = contact_step(params[P_LAW:P_LAW + LAW_SIZE], x[14:17], v_E,
                             v_p, mob, kappa[knot], dt, N_e, dF, Sp, False,
                             N_k, loss, work[W_DD0:W_DD0 + 3],
                             work[W_D0:W_D0 + 2])
    x_next = x_trj[i + 1]
    finite = True
    for a in range(7):
        acc = rhs[a, 0]
        for r in range(3):
            acc += rhs[a, 1 + r] * (F_next[r] - x[14 + r])
        row[BUF_QDDOT + a] = rhs[a, 0]
        row[BUF_QDDOT_NEXT + a] = acc
        x_next[7 + a] = x[7 + a] + dt * acc
        x_next[a] = x[a] + dt * x_next[7 + a]
        finite = finite and np.isfinite(x_next[a]) and np.isfinite(
            x_next[7 + a])
    for r in range(3):
        x_next[14 + r] = F_next[r]
        row[BUF_F_NEXT + r] = F_next[r]
        row[BUF_P + r] = X[r, 3]
        for c in range(3):
            row[BUF_R + 3 * r + c] = X[r, c]
    for c in range(nx):
        row[BUF_KEY_X + c] = x[c]
    for a in range(7):
        row[BUF_KEY_U + a] = u[a]
    _bias_into(J, x[7:14], row[BUF_BIAS:BUF_BIAS + 6],
               work[W_OM:W_OM + 24].reshape((8, 3)),
               work[W_U:W_U + 24].reshape((8, 3)))
    return finite


@njit(cache=True)
def inverse_from_cholesky(buf, knots, M_inv):
    """``M^-1`` (n, 7, 7) of the knots' rows of the step buffer (their
    Cholesky factors, :data:`BUF_L`)."""
    for i in range(knots.shape[0]):
        L = buf[knots[i], BUF_L:BUF_L + 49].reshape((7, 7))
        out = M_inv[i]
        for a in range(7):
            for c in range(7):
                out[a, c] = 1.0 if a == c else 0.0
        cho_solve(L, out)


@njit(cache=True)
def step_hits(buf, ok, knots, x, u, hit):
    """``hit[i]``: row ``knots[i]`` of the step buffer ``buf`` holds the
    step from ``(x[i], u[i])`` (``ok`` where a row was written; the keys
    compared exactly, as :meth:`~drake_softcto.welded.dynamics.
    WeldedDynamics._hits` does)."""
    for i in range(knots.shape[0]):
        k = knots[i]
        hit[i] = (0 <= k < ok.shape[0] and ok[k]
                  and _keys_equal(buf[k], BUF_KEY_X, x[i])
                  and _keys_equal(buf[k], BUF_KEY_U, u[i]))


@njit(cache=True)
def _keys_equal(row, start, values):
    """``row[start:start + n] == values`` exactly (n = ``values.size``)."""
    for c in range(values.shape[0]):
        if not row[start + c] == values[c]:
            return False
    return True


@njit(cache=True)
def surface_step_terms(surf, p, p_pred, v_p, dt, N_k, dN_k, N_e, dN_e):
    """The step's surface terms (:meth:`~drake_softcto.welded.
    dynamics.WeldedDynamics._surface_terms`): the normals and
    their ``dN/dp`` at the tip ``p`` and its predicted end ``p_pred``
    into the buffers, and the depth loss ``L = phi(p_pred) - phi(p) - dt
    N_e.v_p`` returned."""
    inv_k = frame_at(surf, p, N_k, dN_k)
    inv_e = frame_at(surf, p_pred, N_e, dN_e)
    return (1.0 / inv_e - 1.0 / inv_k
            - dt * (N_e[0] * v_p[0] + N_e[1] * v_p[1] + N_e[2] * v_p[2]))


@njit(cache=True)
def contact_stage(M_inv, qddot0, J, x, kappa, dt, N, prm, F_next,
                  qddot_next, B, mob, w_pred, dF_dy, S_inv_phi, keep, surf,
                  p_WE, p_pred, N_k, dN_k, N_e, dN_e, dF_dd0, d0_part):
    """Per knot, from ``M^-1`` and the start acceleration ``qddot0``
    (Pinocchio's ABA): ``B = M^-1 J_v^T``, ``dt Lambda``, the predicted
    velocities, the contact step with its partials and ``qddot+``. On a
    curved ``surf`` also the normals at the tips ``p_WE`` and their
    predicted ends ``p_pred`` with ``dN/dp``, ``dF+/dd0`` and ``dd0/d(F_z,
    rate)`` (for :func:`surface_partials`); on the plane ``N_k = N_e =
    N``."""
    n = x.shape[0]
    curved = int(surf[0]) != 0
    for i in range(n):
        for a in range(7):
            for r in range(3):
                acc = 0.0
                for c in range(7):
                    acc += M_inv[i, a, c] * J[i, 3 + r, c]
                B[i, a, r] = acc
        v_E, v_p = np.empty(3), np.empty(3)
        for r in range(3):
            e = 0.0
            p = 0.0
            for c in range(7):
                w_pred[i, c] = x[i, 7 + c] + dt * qddot0[i, c]
                e += J[i, 3 + r, c] * x[i, 7 + c]
                p += J[i, 3 + r, c] * w_pred[i, c]
            v_E[r], v_p[r] = e, p
            for s in range(3):
                acc = 0.0
                for c in range(7):
                    acc += J[i, 3 + r, c] * B[i, c, s]
                mob[i, r, s] = dt * acc
        loss = 0.0
        if curved:
            loss = surface_step_terms(surf, p_WE[i], p_pred[i], v_p, dt,
                                      N_k[i], dN_k[i], N_e[i], dN_e[i])
        else:
            N_k[i], N_e[i] = N, N
            dN_k[i], dN_e[i] = 0.0, 0.0
        F, ok = contact_step(prm, x[i, 14:17], v_E, v_p, mob[i], kappa[i],
                             dt, N_e[i], dF_dy[i], S_inv_phi[i], True,
                             N_k[i], loss, dF_dd0[i], d0_part[i])
        keep[i] = ok
        F_next[i] = F
        for a in range(7):
            acc = qddot0[i, a]
            for r in range(3):
                acc += B[i, a, r] * (F[r] - x[i, 14 + r])
            qddot_next[i, a] = acc


@njit(cache=True)
def chain_rule(x, J, M_inv, damping, dt, dtau_dq0, dtau_dq, dtau_dv,
               F_next, qddot_next, B, mob, w_pred, dF_dy,
               S_inv_phi, keep, F_x, F_u, d_qddot, dF_next, J_q, b, b_x,
               curved, N_k, dN_k, N_e, dN_e, dF_dd0, d0_part, J_pred):
    """The step's Jacobians ``F_x = d x+ / dx`` (n, 17, 17) and ``F_u = d
    x+ / du`` (n, 17, 7), each contiguous for the backward pass, and its
    parts (:meth:`~drake_softcto.welded.dynamics.WeldedDynamics.
    linearize`): ``d qddot0`` from RNEA's derivatives at ``qddot0`` and
    ``d qddot+`` from RNEA's at ``qddot+`` (``-M^-1 (dRNEA - dJ_v^T F,
    dRNEA/dqdot + D)`` with the start and the end force; RNEA's
    ``dqdot`` part is the same at both), the contact's partials, the
    mobility's derivative contracted with ``F+ - F``; on a ``curved``
    surface the tips' (:func:`surface_partials`, through ``J_v`` and the
    predicted end's ``J_pred (dq + dt dw_pred)``); also ``dJ/dq`` and the
    bias with its partials."""
    n = x.shape[0]
    d_a0 = np.empty((7, 14))
    d_qn = np.empty((7, 14))
    G0 = np.empty((7, 7))
    Gn = np.empty((7, 7))
    dy = np.empty((9, 24))
    for i in range(n):
        Ji, Mi = J[i], M_inv[i]
        Jq = J_q[i]
        jacobian_derivative(Ji, Jq)
        bias(Ji, x[i, 7:14], b[i])
        bias_partials(Ji, Jq, x[i, 7:14], b_x[i])
        # dJ_v^T F / dq (7, 7) at F and F+.
        for j in range(7):
            for k in range(7):
                s0 = 0.0
                sn = 0.0
                for r in range(3):
                    s0 += Jq[3 + r, j, k] * x[i, 14 + r]
                    sn += Jq[3 + r, j, k] * F_next[i, r]
                G0[j, k] = dtau_dq0[i, j, k] - s0
                Gn[j, k] = dtau_dq[i, j, k] - sn
        for a in range(7):
            for k in range(7):
                s0 = 0.0
                sn = 0.0
                sv = 0.0
                for c in range(7):
                    s0 += Mi[a, c] * G0[c, k]
                    sn += Mi[a, c] * Gn[c, k]
                    sv += Mi[a, c] * (dtau_dv[i, c, k]
                                      + (damping[c] if c == k else 0.0))
                d_a0[a, k] = -s0
                d_a0[a, 7 + k] = -sv
                d_qn[a, k] = -sn
                d_qn[a, 7 + k] = -sv
        # The contact step's inputs y = (v_E, F, v_p) w.r.t. z.
        dy[:] = 0.0
        for r in range(3):
            for k in range(7):
                sE = 0.0
                sP = 0.0
                sA = 0.0
                sAv = 0.0
                sU = 0.0
                for c in range(7):
                    sE += Jq[3 + r, c, k] * x[i, 7 + c]
                    sP += Jq[3 + r, c, k] * w_pred[i, c]
                    sA += Ji[3 + r, c] * d_a0[c, k]
                    sAv += Ji[3 + r, c] * d_a0[c, 7 + k]
                    sU += Ji[3 + r, c] * Mi[c, k]
                dy[r, k] = sE
                dy[r, 7 + k] = Ji[3 + r, k]
                dy[6 + r, k] = sP + dt * sA
                dy[6 + r, 7 + k] = Ji[3 + r, k] + dt * sAv
                dy[6 + r, 17 + k] = dt * sU
            dy[3 + r, 14 + r] = 1.0
            for s in range(3):
                dy[6 + r, 14 + s] = mob[i, r, s]
        dFn = dF_next[i]
        for r in range(3):
            for k in range(24):
                acc = 0.0
                for m in range(9):
                    acc += dF_dy[i, r, m] * dy[m, k]
                dFn[r, k] = acc
        if keep[i]:
            # d(dt Lambda) (F+ - F) at fixed F+ - F (q columns).
            Bd = np.empty(7)
            for c in range(7):
                acc = 0.0
                for r in range(3):
                    acc += B[i, c, r] * (F_next[i, r] - x[i, 14 + r])
                Bd[c] = acc
            dL = np.empty((3, 7))
            for r in range(3):
                for k in range(7):
                    acc = 0.0
                    for c in range(7):
                        acc += (Jq[3 + r, c, k] * Bd[c]
                                + Ji[3 + r, c] * (d_qn[c, k] - d_a0[c, k]))
                    dL[r, k] = dt * acc
            for r in range(3):
                for k in range(7):
                    acc = 0.0
                    for s in range(3):
                        acc += S_inv_phi[i, r, s] * dL[s, k]
                    dFn[r, k] += acc
        if curved:
            v_E, v_p = np.empty(3), np.empty(3)
            for r in range(3):
                e = 0.0
                c = 0.0
                for k in range(7):
                    e += Ji[3 + r, k] * x[i, 7 + k]
                    c += Ji[3 + r, k] * w_pred[i, k]
                v_E[r], v_p[r] = e, c
            G_p, G_e = np.empty((3, 3)), np.empty((3, 3))
            surface_partials(N_k[i], dN_k[i], N_e[i], dN_e[i], x[i, 14:17],
                             F_next[i], v_E, v_p, mob[i], dF_dy[i],
                             S_inv_phi[i], dF_dd0[i], d0_part[i], dt, G_p,
                             G_e)
            # d(q + dt w_pred)/dz and the predicted end's d p / dz.
            dqp = np.zeros((7, 24))
            for a in range(7):
                for k in range(14):
                    dqp[a, k] = dt * dt * d_a0[a, k]
                dqp[a, a] += 1.0
                dqp[a, 7 + a] += dt
                for r in range(3):
                    dqp[a, 14 + r] = dt * dt * B[i, a, r]
                for k in range(7):
                    dqp[a, 17 + k] = dt * dt * Mi[a, k]
            dpp = np.zeros((3, 24))
            for s in range(3):
                for k in range(24):
                    acc = 0.0
                    for a in range(7):
                        acc += J_pred[i, s, a] * dqp[a, k]
                    dpp[s, k] = acc
            for r in range(3):
                for k in range(24):
                    acc = 0.0
                    for s in range(3):
                        # dF+/dv_p through the loss: dt dF+/dd0 N_e.
                        acc += dt * dF_dd0[i, r] * N_e[i, s] * dy[6 + s, k]
                        acc += G_e[r, s] * dpp[s, k]
                        if k < 7:
                            acc += G_p[r, s] * Ji[3 + s, k]
                    dFn[r, k] += acc
        dq = d_qddot[i]
        for a in range(7):
            for k in range(24):
                acc = 0.0
                if k < 14:
                    acc = d_qn[a, k]
                elif k >= 17:
                    acc = Mi[a, k - 17]
                for r in range(3):
                    acc += B[i, a, r] * dFn[r, k]
                dq[a, k] = acc
        Ax, Bu = F_x[i], F_u[i]
        for a in range(7):
            for k in range(17):
                dv = dt * dq[a, k] + (1.0 if k == 7 + a else 0.0)
                Ax[7 + a, k] = dv
                Ax[a, k] = dt * dv + (1.0 if k == a else 0.0)
            for k in range(7):
                dv = dt * dq[a, 17 + k]
                Bu[7 + a, k] = dv
                Bu[a, k] = dt * dv
        for r in range(3):
            for k in range(17):
                Ax[14 + r, k] = dFn[r, k]
            for k in range(7):
                Bu[14 + r, k] = dFn[r, 17 + k]


@njit(cache=True)
def surface_partials(N_k, dN_k, N_e, dN_e, F, F_next, v_E, v_p, mob, dF_dy,
                     S_inv_phi, dF_dd0, d0_part, dt, G_p, G_e):
    """``G_p = dF+/dp`` and ``G_e = dF+/dp_pred`` (3, 3 each) of a step on
    a curved surface at fixed ``y = (v_E, F, v_p)`` (the loss's ``v_p``
    term is the caller's). ``N_k`` enters the start depth alone:
    ``dF+/dN_k = dF+/dd0 (d0_F F - d0_r v_E)'``. The step is equivariant
    under rotations of ``N_k, N_e``, the vectors ``y``, the mobility and
    the cylinder's axis (which the rotations here keep: ``dN`` lies
    across it) at a fixed loss: a rotation ``omega`` moves ``F+`` by
    ``omega x F+ - dF+/dy (omega x y) + S^-1 Phi' (M [omega]x -
    [omega]x M) delta`` (``M = dt Lambda``, ``delta = F+ - F``), and
    ``omega = N_e x dN_e`` moves ``N_e`` by ``dN_e``, so ``dF+/dN_e dN_e``
    is that less ``dF+/dN_k (omega x N_k)``. The loss ``L = phi(p_pred)
    - phi(p) - dt N_e.v_p`` lowers the start depth: ``dL/dp = -N_k``,
    ``dL/dp_pred = N_e - dt dN_e/dp v_p``."""
    delta = np.empty(3)
    Md = np.empty(3)
    g = np.empty(3)  # dd0/dN_k
    for r in range(3):
        delta[r] = F_next[r] - F[r]
        g[r] = d0_part[0] * F[r] - d0_part[1] * v_E[r]
    for r in range(3):
        Md[r] = mob[r, 0] * delta[0] + mob[r, 1] * delta[1] + mob[
            r, 2] * delta[2]
    for j in range(3):
        # p: the start normal moves by dN_k[:, j], the loss by -N_k[j].
        dn = dN_k[0, j] * g[0] + dN_k[1, j] * g[1] + dN_k[2, j] * g[2]
        for r in range(3):
            G_p[r, j] = dF_dd0[r] * (dn + N_k[j])
        # p_pred: rotate N_e by dN_e[:, j].
        w = _cross(N_e[0], N_e[1], N_e[2], dN_e[0, j], dN_e[1, j],
                   dN_e[2, j])
        col = _cross(w[0], w[1], w[2], F_next[0], F_next[1], F_next[2])
        wE = _cross(w[0], w[1], w[2], v_E[0], v_E[1], v_E[2])
        wF = _cross(w[0], w[1], w[2], F[0], F[1], F[2])
        wP = _cross(w[0], w[1], w[2], v_p[0], v_p[1], v_p[2])
        wd = _cross(w[0], w[1], w[2], delta[0], delta[1], delta[2])
        wM = _cross(w[0], w[1], w[2], Md[0], Md[1], Md[2])
        wN = _cross(w[0], w[1], w[2], N_k[0], N_k[1], N_k[2])
        start = g[0] * wN[0] + g[1] * wN[1] + g[2] * wN[2]
        Hv = dN_e[j, 0] * v_p[0] + dN_e[j, 1] * v_p[1] + dN_e[j, 2] * v_p[2]
        dL = N_e[j] - dt * Hv
        a = np.empty(3)
        for r in range(3):
            a[r] = (mob[r, 0] * wd[0] + mob[r, 1] * wd[1] + mob[r, 2] * wd[2]
                    - wM[r])
        for r in range(3):
            acc = col[r] - dF_dd0[r] * (start + dL)
            for s in range(3):
                acc += (S_inv_phi[r, s] * a[s] - dF_dy[r, s] * wE[s]
                        - dF_dy[r, 3 + s] * wF[s] - dF_dy[r, 6 + s] * wP[s])
            G_e[r, j] = acc


@njit(cache=True)
def _cross_d(a, da, b, db, out, d_out):
    """``a x b`` and its derivative (columns of ``da``, ``db``)."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    for k in range(da.shape[1]):
        d_out[0, k] = (da[1, k] * b[2] + a[1] * db[2, k] - da[2, k] * b[1]
                       - a[2] * db[1, k])
        d_out[1, k] = (da[2, k] * b[0] + a[2] * db[0, k] - da[0, k] * b[2]
                       - a[0] * db[2, k])
        d_out[2, k] = (da[0, k] * b[1] + a[0] * db[1, k] - da[1, k] * b[0]
                       - a[1] * db[0, k])


@njit(cache=True)
def _rotate_d(R, dR, p, out, d_out):
    """``R p`` (p constant) and its derivative; ``dR`` (9, k) row-major
    entries of ``R``."""
    for r in range(3):
        out[r] = R[r, 0] * p[0] + R[r, 1] * p[1] + R[r, 2] * p[2]
        for k in range(dR.shape[1]):
            d_out[r, k] = (dR[3 * r, k] * p[0] + dR[3 * r + 1, k] * p[1]
                           + dR[3 * r + 2, k] * p[2])


@njit(cache=True)
def _inertia_d(R, dR, I_T, x, dx, out, d_out):
    """``I_W x = R diag(I_T) R' x`` and its derivative."""
    nk = dx.shape[1]
    y = np.empty(3)
    dy = np.empty((3, nk))
    for a in range(3):  # y = I_T (R' x)
        acc = 0.0
        for r in range(3):
            acc += R[r, a] * x[r]
        y[a] = I_T[a] * acc
        for k in range(nk):
            acc = 0.0
            for r in range(3):
                acc += dR[3 * r + a, k] * x[r] + R[r, a] * dx[r, k]
            dy[a, k] = I_T[a] * acc
    for r in range(3):
        out[r] = R[r, 0] * y[0] + R[r, 1] * y[1] + R[r, 2] * y[2]
        for k in range(nk):
            acc = 0.0
            for a in range(3):
                acc += dR[3 * r + a, k] * y[a] + R[r, a] * dy[a, k]
            d_out[r, k] = acc


@njit(cache=True)
def tool_wrench(R, dR, w, dw, A, dA, F, dF, tool, W, dW):
    """The flange wrench ``W = [tau_B; f_B]`` (:func:`~drake_softcto.
    welded.dynamics.tool_wrench`: the tool's Newton-Euler equation
    solved for it) and ``dW`` (6, k) by forward mode, from ``R_WT``, the
    angular velocity ``w``, ``A = [w_dot; a_E]`` and the tip force ``F``
    with their derivatives (k columns). ``tool = [m, p_CE_T (3), p_CB_T
    (3), I_T (3), g (3)]``."""
    nk = dR.shape[1]
    m = tool[0]
    r_CE, d_r_CE = np.empty(3), np.empty((3, nk))
    r_CB, d_r_CB = np.empty(3), np.empty((3, nk))
    _rotate_d(R, dR, tool[1:4], r_CE, d_r_CE)
    _rotate_d(R, dR, tool[4:7], r_CB, d_r_CB)
    r_EC, d_r_EC = -r_CE, -d_r_CE
    w_dot, d_w_dot = A[:3], dA[:3]
    a_E, d_a_E = A[3:], dA[3:]
    t1, d_t1 = np.empty(3), np.empty((3, nk))
    t2, d_t2 = np.empty(3), np.empty((3, nk))
    t3, d_t3 = np.empty(3), np.empty((3, nk))
    _cross_d(w_dot, d_w_dot, r_EC, d_r_EC, t1, d_t1)
    _cross_d(w, dw, r_EC, d_r_EC, t2, d_t2)
    _cross_d(w, dw, t2, d_t2, t3, d_t3)
    f_B = np.empty(3)
    d_f_B = np.empty((3, nk))
    for r in range(3):
        f_B[r] = m * (a_E[r] + t1[r] + t3[r] - tool[10 + r]) - F[r]
        for k in range(nk):
            d_f_B[r, k] = m * (d_a_E[r, k] + d_t1[r, k] + d_t3[r, k]) - dF[
                r, k]
    Iw_dot, d_Iw_dot = np.empty(3), np.empty((3, nk))
    Iw, d_Iw = np.empty(3), np.empty((3, nk))
    _inertia_d(R, dR, tool[7:10], w_dot, d_w_dot, Iw_dot, d_Iw_dot)
    _inertia_d(R, dR, tool[7:10], w, dw, Iw, d_Iw)
    _cross_d(w, dw, Iw, d_Iw, t1, d_t1)
    _cross_d(r_CB, d_r_CB, f_B, d_f_B, t2, d_t2)
    _cross_d(r_CE, d_r_CE, F, dF, t3, d_t3)
    for r in range(3):
        W[r] = Iw_dot[r] + t1[r] - t2[r] - t3[r]
        W[3 + r] = f_B[r]
        for k in range(nk):
            dW[r, k] = d_Iw_dot[r, k] + d_t1[r, k] - d_t2[r, k] - d_t3[r, k]
            dW[3 + r, k] = d_f_B[r, k]


@njit(cache=True, inline="always")
def _tip_motion(J, x, qddot_next, b, i, w, A):
    """``w = J_w qdot`` and ``A = J qddot+ + b`` of step ``i``."""
    for r in range(3):
        acc = 0.0
        for c in range(7):
            acc += J[i, r, c] * x[i, 7 + c]
        w[r] = acc
    for r in range(6):
        acc = b[i, r]
        for c in range(7):
            acc += J[i, r, c] * qddot_next[i, c]
        A[r] = acc


@njit(cache=True)
def wrench_partials(R_WT, R_WT_x, J, J_q, x, qddot_next, d_qddot, b, b_x,
                    F_next, dF_next, tool, W, dW):
    """The wrench of n steps and ``dW/d(x, u)`` (n, 6, 24): ``A = J
    qddot+ + b``, ``dA = J d qddot+ + (dJ/dq qddot+, 0) + db``."""
    n = x.shape[0]
    nz = d_qddot.shape[2]
    dR = np.zeros((9, nz))
    dw = np.zeros((3, nz))
    A = np.empty(6)
    dA = np.empty((6, nz))
    w = np.empty(3)
    for i in range(n):
        for r in range(9):
            for k in range(14):
                dR[r, k] = R_WT_x[i, r, k]
        _tip_motion(J, x, qddot_next, b, i, w, A)
        for r in range(3):
            for k in range(7):
                acc = 0.0
                for c in range(7):
                    acc += J_q[i, r, c, k] * x[i, 7 + c]
                dw[r, k] = acc
                dw[r, 7 + k] = J[i, r, k]
        for r in range(6):
            for k in range(nz):
                acc = 0.0
                for c in range(7):
                    acc += J[i, r, c] * d_qddot[i, c, k]
                if k < 7:
                    for c in range(7):
                        acc += J_q[i, r, c, k] * qddot_next[i, c]
                if k < 14:
                    acc += b_x[i, r, k]
                dA[r, k] = acc
        tool_wrench(R_WT[i], dR, w, dw, A, dA, F_next[i], dF_next[i], tool,
                    W[i], dW[i])


@njit(cache=True)
def wrench_values(R_WT, J, x, qddot_next, b, F_next, tool, W):
    """The wrench of n steps (:func:`tool_wrench` without derivatives)."""
    none3, none6, none9 = np.empty((3, 0)), np.empty((6, 0)), np.empty(
        (9, 0))
    dW = np.empty((6, 0))
    w = np.empty(3)
    A = np.empty(6)
    for i in range(x.shape[0]):
        _tip_motion(J, x, qddot_next, b, i, w, A)
        tool_wrench(R_WT[i], none9, w, none3, A, none6, F_next[i], none3,
                    tool, W[i], dW)


@njit(cache=True)
def arm_step(M, nle, i, x_trj, u_trj, u_ff, x_bar, K, feedback, damping,
             dt):
    """Step ``i`` of the arm alone (14 states, semi-implicit Euler with
    ``qddot = M^-1 (u - D qdot - nle)``), the input as in :func:`step`
    (``u_ff[i] + K[i] (x[i] - x_bar[i])`` with ``feedback``). False when
    ``M`` is not positive definite or the new state is not finite."""
    x = x_trj[i]
    u = u_trj[i]
    for a in range(7):
        acc = u_ff[i, a]
        if feedback:
            for b in range(14):
                acc += K[i, a, b] * (x[b] - x_bar[i, b])
        u[a] = acc
    L = np.empty((7, 7))
    if not cholesky(M, L):
        return False
    rhs = np.empty((7, 1))
    for a in range(7):
        rhs[a, 0] = u[a] - damping[a] * x[7 + a] - nle[a]
    cho_solve(L, rhs)
    x_next = x_trj[i + 1]
    finite = True
    for a in range(7):
        x_next[7 + a] = x[7 + a] + dt * rhs[a, 0]
        x_next[a] = x[a] + dt * x_next[7 + a]
        finite = finite and np.isfinite(x_next[a]) and np.isfinite(
            x_next[7 + a])
    return finite
