"""Rigid-body dynamics of the application tool (paper Sec. IV-A).

The tool is a free rigid body driven by the flange wrench
``W_u = [tau_B; f_B]`` at its base B, gravity, and the contact force
``F_e`` at its tip E (the force of the pad on the tool). With C the
centre of mass and all vectors in world (the paper's ``-F_e`` and
``r_cb x W_u`` are corrected to this convention)::

    m a_C              = f_B + m g + F_e
    I_W w_dot + w x I_W w = tau_B + r_CB x f_B + r_CE x F_e
    I_W = R_WT I_T R_WT^T

and the tool-tip projection ``v_E = v_C + w x r_CE``,
``a_E = a_C + w_dot x r_CE + w x (w x r_CE)``. Orientation is Drake's
RollPitchYaw ``rpy`` of ``R_WT`` with ``w = T(rpy) rpy_dot`` (angular
velocity in world) and ``rpy_ddot = T^-1 (w_dot - T_dot rpy_dot)``
(paper Sec. IV-A, Siciliano's Euler-rate map).

Everything is affine in the contact force: ``a_E = A F_e + b``. The
functions here are scalar-generic (tuples of floats, numpy arrays,
AutoDiffXd or BatchDual; see :mod:`drake_softcto.autodiff.ops`).
"""

from __future__ import annotations

from dataclasses import dataclass

from drake_softcto.autodiff import ops
from drake_softcto.conventions import GRAVITY_W
from drake_softcto.robot.tool import ToolParameters


@dataclass(frozen=True)
class ToolInertia:
    """The tool constants the dynamics need, as plain floats."""

    mass: float
    inv_inertia_T: tuple  # diagonal of I_T^-1 (principal axes = T axes)
    p_CE_T: tuple  # centre of mass to tip, in T
    p_CB_T: tuple  # centre of mass to tool base, in T
    p_TE: tuple  # tool base to tip, in T
    gravity: tuple

    @classmethod
    def from_parameters(cls, tool: ToolParameters) -> ToolInertia:
        inertia = tool.I_C_T
        p_TC = tool.p_TC
        return cls(
            tool.mass,
            tuple(1.0 / inertia[i, i] for i in range(3)),
            tuple(float(x) for x in tool.p_TE - p_TC),
            tuple(float(x) for x in -p_TC),
            tuple(float(x) for x in tool.p_TE),
            tuple(float(x) for x in GRAVITY_W),
        )

    @property
    def inertia_T(self) -> tuple:
        return tuple(1.0 / x for x in self.inv_inertia_T)


def rotation_from_rpy(rpy: tuple) -> tuple:
    """``R = Rz(y) Ry(p) Rx(r)`` (Drake RollPitchYaw) as row tuples."""
    r, p, y = rpy
    sr, cr = ops.sin(r), ops.cos(r)
    sp, cp = ops.sin(p), ops.cos(p)
    sy, cy = ops.sin(y), ops.cos(y)
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


def angular_velocity_from_rpy_rates(rpy: tuple, rpy_dot: tuple) -> tuple:
    """``w_W = T(rpy) rpy_dot``."""
    _, p, y = rpy
    rd, pd, yd = rpy_dot
    sp, cp = ops.sin(p), ops.cos(p)
    sy, cy = ops.sin(y), ops.cos(y)
    return (cy * cp * rd - sy * pd, sy * cp * rd + cy * pd, -sp * rd + yd)


def rpy_rates_from_angular_velocity(rpy: tuple, w: tuple) -> tuple:
    """``rpy_dot = T(rpy)^-1 w_W`` (singular at pitch = +/- pi/2)."""
    _, p, y = rpy
    sp, cp = ops.sin(p), ops.cos(p)
    sy, cy = ops.sin(y), ops.cos(y)
    rd = (cy * w[0] + sy * w[1]) / cp
    pd = -sy * w[0] + cy * w[1]
    return (rd, pd, w[2] + sp * rd)


def rpy_bias(rpy: tuple, rpy_dot: tuple) -> tuple:
    """``T_dot(rpy, rpy_dot) rpy_dot`` (so ``w_dot = T rpy_ddot + bias``)."""
    _, p, y = rpy
    rd, pd, yd = rpy_dot
    sp, cp = ops.sin(p), ops.cos(p)
    sy, cy = ops.sin(y), ops.cos(y)
    return ((-sy * cp * yd - cy * sp * pd) * rd - cy * yd * pd,
            (cy * cp * yd - sy * sp * pd) * rd - sy * yd * pd,
            -cp * pd * rd)


@dataclass
class ToolKinematics:
    """Quantities at a tool state that do not depend on the forces."""

    R: tuple
    w: tuple
    r_CE: tuple
    r_CB: tuple
    gyro_bias: tuple  # w x (w x r_CE)
    torque_bias: tuple  # -w x I_W w
    rpy_bias: tuple


def tool_kinematics(rpy: tuple, rpy_dot: tuple,
                    tool: ToolInertia) -> ToolKinematics:
    R = rotation_from_rpy(rpy)
    w = angular_velocity_from_rpy_rates(rpy, rpy_dot)
    r_CE = ops.matvec(R, tool.p_CE_T)
    r_CB = ops.matvec(R, tool.p_CB_T)
    w_T = ops.matTvec(R, w)
    I_w = ops.matvec(R, tuple(tool.inertia_T[i] * w_T[i] for i in range(3)))
    return ToolKinematics(
        R, w, r_CE, r_CB, ops.cross(w, ops.cross(w, r_CE)),
        ops.scale(-1.0, ops.cross(w, I_w)), rpy_bias(rpy, rpy_dot))


def _inv_inertia_times(kin: ToolKinematics, tool: ToolInertia,
                       torque: tuple) -> tuple:
    """``I_W^-1 torque = R I_T^-1 R^T torque``."""
    t_T = ops.matTvec(kin.R, torque)
    return ops.matvec(kin.R, tuple(tool.inv_inertia_T[i] * t_T[i]
                                   for i in range(3)))


def tool_accelerations(kin: ToolKinematics, tool: ToolInertia,
                       tau_B: tuple, f_B: tuple,
                       F_e: tuple) -> tuple[tuple, tuple]:
    """``(a_E, w_dot)`` for flange wrench ``(tau_B, f_B)`` and force F_e."""
    torque = ops.add(tau_B, ops.cross(kin.r_CB, f_B),
                     ops.cross(kin.r_CE, F_e), kin.torque_bias)
    w_dot = _inv_inertia_times(kin, tool, torque)
    inv_m = 1.0 / tool.mass
    a_C = ops.add(ops.scale(inv_m, ops.add(f_B, F_e)), tool.gravity)
    a_E = ops.add(a_C, ops.cross(w_dot, kin.r_CE), kin.gyro_bias)
    return a_E, w_dot


def mobilities(kin: ToolKinematics, tool: ToolInertia
               ) -> tuple[tuple, tuple]:
    """``(A, A_w)``: the tip mobility ``A = da_E/dF_e = I/m - [r_CE]x
    I_W^-1 [r_CE]x`` (symmetric) and the angular mobility ``A_w =
    dw_dot/dF_e = I_W^-1 [r_CE]x``, from one pass over the unit forces
    (the columns of ``A_w`` are the angular accelerations in ``A``)."""
    columns, angular = [], []
    for j in range(3):
        e = tuple(1.0 if i == j else 0.0 for i in range(3))
        w_dot = _inv_inertia_times(kin, tool, ops.cross(kin.r_CE, e))
        angular.append(w_dot)
        columns.append(ops.add(ops.scale(1.0 / tool.mass, e),
                               ops.cross(w_dot, kin.r_CE)))
    return ops.transpose(tuple(columns)), ops.transpose(tuple(angular))


def rpy_accelerations(rpy: tuple, kin: ToolKinematics,
                      w_dot: tuple) -> tuple:
    """``rpy_ddot = T^-1 (w_dot - T_dot rpy_dot)``."""
    return rpy_rates_from_angular_velocity(rpy, ops.sub(w_dot, kin.rpy_bias))


def tool_base_position(p_E: tuple, R: tuple, tool: ToolInertia) -> tuple:
    """``p_WT = p_WE - R_WT p_TE``."""
    return ops.sub(p_E, ops.matvec(R, tool.p_TE))
