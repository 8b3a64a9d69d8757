"""The welded arm's dynamics terms and their derivatives (Drake).

The welded model's plant holds the iiwa14 and the tool welded at its
flange (the tool's mass and inertia part of the arm). At a knot, with
joint torques ``tau`` and a contact force ``F`` at the tip E (world)::

    qddot = M(q)^-1 (tau - ID_0(q, qdot, 0) + J_v(q)^T F),

``ID_0(q, qdot, a) = M a + C qdot - tau_g - tau_damping`` Drake's inverse
dynamics with the force elements (gravity, the URDF's joint damping) and
no contact, ``J = [J_w; J_v]`` the spatial Jacobian of the tool frame at
the tip (6x7, world) and ``b = Jdot qdot`` its bias acceleration. The
actuation port is never used (a continuous plant clamps it to the effort
limits, silently zeroing gradients past them).

Derivatives by Drake AutoDiffXd, one AutoDiffXd context seeded on the 14
arm states: ``ID_0`` at two accelerations (with ``ID`` linear in the
applied forces, ``d qddot/d(q, qdot)`` at fixed ``tau, F`` is
``-M^-1 (dID_0(qddot) - dJ_v^T F)``), ``J`` with ``dJ/dq`` and ``b`` with
its derivatives; ``d qddot/d tau = M^-1`` and ``d qddot / dF = M^-1
J_v^T`` are closed form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.autodiffutils import (
    AutoDiffXd,
    ExtractGradient,
    InitializeAutoDiff,
)
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces_

from drake_softcto.robot.models import RobotModel


@dataclass
class WeldedArmTerms:
    """Float terms at n knots (stacked): ``M_inv`` (n, 7, 7), ``J``
    (n, 6, 7) ``[J_w; J_v]`` at the tip, ``bias`` (n, 6) ``Jdot qdot``,
    ``qddot`` (n, 7) at the given torques and force, the tip's
    ``p_WE`` (n, 3) and the tool's ``R_WT`` (n, 3, 3)."""

    M_inv: np.ndarray
    J: np.ndarray
    bias: np.ndarray
    qddot: np.ndarray
    p_WE: np.ndarray
    R_WT: np.ndarray

    @classmethod
    def empty(cls, n: int) -> WeldedArmTerms:
        return cls(np.zeros((n, 7, 7)), np.zeros((n, 6, 7)),
                   np.zeros((n, 6)), np.zeros((n, 7)), np.zeros((n, 3)),
                   np.zeros((n, 3, 3)))


@dataclass
class WeldedArmDerivatives:
    """AutoDiffXd results at n knots: ``qddot_x`` (n, k, 7, 14) the
    derivatives w.r.t. ``(q, qdot)`` of ``qddot`` at each of the k given
    (acceleration, force) pairs, at fixed ``tau`` and force; ``J_q``
    (n, 6, 7, 7) ``dJ[r, j] / dq_k``; ``bias_x`` (n, 6, 14)."""

    qddot_x: np.ndarray
    J_q: np.ndarray
    bias_x: np.ndarray


def revolute_jacobian_derivative(J: np.ndarray) -> np.ndarray:
    """``dJ[r, j] / dq_k`` (n, 6, 7, 7) of a serial chain of revolute
    joints, from its point Jacobian ``J = [J_w; J_v]`` (n, 6, 7) alone.

    Joint k rotates everything beyond it about its axis ``w_k``: for
    ``k < j`` the columns of joint j turn, ``dJ_j/dq_k = w_k x J_j`` (both
    rows); for ``k >= j`` the axis ``w_j`` and joint j stay and only the
    point moves, ``dJ_v,j/dq_k = w_j x J_v,k`` and ``dJ_w,j/dq_k = 0``.
    """
    w, v = J[:, :3], J[:, 3:]  # (n, 3, 7): components first
    w_j, w_k = w[:, :, :, None], w[:, :, None, :]
    d_w = np.where(_UPSTREAM, _cross(w_k, w_j), 0.0)  # (n, 3, j, k)
    d_v = np.where(_UPSTREAM, _cross(w_k, v[:, :, :, None]),
                   _cross(w_j, v[:, :, None, :]))
    return np.concatenate([d_w, d_v], axis=1)


#: ``[j, k]``: joint k is upstream of joint j (k < j).
_UPSTREAM = np.tril(np.ones((7, 7), dtype=bool), -1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` along axis 1 (broadcast; ``np.cross`` costs several
    times more for these small arrays)."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
                     a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


class DrakeWeldedArm:
    """Float and AutoDiffXd evaluation of the welded arm (module doc).

    Args:
        robot: the welded model (:func:`~drake_softcto.robot.models.
            make_welded_plant`).
        num_knots: float contexts made up front, one per knot.
    """

    name = "drake_autodiff"

    def __init__(self, robot: RobotModel, num_knots: int = 1):
        self.robot = robot
        self.plant = robot.plant
        self.ad_plant = self.plant.ToAutoDiffXd()
        self._tip = robot.tip_frame
        self._ad_tip = self.ad_plant.get_frame(robot.tip_frame.index())
        self._world = self.plant.world_frame()
        self._ad_world = self.ad_plant.world_frame()
        self._contexts: list = []
        self._forces = MultibodyForces_[float](self.plant)
        self._ad_context = self.ad_plant.CreateDefaultContext()
        self._ad_forces = MultibodyForces_[AutoDiffXd](self.ad_plant)
        self._tip_context = self.plant.CreateDefaultContext()
        self.allocate(num_knots)

    def allocate(self, num_knots: int) -> None:
        while len(self._contexts) < num_knots:
            self._contexts.append(self.plant.CreateDefaultContext())

    def context(self, knot: int):
        return self._contexts[knot]

    # -- float -------------------------------------------------------------
    def terms_at(self, knot: int, q: np.ndarray, v: np.ndarray,
                 tau: np.ndarray | None, F: np.ndarray | None,
                 out: WeldedArmTerms, i: int) -> None:
        """Fill row ``i`` of ``out`` at one knot (``tau``/``F`` None: the
        kinematics only)."""
        plant, context = self.plant, self._contexts[knot]
        plant.SetPositionsAndVelocities(context, np.concatenate([q, v]))
        X_WE = self._tip.CalcPoseInWorld(context)
        out.p_WE[i] = X_WE.translation()
        out.R_WT[i] = X_WE.rotation().matrix()
        out.J[i] = plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kV, self._tip, np.zeros(3),
            self._world, self._world)
        if tau is None:
            return
        A = plant.CalcBiasSpatialAcceleration(
            context, JacobianWrtVariable.kV, self._tip, np.zeros(3),
            self._world, self._world)
        out.bias[i, :3], out.bias[i, 3:] = A.rotational(), A.translational()
        m_inv = np.linalg.inv(plant.CalcMassMatrix(context))
        plant.CalcForceElementsContribution(context, self._forces)
        tau_id = plant.CalcInverseDynamics(context, np.zeros(7),
                                           self._forces)
        out.M_inv[i] = m_inv
        out.qddot[i] = m_inv @ (tau - tau_id + out.J[i, 3:].T @ F)

    def tip_points(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tip ``p_WE`` (n, 3) and its Jacobian ``J_v`` (n, 3, 7) at
        postures ``q`` (n, 7), on a context of their own (the knots' are
        left as they are)."""
        plant, context = self.plant, self._tip_context
        p, J = np.empty((q.shape[0], 3)), np.empty((q.shape[0], 3, 7))
        for i in range(q.shape[0]):
            plant.SetPositions(context, q[i])
            p[i] = self._tip.CalcPoseInWorld(context).translation()
            J[i] = plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kV, self._tip, np.zeros(3),
                self._world, self._world)
        return p, J

    def terms(self, knots, q, v, tau=None, F=None) -> WeldedArmTerms:
        """Float terms at several knots (``tau``, ``F`` per knot or None
        for the kinematics only)."""
        knots = list(knots)
        self.allocate(max(knots, default=-1) + 1)
        out = WeldedArmTerms.empty(len(knots))
        for i, knot in enumerate(knots):
            self.terms_at(knot, q[i], v[i], None if tau is None else tau[i],
                          None if F is None else F[i], out, i)
        return out

    # -- AutoDiffXd --------------------------------------------------------
    def derivatives(self, q: np.ndarray, v: np.ndarray,
                    pairs: list[tuple[np.ndarray, np.ndarray]] | None,
                    M_inv: np.ndarray | None,
                    J: np.ndarray | None = None) -> WeldedArmDerivatives:
        """Derivatives at n knots; ``pairs`` a list of k
        ``(qddot (n, 7), F (n, 3))`` (None: only ``dJ/dq``, e.g. the
        terminal knot), ``M_inv`` (n, 7, 7) and ``J`` (n, 6, 7, unused
        here: AutoDiffXd differentiates its own) from :meth:`terms`."""
        n = q.shape[0]
        k = 0 if pairs is None else len(pairs)
        out = WeldedArmDerivatives(np.zeros((n, k, 7, 14)),
                                   np.zeros((n, 6, 7, 7)),
                                   np.zeros((n, 6, 14)))
        plant, context = self.ad_plant, self._ad_context
        for i in range(n):
            plant.SetPositionsAndVelocities(
                context, InitializeAutoDiff(np.concatenate([q[i], v[i]])))
            J = plant.CalcJacobianSpatialVelocity(
                context, JacobianWrtVariable.kV, self._ad_tip, np.zeros(3),
                self._ad_world, self._ad_world)
            out.J_q[i] = ExtractGradient(J.reshape(-1)).reshape(
                6, 7, 14)[:, :, :7]
            if not k:
                continue
            A = plant.CalcBiasSpatialAcceleration(
                context, JacobianWrtVariable.kV, self._ad_tip, np.zeros(3),
                self._ad_world, self._ad_world)
            out.bias_x[i] = ExtractGradient(np.concatenate(
                [A.rotational(), A.translational()]))
            plant.CalcForceElementsContribution(context, self._ad_forces)
            J_v_q = out.J_q[i, 3:]  # (3, 7, 7)
            for j, (qddot, F) in enumerate(pairs):
                tau_id = plant.CalcInverseDynamics(context, qddot[i],
                                                   self._ad_forces)
                dID = ExtractGradient(tau_id)
                dID[:, :7] -= np.einsum("rjk,r->jk", J_v_q, F[i])
                out.qddot_x[i, j] = -M_inv[i] @ dID
        return out
