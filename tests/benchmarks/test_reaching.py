"""The compiled reaching problem against its Pinocchio twin."""

import numpy as np

from drake_softcto.benchmarks.reaching import (
    CompiledArmReachingProblem,
    PinocchioArmReachingProblem,
    ReachingTask,
)


def test_compiled_reaching_problem_equals_the_pinocchio_one():
    """Rollouts (with feedback), cost and local model to round-off."""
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
        a, b = ref.calc_diff(xf, uf), fast.calc_diff(xf, uf)
        for name in ("F_x", "F_u", "l_x", "l_u", "l_xx", "l_uu", "l_ux"):
            A, B = getattr(a, name), getattr(b, name)
            assert np.max(np.abs(A - B)) <= 1e-11 * (1 + np.max(np.abs(A)))
    finally:
        ref.close()
        fast.close()
