"""The validation station: controller law, force sensor, closed loop."""

import numpy as np
import pytest
from pydrake.math import RollPitchYaw
from pydrake.multibody.tree import JacobianWrtVariable

from drake_softcto.problem.config import ControllerConfig, load_config
from drake_softcto.robot.kinematics import solve_tip_ik
from drake_softcto.robot.models import make_arm_plant
from drake_softcto.simulation.execute import ExecutedRollout, execute
from drake_softcto.simulation.station import (
    GRAVITY,
    CartesianWrenchController,
    DesiredTrajectory,
)
from drake_softcto.simulation.validation import rollout_metrics

CONFIG = load_config()


def _hold(p_WE, force_z, duration=0.6, mass=CONFIG.tool.mass):
    """Hold the tip at p_WE pushing with ``force_z`` (fed forward)."""
    robot = make_arm_plant()
    q = solve_tip_ik(robot, p_WE)
    times = np.array([0.0, duration])
    W = np.zeros((1, 6))
    W[0, 3:] = np.array([0.0, 0.0, -force_z]) - mass * GRAVITY
    return DesiredTrajectory(times, np.tile(p_WE, (2, 1)), np.zeros((2, 3)),
                             np.zeros((2, 3)), np.zeros((2, 3)),
                             np.tile(q, (2, 1)), W)


def test_control_law_terms_are_the_documented_ones():
    tool = make_arm_plant().tool
    gains = ControllerConfig(translational_stiffness=800.0)
    controller = CartesianWrenchController(tool, gains)
    robot = make_arm_plant(tool)
    p = np.array([0.55, 0.02, 0.1])
    q = solve_tip_ik(robot, p)
    context = robot.plant.CreateDefaultContext()
    robot.plant.SetPositions(context, q)
    world = robot.plant.world_frame()
    J_T = robot.plant.CalcJacobianSpatialVelocity(
        context, JacobianWrtVariable.kV, robot.tool_frame, np.zeros(3),
        world, world)
    J_E = robot.plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kV, robot.tip_frame, np.zeros(3),
        world, world)
    # The target is the pose itself (IK is exact only to its tolerance).
    p_E = robot.tip_frame.CalcPoseInWorld(context).translation()
    rpy = RollPitchYaw(robot.tool_frame.CalcPoseInWorld(context)
                       .rotation()).vector()
    target = np.concatenate([p_E, rpy, np.zeros(6)])
    W = np.array([0.1, -0.2, 0.05, 1.0, -2.0, 3.0])
    zero = np.zeros(7)
    base = controller.torques(q, zero, target, q, np.zeros(6), zero)
    gravity = -robot.plant.CalcGravityGeneralizedForces(context)
    np.testing.assert_allclose(base, gravity, atol=1e-6)
    with_W = controller.torques(q, zero, target, q, W, zero)
    np.testing.assert_allclose(with_W - base, J_T.T @ W, atol=1e-9)
    offset = np.array([0.002, -0.001, 0.0005])
    shifted = target.copy()
    shifted[:3] += offset
    moved = controller.torques(q, zero, shifted, q, np.zeros(6), zero)
    # Restoring: the feedback force points from the tip to the target.
    np.testing.assert_allclose(moved - base, J_E.T @ (800.0 * offset),
                               atol=1e-9)


def test_wrench_feedforward_presses_with_the_commanded_force():
    """A static press: at a low stiffness the feedforward sets the force."""
    config = load_config(text="controller: {translational_stiffness: 50}")
    p = np.array([0.55, 0.0, 0.1 - 0.003])
    r = execute(config, _hold(p, 4.0, duration=1.0), "position_wrench",
                settle_time=0.0)
    late = r.times > 0.7
    assert np.all(r.F_W[r.times > 0.2, 2] > 0.0)
    F_z = r.F_W[late, 2].mean()
    # The residual spring term K (z - z_d) is at most 50 N/m * 1 mm.
    assert abs(F_z - 4.0) < 0.06, F_z
    assert np.abs(r.F_W[late, :2]).max() < 0.05
    # The sensor's centroid is under the tip.
    assert np.linalg.norm(r.p_WC[late][-1, :2] - p[:2]) < 2e-3


def test_position_only_compensates_the_tool_weight_out_of_contact():
    p = np.array([0.55, 0.0, 0.13])  # 3 cm above the pad
    r = execute(CONFIG, _hold(p, 0.0), "position_only", settle_time=0.0)
    assert np.all(r.F_W == 0.0)
    assert np.linalg.norm(r.p_WE[-1] - p) < 2e-4


def test_metrics_split_the_prediction_error_into_components():
    t = np.linspace(0.0, 1.0, 101)
    knots = np.linspace(0.0, 1.0, 11)
    states = np.zeros((11, 29))
    states[:, 20] = 0.05  # tip moving along +x
    states[:, 26:29] = [-2.0, 0.0, 5.0]
    trajectory = {"times": knots, "states": states,
                  "reference_force": np.tile([0.0, 0.0, 5.0], (11, 1)),
                  "reference_tip_position": np.column_stack([
                      0.5 + 0.05 * knots, np.zeros(11), np.zeros(11)])}
    F = np.tile([-2.0 + 0.2, 0.1, 5.0 - 0.3], (101, 1))
    p = np.column_stack([0.5 + 0.05 * t, np.full(101, 0.001),
                         np.zeros(101)])
    rollout = ExecutedRollout("position_wrench", t, np.zeros((101, 7)),
                              np.zeros((101, 7)), p, F, p,
                              np.zeros((101, 7)), 0.0, 1000.0)
    m = rollout_metrics(rollout, trajectory)
    e = m["prediction_rmse_N"]
    assert e["normal"] == pytest.approx(0.3)
    assert e["tangential"] == pytest.approx(0.2)
    assert e["lateral"] == pytest.approx(0.1)
    assert m["normal_force_rmse_N"] == pytest.approx(0.3)
    assert m["path_rmse_m"] == pytest.approx(0.001)


def test_default_station_rests_above_the_pad():
    from pydrake.systems.analysis import Simulator

    from drake_softcto.simulation.station import make_station

    station = make_station(CONFIG)
    context = station.diagram.CreateDefaultContext()
    plant_context = station.plant.GetMyMutableContextFromRoot(context)
    station.plant.SetPositions(plant_context, station.robot.iiwa,
                               station.desired.q[0])
    simulator = Simulator(station.diagram, context)
    simulator.AdvanceTo(0.3)
    force = station.force_log.FindLog(context).data()
    assert force.shape[0] == 6 and np.all(force == 0.0)
    assert {"estimated_state", "desired_tool", "desired_joints",
            "feedforward_wrench", "desired_accelerations"} == {
        station.controller.get_input_port(i).get_name()
        for i in range(station.controller.num_input_ports())}
