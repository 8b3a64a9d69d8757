"""The compiled reaching problem against its Pinocchio twin."""

import numpy as np

from drake_softcto.benchmarks.reaching import (
    CompiledArmReachingProblem,
    PinocchioArmReachingProblem,
    ReachingTask,
)


def test_compiled_reaching_problem_equals_the_pinocchio_one():
    """Rollouts (with feedback), cost and local model to round-off, the
    model both of the last forward pass's trajectory and of another."""
    task = ReachingTask()
    ref = PinocchioArmReachingProblem(task, 8)
    fast = CompiledArmReachingProblem(task, 8)
    try:
        x, u = ref.initial_guess()
        rng = np.random.default_rng(0)
        u = u + rng.normal(0.0, 1.0, u.shape)
        K = rng.normal(0.0, 0.1, (8, 7, 14))
        x_bar = x + rng.normal(0.0, 1e-3, x.shape)
        xf, uf = fast.rollout_closed_loop(ref.x0, u, x_bar, K)
        xr = np.empty_like(xf)
        xr[0] = ref.x0
        for i in range(8):
            ui = u[i] + K[i] @ (xr[i] - x_bar[i])
            assert np.allclose(uf[i], ui, atol=1e-12)
            xr[i + 1] = ref.step(xr[i], ui, i)
        assert np.max(np.abs(xf - xr)) < 1e-12
        assert abs(fast.calc(xf, uf) - ref.calc(xf, uf)) < 1e-14
        # The rolled-out trajectory (RNEA's derivatives at the pass's
        # accelerations) and another one (ABA's derivatives).
        assert fast._rolled is not None
        x_other = xf + rng.normal(0.0, 1e-2, xf.shape)
        for xs, us in ((xf, uf), (x_other, uf)):
            a, b = ref.calc_diff(xs, us), fast.calc_diff(xs, us)
            for name in ("F_x", "F_u", "l_x", "l_u", "l_xx", "l_uu",
                         "l_ux"):
                A, B = getattr(a, name), getattr(b, name)
                assert np.max(np.abs(A - B)) <= 1e-11 * (
                    1 + np.max(np.abs(A))), name
    finally:
        ref.close()
        fast.close()


def test_crocoddyl_iterations_count_its_linearizations():
    """``solve_crocoddyl``'s count (``solver.iter`` is a 0-based index)
    equals the iterations its callback sees, and both solvers reach the
    same optimum on the reaching problem."""
    import pytest

    crocoddyl = pytest.importorskip("crocoddyl")
    from drake_softcto.benchmarks import reaching

    task = ReachingTask(joint_damping=False)
    problem = reaching.ArmReachingProblem(task, 20, workers=1)
    seen = []

    class Count(crocoddyl.CallbackAbstract):
        def __init__(self):
            crocoddyl.CallbackAbstract.__init__(self)

        def __call__(self, solver):
            seen.append(solver.iter)

    original = crocoddyl.SolverFDDP

    class Counted(original):
        def __init__(self, *args):
            original.__init__(self, *args)
            self.setCallbacks([Count()])

    crocoddyl.SolverFDDP = Counted
    try:
        croc = reaching.solve_crocoddyl(problem)
    finally:
        crocoddyl.SolverFDDP = original
    fast = CompiledArmReachingProblem(task, 20)
    try:
        ours = reaching.solve_ours(fast, **reaching.CROCODDYL_SETTINGS)
    finally:
        fast.close()
        problem.close()
    assert croc["converged"]
    assert croc["iterations"] == len(seen) >= 2
    # Within the threshold both stop at (a decrement of 1e-9).
    assert abs(ours["cost"] - croc["cost"]) <= 1e-9
