"""``softcto mpc``: receding-horizon control against a mismatched world.

A thin layer over :mod:`drake_softcto.control.evaluation`. Writes in
``--out``: ``mpc.json`` (update times, overruns, the four modes'
errors, the pad's online estimate with ``mpc.estimate``, the update
times with one core busy with ``--load``, the sweep if asked),
``mpc.png`` (force, path, update times), with ``mpc.estimate``
``mpc_estimate.npz``/``.png`` (its traces),
``trajectory.npz``/``summary.json`` (the offline plan), the rollouts
(``mpc.npz``, ``open_loop.npz``, ``position_only.npz``,
``plan_gains.npz``), with ``--html``
their Meshcat recordings, with ``--sweep`` ``mpc_sweep.png`` (heat maps)
and ``mpc_sweep.md`` (the table).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drake_softcto.cli.main import EXIT_OK, UsageError, command
from drake_softcto.problem.config import PATHS

FILES = ("mpc.json", "mpc.png", "mpc_sweep.png", "mpc_sweep.md", "mpc.npz",
         "open_loop.npz", "position_only.npz", "plan_gains.npz",
         "mpc.html", "open_loop.html", "position_only.html",
         "plan_gains.html", "mpc_estimate.npz", "mpc_estimate.png",
         "trajectory.npz", "summary.json")


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", choices=PATHS, default=None,
                        help="the task (default: task.path)")
    parser.add_argument("--config", type=Path, default=None,
                        help="the planner's config (its belief; the "
                             "welded model, the default)")
    parser.add_argument("--station-config", type=Path, default=None,
                        help="partial config merged over --config for the "
                             "simulated world only (e.g. pad.*)")
    parser.add_argument("--out", type=Path, default=Path("results/mpc"),
                        help="output directory")
    parser.add_argument("--html", action="store_true",
                        help="write the Meshcat recordings as HTML")
    parser.add_argument("--sweep", action="store_true",
                        help="also sweep the world's pad modulus (x0.5 .. "
                             "x1.5) and surface height (-3 .. +3 mm)")
    parser.add_argument("--workers", type=int, default=1,
                        help="processes (or Ray CPUs) for --sweep")
    parser.add_argument("--executor", choices=("local", "ray"),
                        default="local",
                        help="where the sweep's worlds run: here, or as "
                             "Ray tasks (a local Ray instance of "
                             "--workers CPUs, or --address)")
    parser.add_argument("--address", default=None,
                        help="an existing Ray cluster for --executor ray")
    parser.add_argument("--load", action="store_true",
                        help="also run the MPC with another process "
                             "keeping one core busy, and report its update "
                             "times beside the idle ones")


@command("mpc", "MPC in the loop against a world that differs from the "
         "planner's model", _add_arguments)
def run(args: argparse.Namespace) -> int:
    from drake_softcto.cli.plan_command import check_outputs, resolve_config
    from drake_softcto.control import evaluation
    from drake_softcto.control.mpc import RecedingHorizonPlanner
    from drake_softcto.planning import plan
    from drake_softcto.results import read_trajectory, write_json, write_plan

    check_outputs(args.out, args.html)
    if args.workers < 1:
        raise UsageError(f"--workers must be >= 1 (got {args.workers})")
    if (args.executor != "local" or args.address is not None
            or args.workers > 1) and not args.sweep:
        raise UsageError("--workers, --executor and --address apply to "
                         "--sweep")
    if args.executor != "local" or args.address is not None:
        from drake_softcto.benchmarks.executors import check_executor

        # A ValueError: one line and exit 2 (drake_softcto.cli.main).
        check_executor(args.executor, args.address)
    config = resolve_config(args)
    if config.model.kind != "welded":
        raise UsageError("softcto mpc needs model.kind: welded in --config "
                         f"(got {config.model.kind!r})")
    station_text = None
    if args.station_config is not None:
        if not args.station_config.is_file():
            raise UsageError("--station-config: no such file: "
                             f"{args.station_config}")
        station_text = args.station_config.read_text()
    try:
        world = evaluation.world_config(config, station_text)
    except ValueError as error:  # a ConfigError of the world's file
        raise UsageError(f"--station-config {args.station_config}: "
                         f"{error}") from None
    args.out.mkdir(parents=True, exist_ok=True)
    for name in FILES:
        (args.out / name).unlink(missing_ok=True)

    def progress(message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    progress(f"planning '{config.task.path}' offline (welded model, "
             f"{config.model.derivatives})")
    offline = plan(config)
    if offline.status != "converged":
        raise UsageError(f"the offline plan did not converge "
                         f"({offline.status}: {offline.message})")
    write_plan(offline, args.out)
    trajectory = read_trajectory(args.out)
    planner = RecedingHorizonPlanner(config)
    metrics, rollouts, controller = evaluation.compare_modes(
        config, world, trajectory, planner, progress)
    summary = evaluation.mpc_summary(config, controller, metrics)
    summary["world"] = station_text or ""
    for mode, rollout in rollouts.items():
        rollout.save(args.out / f"{mode}.npz")
    from drake_softcto.visualization.figures import (
        mpc_estimate_figure,
        mpc_figure,
        mpc_sweep_figure,
    )

    mpc_figure(rollouts, trajectory, evaluation.update_times(controller),
               controller.period, args.out / "mpc.png",
               f"{config.task.path}: planner's model vs the station's pad",
               settle=config.controller.settle_time)
    if controller.estimator is not None:
        import numpy as np

        traces = evaluation.estimate_traces(controller)
        np.savez(args.out / "mpc_estimate.npz", **traces)
        mpc_estimate_figure(traces, summary["estimate"],
                            args.out / "mpc_estimate.png")
    if args.load:
        from drake_softcto.benchmarks.load import busy_core

        progress("mpc again, one core kept busy by another process")
        with busy_core():
            loaded, loaded_controller = evaluation.run_mpc(config, world,
                                                           planner)
        summary["loaded"] = evaluation.loaded_summary(
            loaded, loaded_controller, trajectory, config)
    if args.sweep:
        summary["sweep"] = evaluation.mismatch_sweep(
            config, trajectory, planner, progress=progress,
            executor=args.executor, workers=args.workers,
            address=args.address)
        summary["sweep_workers"] = {"executor": args.executor,
                                    "workers": args.workers}
        mpc_sweep_figure(summary["sweep"], args.out / "mpc_sweep.png",
                         config.task.desired_normal_force)
        (args.out / "mpc_sweep.md").write_text(evaluation.sweep_table(
            summary["sweep"], config.task.desired_normal_force))
    write_json(args.out / "mpc.json", summary, config)
    if args.html:
        _html(args.out, world, trajectory, rollouts)
    t = summary["update_time_ms"]
    print(f"updates: {summary['updates']}, median {t['median']:.1f} ms, "
          f"p95 {t['p95']:.1f} ms, max {t['max']:.1f} ms, overruns "
          f"{summary['overruns']}, skipped {summary['skipped_updates']}")
    if "loaded" in summary:
        t = summary["loaded"]["update_time_ms"]
        print(f"one core busy: median {t['median']:.1f} ms, p95 "
              f"{t['p95']:.1f} ms, overruns {summary['loaded']['overruns']}")
    for mode, m in metrics.items():
        print(f"{mode:14s} normal-force RMSE {m['normal_force_rmse_N']:.3f} "
              f"N, path RMSE {m['path_rmse_mm']:.3f} mm")
    e = summary.get("estimate")
    if e:
        print(f"pad estimate ({e['mode']}): stiffness x"
              f"{e['stiffness_ratio']:.3f} +/- {e['stiffness_ratio_std']:.3f}"
              f", surface {1e3 * e['surface_offset_m']:+.3f} +/- "
              f"{1e3 * e['surface_offset_std_m']:.3f} mm (world: modulus x"
              f"{e['world_modulus_ratio']:g}, surface "
              f"{1e3 * e['world_surface_offset_m']:+g} mm)")
        law = e.get("world_law")
        if law:
            print(f"the belief's law fitted to the world with its surface "
                  f"known: stiffness x{law['stiffness_ratio']:.3f} "
                  f"({law['samples']} samples)")
    print(f"wrote {args.out}")
    return EXIT_OK


def _html(out: Path, world, trajectory: dict, rollouts: dict) -> None:
    from drake_softcto.paper import layout as L
    from drake_softcto.problem import config as cfg
    from drake_softcto.visualization.meshcat import playback_html

    tool, pad = cfg.tool_parameters(world), cfg.pad_parameters(world)
    x = trajectory["states"]
    for mode, r in rollouts.items():
        m = r.during_plan()
        playback_html(out / f"{mode}.html", tool, pad, r.times[m], r.q[m],
                      trajectory["reference_tip_position"], r.p_WE[m],
                      r.F_W[m], reference_forces=(trajectory["times"],
                                                  x[:, L.F]))
