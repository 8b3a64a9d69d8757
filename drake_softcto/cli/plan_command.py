"""``softcto plan``, ``softcto print-config`` and ``softcto plot``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drake_softcto.cli.main import (
    EXIT_NOT_CONVERGED,
    EXIT_OK,
    UsageError,
    command,
)
from drake_softcto.planning import SOLVERS as SOLVER_CHOICES
from drake_softcto.problem.config import PATHS, config_to_yaml, load_config


def _add_plan_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", choices=PATHS, default=None,
                        help="path to follow (overrides task.path)")
    parser.add_argument("--config", type=Path, default=None,
                        help="YAML config merged over the defaults")
    parser.add_argument("--out", type=Path, default=Path("results/plan"),
                        help="output directory")
    parser.add_argument("--solver", choices=SOLVER_CHOICES, default="admm",
                        help="the solver")
    parser.add_argument("--html", action="store_true",
                        help="also write plan.html (Meshcat recording)")
    parser.add_argument("--quiet", action="store_true",
                        help="no iteration log")
    parser.add_argument(
        "--warm-start", type=Path, default=None, metavar="NPZ",
        help="start at a saved plan (DIR/trajectory.npz of the same task "
             "and horizon) instead of solver.initial_guess: with --solver "
             "ipopt or snopt, a certificate of another solver's answer")


def check_outputs(out: Path, html: bool) -> None:
    """Refuse, before any work, an output path that cannot be a
    directory, and ``--html`` where Drake's Meshcat is disabled."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out: {out} exists and is not a directory")
    if html:
        from drake_softcto.visualization.meshcat import (
            check_meshcat_allowed,
        )

        check_meshcat_allowed()


def resolve_config(args: argparse.Namespace):
    """The config of a command: the ``--config`` file validated whole
    (before any flag overrides it), then ``--task`` merged over it."""
    text, base = None, None
    if args.config is not None:
        if not args.config.is_file():
            raise UsageError(f"--config: no such file: {args.config}")
        text, base = args.config.read_text(), args.config.parent
        # Names a bad key or YAML error of the file (and the file).
        load_config(args.config)
    if args.task is not None:
        extra = f"\ntask: {{path: {args.task}}}\n"
        text = _merge_task(text, args.task) if text else extra
    return load_config(text=text, base_dir=base)


def _merge_task(text: str, task: str) -> str:
    import yaml

    data = yaml.safe_load(text) or {}
    if not isinstance(data, dict):
        return text  # load_config reports the error with the key name
    data.setdefault("task", {})
    if isinstance(data["task"], dict):
        data["task"]["path"] = task
    return yaml.safe_dump(data)


#: Every file a plan folder may hold (``plan``'s own and ``export``'s):
#: an earlier run's are removed before a new plan is written, so that no
#: recording or controller export of another plan stays beside it.
PLAN_FILES = ("summary.json", "trajectory.npz", "path.png", "forces.png",
              "convergence.png", "joints.png", "plan.html", "export.csv",
              "export.npz", "ipopt.log", "snopt.log")


def write_outputs(result, out: Path, html: bool) -> None:
    from drake_softcto.results import write_plan
    from drake_softcto.visualization.figures import plan_figures

    for name in PLAN_FILES:
        (out / name).unlink(missing_ok=True)
    write_plan(result, out)
    plan_figures(out)
    if html:
        from drake_softcto.paper import layout as L
        from drake_softcto.problem import config as cfg
        from drake_softcto.visualization.meshcat import playback_html

        x = result.x_trj
        playback_html(out / "plan.html", cfg.tool_parameters(result.config),
                      cfg.pad_parameters(result.config), result.times,
                      x[:, L.Q], result.reference.p_WE, x[:, L.P_E],
                      x[:, L.F])


@command("plan", "plan motion and force for a task (DDP-ADMM)",
         _add_plan_arguments)
def run_plan(args: argparse.Namespace) -> int:
    from drake_softcto.planning import plan
    from drake_softcto.solvers.callbacks import ADMMLog

    check_outputs(args.out, args.html)
    config = resolve_config(args)
    warm_start = None
    if args.warm_start is not None:
        from drake_softcto.results import read_trajectory

        try:
            saved = read_trajectory(args.warm_start)
        except (ValueError, FileNotFoundError) as error:
            raise UsageError(f"--warm-start: {error}") from None
        if str(saved.get("model", "paper")) == config.model.kind:
            warm_start = (saved["model_states"], saved["model_inputs"])
        else:
            warm_start = (saved["states"], saved["inputs"])
    print(f"planning '{config.task.path}' with {args.solver}: N = "
          f"{config.solver.horizon}, dt = {config.solver.dt:g} s, F_d = "
          f"{config.task.desired_normal_force:g} N", file=sys.stderr)
    callback = None if args.quiet or args.solver != "admm" else ADMMLog(
        sys.stderr)
    result = plan(config, args.solver, callback=callback,
                  warm_start=warm_start,
                  warn=lambda m: print(f"warning: {m}", file=sys.stderr))
    write_outputs(result, args.out, args.html)
    summary = result.summary()
    active = {k: v for k, v in summary["active_constraints"].items() if v}
    print(f"status: {result.status} ({result.message}); stopping rule "
          f"{result.stopping_rule}; "
          f"{result.iterations} iterations, {result.solve_time:.2f} s; "
          f"normal-force RMSE {summary['normal_force_rmse_N']:.3e} N, "
          f"path RMSE {1e3 * summary['path_rmse_m']:.3f} mm, "
          f"max violation {result.max_constraint_violation:.2e}; active "
          f"constraints: {active or 'none'}")
    print(f"wrote {args.out}")
    return EXIT_OK if result.converged else EXIT_NOT_CONVERGED


def _add_print_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, default=None,
                        help="print this file merged over the defaults")


@command("print-config", "print the full (default) config as YAML",
         _add_print_arguments)
def run_print_config(args: argparse.Namespace) -> int:
    print(config_to_yaml(load_config(args.config)), end="")
    return EXIT_OK


def _add_plot_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("directory", type=Path,
                        help="a plan directory (summary.json, "
                             "trajectory.npz), a validation directory or "
                             "one of its task folders")


@command("plot", "redraw the figures of a saved plan or validation",
         _add_plot_arguments)
def run_plot(args: argparse.Namespace) -> int:
    from drake_softcto.visualization.figures import (
        plan_figures,
        validation_figure,
    )

    folder = args.directory
    if not folder.is_dir():
        raise UsageError(f"plot: {folder} is not a directory")
    tasks = [folder / t for t in PATHS
             if (folder / t / "position_wrench.npz").is_file()]
    written = []
    if tasks:  # a validation directory: its figure, then each task's
        written.append(validation_figure(tasks, folder / "validation.png"))
    elif (folder / "position_wrench.npz").is_file():
        # A task folder of a validation: its own column of the figure
        # (the directory above holds the figure of all its tasks).
        written.append(validation_figure([folder],
                                         folder / "validation.png"))
    for plan_folder in tasks or [folder]:
        if (plan_folder / "summary.json").is_file():
            written += plan_figures(plan_folder)
        elif not (tasks or written):
            raise UsageError(f"plot: {folder} holds neither a plan "
                             "(summary.json) nor a validation "
                             "(position_wrench.npz)")
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK
