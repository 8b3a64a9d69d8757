"""Tool-frame kinematics of the arm along a trajectory (float arrays).

What the costs and constraints read of forward kinematics, with its
derivatives w.r.t. the arm states; produced by both models' dynamics
(:mod:`drake_softcto.paper.dynamics`, :mod:`drake_softcto.welded.
dynamics`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


@dataclass
class Kinematics:
    """The arm's tool-frame kinematics at knots 0..N (float arrays);
    ``*_prev`` at the previous posture ``q - dt qdot``."""

    p_WE: np.ndarray  # (N+1, 3)
    R_WT: np.ndarray  # (N+1, 3, 3)
    w_WT: np.ndarray  # (N+1, 3)
    v_WE: np.ndarray  # (N+1, 3)
    p_prev: np.ndarray  # (N+1, 3)
    R_prev: np.ndarray  # (N+1, 3, 3)
    p_WE_x: np.ndarray | None = None  # (N+1, 3, 14)
    R_WT_x: np.ndarray | None = None  # (N+1, 9, 14)
    V_WE_x: np.ndarray | None = None  # (N+1, 6, 14)
    J_prev: np.ndarray | None = None  # (N+1, 6, 7) [J_w; J_v]

    @classmethod
    def from_linearization(cls, arm) -> Kinematics:
        return cls(arm.p_WE, arm.R_WT, arm.w_WT, arm.v_WE, arm.p_prev,
                   arm.R_prev, arm.p_WE_x, arm.R_WT_x, arm.V_WE_x,
                   arm.J_prev)

    def rows(self, index) -> Kinematics:
        """The kinematics at a subset of the knots (slice or indices)."""
        return Kinematics(*(None if value is None else value[index]
                            for value in (getattr(self, f.name)
                                          for f in fields(self))))

    def angular_jacobian(self) -> np.ndarray:
        """``J_w = d w_WT / d qdot`` (N+1, 3, 7)."""
        return self.V_WE_x[:, :3, 7:]
