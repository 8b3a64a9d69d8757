"""Closed-loop validation of a plan: both controller modes, metrics, sweep.

:func:`validate` executes a plan in the station in the two modes of the
paper's results figure ("position + wrench": the plan's feedforward
``W_u`` plus feedback; "position only": feedback alone) and measures,
over plan time [0, T] at the controller rate:

* ``normal_force_rmse_N``: simulated F_z against the desired F_d(t);
* ``path_rmse_m``: the tip's horizontal distance to the desired path
  (the path lies on the surface; depth shows in the force instead);
* ``max_normal_force_N``;
* for "position + wrench", ``prediction_rmse_N``: the planner's predicted
  contact force (its state F, linear between knots) against the simulated
  one, split into ``normal`` (pad normal z), ``tangential`` (along the
  desired horizontal tip velocity) and ``lateral`` (horizontal, normal to
  it) components, plus ``total`` (vector norm);
* ``stiffness_sweep``: both modes' force RMSE at several translational
  stiffnesses (``controller.stiffness_sweep``), so the comparison does not
  rest on one gain.

The simulation never imports a solver: it executes trajectories.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from drake_softcto.problem import config as cfg
from drake_softcto.robot import state_layout as L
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


def _interp(times: np.ndarray, knot_times: np.ndarray,
            values: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(times, knot_times, values[:, j])
                            for j in range(values.shape[1])])


def _directions(v_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal unit tangents along ``v_W`` (kept through stops) and
    their horizontal normals."""
    t_hat = np.zeros_like(v_W)
    last = np.array([1.0, 0.0, 0.0])
    for i, v in enumerate(v_W):
        h = np.array([v[0], v[1], 0.0])
        n = np.linalg.norm(h)
        if n > 1e-6:
            last = h / n
        t_hat[i] = last
    lateral = np.cross(np.array([0.0, 0.0, 1.0]), t_hat)
    return t_hat, lateral


def _rmse(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(e)))) if e.size else float("nan")


def rollout_metrics(rollout: ExecutedRollout, trajectory: dict) -> dict:
    """Force and path errors of one executed rollout (module docstring)."""
    mask = rollout.during_plan()
    t = rollout.times[mask]
    knots = np.asarray(trajectory["times"], dtype=float)
    F = rollout.F_W[mask]
    F_d = _interp(t, knots, np.asarray(trajectory["reference_force"]))
    p_d = _interp(t, knots, np.asarray(trajectory["reference_tip_position"]))
    path_error = np.linalg.norm(rollout.p_WE[mask, :2] - p_d[:, :2], axis=1)
    metrics = {
        "normal_force_rmse_N": _rmse(F[:, 2] - F_d[:, 2]),
        "path_rmse_m": _rmse(path_error),
        "max_path_error_m": float(path_error.max()),
        "max_normal_force_N": float(F[:, 2].max()),
        "min_normal_force_N": float(F[:, 2].min()),
        "mean_normal_force_N": float(F[:, 2].mean()),
        "translational_stiffness": rollout.translational_stiffness,
        "simulation_wall_time_s": rollout.wall_time,
    }
    if rollout.mode == "position_wrench":
        states = np.asarray(trajectory["states"])
        F_plan = _interp(t, knots, states[:, L.F])
        v_plan = _interp(t, knots, states[:, L.V_E])
        t_hat, lateral = _directions(v_plan)
        e = F - F_plan
        metrics["prediction_rmse_N"] = {
            "normal": _rmse(e[:, 2]),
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
        "desired_normal_force_N": float(np.max(np.asarray(
            trajectory["reference_force"])[:, 2])),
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
