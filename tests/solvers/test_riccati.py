"""The compiled backward pass against the Python pass."""

import numpy as np
import pytest

from drake_softcto.solvers.ddp import DDPOptions, DDPSolver, QuadraticModel


def _model(rng, n=12, nx=5, nu=3, indefinite=False):
    F_x = np.eye(nx) + 0.1 * rng.standard_normal((n, nx, nx))
    F_u = rng.standard_normal((n, nx, nu))
    A = rng.standard_normal((n + 1, nx, nx))
    B = rng.standard_normal((n, nu, nu))
    l_uu = B @ np.transpose(B, (0, 2, 1)) + 0.1 * np.eye(nu)
    if indefinite:
        l_uu[n // 2] = -10.0 * np.eye(nu)
    return QuadraticModel(F_x, F_u, rng.standard_normal((n + 1, nx)),
                          rng.standard_normal((n, nu)),
                          A @ np.transpose(A, (0, 2, 1)), l_uu,
                          0.1 * rng.standard_normal((n, nu, nx)))


class _Problem:
    nx, nu = 5, 3

    def __init__(self, bounds=None):
        self.input_bounds = bounds
        self.regularization_scale = np.array([1.0, 10.0, 0.1])


@pytest.mark.parametrize("bounded", [False, True])
def test_compiled_pass_equals_the_python_pass(bounded):
    """Gains, ``dV1``, ``dV2`` to round-off, with the box QP clamping
    some inputs (both bounds) when bounded; an indefinite ``Q_uu`` is
    refused by both."""
    rng = np.random.default_rng(8)
    bounds = (np.full(3, -0.3), np.full(3, 0.2)) if bounded else None
    clamped = 0
    for trial in range(6):
        model = _model(rng)
        u_bar = 0.1 * rng.standard_normal((12, 3))
        results = []
        for compiled in (False, True):
            solver = DDPSolver(_Problem(bounds), DDPOptions(
                compiled_backward=compiled))
            solver.regularization = 1e-3 * (trial + 1)
            results.append(solver.backward_pass(model, u_bar=u_bar))
        (k0, K0, a0, b0), (k1, K1, a1, b1) = results
        assert np.max(np.abs(k0 - k1)) < 1e-10 * (1 + np.max(np.abs(k0)))
        assert np.max(np.abs(K0 - K1)) < 1e-10 * (1 + np.max(np.abs(K0)))
        assert abs(a0 - a1) < 1e-10 * (1 + abs(a0))
        assert abs(b0 - b1) < 1e-10 * (1 + abs(b0))
        if bounded:
            u = u_bar + k1
            assert np.all(u >= bounds[0] - 1e-12)
            assert np.all(u <= bounds[1] + 1e-12)
            clamped += int(np.sum(np.isclose(u, bounds[0])
                                  | np.isclose(u, bounds[1])))
    if bounded:
        assert clamped > 5
    for compiled in (False, True):
        solver = DDPSolver(_Problem(), DDPOptions(compiled_backward=compiled))
        assert solver.backward_pass(_model(rng, indefinite=True)) is None


def test_compiled_gram_equals_the_python_judge_pass():
    """The judge's ``G' H^-1 G`` compiled against its Python recursion,
    and an indefinite ``Q_uu`` refused by both."""
    from drake_softcto.solvers.kkt import _gram, _riccati_solve

    rng = np.random.default_rng(9)
    model = _model(rng)
    c_x = rng.standard_normal((13, 5, 4))
    c_u = rng.standard_normal((12, 3, 4))
    reg = 1e-6 * np.eye(3)
    exact = _riccati_solve(model, c_x, c_u, reg)
    fast = _gram(model, c_x, c_u, reg)
    assert np.max(np.abs(fast - exact)) < 1e-10 * np.max(np.abs(exact))
    bad = _model(rng, indefinite=True)
    assert _riccati_solve(bad, c_x, c_u, reg) is None
    assert _gram(bad, c_x, c_u, reg) is None
