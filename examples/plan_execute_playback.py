"""Plan a task, execute the plan in the Drake soft-contact station, and
play both back in Meshcat: the library calls behind ``softcto plan`` and
``softcto validate``, composed in a script.

Run:  python examples/plan_execute_playback.py [--task circle]
      [--horizon 100] [--duration 4.0] [--out results/example]

Writes ``planned.html`` and ``executed.html`` (self-contained Meshcat
recordings) and prints the plan's and the execution's force errors.
"""

import argparse
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat

from drake_softcto.paper import layout as L
from drake_softcto.planning import plan
from drake_softcto.problem import config as cfg
from drake_softcto.simulation.execute import desired_from_plan, execute
from drake_softcto.visualization.meshcat import playback_html


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="circle")
    parser.add_argument("--horizon", type=int, default=100)
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--out", type=Path, default=Path("results/example"))
    args = parser.parse_args()
    duration = "" if args.duration is None else f", duration: {args.duration}"
    config = cfg.load_config(text=f"task: {{path: {args.task}{duration}}}\n"
                                  f"solver: {{horizon: {args.horizon}}}\n")
    result = plan(config)
    print(f"plan: {result.status} in {result.solve_time:.2f} s, normal-force "
          f"RMSE {result.metrics['normal_force_rmse_N']:.2e} N")
    trajectory = {"times": result.times, "states": result.x_trj,
                  "inputs": result.u_trj}
    rollout = execute(config, desired_from_plan(trajectory))
    during = rollout.during_plan()
    F_d = np.interp(rollout.times[during], result.times,
                    result.reference.force[:, 2])
    rmse = np.sqrt(np.mean((rollout.F_W[during, 2] - F_d) ** 2))
    print(f"executed (position + wrench): normal-force RMSE {rmse:.3f} N "
          f"against F_d = {config.task.desired_normal_force:g} N")
    args.out.mkdir(parents=True, exist_ok=True)
    meshcat = Meshcat()
    tool, pad = cfg.tool_parameters(config), cfg.pad_parameters(config)
    x = result.x_trj
    for name, times, q, p, F in (
            ("planned", result.times, x[:, L.Q], x[:, L.P_E], x[:, L.F]),
            ("executed", rollout.times[during], rollout.q[during],
             rollout.p_WE[during], rollout.F_W[during])):
        path = playback_html(args.out / f"{name}.html", tool, pad, times, q,
                             result.reference.p_WE, p, F, meshcat=meshcat)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
