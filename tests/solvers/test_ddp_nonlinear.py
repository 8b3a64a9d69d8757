"""iLQR and full DDP on a nonlinear problem: a pendulum swing-up."""

import numpy as np

from drake_softcto.solvers.ddp import DDPOptions, DDPSolver, QuadraticModel

DT, N, G, DAMPING = 0.05, 60, 9.81, 0.1
GOAL = np.array([np.pi, 0.0])


class Pendulum:
    """Semi-implicit Euler pendulum; analytic Jacobians and Hessians."""

    nx, nu, horizon = 2, 1, N
    x0 = np.zeros(2)

    def step(self, x, u, i):
        w = x[1] + DT * (u[0] - G * np.sin(x[0]) - DAMPING * x[1])
        return np.array([x[0] + DT * w, w])

    def calc(self, x, u):
        e = x - GOAL
        return (0.005 * np.sum(u**2) + 0.05 * np.sum(e[:-1] ** 2)
                + 50.0 * np.sum(e[-1] ** 2))

    def calc_diff(self, x, u):
        c = -G * np.cos(x[:N, 0])
        F_x = np.zeros((N, 2, 2))
        F_x[:, 1, 0], F_x[:, 1, 1] = DT * c, 1.0 - DAMPING * DT
        F_x[:, 0, 0] = 1.0 + DT * F_x[:, 1, 0]
        F_x[:, 0, 1] = DT * F_x[:, 1, 1]
        F_u = np.zeros((N, 2, 1))
        F_u[:, :, 0] = [DT * DT, DT]
        l_x = 0.1 * (x - GOAL)
        l_x[-1] = 100.0 * (x[-1] - GOAL)
        l_xx = np.repeat(0.1 * np.eye(2)[None], N + 1, axis=0)
        l_xx[-1] = 100.0 * np.eye(2)
        return QuadraticModel(F_x, F_u, l_x, 0.01 * u,
                              l_xx, np.full((N, 1, 1), 0.01),
                              np.zeros((N, 1, 2)))

    def dynamics_hessians(self, x, u):
        F_xx = np.zeros((N, 2, 2, 2))
        F_xx[:, 1, 0, 0] = DT * G * np.sin(x[:N, 0])
        F_xx[:, 0, 0, 0] = DT * F_xx[:, 1, 0, 0]
        return F_xx, np.zeros((N, 2, 1, 2)), np.zeros((N, 2, 1, 1))


def test_hessians_of_the_test_problem_are_right():
    p, rng = Pendulum(), np.random.default_rng(0)
    x, u = rng.normal(size=(N + 1, 2)), rng.normal(size=(N, 1))
    F_xx = p.dynamics_hessians(x, u)[0]
    h = 1e-4
    for i in (0, 17):
        for j in range(2):
            e = np.eye(2)[j] * h
            fd = (p.calc_diff(x + e, u).F_x[i]
                  - p.calc_diff(x - e, u).F_x[i]) / (2 * h)
            np.testing.assert_allclose(F_xx[i][:, :, j], fd, atol=1e-7)


def test_full_ddp_reaches_the_ilqr_optimum_in_fewer_iterations():
    results = {}
    for second_order in (False, True):
        options = DDPOptions(max_iterations=200, tolerance=1e-10,
                             second_order=second_order)
        results[second_order] = DDPSolver(Pendulum(), options).solve(
            np.zeros((N, 1)))
    ilqr, ddp = results[False], results[True]
    assert ilqr.status == ddp.status == "converged"
    assert abs(ilqr.cost - ddp.cost) < 1e-7 * ilqr.cost
    assert abs(ddp.x_trj[-1, 0] - np.pi) < 0.01  # it swung up
    # Mayne's second-order terms: fewer iterations near the optimum.
    assert ddp.iterations < ilqr.iterations
    np.testing.assert_allclose(ddp.u_trj, ilqr.u_trj, atol=1e-3)


class _Parabola:
    """One step ``x1 = u`` with cost ``1 - u + c u^2``: along ``k = 1``
    (``dV1 = -1``, ``dV2 = 1/2``) Armijo accepts steps below ~``1/c``."""

    nx, nu, horizon = 1, 1, 1
    x0 = np.zeros(1)

    def __init__(self, c: float):
        self.c = c

    def step(self, x, u, i):
        return x + u

    def calc(self, x, u):
        return 1.0 - u[0, 0] + self.c * u[0, 0] ** 2


def _search(c: float, step_growth: float, previous: float,
            expand_steps: bool = True):
    solver = DDPSolver(_Parabola(c), DDPOptions(
        step_growth=step_growth, expand_steps=expand_steps))
    solver.next_step = min(1.0, step_growth * previous)
    count = [0]
    rollout = solver.rollout

    def counted(*args, **kwargs):
        count[0] += 1
        return rollout(*args, **kwargs)

    solver.rollout = counted
    x, u = np.zeros((2, 1)), np.zeros((1, 1))
    k, K = np.ones((1, 1)), np.zeros((1, 1, 1))
    best = solver._line_search(x, u, k, K, 1.0, -1.0, 0.5)
    return (None if best is None else best[2]), count[0], solver.next_step


def test_line_search_from_the_last_step_takes_the_plain_searchs_step():
    """``step_growth``: the step of the plain backtracking search (the
    largest accepted power of 1/2) from any previous step, with fewer
    rollouts when the previous step is the answer."""
    for c, answer in ((0.3, 1.0), (1.5, 0.5), (3.5, 0.25), (20.0, 1 / 32),
                      (300.0, 1 / 512)):
        plain, plain_rollouts, _ = _search(c, 0.0, 1.0)
        assert plain == answer
        for previous in (1.0, 0.5, 1 / 8, 1 / 64, 1 / 256):
            alpha, _, _ = _search(c, 2.0, previous)
            assert alpha == answer, (c, previous)
        alpha, rollouts, _ = _search(c, 2.0, answer)
        assert alpha == answer
        assert rollouts <= 2 < plain_rollouts or answer >= 0.5


def test_line_search_without_expansion_is_a_trust_region_on_the_step():
    """``expand_steps = False``: the first accepted trial is taken (one
    rollout when the first trial is accepted, the next search then from
    twice it), and after refusals the next search starts from the
    accepted step itself."""
    # Accepted below ~1/c: from 1/8, c = 3.5 accepts 1/8 at once.
    alpha, rollouts, next_step = _search(3.5, 2.0, 1 / 16, False)
    assert (alpha, rollouts, next_step) == (1 / 8, 1, 1 / 4)
    # From 1: 1 and 1/2 refused, 1/4 accepted, the next from 1/4.
    alpha, rollouts, next_step = _search(3.5, 2.0, 1.0, False)
    assert (alpha, rollouts, next_step) == (1 / 4, 3, 1 / 4)
    # The expanding search from 1/8 doubles to the plain search's 1/4.
    alpha, rollouts, next_step = _search(3.5, 2.0, 1 / 16)
    assert (alpha, rollouts, next_step) == (1 / 4, 3, 1 / 2)


class _BoundedSwing(Pendulum):
    """The pendulum whose trials may not raise the largest speed by more
    than 0.5 rad/s over the iterate they start from (the domain test
    ``admissible``); it records every verdict."""

    def __init__(self):
        self.verdicts = []

    def admissible(self, x_bar, x):
        ok = bool(np.max(np.abs(x[:, 1]))
                  <= np.max(np.abs(x_bar[:, 1])) + 0.5)
        self.verdicts.append((ok, np.max(np.abs(x[:, 1]))))
        return ok


def test_line_search_backtracks_from_trials_outside_the_domain():
    """Refused trials are backtracked like failed ones: the swing-up
    still converges, through iterates that each passed the test."""
    p = _BoundedSwing()
    free = DDPSolver(Pendulum()).solve(np.zeros((N, 1)))
    result = DDPSolver(p).solve(np.zeros((N, 1)))
    assert result.status == "converged"
    assert any(not ok for ok, _ in p.verdicts)  # the test was exercised
    accepted = [v for ok, v in p.verdicts if ok]
    assert max(accepted) <= np.max(np.abs(result.x_trj[:, 1])) + 0.5
    assert result.iterations > free.iterations
    np.testing.assert_allclose(result.cost, free.cost, rtol=1e-3)
