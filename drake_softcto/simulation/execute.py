"""Execute a desired trajectory in the station and log what happened.

:func:`execute` builds the station once per run (never inside a loop of a
solver), starts the arm at rest at the first knot's joint positions,
holds the first knot for ``settle_time`` (the plan starts preloaded in
contact; the station starts from the undeformed preload pose and must
settle onto it), then runs the plan. Times in the returned
:class:`ExecutedRollout` are plan times (settling has negative times and
is excluded by :meth:`ExecutedRollout.during_plan`).
"""

from __future__ import annotations

import gc
import time
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_softcto.paper import layout as L
from drake_softcto.problem import config as cfg
from drake_softcto.simulation.station import (
    DesiredTrajectory,
    make_station,
)

DEFAULT_SETTLE_TIME = 0.5


@dataclass
class ExecutedRollout:
    """Logged signals at the controller rate (``M`` samples).

    ``times`` (M,), ``q``/``v`` (M, 7), ``p_WE`` tip positions (M, 3),
    ``F_W`` force of the pad on the tool (M, 3), ``p_WC`` contact
    centroid (M, 3), ``tau`` commanded joint torques (M, 7).
    """

    mode: str
    times: np.ndarray
    q: np.ndarray
    v: np.ndarray
    p_WE: np.ndarray
    F_W: np.ndarray
    p_WC: np.ndarray
    tau: np.ndarray
    wall_time: float
    translational_stiffness: float

    def during_plan(self) -> np.ndarray:
        """Mask of the samples in [0, T] (plan time)."""
        return self.times >= -1e-9

    def save(self, path) -> None:
        np.savez(path, mode=self.mode, times=self.times, q=self.q, v=self.v,
                 p_WE=self.p_WE, F_W=self.F_W, p_WC=self.p_WC, tau=self.tau,
                 translational_stiffness=self.translational_stiffness)


def desired_from_plan(trajectory: dict) -> DesiredTrajectory:
    """The controller's targets from a plan's ``trajectory.npz`` arrays."""
    x, u = trajectory["states"], trajectory["inputs"]
    return DesiredTrajectory(
        np.asarray(trajectory["times"], dtype=float), x[:, L.P_E],
        x[:, L.RPY], x[:, L.V_E], x[:, L.RPY_DOT], x[:, L.Q], u[:, L.W_U],
        x[:, L.V])


def execute(config: cfg.Config, desired: DesiredTrajectory,
            mode: str = "position_wrench",
            translational_stiffness: float | None = None,
            settle_time: float = DEFAULT_SETTLE_TIME) -> ExecutedRollout:
    """Run ``desired`` in the station (module docstring)."""
    if not (np.isfinite(settle_time) and settle_time >= 0.0):
        raise ValueError(f"settle_time must be >= 0 s (got {settle_time})")
    shifted = desired.shifted(settle_time)
    station = make_station(config, shifted, mode, translational_stiffness)
    return run_station(station, desired.q[0], float(shifted.times[-1]),
                       settle_time, mode)


def run_station(station, q0: np.ndarray, end_time: float,
                settle_time: float, mode: str) -> ExecutedRollout:
    """Simulate a built station from rest at ``q0`` to ``end_time``
    (station time) and return its logs in plan time."""
    plant, robot = station.plant, station.robot
    simulator = Simulator(station.diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, robot.iiwa, q0)
    plant.SetVelocities(plant_context, robot.iiwa, np.zeros(7))
    simulator.Initialize()
    # What lives now (the plants, the diagram, a controller's planner)
    # lives through the run: out of the cyclic collector's reach during
    # it, a collection scans the run's new objects only (a full one over
    # these paused MPC updates by 60-80 ms, 2 % of them skipped at 100
    # Hz); back in reach after it.
    gc.collect()
    gc.freeze()
    try:
        start = time.perf_counter()
        simulator.AdvanceTo(end_time)
        wall = time.perf_counter() - start
    finally:
        gc.unfreeze()
    state = station.state_log.FindLog(context)
    force = station.force_log.FindLog(context)
    torque = station.torque_log.FindLog(context)
    n = min(state.num_samples(), force.num_samples(), torque.num_samples())
    times = state.sample_times()[:n] - settle_time
    qv = state.data()[:, :n].T
    fk_context = plant.CreateDefaultContext()
    p_WE = np.empty((n, 3))
    for i in range(n):
        plant.SetPositions(fk_context, robot.iiwa, qv[i, :7])
        p_WE[i] = robot.tip_frame.CalcPoseInWorld(fk_context).translation()
    F = force.data()[:, :n].T
    gains = station.controller.gains
    return ExecutedRollout(mode, times, qv[:, :7], qv[:, 7:], p_WE,
                           F[:, :3], F[:, 3:], torque.data()[:, :n].T, wall,
                           gains.translational_stiffness)
