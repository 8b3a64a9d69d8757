"""``softcto export``: a saved plan at a controller's rate."""

from __future__ import annotations

import argparse
from pathlib import Path

from drake_softcto.cli.main import EXIT_OK, UsageError, command
from drake_softcto.export import DEFAULT_RATE, FORMATS


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("directory", type=Path,
                        help="a plan directory (or its trajectory.npz)")
    parser.add_argument("--rate", type=float, default=DEFAULT_RATE,
                        help="samples per second [Hz] (the FRI's 1 kHz)")
    parser.add_argument("--format", choices=FORMATS, default="csv",
                        help="csv (header row, SI units) or npz")
    parser.add_argument("--out", type=Path, default=None,
                        help="output file, not overwritten (default "
                             "DIR/export.csv or .npz, the plan's own, "
                             "rewritten)")


@command("export", "a saved plan sampled at a controller's rate: joint "
         "trajectory, commanded wrench, expected force", _add_arguments)
def run(args: argparse.Namespace) -> int:
    from drake_softcto.export import sample_plan, write_export
    from drake_softcto.results import read_trajectory

    if args.out is not None:
        if args.out.is_dir():
            raise UsageError(f"--out: {args.out} is a directory; give a "
                             f"file name (e.g. {args.out / 'export.csv'})")
        if args.out.exists():
            raise UsageError(f"--out: {args.out} exists; remove it or give "
                             "another name (nothing was overwritten)")
    plan = read_trajectory(args.directory)
    folder = (args.directory if args.directory.is_dir()
              else args.directory.parent)
    out = args.out or folder / f"export.{args.format}"
    samples = sample_plan(plan, args.rate)
    write_export(samples, out, args.format)
    print(f"wrote {out} ({samples['time'].size} samples at "
          f"{args.rate:g} Hz)")
    return EXIT_OK
