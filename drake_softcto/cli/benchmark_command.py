"""``softcto benchmark``: measured figures, written to DIR/benchmark.json."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from drake_softcto.benchmarks.cases import SUITES
from drake_softcto.cli.main import EXIT_OK, UsageError, command
from drake_softcto.planning import SOLVERS

SECTIONS = ("derivatives", "solvers", "campaign", "binding")
#: What runs without --only (the campaign is asked for by name).
DEFAULT_SECTIONS = ("derivatives", "solvers")


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--only", choices=SECTIONS, default=None,
                        help="run one section only (campaign and binding "
                             "run only when named)")
    parser.add_argument("--out", type=Path, required=True,
                        help="output directory")
    parser.add_argument("--knots", type=int, default=200,
                        help="knots of the derivative benchmark trajectory")
    parser.add_argument("--workers", type=int, default=2,
                        help="processes for the arm derivatives and the "
                             "campaign's cases")
    parser.add_argument("--count", type=int, default=100,
                        help="cases of the randomized campaign")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the campaign's draw")
    parser.add_argument("--suite", choices=tuple(SUITES), default="tasks",
                        help="solver cases: the paper's tasks, or the "
                             "binding-constraint variants")
    parser.add_argument("--cases", nargs="+", default=None,
                        metavar="CASE",
                        help="a subset of the suite's cases (tasks: "
                             f"{', '.join(SUITES['tasks'])}; constrained: "
                             f"{', '.join(SUITES['constrained'])})")
    parser.add_argument("--horizons", nargs="+", type=int,
                        default=[50, 100, 200],
                        help="horizons N of every case (solvers)")
    parser.add_argument("--warm-start", action="store_true",
                        help="also re-solve each case from its ADMM plan "
                             "shifted by one knot, the start perturbed")
    parser.add_argument("--solvers", nargs="+", choices=SOLVERS,
                        default=list(SOLVERS), help="solvers to compare")
    parser.add_argument("--reaching-horizons", nargs="*", type=int,
                        default=[100, 200],
                        help="horizons of the Crocoddyl peer check "
                             "(none to skip)")
    parser.add_argument("--time-limit", type=float, default=600.0,
                        help="seconds per solve")
    parser.add_argument("--executor", choices=("local", "ray"),
                        default=None,
                        help="where the campaign's (default: local) or the "
                             "solver benchmark's cases run: a process pool "
                             "of --workers here, or Ray tasks (a local Ray "
                             "instance of --workers CPUs, or --address); "
                             "without it the solver benchmark runs one "
                             "case at a time in this process (the timings "
                             "of an otherwise idle machine)")
    parser.add_argument("--address", default=None,
                        help="an existing Ray cluster for --executor ray "
                             "(e.g. auto, ray://head:10001)")


def _merge(path: Path, name: str, section: dict) -> None:
    """Add a section, with the provenance of the run (the default config:
    every case lists its own changes to it)."""
    from drake_softcto.problem.config import load_config
    from drake_softcto.results import write_json

    data = json.loads(path.read_text()) if path.exists() else {}
    data[name] = section
    data.pop("provenance", None)
    write_json(path, data, load_config())


@command("benchmark", "measure derivative and solver speed",
         _add_arguments)
def run(args: argparse.Namespace) -> int:
    from drake_softcto.cli.plan_command import check_outputs

    if args.knots < 2:
        raise UsageError("--knots must be >= 2")
    if any(n < 1 for n in args.horizons + args.reaching_horizons):
        raise UsageError("--horizons and --reaching-horizons must be >= 1")
    if not args.time_limit > 0.0:
        raise UsageError("--time-limit must be > 0")
    unknown = sorted(set(args.cases or ()) - set(SUITES[args.suite]))
    if unknown:
        raise UsageError(f"--cases: {', '.join(unknown)} not in suite "
                         f"{args.suite} ({', '.join(SUITES[args.suite])})")
    check_outputs(args.out, html=False)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "benchmark.json"
    if args.count < 1:
        raise UsageError(f"--count must be >= 1 (got {args.count})")
    if args.workers < 1:
        raise UsageError(f"--workers must be >= 1 (got {args.workers})")
    sections = [args.only] if args.only else list(DEFAULT_SECTIONS)
    if args.executor is not None or args.address is not None:
        if args.only not in ("campaign", "solvers"):
            raise UsageError("--executor and --address apply to --only "
                             "campaign or solvers")
        from drake_softcto.benchmarks.executors import check_executor

        # A ValueError: one line and exit 2 (drake_softcto.cli.main).
        check_executor(args.executor or "local", args.address)
    if "derivatives" in sections:
        from drake_softcto.benchmarks import derivatives

        section = derivatives.run(knots=args.knots, workers=args.workers)
        section["solve"] = derivatives.solve_both_models(
            progress=lambda m: print(m, file=sys.stderr, flush=True))
        print(derivatives.format_table(section))
        _merge(path, "derivatives", section)
    if "solvers" in sections:
        from drake_softcto.benchmarks import solvers

        section = solvers.run(
            args.suite, args.horizons, args.solvers, args.reaching_horizons,
            args.time_limit, cases=args.cases, warm_start=args.warm_start,
            on_progress=lambda partial: _merge(path, "solvers", partial),
            executor=args.executor, workers=args.workers,
            address=args.address)
        _merge(path, "solvers", section)
        if not section["cases"]:
            reasons = "; ".join(f"{c['task']} N = {c['horizon']}: "
                                f"{c['skipped']}"
                                for c in section.get("skipped", []))
            raise UsageError(f"--horizons: no case could run ({reasons})")
        table = solvers.markdown(section)
        (args.out / "benchmark.md").write_text(table)
        print(table)
        figures = [solvers.plot(section, args.out
                                / "solve_time_vs_horizon.png")]
        figures += solvers.plot_convergence(section, args.out)
        print(f"wrote {args.out / 'benchmark.md'} and "
              f"{', '.join(str(f) for f in figures)}")
    if "binding" in sections:
        from drake_softcto.benchmarks import binding

        section = binding.run(
            args.horizons,
            progress=lambda m: print(m, file=sys.stderr, flush=True))
        _merge(args.out / "binding.json", "binding", section)
        table = binding.markdown(section)
        (args.out / "binding.md").write_text(table)
        print(table)
        return EXIT_OK
    if "campaign" in sections:
        from drake_softcto.benchmarks import campaign

        section = campaign.run(
            args.count, args.seed, args.out, workers=args.workers,
            executor=args.executor or "local", address=args.address,
            progress=lambda m: print(m, file=sys.stderr, flush=True),
            on_partial=lambda partial: _merge(
                args.out / "campaign.json", "campaign", partial))
        _merge(args.out / "campaign.json", "campaign", section)
        table = campaign.markdown(section)
        (args.out / "campaign.md").write_text(table)
        print(table.split("\n\n| case")[0])
        print(f"wrote {args.out / 'campaign.json'} and "
              f"{args.out / 'campaign.md'}")
        return EXIT_OK
    print(f"wrote {path}")
    return EXIT_OK
