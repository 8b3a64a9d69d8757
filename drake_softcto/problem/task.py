"""The task both models plan: its reference (path, force profile,
waypoints, surface) and the projection block's sets, from a config."""

from __future__ import annotations

import math

import numpy as np

from drake_softcto.problem import config as cfg
from drake_softcto.problem.constraints import ConstraintSets
from drake_softcto.problem.references import (
    ForceProfile,
    Reference,
    make_reference,
)
from drake_softcto.problem.waypoints import read_waypoints
from drake_softcto.robot.models import joint_limits


def task_reference(config: cfg.Config, robot, contact, pad,
                   limited: bool = False, probe: bool = False,
                   margin: float = 0.0) -> Reference:
    """The reference of ``config.task`` (path, force profile, waypoints
    file) on ``robot``'s tool tip, for either model; ``limited``: the
    force profile limited to ``[task.min_normal_force + margin,
    task.max_normal_force - margin]`` (the MPC's tightened window,
    ``mpc.force_margin``); ``probe``: with the MPC's probe
    (``mpc.probe_amplitude``, ``probe_period``, ``probe_duration``;
    :class:`~drake_softcto.problem.references.ForceProfile`)."""
    task = config.task
    bounds = ((task.min_normal_force + margin,
               task.max_normal_force - margin) if limited
              else (-math.inf, math.inf))
    m = config.mpc
    profile = ForceProfile(task.force_profile, task.desired_normal_force,
                           task.force_amplitude, task.force_period,
                           *bounds, *((m.probe_amplitude, m.probe_period,
                                       m.probe_duration) if probe else ()))
    waypoints = (read_waypoints(task.waypoints_file)
                 if task.path == "waypoints" else None)
    return make_reference(robot, contact, pad, task.path, task.duration,
                          int(config.solver.horizon), profile, task.size,
                          waypoints, cfg.surface_of(config))


def constraint_sets(config: cfg.Config, robot, tool_mass: float,
                    kappa: np.ndarray) -> ConstraintSets:
    """The projection block's sets of ``config.constraints`` and
    ``config.task`` on ``robot``'s joint limits, for either model."""
    limits = joint_limits(robot.plant, robot.iiwa)
    c, task = config.constraints, config.task
    margin = c.joint_limit_margin
    force, torque = c.wrench_force_limit, c.wrench_torque_limit
    return ConstraintSets(
        q_lower=limits["position_lower"] + margin,
        q_upper=limits["position_upper"] - margin,
        v_limit=(c.velocity_limit_fraction * limits["velocity"]
                 if c.enforce_velocity_limits else None),
        wrench_limit=np.array([torque] * 3 + [force] * 3),
        effort_limit=c.effort_limit_fraction * limits["effort"],
        min_normal_force=task.min_normal_force,
        max_normal_force=task.max_normal_force,
        friction_coefficient=config.material.friction_coefficient,
        rolling_friction=config.material.rolling_friction,
        tool_mass=tool_mass, kappa=kappa)
