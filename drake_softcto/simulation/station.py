"""The validation station: a Drake soft-contact simulation of the setup.

Ground truth that none of the planner's models wrote: the iiwa14 from
Drake's model library with the spherical tool welded at its flange and a
soft pad in front of it, in a discrete ``MultibodyPlant`` (1 kHz, Drake's
default SAP solver) with **compliant hydroelastic** contact between the
rigid-hydroelastic sphere and the compliant pad.

Pad values (``pad.*`` in the config), chosen to resemble EcoFlex 00-30
under a 40 mm sphere at a few newtons:

* ``hydroelastic_modulus`` 2e5 Pa. Drake's pressure field in a compliant
  box grows linearly from the surface to the box's medial axis (half the
  thickness, 30 mm), so a sphere of radius R at depth d feels about
  F = (E_h / h) pi R d^2 / 2. At 5 N that is d = 3.4 mm, against
  3.2 mm for Hertz with E = 80 kPa, nu = 0.49 (the planner's default):
  the two models agree in magnitude, not in law (d^2 vs d^1.5); the
  identification issue measures the difference.
* ``hunt_crossley_dissipation`` 5 s/m: EcoFlex is lightly damped
  (restitution well below 1 at mm/s speeds, d * v small).
* ``friction_coefficient`` 0.45, the paper's identified mu (0.4512).
  Drake's Coulomb friction is regularized but has no viscous term.

The force sensor (the paper's ATI Mini45) is :class:`ContactForceSensor`:
the force of the pad on the tool summed over the plant's contact results
(hydroelastic surfaces and point pairs alike), and the contact centroid.

The controller is :class:`CartesianWrenchController` (KUKA FRI
Cartesian wrench mode, paper Sec. IV-D), fed by trajectory sources: the
planned tool pose and velocity (first-order hold between knots), the
planned joint positions (null-space posture) and the feedforward wrench
``W_u`` (zero-order hold, as in the discretization).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import (
    Diagram,
    DiagramBuilder,
    LeafSystem,
)
from pydrake.systems.primitives import (
    LogVectorOutput,
    TrajectorySource,
    VectorLogSink,
)
from pydrake.trajectories import PiecewisePolynomial

from drake_softcto.problem import config as cfg
from drake_softcto.robot.kinematics import solve_tip_ik
from drake_softcto.robot.models import (
    RobotModel,
    add_arm_with_tool,
    make_arm_plant,
)

GRAVITY = np.array([0.0, 0.0, -9.81])
MODES = ("position_wrench", "position_only")


@dataclass
class DesiredTrajectory:
    """What the controller tracks, at knot times ``times`` (N+1).

    ``p_WE`` tip positions, ``rpy`` tool orientations (RollPitchYaw of
    R_WT), ``v_WE``/``rpy_dot`` their rates (each ``(N+1, 3)``), ``q``
    joint positions for the null-space posture ``(N+1, 7)``, and
    ``W_u`` the feedforward wrench per interval ``(N, 6)``; optional
    ``v`` joint rates ``(N+1, 7)`` for the arm's inertia feedforward
    (joint accelerations are their differences, held per interval).
    """

    times: np.ndarray
    p_WE: np.ndarray
    rpy: np.ndarray
    v_WE: np.ndarray
    rpy_dot: np.ndarray
    q: np.ndarray
    W_u: np.ndarray
    v: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.times)
        if n < 2 or np.any(np.diff(self.times) <= 0.0):
            raise ValueError("desired trajectory times must be increasing "
                             f"with at least 2 knots (got {n})")
        for name, cols in (("p_WE", 3), ("rpy", 3), ("v_WE", 3),
                           ("rpy_dot", 3), ("q", 7)):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (n, cols) or not np.all(np.isfinite(a)):
                raise ValueError(f"desired trajectory {name} must be a "
                                 f"finite ({n}, {cols}) array (got "
                                 f"{a.shape})")
        if self.v is None:
            self.v = np.zeros((n, 7))
        v = np.asarray(self.v, dtype=float)
        if v.shape != (n, 7) or not np.all(np.isfinite(v)):
            raise ValueError(f"desired trajectory v must be a finite "
                             f"({n}, 7) array (got {v.shape})")
        W = np.asarray(self.W_u, dtype=float)
        if W.shape != (n - 1, 6) or not np.all(np.isfinite(W)):
            raise ValueError(f"desired trajectory W_u must be a finite "
                             f"({n - 1}, 6) array (got {W.shape})")

    def shifted(self, settle_time: float) -> DesiredTrajectory:
        """Hold the first knot for ``settle_time`` before the plan starts
        (the planned start is preloaded; the station starts at rest)."""
        if settle_time <= 0.0:
            return self
        zero = np.zeros((1, 3))
        return DesiredTrajectory(
            np.concatenate([[0.0], self.times + settle_time]),
            np.vstack([self.p_WE[:1], self.p_WE]),
            np.vstack([self.rpy[:1], self.rpy]),
            np.vstack([zero, self.v_WE]),
            np.vstack([zero, self.rpy_dot]),
            np.vstack([self.q[:1], self.q]),
            np.vstack([self.W_u[:1], self.W_u]),
            np.vstack([np.zeros((1, 7)), self.v]))

    def joint_accelerations(self) -> np.ndarray:
        """``(N, 7)`` per-interval joint accelerations of ``v``."""
        return np.diff(self.v, axis=0) / np.diff(self.times)[:, None]


class CartesianWrenchController(LeafSystem):
    """KUKA FRI Cartesian wrench mode with impedance feedback (Sec. IV-D).

    Joint torques, from the arm-only model (the robot's own controller
    knows the arm and its load data, not the tool's contact)::

        W_bar = W_u - [K_r log(R_WT R_WTd^T) + D_r (w - w_d);
                       K_t (p_E - p_Ed) + D_t (v_E - v_Ed)]
        tau   = g_arm(q) + [M(q) a_d + C(q, qdot) qdot + b qdot]
                + J_T^T W_u + J_E^T f_fb + J_w^T m_fb
                + (I - J_T^T J_T^+T) (K_n (q_d - q) - D_n qdot)

    The feedback force acts at the tip E, the moment and ``W_u`` at the
    tool base T (the wrench of the flange on the tool, in world, as the
    plan defines it). The paper writes ``W_u + K (x_c - x_d)``: with
    positive K that pushes away from the target, so the sign here is the
    stable one. The bracket is the arm's own dynamics along the planned
    joint accelerations ``a_d`` (``controller.inertia_feedforward``, on by
    default in both modes): the iiwa14's reflected rotor inertia puts tens
    of kilograms behind the tool, and a 1000 N/m spring alone would lag
    the plan by centimetres; the feedforward is motion, not force, so the
    modes still differ by the planned force alone. The null-space term
    stops the 7-DOF arm drifting in
    self-motion. ``g_arm`` is the arm's own gravity: the tool's weight is
    in the plan's ``W_u`` ("position_wrench"); without the feedforward
    ("position_only") the controller compensates the tool's weight as a
    load model, as a KUKA does, so that the modes differ by the planned
    force alone.

    Input ports: ``estimated_state`` (plant state, 14), ``desired_tool``
    ``[p_E, rpy, v_E, rpy_dot]`` (12), ``desired_joints`` (7),
    ``feedforward_wrench`` (6), ``desired_accelerations`` (7). Output:
    ``joint_torques`` (7).
    """

    def __init__(self, tool_parameters, gains: cfg.ControllerConfig,
                 feedforward: bool = True):
        super().__init__()
        cfg.check_controller(gains)
        self.gains = gains
        self.feedforward = bool(feedforward)
        self.inertia_feedforward = bool(gains.inertia_feedforward)
        self._arm: RobotModel = make_arm_plant(tool_parameters)
        self._arm_context = self._arm.plant.CreateDefaultContext()
        self._p_TC = np.asarray(tool_parameters.p_TC, dtype=float)
        self._load = tool_parameters.mass * GRAVITY
        self._state = self.DeclareVectorInputPort("estimated_state", 14)
        self._tool = self.DeclareVectorInputPort("desired_tool", 12)
        self._joints = self.DeclareVectorInputPort("desired_joints", 7)
        self._wrench = self.DeclareVectorInputPort("feedforward_wrench", 6)
        self._accel = self.DeclareVectorInputPort("desired_accelerations", 7)
        plant = self._arm.plant
        joints = [plant.get_joint(i)
                  for i in plant.GetJointIndices(self._arm.iiwa)]
        self._damping = np.array([j.default_damping() for j in joints
                                  if j.num_velocities() == 1])
        self.DeclareVectorOutputPort("joint_torques", 7, self._calc_torques)

    def torques(self, q: np.ndarray, v: np.ndarray, desired_tool: np.ndarray,
                q_d: np.ndarray, W_u: np.ndarray,
                a_d: np.ndarray | None = None) -> np.ndarray:
        """The control law for given signals (also used by tests)."""
        arm, g = self._arm, self.gains
        plant, context = arm.plant, self._arm_context
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        world = plant.world_frame()
        X_WT = arm.tool_frame.CalcPoseInWorld(context)
        J_T = plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kV, arm.tool_frame, np.zeros(3),
            world, world)
        J_E = plant.CalcJacobianTranslationalVelocity(
            context, JacobianWrtVariable.kV, arm.tip_frame, np.zeros(3),
            world, world)
        p_E = arm.tip_frame.CalcPoseInWorld(context).translation()
        v_E, w = J_E @ v, J_T[:3] @ v
        p_d, rpy_d = desired_tool[0:3], desired_tool[3:6]
        v_d, rpy_dot_d = desired_tool[6:9], desired_tool[9:12]
        rpy = RollPitchYaw(rpy_d)
        R_d = RotationMatrix(rpy)
        w_d = rpy.CalcAngularVelocityInParentFromRpyDt(rpy_dot_d)
        R_err = X_WT.rotation().multiply(R_d.inverse())
        aa = R_err.ToAngleAxis()
        theta = aa.angle()
        rot_err = aa.axis() * theta if abs(theta) > 1e-12 else np.zeros(3)
        f_fb = (-g.translational_stiffness * (p_E - p_d)
                - g.translational_damping * (v_E - v_d))
        m_fb = (-g.rotational_stiffness * rot_err
                - g.rotational_damping * (w - w_d))
        tau = -plant.CalcGravityGeneralizedForces(context)
        tau += J_E.T @ f_fb + J_T[:3].T @ m_fb
        if self.inertia_feedforward and a_d is not None:
            tau += (plant.CalcMassMatrix(context) @ a_d
                    + plant.CalcBiasTerm(context) + self._damping * v)
        if self.feedforward:
            tau += J_T.T @ W_u
        else:
            J_C = plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kV, arm.tool_frame, self._p_TC,
                world, world)
            tau -= J_C.T @ self._load
        J_pinv = np.linalg.pinv(J_T)
        null = np.eye(7) - J_T.T @ J_pinv.T
        tau += null @ (g.nullspace_stiffness * (q_d - q)
                       - g.nullspace_damping * v)
        return tau

    def _calc_torques(self, context, output) -> None:
        x = self._state.Eval(context)
        output.SetFromVector(self.torques(
            x[:7], x[7:], self._tool.Eval(context),
            self._joints.Eval(context), self._wrench.Eval(context),
            self._accel.Eval(context)))


class ContactForceSensor(LeafSystem):
    """The force of the pad on the tool, from the plant's contact results.

    Output ``force`` (6): ``[F_W (3), p_WC (3)]``, the net contact force
    on the tool in world and the force-weighted contact centroid (zeros
    when not in contact). Hydroelastic contacts and point pairs are summed
    alike; a contact the tool is not part of is ignored.
    """

    def __init__(self, plant: MultibodyPlant, tool_body_index):
        super().__init__()
        self._tool_body = tool_body_index
        self._tool_geometries = set(
            plant.GetCollisionGeometriesForBody(plant.get_body(
                tool_body_index)))
        self._results = self.DeclareAbstractInputPort(
            "contact_results", plant.get_contact_results_output_port()
            .Allocate())
        self.DeclareVectorOutputPort("force", 6, self._calc)

    def force_on_tool(self, results: ContactResults
                      ) -> tuple[np.ndarray, np.ndarray]:
        F = np.zeros(3)
        moment_point = np.zeros(3)
        weight = 0.0
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            f_A = info.F_Ac_W().translational()
            if surface.id_M() in self._tool_geometries:
                f = f_A
            elif surface.id_N() in self._tool_geometries:
                f = -f_A
            else:
                continue
            F += f
            w = np.linalg.norm(f)
            moment_point += w * surface.centroid()
            weight += w
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            f_B = info.contact_force()
            if info.bodyB_index() == self._tool_body:
                f = f_B
            elif info.bodyA_index() == self._tool_body:
                f = -f_B
            else:
                continue
            F += f
            w = np.linalg.norm(f)
            moment_point += w * info.contact_point()
            weight += w
        p_WC = moment_point / weight if weight > 0.0 else np.zeros(3)
        return F, p_WC

    def _calc(self, context, output) -> None:
        F, p = self.force_on_tool(self._results.Eval(context))
        output.SetFromVector(np.concatenate([F, p]))


@dataclass
class Station:
    """A built station: the diagram and the parts a user reads from."""

    diagram: Diagram
    robot: RobotModel
    controller: CartesianWrenchController
    sensor: ContactForceSensor
    state_log: VectorLogSink
    force_log: VectorLogSink
    torque_log: VectorLogSink
    desired: DesiredTrajectory
    time_step: float

    @property
    def plant(self) -> MultibodyPlant:
        return self.robot.plant


def _sources(builder: DiagramBuilder, desired: DesiredTrajectory):
    t = desired.times
    tool = np.hstack([desired.p_WE, desired.rpy, desired.v_WE,
                      desired.rpy_dot]).T
    tool_source = builder.AddSystem(TrajectorySource(
        PiecewisePolynomial.FirstOrderHold(t, tool)))
    joint_source = builder.AddSystem(TrajectorySource(
        PiecewisePolynomial.FirstOrderHold(t, desired.q.T)))
    W = np.vstack([desired.W_u, desired.W_u[-1:]]).T
    wrench_source = builder.AddSystem(TrajectorySource(
        PiecewisePolynomial.ZeroOrderHold(t, W)))
    a = desired.joint_accelerations()
    accel_source = builder.AddSystem(TrajectorySource(
        PiecewisePolynomial.ZeroOrderHold(t, np.vstack([a, a[-1:]]).T)))
    return tool_source, joint_source, wrench_source, accel_source


def rest_trajectory(config: cfg.Config, height: float = 0.05,
                    duration: float = 1.0) -> DesiredTrajectory:
    """Hold the tool, pointing down, ``height`` above the pad's centre
    (the tool's weight fed forward): the station's default target."""
    pad = cfg.pad_parameters(config)
    robot = make_arm_plant(cfg.tool_parameters(config))
    p = pad.p_WS + np.array([0.0, 0.0, height])
    q = solve_tip_ik(robot, p)
    W = np.zeros((1, 6))
    W[0, 3:] = -config.tool.mass * GRAVITY
    zero = np.zeros((2, 3))
    return DesiredTrajectory(np.array([0.0, duration]), np.tile(p, (2, 1)),
                             zero, zero, zero, np.tile(q, (2, 1)), W)


def make_station(config: cfg.Config, desired: DesiredTrajectory | None = None,
                 mode: str = "position_wrench",
                 translational_stiffness: float | None = None,
                 meshcat=None, torque_source=None) -> Station:
    """Build the validation station for ``desired`` (module docstring;
    default :func:`rest_trajectory`).

    ``torque_source``: a system with input ports ``estimated_state`` and
    ``force`` (connected to the arm's state and the force sensor) and a
    ``joint_torques`` output that drives the arm's actuation itself, in
    place of the Cartesian controller (whose output is then unused), e.g.
    the receding-horizon controller of :mod:`drake_softcto.control.mpc`.

    ``mode`` is ``position_wrench`` (the plan's feedforward wrench plus
    feedback) or ``position_only`` (feedback alone). The controller runs
    at ``controller.rate`` (the plant's time step). With ``meshcat``, a
    ``MeshcatVisualizer`` is added (for live viewing; files are written
    from the logs by :mod:`drake_softcto.visualization.meshcat`).
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)} "
                         f"(got {mode!r})")
    rate = config.controller.rate
    if not (np.isfinite(rate) and 100.0 <= rate <= 1e5):
        raise ValueError("controller.rate must be in [100, 1e5] Hz "
                         f"(got {rate})")
    time_step = 1.0 / rate
    desired = desired if desired is not None else rest_trajectory(config)
    gains = config.controller if translational_stiffness is None else (
        dataclasses.replace(config.controller,
                            translational_stiffness=translational_stiffness))
    tool = cfg.tool_parameters(config)
    builder = DiagramBuilder()
    robot = add_arm_with_tool(builder, tool, cfg.pad_parameters(config),
                              time_step=time_step)
    plant = robot.plant
    controller = builder.AddSystem(CartesianWrenchController(
        tool, gains, feedforward=mode == "position_wrench"))
    controller.set_name("cartesian_wrench_controller")
    tool_body = robot.tip_frame.body().index()
    sensor = builder.AddSystem(ContactForceSensor(plant, tool_body))
    sensor.set_name("force_sensor")
    builder.Connect(plant.get_state_output_port(robot.iiwa),
                    controller.GetInputPort("estimated_state"))
    targets = ("desired_tool", "desired_joints", "feedforward_wrench",
               "desired_accelerations")
    for name, source in zip(targets, _sources(builder, desired),
                            strict=True):
        builder.Connect(source.get_output_port(),
                        controller.GetInputPort(name))
    actuation = controller.get_output_port()
    if torque_source is not None:
        builder.AddSystem(torque_source)
        builder.Connect(plant.get_state_output_port(robot.iiwa),
                        torque_source.GetInputPort("estimated_state"))
        builder.Connect(sensor.get_output_port(),
                        torque_source.GetInputPort("force"))
        actuation = torque_source.GetOutputPort("joint_torques")
    builder.Connect(actuation, plant.get_actuation_input_port(robot.iiwa))
    builder.Connect(plant.get_contact_results_output_port(),
                    sensor.GetInputPort("contact_results"))
    state_log = LogVectorOutput(plant.get_state_output_port(robot.iiwa),
                                builder, time_step)
    force_log = LogVectorOutput(sensor.get_output_port(), builder,
                                time_step)
    torque_log = LogVectorOutput(actuation, builder, time_step)
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer

        MeshcatVisualizer.AddToBuilder(builder, robot.scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name("softcto_station")
    return Station(diagram, robot, controller, sensor, state_log, force_log,
                   torque_log, desired, time_step)

