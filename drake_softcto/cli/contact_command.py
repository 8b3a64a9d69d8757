"""``softcto contact``: quasi-static Hertz quantities of a contact."""

from __future__ import annotations

import argparse
import json

from drake_softcto.cli.main import EXIT_OK, command
from drake_softcto.contact import hertz
from drake_softcto.contact.material import MaterialParameters
from drake_softcto.robot.tool import ToolParameters


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    material, tool = MaterialParameters(), ToolParameters()
    parser.add_argument("--normal-force", type=float, default=5.0,
                        help="normal force F_z [N]")
    parser.add_argument("--youngs-modulus", type=float,
                        default=material.youngs_modulus, help="E [Pa]")
    parser.add_argument("--poisson-ratio", type=float,
                        default=material.poisson_ratio, help="nu [-]")
    parser.add_argument("--radius", type=float, default=tool.radius,
                        help="tool tip radius R [m]")
    parser.add_argument("--friction-coefficient", type=float,
                        default=material.friction_coefficient, help="mu")
    parser.add_argument("--damping", type=float, default=material.damping,
                        help="k_d [N s/m]")
    parser.add_argument("--speed", type=float, default=0.05,
                        help="sliding speed [m/s]")


@command("contact", "print the Hertz contact of a sphere on the pad",
         _add_arguments)
def run(args: argparse.Namespace) -> int:
    e_star = hertz.reduced_modulus(args.youngs_modulus, args.poisson_ratio)
    d = hertz.indentation_depth(args.normal_force, e_star, args.radius)
    a = hertz.contact_radius(d, args.radius)
    summary = {
        "reduced_modulus_Pa": e_star,
        "depth_m": d,
        "contact_radius_m": a,
        "contact_radius_ratio": a / args.radius,
        "within_small_strain_bound":
            a / args.radius <= hertz.MAX_CONTACT_RADIUS_RATIO,
        "mean_pressure_Pa": hertz.mean_pressure(args.normal_force, a)
        if a > 0 else 0.0,
        "normal_stiffness_N_per_m": hertz.normal_stiffness(
            args.normal_force, e_star, args.radius),
        "friction_force_N": hertz.friction_force(
            args.normal_force, d, args.radius, args.poisson_ratio,
            args.friction_coefficient, args.damping, args.speed),
    }
    print(json.dumps(summary, indent=2))
    return EXIT_OK
