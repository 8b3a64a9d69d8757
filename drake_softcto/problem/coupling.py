"""The coupling of the free tool to the arm's flange, ``c(x) = 0``.

In the paper's decoupled model the tool is a separate rigid body; nothing
in its dynamics ties it to the arm. The coupling constraint does (paper
notation ``[p_FK - p_E; log(R_FK^T R_E); J qdot - xdot_E]``)::

    c(x) = [ p_FK(q) - p_E                                   (position)
             log(R_FK(q)^T R_E(rpy))                         (orientation)
             (rpy_FK(q) - rpy_FK(q - dt qdot)) / dt - rpy_dot  (rates)
             (p_FK(q) - p_FK(q - dt qdot)) / dt - v_E ]      (velocity)

with FK the arm's forward kinematics of the tool frame (tip position,
orientation and its RollPitchYaw angles).

Velocities in discrete time: the semi-implicit step gives ``q_i = q_{i+1}
- dt qdot_{i+1}`` and moves the tool by ``p_E,i+1 = p_E,i + dt v_E,i+1``.
If the poses are coupled at knots i and i+1, the tool's velocity is
therefore the secant ``(p_FK(q) - p_FK(q - dt qdot)) / dt`` of the arm's
tool frame over the step, a function of the knot's own state; likewise
for the RollPitchYaw rates. ``J qdot`` is its limit as ``dt -> 0``;
coupling to ``J qdot`` itself is not exactly satisfiable in discrete time
(the two differ by ``~dt a / 2``: we measured a floor of 0.3-1 mm/s that
kept the augmented Lagrangian from converging). With the secant, the
constraint is exactly satisfiable.

It is a nonconvex manifold, so it is enforced by an augmented Lagrangian
in the DDP block rather than projected; its residual counts in the ADMM
primal residual and in ``max_constraint_violation``. The solvers see
``c / s`` with :data:`COUPLING_SCALE` (1 mm, 1 mrad, 1 mrad/s, 1 mm/s:
the 1e-3 of the constraint-violation target) and the band ``|c| <= b``,
:data:`COUPLING_BAND`, zero: an equality, as the NLP transcription states
it too. (A band of 1e-4 let IPOPT trade coupling error for cost below the
ADMM's stopping tolerance, so the two no longer solved the same problem.)

Jacobians: ``d log(R_FK^T R_E) = J_r^-1 R_E^T (T drpy - J_w dq)`` (right
perturbation of the relative rotation, :mod:`drake_softcto.problem.so3`),
``d rpy_FK = T(rpy_FK)^-1 J_w dq``; the rest are the arm's kinematic
Jacobians at ``q`` and at ``q - dt qdot``, and identities.
"""

from __future__ import annotations

import numpy as np

from drake_softcto.autodiff import ops
from drake_softcto.paper import layout as L
from drake_softcto.problem import so3
from drake_softcto.robot.frame_kinematics import Kinematics
from drake_softcto.robot.tool_dynamics import (
    rotation_from_rpy,
    rpy_rates_from_angular_velocity,
)

NC = 12
COUPLING_SCALE = np.full(NC, 1e-3)
COUPLING_BAND = np.full(NC, 0.0)


def _tool_rotation(rpy: np.ndarray) -> np.ndarray:
    R = rotation_from_rpy(tuple(rpy.T))
    return np.stack([np.stack(row, axis=-1) for row in R], axis=-2)


def _rates_map(rpy: np.ndarray) -> np.ndarray:
    """``T(rpy)^-1`` (n, 3, 3): world angular velocity -> rpy rates."""
    n = rpy.shape[0]
    columns = []
    for j in range(3):
        e = np.zeros((n, 3))
        e[:, j] = 1.0
        columns.append(ops.stack(rpy_rates_from_angular_velocity(
            tuple(rpy.T), tuple(e.T))))
    return np.stack(columns, axis=2)


def coupling(x: np.ndarray, kin: Kinematics, dt: float) -> np.ndarray:
    """``c(x)`` in natural units, (N+1, 12)."""
    R_E = _tool_rotation(x[:, L.RPY])
    rel = np.einsum("kji,kjl->kil", kin.R_WT, R_E)
    rpy_rate = so3.wrap_angle(so3.rpy_from_rotation(kin.R_WT)
                              - so3.rpy_from_rotation(kin.R_prev)) / dt
    return np.hstack([kin.p_WE - x[:, L.P_E], so3.log(rel),
                      rpy_rate - x[:, L.RPY_DOT],
                      (kin.p_WE - kin.p_prev) / dt - x[:, L.V_E]])


def coupling_jacobian(x: np.ndarray, kin: Kinematics, dt: float
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``(c, dc/dx)`` in natural units, (N+1, 12) and (N+1, 12, 29)."""
    n1 = x.shape[0]
    c = coupling(x, kin, dt)
    R_E = _tool_rotation(x[:, L.RPY])
    theta = c[:, 3:6]
    T_E = np.linalg.inv(_rates_map(x[:, L.RPY]))  # T(rpy_E)
    J_w = kin.angular_jacobian()  # (n1, 3, 7) at q
    J_v = kin.p_WE_x[:, :, :7]
    J_w_prev, J_v_prev = kin.J_prev[:, :3], kin.J_prev[:, 3:]
    inv_T = _rates_map(so3.rpy_from_rotation(kin.R_WT))
    inv_T_prev = _rates_map(so3.rpy_from_rotation(kin.R_prev))
    J = np.zeros((n1, NC, L.NX))
    eye = np.eye(3)
    J[:, 0:3, L.ARM] = kin.p_WE_x
    J[:, 0:3, L.P_E] = -eye
    Jr_inv_RT = np.einsum("kij,klj->kil", so3.right_jacobian_inverse(theta),
                          R_E)  # J_r^-1 R_E^T
    J[:, 3:6, L.Q] = -np.einsum("kij,kjq->kiq", Jr_inv_RT, J_w)
    J[:, 3:6, L.RPY] = np.einsum("kij,kjl->kil", Jr_inv_RT, T_E)
    rate_now = np.einsum("kij,kjq->kiq", inv_T, J_w)
    rate_prev = np.einsum("kij,kjq->kiq", inv_T_prev, J_w_prev)
    J[:, 6:9, L.Q] = (rate_now - rate_prev) / dt
    J[:, 6:9, L.V] = rate_prev
    J[:, 6:9, L.RPY_DOT] = -eye
    J[:, 9:12, L.Q] = (J_v - J_v_prev) / dt
    J[:, 9:12, L.V] = J_v_prev
    J[:, 9:12, L.V_E] = -eye
    return c, J
