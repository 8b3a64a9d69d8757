"""Inverse kinematics of the tool tip, and consistent 29-dim states.

:func:`solve_tip_ik` places the tool tip E at a point with the tool
frame at an orientation, using Drake's ``InverseKinematics`` (position and
orientation constraints, joint limits from the plant, a quadratic cost to
a seed posture). An unreachable target is refused with ``ValueError``.

:func:`consistent_state` builds the full state ``x`` whose tool block
coincides with the arm's tool frame (the coupling constraint ``c(x) = 0``)
and whose contact force is the friction model at the tip velocity.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.solvers import Solve

from drake_softcto.autodiff import ops
from drake_softcto.contact.force_model import ContactParameters, contact_force
from drake_softcto.paper import layout as L
from drake_softcto.robot.models import RobotModel
from drake_softcto.robot.tool_dynamics import (
    rpy_rates_from_angular_velocity,
)

#: A tool-down posture of the iiwa14 in front of the base (a good seed).
TOOL_DOWN_SEED = np.array([0.0, 0.55, 0.0, -1.35, 0.0, 1.2, 0.0])
IK_POSITION_TOLERANCE = 1e-6  # m
IK_ORIENTATION_TOLERANCE = 1e-5  # rad


def solve_tip_ik(robot: RobotModel, p_WE: np.ndarray,
                 R_WT: RotationMatrix | None = None,
                 q_seed: np.ndarray | None = None,
                 context=None) -> np.ndarray:
    """Joint angles placing the tip at ``p_WE`` with tool orientation R_WT.

    Raises ``ValueError`` when no configuration within the joint limits
    reaches the target (the message names the target).
    """
    plant = robot.plant
    R_WT = R_WT if R_WT is not None else RotationMatrix()
    q_seed = TOOL_DOWN_SEED if q_seed is None else np.asarray(q_seed)
    context = context or plant.CreateDefaultContext()
    ik = InverseKinematics(plant, context, with_joint_limits=True)
    p = np.asarray(p_WE, dtype=float)
    ik.AddPositionConstraint(robot.tip_frame, np.zeros(3),
                             plant.world_frame(),
                             p - IK_POSITION_TOLERANCE,
                             p + IK_POSITION_TOLERANCE)
    ik.AddOrientationConstraint(plant.world_frame(), R_WT, robot.tool_frame,
                                RotationMatrix(), IK_ORIENTATION_TOLERANCE)
    q = ik.q()
    prog = ik.get_mutable_prog()
    prog.AddQuadraticErrorCost(np.eye(7), q_seed, q)
    prog.SetInitialGuess(q, q_seed)
    result = Solve(prog)
    if not result.is_success():
        raise ValueError(
            f"the tool tip target {np.round(p, 4).tolist()} m (tool "
            f"orientation rpy {np.round(RollPitchYaw(R_WT).vector(), 3)}) "
            "is unreachable for the iiwa14 within its joint limits")
    return result.GetSolution(q)


def track_tip_path(robot: RobotModel, p_WE: np.ndarray, q_start: np.ndarray,
                   R_WT: RotationMatrix | list | None = None,
                   tolerance: float = 1e-12, max_steps: int = 20,
                   context=None) -> np.ndarray:
    """Joint angles along a tip path, each exact to ``tolerance``
    (``R_WT``: one orientation, or one per knot).

    From ``q_start`` (e.g. :func:`solve_tip_ik` at the first point), each
    knot starts at the previous one and takes Gauss-Newton steps ``dq =
    J^+ e`` on the 6-D pose error (minimum-norm, so the arm's self-motion
    does not wander): a posture sequence as smooth as the path, where
    independent IK solutions within a tolerance box are not (their
    differences, divided by ``dt^2``, made the reference accelerations and
    torques noisy at fine time steps). Raises ``ValueError`` naming the
    target when a knot does not converge or leaves the joint limits.
    """
    plant = robot.plant
    context = context or plant.CreateDefaultContext()
    R_WT = R_WT if R_WT is not None else RotationMatrix()
    targets = (R_WT if isinstance(R_WT, (list, tuple))
               else [R_WT] * len(p_WE))
    lower = plant.GetPositionLowerLimits()
    upper = plant.GetPositionUpperLimits()
    world = plant.world_frame()
    q = np.array(q_start, dtype=float)
    out = np.zeros((p_WE.shape[0], 7))
    for i, p in enumerate(np.asarray(p_WE, dtype=float)):
        for _ in range(max_steps):
            plant.SetPositions(context, q)
            X = robot.tip_frame.CalcPoseInWorld(context)
            rotation = (targets[i] @ X.rotation().inverse()).ToAngleAxis()
            e = np.concatenate([rotation.angle() * rotation.axis(),
                                p - X.translation()])
            if np.max(np.abs(e)) <= tolerance:
                break
            J = plant.CalcJacobianSpatialVelocity(
                context, JacobianWrtVariable.kQDot, robot.tip_frame,
                np.zeros(3), world, world)
            q = q + np.linalg.lstsq(J, e, rcond=None)[0]
        else:
            raise ValueError(
                f"the tool tip target {np.round(p, 4).tolist()} m is not "
                "reachable along the path (pose error "
                f"{np.max(np.abs(e)):.2g} after {max_steps} steps)")
        if np.any(q < lower) or np.any(q > upper):
            raise ValueError(
                f"the tool tip target {np.round(p, 4).tolist()} m needs a "
                "posture beyond the iiwa14's joint limits")
        out[i] = q
    return out


def consistent_state(robot: RobotModel, contact: ContactParameters,
                     q: np.ndarray, qdot: np.ndarray, normal_force: float,
                     kappa: float = 0.0,
                     N: tuple = (0.0, 0.0, 1.0),
                     context=None, dt: float | None = None) -> np.ndarray:
    """The 29-dim state with the tool on the arm's tool frame.

    The tool tip and orientation are the arm's forward kinematics and the
    contact force the friction model (:func:`~drake_softcto.contact.
    force_model.contact_force`) at the tip velocity with normal force
    ``normal_force``. The tool's velocities are, with ``dt``, the secants
    of the arm's tool frame over the step from ``q - dt qdot`` (what the
    discrete model's coupling uses, :mod:`drake_softcto.problem.coupling`),
    else the instantaneous ones ``J qdot``.
    """
    plant = robot.plant
    context = context or plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.concatenate([q, qdot]))
    X_WE = robot.tip_frame.CalcPoseInWorld(context)
    rpy = RollPitchYaw(X_WE.rotation()).vector()
    x = np.zeros(L.NX)
    x[L.Q], x[L.V] = q, qdot
    x[L.P_E] = X_WE.translation()
    x[L.RPY] = rpy
    if dt is None:
        V_WE = robot.tip_frame.CalcSpatialVelocityInWorld(context)
        x[L.V_E] = V_WE.translational()
        x[L.RPY_DOT] = rpy_rates_from_angular_velocity(
            tuple(rpy), tuple(V_WE.rotational()))
    else:
        plant.SetPositions(context, q - dt * qdot)
        X_prev = robot.tip_frame.CalcPoseInWorld(context)
        x[L.V_E] = (X_WE.translation() - X_prev.translation()) / dt
        step = rpy - RollPitchYaw(X_prev.rotation()).vector()
        x[L.RPY_DOT] = (np.pi - np.mod(np.pi - step, 2 * np.pi)) / dt
    x[L.F] = ops.stack(contact_force(float(normal_force),
                                     ops.as_vec3(x[L.V_E]), N, kappa,
                                     contact))
    return x
