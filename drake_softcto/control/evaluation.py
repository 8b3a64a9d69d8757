"""MPC against open loop and position control, in a world that differs
from the planner's model (``softcto mpc``; a library entry for scripts).

:func:`run_mpc` builds the station of ``world`` (the planner's config
with a partial station config merged over it: pad height, modulus,
friction, ...) with an :class:`~drake_softcto.control.mpc.MpcController`
driving the arm, and simulates the task. :func:`compare_modes` runs, in
the same world, ``mpc``, ``open_loop`` (the offline plan executed as
``softcto validate`` does, position + wrench), ``position_only`` and
``plan_gains`` (the offline plan's torques with its own DDP gains on the
measured state, never re-planned: the MPC's law without its updates), and
measures each with :func:`~drake_softcto.simulation.validation.
rollout_metrics` against the task's reference (the planner's belief of
what it should do). :func:`mismatch_sweep` repeats it over a grid of pad
moduli and surface heights.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_softcto.control.mpc import (
    MpcController,
    MpcPlan,
    RecedingHorizonPlanner,
)
from drake_softcto.problem import config as cfg
from drake_softcto.simulation.execute import (
    ExecutedRollout,
    desired_from_plan,
    execute,
    run_station,
)
from drake_softcto.simulation.station import make_station
from drake_softcto.simulation.validation import rollout_metrics

MODES = ("mpc", "open_loop", "position_only", "plan_gains")


def world_config(config: cfg.Config, station_text: str | None
                 ) -> cfg.Config:
    """The simulated world: ``station_text`` (partial YAML) merged over
    the planner's config."""
    if not station_text:
        return config
    return cfg.load_config(text=station_text, defaults=config)


def plan_with_gains(trajectory: dict) -> MpcPlan:
    """The offline plan (``trajectory.npz`` arrays: the welded model's
    states and inputs, the DDP gains) as one plan over the whole task."""
    return MpcPlan(np.asarray(trajectory["times"], dtype=float),
                   np.asarray(trajectory["model_states"], dtype=float),
                   np.asarray(trajectory["model_inputs"], dtype=float),
                   np.asarray(trajectory["feedback_gains"], dtype=float),
                   "offline", 0, 0.0)


def run_mpc(config: cfg.Config, world: cfg.Config,
            planner: RecedingHorizonPlanner | None = None,
            fixed_plan: MpcPlan | None = None
            ) -> tuple[ExecutedRollout, MpcController]:
    """Simulate the task in ``world`` with the MPC in the loop (with
    ``fixed_plan``: that plan and its gains, no re-planning)."""
    planner = planner or RecedingHorizonPlanner(config)
    settle = config.controller.settle_time
    controller = MpcController(planner, settle, config.task.duration,
                               fixed_plan)
    controller.set_name("mpc")
    station = make_station(world, None, "position_wrench",
                           torque_source=controller)
    rollout = run_station(station, planner.full.x0[:7],
                          settle + config.task.duration, settle, "mpc")
    return rollout, controller


def compare_modes(config: cfg.Config, world: cfg.Config, trajectory: dict,
                  planner: RecedingHorizonPlanner | None = None,
                  progress=None) -> tuple[dict, dict, MpcController]:
    """The three modes in ``world`` (module docstring): ``(metrics per
    mode, rollouts per mode, the MPC controller)``; ``trajectory`` is
    the offline plan's ``trajectory.npz`` arrays."""
    rollouts, metrics = {}, {}
    settle = config.controller.settle_time
    planner = planner or RecedingHorizonPlanner(config)
    sets = planner.full.sets
    for mode in MODES:
        if progress:
            progress(f"{config.task.path}: {mode}")
        if mode == "mpc":
            rollouts[mode], controller = run_mpc(config, world, planner)
        elif mode == "plan_gains":
            if "feedback_gains" not in trajectory:
                continue  # a plan without gains (not the ADMM's)
            rollouts[mode], _ = run_mpc(config, world, planner,
                                        fixed_plan=plan_with_gains(
                                            trajectory))
        else:
            rollouts[mode] = execute(
                world, desired_from_plan(trajectory),
                "position_wrench" if mode == "open_loop" else
                "position_only", settle_time=settle)
        m = rollout_metrics(rollouts[mode], trajectory)
        metrics[mode] = {"normal_force_rmse_N": m["normal_force_rmse_N"],
                         "feasible_normal_force_rmse_N":
                             feasible_force_rmse(rollouts[mode], trajectory,
                                                 config),
                         "path_rmse_mm": 1e3 * m["path_rmse_m"],
                         "max_normal_force_N": m["max_normal_force_N"],
                         "min_normal_force_N": m["min_normal_force_N"],
                         "constraint_violation": closed_loop_violation(
                             rollouts[mode], sets),
                         "simulation_wall_time_s":
                             m["simulation_wall_time_s"]}
        if mode == "mpc":
            metrics[mode].update(controller.record.plan_summary())
    return metrics, rollouts, controller


def controller_sets(config: cfg.Config,
                    planner: RecedingHorizonPlanner | None):
    """The planner's constraint sets (of ``planner`` if given)."""
    if planner is not None:
        return planner.full.sets
    from drake_softcto.problem.welded_ocp import WeldedSoftContactProblem

    return WeldedSoftContactProblem(config).sets


def feasible_force_rmse(rollout: ExecutedRollout, trajectory: dict,
                        config: cfg.Config) -> float:
    """Normal-force RMSE [N] against the reference profile limited to
    the task's ``[min_normal_force, max_normal_force]``: the force a
    feasible plan can follow (a capped profile's uncapped reference
    rewards exceeding the cap)."""
    mask = rollout.during_plan()
    t = rollout.times[mask]
    knots = np.asarray(trajectory["times"], dtype=float)
    F_d = np.interp(t, knots, np.asarray(trajectory["reference_force"])[
        :, 2])
    task = config.task
    F_d = np.clip(F_d, task.min_normal_force, task.max_normal_force)
    e = rollout.F_W[mask, 2] - F_d
    return float(np.sqrt(np.mean(e * e)))


def closed_loop_violation(rollout: ExecutedRollout, sets) -> dict:
    """The largest violation of each set the closed loop can be judged
    on, over the task (natural units): joint positions and velocities
    (rad, rad/s), commanded torques (N m), the normal-force bounds (N);
    the centripetal-friction row needs the path's curvature and is not
    measured here."""
    mask = rollout.during_plan()
    q, v, tau = rollout.q[mask], rollout.v[mask], rollout.tau[mask]
    f = rollout.F_W[mask] @ np.asarray(sets.normal, dtype=float)

    def beyond(values, lower, upper):
        return float(max(np.max(values - upper), np.max(lower - values),
                         0.0)) if values.size else 0.0

    out = {"joint_positions": beyond(q, sets.q_lower, sets.q_upper),
           "effort": beyond(tau, -sets.effort_limit, sets.effort_limit),
           "min_normal_force": beyond(f, sets.min_normal_force, np.inf),
           "max_normal_force": beyond(f, -np.inf, sets.max_normal_force)}
    if sets.v_limit is not None:
        out["joint_velocities"] = beyond(v, -sets.v_limit, sets.v_limit)
    return out


#: The default mismatch grid: pad modulus factors and height offsets [m].
MODULUS_FACTORS = (0.7, 1.0, 1.3)
HEIGHT_OFFSETS = (-0.002, 0.0, 0.002)


def mismatch_sweep(config: cfg.Config, trajectory: dict,
                   planner: RecedingHorizonPlanner | None = None,
                   moduli=MODULUS_FACTORS, heights=HEIGHT_OFFSETS,
                   progress=None) -> list[dict]:
    """RMSE of every mode over a grid of worlds: the pad's hydroelastic
    modulus times each factor, its surface raised by each offset."""
    planner = planner or RecedingHorizonPlanner(config)
    rows = []
    for factor in moduli:
        for offset in heights:
            pad = dataclasses.replace(
                config.pad,
                hydroelastic_modulus=factor * config.pad.hydroelastic_modulus,
                surface_height=config.pad.surface_height + offset)
            world = dataclasses.replace(config, pad=pad)
            if progress:
                progress(f"world: modulus x{factor:g}, surface "
                         f"{1e3 * offset:+g} mm")
            metrics, _, controller = compare_modes(config, world,
                                                   trajectory, planner)
            rows.append({"modulus_factor": factor,
                         "height_offset_mm": 1e3 * offset,
                         "modes": metrics,
                         "update_time_ms": controller.record.summary(
                             controller.period)["update_time_ms"]})
    return rows


def mpc_summary(config: cfg.Config, controller: MpcController,
                metrics: dict) -> dict:
    """The ``mpc.json`` content (without the sweep)."""
    record = controller.record.summary(controller.period)
    return {
        "task": config.task.path,
        "horizon": int(config.mpc.horizon),
        "period_s": float(config.mpc.period),
        "dt_s": float(config.solver.dt),
        "iterations_max": int(config.mpc.iterations),
        "backend": {"model": config.model.kind,
                    "derivatives": config.model.derivatives},
        **record,
        "modes": metrics,
        "normal_force_rmse_ratio_open_loop_over_mpc": (
            metrics["open_loop"]["normal_force_rmse_N"]
            / max(metrics["mpc"]["normal_force_rmse_N"], 1e-12)),
        "normal_force_rmse_ratio_plan_gains_over_mpc": (
            metrics["plan_gains"]["normal_force_rmse_N"]
            / max(metrics["mpc"]["normal_force_rmse_N"], 1e-12)
            if "plan_gains" in metrics else None),
        "desired_normal_force_N": float(config.task.desired_normal_force),
    }


def update_times(controller: MpcController) -> np.ndarray:
    """Station times [s] and compute times [ms] of the updates, (n, 2)."""
    r = controller.record
    return np.column_stack([np.asarray(r.times),
                            1e3 * np.asarray(r.compute_s)])
