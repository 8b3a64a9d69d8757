"""The ADMM's compiled kernels against their numpy expressions."""

import numpy as np
import pytest

from drake_softcto.solvers import admm_kernels as K


def _augmented_numpy(model, x, u, sx, su, wx, wu, tx, tu, c, c_x, c_u, w,
                     tc):
    """The DDP block's local model as numpy writes it."""
    l_x, l_xx, l_u, l_uu, l_ux = (a.copy() for a in model)
    l_x[1:, sx] += wx * (x[1:, sx] - tx[1:])
    l_xx[1:, sx, sx] += wx
    l_u[:, su] += wu * (u[:, su] - tu)
    l_uu[:, su, su] += wu
    w = np.broadcast_to(w, c.shape)
    e = c - tc
    l_x += np.einsum("kcx,kc->kx", c_x, w * e)
    l_xx += np.swapaxes(c_x, 1, 2) @ (w[:, :, None] * c_x)
    n = c_u.shape[0]
    l_u += np.einsum("kcu,kc->ku", c_u, (w * e)[:n])
    wc_u = w[:n, :, None] * c_u
    l_uu += np.swapaxes(c_u, 1, 2) @ wc_u
    l_ux += np.swapaxes(wc_u, 1, 2) @ c_x[:n]
    return l_x, l_xx, l_u, l_uu, l_ux


@pytest.mark.parametrize("per_knot", [False, True])
def test_augmented_model_equals_numpy(per_knot):
    """Random models, selections, targets and sparse constraint
    Jacobians; weights per component (the ADMM) or per knot (a polish,
    with zeros where nothing is held), the path penalty a scalar or per
    row."""
    rng = np.random.default_rng(3)
    n, nx, nu, nc = 6, 9, 4, 5
    sx, su = np.array([0, 2, 3, 7]), np.array([1, 3])
    x, u = rng.standard_normal((n + 1, nx)), rng.standard_normal((n, nu))
    model = (rng.standard_normal((n + 1, nx)),
             rng.standard_normal((n + 1, nx, nx)),
             rng.standard_normal((n, nu)), rng.standard_normal((n, nu, nu)),
             rng.standard_normal((n, nu, nx)))
    tx = rng.standard_normal((n + 1, sx.size))
    tu = rng.standard_normal((n, su.size))
    if per_knot:
        wx = rng.uniform(0, 3, (n, sx.size)) * (rng.random((n, sx.size))
                                                 > 0.4)
        wu = rng.uniform(0, 3, (n, su.size)) * (rng.random((n, su.size))
                                                 > 0.4)
        w = rng.uniform(0, 5, (n + 1, nc)) * (rng.random((n + 1, nc)) > 0.5)
    else:
        wx, wu, w = rng.uniform(0, 3, sx.size), rng.uniform(0, 3, su.size), 2.5
    c, tc = rng.standard_normal((2, n + 1, nc))
    c_x = rng.standard_normal((n + 1, nc, nx)) * (rng.random((n + 1, nc, nx))
                                                  > 0.5)
    c_u = rng.standard_normal((n, nc, nu)) * (rng.random((n, nc, nu)) > 0.5)
    expected = _augmented_numpy(model, x, u, sx, su, wx, wu, tx, tu, c, c_x,
                                c_u, w, tc)
    l_x, l_xx, l_u, l_uu, l_ux = (a.copy() for a in model)
    K.add_proximal(l_x, l_xx, l_u, l_uu, x, u, sx, su,
                   K.as_rows(wx, (n, sx.size)), K.as_rows(wu, (n, su.size)),
                   tx, tu)
    wr = K.as_rows(w, c.shape)
    K.add_path_penalty(l_x, l_xx, c_x, wr, c - tc)
    K.add_path_penalty_inputs(l_u, l_uu, l_ux, c_x, c_u, wr, c - tc)
    for got, want in zip((l_x, l_xx, l_u, l_uu, l_ux), expected,
                         strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-12)


def _block_max(values, ids, n_blocks):
    out = np.zeros(n_blocks)
    with np.errstate(invalid="ignore"):
        np.maximum.at(out, ids, np.max(np.abs(values), axis=0))
    return out


@pytest.mark.parametrize("nan", [False, True])
def test_residuals_equal_numpy(nan):
    """The block residuals, their scales and the path part against the
    numpy expressions; a NaN anywhere in an iterate stays NaN."""
    rng = np.random.default_rng(5)
    n, nx, nu = 7, 10, 3
    sx, su = np.array([1, 2, 5, 6, 9]), np.array([0, 2])
    bx, bu = np.array([0, 0, 1, 1, 1]), np.array([2, 2])
    rho = np.array([0.5, 3.0, 7.0])
    x, u = rng.standard_normal((n + 1, nx)), rng.standard_normal((n, nu))
    if nan:
        x[3, 5] = np.nan
    zx_hat, zx_prev, wx = rng.standard_normal((3, n + 1, sx.size))
    zu_hat, zu_prev, wu = rng.standard_normal((3, n, su.size))
    dx, du = rng.uniform(0.5, 2, sx.size), rng.uniform(0.5, 2, su.size)
    zx, zu = x[:, sx], u[:, su]
    r_want = np.maximum(_block_max((zx[1:] - zx_hat[1:]) * dx, bx, 3),
                        _block_max((zu - zu_hat) * du, bu, 3))
    s_want = rho * np.maximum(
        _block_max((zx_hat[1:] - zx_prev[1:]) * dx, bx, 3),
        _block_max((zu_hat - zu_prev) * du, bu, 3))
    amax = [np.max(np.abs(a)) for a in (zx[1:] * dx, zu * du,
                                        zx_hat[1:] * dx, zu_hat * du)]
    level_want = np.nan if nan else max(amax)
    dual_want = np.max(np.concatenate([
        np.max(np.abs(wx[1:] * dx), axis=0) * rho[bx],
        np.max(np.abs(wu * du), axis=0) * rho[bu]]))
    r_b, s_b = np.zeros(3), np.zeros(3)
    level, dual = K.box_residuals(x, u, sx, su, zx_hat, zu_hat, zx_prev,
                                  zu_prev, wx, wu, dx, du, bx, bu, rho,
                                  r_b, s_b)
    np.testing.assert_allclose(r_b, r_want, rtol=1e-15)
    np.testing.assert_allclose(s_b, s_want, rtol=1e-15)
    np.testing.assert_allclose([level, dual], [level_want, dual_want],
                               rtol=1e-15)
    assert np.isnan(r_b[1]) == nan and np.isnan(level) == nan
    c, c_hat, c_prev, y = rng.standard_normal((4, n + 1, 4))
    if nan:
        c_hat[2, 1] = np.nan
    got = K.path_residuals(c, c_hat, c_prev, y)
    want = [np.max(np.abs(a)) for a in (c - c_hat, c_hat - c_prev, c, y)]
    np.testing.assert_allclose(got, want, rtol=1e-15)
