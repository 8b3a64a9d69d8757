"""Receding-horizon MPC in the station, against a pad the planner has
wrong: compose the diagram yourself and compare with the offline plan.

    python examples/mpc_in_the_loop.py --task circle

The planner believes the default pad; the simulated one is 30 % softer
with its surface 1.5 mm higher (``--modulus-factor``, ``--height``).
"""

import argparse
import dataclasses

from drake_softcto.control.mpc import MpcController, RecedingHorizonPlanner
from drake_softcto.planning import plan
from drake_softcto.problem.config import load_config
from drake_softcto.simulation.execute import (
    desired_from_plan,
    execute,
    run_station,
)
from drake_softcto.simulation.station import make_station
from drake_softcto.simulation.validation import rollout_metrics


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="circle")
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--modulus-factor", type=float, default=0.7)
    parser.add_argument("--height", type=float, default=0.0015)
    args = parser.parse_args()
    duration = f", duration: {args.duration}" if args.duration else ""
    config = load_config(text=(
        f"task: {{path: {args.task}{duration}}}\n"
        "model: {kind: welded, derivatives: pinocchio}\n"))
    pad = dataclasses.replace(
        config.pad, surface_height=config.pad.surface_height + args.height,
        hydroelastic_modulus=args.modulus_factor
        * config.pad.hydroelastic_modulus)
    world = dataclasses.replace(config, pad=pad)

    # The offline plan (the planner's belief) and its arrays.
    offline = plan(config)
    trajectory = {"times": offline.times, "states": offline.x_trj,
                  "inputs": offline.u_trj,
                  "reference_force": offline.reference.force,
                  "reference_tip_position": offline.reference.p_WE}

    # The station of the world, with the MPC driving the arm.
    settle = config.controller.settle_time
    controller = MpcController(RecedingHorizonPlanner(config), settle,
                               config.task.duration)
    station = make_station(world, torque_source=controller)
    mpc = run_station(station, offline.x_trj[0, :7],
                      settle + config.task.duration, settle, "mpc")
    open_loop = execute(world, desired_from_plan(trajectory),
                        settle_time=settle)

    record = controller.record.summary(controller.period)
    print(f"MPC updates: {record['updates']}, median "
          f"{record['update_time_ms']['median']:.1f} ms, overruns "
          f"{record['overruns']}")
    for name, rollout in (("mpc", mpc), ("open loop", open_loop)):
        m = rollout_metrics(rollout, trajectory)
        print(f"{name:10s} normal-force RMSE {m['normal_force_rmse_N']:.3f}"
              f" N, path RMSE {1e3 * m['path_rmse_m']:.3f} mm")


if __name__ == "__main__":
    main()
