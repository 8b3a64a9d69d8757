"""Receding-horizon MPC: the planner on its own model and in the
station."""

import numpy as np
import pytest

from drake_softcto.control.evaluation import run_mpc, world_config
from drake_softcto.control.mpc import MpcController, RecedingHorizonPlanner
from drake_softcto.problem.config import load_config

LINE = ("task: {path: line, duration: 1.0}\n"
        "model: {kind: welded, derivatives: pinocchio}\n")


@pytest.fixture(scope="module")
def config():
    return load_config(text=LINE)


def test_planner_closes_the_loop_on_its_own_model(config):
    """Measurements taken from the planner's own model: the force stays
    on its reference and every update starts at the measurement."""
    planner = RecedingHorizonPlanner(config)
    x = planner.full.x0.copy()
    t = 0.0
    planner.plan_at(t, x[:7], x[7:14], x[14:], converge=True)
    for _ in range(10):
        plan = planner.plan_at(t, x[:7], x[7:14], x[14:])
        assert np.allclose(plan.model_x[0], x)
        assert plan.K.shape == (config.mpc.horizon, 7, 17)
        assert np.any(plan.K != 0.0)
        x = planner.window.dynamics.step(x, plan.model_u[0], 0)
        t += planner.dt
        assert abs(x[16] - config.task.desired_normal_force) < 0.05
    # The paper's layout, on demand: the same joints, the torques as
    # tau_u.
    assert plan.x.shape == (config.mpc.horizon + 1, 29)
    np.testing.assert_array_equal(plan.x[:, :14], plan.model_x[:, :14])
    np.testing.assert_array_equal(plan.u[:, 6:], plan.model_u)


def test_mpc_in_the_station_tracks_force_through_a_mismatch(config):
    world = world_config(config, "pad: {hydroelastic_modulus: 1.4e5, "
                                 "surface_height: 0.1015}\n")
    rollout, controller = run_mpc(config, world)
    m = rollout.during_plan()
    F = rollout.F_W[m, 2]
    assert np.sqrt(np.mean((F - 5.0) ** 2)) < 0.5
    record = controller.record
    assert len(record.times) > 0
    # Honest timing: each plan is applied after its compute time.
    for (apply_at, plan), s in zip(controller.plans[1:], record.times,
                                   strict=True):
        assert apply_at >= s + max(controller.period, plan.compute_s) - 1e-9
    assert record.overruns == sum(c > controller.period
                                  for c in record.compute_s)


def test_mpc_needs_the_welded_model():
    with pytest.raises(ValueError, match="model.kind: welded"):
        RecedingHorizonPlanner(load_config(
            text="task: {path: line}\nmodel: {kind: paper}\n"))
    config = load_config(text=LINE)
    assert isinstance(MpcController(RecedingHorizonPlanner(config), 0.5,
                                    1.0).first_plan.status, str)
