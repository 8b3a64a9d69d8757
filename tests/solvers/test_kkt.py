"""The KKT judge on problems with known answers, and the false positives
it exists to refuse (a decrement shrunk by regularization, a multiplier
on an inactive bound, an infeasible iterate)."""

import numpy as np
import pytest

from drake_softcto.solvers.admm import ADMMOptions, ADMMSolver
from drake_softcto.solvers.ddp import DDPOptions, DDPSolver, QuadraticModel
from drake_softcto.solvers.kkt import KKTTolerances, kkt_report
from tests.solvers.test_lq import (
    A,
    B,
    LQProblem,
    N,
    _DDPView,
    _program_solution,
)

U_MAX = 1.2


class TranscribedLQ(LQProblem):
    """The LQ problem with the transcription protocol the judge reads:
    ``|u| <= u_max`` as input boxes, ``x1 >= x1_min`` as a state box, no
    path rows. ``flip`` negates the gradient of ``calc_diff`` (a
    descent direction that does not descend)."""

    def __init__(self, u_max=U_MAX, x1_min=None, flip=False):
        super().__init__(u_max=u_max, x1_min=x1_min)
        self.flip = flip

    def calc_diff(self, x, u):
        model, c, c_x = super().calc_diff(x, u)
        if self.flip:
            model = QuadraticModel(model.F_x, model.F_u, -model.l_x,
                                   -model.l_u, model.l_xx, model.l_uu,
                                   model.l_ux)
        return model, c, c_x

    def variable_bounds(self):
        x_lower = np.full((N + 1, 3), -np.inf)
        x_upper = np.full((N + 1, 3), np.inf)
        if self.x1_min is not None:
            x_lower[:, 1] = self.x1_min
        x_lower[0] = x_upper[0] = self.x0
        limit = np.full((N, 2), np.inf if self.u_max is None
                        else self.u_max)
        return x_lower, x_upper, -limit, limit

    def path_constraint_bounds(self):
        return np.zeros(0), np.zeros(0)

    def evaluate_block(self, x, u, first_knot):
        n = u.shape[0]
        return {"x_next": x[:-1] @ A.T + u @ B.T, "g": np.zeros((n, 0)),
                "g_x": np.zeros((n, 0, 3))}


def _rollout(u):
    x = [LQProblem.x0]
    for u_k in u:
        x.append(A @ x[-1] + B @ u_k)
    return np.array(x)


@pytest.fixture(scope="module")
def optimum():
    """The box-constrained optimum (OSQP, polished), with both bounds
    binding."""
    x, u = _program_solution(U_MAX, -0.35)
    assert np.max(np.abs(u)) > U_MAX - 1e-9
    assert np.min(x[1:, 1]) < -0.35 + 1e-9
    return _rollout(u), u


def test_the_optimum_passes_and_a_perturbed_one_does_not(optimum):
    x, u = optimum
    report = kkt_report(TranscribedLQ(x1_min=-0.35), x, u)
    assert report.passed, report.failures()
    assert report.active_rows > 0  # the multipliers had to be found
    assert report.stationarity < 1e-9
    # Nudged inputs (feasible): no multipliers make it stationary.
    u2 = np.clip(u + 1e-2 * np.sin(np.arange(N))[:, None], -U_MAX, U_MAX)
    nudged = kkt_report(TranscribedLQ(x1_min=-0.35), _rollout(u2), u2)
    assert not nudged.passed
    assert nudged.stationarity > 1e-6


def test_a_multiplier_on_an_inactive_bound_fails_complementarity(optimum):
    """The optimum against bounds moved 5e-4 away from it (beyond the
    1e-4 feasibility tolerance): the rows are within the active margin but
    not at their bounds, so the multipliers that make it stationary
    multiply a slack."""
    x, u = optimum
    loose = TranscribedLQ(u_max=U_MAX + 5e-4, x1_min=-0.35 - 5e-4)
    report = kkt_report(loose, x, u)
    assert report.feasibility < 1e-12
    assert report.complementarity > report.tolerances.complementarity
    assert not report.passed


def test_an_infeasible_iterate_fails_feasibility(optimum):
    x, u = optimum
    tight = TranscribedLQ(u_max=U_MAX - 1e-3, x1_min=-0.35)
    report = kkt_report(tight, x, u)
    assert report.feasibility == pytest.approx(1e-3, rel=1e-6)
    assert not report.passed
    assert "input" in report.where["feasibility"]


def test_sign_flipped_gradient_never_converges():
    """The third round's false positive: every line search fails, mu grows
    tenfold each time, and a decrement taken at that mu shrinks like
    1/mu until it 'converged' at mu = 1e8 with cost 3 where the optimum
    is ~0. Measured at the least regularization, it does not."""
    flipped = TranscribedLQ(u_max=None, flip=True)
    solver = DDPSolver(_DDPFlipped(flipped), DDPOptions(max_iterations=40))
    u0 = np.full((N, 2), 0.3)
    result = solver.solve(u0)
    assert result.status != "converged"
    assert not result.stationary
    assert result.regularization > 1e6  # the searches were all refused
    report = kkt_report(flipped, result.x_trj, result.u_trj)
    assert not report.passed and report.stationarity > 1e-3
    admm = ADMMSolver(flipped, ADMMOptions(max_iterations=20)).solve(u0)
    assert admm.status != "converged"
    assert admm.kkt is not None and not admm.kkt.passed


def test_admm_converged_passes_the_judge():
    problem = TranscribedLQ(x1_min=-0.35)
    result = ADMMSolver(problem, ADMMOptions(
        max_iterations=400, kkt=KKTTolerances())).solve(np.zeros((N, 2)))
    assert result.status == "converged", result.message
    assert result.kkt.passed
    assert kkt_report(problem, result.x_trj, result.u_trj).passed


class _DDPFlipped(_DDPView):
    def calc_diff(self, x, u):
        return self.p.calc_diff(x, u)[0]


class _FlatTranscribed(TranscribedLQ):
    """No bounds, and a model that underestimates the curvature ~4x (a
    linear tail, as the welded circle's finishing DDP had)."""

    def __init__(self):
        super().__init__(u_max=None)

    def calc_diff(self, x, u):
        m, c, c_x = super().calc_diff(x, u)
        return QuadraticModel(m.F_x, m.F_u, m.l_x, m.l_u, 0.26 * m.l_xx,
                              0.26 * m.l_uu, m.l_ux), c, c_x


def test_a_finishing_ddp_stops_at_the_judges_own_test(monkeypatch):
    """Nothing active: the finishing DDP runs with half the judge's
    stationarity tolerance, no cost-change stop and the polish's
    acceptance; the ADMM's DDP blocks keep their settings; the result
    passes the judge."""
    runs = []
    original = DDPSolver.solve

    def recording(self, *args, **kwargs):
        o = self.options
        settings = (o.max_iterations, o.tolerance, o.absolute_tolerance,
                    o.stop_on_cost_change, o.armijo)
        result = original(self, *args, **kwargs)
        runs.append((settings, result))
        return result

    monkeypatch.setattr(DDPSolver, "solve", recording)
    tolerances = KKTTolerances()
    options = ADMMOptions(max_iterations=200, kkt=tolerances)
    problem = _FlatTranscribed()
    result = ADMMSolver(problem, options).solve(np.zeros((N, 2)))
    assert result.status == "converged", result.message
    assert result.stopping_rule == "kkt+polish"
    half = 0.5 * tolerances.stationarity
    finishing = [(s, r) for s, r in runs if s[0] == options.
                 finishing_iterations]
    assert finishing
    for settings, _ in finishing:
        assert settings[1:] == (half, half, False, options.polish_armijo)
    run = finishing[-1][1]
    assert run.expected_reduction <= half * (abs(run.cost) + 1.0)
    blocks = [s for s, _ in runs if s[0] == options.ddp_iterations]
    assert blocks and all(s[1:] == (options.ddp_tolerance, 1e-12, True,
                                    1e-4) for s in blocks)
    assert kkt_report(problem, result.x_trj, result.u_trj,
                      tolerances).passed
