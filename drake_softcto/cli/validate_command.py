"""``softcto validate``: plan (or load a plan), execute it in Drake's
soft-contact station in both controller modes, write metrics, figures and
Meshcat recordings.

Files: for one task, ``DIR/validation.json``, ``DIR/trajectory.npz`` (the
plan), ``DIR/position_wrench.npz`` and ``DIR/position_only.npz`` (the
executed rollouts), ``DIR/validation.png`` (paths; predicted vs simulated
forces; position-only forces) and ``DIR/stiffness_sweep.png``; with
``--html`` also ``planned.html``, ``position_wrench.html``,
``position_only.html``. For several tasks, one such directory per task
under ``DIR`` and the combined figures in ``DIR``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drake_softcto.cli.main import EXIT_OK, UsageError, command
from drake_softcto.problem.config import PATHS


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", choices=PATHS, nargs="+", default=None,
                        help="one or more tasks (default: task.path)")
    parser.add_argument("--config", type=Path, default=None,
                        help="YAML config merged over the defaults")
    parser.add_argument("--plan", type=Path, default=None,
                        help="a plan's trajectory.npz (or its directory) "
                             "instead of planning; one task only")
    parser.add_argument("--out", type=Path,
                        default=Path("results/validation"),
                        help="output directory (default results/validation)")
    parser.add_argument("--html", action="store_true",
                        help="write the Meshcat recordings as HTML")
    parser.add_argument("--no-sweep", action="store_true",
                        help="skip the stiffness sweep")


def _config_for(args: argparse.Namespace, task: str | None):
    from drake_softcto.cli.plan_command import resolve_config

    return resolve_config(argparse.Namespace(config=args.config, task=task))


def _html(out: Path, config, trajectory: dict, rollouts: dict) -> None:
    from drake_softcto.problem import config as cfg
    from drake_softcto.robot import state_layout as L
    from drake_softcto.visualization.meshcat import playback_html

    tool, pad = cfg.tool_parameters(config), cfg.pad_parameters(config)
    x = trajectory["states"]
    p_ref = trajectory["reference_tip_position"]
    playback_html(out / "planned.html", tool, pad, trajectory["times"],
                  x[:, L.Q], p_ref, x[:, L.P_E], x[:, L.F])
    for mode, r in rollouts.items():
        m = r.during_plan()
        playback_html(out / f"{mode}.html", tool, pad, r.times[m], r.q[m],
                      p_ref, r.p_WE[m], r.F_W[m])


def _validate_one(args, task: str | None, out: Path) -> dict:
    import numpy as np

    from drake_softcto.results import read_trajectory, write_json
    from drake_softcto.simulation.validation import validate

    config = _config_for(args, task)
    out.mkdir(parents=True, exist_ok=True)
    if args.plan is not None:
        trajectory = read_trajectory(args.plan)
        if "reference_force" not in trajectory:
            raise UsageError(f"--plan: {args.plan} has no reference arrays")
    else:
        from drake_softcto.planning import plan
        from drake_softcto.results import write_plan

        print(f"planning '{config.task.path}'", file=sys.stderr)
        result = plan(config)
        if not result.converged:
            print(f"warning: the plan did not converge ({result.status}); "
                  "executing it anyway", file=sys.stderr)
        write_plan(result, out)
        trajectory = read_trajectory(out)
    if args.plan is not None:
        np.savez(out / "trajectory.npz", **trajectory)
    report = validate(config, trajectory, config.task.path,
                      sweep=not args.no_sweep,
                      progress=lambda m: print(m, file=sys.stderr))
    for mode, rollout in report.rollouts.items():
        rollout.save(out / f"{mode}.npz")
    write_json(out / "validation.json", report.summary)
    if args.html:
        _html(out, config, trajectory, report.rollouts)
    w = report.summary["modes"]["position_wrench"]
    p = report.summary["modes"]["position_only"]
    print(f"{config.task.path}: normal-force RMSE position+wrench "
          f"{w['normal_force_rmse_N']:.3f} N, position only "
          f"{p['normal_force_rmse_N']:.3f} N "
          f"({report.summary['normal_force_rmse_ratio']:.1f}x); "
          f"prediction RMSE normal {w['prediction_rmse_N']['normal']:.3f} "
          f"N; path RMSE {1e3 * w['path_rmse_m']:.2f} mm")
    return report.summary


@command("validate", "execute plans in Drake's soft-contact simulation",
         _add_arguments)
def run_validate(args: argparse.Namespace) -> int:
    from drake_softcto.visualization.figures import (
        stiffness_sweep_figure,
        validation_figure,
    )

    tasks = args.task or [None]
    if args.plan is not None and len(tasks) > 1:
        raise UsageError("--plan takes one task")
    if len(tasks) == 1:
        dirs = [args.out]
    else:
        dirs = [args.out / t for t in tasks]
    summaries = [_validate_one(args, t, d)
                 for t, d in zip(tasks, dirs, strict=True)]
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"wrote {validation_figure(dirs, args.out / 'validation.png')}")
    if not args.no_sweep:
        sweep = stiffness_sweep_figure(summaries,
                                       args.out / "stiffness_sweep.png")
        print(f"wrote {sweep}")
    print(f"wrote {args.out}")
    return EXIT_OK
