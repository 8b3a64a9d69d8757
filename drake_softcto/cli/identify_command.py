"""``softcto identify``: material identification from CSV files or from
virtual experiments in the validation station (paper Sec. V-A).

Writes ``DIR/identification.json`` (estimates with ``*_std``, R², the
normal-model comparison), ``DIR/identified.yaml`` (a partial config for
``softcto plan --config`` and ``softcto validate --config``),
``DIR/indentation_fit.png`` and ``DIR/friction_fit.png``; with
``--simulate``, also the simulated ``DIR/indentation.csv`` and
``DIR/sliding.csv``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drake_softcto.cli.main import EXIT_OK, UsageError, command
from drake_softcto.identification.fits import LOSSES
from drake_softcto.problem import config as cfg


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--indentation", type=Path, default=None,
                        help="CSV with depth,normal_force [m, N]")
    parser.add_argument("--sliding", type=Path, default=None,
                        help="CSV with speed,normal_force,friction_force "
                             "[m/s, N, N] (optional depth [m])")
    parser.add_argument("--simulate", action="store_true",
                        help="run the virtual indentation and sliding "
                             "experiments in the station (for inputs not "
                             "given as files)")
    parser.add_argument("--config", type=Path, default=None,
                        help="YAML config (tool radius, Poisson ratio, pad)")
    parser.add_argument("--loss", choices=LOSSES, default="cauchy",
                        help="robust loss of the fits")
    parser.add_argument("--out", type=Path,
                        default=Path("results/identification"),
                        help="output directory")


@command("identify", "identify the pad's material from data",
         _add_arguments)
def run_identify(args: argparse.Namespace) -> int:
    from drake_softcto.cli.plan_command import check_outputs, resolve_config
    from drake_softcto.identification.data import (
        DataError,
        read_indentation,
        read_sliding,
        write_csv,
    )
    from drake_softcto.identification.report import (
        friction_figure,
        identify,
        indentation_figure,
        partial_config_yaml,
    )
    from drake_softcto.results import write_json

    if not (args.indentation or args.sliding or args.simulate):
        raise UsageError("give --indentation, --sliding or --simulate")
    config = resolve_config(argparse.Namespace(config=args.config,
                                               task=None))
    out = args.out
    check_outputs(out, html=False)
    out.mkdir(parents=True, exist_ok=True)
    try:
        indentation = (read_indentation(args.indentation)
                       if args.indentation else None)
        sliding = read_sliding(args.sliding) if args.sliding else None
    except DataError as error:
        raise UsageError(str(error)) from None
    if args.simulate:
        from drake_softcto.simulation.experiments import (
            indentation_experiment,
            sliding_experiment,
        )

        if indentation is None:
            print("simulating the cyclic indentation test", file=sys.stderr)
            path = write_csv(out / "indentation.csv",
                             indentation_experiment(config))
            indentation = read_indentation(path)
        if sliding is None:
            path = write_csv(out / "sliding.csv", sliding_experiment(
                config, progress=lambda m: print(m, file=sys.stderr)))
            sliding = read_sliding(path)
    result = identify(config, indentation, sliding, args.loss)
    write_json(out / "identification.json", result.summary, config)
    (out / "identified.yaml").write_text(
        partial_config_yaml(result.partial_config))
    s = result.summary
    if result.indentation_fits is not None:
        indentation_figure(indentation, result.indentation_fits,
                           cfg.hertz_radius(config),
                           out / "indentation_fit.png")
        print(f"E = {s['youngs_modulus_Pa']:.5g} +- "
              f"{s['youngs_modulus_Pa_std']:.2g} Pa (E* = "
              f"{s['reduced_modulus_Pa']:.5g} Pa), R^2 "
              f"{s['r_squared_indentation']:.4f}; contact_model: "
              f"{s['contact_model']}"
              + (f" (F = K d^n, n = {s['normal_exponent']:.3f})"
                 if s["contact_model"] == "hunt_crossley" else ""))
    if result.friction_fits is not None:
        friction_figure(sliding, result.friction_fits["robust"], config,
                        result.reduced_modulus, out / "friction_fit.png")
        print(f"mu = {s['friction_coefficient']:.4f} +- "
              f"{s['friction_coefficient_std']:.2g}, k_d = "
              f"{s['damping_Ns_per_m']:.4g} +- "
              f"{s['damping_Ns_per_m_std']:.2g} Ns/m, R^2 "
              f"{s['r_squared_friction']:.4f}")
    if "warning" in s:
        print(f"warning: {s['warning']}", file=sys.stderr)
    print(f"wrote {out}")
    return EXIT_OK
