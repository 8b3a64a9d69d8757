"""Least-squares identification of the pad (paper Sec. V-A).

* :func:`fit_indentation`: the reduced modulus E* from paper Eq. (1),
  ``F = 4/3 E* sqrt(R) d^1.5`` (Johnson Eq. 4.22), on the loading branch
  of cyclic data (the unloading branch is offset by hysteresis, which the
  quasi-static law does not model); ``youngs_modulus_Pa`` is E from E*
  with the configured Poisson ratio (rigid tool). For model selection it
  also fits the Hunt–Crossley elastic part ``F = K d^n`` with n free and,
  when the file has a ``time`` column, the dissipative form
  ``F = d^n (K + lambda dd/dt)`` on both branches.
* :func:`fit_friction`: mu and k_d of paper Eq. (friction_model),
  ``F_fric = mu F_z [1 + (2 nu - 1) 3 d / (10 R)] + k_d v`` (a^2 = R d).

Every fit is ``scipy.optimize.least_squares``: ``loss="linear"`` is plain
least squares; the robust losses (``cauchy`` by default, ``soft_l1``,
``huber``, ...) get their scale ``f_scale`` from the data, 1.4826 times
the median absolute deviation of the residuals (first of a plain fit,
then once more of the robust fit's own). Standard errors are
``sqrt(diag(s^2 (J^T J)^-1))`` with the Jacobian scipy returns (weighted
by the loss) and ``s^2 = 2 cost / (m - p)``. ``r_squared`` is
``1 - SS_res / SS_tot`` over all samples (gross outliers lower it);
``aic`` is ``m ln(SS_res / m) + 2 p`` and ``bic`` ``m ln(SS_res / m) +
p ln m``. The normal law is chosen by BIC: Hertz is the power law with
n = 1.5 and K tied to E*, and AIC's penalty of 2 per parameter let noise
alone pick the free exponent in one seed out of five.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from drake_softcto.contact.hertz import (
    friction_factor,
    indentation_depth,
    youngs_modulus_from_reduced,
)
from drake_softcto.identification.data import IndentationData, SlidingData

ROBUST_LOSSES = ("cauchy", "soft_l1", "huber", "arctan")
LOSSES = ("linear",) + ROBUST_LOSSES


@dataclass
class Fit:
    """One fitted model: parameters, standard errors and fit quality."""

    model: str
    loss: str
    params: dict[str, float]
    std: dict[str, float]
    r_squared: float
    aic: float
    bic: float
    residuals: np.ndarray
    samples: int
    f_scale: float = 1.0
    extra: dict = field(default_factory=dict)

    def summary(self) -> dict:
        return {"model": self.model, "loss": self.loss,
                "params": self.params, "std": self.std,
                "r_squared": self.r_squared, "aic": self.aic,
                "bic": self.bic,
                "samples": self.samples, "f_scale": self.f_scale,
                **self.extra}


def _robust_scale(residuals: np.ndarray) -> float:
    mad = np.median(np.abs(residuals - np.median(residuals)))
    scale = 1.4826 * mad
    return float(scale) if scale > 0.0 else float(
        np.std(residuals) or 1.0)


def _quality(y: np.ndarray, residuals: np.ndarray, p: int
             ) -> tuple[float, float, float]:
    m = y.size
    ss_res = float(np.sum(residuals**2))
    ss_tot = float(np.sum((y - y.mean())**2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0.0 else float("nan")
    fit = m * np.log(max(ss_res, 1e-300) / m)
    return r2, float(fit + 2 * p), float(fit + p * np.log(m))


def _solve(residual, x0: np.ndarray, y: np.ndarray, loss: str,
           names: tuple[str, ...], model: str, bounds=(-np.inf, np.inf),
           x_scale=None) -> Fit:
    if loss not in LOSSES:
        raise ValueError(f"loss must be one of {', '.join(LOSSES)} "
                         f"(got {loss!r})")
    x_scale = np.abs(x0) + 1e-12 if x_scale is None else x_scale
    result = least_squares(residual, x0, bounds=bounds, x_scale=x_scale,
                           method="trf")
    f_scale = 1.0
    if loss != "linear":
        for _ in range(2):
            f_scale = _robust_scale(result.fun)
            result = least_squares(residual, result.x, bounds=bounds,
                                   x_scale=x_scale, loss=loss,
                                   f_scale=f_scale, method="trf")
    m, p = y.size, len(x0)
    J = result.jac
    s2 = 2.0 * result.cost / max(m - p, 1)
    try:
        cov = s2 * np.linalg.inv(J.T @ J)
        std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        std = np.full(p, np.nan)
    residuals = residual(result.x)
    r2, aic, bic = _quality(y, residuals, p)
    return Fit(model, loss, dict(zip(names, map(float, result.x),
                                     strict=True)),
               dict(zip(names, map(float, std), strict=True)), r2, aic, bic,
               residuals, m, f_scale,
               {"status": int(result.status), "message": result.message})


def loading_branch(data: IndentationData) -> np.ndarray:
    """Mask of the samples on a loading branch (depth increasing), in
    contact (depth and force > 0)."""
    d = data.depth
    rate = np.gradient(d) if d.size > 1 else np.zeros_like(d)
    return (rate > 0.0) & (d > 0.0) & (data.normal_force > 0.0)


def fit_indentation(data: IndentationData, radius: float,
                    poisson_ratio: float, loss: str = "cauchy",
                    loading_only: bool = True) -> dict[str, Fit]:
    """Hertz E* and the power law ``K d^n`` (module docstring).

    Returns ``{"hertz": Fit(E*), "power_law": Fit(K, n)}`` and, with a
    time column, ``"hunt_crossley": Fit(K, n, lambda)``; the Hertz fit's
    ``extra`` holds ``youngs_modulus_Pa`` and its std.
    """
    if not (radius > 0.0 and np.isfinite(radius)):
        raise ValueError(f"tool.radius must be > 0 m (got {radius})")
    if not (0.0 <= poisson_ratio < 0.5):
        raise ValueError("material.poisson_ratio must be in [0, 0.5) "
                         f"(got {poisson_ratio})")
    mask = loading_branch(data) if loading_only else (
        (data.depth > 0.0) & (data.normal_force > 0.0))
    if mask.sum() < 5:
        raise ValueError(f"indentation data: only {int(mask.sum())} "
                         "loading samples in contact; at least 5 needed")
    d, F = data.depth[mask], data.normal_force[mask]
    c = 4.0 / 3.0 * np.sqrt(radius)
    E0 = float(np.sum(F * c * d**1.5) / np.sum((c * d**1.5) ** 2))
    hertz = _solve(lambda x: c * x[0] * d**1.5 - F, np.array([E0]), F, loss,
                   ("reduced_modulus_Pa",), "hertz", bounds=(0.0, np.inf))
    E_star, E_star_std = (hertz.params["reduced_modulus_Pa"],
                          hertz.std["reduced_modulus_Pa"])
    factor = float(youngs_modulus_from_reduced(1.0, poisson_ratio))
    hertz.extra["youngs_modulus_Pa"] = E_star * factor
    hertz.extra["youngs_modulus_Pa_std"] = E_star_std * factor
    n0, logK0 = np.polyfit(np.log(d), np.log(F), 1)
    power = _solve(lambda x: x[0] * d ** x[1] - F,
                   np.array([np.exp(logK0), n0]), F, loss,
                   ("normal_stiffness", "normal_exponent"), "power_law",
                   bounds=([0.0, 0.5], [np.inf, 4.0]))
    fits = {"hertz": hertz, "power_law": power}
    if data.time is not None:
        contact = (data.depth > 0.0) & (data.normal_force > 0.0)
        rate = np.gradient(data.depth, data.time)
        dc, Fc, rc = data.depth[contact], data.normal_force[contact], \
            rate[contact]
        K0, n1 = power.params["normal_stiffness"], power.params[
            "normal_exponent"]
        fits["hunt_crossley"] = _solve(
            lambda x: dc ** x[1] * (x[0] + x[2] * rc) - Fc,
            np.array([K0, n1, 0.0]), Fc, loss,
            ("normal_stiffness", "normal_exponent", "normal_damping"),
            "hunt_crossley", bounds=([0.0, 0.5, -np.inf],
                                     [np.inf, 4.0, np.inf]),
            x_scale=np.array([K0, 1.0, 1.0]))
    return fits


def sliding_depth(data: SlidingData, reduced_modulus: float,
                  radius: float) -> np.ndarray:
    """The data's depth column, else Eq. (1) from the normal force."""
    if data.depth is not None:
        return data.depth
    return np.asarray(indentation_depth(data.normal_force, reduced_modulus,
                                        radius), dtype=float)


def fit_friction(data: SlidingData, radius: float, poisson_ratio: float,
                 reduced_modulus: float, loss: str = "cauchy",
                 hertz_radius: float | None = None) -> Fit:
    """mu and k_d of paper Eq. (friction_model) (module docstring);
    ``hertz_radius`` the normal law's (the depth from the force) when it
    is not the tool's (a curved surface)."""
    d = sliding_depth(data, reduced_modulus,
                      radius if hertz_radius is None else hertz_radius)
    X = np.column_stack([
        data.normal_force * np.asarray(friction_factor(d, radius,
                                                       poisson_ratio)),
        data.speed])
    y = data.friction_force
    x0 = np.linalg.lstsq(X, y, rcond=None)[0]
    x0 = np.where(np.abs(x0) > 1e-9, x0, 1e-3)
    return _solve(lambda x: X @ x - y, x0, y, loss,
                  ("friction_coefficient", "damping_Ns_per_m"), "friction",
                  x_scale=np.array([0.5, 10.0]))


def select_normal_model(fits: dict[str, Fit]) -> str:
    """``hertz`` or ``power_law``: the lower BIC on the same samples."""
    return min(("hertz", "power_law"), key=lambda k: fits[k].bic)
