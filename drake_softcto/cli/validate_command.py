"""``softcto validate``: plan (or load a plan), execute it in Drake's
soft-contact station in both controller modes, write metrics, figures and
Meshcat recordings.

Files, one layout for one task or several: per task ``DIR/TASK/``
with ``validation.json``, ``trajectory.npz`` (the plan; with its
``summary.json`` when planned here), ``position_wrench.npz`` and
``position_only.npz`` (the executed rollouts) and, with ``--html``,
``position_wrench.html``, ``position_only.html`` and (when planned here)
``plan.html``; in ``DIR``: ``validation.json`` (every task's summary),
``validation.png`` (paths; predicted vs simulated forces; position-only
forces) and ``stiffness_sweep.png``. Files of an earlier run that this
command writes are removed from ``DIR`` first, so nothing stale can be
taken for the new result.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drake_softcto.cli.main import EXIT_OK, UsageError, command
from drake_softcto.problem.config import PATHS

#: What the command writes in DIR and in each DIR/TASK (removed first).
TOP_FILES = ("validation.json", "validation.png", "stiffness_sweep.png")
TASK_FILES = ("validation.json", "trajectory.npz", "summary.json",
              "position_wrench.npz", "position_only.npz", "plan.html",
              "planned.html", "position_wrench.html", "position_only.html",
              "path.png", "forces.png", "convergence.png", "joints.png",
              "joints_position_wrench.png", "joints_position_only.png")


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
                        help="output directory")
    parser.add_argument("--html", action="store_true",
                        help="write the Meshcat recordings as HTML")
    parser.add_argument("--no-sweep", action="store_true",
                        help="skip the stiffness sweep")


def _config_for(args: argparse.Namespace, task: str | None):
    from drake_softcto.cli.plan_command import resolve_config

    return resolve_config(argparse.Namespace(config=args.config, task=task))


def _html(out: Path, config, trajectory: dict, rollouts: dict,
          with_plan: bool) -> None:
    from drake_softcto.paper import layout as L
    from drake_softcto.problem import config as cfg
    from drake_softcto.visualization.meshcat import playback_html

    tool, pad = cfg.tool_parameters(config), cfg.pad_parameters(config)
    x = trajectory["states"]
    p_ref = trajectory["reference_tip_position"]
    if with_plan:  # a loaded plan has its own plan.html (softcto plan)
        playback_html(out / "plan.html", tool, pad, trajectory["times"],
                      x[:, L.Q], p_ref, x[:, L.P_E], x[:, L.F])
    for mode, r in rollouts.items():
        m = r.during_plan()
        playback_html(out / f"{mode}.html", tool, pad, r.times[m], r.q[m],
                      p_ref, r.p_WE[m], r.F_W[m],
                      reference_forces=(trajectory["times"], x[:, L.F]))


def _plan_task(path: Path, trajectory: dict, task: str | None) -> str:
    """The task of a loaded plan, checked against ``--task``."""
    saved = trajectory.get("task")
    saved = str(saved) if saved is not None else None
    if task is not None and saved is not None and task != saved:
        raise UsageError(f"--task {task} but --plan {path} is a plan of "
                         f"the '{saved}' task")
    if task is None and saved is None:
        raise UsageError(f"--plan {path} does not say its task (a plan of "
                         "an older version): give --task")
    return task or saved


def _remove_stale(out: Path) -> None:
    for name in TOP_FILES:
        (out / name).unlink(missing_ok=True)
    for task in PATHS:
        for name in TASK_FILES:
            (out / task / name).unlink(missing_ok=True)


def _validate_one(args, task: str, out: Path, trajectory: dict | None
                  ) -> dict:
    from drake_softcto.results import read_trajectory, write_json
    from drake_softcto.simulation.validation import validate

    config = _config_for(args, task)
    out.mkdir(parents=True, exist_ok=True)
    planned_here = trajectory is None
    if planned_here:
        from drake_softcto.planning import plan
        from drake_softcto.results import write_plan

        print(f"planning '{config.task.path}'", file=sys.stderr)
        result = plan(config)
        if not result.converged:
            print(f"warning: the plan did not converge ({result.status}); "
                  "executing it anyway", file=sys.stderr)
        write_plan(result, out)
        trajectory = read_trajectory(out)
    else:
        import numpy as np

        np.savez(out / "trajectory.npz", **trajectory)
    report = validate(config, trajectory, config.task.path,
                      sweep=not args.no_sweep,
                      progress=lambda m: print(m, file=sys.stderr))
    for mode, rollout in report.rollouts.items():
        rollout.save(out / f"{mode}.npz")
    write_json(out / "validation.json", report.summary, config)
    if "limit_q_lower" in trajectory:
        from drake_softcto.visualization.figures import (
            MODE_NAMES,
            joint_space_figure,
        )

        for mode, r in report.rollouts.items():
            m = r.during_plan()
            joint_space_figure(
                r.times[m], r.q[m], r.v[m], r.tau[m], trajectory,
                out / f"joints_{mode}.png",
                title=f"{config.task.path}: executed ({MODE_NAMES[mode]})"
                " joint space")
    if args.html:
        _html(out, config, trajectory, report.rollouts, planned_here)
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
    from drake_softcto.cli.plan_command import check_outputs
    from drake_softcto.results import read_trajectory, write_json
    from drake_softcto.visualization.figures import (
        stiffness_sweep_figure,
        validation_figure,
    )

    check_outputs(args.out, args.html)
    tasks = args.task or [None]
    if args.plan is not None and len(tasks) > 1:
        raise UsageError("--plan takes one task")
    loaded = None
    if args.plan is not None:
        try:
            loaded = read_trajectory(args.plan)
        except (ValueError, FileNotFoundError) as error:
            raise UsageError(f"--plan: {error}") from None
        if "reference_force" not in loaded:
            raise UsageError(f"--plan: {args.plan} has no reference arrays")
        tasks = [_plan_task(args.plan, loaded, tasks[0])]
    tasks = [t or _config_for(args, None).task.path for t in tasks]
    _remove_stale(args.out)
    dirs = [args.out / t for t in tasks]
    summaries = [_validate_one(args, t, d, loaded)
                 for t, d in zip(tasks, dirs, strict=True)]
    write_json(args.out / "validation.json",
               {"tasks": dict(zip(tasks, summaries, strict=True))},
               _config_for(args, tasks[0]))
    print(f"wrote {validation_figure(dirs, args.out / 'validation.png')}")
    if not args.no_sweep:
        sweep = stiffness_sweep_figure(summaries,
                                       args.out / "stiffness_sweep.png")
        print(f"wrote {sweep}")
    print(f"wrote {args.out}")
    return EXIT_OK
