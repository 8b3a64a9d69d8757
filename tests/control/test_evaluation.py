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


def test_sweep_runs_the_same_cells_in_a_pool_as_here(tmp_path):
    """Two worlds of a 0.5 s line, here and in a pool of two spawned
    workers (each building its planner once): the plan-only modes give
    the same force to the last digit; the MPC, whose plans apply after
    their measured compute time, within a tolerance. The heat map and
    the table hold every cell."""
    from drake_softcto.control.evaluation import (
        mismatch_sweep,
        sweep_table,
    )
    from drake_softcto.planning import plan
    from drake_softcto.problem.config import load_config
    from drake_softcto.results import read_trajectory, write_plan
    from drake_softcto.visualization.figures import mpc_sweep_figure

    config = load_config(text="task: {path: line, duration: 0.5}\n")
    write_plan(plan(config), tmp_path)
    trajectory = read_trajectory(tmp_path)
    grid = dict(moduli=(0.7,), heights=(-0.001, 0.001))
    here = mismatch_sweep(config, trajectory, **grid)
    pool = mismatch_sweep(config, trajectory, workers=2, **grid)
    assert [(r["modulus_factor"], r["height_offset_mm"]) for r in pool] \
        == [(0.7, -1.0), (0.7, 1.0)]
    for a, b in zip(here, pool, strict=True):
        assert set(a["modes"]) == set(b["modes"]) == {
            "mpc", "open_loop", "position_only", "plan_gains"}
        for mode in ("open_loop", "position_only"):
            assert a["modes"][mode]["normal_force_rmse_N"] == \
                b["modes"][mode]["normal_force_rmse_N"]
        assert abs(a["modes"]["mpc"]["normal_force_rmse_N"]
                   - b["modes"]["mpc"]["normal_force_rmse_N"]) < 0.05
    table = sweep_table(pool, 5.0)
    assert len(table.strip().splitlines()) == 2 + 2
    assert "| 0.7 | -1 |" in table
    assert mpc_sweep_figure(pool, tmp_path / "s.png", 5.0).stat().st_size \
        > 5_000
