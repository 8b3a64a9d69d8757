"""The projection block's sets (paper Eqs. joint_limit, wrench_limit,
centripetal_force) and their exact projections.

Constrained components (``z = (S_x x, S_u u)``, :data:`STATE_COMPONENTS`,
:data:`INPUT_COMPONENTS`):

* joint positions ``q`` in the model's limits (less a margin) and, if
  enabled, joint rates ``qdot`` in the velocity limits: boxes;
* the wrench ``W_u`` in ``[-W_max, W_max]`` (torque and force limits) and
  the joint torques ``tau_u`` in the effort limits: boxes;
* the contact set on ``(v_E, F_e)``::

      F_min <= N.F <= F_max                  (contact kept, force bounded)
      m |kappa| |v_t|^2 <= mu N.F + G        (centripetal friction)

  with ``v_t`` the tangential tip velocity, ``kappa`` the path's signed
  curvature at the knot (straight segments give ``mu N.F + G >= 0``) and
  ``G`` the rolling friction. It is convex in ``(|v_t|, N.F)``.

Projections are exact and in the scaled norm of the ADMM (each component
divided by its scale): saturation onto the boxes; onto the contact set, a
2-D problem in ``(s, f) = (|v_t|, N.F)`` (the other components do not
move) whose solution lies on the friction boundary ``a s^2 = mu f + G``
(a 1-D monotone root solve for the multiplier), on ``f = F_min`` or ``f
= F_max``, or at a corner of the friction boundary with either: the
nearest feasible candidate of these (the set is convex).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from drake_softcto.linalg import max_keep_nan
from drake_softcto.paper import layout as L

#: Root-solve iterations of the friction-boundary projection (bisection
#: on a monotone function; 60 halvings reach round-off).
BISECTION_STEPS = 60


@dataclass
class ConstraintSets:
    """Bounds and parameters of the sets (natural units)."""

    q_lower: np.ndarray
    q_upper: np.ndarray
    v_limit: np.ndarray | None
    wrench_limit: np.ndarray  # (6,) [torque x3, force x3]
    effort_limit: np.ndarray  # (7,)
    min_normal_force: float
    friction_coefficient: float
    rolling_friction: float
    tool_mass: float
    kappa: np.ndarray  # (N+1,)
    #: The surface's normal: (3,), or per knot (N+1, 3) on a curved
    #: surface (the reference path's: the contact rows in its frame).
    normal: np.ndarray = None
    max_normal_force: float = np.inf

    def normals(self, n: int, knots=None) -> np.ndarray:
        """The normal at ``knots`` (default ``0..n-1``) (n, 3)."""
        N = np.asarray(self.normal, dtype=float)
        if N.ndim == 1:  # (np.broadcast_to costs 4x more at these sizes)
            return np.repeat(N[None], n, axis=0)
        return N[np.arange(n) if knots is None else np.asarray(knots)]

    def __post_init__(self) -> None:
        if self.normal is None:
            self.normal = np.array([0.0, 0.0, 1.0])
        n_q = 14 if self.v_limit is not None else 7
        self.state_selection = np.concatenate([
            np.arange(n_q), np.arange(L.V_E.start, L.V_E.stop),
            np.arange(L.F.start, L.F.stop)])
        self.input_selection = np.arange(L.NU)
        # The paper's three penalties: joints (rho_j), contact (rho_f),
        # inputs (rho_u).
        self.state_blocks = np.concatenate([np.zeros(n_q, dtype=int),
                                            np.ones(6, dtype=int)])
        self.input_blocks = np.full(L.NU, 2, dtype=int)
        self._n_q = n_q
        self._box_lower = np.concatenate(
            [self.q_lower] + ([-self.v_limit] if n_q == 14 else []))
        self._box_upper = np.concatenate(
            [self.q_upper] + ([self.v_limit] if n_q == 14 else []))
        self._u_limit = np.concatenate([self.wrench_limit,
                                        self.effort_limit])

    def state_scale(self) -> np.ndarray:
        """Units of the constrained state components (the ADMM's scaled
        norm): 1 rad, 1 rad/s, 0.1 m/s, 1 N."""
        scales = [np.full(7, 1.0)]
        if self._n_q == 14:
            scales.append(np.full(7, 1.0))
        scales += [np.full(3, 0.1), np.full(3, 1.0)]
        return np.concatenate(scales)

    def input_scale(self) -> np.ndarray:
        """Units of the inputs: 0.1 N m, 1 N (wrench), 10 N m (joints)."""
        return np.concatenate([np.full(3, 0.1), np.full(3, 1.0),
                               np.full(7, 10.0)])

    # -- projections --------------------------------------------------------
    def limits(self) -> dict[str, np.ndarray]:
        """The bounds as arrays (for result files and figures): joint
        positions, rates (inf when not enforced), efforts, the wrench."""
        v = (self.v_limit if self.v_limit is not None
             else np.full(7, np.inf))
        return {"q_lower": self.q_lower.copy(),
                "q_upper": self.q_upper.copy(), "v_limit": np.array(v),
                "effort_limit": self.effort_limit.copy(),
                "wrench_limit": self.wrench_limit.copy()}

    @property
    def input_limit(self) -> np.ndarray:
        """``|u| <= limit`` (13,): wrench torque, force, joint effort."""
        return self._u_limit.copy()

    def project(self, zx: np.ndarray, zu: np.ndarray,
                project_inputs: bool = True) -> tuple:
        zx = zx.copy()
        n = self._n_q
        zx[:, :n] = np.clip(zx[:, :n], self._box_lower, self._box_upper)
        v, F = zx[:, n:n + 3], zx[:, n + 3:n + 6]
        scale = self.state_scale()
        v_new, F_new = self.project_contact(
            v, F, self.kappa[:zx.shape[0]], scale[n], scale[n + 3])
        zx[:, n:n + 3], zx[:, n + 3:n + 6] = v_new, F_new
        if project_inputs:
            zu = np.clip(zu, -self._u_limit, self._u_limit)
        return zx, zu

    def project_contact(self, v: np.ndarray, F: np.ndarray,
                        kappa: np.ndarray, v_scale: float, f_scale: float
                        ) -> tuple[np.ndarray, np.ndarray]:
        """Project (v, F) per knot onto the contact set (module docs)."""
        N = self.normals(v.shape[0])
        v_n = np.sum(v * N, axis=1)
        v_t = v - v_n[:, None] * N
        s0 = np.linalg.norm(v_t, axis=1)
        f0 = np.sum(F * N, axis=1)
        a = self.tool_mass * np.abs(kappa)
        mu, G, f_min = (self.friction_coefficient, self.rolling_friction,
                        self.min_normal_force)
        w_s, w_f = 1.0 / v_scale**2, 1.0 / f_scale**2
        s, f = _project_friction_set(s0, f0, a, mu, G, f_min, w_s, w_f,
                                     self.max_normal_force)
        ratio = np.divide(s, s0, out=np.ones_like(s), where=s0 > 0.0)
        v_new = v_n[:, None] * N + v_t * ratio[:, None]
        F_new = F + (f - f0)[:, None] * N
        return v_new, F_new

    # -- as nonlinear constraints (for the NLP transcription) ---------------
    def contact_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of the rows of :meth:`contact_constraints`."""
        return (np.array([self.min_normal_force, 0.0]),
                np.array([self.max_normal_force, np.inf]))

    def contact_constraints(self, v: np.ndarray, F: np.ndarray,
                            kappa: np.ndarray, knots=None) -> tuple:
        """Rows ``[N.F, mu N.F + G - m |kappa| |v_t|^2]`` per knot, within
        :meth:`contact_bounds` (``[F_min, F_max]`` and ``>= 0``), with
        ``dg/dv`` and ``dg/dF``: (n, 2), (n, 2, 3) twice. ``knots``: which
        knots the rows are (for a per-knot normal; default ``0..n-1``).
        Compiled (:func:`contact_rows`; :meth:`contact_constraints_numpy`
        is the reference)."""
        n = v.shape[0]
        g, g_v, g_F = np.empty((n, 2)), np.empty((n, 2, 3)), np.empty(
            (n, 2, 3))
        c = np.ascontiguousarray
        contact_rows(c(v, dtype=float), c(F, dtype=float),
                     c(kappa, dtype=float), c(self.normals(n, knots)),
                     self.tool_mass,
                     self.friction_coefficient, self.rolling_friction, g,
                     g_v, g_F)
        return g, g_v, g_F

    def contact_constraints_numpy(self, v: np.ndarray, F: np.ndarray,
                                  kappa: np.ndarray, knots=None) -> tuple:
        """:meth:`contact_constraints` in numpy (the reference)."""
        N = self.normals(v.shape[0], knots)
        f = np.sum(F * N, axis=1)
        v_t = v - np.sum(v * N, axis=1)[:, None] * N
        a = self.tool_mass * np.abs(kappa)
        mu = self.friction_coefficient
        g = np.stack([f, mu * f + self.rolling_friction
                      - a * np.sum(v_t * v_t, axis=1)], axis=1)
        g_v = np.zeros((v.shape[0], 2, 3))
        g_v[:, 1] = -2.0 * a[:, None] * v_t
        g_F = np.zeros((v.shape[0], 2, 3))
        g_F[:, 0], g_F[:, 1] = N, mu * N
        return g, g_v, g_F

    # -- activity -------------------------------------------------------------
    #: Names of the sets in :meth:`active_counts`.
    SET_NAMES = ("joint_positions", "joint_velocities", "effort",
                 "wrench_torque", "wrench_force", "min_normal_force",
                 "max_normal_force", "centripetal_friction")

    def active_counts(self, x: np.ndarray, u: np.ndarray,
                      tolerance: float = 1e-3) -> dict:
        """Active components of each set at a trajectory (knots 1..N,
        inputs 0..N-1): at or beyond a bound, or within ``tolerance``
        times the component's unit (:meth:`state_scale`,
        :meth:`input_scale`: 1 mrad, 1 mN, 0.1 mN m, ...) of it."""
        def near(value, lower, upper, scale):
            margin = np.minimum(value - lower, upper - value) / scale
            return int(np.count_nonzero(margin <= tolerance))

        q, v = x[1:, L.Q], x[1:, L.V]
        counts = {"joint_positions": near(q, self.q_lower, self.q_upper,
                                          1.0)}
        counts["joint_velocities"] = (
            near(v, -self.v_limit, self.v_limit, 1.0)
            if self.v_limit is not None else 0)
        units = self.input_scale()
        limit = self._u_limit
        for name, sl in (("wrench_torque", L.W_TAU),
                         ("wrench_force", L.W_FORCE),
                         ("effort", L.TAU_U)):
            counts[name] = near(u[:, sl], -limit[sl], limit[sl], units[sl])
        f, margin, a = self._contact_margins(x)
        counts["min_normal_force"] = int(np.count_nonzero(
            f - self.min_normal_force <= tolerance))
        counts["max_normal_force"] = int(np.count_nonzero(
            self.max_normal_force - f <= tolerance))
        counts["centripetal_friction"] = int(np.count_nonzero(
            (a > 0.0) & (margin <= tolerance)))
        return counts

    def _contact_margins(self, x: np.ndarray) -> tuple:
        """``(N.F, mu N.F + G - m |kappa| |v_t|^2, m |kappa|)`` at knots
        1..N of a trajectory."""
        N = self.normals(x.shape[0] - 1, np.arange(1, x.shape[0]))
        f = np.sum(x[1:, L.F] * N, axis=1)
        v = x[1:, L.V_E]
        v_t = v - np.sum(v * N, axis=1)[:, None] * N
        a = self.tool_mass * np.abs(self.kappa[1:x.shape[0]])
        margin = (self.friction_coefficient * f + self.rolling_friction
                  - a * np.sum(v_t * v_t, axis=1))
        return f, margin, a

    # -- violations ---------------------------------------------------------
    def violation(self, x: np.ndarray, u: np.ndarray) -> dict:
        """Largest violation of each set over knots 1..N (inputs 0..N-1),
        in natural units (rad, rad/s, N, N m). Compiled
        (:func:`violation_values`; :meth:`violation_numpy` is the
        reference)."""
        n = x.shape[0]
        c = np.ascontiguousarray
        out = np.empty(5)
        violation_values(
            c(x[1:, :self._n_q]), self._box_lower, self._box_upper,
            c(x[1:, L.F]), c(x[1:, L.V_E]),
            c(self.normals(n - 1, np.arange(1, n))),
            c(self.kappa[1:n], dtype=float), float(self.tool_mass),
            float(self.friction_coefficient), float(self.rolling_friction),
            c(u, dtype=float), self._u_limit, float(self.min_normal_force),
            float(self.max_normal_force), out)
        return dict(zip(VIOLATION_SETS, (float(v) for v in out),
                        strict=True))

    def violation_numpy(self, x: np.ndarray, u: np.ndarray) -> dict:
        """:meth:`violation` in numpy (the reference)."""
        z = x[1:, self.state_selection]
        n = self._n_q
        box = np.maximum(z[:, :n] - self._box_upper,
                         self._box_lower - z[:, :n])
        f, margin, _ = self._contact_margins(x)
        inputs = np.abs(u) - self._u_limit
        return {
            "joint_limits": float(max(np.max(box), 0.0)),
            "input_limits": float(max(np.max(inputs), 0.0)),
            "min_normal_force": float(max(np.max(self.min_normal_force - f),
                                          0.0)),
            "max_normal_force": float(max(np.max(f - self.max_normal_force),
                                          0.0)),
            "centripetal_friction": float(max(np.max(-margin), 0.0)),
        }


def _project_friction_set(s0, f0, a, mu, G, f_min, w_s, w_f,
                          f_max=np.inf):
    """Weighted projection onto ``{s >= 0, f_min <= f <= f_max, a s^2 <=
    mu f + G}``.

    Vectorized over knots. Candidates: the point itself, the friction
    boundary alone (multiplier root), ``f = f_min`` or ``f = f_max``
    alone, the corners of the friction boundary with both; the nearest
    feasible one is the projection (the set is convex).
    """
    s0 = np.asarray(s0, dtype=float)
    f0 = np.asarray(f0, dtype=float)
    a = np.broadcast_to(np.asarray(a, dtype=float), s0.shape)
    tol = 1e-12

    def feasible(s, f):
        return ((f >= f_min - tol) & (f <= f_max + tol)
                & (a * s * s <= mu * f + G + tol))

    def distance(s, f):
        return w_s * (s - s0) ** 2 + w_f * (f - f0) ** 2

    best_s, best_f = s0.copy(), f0.copy()
    best_d = np.where(feasible(s0, f0), 0.0, np.inf)

    # Friction boundary: s(eta) = w_s s0 / (w_s + 2 a eta),
    # f(eta) = f0 + mu eta / w_f; g(eta) = a s^2 - mu f - G decreases.
    def g(eta):
        s = w_s * s0 / (w_s + 2.0 * a * eta)
        return a * s * s - mu * (f0 + mu * eta / w_f) - G

    lo = np.zeros_like(s0)
    hi = np.ones_like(s0)
    need = g(lo) > 0.0
    if mu > 0.0:
        for _ in range(200):  # bracket: g(hi) <= 0
            grow = need & (g(hi) > 0.0)
            if not np.any(grow):
                break
            hi = np.where(grow, 2.0 * hi, hi)
        for _ in range(BISECTION_STEPS):
            mid = 0.5 * (lo + hi)
            positive = g(mid) > 0.0
            lo = np.where(positive, mid, lo)
            hi = np.where(positive, hi, mid)
        eta = hi
        s_a = w_s * s0 / (w_s + 2.0 * a * eta)
        f_a = f0 + mu * eta / w_f
        d_a = np.where(need & feasible(s_a, f_a), distance(s_a, f_a), np.inf)
        take = d_a < best_d
        best_s, best_f = np.where(take, s_a, best_s), np.where(take, f_a,
                                                               best_f)
        best_d = np.where(take, d_a, best_d)
    if mu == 0.0:  # s <= sqrt(G/a), f >= f_min, independently
        with np.errstate(divide="ignore", invalid="ignore"):
            s_cap = np.where(a > 0.0, np.sqrt(max(G, 0.0)
                                              / np.where(a > 0.0, a, 1.0)),
                             np.inf)
        s_m, f_m = np.minimum(s0, s_cap), np.clip(f0, f_min, f_max)
        d_m = np.where(feasible(s_m, f_m), distance(s_m, f_m), np.inf)
        take = d_m < best_d
        best_s = np.where(take, s_m, best_s)
        best_f = np.where(take, f_m, best_f)
        best_d = np.where(take, d_m, best_d)
    for bound in (f_min, f_max):
        if not np.isfinite(bound):
            continue
        # f = bound alone, then its corner with the friction boundary.
        f_b = np.full_like(s0, bound)
        d_b = np.where(feasible(s0, f_b), distance(s0, f_b), np.inf)
        take = d_b < best_d
        best_s = np.where(take, s0, best_s)
        best_f = np.where(take, f_b, best_f)
        best_d = np.where(take, d_b, best_d)
        with np.errstate(divide="ignore", invalid="ignore"):
            s_c = np.where(a > 0.0, np.sqrt(np.maximum(mu * bound + G, 0.0)
                                            / np.where(a > 0.0, a, 1.0)),
                           s0)
        s_c = np.minimum(s_c, s0)  # the corner never lengthens v_t
        d_c = np.where((a > 0.0) & feasible(s_c, f_b), distance(s_c, f_b),
                       np.inf)
        take = d_c < best_d
        best_s = np.where(take, s_c, best_s)
        best_f = np.where(take, f_b, best_f)
        best_d = np.where(take, d_c, best_d)
    return best_s, best_f


#: The sets of :meth:`ConstraintSets.violation`, in its order.
VIOLATION_SETS = ("joint_limits", "input_limits", "min_normal_force",
                  "max_normal_force", "centripetal_friction")


@njit(cache=True)
def _contact_terms(v, F, kappa, N, m, i):
    """At knot ``i``: the normal force ``N.F``, the tangential velocity
    ``v_t = v - (N.v) N`` (three components) and ``m |kappa|``."""
    N0, N1, N2 = N[i, 0], N[i, 1], N[i, 2]
    f = F[i, 0] * N0 + F[i, 1] * N1 + F[i, 2] * N2
    vn = v[i, 0] * N0 + v[i, 1] * N1 + v[i, 2] * N2
    return (f, v[i, 0] - vn * N0, v[i, 1] - vn * N1, v[i, 2] - vn * N2,
            m * abs(kappa[i]))


@njit(cache=True)
def violation_values(z, lower, upper, F, V, N, kappa, m, mu, G, u, u_limit,
                     f_min, f_max, out):
    """:meth:`ConstraintSets.violation` into ``out`` (5,), in the order of
    :data:`VIOLATION_SETS`: ``z`` the boxed states at knots 1..N, ``F``
    and ``V`` the force and tip velocity there, ``N`` their normals,
    ``kappa`` their curvatures, ``u`` the inputs; each largest violation
    floored at 0, NaN kept."""
    box = inputs = low = high = margin = -np.inf
    for i in range(z.shape[0]):
        for j in range(z.shape[1]):
            box = max_keep_nan(box, max(z[i, j] - upper[j],
                                        lower[j] - z[i, j]))
    for i in range(u.shape[0]):
        for j in range(u.shape[1]):
            inputs = max_keep_nan(inputs, abs(u[i, j]) - u_limit[j])
    for i in range(F.shape[0]):
        f, t0, t1, t2, a = _contact_terms(V, F, kappa, N, m, i)
        low = max_keep_nan(low, f_min - f)
        high = max_keep_nan(high, f - f_max)
        margin = max_keep_nan(
            margin, -(mu * f + G - a * (t0 * t0 + t1 * t1 + t2 * t2)))
    for k, value in enumerate((box, inputs, low, high, margin)):
        out[k] = value if value != value else max(value, 0.0)


@njit(cache=True)
def contact_rows(v, F, kappa, N, m, mu, G, g, g_v, g_F):
    """:meth:`ConstraintSets.contact_constraints` at n knots into ``g`` (n,
    2), ``g_v`` and ``g_F`` (n, 2, 3), with the knots' normals ``N`` (n,
    3)."""
    for i in range(v.shape[0]):
        f, t0, t1, t2, a = _contact_terms(v, F, kappa, N, m, i)
        N0, N1, N2 = N[i, 0], N[i, 1], N[i, 2]
        g[i, 0] = f
        g[i, 1] = mu * f + G - a * (t0 * t0 + t1 * t1 + t2 * t2)
        g_v[i, 0, 0] = g_v[i, 0, 1] = g_v[i, 0, 2] = 0.0
        g_v[i, 1, 0], g_v[i, 1, 1], g_v[i, 1, 2] = (-2.0 * a * t0,
                                                    -2.0 * a * t1,
                                                    -2.0 * a * t2)
        g_F[i, 0, 0], g_F[i, 0, 1], g_F[i, 0, 2] = N0, N1, N2
        g_F[i, 1, 0], g_F[i, 1, 1], g_F[i, 1, 2] = mu * N0, mu * N1, mu * N2


def warm_up() -> None:
    """Compile (or load from numba's cache) :func:`contact_rows` with the
    argument types of its calls."""
    z = np.zeros
    contact_rows(z((2, 3)), z((2, 3)), z(2), z((2, 3)), 1.0, 0.5, 0.0,
                 z((2, 2)), z((2, 2, 3)), z((2, 2, 3)))
    violation_values(z((2, 7)), z(7), z(7), z((2, 3)), z((2, 3)),
                     z((2, 3)), z(2), 1.0, 0.5, 0.0, z((2, 13)), z(13), 0.0,
                     1.0, z(5))
