"""The promises of the solvers: what stopped them, re-checked; no wasted
linearizations; a regularization that does not depend on input units."""

import numpy as np
import pytest

from drake_softcto.solvers.admm import ADMMOptions, ADMMSolver
from drake_softcto.solvers.ddp import DDPOptions, DDPSolver, QuadraticModel
from tests.solvers.test_lq import LQProblem, N, _DDPView


class _Counting(_DDPView):
    """Records the points at which ``calc_diff`` is called; its gradient
    can be made wrong so that line searches are rejected."""

    def __init__(self, problem, wrong_gradient=False):
        super().__init__(problem)
        self.points = []
        self.wrong = wrong_gradient

    def calc_diff(self, x, u):
        self.points.append((x.tobytes(), u.tobytes()))
        model = super().calc_diff(x, u)
        if self.wrong:  # a descent direction that does not descend
            model = QuadraticModel(model.F_x, model.F_u, -model.l_x,
                                   -model.l_u, model.l_xx, model.l_uu,
                                   model.l_ux)
        return model


def test_no_new_linearization_after_a_rejected_line_search():
    problem = _Counting(LQProblem(), wrong_gradient=True)
    solver = DDPSolver(problem, DDPOptions(max_iterations=6,
                                           line_search_steps=2))
    result = solver.solve(np.full((N, 2), 0.3))
    assert result.status in ("max_iterations", "stalled")
    assert len(result.trace.step_size) >= 6  # every line search rejected
    assert all(alpha == 0.0 for alpha in result.trace.step_size)
    # The point never moved: one linearization served every iteration.
    assert len(set(problem.points)) == 1
    assert len(problem.points) == 1


def test_a_decrement_at_the_least_regularization_is_not_recomputed():
    """At ``min_regularization`` the main loop's backward pass is the
    decrement's own: the LQ problem converges in two iterations with two
    backward passes (not four), and reports the same decrement as one
    measured on its own at the returned iterate."""
    options = DDPOptions(max_iterations=5, tolerance=1e-10,
                         initial_regularization=1e-9,
                         min_regularization=1e-9)
    solver = DDPSolver(_DDPView(LQProblem()), options)
    passes = []
    original = solver.backward_pass

    def counted(*args, **kwargs):
        passes.append(solver.regularization)
        return original(*args, **kwargs)

    solver.backward_pass = counted
    result = solver.solve(np.zeros((N, 2)))
    assert result.status == "converged"
    assert result.iterations == 2
    assert len(passes) == result.iterations
    check = DDPSolver(_DDPView(LQProblem()), options)
    model = check.problem.calc_diff(result.x_trj, result.u_trj)
    assert check._decrement(model, None, result.u_trj) == pytest.approx(
        result.expected_reduction, rel=1e-12, abs=1e-18)


def test_regularization_is_measured_in_the_inputs_units():
    """Input 0 expressed in units 100 times smaller (u' = 100 u): with
    ``regularization_scale`` saying so, a strongly regularized DDP takes
    the very same steps."""

    class Scaled(_DDPView):
        regularization_scale = np.array([100.0, 1.0])
        S = np.diag([0.01, 1.0])  # u = S u'

        def step(self, x, u, i):
            return super().step(x, self.S @ u, i)

        def calc(self, x, u):
            return super().calc(x, u @ self.S)

        def calc_diff(self, x, u):
            m = super().calc_diff(x, u @ self.S)
            return QuadraticModel(m.F_x, m.F_u @ self.S, m.l_x,
                                  m.l_u @ self.S, m.l_xx,
                                  self.S @ m.l_uu @ self.S,
                                  self.S @ m.l_ux)

    options = dict(max_iterations=3, initial_regularization=10.0,
                   min_regularization=10.0, regularization_factor=1.0)
    plain = DDPSolver(_DDPView(LQProblem()), DDPOptions(**options))
    scaled = DDPSolver(Scaled(LQProblem()), DDPOptions(**options))
    a = plain.solve(np.zeros((N, 2)))
    b = scaled.solve(np.zeros((N, 2)))
    np.testing.assert_allclose(b.u_trj @ Scaled.S, a.u_trj, rtol=1e-9,
                               atol=1e-12)
    assert a.cost != b.cost or a.iterations == b.iterations
    # Regularized steps are short: far from the optimum after 3 steps.
    assert not a.stationary


def test_converged_admm_reports_its_rule_and_ddp_statuses():
    problem = LQProblem(u_max=1.2)
    solver = ADMMSolver(problem, ADMMOptions(
        ddp_iterations=1, ddp_tolerance=1e-12, absolute_tolerance=1e-7,
        relative_tolerance=1e-7, rho=10.0, max_iterations=2000))
    result = solver.solve(np.zeros((N, 2)))
    assert result.status == "converged"
    assert result.stopping_rule in ("residuals", "residuals+polish",
                                    "early_polish")
    # Every DDP block is counted, and unfinished ones are reported.
    assert sum(result.ddp_statuses.values()) >= result.iterations
    assert set(result.ddp_statuses) <= {"converged", "max_iterations",
                                        "stalled"}
    assert result.max_constraint_violation < 1e-6
    trace = result.trace
    assert len(trace.primal_tolerance) == result.iterations
    # The rule held at the returned iterate (re-tested by the solver): a
    # polished iterate's primal residual is measured against its own
    # projection; its dual residual is the last ADMM iterate's, measured,
    # never assigned (the polish has no splitting of its own).
    assert result.primal_residual <= trace.primal_tolerance[-1]
    assert result.dual_residual == trace.dual_residual[-1]
    if result.stopping_rule == "residuals":
        assert result.dual_residual <= trace.dual_tolerance[-1]


class _StuckLQ(LQProblem):
    """An LQ problem whose DDP block cannot move (its gradient is
    wrong, every line search is rejected): ADMM's split residuals are then
    exactly zero at the guess, which is not optimal."""

    def calc_diff(self, x, u):
        m, c, c_x = super().calc_diff(x, u)
        return QuadraticModel(m.F_x, m.F_u, -m.l_x, -m.l_u, m.l_xx,
                              m.l_uu, m.l_ux), c, c_x


def test_an_unsolved_ddp_block_is_never_called_converged():
    problem = _StuckLQ(u_max=1.2)
    solver = ADMMSolver(problem, ADMMOptions(
        ddp_iterations=2, rho=10.0, max_iterations=5, polish=False))
    result = solver.solve(np.full((N, 2), 0.5))
    # r = s = 0 (nothing moved), but the block's problem is not solved.
    assert result.trace.primal_residual[0] < 1e-12
    assert result.trace.dual_residual[0] < 1e-12
    assert result.trace.stationarity[0] > 1e-3
    assert result.status == "max_iterations"
    assert "converged" not in result.ddp_statuses


def test_box_qp_matches_a_generic_qp_solver():
    from scipy.optimize import Bounds, minimize

    from drake_softcto.solvers.ddp import box_qp

    rng = np.random.default_rng(3)
    for _ in range(20):
        M = rng.standard_normal((4, 4))
        H = M @ M.T + 0.1 * np.eye(4)
        g = rng.standard_normal(4) * 3.0
        lower, upper = -rng.uniform(0.1, 1.0, 4), rng.uniform(0.1, 1.0, 4)
        k, free = box_qp(H, g, lower, upper, np.zeros(4))
        ref = minimize(lambda z, H=H, g=g: 0.5 * z @ H @ z + g @ z,
                       np.zeros(4), jac=lambda z, H=H, g=g: H @ z + g,
                       method="L-BFGS-B",
                       bounds=Bounds(lower, upper),
                       options={"ftol": 1e-15, "gtol": 1e-12})
        np.testing.assert_allclose(k, ref.x, atol=1e-6)
        at_bound = np.isclose(k, lower) | np.isclose(k, upper)
        assert np.all(free | at_bound)


def test_control_limited_ddp_matches_the_qp_on_input_boxes():
    """Input boxes inside DDP (``input_bounds``): the LQ problem with
    |u| <= 1.2 is solved to the QP's answer, with no splitting."""
    from tests.solvers.test_lq import _program_solution

    u_max = 1.2

    class Limited(_DDPView):
        input_bounds = (np.full(2, -u_max), np.full(2, u_max))

    solver = DDPSolver(Limited(LQProblem()), DDPOptions(
        max_iterations=50, tolerance=1e-14, absolute_tolerance=1e-16))
    result = solver.solve(np.zeros((N, 2)))
    x_qp, u_qp = _program_solution(u_max, -np.inf)
    assert np.max(np.abs(u_qp)) > u_max - 1e-9  # the box binds
    assert result.stationary
    np.testing.assert_allclose(result.u_trj, u_qp, atol=1e-6)
    np.testing.assert_allclose(result.x_trj, x_qp, atol=1e-6)
    assert np.max(np.abs(result.u_trj)) <= u_max


def test_a_model_that_fails_is_a_status_not_an_exception():
    class Failing(_DDPView):
        calls = 0

        def calc_diff(self, x, u):
            Failing.calls += 1
            if Failing.calls > 1:
                raise RuntimeError("the implicit step has no solution here")
            return super().calc_diff(x, u)

    result = DDPSolver(Failing(LQProblem()), DDPOptions(
        max_iterations=5)).solve(np.zeros((N, 2)))
    assert result.status == "numerical_failure"
    assert "no solution here" in result.message
    assert result.x_trj is not None and not result.stationary


class _Evidenced(LQProblem):
    """The infeasible LQ problem below, with a proof to give."""

    def infeasibility_evidence(self):
        return "x1 at knot 1 is -0.3, fixed by the start"


def test_a_stalled_residual_is_infeasible_only_with_evidence():
    """x1 >= 0 from knot 1, where the start fixes x1 = -0.3: the primal
    residual stalls at the largest penalty. Without the problem's
    evidence the status is ``stalled`` (a stall is no proof); with it,
    ``infeasible`` and the evidence in the message."""
    options = ADMMOptions(ddp_iterations=3, rho=1.0, rho_max=16.0,
                          stall_iterations=5, max_iterations=400,
                          polish=False)
    plain = ADMMSolver(LQProblem(x1_min=0.0), options).solve(
        np.zeros((N, 2)))
    assert plain.status == "stalled" and plain.stopping_rule == "infeasible"
    assert "no evidence" in plain.message
    assert plain.max_constraint_violation > 0.29
    proven = ADMMSolver(_Evidenced(x1_min=0.0), options).solve(
        np.zeros((N, 2)))
    assert proven.status == "infeasible"
    assert proven.message.endswith("x1 at knot 1 is -0.3, fixed by the "
                                   "start")


class _Flat(_DDPView):
    """A Gauss-Newton-like model that underestimates the curvature ~4x:
    every accepted step is 1/2 of the model's and the iterates converge
    linearly (0.92 per iteration), as a DDP does in a rough tail."""

    def calc_diff(self, x, u):
        m = super().calc_diff(x, u)
        return QuadraticModel(m.F_x, m.F_u, m.l_x, m.l_u, 0.26 * m.l_xx,
                              0.26 * m.l_uu, m.l_ux)


def test_a_small_cost_change_stops_only_when_asked():
    """In a linear tail the cost changes by less than the threshold while
    the decrement is still above it: the cost-change rule says
    ``converged`` at a non-stationary point; without it (the finishing
    DDP's setting) the solve goes on to a stationary one."""
    results = {}
    for stop in (True, False):
        options = DDPOptions(max_iterations=200, tolerance=1e-3,
                             initial_regularization=1e-9,
                             stop_on_cost_change=stop)
        results[stop] = DDPSolver(_Flat(LQProblem()), options).solve(
            np.zeros((N, 2)))
    early, late = results[True], results[False]
    assert early.message == "cost change below tolerance"
    assert not early.stationary
    assert late.status == "converged" and late.stationary
    assert late.message == "expected reduction below tolerance"
    assert late.iterations > early.iterations
    assert late.cost < early.cost


@pytest.mark.parametrize("backoff", [0.1, 1.0])
def test_a_refused_early_polish_lowers_the_next_ones_factor(backoff,
                                                            monkeypatch):
    """After a refused early polish the next waits until the residuals
    are within ``early_polish_factor * early_polish_backoff`` of their
    tolerances, or ``early_polish_wait`` iterations (without the
    backoff, the second polish comes while they are farther)."""
    import inspect

    from drake_softcto.solvers import admm

    seen = []
    original = admm.ADMMSolver._polish

    def polish(self, aug, ddp, x, u, *args, **kwargs):
        run = inspect.signature(original).bind(
            self, aug, ddp, x, u, *args, **kwargs).arguments["run"]
        t = run.trace
        seen.append(max(t.primal_residual[-1] / t.primal_tolerance[-1],
                        t.dual_residual[-1] / t.dual_tolerance[-1]))
        if len(seen) == 1:  # the first one refused
            return admm._Polish(False, x, u, 0, "refused by the test")
        return original(self, aug, ddp, x, u, *args, **kwargs)

    monkeypatch.setattr(admm.ADMMSolver, "_polish", polish)
    problem = LQProblem(u_max=1.2)
    solver = ADMMSolver(problem, ADMMOptions(
        ddp_iterations=1, ddp_tolerance=1e-12, absolute_tolerance=1e-7,
        relative_tolerance=1e-7, rho=10.0, max_iterations=2000,
        early_polish_backoff=backoff))
    result = solver.solve(np.zeros((N, 2)))
    assert result.status == "converged"
    assert len(seen) >= 2 and seen[0] <= 1000.0
    if backoff < 1.0:
        assert max(seen[1:]) <= 100.0
    else:
        assert max(seen[1:]) > 100.0
