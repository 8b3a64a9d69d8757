"""The welded arm's terms by Pinocchio's analytic derivatives (optional).

``model.derivatives: pinocchio``: the same interface as
:class:`~drake_softcto.welded.arm.DrakeWeldedArm`, from the same
URDF (resolved through the Drake parser's package map, so
``SOFTCTO_DRAKE_MODELS`` applies), with what Drake reads from Drake's
own URDF tags added by hand:

* the reflected rotor inertia (Drake's ``gear_ratio^2 rotor_inertia``) as
  Pinocchio's ``armature``;
* the joint damping ``D`` of the URDF as the generalized force ``-D
  qdot``;
* the tool's inertia welded to the last joint at ``X_FT`` from the
  flange, and the tip frame.

Derivatives (Carpentier and Mansard 2018): ``d qddot / d(q, qdot)`` at
fixed torques and world tip force from ``computeRNEADerivatives`` at the
given acceleration (``-M^-1 (dRNEA - dJ_v^T F)``, ``-M^-1 (dRNEA/dqdot +
D)``); ``dJ/dq`` in closed form from ``J`` (:func:`~drake_softcto.welded.
arm.revolute_jacobian_derivative`, vectorized over knots); the
bias acceleration's from
``getPointClassicAccelerationDerivatives`` and
``getFrameAccelerationDerivatives``. Cross-checked against Drake
AutoDiffXd to 1e-8 (``tests/welded/test_dynamics.py``); Drake
stays the default and the reference.
"""

from __future__ import annotations

import numpy as np

from drake_softcto.robot.models import RobotModel, make_parser
from drake_softcto.robot.tool import X_FT
from drake_softcto.welded.arm import (
    WeldedArmDerivatives,
    WeldedArmTerms,
    revolute_jacobian_derivative,
)

IIWA_URDF = ("package://drake_models/iiwa_description/urdf/"
             "iiwa14_no_collision.urdf")


def _se3(pin, X) -> object:
    return pin.SE3(X.rotation().matrix(), X.translation())


def iiwa_pinocchio_model(robot: RobotModel) -> tuple:
    """``(pinocchio, model, damping)``: the iiwa14 of ``robot``'s plant in
    Pinocchio, from the same URDF (resolved through the Drake parser's
    package map), its joint order checked against Drake's, Drake's
    reflected rotor inertia as ``armature``, and the URDF's joint damping
    (which Pinocchio's dynamics do not apply)."""
    try:
        import pinocchio as pin
    except ImportError as error:  # pragma: no cover - optional extra
        raise ValueError(
            "model.derivatives: pinocchio needs the pin package "
            "(pip install pin)") from error
    plant = robot.plant
    urdf = make_parser(plant).package_map().ResolveUrl(IIWA_URDF)
    model = pin.buildModelFromUrdf(urdf)
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(robot.iiwa)
              if plant.get_joint(j).num_velocities() == 1]
    names = [model.names[i] for i in range(1, model.njoints)]
    if names != [j.name() for j in joints]:
        raise RuntimeError(f"joint order differs: {names}")
    actuators = [plant.get_joint_actuator(a)
                 for a in plant.GetJointActuatorIndices(robot.iiwa)]
    model.armature = np.array([a.default_reflected_inertia()
                               for a in actuators])
    return pin, model, np.array([j.default_damping() for j in joints])


class PinocchioWeldedArm:
    """Float terms and analytic derivatives of the welded arm (module
    docstring). ``robot``: the Drake welded model (for the URDF, the
    rotor inertias, the damping and the tool)."""

    name = "pinocchio"

    def __init__(self, robot: RobotModel, num_knots: int = 1):
        pin, model, self.damping = iiwa_pinocchio_model(robot)
        self.pin = pin
        flange = model.frames[model.getFrameId("iiwa_link_ee_kuka")]
        joint = flange.parentJoint
        X_JT = flange.placement * _se3(pin, X_FT)
        tool = robot.tool
        model.appendBodyToJoint(joint, pin.Inertia(
            tool.mass, tool.p_TC, tool.I_C_T), X_JT)
        X_JE = X_JT * pin.SE3(np.eye(3), tool.p_TE)
        self._tip = model.addFrame(pin.Frame(
            "tool_tip", joint, X_JE, pin.FrameType.OP_FRAME))
        self._joint, self._X_JE = joint, X_JE
        self.model, self.data = model, model.createData()
        #: The tip's own Data (:meth:`tip_points`: the knots' is left).
        self._tip_data = model.createData()
        self._LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._zero = np.zeros(7)
        self._lower = np.tril_indices(7, -1)

    def allocate(self, num_knots: int) -> None:
        """No per-knot state (one Data suffices)."""

    @staticmethod
    def _angular_first(M: np.ndarray) -> np.ndarray:
        """Pinocchio's ``[linear; angular]`` rows as ``[angular;
        linear]``."""
        return np.concatenate([M[3:], M[:3]])

    def terms_at(self, knot: int, q, v, tau, F, out: WeldedArmTerms,
                 i: int) -> None:
        """The terms of one knot into row ``i`` of ``out`` (``qddot =
        M^-1 (tau - D qdot - nle + J_v^T F)``, with Pinocchio's ``M^-1``
        and nonlinear effects: ``aba`` costs more than the product;
        ``knot`` unused: one Data serves every knot)."""
        pin, model, data = self.pin, self.model, self.data
        pin.forwardKinematics(model, data, q, v, self._zero)
        X = pin.updateFramePlacement(model, data, self._tip)
        out.p_WE[i], out.R_WT[i] = X.translation, X.rotation
        J = pin.computeFrameJacobian(model, data, q, self._tip, self._LWA)
        out.J[i, :3], out.J[i, 3:] = J[3:], J[:3]  # angular first
        if tau is None:
            return
        a = pin.getFrameClassicalAcceleration(model, data, self._tip,
                                              self._LWA)
        out.bias[i, :3], out.bias[i, 3:] = a.angular, a.linear
        m_inv = out.M_inv[i]
        m_inv[:] = pin.computeMinverse(model, data, q)  # upper triangle
        m_inv[self._lower] = m_inv.T[self._lower]
        generalized = tau - self.damping * v - pin.nonLinearEffects(
            model, data, q, v)
        if F is not None:
            generalized += J[:3].T @ F
        out.qddot[i] = m_inv @ generalized

    def tip_points(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """As :meth:`DrakeWeldedArm.tip_points` (a Data of their own)."""
        pin, model, data = self.pin, self.model, self._tip_data
        p, J = np.empty((q.shape[0], 3)), np.empty((q.shape[0], 3, 7))
        for i in range(q.shape[0]):
            J[i] = pin.computeFrameJacobian(model, data, q[i], self._tip,
                                            self._LWA)[:3]
            p[i] = pin.updateFramePlacement(model, data,
                                            self._tip).translation
        return p, J

    def tip_point(self, q: np.ndarray) -> np.ndarray:
        """The tip at one posture (the compiled rollout's predicted
        end-of-step point: forward kinematics only)."""
        pin, model = self.pin, self.model
        pin.forwardKinematics(model, self._tip_data, q)
        return pin.updateFramePlacement(model, self._tip_data,
                                        self._tip).translation

    def terms(self, knots, q, v, tau=None, F=None) -> WeldedArmTerms:
        knots = list(knots)
        out = WeldedArmTerms.empty(len(knots))
        for i in range(len(knots)):
            self.terms_at(knots[i], q[i], v[i],
                          None if tau is None else tau[i],
                          None if F is None else F[i], out, i)
        return out

    def derivatives(self, q, v, pairs, M_inv, J=None
                    ) -> WeldedArmDerivatives:
        """As :meth:`DrakeWeldedArm.derivatives`; ``J`` the tip Jacobians
        of :meth:`terms` at ``q`` (computed when None)."""
        pin, model, data = self.pin, self.model, self.data
        n = q.shape[0]
        k = 0 if pairs is None else len(pairs)
        out = WeldedArmDerivatives(np.zeros((n, k, 7, 14)),
                                   np.zeros((n, 6, 7, 7)),
                                   np.zeros((n, 6, 14)))
        D = np.diag(self.damping)
        if J is None:
            J = np.stack([self._angular_first(pin.computeFrameJacobian(
                model, data, q[i], self._tip, self._LWA))
                for i in range(n)])
        out.J_q[:] = revolute_jacobian_derivative(J)
        if not k:
            return out
        # The loop only calls Pinocchio; the products are batched below.
        dtau = np.empty((k, n, 7, 14))
        for i in range(n):
            pin.computeForwardKinematicsDerivatives(model, data, q[i], v[i],
                                                    self._zero)
            _, a_dq, a_dv, _ = pin.getFrameAccelerationDerivatives(
                model, data, self._tip, self._LWA)
            _, c_dq, c_dv, _ = pin.getPointClassicAccelerationDerivatives(
                model, data, self._joint, self._X_JE, self._LWA)
            b = out.bias_x[i]
            b[:3, :7], b[:3, 7:] = a_dq[3:], a_dv[3:]
            b[3:, :7], b[3:, 7:] = c_dq, c_dv
            for p, (qddot, _) in enumerate(pairs):
                dtau_dq, dtau_dv, _ = pin.computeRNEADerivatives(
                    model, data, q[i], v[i], qddot[i])
                dtau[p, i, :, :7], dtau[p, i, :, 7:] = dtau_dq, dtau_dv
        J_v_q = out.J_q[:, 3:]
        for p, (_, F) in enumerate(pairs):
            dtau[p, :, :, :7] -= np.einsum("nrjk,nr->njk", J_v_q, F)
            dtau[p, :, :, 7:] += D
            out.qddot_x[:, p] = -M_inv @ dtau[p]
        return out
