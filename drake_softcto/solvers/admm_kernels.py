"""The ADMM's per-knot arithmetic compiled (numba): the DDP block's
augmented local model and the residuals of one iteration.

Both are loops over knots and components that numpy does as a dozen
small array operations each (fancy-indexed copies, ``np.maximum.at``,
batched products of 8 x 17 blocks); at N = 25 those cost ~0.3 ms of a
~3.3 ms receding-horizon update. Equal to the numpy expressions they
replace to round-off, NaN kept as numpy's ``max`` keeps it
(``tests/solvers/test_admm_kernels.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from drake_softcto.linalg import max_keep_nan


@njit(cache=True)
def add_proximal(l_x, l_xx, l_u, l_uu, x, u, sx, su, wx, wu, target_x,
                 target_u):
    """The proximal terms ``1/2 sum w (z - target)^2`` of the selected
    components into the local model, in place: gradients at knots 1..N
    (states) and 0..N-1 (inputs), and their diagonal Hessians (the
    ``_AugmentedProblem.calc_diff`` of :mod:`.admm`). Weights per knot
    and component: ``wx`` (N, |S_x|) for knots 1..N, ``wu`` (N, |S_u|)
    (:func:`as_rows`)."""
    for k in range(1, x.shape[0]):
        for j in range(sx.shape[0]):
            i = sx[j]
            w = wx[k - 1, j]
            l_x[k, i] += w * (x[k, i] - target_x[k, j])
            l_xx[k, i, i] += w
    for k in range(u.shape[0]):
        for j in range(su.shape[0]):
            i = su[j]
            w = wu[k, j]
            l_u[k, i] += w * (u[k, i] - target_u[k, j])
            l_uu[k, i, i] += w


@njit(cache=True)
def add_path_penalty(l_x, l_xx, c_x, w, e):
    """``rho_c/2 |c - target|^2`` Gauss-Newton into the state terms, in
    place: ``l_x += c_x' (w e)``, ``l_xx += c_x' diag(w) c_x`` per knot
    (``w`` the penalty per row, ``e = c - target``); zero rows of ``c_x``
    skipped."""
    n1, nc, nx = c_x.shape
    for k in range(n1):
        for r in range(nc):
            wr = w[k, r]
            g = wr * e[k, r]
            for a in range(nx):
                ca = c_x[k, r, a]
                if ca == 0.0:
                    continue
                l_x[k, a] += ca * g
                wca = wr * ca
                for b in range(nx):
                    l_xx[k, a, b] += wca * c_x[k, r, b]


@njit(cache=True)
def add_path_penalty_inputs(l_u, l_uu, l_ux, c_x, c_u, w, e):
    """The input rows of :func:`add_path_penalty` for constraints that
    read the knot's input (``c_u`` (N, n_c, nu)), in place: ``l_u += c_u'
    (w e)``, ``l_uu += c_u' diag(w) c_u``, ``l_ux += c_u' diag(w) c_x``."""
    n, nc, nu = c_u.shape
    add_path_penalty(l_u, l_uu, c_u, w[:n], e[:n])
    nx = c_x.shape[2]
    for k in range(n):
        for r in range(nc):
            for a in range(nu):
                wca = w[k, r] * c_u[k, r, a]
                if wca == 0.0:
                    continue
                for b in range(nx):
                    l_ux[k, a, b] += wca * c_x[k, r, b]


@njit(cache=True)
def _block_pass(v, first, sel, hat, prev, w, d, blocks, rho, r_b, s_b,
                level, dual_level):
    """:func:`box_residuals` over the rows ``first..`` of one of ``x``,
    ``u`` (``v``), the maxima carried in and returned."""
    for k in range(first, v.shape[0]):
        for j in range(sel.shape[0]):
            z = v[k, sel[j]] * d[j]
            h = hat[k, j] * d[j]
            b = blocks[j]
            r_b[b] = max_keep_nan(r_b[b], abs(z - h))
            s_b[b] = max_keep_nan(s_b[b], abs(h - prev[k, j] * d[j]))
            level = max_keep_nan(level, max_keep_nan(abs(z), abs(h)))
            dual_level = max_keep_nan(dual_level, abs(w[k, j] * d[j]) * rho[b])
    return level, dual_level


@njit(cache=True)
def box_residuals(x, u, sx, su, zx_hat, zu_hat, zx_prev, zu_prev, wx, wu,
                  dx, du, bx, bu, rho, r_b, s_b):
    """The projection block's residuals per block, over knots 1..N (the
    states) and 0..N-1 (the inputs), scaled (``D``): ``r_b = max |D (z -
    z_hat)|`` and ``s_b = rho max |D (z_hat - z_hat_prev)|`` into ``r_b``,
    ``s_b`` (n_blocks); returns ``(level, dual_level)``: ``max(|D z|,
    |D z_hat|)`` and ``max rho |D w|`` (the tolerances' scales)."""
    r_b[:] = 0.0
    s_b[:] = 0.0
    level, dual_level = _block_pass(x, 1, sx, zx_hat, zx_prev, wx, dx, bx,
                                    rho, r_b, s_b, 0.0, 0.0)
    level, dual_level = _block_pass(u, 0, su, zu_hat, zu_prev, wu, du, bu,
                                    rho, r_b, s_b, level, dual_level)
    for b in range(rho.shape[0]):
        s_b[b] *= rho[b]
    return level, dual_level


@njit(cache=True)
def path_residuals(c, c_hat, c_prev, y):
    """The path rows' ``(max |c - c_hat|, max |c_hat - c_hat_prev|, max
    |c|, max |y|)`` over all knots (the residuals' path part before the
    penalty ``rho_c``)."""
    r = s = level = dual = 0.0
    for k in range(c.shape[0]):
        for j in range(c.shape[1]):
            r = max_keep_nan(r, abs(c[k, j] - c_hat[k, j]))
            s = max_keep_nan(s, abs(c_hat[k, j] - c_prev[k, j]))
            level = max_keep_nan(level, abs(c[k, j]))
            dual = max_keep_nan(dual, abs(y[k, j]))
    return r, s, level, dual


def as_rows(w, shape: tuple) -> np.ndarray:
    """A weight (a scalar, per component or per row and component) as a
    C-contiguous float array of ``shape``, broadcast as numpy does."""
    w = np.asarray(w, dtype=float)
    if w.shape == shape and w.flags.c_contiguous:
        return w
    return np.ascontiguousarray(np.broadcast_to(w, shape))
