"""Plan, execute and play back force control on a curved surface.

The library calls behind ``softcto plan`` and ``softcto validate`` on a
sphere or a cylinder (``surface.kind``), composed in a script: a plan per
path (the KKT judge's verdict, the path's error along the surface, the
tool axis's angle to the normal), its execution in the Drake station
(a compliant-hydroelastic sphere or cylinder) with position + wrench and
position only, and Meshcat recordings of both.

Run:  python examples/curved_surface.py --surface sphere
      [--paths circle line] [--material results/id/identified.yaml]
      [--duration T] [--size S] [--no-html] [--out results/sphere]

``--material``: a partial config (``softcto identify --simulate --config
examples/sphere.yaml``) merged over the surface's. Writes, per path,
``<path>/summary.json`` (plan and validation metrics) and
``<path>/planned.html``, ``<path>/executed.html``.
"""

import argparse
import json
from pathlib import Path

import yaml

from drake_softcto.paper import layout as L
from drake_softcto.planning import plan
from drake_softcto.problem import config as cfg
from drake_softcto.results import write_json, write_plan
from drake_softcto.simulation.execute import desired_from_plan
from drake_softcto.simulation.validation import validate
from drake_softcto.visualization.meshcat import playback_html

HERE = Path(__file__).parent


def surface_config(surface: str, path: str, material: Path | None = None,
                   duration: float | None = None,
                   size: float | None = None) -> cfg.Config:
    """``examples/<surface>.yaml`` with ``task.path`` (and a material,
    a duration, a size: null for the path's defaults)."""
    data = yaml.safe_load((HERE / f"{surface}.yaml").read_text())
    data["task"] = {"path": path, "duration": duration, "size": size}
    if material is not None:
        data["material"] = yaml.safe_load(material.read_text())["material"]
    return cfg.load_config(text=yaml.safe_dump(data))


def run(surface: str, path: str, out: Path, material: Path | None = None,
        html: bool = True, duration: float | None = None,
        size: float | None = None) -> dict:
    """Plan and validate one path (module docstring); returns its
    summary."""
    config = surface_config(surface, path, material, duration, size)
    result = plan(config)
    write_plan(result, out / "plan")
    summary = result.summary()
    print(f"{surface} {path}: {result.status}, KKT "
          f"{'passed' if summary['kkt']['passed'] else 'failed'}, "
          f"{result.solve_time:.2f} s; along the surface "
          f"{1e3 * summary['surface']['path_max_error_on_surface_m']:.3f} mm"
          f", tool axis {summary['surface']['tool_axis_max_angle_deg']:.2f}"
          " deg from the normal")
    trajectory = {"times": result.times, "states": result.x_trj,
                  "inputs": result.u_trj,
                  "reference_force": result.reference.force,
                  "reference_tip_position": result.reference.p_WE,
                  "reference_normal": result.reference.normal}
    validation = validate(config, trajectory, path, sweep=False)
    modes = validation.summary["modes"]
    wrench, position = modes["position_wrench"], modes["position_only"]
    F_d = validation.summary["desired_normal_force_N"]
    print(f"  executed: normal-force RMSE {wrench['normal_force_rmse_N']:.3f}"
          f" N with the wrench, {position['normal_force_rmse_N']:.3f} N "
          f"position only ({validation.summary['normal_force_rmse_ratio']:.1f}"
          f"x); prediction {wrench['prediction_rmse_N']['normal']:.3f} N = "
          f"{100 * wrench['prediction_rmse_N']['normal'] / F_d:.1f} % of F_d")
    report = {"surface": surface, "path": path,
              "material": None if material is None else str(material),
              "plan": {k: summary[k] for k in (
                  "status", "kkt", "iterations", "solve_time_s",
                  "normal_force_rmse_N", "surface", "horizon", "dt")},
              "validation": validation.summary,
              "prediction_normal_over_F_d": (
                  wrench["prediction_rmse_N"]["normal"] / F_d)}
    write_json(out / "summary.json", report, config)
    if html:
        tool, pad = cfg.tool_parameters(config), cfg.pad_parameters(config)
        x = result.x_trj
        r = validation.rollouts["position_wrench"]
        m = r.during_plan()
        desired = desired_from_plan(trajectory)
        for name, times, q, p, F in (
                ("planned", result.times, x[:, L.Q], x[:, L.P_E],
                 x[:, L.F]),
                ("executed", r.times[m], r.q[m], r.p_WE[m], r.F_W[m])):
            playback_html(out / f"{name}.html", tool, pad, times, q,
                          desired.p_WE, p, F)
    return report


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--surface", choices=("sphere", "cylinder"),
                        required=True)
    parser.add_argument("--paths", nargs="+", default=["circle", "line"],
                        choices=("line", "circle", "eight"))
    parser.add_argument("--material", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--duration", type=float, default=None,
                        help="task.duration [s] (default: the path's)")
    parser.add_argument("--size", type=float, default=None,
                        help="task.size [m] (default: the path's)")
    parser.add_argument("--no-html", action="store_true")
    args = parser.parse_args()
    out = args.out or Path("results") / args.surface
    reports = [run(args.surface, path, out / path, args.material,
                   not args.no_html, args.duration, args.size)
               for path in args.paths]
    (out / "surface_summary.json").write_text(json.dumps(
        reports, indent=2, default=float))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
