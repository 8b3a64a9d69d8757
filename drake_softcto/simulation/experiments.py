"""Virtual material experiments in the validation station (paper Sec. V-A).

* :func:`indentation_experiment` (the INSTRON): the tool, pointing down
  at the pad's centre, follows a cyclic triangular depth profile in
  position control; logged are the measured depth (undeformed surface
  minus the tip height from the arm's kinematics), the sensor's normal
  force, time and cycle, for the samples with the tip at or below the
  undeformed surface (above it there is a gap, not a depth).
* :func:`sliding_experiment` (the ATI Mini45): straight passes along x
  at several speeds and commanded normal forces, the normal force fed
  forward as a wrench (position + wrench mode); logged over each pass's
  constant-speed part are the measured speed, normal force, friction
  force (the force opposing the motion) and depth.

Both write the CSV formats of :mod:`drake_softcto.identification.data`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix

from drake_softcto.contact.hertz import indentation_depth
from drake_softcto.problem import config as cfg
from drake_softcto.robot.kinematics import solve_tip_ik, track_tip_path
from drake_softcto.robot.models import make_arm_plant
from drake_softcto.simulation.execute import execute
from drake_softcto.simulation.station import GRAVITY, DesiredTrajectory


@dataclass
class IndentationProtocol:
    """Cyclic indentation: ``cycles`` triangles from ``start_height``
    above the surface down to ``max_depth`` at ``speed``."""

    max_depth: float = 0.006
    start_height: float = 0.001
    speed: float = 0.004
    cycles: int = 3
    stiffness: float = 4000.0
    sample_rate: float = 200.0


@dataclass
class SlidingProtocol:
    """Passes at every (speed, normal force) pair, each with a ramp and a
    ``steady_time`` of constant speed."""

    speeds: tuple[float, ...] = (0.005, 0.01, 0.02, 0.04, 0.07, 0.1)
    normal_forces: tuple[float, ...] = (1.0, 2.5, 4.0, 6.0, 8.0)
    steady_time: float = 0.6
    ramp_time: float = 0.25
    sample_rate: float = 100.0


def _desired(robot, times: np.ndarray, p_WE: np.ndarray,
             W_force: np.ndarray, R_WS: np.ndarray | None = None
             ) -> DesiredTrajectory:
    """Tool pointing down (or, with ``R_WS``, along the local normals:
    its orientations per knot)."""
    n = len(times)
    if R_WS is None:
        R_WT = RotationMatrix()
        q0 = solve_tip_ik(robot, p_WE[0], R_WT)
        q = track_tip_path(robot, p_WE, q0, R_WT)
        rpy = np.zeros((n, 3))
    else:
        R_WT = [RotationMatrix(R) for R in R_WS]
        q0 = solve_tip_ik(robot, p_WE[0], R_WT[0])
        q = track_tip_path(robot, p_WE, q0, R_WT)
        rpy = np.array([RollPitchYaw(R).vector() for R in R_WT])
    dt = np.diff(times)[:, None]
    v = np.vstack([np.diff(q, axis=0) / dt, np.zeros((1, 7))])
    v_WE = np.vstack([np.diff(p_WE, axis=0) / dt, np.zeros((1, 3))])
    rpy_dot = np.vstack([np.diff(rpy, axis=0) / dt, np.zeros((1, 3))])
    W_u = np.zeros((n - 1, 6))
    W_u[:, 3:] = W_force
    return DesiredTrajectory(times, p_WE, rpy, v_WE, rpy_dot, q, W_u, v)


def _subsample(rollout, rate: float) -> np.ndarray:
    m = rollout.during_plan()
    idx = np.flatnonzero(m)
    step = max(int(round(1.0 / (rate * np.median(np.diff(rollout.times))))),
               1)
    return idx[::step]


def indentation_experiment(config: cfg.Config,
                           protocol: IndentationProtocol | None = None
                           ) -> dict[str, np.ndarray]:
    """Columns ``time, cycle, depth, normal_force`` (module docstring)."""
    p = protocol or IndentationProtocol()
    robot = make_arm_plant(cfg.tool_parameters(config))
    # On a curved surface, at its top: the normal there is vertical.
    x, y, height = cfg.surface_of(config).top
    top = height + p.start_height
    bottom = height - p.max_depth
    half = (top - bottom) / p.speed
    knots_per_half = 40
    z = np.concatenate([np.linspace(top, bottom, knots_per_half + 1)[:-1],
                        np.linspace(bottom, top, knots_per_half + 1)[:-1]])
    z = np.concatenate([np.tile(z, p.cycles), [top]])
    times = np.arange(z.size) * (half / knots_per_half)
    p_WE = np.column_stack([np.full_like(z, x), np.full_like(z, y), z])
    desired = _desired(robot, times, p_WE,
                       np.tile(-config.tool.mass * GRAVITY,
                               (z.size - 1, 1)))
    rollout = execute(config, desired, "position_wrench",
                      translational_stiffness=p.stiffness,
                      settle_time=config.controller.settle_time)
    idx = _subsample(rollout, p.sample_rate)
    depth = height - rollout.p_WE[idx, 2]
    idx = idx[depth >= 0.0]  # the format's depth is >= 0: tip above the
    t = rollout.times[idx]   # surface (a gap) is not written
    return {"time": t, "cycle": np.floor(t / (2 * half)).clip(0, p.cycles
                                                              - 1),
            "depth": height - rollout.p_WE[idx, 2],
            "normal_force": rollout.F_W[idx, 2]}


def sliding_experiment(config: cfg.Config,
                       protocol: SlidingProtocol | None = None,
                       progress=None) -> dict[str, np.ndarray]:
    """Columns ``pass, speed, normal_force, friction_force, depth``."""
    p = protocol or SlidingProtocol()
    pad = cfg.pad_parameters(config)
    robot = make_arm_plant(cfg.tool_parameters(config))
    m_tool = config.tool.mass
    reduced = cfg.material_parameters(config).reduced_modulus
    columns: dict[str, list] = {k: [] for k in (
        "pass", "speed", "normal_force", "friction_force", "depth")}
    number = 0
    surface = (None if config.surface.kind == "plane"
               else cfg.surface_of(config))
    for F_n in p.normal_forces:
        # Preload depth guess from the planner's Hertz law; the normal
        # force itself is fed forward, the depth is measured.
        d0 = float(indentation_depth(F_n, reduced, cfg.hertz_radius(config)))
        for speed in p.speeds:
            number += 1
            if progress:
                progress(f"sliding pass {number}: {speed:g} m/s, "
                         f"{F_n:g} N")
            T = 2 * p.ramp_time + p.steady_time
            times = np.linspace(0.0, T, 60)
            s = _ramped_distance(times, speed, p.ramp_time, p.steady_time)
            length = s[-1]
            if surface is not None:
                rollout = _curved_pass(config, robot, surface, times, s,
                                       d0, F_n)
                idx = _subsample(rollout, p.sample_rate)
                t = rollout.times[idx]
                idx = idx[(t > p.ramp_time + 0.2 * p.steady_time)
                          & (t < p.ramp_time + p.steady_time)]
                _, N, _ = surface.frame(rollout.p_WE[idx])
                along = _tangents(rollout.p_WE, N, idx)
                v = np.sum(np.gradient(rollout.p_WE, rollout.times,
                                       axis=0)[idx] * along, axis=1)
                F = rollout.F_W[idx]
                columns["pass"] += [number] * idx.size
                columns["speed"] += list(np.abs(v))
                columns["normal_force"] += list(np.sum(F * N, axis=1))
                columns["friction_force"] += list(
                    -np.sign(v) * np.sum(F * along, axis=1))
                columns["depth"] += list(
                    -surface.frame(rollout.p_WE[idx])[0])
                continue
            x0 = pad.center_xy[0] - length / 2
            p_WE = np.column_stack([x0 + s, np.full_like(s, pad.center_xy[1]),
                                    np.full_like(s, pad.surface_height - d0)])
            W_force = np.tile(np.array([0.0, 0.0, -F_n])
                              - m_tool * GRAVITY, (len(times) - 1, 1))
            rollout = execute(config, _desired(robot, times, p_WE, W_force),
                              "position_wrench",
                              settle_time=config.controller.settle_time)
            idx = _subsample(rollout, p.sample_rate)
            t = rollout.times[idx]
            steady = (t > p.ramp_time + 0.2 * p.steady_time) & (
                t < p.ramp_time + p.steady_time)
            idx = idx[steady]
            v = np.gradient(rollout.p_WE[:, 0], rollout.times)[idx]
            columns["pass"] += [number] * idx.size
            columns["speed"] += list(np.abs(v))
            columns["normal_force"] += list(rollout.F_W[idx, 2])
            columns["friction_force"] += list(-np.sign(v)
                                              * rollout.F_W[idx, 0])
            columns["depth"] += list(pad.surface_height
                                     - rollout.p_WE[idx, 2])
    return {k: np.asarray(v, dtype=float) for k, v in columns.items()}


def _curved_pass(config: cfg.Config, robot, surface, times: np.ndarray,
                 s: np.ndarray, d0: float, F_n: float):
    """A sliding pass on a curved surface: the line along x through the
    top carried onto it (:meth:`~drake_softcto.contact.surfaces.Surface.
    embed`, centred on the top), the tip ``d0`` deep along the normal,
    the tool along the normal, ``F_n`` fed forward along ``-N``."""
    xy = np.column_stack([s - s[-1] / 2, np.zeros_like(s)])
    one = np.column_stack([np.ones_like(s), np.zeros_like(s)])
    p_S, _, _, N = surface.embed(xy, one, np.zeros_like(xy))
    p_WE = p_S - d0 * N
    force = -F_n * 0.5 * (N[1:] + N[:-1]) - config.tool.mass * GRAVITY
    return execute(config, _desired(robot, times, p_WE, force,
                                    surface.local_frames(N)),
                   "position_wrench",
                   settle_time=config.controller.settle_time)


def _tangents(p_WE: np.ndarray, N: np.ndarray, idx: np.ndarray
              ) -> np.ndarray:
    """Unit directions of the tip's motion in the tangent planes at the
    samples ``idx`` (normals ``N``)."""
    d = np.gradient(p_WE, axis=0)[idx]
    d = d - np.sum(d * N, axis=1)[:, None] * N
    return d / np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None]


def _ramped_distance(t: np.ndarray, speed: float, ramp: float,
                     steady: float) -> np.ndarray:
    """Distance along a pass: smooth ramp up, constant speed, ramp down."""
    v = np.where(t < ramp, speed * 0.5 * (1 - np.cos(np.pi * t / ramp)),
                 np.where(t < ramp + steady, speed,
                          speed * 0.5 * (1 + np.cos(
                              np.pi * np.clip(t - ramp - steady, 0, ramp)
                              / ramp))))
    s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1])
                                         * np.diff(t))])
    return s
