"""Reference paths and force profiles for the paper's three tasks.

Paths lie on the pad's top surface, centred on the pad (``task.size`` is
the line's length, the circle's radius, the figure-eight's half-width):

* ``line``: along y, ``p(s) = c + (0, L (s - 1/2))``, curvature 0;
* ``circle``: counter-clockwise from the point nearest the robot,
  ``p(s) = c + r (cos th, sin th)``, ``th = -pi/2 + 2 pi s``,
  curvature ``+1/r``;
* ``eight``: the lemniscate of Gerono ``p(s) = c + a (sin th,
  sin th cos th)``, ``th = 2 pi s``, whose curvature changes sign.

Timing ``s(t) = 10 tau^3 - 15 tau^4 + 6 tau^5`` with ``tau = t / T``
starts and stops smoothly (zero velocity and acceleration). The desired
normal force ``F_d(t)`` follows ``task.force_profile``
(:class:`ForceProfile`: constant, ramp or sine), and the desired tip
height follows the indentation, ``z = surface - d(F_d(t))`` (paper Eq. 1
or the configured normal law, quasi-static), so that path error is not
an artifact of the tip sinking in.

Two kinds of reference are kept apart:

* the *task* (what the default, task-space objective asks for): the tip
  path ``p_d(t)`` and its analytic velocity ``v_d(t)`` (including the
  depth rate of a varying force), the desired contact force
  ``F_ref = [friction the desired motion produces; F_d(t)]`` (the
  contact model at ``v_d`` and the path's curvature), and one nominal
  posture (the IK posture at the start). None of it is a rollout of the
  model, so the optimizer must find the optimum;
* the *IK trajectory*: Drake's ``InverseKinematics`` at the first knot
  (tool pointing down), exact minimum-norm tracking of the path from
  there, joint rates by backward differences, and the tool's state on the
  arm's tool frame: a kinematically consistent rollout of the discrete
  model. It fixes the initial state, checks that the path is reachable
  (an unreachable path is refused), and serves the ``ik`` initial guess
  and the ``trajectory`` objective.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RotationMatrix

from drake_softcto.autodiff import ops
from drake_softcto.contact.force_model import ContactParameters, contact_force
from drake_softcto.contact.surfaces import Surface, geodesic_curvature
from drake_softcto.paper import layout as L
from drake_softcto.problem.config import DEFAULT_SIZES, MAX_TILT_DEG
from drake_softcto.problem.waypoints import Waypoints
from drake_softcto.robot.kinematics import (
    consistent_state,
    solve_tip_ik,
    track_tip_path,
)
from drake_softcto.robot.models import PadParameters, RobotModel


@dataclass(frozen=True)
class ForceProfile:
    """The desired normal force ``F_d(t)`` [N] (``task.force_profile``).

    ``constant``: ``F0``; ``ramp``: ``F0 + A t / T`` (from ``F0`` to
    ``F0 + A`` over the motion of duration ``T``); ``sine``: ``F0 + A
    sin(2 pi t / P)``. A *probe* (the MPC's ``mpc.probe_*``, for the
    pad's estimator) adds ``A_p sin(2 pi t / P_p)`` for ``t`` below
    ``probe_duration`` rounded down to whole periods (so it starts and
    ends at zero): a constant force excites one point of the normal law
    only, a probe the law's slope (:mod:`drake_softcto.control.
    estimation`).
    """

    kind: str = "constant"
    base: float = 5.0
    amplitude: float = 0.0
    period: float = 1.0
    #: Force bounds [N] the profile is limited to (``-inf, inf``: none;
    #: the MPC's ``mpc.limit_reference``).
    lower: float = -math.inf
    upper: float = math.inf
    probe_amplitude: float = 0.0
    probe_period: float = 0.5
    probe_duration: float = 0.0

    def __call__(self, t: np.ndarray, duration: float
                 ) -> tuple[np.ndarray, np.ndarray]:
        """``(F_d, dF_d/dt)`` at times ``t``."""
        t = np.asarray(t, dtype=float)
        if self.kind == "constant":
            F, rate = np.full(t.shape, self.base), np.zeros(t.shape)
        elif self.kind == "ramp":
            F, rate = (self.base + self.amplitude * t / duration,
                       np.full(t.shape, self.amplitude / duration))
        elif self.kind == "sine":
            w = 2.0 * math.pi / self.period
            F, rate = (self.base + self.amplitude * np.sin(w * t),
                       self.amplitude * w * np.cos(w * t))
        else:
            raise ValueError("task.force_profile must be constant, ramp or "
                             f"sine (got {self.kind!r})")
        end = self.probe_period * math.floor(
            self.probe_duration / self.probe_period + 1e-9)
        if self.probe_amplitude > 0.0 and end > 0.0:
            w = 2.0 * math.pi / self.probe_period
            on = (t >= 0.0) & (t < end)
            F = F + np.where(on, self.probe_amplitude * np.sin(w * t), 0.0)
            rate = rate + np.where(
                on, self.probe_amplitude * w * np.cos(w * t), 0.0)
        return self.limited(F, rate)

    def limited(self, F: np.ndarray, rate: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """``F`` limited to ``[lower, upper]``, its rate zero where it
        is."""
        inside = (F >= self.lower) & (F <= self.upper)
        return (np.clip(F, self.lower, self.upper),
                np.where(inside, rate, 0.0))


@dataclass
class Reference:
    """The reference at knots 0..N (arrays with N+1 rows; ``u`` N rows).

    The task (module docstring): ``p_WE`` the desired tip path,
    ``v_WE`` its analytic velocity, ``a_WE`` its analytic acceleration,
    ``normal_force`` the profile ``F_d(t)``, ``force`` the desired contact
    force, ``q_nominal`` the nominal posture. The IK trajectory: ``q``,
    ``qdot``, the states ``x`` and (set by the problem) the inputs ``u``
    that realize them step by step.
    """

    path: str
    times: np.ndarray
    p_WE: np.ndarray
    v_WE: np.ndarray
    a_WE: np.ndarray
    normal_force: np.ndarray
    force: np.ndarray
    kappa: np.ndarray
    kappa_rate: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    x: np.ndarray
    q_nominal: np.ndarray
    u: np.ndarray | None = None
    #: The waypoints of a ``waypoints`` path in the world's x, y (n, 2).
    waypoints_xy: np.ndarray | None = None
    #: On a curved surface: the surface's local frame along the path
    #: ``R_WS`` (N+1, 3, 3; third column the normal, :attr:`normal`), the
    #: tool's desired orientation; None on the plane (``I``).
    R_WS: np.ndarray | None = None
    #: The path on the surface itself (N+1, 3), the tip's before it sinks
    #: in (None on the plane: ``p_WE`` at the surface's height), and the
    #: local frame's angular velocity (N+1, 3; None on the plane: 0).
    p_surface: np.ndarray | None = None
    w_WS: np.ndarray | None = None
    #: The path's velocity on the surface (N+1, 3; None on the plane).
    v_surface: np.ndarray | None = None

    @property
    def normal(self) -> np.ndarray | None:
        """The surface's normal along the path (N+1, 3; None on the
        plane: ``e_z``)."""
        return None if self.R_WS is None else self.R_WS[:, :, 2]

    @property
    def horizon(self) -> int:
        return self.times.shape[0] - 1


def timing(t: np.ndarray, duration: float) -> tuple:
    """``(s, ds/dt, d2s/dt2)`` of the quintic start-stop profile."""
    tau = np.clip(t / duration, 0.0, 1.0)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / duration
    dds = (60 * tau - 180 * tau**2 + 120 * tau**3) / duration**2
    return s, ds, dds


def path_geometry(path: str, size: float, s: np.ndarray) -> tuple:
    """``(p, dp/ds, d2p/ds2, d3p/ds3)`` of the path in the surface plane
    (2-D, relative to the pad centre)."""
    if path == "line":
        zero = np.zeros_like(s)
        return (np.column_stack([zero, size * (s - 0.5)]),
                np.column_stack([zero, np.full_like(s, size)]),
                np.zeros((s.size, 2)), np.zeros((s.size, 2)))
    w = 2 * math.pi
    if path == "circle":
        th = -math.pi / 2 + w * s
        c, n = np.cos(th), np.sin(th)
        return (size * np.column_stack([c, n]),
                size * w * np.column_stack([-n, c]),
                size * w**2 * np.column_stack([-c, -n]),
                size * w**3 * np.column_stack([n, -c]))
    if path == "eight":
        th = w * s
        c, n = np.cos(th), np.sin(th)
        c2, n2 = np.cos(2 * th), np.sin(2 * th)
        return (size * np.column_stack([n, 0.5 * n2]),
                size * w * np.column_stack([c, c2]),
                size * w**2 * np.column_stack([-n, -2 * n2]),
                size * w**3 * np.column_stack([-c, -4 * c2]))
    raise ValueError(f"task.path must be line, circle or eight (got {path!r})")


def signed_curvature(d1: np.ndarray, d2: np.ndarray, d3: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """``(kappa, dkappa/ds)`` of a planar curve (left turns positive)."""
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    speed2 = np.sum(d1 * d1, axis=1)
    kappa = cross / speed2**1.5
    cross_ds = d1[:, 0] * d3[:, 1] - d1[:, 1] * d3[:, 0]
    speed2_ds = 2.0 * np.sum(d1 * d2, axis=1)
    kappa_ds = cross_ds / speed2**1.5 - 1.5 * cross * speed2_ds / (
        speed2**2.5)
    return kappa, kappa_ds


def make_reference(robot: RobotModel, contact: ContactParameters,
                   pad: PadParameters, path: str, duration: float,
                   horizon: int, normal_force: float | ForceProfile,
                   size: float | None = None,
                   waypoints: Waypoints | None = None,
                   surface: Surface | None = None) -> Reference:
    """The task's reference at ``horizon + 1`` knots (module docstring).

    ``normal_force``: a constant [N] or a :class:`ForceProfile`;
    ``waypoints`` for ``path = "waypoints"`` (their ``normal_force``
    column, if any, replaces the profile). On a curved ``surface``
    (:mod:`~drake_softcto.contact.surfaces`) the planar path about the
    surface's top is carried onto it (:meth:`~drake_softcto.contact.
    surfaces.Surface.embed`), the tip sinks in along the local normal,
    ``p = p_S - d(F_d) N``, ``v = p_S' s' - d' N - d dN/dt``, the
    curvature is the path's geodesic curvature (its rate by differences
    along ``s``: only the paper's model, which a curved surface does not
    use, reads it), the acceleration ``p_S'' s'^2 + p_S' s''`` (without
    the indentation's), and the tool's axis follows the normal (its
    desired orientation the local frame ``R_WS``, its angular velocity
    the frame's, ``w_WS``).
    """
    if surface is not None and surface.kind == "plane":
        surface = None
    profile = (normal_force if isinstance(normal_force, ForceProfile)
               else ForceProfile("constant", float(normal_force)))
    times = np.linspace(0.0, duration, horizon + 1)
    s, ds, dds = timing(times, duration)
    if path == "waypoints":
        if waypoints is None:
            raise ValueError("task.path: waypoints needs "
                             "task.waypoints_file")
        p2, d1, d2, d3 = waypoints.geometry(s)
    else:
        size = DEFAULT_SIZES[path] if size is None else size
        if surface is None:
            _check_on_pad(path, size, pad, contact.radius)
        p2, d1, d2, d3 = path_geometry(path, size, s)
    if surface is None:
        kappa, kappa_ds = signed_curvature(d1, d2, d3)
    else:
        p_S, p_S1, p_S2, N_S = surface.embed(p2, d1, d2)
        _check_tilt(surface, N_S)
        kappa = geodesic_curvature(N_S, p_S1, p_S2)
        kappa_ds = np.gradient(kappa, s)
    F_d, F_d_rate = profile(times, duration)
    if waypoints is not None and waypoints.normal_force is not None:
        F_w = waypoints.force(s)
        F_d, F_d_rate = profile.limited(F_w, np.gradient(F_w, times))
    if waypoints is not None:
        _check_reachable(robot, pad, contact, waypoints, float(F_d[0]),
                         surface)
    if np.any(F_d <= 0.0):
        raise ValueError(
            f"task.force_amplitude: the {profile.kind} profile reaches "
            f"{float(np.min(F_d)):g} N; the desired normal force must stay "
            "> 0")
    law = contact.normal_model
    depth = np.array([float(law.depth_from_force(f, 0.0)) for f in F_d])
    depth_rate = F_d_rate / np.array([float(law.stiffness(d, 0.0))
                                      for d in depth])
    centre = np.array(pad.center_xy)
    R_WS = None
    if surface is None:
        p_WE = np.column_stack([centre + p2, pad.surface_height - depth])
        v_WE = np.column_stack([d1 * ds[:, None], -depth_rate])
        a_WE = np.column_stack([d2 * ds[:, None] ** 2 + d1 * dds[:, None],
                                np.zeros(s.size)])
        normals = np.tile([0.0, 0.0, 1.0], (s.size, 1))
    else:
        centre = surface.top[:2]
        normals = N_S
        _, _, dN = surface.frame(p_S)
        v_S = p_S1 * ds[:, None]
        p_WE = p_S - depth[:, None] * N_S
        v_WE = (v_S - depth_rate[:, None] * N_S
                - depth[:, None] * np.einsum("kij,kj->ki", dN, v_S))
        a_WE = p_S2 * ds[:, None] ** 2 + p_S1 * dds[:, None]
        R_WS = surface.local_frames(N_S)
        w_WS = surface.frame_rates(p_S, v_S)
    force = np.array([ops.stack(contact_force(
        float(F_d[i]), ops.as_vec3(v_WE[i]), tuple(normals[i]),
        float(kappa[i]), contact)) for i in range(s.size)])
    dt = times[1] - times[0]
    q, qdot = _arm_reference(robot, p_WE, dt, R_WS)
    context = robot.plant.CreateDefaultContext()
    x = np.array([consistent_state(robot, contact, q[i], qdot[i], F_d[i],
                                   float(kappa[i]), tuple(normals[i]),
                                   context=context, dt=dt)
                  for i in range(s.size)])
    return Reference(path, times, p_WE, v_WE, a_WE, F_d, force, kappa,
                     kappa_ds * ds, q, qdot, x, q[0].copy(),
                     waypoints_xy=None if waypoints is None
                     else centre + np.asarray(waypoints.xy),
                     R_WS=R_WS,
                     p_surface=None if surface is None else p_S,
                     w_WS=None if surface is None else w_WS,
                     v_surface=None if surface is None else v_S)


def _check_tilt(surface: Surface, N: np.ndarray) -> None:
    """At the knots (the config checks the path's extent): the normal
    within :data:`~drake_softcto.problem.config.MAX_TILT_DEG` of
    vertical."""
    tilt = float(np.degrees(np.arccos(np.clip(np.min(N[:, 2]), -1, 1))))
    if tilt > MAX_TILT_DEG:
        raise ValueError(
            f"the path tilts the {surface.kind}'s normal by {tilt:.0f} deg "
            f"from vertical (valid <= {MAX_TILT_DEG:.0f}; a smaller "
            "task.size or a larger surface.radius)")


def _check_reachable(robot: RobotModel, pad: PadParameters,
                     contact: ContactParameters, waypoints: Waypoints,
                     normal_force: float, surface: Surface | None = None
                     ) -> None:
    """Each waypoint within the arm's reach, tool down (on a curved
    ``surface``: the waypoint carried onto it, the tool along its normal)
    at the depth of ``normal_force`` (``ValueError`` naming the row)."""
    depth = float(contact.normal_model.depth_from_force(normal_force, 0.0))
    context = robot.plant.CreateDefaultContext()
    centre = np.array(pad.center_xy)
    xy_all = np.asarray(waypoints.xy, dtype=float)
    if surface is not None:
        zero = np.zeros_like(xy_all)
        p_S, _, _, N = surface.embed(xy_all, zero, zero)
        targets, frames = p_S - depth * N, surface.local_frames(N)
    for row, xy in enumerate(xy_all, start=1):
        R_WT = None
        if surface is None:
            target = np.append(centre + xy, pad.surface_height - depth)
        else:
            target, R_WT = targets[row - 1], RotationMatrix(frames[row - 1])
        try:
            solve_tip_ik(robot, target, R_WT, context=context)
        except ValueError:
            raise ValueError(
                f"{waypoints.source}: row {row}: waypoint ({xy[0]:g}, "
                f"{xy[1]:g}) m is out of the iiwa14's reach with the tool "
                + ("pointing down" if surface is None else
                   f"along the {surface.kind}'s normal")) from None


def _check_on_pad(path: str, size: float, pad: PadParameters,
                  radius: float) -> None:
    half = {"line": (0.0, size / 2), "circle": (size, size),
            "eight": (size, size / 2)}[path]
    margin = radius  # keep the contact patch well inside the pad
    for axis, (extent, pad_size) in enumerate(zip(half, pad.size_xy,
                                                  strict=True)):
        if extent + margin > pad_size / 2:
            raise ValueError(
                f"task.size = {size:g} m makes the {path} leave the pad "
                f"(needs {extent + margin:.3f} m of the pad's half size "
                f"{pad_size / 2:.3f} m along {'xy'[axis]})")


def _arm_reference(robot: RobotModel, p_WE: np.ndarray, dt: float,
                   R_WT: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Drake's IK at the first knot, exact minimum-norm tracking of the
    path from there (:func:`~drake_softcto.robot.kinematics.
    track_tip_path`), and backward-difference joint rates ``qdot_i = (q_i
    - q_{i-1}) / dt`` (``qdot_0 = 0``: the path starts at rest), so that
    the arm's reference is a rollout of the semi-implicit step ``q+ = q +
    dt qdot+``."""
    context = robot.plant.CreateDefaultContext()
    if R_WT is None:
        q_start = solve_tip_ik(robot, p_WE[0], context=context)
        q = track_tip_path(robot, p_WE, q_start, context=context)
    else:  # the tool's axis along the surface's normal, knot by knot
        q_start = solve_tip_ik(robot, p_WE[0], RotationMatrix(R_WT[0]),
                               context=context)
        q = track_tip_path(robot, p_WE, q_start,
                           [RotationMatrix(R) for R in R_WT],
                           context=context)
    for i in range(1, q.shape[0]):
        if np.max(np.abs(q[i] - q[i - 1])) > 0.2:
            raise ValueError(
                f"the path is not reachable smoothly: the arm's posture "
                f"jumps by {np.max(np.abs(q[i] - q[i - 1])):.2f} rad between "
                f"knots {i - 1} and {i} (target "
                f"{np.round(p_WE[i], 3).tolist()})")
    qdot = np.zeros_like(q)
    qdot[1:] = np.diff(q, axis=0) / dt
    return q, qdot


def reference_inputs(dynamics, reference: Reference) -> np.ndarray:
    """Inputs that realize the reference step by step (knots 0..N-1):
    inverse dynamics of the discrete step
    (:meth:`~drake_softcto.paper.dynamics.DiscreteDynamics.
    inverse_dynamics_input`)."""
    x = reference.x
    return np.array([dynamics.inverse_dynamics_input(x[i], x[i + 1], i)
                     for i in range(reference.horizon)])


def state_error(x: np.ndarray, reference: Reference) -> dict:
    """RMS errors of a trajectory against the reference (for reports)."""
    return {
        "path_rmse_m": float(np.sqrt(np.mean(np.sum(
            (x[:, L.P_E] - reference.p_WE) ** 2, axis=1)))),
        "normal_force_rmse_N": float(np.sqrt(np.mean(
            (x[:, L.F][:, 2] - reference.normal_force) ** 2))),
    }
