"""From data to an identified material: the fits, the model choice, the
partial config the planner and the validation accept, and fit figures.

:func:`identify` runs :func:`~.fits.fit_indentation` and
:func:`~.fits.fit_friction` (robust; the plain fit is kept for
comparison), chooses the normal law by BIC (Hertz, paper Eq. 1, against
Hunt–Crossley's elastic part ``K d^n``), and returns
:class:`Identification`, whose ``summary`` is ``identification.json`` and
whose ``partial_config`` is ``identified.yaml``: the ``material.*`` keys,
with ``contact_model: hunt_crossley`` and its ``normal_stiffness`` /
``normal_exponent`` when model selection prefers it (its damping left at
0: the dissipative fit of a position-controlled indentation also holds the
controller's dynamics, so it is reported, not used).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from drake_softcto.contact.hertz import friction_factor  # noqa: E402
from drake_softcto.identification.data import (  # noqa: E402
    IndentationData,
    SlidingData,
)
from drake_softcto.identification.fits import (  # noqa: E402
    Fit,
    fit_friction,
    fit_indentation,
    loading_branch,
    select_normal_model,
    sliding_depth,
)
from drake_softcto.problem import config as cfg  # noqa: E402


@dataclass
class Identification:
    summary: dict
    partial_config: dict
    indentation_fits: dict[str, Fit] | None
    friction_fits: dict[str, Fit] | None
    #: E* behind the friction fit's depths (identified, else configured).
    reduced_modulus: float


def identify(config: cfg.Config, indentation: IndentationData | None,
             sliding: SlidingData | None, loss: str = "cauchy"
             ) -> Identification:
    """Fit what the data allow (module docstring); at least one data set."""
    if indentation is None and sliding is None:
        raise ValueError("identify needs indentation data, sliding data or "
                         "both")
    nu, R = config.material.poisson_ratio, config.tool.radius
    R_h = cfg.hertz_radius(config)  # the relative radius on a curved pad
    summary: dict = {"poisson_ratio": nu, "tool_radius_m": R,
                     "hertz_radius_m": R_h, "loss": loss}
    material: dict = {}
    ind = fri = None
    E_star = cfg.material_parameters(config).reduced_modulus
    if indentation is not None:
        ind = fit_indentation(indentation, R_h, nu, loss)
        plain = fit_indentation(indentation, R_h, nu, "linear")
        hertz = ind["hertz"]
        E_star = hertz.params["reduced_modulus_Pa"]
        chosen = select_normal_model(ind)
        summary.update({
            "reduced_modulus_Pa": E_star,
            "reduced_modulus_Pa_std": hertz.std["reduced_modulus_Pa"],
            "youngs_modulus_Pa": hertz.extra["youngs_modulus_Pa"],
            "youngs_modulus_Pa_std": hertz.extra["youngs_modulus_Pa_std"],
            "r_squared_indentation": hertz.r_squared,
            "r_squared_indentation_power_law": ind["power_law"].r_squared,
            "normal_exponent": ind["power_law"].params["normal_exponent"],
            "youngs_modulus_Pa_plain": plain["hertz"].extra[
                "youngs_modulus_Pa"],
            "normal_fit": chosen,
            "normal_models": {k: f.summary() for k, f in ind.items()},
        })
        material["youngs_modulus"] = hertz.extra["youngs_modulus_Pa"]
        if chosen == "power_law":
            p = ind["power_law"].params
            material.update({"contact_model": "hunt_crossley",
                             "normal_stiffness": p["normal_stiffness"],
                             "normal_exponent": p["normal_exponent"],
                             "normal_damping": 0.0})
        else:
            material["contact_model"] = "hertz"
        # One name for the chosen law: the config's (material.
        # contact_model); the fit's own name is normal_fit.
        summary["contact_model"] = material["contact_model"]
    if sliding is not None:
        robust = fit_friction(sliding, R, nu, E_star, loss, R_h)
        plain = fit_friction(sliding, R, nu, E_star, "linear", R_h)
        fri = {"robust": robust, "plain": plain}
        p, s = robust.params, robust.std
        summary.update({
            "friction_coefficient": p["friction_coefficient"],
            "friction_coefficient_std": s["friction_coefficient"],
            "damping_Ns_per_m": p["damping_Ns_per_m"],
            "damping_Ns_per_m_std": s["damping_Ns_per_m"],
            "r_squared_friction": robust.r_squared,
            "friction_plain": plain.summary(),
            "friction_depth_source": ("data" if sliding.depth is not None
                                      else "Eq. (1) from the normal force"),
        })
        material["friction_coefficient"] = p["friction_coefficient"]
        if p["damping_Ns_per_m"] >= 0.0:
            material["damping"] = p["damping_Ns_per_m"]
        else:
            summary["warning"] = (
                f"identified damping {p['damping_Ns_per_m']:.4g} Ns/m is "
                "negative (not physical); material.damping left unchanged")
    summary["partial_config"] = {"material": material}
    return Identification(summary, {"material": material}, ind, fri,
                          E_star)


def partial_config_yaml(partial: dict) -> str:
    """YAML text of the partial config (loadable by ``--config``)."""
    lines = ["# Identified by softcto identify; merge over the defaults.",
             "material:"]
    for key, value in partial["material"].items():
        text = value if isinstance(value, str) else f"{float(value):.9g}"
        lines.append(f"  {key}: {text}")
    return "\n".join(lines) + "\n"


def indentation_figure(data: IndentationData, fits: dict[str, Fit],
                       radius: float, path: str | Path) -> Path:
    """Force vs depth: data (loading branch marked) and the fitted laws."""
    fig, ax = plt.subplots(figsize=(6, 4))
    load = loading_branch(data)
    ax.plot(1e3 * data.depth[~load], data.normal_force[~load], ".",
            color="0.6", ms=2, label="unloading / out of contact")
    ax.plot(1e3 * data.depth[load], data.normal_force[load], ".", color="C0",
            ms=2, label="loading (fitted)")
    d = np.linspace(0.0, max(data.depth.max(), 1e-6), 200)
    h = fits["hertz"]
    E_star = h.params["reduced_modulus_Pa"]
    ax.plot(1e3 * d, 4.0 / 3.0 * np.sqrt(radius) * E_star * d**1.5, "C1",
            label=f"Hertz, E* = {E_star / 1e3:.1f} kPa "
                  f"(R² {h.r_squared:.3f})")
    p = fits["power_law"].params
    ax.plot(1e3 * d, p["normal_stiffness"] * d ** p["normal_exponent"], "C2",
            label=f"K d^n, n = {p['normal_exponent']:.2f} "
                  f"(R² {fits['power_law'].r_squared:.3f})")
    ax.set_xlabel("depth d [mm]")
    ax.set_ylabel("normal force F_z [N]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def friction_figure(data: SlidingData, fit: Fit, config: cfg.Config,
                    reduced: float, path: str | Path) -> Path:
    """The paper's friction identification figure: data and the fitted
    surface over (speed, normal force)."""
    nu, R = config.material.poisson_ratio, config.tool.radius
    fig = plt.figure(figsize=(7, 5))
    ax = fig.add_subplot(projection="3d")
    ax.scatter(data.speed, data.normal_force, data.friction_force, s=4,
               color="C0", label="data")
    v = np.linspace(0.0, data.speed.max(), 20)
    F = np.linspace(max(data.normal_force.min(), 1e-3),
                    data.normal_force.max(), 20)
    V, FZ = np.meshgrid(v, F)
    d = sliding_depth(SlidingData(V.ravel(), FZ.ravel(), FZ.ravel()),
                      reduced, cfg.hertz_radius(config)).reshape(V.shape)
    mu, kd = (fit.params["friction_coefficient"],
              fit.params["damping_Ns_per_m"])
    surface = mu * FZ * np.asarray(friction_factor(d, R, nu)) + kd * V
    ax.plot_surface(V, FZ, surface, alpha=0.4, color="C1")
    ax.set_xlabel("speed [m/s]")
    ax.set_ylabel("normal force [N]")
    ax.set_zlabel("friction force [N]")
    ax.set_title(f"mu = {mu:.4f}, k_d = {kd:.3f} Ns/m, "
                 f"R² = {fit.r_squared:.3f} ({fit.loss})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
