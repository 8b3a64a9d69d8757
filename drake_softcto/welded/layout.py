"""Layout of the welded arm-and-tool model (17 states, 7 inputs).

State ``x = [q, qdot, F_e]`` (the authors' own C++ model): the tool is
part of the arm's rigid body tree, so its pose and twist are the forward
kinematics of ``q, qdot``; ``F_e`` is the contact force of the pad on the
tool at the tip, in world. Input ``u = tau`` (the 7 joint torques).

=========  =======  =====================================================
slice      size     meaning
=========  =======  =====================================================
``Q``      7        joint angles [rad]
``V``      7        joint rates [rad/s]
``F``      3        contact force of the pad on the tool, world [N]
=========  =======  =====================================================
"""

from __future__ import annotations

NQ = 7
NX = 17
NU = 7

Q = slice(0, 7)
V = slice(7, 14)
ARM = slice(0, 14)
F = slice(14, 17)

STATE_NAMES = ([f"q{i + 1}" for i in range(7)]
               + [f"qdot{i + 1}" for i in range(7)] + ["F_x", "F_y", "F_z"])
INPUT_NAMES = [f"tau{i + 1}" for i in range(7)]
