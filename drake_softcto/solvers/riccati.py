"""The DDP backward (Riccati) pass compiled (numba), box QP included.

The recursion of :meth:`~drake_softcto.solvers.ddp.DDPSolver.
backward_pass` (Tassa, Erez, Todorov 2012; with input bounds the box QP
of Tassa, Mansard, Todorov 2014) over all knots in one call::

    Q_x  = l_x + F_x' V_x          Q_u  = l_u + F_u' V_x
    Q_xx = l_xx + F_x' V_xx F_x    Q_ux = l_ux + F_u' V_xx F_x
    Q_uu = l_uu + F_u' V_xx F_u    H    = Q_uu + mu S^-2
    [k, K] = -H^-1 [Q_u, Q_ux]     (the box QP's k and free-row K)
    V_x  = Q_x + K' Q_uu k + K' Q_u + Q_ux' k
    V_xx = Q_xx + K' Q_uu K + K' Q_ux + Q_ux' K   (symmetrized)
    dV1 += k' Q_u,   dV2 += 1/2 k' Q_uu k.

Returns ``ok = False`` where the Python pass returns None (``H`` not
positive definite, a non-finite gain). Tested equal to the Python pass
(which stays for full DDP's tensor terms).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from drake_softcto.linalg import cho_solve, cholesky


@njit(cache=True)
def _qp_value(H, g, z):
    return 0.5 * z @ (H @ z) + g @ z


@njit(cache=True)
def _free_set(H, g, lower, upper, k, free):
    """The gradient ``g + H k``; ``free`` marks the components not
    clamped (at a bound with the gradient pushing out)."""
    grad = g + H @ k
    for i in range(k.shape[0]):
        free[i] = not ((k[i] <= lower[i] and grad[i] > 0.0)
                       or (k[i] >= upper[i] and grad[i] < 0.0))
    return grad


@njit(cache=True)
def box_qp(H, g, lower, upper, k0, max_iterations=50):
    """``min 1/2 k' H k + g' k`` s.t. ``lower <= k <= upper`` by
    projected Newton (Bertsekas 1982; :func:`~drake_softcto.solvers.ddp.
    box_qp` documents it): ``(k, free)``."""
    n = g.shape[0]
    k = np.minimum(np.maximum(k0, lower), upper)
    g_scale = 1.0 + np.max(np.abs(g))
    free = np.ones(n, dtype=np.bool_)
    for _ in range(max_iterations):
        grad = _free_set(H, g, lower, upper, k, free)
        m = 0
        worst = 0.0
        for i in range(n):
            if free[i]:
                m += 1
                worst = max(worst, abs(grad[i]))
        if m == 0 or worst <= 1e-13 * g_scale:
            break
        idx = np.flatnonzero(free)
        H_ff = np.empty((m, m))
        rhs = np.empty((m, 1))
        for a in range(m):
            rhs[a, 0] = -grad[idx[a]]
            for b in range(m):
                H_ff[a, b] = H[idx[a], idx[b]]
        Lf = np.empty((m, m))
        cholesky(H_ff, Lf)
        cho_solve(Lf, rhs)
        step = np.zeros(n)
        for a in range(m):
            step[idx[a]] = rhs[a, 0]
        f0 = _qp_value(H, g, k)
        alpha = 1.0
        while True:
            cand = np.minimum(np.maximum(k + alpha * step, lower), upper)
            if _qp_value(H, g, cand) <= f0 + 1e-4 * (grad @ (cand - k)) or (
                    alpha < 1e-12):
                break
            alpha *= 0.5
        moved = np.max(np.abs(cand - k)) > 1e-15 * (1.0 + np.max(
            np.abs(k)))
        k = cand
        if not moved:
            break
    _free_set(H, g, lower, upper, k, free)
    return k, free


@njit(cache=True)
def backward_pass(F_x, F_u, l_x, l_u, l_xx, l_uu, l_ux, mu, metric,
                  bounded, lower, upper, u_bar, k, K):
    """The pass (module doc) into ``k`` (N, nu) and ``K`` (N, nu, nx);
    returns ``(ok, dV1, dV2)``. ``bounded``: apply the box ``lower <=
    u_bar + k <= upper``."""
    # Buffers made once; ``[F_x F_u]`` stacked so that one product gives
    # every block of Q and two more the value update (measured at 17
    # states, 7 inputs: 8.2 us per knot against 11.5 us with a product per
    # block and temporaries per knot; folding the gains' vector products
    # into the matrix ones, 8.4-8.7 against 8.6-8.9 us).
    n, nx, nu = F_u.shape[0], F_u.shape[1], F_u.shape[2]
    nz = nx + nu
    V_x = l_x[n].copy()
    V_xx = l_xx[n].copy()
    dV1 = 0.0
    dV2 = 0.0
    H = np.empty((nu, nu))
    Lf = np.empty((nu, nu))
    G = np.empty((nu, 1 + nx))
    AB = np.empty((nx, nz))
    VAB = np.empty((nx, nz))
    Q = np.empty((nz, nz))
    q = np.empty(nz)
    TG = np.empty((nu, 1 + nx))  # Q_uu [k K]
    WK = np.empty((nx, 1 + nx))  # S1' [s2 S2]
    Q_xx = np.empty((nx, nx))
    Q_ux = np.empty((nu, nx))
    Q_uu = np.empty((nu, nu))
    Q_x = np.empty(nx)
    Q_u = np.empty(nu)
    S1 = np.empty((2 * nu, nx))
    S2 = np.empty((2 * nu, 1 + nx))  # [s2 S2]
    for i in range(n - 1, -1, -1):
        AB[:, :nx] = F_x[i]
        AB[:, nx:] = F_u[i]
        np.dot(V_xx, AB, VAB)
        np.dot(AB.T, VAB, Q)
        np.dot(AB.T, V_x, q)
        for a in range(nx):
            Q_x[a] = q[a] + l_x[i, a]
            for b in range(nx):
                Q_xx[a, b] = Q[a, b] + l_xx[i, a, b]
        for a in range(nu):
            Q_u[a] = q[nx + a] + l_u[i, a]
            for b in range(nx):
                Q_ux[a, b] = Q[nx + a, b] + l_ux[i, a, b]
            for b in range(nu):
                Q_uu[a, b] = Q[nx + a, nx + b] + l_uu[i, a, b]
        for a in range(nu):
            for b in range(nu):
                H[a, b] = Q_uu[a, b] + mu * metric[a, b]
        if not cholesky(H, Lf):
            return False, 0.0, 0.0
        for a in range(nu):
            G[a, 0] = -Q_u[a]
            for b in range(nx):
                G[a, 1 + b] = -Q_ux[a, b]
        cho_solve(Lf, G)
        if not np.isfinite(G.sum()):
            return False, 0.0, 0.0
        if bounded:
            lo = lower - u_bar[i]
            hi = upper - u_bar[i]
            clamp = False
            for a in range(nu):
                if (G[a, 0] < lo[a] or G[a, 0] > hi[a] or lo[a] >= 0.0
                        or hi[a] <= 0.0):
                    clamp = True
            if clamp:
                kk, free = box_qp(H, Q_u, lo, hi, G[:, 0].copy())
                G[:, :] = 0.0
                G[:, 0] = kk
                m = 0
                for a in range(nu):
                    m += free[a]
                if m > 0:
                    idx = np.flatnonzero(free)
                    H_ff = np.empty((m, m))
                    R = np.empty((m, nx))
                    for a in range(m):
                        for b in range(m):
                            H_ff[a, b] = H[idx[a], idx[b]]
                        for b in range(nx):
                            R[a, b] = -Q_ux[idx[a], b]
                    Lff = np.empty((m, m))
                    cholesky(H_ff, Lff)
                    cho_solve(Lff, R)
                    for a in range(m):
                        for b in range(nx):
                            G[idx[a], 1 + b] = R[a, b]
        kv = k[i]
        Kv = K[i]
        kv[:] = G[:, 0]
        Kv[:, :] = G[:, 1:]
        # [K; Q_ux]' [Q_uu k + Q_u, Q_uu K + Q_ux; k, K], one product
        # each (Q_uu [k K], S1' S2).
        S1[:nu] = Kv
        S1[nu:] = Q_ux
        np.dot(Q_uu, G, TG)
        acc = 0.0
        for a in range(nu):
            acc += kv[a] * TG[a, 0]
        dV2 += 0.5 * acc
        for a in range(nu):
            S2[a, 0] = TG[a, 0] + Q_u[a]
            S2[nu + a, 0] = kv[a]
            for b in range(nx):
                S2[a, 1 + b] = TG[a, 1 + b] + Q_ux[a, b]
                S2[nu + a, 1 + b] = Kv[a, b]
        np.dot(S1.T, S2, WK)
        for a in range(nx):
            V_x[a] = Q_x[a] + WK[a, 0]
            for b in range(a, nx):
                s = Q_xx[a, b] + 0.5 * (WK[a, 1 + b] + WK[b, 1 + a])
                V_xx[a, b] = s
                V_xx[b, a] = s
        dV1 += kv @ Q_u
    return True, dV1, dV2


@njit(cache=True)
def reduced_gram(F_x, F_u, l_xx, l_uu, l_ux, c_x, c_u, reg):
    """``(ok, M)``, ``M = G' H^-1 G`` (m, m) for the reduced
    Gauss-Newton Hessian ``H`` of the local model (``reg`` added to each
    ``Q_uu``) and columns ``G`` as per-knot terms ``c_x`` (N+1, nx, m),
    ``c_u`` (N, nu, m): one backward factorization, then the closed-loop
    forward pass of every column (:func:`~drake_softcto.solvers.kkt.
    _riccati_solve`, the judge's). ``ok`` False when a ``Q_uu`` is not
    positive definite."""
    n, nx, nu = F_u.shape[0], F_u.shape[1], F_u.shape[2]
    m = c_x.shape[2]
    V_xx = l_xx[n].copy()
    V_x = np.ascontiguousarray(c_x[n]).copy()
    k = np.empty((n, nu, m))
    K = np.empty((n, nu, nx))
    Lf = np.empty((nu, nu))
    H = np.empty((nu, nu))
    M = np.zeros((m, m))
    for i in range(n - 1, -1, -1):
        A = np.ascontiguousarray(F_x[i])
        B = np.ascontiguousarray(F_u[i])
        VB = V_xx @ B
        Q_uu = l_uu[i] + B.T @ VB + reg
        Q_ux = l_ux[i] + VB.T @ A
        Q_xx = l_xx[i] + A.T @ (V_xx @ A)
        Q_x = np.ascontiguousarray(c_x[i]) + A.T @ V_x
        Q_u = np.ascontiguousarray(c_u[i]) + B.T @ V_x
        for a in range(nu):
            for b in range(nu):
                H[a, b] = Q_uu[a, b]
        if not cholesky(H, Lf):
            return False, M
        Ki = -Q_ux
        ki = -Q_u
        cho_solve(Lf, Ki)
        cho_solve(Lf, ki)
        K[i] = Ki
        k[i] = ki
        V_x = Q_x + Q_ux.T @ ki
        V_xx = Q_xx + Q_ux.T @ Ki
        V_xx = 0.5 * (V_xx + V_xx.T)
    dx = np.zeros((nx, m))
    for i in range(n):
        Ki = np.ascontiguousarray(K[i])
        du = np.ascontiguousarray(k[i]) + Ki @ dx
        M -= np.ascontiguousarray(c_x[i]).T @ dx + np.ascontiguousarray(
            c_u[i]).T @ du
        dx = np.ascontiguousarray(F_x[i]) @ dx + np.ascontiguousarray(
            F_u[i]) @ du
    M -= np.ascontiguousarray(c_x[n]).T @ dx
    return True, M
