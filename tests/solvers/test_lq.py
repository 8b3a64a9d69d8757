"""DDP and ADMM on linear-quadratic problems with known answers."""

import numpy as np
import pytest
from pydrake.solvers import MathematicalProgram, OsqpSolver, SolverOptions

from drake_softcto.solvers.admm import ADMMOptions, ADMMSolver
from drake_softcto.solvers.ddp import DDPOptions, DDPSolver, QuadraticModel

DT = 0.1
A = np.array([[1.0, DT, 0.0], [0.0, 1.0, DT], [0.0, 0.0, 1.0]])
B = np.array([[0.0, 0.0], [0.0, 0.0], [DT, 0.5 * DT]])
Q = np.diag([10.0, 1.0, 0.1])
R = np.diag([0.1, 0.3])
Q_F = np.diag([100.0, 10.0, 1.0])
X0 = np.array([1.0, -0.3, 0.0])
N = 30
X_REF = np.array([0.2, 0.0, 0.0])


class LQProblem:
    """x+ = A x + B u, cost sum 1/2 (x-r)'Q(x-r) + 1/2 u'Ru + terminal."""

    nx, nu, horizon, x0 = 3, 2, N, X0

    def __init__(self, u_max=None, x1_min=None):
        self.u_max, self.x1_min = u_max, x1_min
        self.state_selection = np.array([1])
        self.input_selection = np.array([0, 1])
        self.state_scale = np.array([1.0])
        self.input_scale = np.array([1.0, 1.0])

    def step(self, x, u, i):
        return A @ x + B @ u

    def _cost(self, x, u):
        e = x - X_REF
        running = 0.5 * np.einsum("ki,ij,kj->", e[:-1], Q, e[:-1])
        running += 0.5 * np.einsum("ki,ij,kj->", u, R, u)
        return running + 0.5 * e[-1] @ Q_F @ e[-1]

    def calc(self, x, u):
        return self._cost(x, u), None

    def calc_diff(self, x, u):
        e = x - X_REF
        l_x = e @ Q
        l_x[-1] = Q_F @ e[-1]
        l_xx = np.repeat(Q[None], N + 1, axis=0)
        l_xx[-1] = Q_F
        model = QuadraticModel(
            np.repeat(A[None], N, axis=0), np.repeat(B[None], N, axis=0),
            l_x, u @ R, l_xx, np.repeat(R[None], N, axis=0),
            np.zeros((N, 2, 3)))
        return model, None, None

    def project(self, zx, zu):
        zx, zu = zx.copy(), zu.copy()
        if self.x1_min is not None:
            zx[:, 0] = np.maximum(zx[:, 0], self.x1_min)
        if self.u_max is not None:
            zu = np.clip(zu, -self.u_max, self.u_max)
        return zx, zu

    def constraint_violation(self, x, u):
        v = 0.0
        if self.u_max is not None:
            v = max(v, float(np.max(np.abs(u) - self.u_max)))
        if self.x1_min is not None:
            v = max(v, float(np.max(self.x1_min - x[1:, 1])))
        return max(v, 0.0)

    def path_constraint_violation(self, x, c=None):
        return 0.0


class _DDPView:
    """The LQ problem as a plain DDP problem (cost without constraints)."""

    def __init__(self, problem):
        self.p = problem
        self.nx, self.nu, self.horizon, self.x0 = 3, 2, N, X0

    def step(self, x, u, i):
        return self.p.step(x, u, i)

    def calc(self, x, u):
        return self.p.calc(x, u)[0]

    def calc_diff(self, x, u):
        return self.p.calc_diff(x, u)[0]


def _riccati():
    P = Q_F
    p = -Q_F @ X_REF
    gains = []
    for _ in range(N):
        S = R + B.T @ P @ B
        K = -np.linalg.solve(S, B.T @ P @ A)
        k = -np.linalg.solve(S, B.T @ p)
        gains.append((K, k))
        p = -Q @ X_REF + A.T @ p + K.T @ (S @ k + B.T @ p) + (
            A.T @ P @ B @ k)
        P = Q + A.T @ P @ A + A.T @ P @ B @ K
    x, u = [X0], []
    for K, k in reversed(gains):
        u.append(K @ x[-1] + k)
        x.append(A @ x[-1] + B @ u[-1])
    return np.array(x), np.array(u)


def test_ilqr_converges_in_one_iteration_and_matches_riccati():
    solver = DDPSolver(_DDPView(LQProblem()), DDPOptions(
        max_iterations=5, tolerance=1e-10, initial_regularization=0.0,
        min_regularization=0.0))
    result = solver.solve(np.zeros((N, 2)))
    x_ref, u_ref = _riccati()
    assert result.status == "converged"
    # One step with alpha = 1 solves it; the second finds nothing to do.
    assert result.trace.step_size[0] == 1.0
    assert result.iterations <= 2
    np.testing.assert_allclose(result.u_trj, u_ref, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(result.x_trj, x_ref, rtol=1e-9, atol=1e-9)


def _program_solution(u_max, x1_min):
    """The same problem as one QP, solved by OSQP with polishing.

    (Clarabel's interior-point answer is only good to ~1e-4 in u here:
    the cost is flat along some input directions and its iterates stop
    4e-7 outside the bounds; OSQP's polished active-set answer is exact.)
    """
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(N + 1, 3, "x")
    u = prog.NewContinuousVariables(N, 2, "u")
    prog.AddLinearEqualityConstraint(np.eye(3), X0, x[0])
    for i in range(N):
        prog.AddLinearEqualityConstraint(
            np.hstack([A, B, -np.eye(3)]), np.zeros(3),
            np.concatenate([x[i], u[i], x[i + 1]]))
        prog.AddQuadraticCost(Q, -Q @ X_REF, x[i], is_convex=True)
        prog.AddQuadraticCost(R, np.zeros(2), u[i], is_convex=True)
        prog.AddBoundingBoxConstraint(-u_max, u_max, u[i])
        prog.AddBoundingBoxConstraint(x1_min, np.inf, x[i + 1, 1])
    prog.AddQuadraticCost(Q_F, -Q_F @ X_REF, x[N], is_convex=True)
    options = SolverOptions()
    for name, value in (("eps_abs", 1e-10), ("eps_rel", 1e-10),
                        ("polishing", 1), ("max_iter", 100000)):
        options.SetOption(OsqpSolver.id(), name, value)
    result = OsqpSolver().Solve(prog, None, options)
    assert result.is_success()
    return result.GetSolution(x), result.GetSolution(u)


@pytest.mark.parametrize("x1_min, options", [
    # Input bounds only: fast with residual balancing.
    (-np.inf, dict(max_iterations=1000, residual_balancing=True)),
    # Input and state bounds: ADMM's tail is slow on state constraints
    # (the paper stops at 1e-2); fixed rho reaches 1e-4 in a few
    # thousand cheap iterations.
    (-0.35, dict(max_iterations=6000, residual_balancing=False)),
])
def test_admm_matches_qp_on_box_constrained_lq(x1_min, options):
    u_max = 1.2
    problem = LQProblem(u_max=u_max,
                        x1_min=None if np.isinf(x1_min) else x1_min)
    solver = ADMMSolver(problem, ADMMOptions(
        ddp_iterations=1, ddp_tolerance=1e-14, absolute_tolerance=1e-9,
        relative_tolerance=1e-9, rho=10.0, **options))
    result = solver.solve(np.zeros((N, 2)))
    x_qp, u_qp = _program_solution(u_max, x1_min)
    # The constraints are active (else the test could not fail).
    assert np.max(np.abs(u_qp)) > u_max - 1e-9
    if np.isfinite(x1_min):
        assert np.min(x_qp[1:, 1]) < x1_min + 1e-9
    np.testing.assert_allclose(result.u_trj, u_qp, atol=1e-4)
    np.testing.assert_allclose(result.x_trj, x_qp, atol=1e-4)
    assert result.max_constraint_violation < 1e-4


def test_held_components_with_inward_multipliers_are_released():
    """The polish's active-set step: a component held at its bound whose
    multiplier points into the set is flagged for release; one pointing
    out (the constraint pushes) is kept; knot 0 and free components are
    never flagged."""
    from drake_softcto.solvers.admm import _AugmentedProblem, _cone_excess

    problem = LQProblem(u_max=1.0, x1_min=-0.35)
    aug = _AugmentedProblem(problem)
    zx_hat = np.full((N + 1, 1), -0.35)  # at the lower bound x1 >= -0.35
    zu_hat = np.zeros((N, 2))
    mx = np.zeros((N + 1, 1))
    mx[3], mx[5], mx[0] = 0.1, -0.1, 0.1  # inward, outward, knot 0
    hold_x = np.ones((N + 1, 1), dtype=bool)
    hold_u = np.zeros((N, 2), dtype=bool)
    excess_x, excess_u = _cone_excess(problem, aug, zx_hat, zu_hat, mx,
                                      np.zeros((N, 2)), hold_x, hold_u)
    free_x, free_u = excess_x > 1e-3, excess_u > 1e-3
    assert np.flatnonzero(free_x[:, 0]).tolist() == [3]
    assert not free_u.any()
    # Not held: not flagged, whatever its multiplier.
    hold_x[3] = False
    excess_x, _ = _cone_excess(problem, aug, zx_hat, zu_hat, mx,
                               np.zeros((N, 2)), hold_x, hold_u)
    assert not (excess_x > 1e-3).any()


def test_violation_tolerance_holds_converged_to_an_absolute_bound():
    """Loose residual tolerances stop the ADMM at a violation of ~1e-3;
    with ``violation_tolerance`` its ``converged`` iterate meets it."""
    results = {}
    for tolerance in (None, 1e-7):
        problem = LQProblem(u_max=1.2, x1_min=-0.35)
        results[tolerance] = ADMMSolver(problem, ADMMOptions(
            max_iterations=3000, absolute_tolerance=1e-3,
            relative_tolerance=1e-3, polish=False,
            violation_tolerance=tolerance)).solve(np.zeros((N, 2)))
    loose, tight = results[None], results[1e-7]
    assert loose.status == tight.status == "converged"
    assert loose.max_constraint_violation > 1e-4
    assert tight.max_constraint_violation <= 1e-7
    assert tight.iterations > loose.iterations


def test_polish_penalty_growth_reaches_the_qp_in_fewer_rounds():
    """The polish's method of multipliers with the held boxes' penalty
    grown after slow rounds: the same answer as OSQP (state and input
    bounds both binding), in fewer DDP iterations than with the penalty
    fixed. The same schedule of early polishes for both (no backoff
    after a refused one: with the penalty fixed, most are refused, and
    the backoff's later polish converged 4e-4 from OSQP's inputs, within
    the solver's tolerances but not this test's 1e-4)."""
    u_max, x1_min = 1.2, -0.35
    x_qp, u_qp = _program_solution(u_max, x1_min)
    results = {}
    for growth in (1.0, 10.0):
        problem = LQProblem(u_max=u_max, x1_min=x1_min)
        results[growth] = ADMMSolver(problem, ADMMOptions(
            max_iterations=400, ddp_iterations=1, ddp_tolerance=1e-14,
            absolute_tolerance=1e-6, relative_tolerance=1e-6, rho=10.0,
            polish_penalty_growth=growth,
            early_polish_backoff=1.0)).solve(np.zeros((N, 2)))
    fixed, grown = results[1.0], results[10.0]
    for result in (fixed, grown):
        assert result.status == "converged", result.message
        np.testing.assert_allclose(result.u_trj, u_qp, atol=1e-4)
        np.testing.assert_allclose(result.x_trj, x_qp, atol=1e-4)
        assert result.max_constraint_violation < 1e-6
    assert grown.ddp_iterations < fixed.ddp_iterations
