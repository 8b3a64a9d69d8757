"""Which normal forces the limits leave for sliding at the task's speed.

While the tool slides at tangential speed ``v`` the pad's friction is
``|F_t| = mu F_n phi + k_d v`` (``phi ~ 1``, :mod:`drake_softcto.
contact.force_model`), and the flange carries it with the tool's weight:
with the wrench force limit ``L`` per component, ``|F_t| <= L`` and
``|m g - F_n| <= L``. So sliding at ``v`` needs

    max(F_min, m g - L)  <=  F_n  <=  min(F_max, (L - k_d v) / mu, m g + L)

(the tool's inertia ignored: it only narrows the window). An empty
window at the reference path's peak speed is evidence that the task as
timed cannot be done inside the limits; the path being a cost, a plan
can still trade tracking for force (slide slower), so this is reported,
not refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRAVITY = 9.81


@dataclass
class SlidingWindow:
    """The normal forces [N] allowed while sliding at ``speed`` [m/s]."""

    low: float
    high: float
    speed: float
    wrench_force_limit: float

    @property
    def empty(self) -> bool:
        return not self.low <= self.high

    def message(self) -> str:
        return (f"constraints.wrench_force_limit {self.wrench_force_limit:g}"
                f" N leaves no sliding normal force at the path's peak "
                f"speed {self.speed:.3g} m/s: it needs {self.low:.3g} N <= "
                f"F_n <= {self.high:.3g} N (friction mu F_n + damping v "
                "and the tool's weight must both stay within the limit)")


def sliding_window(config, reference) -> SlidingWindow:
    """The window of the module docstring for ``config`` and the
    ``reference`` path (its tangential tip speed ``v_WE``)."""
    m = config.material
    limit = float(config.constraints.wrench_force_limit)
    weight = float(config.tool.mass) * GRAVITY
    v = np.asarray(reference.v_WE, dtype=float)
    speed = float(np.max(np.linalg.norm(v[:, :2], axis=1)))
    mu, damping = float(m.friction_coefficient), float(m.damping)
    low = max(float(config.task.min_normal_force), weight - limit)
    high = min(float(config.task.max_normal_force), weight + limit,
               (limit - damping * speed) / mu if mu > 0.0 else np.inf)
    return SlidingWindow(low, float(high), speed, limit)


def infeasibility_evidence(config, reference) -> str | None:
    """The :class:`SlidingWindow` message when the window is empty (the
    evidence that the sets cannot be met at the path's speed), else
    None."""
    window = sliding_window(config, reference)
    return window.message() if window.empty else None
