"""Closed-loop validation of a plan: both controller modes, metrics, sweep.

:func:`validate` executes a plan in the station in the two modes of the
paper's results figure ("position + wrench": the plan's feedforward
``W_u`` plus feedback; "position only": feedback alone) and measures,
over plan time [0, T] at the controller rate:

* ``normal_force_rmse_N``: simulated F_z against the desired F_d(t)
  (on a curved surface the components along the path's normal,
  ``reference_normal``);
* ``path_rmse_m``: the tip's distance to the desired path along the
  surface (horizontal on the plane; the path lies on the surface, depth
  shows in the force instead);
* ``max_normal_force_N``;
* for "position + wrench", ``prediction_rmse_N``: the planner's predicted
  contact force (its state F, linear between knots) against the simulated
  one, split into ``normal`` (the surface's normal), ``tangential``
  (along the planned tip velocity in the tangent plane) and ``lateral``
  (in the tangent plane, normal to it) components, plus ``total`` (vector norm);
* ``stiffness_sweep``: both modes' force RMSE at several translational
  stiffnesses (``controller.stiffness_sweep``), so the comparison does not
  rest on one gain.

The simulation never imports a solver: it executes trajectories.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from drake_softcto.paper import layout as L
from drake_softcto.problem import config as cfg
from drake_softcto.results import along, knot_values, reference_normals
from drake_softcto.simulation.execute import (
    ExecutedRollout,
    desired_from_plan,
    execute,
)
from drake_softcto.simulation.station import MODES


@dataclass
class Validation:
    """What :func:`validate` measured (``summary`` is validation.json)."""

    task: str
    summary: dict
    rollouts: dict[str, ExecutedRollout]
    sweep: list[dict] = field(default_factory=list)


def _directions(v_W: np.ndarray, N: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangents along ``v_W``'s part normal to ``N`` (kept through
    stops) and their normals in the tangent plane, ``N x t``."""
    t_hat = np.zeros_like(v_W)
    last = np.array([1.0, 0.0, 0.0])
    for i, v in enumerate(v_W):
        h = v - (v @ N[i]) * N[i]
        n = np.linalg.norm(h)
        if n > 1e-6:
            last = h / n
        t_hat[i] = last
    lateral = np.cross(N, t_hat)
    return t_hat, lateral


def _rmse(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(e)))) if e.size else float("nan")


def rollout_metrics(rollout: ExecutedRollout, trajectory: dict) -> dict:
    """Force and path errors of one executed rollout (module docstring)."""
    mask = rollout.during_plan()
    t = rollout.times[mask]
    knots = np.asarray(trajectory["times"], dtype=float)
    F = rollout.F_W[mask]
    F_d = knot_values(t, knots, np.asarray(trajectory["reference_force"]))
    p_d = knot_values(t, knots,
                      np.asarray(trajectory["reference_tip_position"]))
    N = reference_normals(trajectory, t)
    e_p = rollout.p_WE[mask] - p_d
    path_error = np.linalg.norm(e_p - along(e_p, N)[:, None] * N, axis=1)
    F_n = along(F, N)
    metrics = {
        "normal_force_rmse_N": _rmse(F_n - along(F_d, N)),
        "path_rmse_m": _rmse(path_error),
        "max_path_error_m": float(path_error.max()),
        "max_normal_force_N": float(F_n.max()),
        "min_normal_force_N": float(F_n.min()),
        "mean_normal_force_N": float(F_n.mean()),
        "translational_stiffness": rollout.translational_stiffness,
        "simulation_wall_time_s": rollout.wall_time,
    }
    if rollout.mode == "position_wrench":
        states = np.asarray(trajectory["states"])
        F_plan = knot_values(t, knots, states[:, L.F])
        v_plan = knot_values(t, knots, states[:, L.V_E])
        t_hat, lateral = _directions(v_plan, N)
        e = F - F_plan
        metrics["prediction_rmse_N"] = {
            "normal": _rmse(along(e, N)),
            "tangential": _rmse(np.sum(e * t_hat, axis=1)),
            "lateral": _rmse(np.sum(e * lateral, axis=1)),
            "total": float(np.sqrt(np.mean(np.sum(e * e, axis=1)))),
        }
    return metrics


def validate(config: cfg.Config, trajectory: dict, task: str,
             sweep: bool = True, progress=None) -> Validation:
    """Execute ``trajectory`` (a plan's arrays) in both modes (module
    docstring). ``progress(message)`` is called before each run."""
    desired = desired_from_plan(trajectory)
    settle = config.controller.settle_time
    rollouts, modes = {}, {}
    for mode in MODES:
        if progress:
            progress(f"{task}: executing {mode} at K = "
                     f"{config.controller.translational_stiffness:g} N/m")
        rollouts[mode] = execute(config, desired, mode, settle_time=settle)
        modes[mode] = rollout_metrics(rollouts[mode], trajectory)
    summary = {
        "task": task,
        "desired_normal_force_N": float(np.max(along(
            np.asarray(trajectory["reference_force"]), reference_normals(
                trajectory, np.asarray(trajectory["times"], dtype=float))))),
        "modes": modes,
        "normal_force_rmse_ratio": (
            modes["position_only"]["normal_force_rmse_N"]
            / max(modes["position_wrench"]["normal_force_rmse_N"], 1e-12)),
    }
    rows = []
    if sweep:
        for k in config.controller.stiffness_sweep:
            row = {"translational_stiffness": float(k)}
            for mode in MODES:
                if progress:
                    progress(f"{task}: sweep {mode} at K = {k:g} N/m")
                r = execute(config, desired, mode, translational_stiffness=k,
                            settle_time=settle)
                m = rollout_metrics(r, trajectory)
                row[mode] = {"normal_force_rmse_N": m["normal_force_rmse_N"],
                             "path_rmse_m": m["path_rmse_m"]}
            rows.append(row)
        summary["stiffness_sweep"] = rows
    return Validation(task, summary, rollouts, rows)
