"""Closed-loop metrics of softcto mpc on synthetic rollouts."""

import numpy as np

from drake_softcto.control.evaluation import (
    closed_loop_violation,
    controller_sets,
    feasible_force_rmse,
)
from drake_softcto.problem.config import load_config
from drake_softcto.simulation.execute import ExecutedRollout

CAPPED = ("task: {path: line, duration: 1.0, force_profile: sine, "
          "force_amplitude: 1.0, max_normal_force: 5.5}\n")


def _rollout(F_z, q=None):
    m = F_z.size
    times = np.linspace(-0.1, 1.0, m)
    F = np.zeros((m, 3))
    F[:, 2] = F_z
    q = np.zeros((m, 7)) if q is None else q
    return ExecutedRollout("mpc", times, q, np.zeros((m, 7)),
                           np.zeros((m, 3)), F, np.zeros((m, 3)),
                           np.zeros((m, 7)), 0.0, 1000.0)


def test_feasible_rmse_is_against_the_capped_profile():
    """A closed loop that follows the capped profile exactly has zero
    feasible RMSE and the cap's excess as its uncapped RMSE; one that
    follows the uncapped profile the reverse, and it violates the cap
    by the profile's excess, which the violation reports."""
    config = load_config(text=CAPPED)
    knots = np.linspace(0.0, 1.0, 51)
    F_d = 5.0 + np.sin(2 * np.pi * knots)
    trajectory = {"times": knots,
                  "reference_force": np.column_stack(
                      [np.zeros(51), np.zeros(51), F_d])}
    t = np.linspace(-0.1, 1.0, 400)
    profile = np.interp(t, knots, F_d)
    capped = _rollout(np.minimum(profile, 5.5))
    uncapped = _rollout(profile)
    assert feasible_force_rmse(capped, trajectory, config) < 1e-12
    assert feasible_force_rmse(uncapped, trajectory, config) > 0.1
    sets = controller_sets(config, None)
    v = closed_loop_violation(uncapped, sets)
    assert abs(v["max_normal_force"] - (profile[t >= 0].max() - 5.5)) < 1e-9
    assert closed_loop_violation(capped, sets)["max_normal_force"] < 1e-12
    assert v["joint_positions"] == 0.0


def test_joint_limit_violation_in_radians():
    config = load_config(text=CAPPED)
    sets = controller_sets(config, None)
    q = np.zeros((10, 7))
    q[5, 1] = sets.q_upper[1] + 0.01
    v = closed_loop_violation(_rollout(np.full(10, 5.0), q), sets)
    assert abs(v["joint_positions"] - 0.01) < 1e-12
