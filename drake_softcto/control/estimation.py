"""Online estimation of the pad: the normal law's stiffness and the
surface height, from the measured normal force and the tip's height.

The planner's normal law is a power law in the depth at rest,
``F = s K d^n`` (Hertz, paper Eq. 1: ``K = 4/3 E* sqrt(R)``, ``n = 3/2``;
Kelvin-Voigt ``n = 1``; Hunt-Crossley its ``K, n``; the dampers are left
out: the estimate is quasi-static, the depth rates of a scan are mm/s),
with ``s`` the stiffness ratio to the planner's belief (1 at the start).
The world's surface is ``dh`` above the belief ``h_b``, so the depth is
``d = h_b + dh - z`` for the measured tip height ``z`` (the tool's lowest
point, ``p_WE`` by forward kinematics of the measured joints, as
:mod:`~drake_softcto.simulation.experiments` measures indentation).
Taking the ``n``-th root makes it linear in two parameters::

    y = (F / K)^(1/n) = a d_b + b,   d_b = h_b - z,
    a = s^(1/n),   b = a dh,

an exponentially weighted least-squares fit of ``theta = [a, b]``
(``stiffness``: ``[a]``, ``dh = 0``) regularized by the belief, in
information form (``Lambda = P^-1``, ``eta = Lambda theta``): before each
sample ``Lambda <- lambda Lambda + (1 - lambda) Lambda_0`` and ``eta <-
lambda eta + (1 - lambda) Lambda_0 theta_0`` with ``lambda = exp(-period
/ T)``, then ``Lambda += phi phi' / sigma_y^2``, ``eta += phi y /
sigma_y^2``, with ``phi = [d_b, 1]`` and the measurement noise
``sigma_y = y sigma_F / (n F)`` (the force's noise through the root).
Old samples weigh ``exp(-age / T)``; the prior ``theta_0 = [1, 0]``,
``Lambda_0 = diag(sigma_a, sigma_b)^-2``, keeps its weight, so that in a
direction the data do not excite (a constant force gives one point of
the law: only ``a d_b + b`` is identified) the estimate returns to the
belief and its covariance to the prior's instead of growing without
bound (the windup of plain recursive least squares with forgetting).
Samples with ``F < min_force`` (out of contact) or a depth rate above
``max_rate`` (the settling's fall into the pad: its dampers and the
arm's inertia are not in the law) are not used. The
estimate is ``s = a^n``, ``dh = b / a``, with standard deviations to
first order in ``P = Lambda^-1``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from drake_softcto.contact.force_model import ContactParameters
from drake_softcto.contact.normal_models import (
    HertzModel,
    HuntCrossleyModel,
    KelvinVoigtModel,
)

#: The estimator's modes (``mpc.estimate``).
MODES = ("off", "stiffness", "stiffness_height")


def power_law(contact: ContactParameters) -> tuple[float, float]:
    """``(K, n)`` of the normal law's elastic part ``F = K d^n``."""
    law = contact.normal_model
    if isinstance(law, HertzModel):
        return (4.0 / 3.0) * law.reduced_modulus * math.sqrt(law.radius), 1.5
    if isinstance(law, KelvinVoigtModel):
        return law.stiffness_coefficient, 1.0
    if isinstance(law, HuntCrossleyModel):
        return law.stiffness_coefficient, law.exponent
    raise ValueError(f"mpc.estimate: no power law for "
                     f"{type(law).__name__} (valid: hertz, kelvin_voigt, "
                     "hunt_crossley)")


def scaled_contact(contact: ContactParameters, stiffness_ratio: float
                   ) -> ContactParameters:
    """``contact`` with its normal law's stiffness times
    ``stiffness_ratio`` (Hertz: ``E*``; Kelvin-Voigt and Hunt-Crossley:
    ``K``; the dampers unchanged)."""
    law = contact.normal_model
    if isinstance(law, HertzModel):
        law = dataclasses.replace(
            law, reduced_modulus=law.reduced_modulus * stiffness_ratio)
    elif isinstance(law, (KelvinVoigtModel, HuntCrossleyModel)):
        law = dataclasses.replace(
            law, stiffness_coefficient=law.stiffness_coefficient
            * stiffness_ratio)
    else:
        power_law(contact)  # the error line
    return dataclasses.replace(contact, normal_model=law)


@dataclass(frozen=True)
class PadEstimate:
    """The estimate: ``stiffness_ratio`` (to the belief), the surface's
    ``surface_offset_m`` above the belief, their standard deviations, and
    the number of samples used."""

    stiffness_ratio: float = 1.0
    surface_offset_m: float = 0.0
    stiffness_ratio_std: float = 0.0
    surface_offset_std_m: float = 0.0
    samples: int = 0

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


class PadEstimator:
    """The filter of the module docstring.

    Args:
        contact: the planner's contact (its normal law is the belief).
        surface_height: the belief ``h_b`` [m].
        mode: ``stiffness`` or ``stiffness_height``.
        period: time between samples [s]; ``time_constant`` T [s].
        force_noise: ``sigma_F`` [N]; ``prior_stiffness`` the prior
            standard deviation of ``s`` (a ratio), ``prior_height`` of
            ``dh`` [m]; ``min_force`` [N]; ``max_rate`` [m/s].
    """

    def __init__(self, contact: ContactParameters, surface_height: float,
                 mode: str, period: float, time_constant: float,
                 force_noise: float, prior_stiffness: float,
                 prior_height: float, min_force: float,
                 max_rate: float = 0.005) -> None:
        if mode not in MODES[1:]:
            raise ValueError(f"mpc.estimate must be one of "
                             f"{', '.join(MODES[1:])} for an estimator "
                             f"(got {mode!r})")
        self.K, self.n = power_law(contact)
        self.h_b = float(surface_height)
        self.mode = mode
        self.forgetting = math.exp(-period / time_constant)
        self.force_noise = float(force_noise)
        self.min_force = float(min_force)
        self.max_rate = float(max_rate)
        sigma_a = prior_stiffness / self.n  # d a = d s / (n s^(1-1/n))
        diag = [sigma_a**2]
        if mode == "stiffness_height":
            diag.append(prior_height**2)  # b = a dh, a = 1 at the prior
        self.P0 = np.diag(diag)
        self.reset()

    def reset(self) -> None:
        self.theta0 = np.zeros(self.P0.shape[0])
        self.theta0[0] = 1.0
        self.info0 = np.linalg.inv(self.P0)
        self.info = self.info0.copy()
        self.eta = self.info0 @ self.theta0
        self.theta = self.theta0.copy()
        self.P = self.P0.copy()
        self.samples = 0

    def update(self, tip_height: float, normal_force: float,
               depth_rate: float = 0.0, normal_z: float = 1.0) -> bool:
        """One sample (tip height ``z`` [m], normal force [N], the depth's
        rate [m/s]); False when it was not used (out of contact, or
        faster than ``max_rate``: the law is quasi-static). On a curved
        surface ``z = h_b + phi - R`` (the tool sphere's distance to the
        belief's surface) and ``normal_z`` the normal's vertical
        component: a surface ``dh`` higher is ``dh N_z`` nearer along
        the normal, ``phi = [d_b, N_z]`` (1 on the plane)."""
        F = float(normal_force)
        if not (F >= self.min_force and math.isfinite(tip_height)
                and abs(depth_rate) <= self.max_rate):
            return False
        lam = self.forgetting
        self.info = lam * self.info + (1.0 - lam) * self.info0
        self.eta = lam * self.eta + (1.0 - lam) * (self.info0 @ self.theta0)
        y = (F / self.K) ** (1.0 / self.n)
        phi = np.array([self.h_b - float(tip_height),
                        float(normal_z)])[:self.P.shape[0]]
        weight = (self.n * F / (y * self.force_noise)) ** 2  # 1 / sigma_y^2
        self.info = self.info + weight * np.outer(phi, phi)
        self.eta = self.eta + weight * y * phi
        self.P = np.linalg.inv(self.info)
        self.theta = self.P @ self.eta
        self.samples += 1
        return True

    def estimate(self) -> PadEstimate:
        a = float(self.theta[0])
        if not a > 0.0:
            # A sign the data cannot give without gross outliers: keep the
            # belief rather than a law that pulls instead of pushing.
            return PadEstimate(samples=self.samples)
        n, P = self.n, self.P
        s = a**n
        s_std = n * a ** (n - 1.0) * math.sqrt(P[0, 0])
        if self.theta.shape[0] == 1:
            return PadEstimate(s, 0.0, s_std, 0.0, self.samples)
        b = float(self.theta[1])
        g = np.array([-b / a**2, 1.0 / a])
        return PadEstimate(s, b / a, s_std, math.sqrt(max(g @ P @ g, 0.0)),
                           self.samples)
