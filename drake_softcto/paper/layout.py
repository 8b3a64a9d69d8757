"""Layout of the paper's 29-state, 13-input model (written once).

State ``x = [x_M, xdot_M, x_E, xdot_E, F_e]`` (paper Sec. IV-C):

=========  =======  =====================================================
slice      size     meaning
=========  =======  =====================================================
``q``      7        arm joint angles x_M [rad]
``v``      7        arm joint rates xdot_M [rad/s]
``p_E``    3        tool tip (contact point) position in world [m]
``rpy``    3        tool orientation, Drake RollPitchYaw of R_WT [rad]
``v_E``    3        tool tip velocity in world [m/s]
``rpy_dot`` 3       RollPitchYaw rates [rad/s]
``F``      3        contact force of the pad on the tool, world [N]
=========  =======  =====================================================

Input ``u = [W_u, tau_u]``: ``W_u = [tau_B, f_B]`` (6) the wrench of the
flange on the tool at the tool base, in world (Drake SpatialForce order),
and ``tau_u`` (7) the joint torques.
"""

from __future__ import annotations

import numpy as np

NQ = 7
NX = 29
NU = 13

Q = slice(0, 7)
V = slice(7, 14)
ARM = slice(0, 14)
P_E = slice(14, 17)
RPY = slice(17, 20)
V_E = slice(20, 23)
RPY_DOT = slice(23, 26)
F = slice(26, 29)
TOOL = slice(14, 29)
X_E = slice(14, 20)
XDOT_E = slice(20, 26)

W_TAU = slice(0, 3)
W_FORCE = slice(3, 6)
W_U = slice(0, 6)
TAU_U = slice(6, 13)

STATE_NAMES = (
    [f"q{i + 1}" for i in range(7)]
    + [f"qdot{i + 1}" for i in range(7)]
    + ["x_E", "y_E", "z_E", "roll_E", "pitch_E", "yaw_E"]
    + ["xdot_E", "ydot_E", "zdot_E", "rolldot_E", "pitchdot_E",
       "yawdot_E"]
    + ["F_x", "F_y", "F_z"]
)
INPUT_NAMES = (["W_tau_x", "W_tau_y", "W_tau_z", "W_f_x", "W_f_y", "W_f_z"]
               + [f"tau{i + 1}" for i in range(7)])


def check(array: np.ndarray, size: int, name: str) -> np.ndarray:
    """``array`` as floats with ``size`` entries per knot (either
    model's layout)."""
    array = np.asarray(array, dtype=float)
    if array.shape[-1] != size:
        raise ValueError(f"{name} must have {size} entries per knot "
                         f"(got shape {array.shape})")
    return array


def check_state(x: np.ndarray, name: str = "x") -> np.ndarray:
    return check(x, NX, name)


def check_input(u: np.ndarray, name: str = "u") -> np.ndarray:
    return check(u, NU, name)
