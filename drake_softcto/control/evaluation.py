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
from drake_softcto.results import along, knot_values, reference_normals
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
                             rollouts[mode], sets, trajectory),
                         "simulation_wall_time_s":
                             m["simulation_wall_time_s"]}
        if mode == "mpc":
            metrics[mode].update(controller.record.plan_summary())
            if controller.offsets:  # mpc.force_offset: the integral
                d = np.array([row[1] for row in controller.offsets])
                metrics[mode]["force_offset"] = {
                    "time_constant_s": controller.offset_time_constant,
                    "error": config.mpc.force_offset_error,
                    "final_N": float(d[-1]),
                    "range_N": [float(d.min()), float(d.max())]}
            if controller.estimator is not None:
                metrics[mode]["estimate"] = estimate_summary(
                    controller, config, world)
    return metrics, rollouts, controller


def estimate_traces(controller: MpcController) -> dict:
    """The estimator's samples as arrays: station ``times`` [s],
    ``stiffness_ratio``, ``surface_offset_m``, their ``*_std``, and
    ``samples`` (the samples used so far)."""
    e = controller.estimates
    out = {"times": np.array([row[0] for row in e], dtype=float)}
    for name in ("stiffness_ratio", "surface_offset_m",
                 "stiffness_ratio_std", "surface_offset_std_m", "samples"):
        out[name] = np.array([getattr(row[1], name) for row in e],
                             dtype=float)
    for i, name in ((2, "tip_height_m"), (3, "normal_force_N"),
                    (4, "depth_rate_m_s"), (5, "normal_z")):
        out[name] = np.array([row[i] for row in e], dtype=float)
    return out


def tip_height_check(controller: MpcController, config: cfg.Config,
                     band: float = 0.1) -> dict | None:
    """The final estimate's tip height at the desired force against the
    measured one: the mean tip height of the samples within ``band`` [N]
    of ``F_d`` (quasi-static, last half of the run), and the height
    where the estimated law ``s K (h + dh - z)^n`` gives ``F_d``. This
    is what the plan needs from the estimate, whatever the law's form
    (the station's pad is not the planner's law: a stiffness ratio has
    no "true" value to compare with)."""
    est = controller.estimator
    if est is None or not controller.estimates:
        return None
    tr = estimate_traces(controller)
    F_d = float(config.task.desired_normal_force)
    late = tr["times"] >= 0.5 * tr["times"][-1]
    near = (late & (np.abs(tr["normal_force_N"] - F_d) <= band)
            & (np.abs(tr["depth_rate_m_s"]) <= est.max_rate))
    if not np.any(near):
        return None
    e = controller.estimates[-1][1]
    depth = (F_d / (e.stiffness_ratio * est.K)) ** (1.0 / est.n)
    predicted = est.h_b + e.surface_offset_m - depth
    measured = float(np.mean(tr["tip_height_m"][near]))
    return {"desired_force_N": F_d, "samples": int(np.sum(near)),
            "measured_tip_height_m": measured,
            "estimated_tip_height_m": float(predicted),
            "error_m": float(predicted - measured)}


def world_law_fit(controller: MpcController, surface_offset: float,
                  until: float | None = None) -> dict | None:
    """The stiffness the estimate should find: the belief's law ``s K
    d^n`` fitted (least squares in ``y = (F / K)^(1/n) = s^(1/n) d``) to
    the samples the estimator used (in contact, below its depth rate),
    with the depth measured from the simulated world's surface
    (``surface_offset`` [m] above the belief, along the normal), up to
    station time ``until``. The planner's law is not the station's (the
    identified one is fitted to an indentation over 0-6 mm): this ratio,
    not the world's modulus ratio, is the estimate's true value, for the
    law's shape at the depths the task presses to."""
    est = controller.estimator
    if est is None or not controller.estimates:
        return None
    tr = estimate_traces(controller)
    used = ((tr["normal_force_N"] >= est.min_force)
            & (np.abs(tr["depth_rate_m_s"]) <= est.max_rate)
            & np.isfinite(tr["tip_height_m"]))
    if until is not None:
        used &= tr["times"] <= until + 1e-9
    if np.count_nonzero(used) < 2:
        return None
    y = (tr["normal_force_N"][used] / est.K) ** (1.0 / est.n)
    d = (est.h_b - tr["tip_height_m"][used]
         + surface_offset * tr["normal_z"][used])
    a = float(np.dot(y, d) / np.dot(d, d))
    return {"stiffness_ratio": a**est.n,
            "samples": int(np.count_nonzero(used)),
            "rms_residual_m": float(np.sqrt(np.mean((y - a * d) ** 2))),
            "depth_range_m": [float(d.min()), float(d.max())]}


def estimate_summary(controller: MpcController, config: cfg.Config,
                     world: cfg.Config, after: float = 1.0) -> dict:
    """``mpc.json``'s ``estimate``: the final values and ``after`` seconds
    after the first sample in contact, beside the simulated world's pad
    relative to the planner's config (``world_modulus_ratio``: the
    station's hydroelastic modulus over the config's; the planner's law
    is not the station's, so a stiffness ratio of 1 means "as stiff as
    the law believed", not the same modulus; ``world_surface_offset_m``)."""
    tr = estimate_traces(controller)
    final = controller.estimates[-1][1].as_dict() if controller.estimates \
        else None
    used = np.flatnonzero(tr["samples"] > 0)
    early = None
    if used.size:
        t1 = tr["times"][used[0]] + after
        k = int(np.searchsorted(tr["times"], t1 - 1e-9))
        if k < tr["times"].size:
            early = controller.estimates[k][1].as_dict()
            early["time_s"] = float(tr["times"][k])
    offset = float(cfg.surface_of(world).top[2]
                   - cfg.surface_of(config).top[2])
    return {
        "mode": config.mpc.estimate,
        **(final or {}),
        f"after_{after:g}s_of_contact": early,
        "tip_height_at_desired_force": tip_height_check(controller, config),
        "world_modulus_ratio": float(world.pad.hydroelastic_modulus
                                     / config.pad.hydroelastic_modulus),
        "world_surface_offset_m": offset,
        # The belief's law fitted to the world with its surface known:
        # over the run, and over the samples up to the early estimate.
        "world_law": world_law_fit(controller, offset),
        f"world_law_after_{after:g}s_of_contact": (
            None if early is None else world_law_fit(
                controller, offset, early["time_s"])),
    }


def controller_sets(config: cfg.Config,
                    planner: RecedingHorizonPlanner | None):
    """The planner's constraint sets (of ``planner`` if given)."""
    if planner is not None:
        return planner.full.sets
    from drake_softcto.welded.problem import WeldedSoftContactProblem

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
    N = reference_normals(trajectory, t)
    F_d = along(knot_values(t, knots, np.asarray(
        trajectory["reference_force"])), N)
    task = config.task
    F_d = np.clip(F_d, task.min_normal_force, task.max_normal_force)
    e = along(rollout.F_W[mask], N) - F_d
    return float(np.sqrt(np.mean(e * e)))


def closed_loop_violation(rollout: ExecutedRollout, sets,
                          trajectory: dict | None = None) -> dict:
    """The largest violation of each set the closed loop can be judged
    on, over the task (natural units): joint positions and velocities
    (rad, rad/s), commanded torques (N m), the normal-force bounds (N;
    on a curved surface along ``trajectory``'s path normal); the
    centripetal-friction row needs the path's curvature and is not
    measured here."""
    mask = rollout.during_plan()
    q, v, tau = rollout.q[mask], rollout.v[mask], rollout.tau[mask]
    if np.ndim(sets.normal) == 1:
        f = rollout.F_W[mask] @ np.asarray(sets.normal, dtype=float)
    else:
        f = along(rollout.F_W[mask],
                  reference_normals(trajectory, rollout.times[mask]))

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
MODULUS_FACTORS = (0.5, 0.7, 1.0, 1.3, 1.5)
HEIGHT_OFFSETS = (-0.003, -0.002, -0.001, 0.0, 0.001, 0.002, 0.003)

#: This process's planners by config (:func:`sweep_cell`): a worker
#: builds its plant and problem once and reuses them across cells.
_PLANNERS: dict = {}


def sweep_cell(config: cfg.Config, trajectory: dict, factor: float,
               offset: float,
               planner: RecedingHorizonPlanner | None = None) -> dict:
    """One cell of :func:`mismatch_sweep`: every mode in the world whose
    pad modulus is ``factor`` times the config's and whose surface is
    ``offset`` [m] higher."""
    if planner is None:
        key = cfg.config_to_yaml(config)
        planner = _PLANNERS.get(key)
        if planner is None:
            planner = _PLANNERS[key] = RecedingHorizonPlanner(config)
    pad = dataclasses.replace(
        config.pad,
        hydroelastic_modulus=factor * config.pad.hydroelastic_modulus,
        surface_height=config.pad.surface_height + offset)
    world = dataclasses.replace(config, pad=pad)
    if config.surface.center is not None:  # a curved surface's own centre
        c = list(config.surface.center)
        world = dataclasses.replace(world, surface=dataclasses.replace(
            config.surface, center=[c[0], c[1], c[2] + offset]))
    metrics, _, controller = compare_modes(config, world, trajectory,
                                           planner)
    return {"modulus_factor": factor, "height_offset_mm": 1e3 * offset,
            "modes": metrics,
            "update_time_ms": controller.record.summary(
                controller.period)["update_time_ms"]}


def mismatch_sweep(config: cfg.Config, trajectory: dict,
                   planner: RecedingHorizonPlanner | None = None,
                   moduli=MODULUS_FACTORS, heights=HEIGHT_OFFSETS,
                   progress=None, executor: str = "local",
                   workers: int = 1, address: str | None = None
                   ) -> list[dict]:
    """Every mode over a grid of worlds (:func:`sweep_cell`), in grid
    order. One local worker runs the cells here with ``planner``; more,
    or ``executor: ray``, run them through :func:`~drake_softcto.
    benchmarks.executors.run_unordered` (then the update times are those
    of a machine running ``workers`` cells at once)."""
    cells = [(factor, offset) for factor in moduli for offset in heights]
    rows: list = [None] * len(cells)
    if executor == "local" and workers <= 1:
        planner = planner or RecedingHorizonPlanner(config)
        for i, (factor, offset) in enumerate(cells):
            if progress:
                progress(f"world {i + 1}/{len(cells)}: modulus x{factor:g}"
                         f", surface {1e3 * offset:+g} mm")
            rows[i] = sweep_cell(config, trajectory, factor, offset,
                                 planner)
        return rows
    from drake_softcto.benchmarks.executors import run_unordered

    arguments = [(config, trajectory, f, o) for f, o in cells]
    for done, (i, row) in enumerate(run_unordered(
            sweep_cell, arguments, executor, workers, address)):
        rows[i] = row
        if progress:
            f, o = cells[i]
            progress(f"world {done + 1}/{len(cells)} done: modulus "
                     f"x{f:g}, surface {1e3 * o:+g} mm")
    return rows


def sweep_table(rows: list[dict], desired_force: float) -> str:
    """The sweep as a Markdown table: normal-force RMSE in % of
    ``desired_force`` per mode, one row per world."""
    modes = [m for m in MODES if any(m in r["modes"] for r in rows)]
    lines = ["| modulus | surface [mm] | " + " | ".join(modes) + " |",
             "|---|---|" + "---|" * len(modes)]
    for r in rows:
        rmse = {m: v["normal_force_rmse_N"] for m, v in r["modes"].items()}
        cells = [f"{100.0 * rmse[m] / desired_force:.1f}" if m in rmse
                 else "" for m in modes]
        lines.append(f"| {r['modulus_factor']:g} | "
                     f"{r['height_offset_mm']:+g} | " + " | ".join(cells)
                     + " |")
    return "\n".join(lines) + "\n"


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
        "estimate": metrics["mpc"].get("estimate"),
    }


def loaded_summary(rollout: ExecutedRollout, controller: MpcController,
                   trajectory: dict, config: cfg.Config) -> dict:
    """``mpc.json``'s ``loaded``: the MPC run again with one core busy
    (:func:`~drake_softcto.benchmarks.load.busy_core`): its update times,
    overruns and force RMSE."""
    record = controller.record.summary(controller.period)
    m = rollout_metrics(rollout, trajectory)
    return {"load": "one other process at 100 % of a core",
            "update_time_ms": record["update_time_ms"],
            "overruns": record["overruns"],
            "skipped_updates": record["skipped_updates"],
            "normal_force_rmse_N": m["normal_force_rmse_N"],
            "feasible_normal_force_rmse_N": feasible_force_rmse(
                rollout, trajectory, config)}


def update_times(controller: MpcController) -> np.ndarray:
    """Station times [s] and compute times [ms] of the updates, (n, 2)."""
    r = controller.record
    return np.column_stack([np.asarray(r.times),
                            1e3 * np.asarray(r.compute_s)])
