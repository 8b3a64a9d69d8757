"""The cost of the optimal control problem (paper Eq. prime_objective).

Per knot ``k`` (inputs at ``k < N``; the terminal knot ``N`` carries the
state terms times ``cost.terminal_factor``), with ``1/2 r' W r`` for each
residual ``r``. The targets depend on ``cost.objective``
(:class:`CostTargets`):

``task_space`` (default, the paper's objective)
    force ``F_e - F_ref`` with ``F_ref = [friction of the desired motion;
    F_d(t)]``, the tip ``p_E - p_d``, ``v_E - v_d`` (the path and its
    analytic velocity), the tool pointing down, effort ``u - u_hold``
    (the input that holds the start state still: the paper's ``u' R u``
    would fight the torques that hold the arm up), and a weak posture
    regularization ``q - q_nom`` toward one nominal posture (the start
    posture) with ``qdot`` toward 0: nothing here is a rollout of the
    model, so the optimum is not known in advance;
``trajectory``
    every term tracks the per-knot IK trajectory (``x_ref``, and the
    inputs ``u_ref`` that realize it step by step): a rollout of the
    model, whose optimum the reference itself nearly is; an explicit
    option, for comparison.

Terms:

force tracking
    weights ``(w_t, w_t, w_n)`` on the tangential and normal components.
    The tangential target is not the paper's 0: that would penalize the
    very friction the motion causes, so that an optimizer meets it by not
    moving;
tool tracking
    ``p_E``, ``v_E``, ``rpy`` and ``rpy_dot`` of the free tool: in the
    paper the tool's own state never enters the cost (only ``FK(x_M)``
    does), which leaves it free to drift while the coupling is being met;
pose tracking
    the paper's ``W_p |FK(x_M) - x_e^d|`` for the arm's tool tip, with the
    smooth norm ``W_p (sqrt(|e|^2 + delta^2) - delta)`` (``delta =
    cost.pose_tracking_smoothing``; quadratic near zero, linear far away,
    convex), and ``1/2 w_R |log(R_FK R_d^T)|^2`` for its orientation
    (``R_d = I``: tool pointing down; on a curved surface the local
    frame ``R_WS`` of the path, the tool's axis along the normal, and the
    force components in that frame);
regularization
    ``1/2 w_q |q - q_target|^2`` (the 7-dof arm would otherwise drift in
    its self-motion, which no pose term sees), ``1/2 w |qdot -
    qdot_target|^2`` and ``1/2 (u - u_target)' R (u - u_target)``.

Derivatives are Gauss-Newton (``J' W J``) except for the smooth norm,
whose exact Hessian is positive semidefinite.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from drake_softcto.paper import layout as L
from drake_softcto.problem import so3
from drake_softcto.problem.config import CostConfig
from drake_softcto.problem.references import Reference
from drake_softcto.robot.frame_kinematics import Kinematics


def _weighted_gram(A: np.ndarray, w: np.ndarray, B: np.ndarray
                   ) -> np.ndarray:
    """``A_k' diag(w) B_k`` per knot (batched matmul: ``einsum`` with
    three operands is ~10x slower at these sizes)."""
    return np.swapaxes(A, 1, 2) @ (w[:, None] * B)


def _orientation_error(R_WT: np.ndarray, R_d: np.ndarray | None
                       ) -> np.ndarray:
    """``log(R_WT R_d')`` per knot (``R_d = I`` when None)."""
    return so3.log(R_WT if R_d is None else R_WT @ np.swapaxes(R_d, 1, 2))


def fk_pose_cost(kin: Kinematics, p_target: np.ndarray,
                 w: CostConfig, orientation_weight: float | None = None,
                 R_d: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Per-knot pose terms of the arm's tool frame (module docstring):
    the smooth norm ``W_p (sqrt(|e|^2 + delta^2) - delta)`` of the tip
    error, and ``1/2 w_R |log(R_WT R_d')|^2`` (``R_d``: the surface's
    local frames on a curved surface, else ``I``)."""
    e = kin.p_WE - p_target
    delta = w.pose_tracking_smoothing
    w_R = (w.orientation_tracking if orientation_weight is None
           else orientation_weight)
    theta = _orientation_error(kin.R_WT, R_d)
    return (w.pose_tracking * (np.sqrt(np.sum(e * e, axis=1) + delta**2)
                               - delta),
            0.5 * w_R * np.sum(theta * theta, axis=1))


def fk_pose_cost_derivatives(kin: Kinematics, p_target: np.ndarray,
                             w: CostConfig,
                             orientation_weight: float | None = None,
                             R_d: np.ndarray | None = None) -> tuple:
    """Derivatives of :func:`fk_pose_cost`'s two terms: the position
    term's gradient (n, 14) and Hessian (n, 14, 14) w.r.t. the arm states
    (the smooth norm's exact, PSD Hessian through ``dp/dx``), the
    orientation term's (n, 7) and (n, 7, 7) w.r.t. ``q`` (Gauss-Newton,
    ``d log(R R_d') = J_l^-1 J_w dq``: ``R_d`` is constant)."""
    e = kin.p_WE - p_target
    delta = w.pose_tracking_smoothing
    root = np.sqrt(np.sum(e * e, axis=1) + delta**2)
    g_e = w.pose_tracking * e / root[:, None]
    H_e = w.pose_tracking * (
        np.eye(3)[None] / root[:, None, None]
        - np.einsum("ki,kj->kij", e, e) / root[:, None, None] ** 3)
    J_p = kin.p_WE_x  # (n1, 3, 14)
    g = np.einsum("kij,ki->kj", J_p, g_e)
    H = np.swapaxes(J_p, 1, 2) @ H_e @ J_p
    theta = _orientation_error(kin.R_WT, R_d)
    J_theta = so3.left_jacobian_inverse(theta) @ kin.angular_jacobian()
    w_R = (w.orientation_tracking if orientation_weight is None
           else orientation_weight)
    return (g, H, w_R * np.einsum("kiq,ki->kq", J_theta, theta),
            w_R * (np.swapaxes(J_theta, 1, 2) @ J_theta))


@functools.lru_cache(maxsize=8)
def _identities(n: int) -> np.ndarray:
    """``n`` identity rotations (n, 3, 3), read-only (the plane's local
    frames; copied for the kernels, which take writable arrays)."""
    R = np.repeat(np.eye(3)[None], n, axis=0)
    R.flags.writeable = False
    return R


@dataclass
class CostTargets:
    """Per-knot targets of the cost terms (module docstring)."""

    force: np.ndarray  # (N+1, 3)
    p_WE: np.ndarray  # (N+1, 3)
    v_WE: np.ndarray  # (N+1, 3)
    q: np.ndarray  # (N+1, 7)
    qdot: np.ndarray  # (N+1, 7)
    u: np.ndarray  # (N, 13)
    #: On a curved surface, the local frames ``R_WS`` (N+1, 3, 3): the
    #: tool's desired orientation and the force components' frame (None:
    #: the plane's identity).
    R_WS: np.ndarray | None = None
    #: Their angular velocity (N+1, 3), the tool's target (None: 0).
    w_WS: np.ndarray | None = None
    #: The arm's self-motion direction at each knot (N+1, 7; unit, the
    #: null space of the tool's Jacobian at the reference posture; None:
    #: no self-motion term).
    self_motion: np.ndarray | None = None

    @classmethod
    def of(cls, objective: str, reference: Reference,
           u_hold: np.ndarray | None = None) -> CostTargets:
        """The targets of ``cost.objective`` (``u_hold`` for
        ``task_space``, ``reference.u`` for ``trajectory``)."""
        ref, n1 = reference, reference.horizon + 1
        if objective == "task_space":
            return cls(ref.force, ref.p_WE, ref.v_WE,
                       np.tile(ref.q_nominal, (n1, 1)), np.zeros((n1, 7)),
                       np.tile(u_hold, (n1 - 1, 1)), ref.R_WS, ref.w_WS)
        if objective == "trajectory":
            return cls(ref.x[:, L.F], ref.p_WE, ref.x[:, L.V_E], ref.q,
                       ref.qdot, ref.u)
        raise ValueError("cost.objective must be task_space or trajectory "
                         f"(got {objective!r})")


class _KnotCost:
    """What both models' costs share: the weights, the targets, the
    terminal knot's factor and the knot indices of a (partial)
    trajectory."""

    def __init__(self, weights: CostConfig, reference: Reference,
                 targets: CostTargets):
        self.w = weights
        self.ref = targets
        n = reference.horizon
        self.horizon = n
        self.knot_weight = np.ones(n + 1)
        self.knot_weight[n] = weights.terminal_factor
        self.W_F = np.array([weights.tangential_force,
                             weights.tangential_force, weights.normal_force])
        #: ``R`` on ``(W_u, tau)``: wrench torque, force, joint torques.
        self.R = np.concatenate([np.full(3, weights.wrench_torque),
                                 np.full(3, weights.wrench_force),
                                 np.full(7, weights.joint_torque)])

    def _knots(self, x: np.ndarray, knots) -> np.ndarray:
        if knots is None:
            return np.arange(x.shape[0])
        knots = np.atleast_1d(np.asarray(knots, dtype=int))
        if knots.shape[0] != x.shape[0]:
            raise ValueError(f"{knots.shape[0]} knots for {x.shape[0]} "
                             "states")
        return knots


class TrackingCost(_KnotCost):
    """Cost terms of the module docstring, vectorized over knots."""

    def _state_residuals(self, x: np.ndarray, k: np.ndarray):
        """(residual, weight, state slice) of the state terms at knots k."""
        ref, w = self.ref, self.w
        return [
            (x[:, L.F] - ref.force[k], self.W_F, L.F),
            (x[:, L.P_E] - ref.p_WE[k], w.tip_position, L.P_E),
            (x[:, L.V_E] - ref.v_WE[k], w.tip_velocity, L.V_E),
            (x[:, L.RPY], w.tool_orientation, L.RPY),
            (x[:, L.RPY_DOT], w.tool_angular_velocity, L.RPY_DOT),
            (x[:, L.Q] - ref.q[k], w.joint_posture, L.Q),
            (x[:, L.V] - ref.qdot[k], w.joint_velocity, L.V),
        ]

    def _input_knots(self, k: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Positions in ``k`` of the knots that carry an input."""
        rows = np.flatnonzero(k < self.horizon)
        if rows.shape[0] != u.shape[0]:
            raise ValueError(f"{u.shape[0]} inputs for the {rows.shape[0]} "
                             "non-terminal knots")
        return rows

    def calc(self, x: np.ndarray, u: np.ndarray, kin: Kinematics,
             knots=None) -> np.ndarray:
        """Cost per knot; the inputs' cost is in the knots before N.

        By default ``x`` holds knots 0..N and ``u`` 0..N-1; with ``knots``
        (indices), ``x`` holds those knots and ``u`` the inputs of the
        ones before N, in order.
        """
        k = self._knots(x, knots)
        cost = np.zeros(x.shape[0])
        for r, weight, _ in self._state_residuals(x, k):
            cost += 0.5 * np.sum(weight * r * r, axis=1)
        position, orientation = fk_pose_cost(kin, self.ref.p_WE[k], self.w)
        cost += position
        cost += orientation
        cost *= self.knot_weight[k]
        rows = self._input_knots(k, u)
        du = u - self.ref.u[k[rows]]
        cost[rows] += 0.5 * np.sum(self.R * du * du, axis=1)
        return cost

    def calc_diff(self, x: np.ndarray, u: np.ndarray, kin: Kinematics,
                  knots=None) -> tuple:
        """``(l_x, l_u, l_xx, l_uu)`` (l_ux is zero); ``knots`` as in
        :meth:`calc`."""
        k = self._knots(x, knots)
        n1 = x.shape[0]
        l_x = np.zeros((n1, L.NX))
        l_xx = np.zeros((n1, L.NX, L.NX))
        for r, weight, sl in self._state_residuals(x, k):
            l_x[:, sl] += weight * r
            idx = np.arange(sl.start, sl.stop)
            l_xx[:, idx, idx] += weight
        g, H, g_R, H_R = fk_pose_cost_derivatives(kin, self.ref.p_WE[k],
                                                  self.w)
        l_x[:, L.ARM] += g
        l_xx[:, L.ARM, L.ARM] += H
        l_x[:, L.Q] += g_R
        l_xx[:, L.Q, L.Q] += H_R
        l_x *= self.knot_weight[k, None]
        l_xx *= self.knot_weight[k, None, None]
        du = u - self.ref.u[k[self._input_knots(k, u)]]
        l_u = self.R * du
        l_uu = np.zeros((u.shape[0], L.NU, L.NU))
        idu = np.arange(L.NU)
        l_uu[:, idu, idu] = self.R
        return l_x, l_u, l_xx, l_uu


class WeldedTrackingCost(_KnotCost):
    """The cost of the module docstring on the welded model (17 states,
    7 torques; :mod:`drake_softcto.welded.problem`).

    The free tool's terms act on the arm's FK: the tip position (the
    quadratic ``tip_position`` term besides the smooth pose norm) and
    velocity, the tool frame's orientation (``tool_orientation`` on ``log
    R_WT``, with ``orientation_tracking``) and angular velocity. The
    effort term is the paper's ``R`` on ``(W_u, tau)``, with the flange
    wrench ``W_u(x, u)`` recovered from the step (Gauss-Newton through its
    Jacobian, hence an ``l_ux``). ``targets.u`` holds ``[W_hold,
    tau_hold]``.
    """

    def __init__(self, weights: CostConfig, reference: Reference,
                 targets: CostTargets):
        super().__init__(weights, reference, targets)
        self.R_W, self.R_tau = self.R[:6], self.R[6:]
        self.w_R = weights.orientation_tracking + weights.tool_orientation
        w = weights
        #: The weights as :mod:`~drake_softcto.problem.cost_kernels`
        #: reads them: force, the state terms, the pose terms, effort.
        self._kernel_weights = (
            self.W_F,
            np.array([w.tip_position, w.tip_velocity,
                      w.tool_angular_velocity, w.joint_posture,
                      w.joint_velocity], dtype=float),
            np.array([w.pose_tracking, w.pose_tracking_smoothing,
                      self.w_R]),
            np.ascontiguousarray(self.R_W), np.ascontiguousarray(self.R_tau))

    def _R_d(self, k: np.ndarray) -> np.ndarray | None:
        R_WS = self.ref.R_WS
        return None if R_WS is None else R_WS[k]

    def _residuals(self, x: np.ndarray, kin: Kinematics, k: np.ndarray,
                   jacobians: bool = True):
        """(residual, weight, d residual / d x or None) of the state
        terms at knots ``k``."""
        ref, w, n1 = self.ref, self.w, x.shape[0]
        eye = np.zeros((n1, 3, 17))
        eye[:, :, 14:17] = np.eye(3)
        arm = np.zeros((n1, 7, 17))
        arm[:, :, :7] = np.eye(7)
        rate = np.zeros((n1, 7, 17))
        rate[:, :, 7:14] = np.eye(7)

        def fk(J14):
            if not jacobians:
                return None
            out = np.zeros((n1, J14.shape[1], 17))
            out[:, :, :14] = J14
            return out

        force = (x[:, 14:17] - ref.force[k], self.W_F, eye)
        if ref.R_WS is not None:  # the components in the local frame
            R_T = np.swapaxes(ref.R_WS[k], 1, 2)
            force = (np.einsum("kij,kj->ki", R_T, force[0]), self.W_F,
                     R_T @ eye)
        terms = [
            force,
            (kin.p_WE - ref.p_WE[k], w.tip_position, fk(kin.p_WE_x)),
            (kin.v_WE - ref.v_WE[k], w.tip_velocity,
             fk(kin.V_WE_x[:, 3:]) if jacobians else None),
            (x[:, :7] - ref.q[k], w.joint_posture, arm),
            (x[:, 7:14] - ref.qdot[k], w.joint_velocity, rate),
        ]
        terms.insert(3, (kin.w_WT if ref.w_WS is None
                         else kin.w_WT - ref.w_WS[k],
                         w.tool_angular_velocity,
                         fk(kin.V_WE_x[:, :3]) if jacobians else None))
        motion = self._self_motion(x, k)
        if motion is not None:
            r, n_k, weight = motion
            J = np.zeros((x.shape[0], 1, 17))
            J[:, 0, 7:14] = n_k
            terms.append((r[:, None], weight, J))
        return terms

    def _self_motion(self, x: np.ndarray, k: np.ndarray):
        """(residual, ``n_k``, weight) of the self-motion term, ``r_k =
        n_k' (qdot_k - qdot_ref)`` with ``n_k`` the null space of the
        tool's Jacobian at knot ``k``'s reference posture (constant per
        knot: the term is an exact quadratic), or None without it. The
        task's terms see the tool only, the posture and joint-rate terms
        are weak; without this one the DDP gains put a force error's
        torque into the self-motion, where it is cheapest, and the arm
        swings along its null space in the station (docs/results/
        mpc.md, "The plan's own gains and the arm's self-motion")."""
        n = self.ref.self_motion
        if n is None or self.w.self_motion_velocity == 0.0:
            return None
        n = n[k]
        r = np.einsum("ki,ki->k", n, x[:, 7:14] - self.ref.qdot[k])
        return r, n, self.w.self_motion_velocity

    def _kernel_arguments(self, x: np.ndarray, u: np.ndarray,
                          kin: Kinematics, k: np.ndarray) -> tuple:
        """The arrays :mod:`~drake_softcto.problem.cost_kernels` reads:
        the kinematics' values, the targets at knots ``k``, the local
        frames (identity on the plane), the knots' factors."""
        ref, n1 = self.ref, x.shape[0]
        c = np.ascontiguousarray
        curved = ref.R_WS is not None
        R_d = ref.R_WS[k] if curved else _identities(n1).copy()
        w_t = ref.w_WS[k] if ref.w_WS is not None else np.zeros((n1, 3))
        return ((c(x), c(u), c(kin.p_WE), c(kin.v_WE), c(kin.w_WT),
                 c(kin.R_WT)),
                (ref.force[k], ref.p_WE[k], ref.v_WE[k], c(w_t), ref.q[k],
                 ref.qdot[k], ref.u[k[:u.shape[0]]], c(R_d), curved,
                 self.knot_weight[k], *self._kernel_weights))

    def calc(self, x: np.ndarray, u: np.ndarray, kin: Kinematics,
             wrench: np.ndarray, knots=None) -> np.ndarray:
        """Cost per knot (knots 0..N, inputs 0..N-1; or the knots
        ``knots``, the inputs those of the first ``u.shape[0]``), by
        :func:`~drake_softcto.problem.cost_kernels.cost_values`
        (:meth:`calc_numpy` the reference)."""
        from drake_softcto.problem import cost_kernels

        k = self._knots(x, knots)
        values, rest = self._kernel_arguments(x, u, kin, k)
        cost = np.empty(x.shape[0])
        if not cost_kernels.cost_values(
                *values, np.ascontiguousarray(wrench, dtype=float), *rest,
                cost):
            raise ValueError("rotation error too close to pi for the SO(3) "
                             "log")
        motion = self._self_motion(x, k)
        if motion is not None:  # (outside the kernel: one dot a knot)
            r, _, weight = motion
            cost += 0.5 * weight * self.knot_weight[k] * r**2
        return cost

    def calc_diff(self, x: np.ndarray, u: np.ndarray, kin: Kinematics,
                  wrench: np.ndarray, wrench_x: np.ndarray,
                  wrench_u: np.ndarray, knots=None) -> tuple:
        """``(l_x, l_u, l_xx, l_uu, l_ux)``, Gauss-Newton but for the
        smooth pose norm (exact); ``knots`` as in :meth:`calc`; by
        :func:`~drake_softcto.problem.cost_kernels.cost_derivatives`
        (:meth:`calc_diff_numpy` the reference)."""
        from drake_softcto.problem import cost_kernels

        k = self._knots(x, knots)
        n1, n = x.shape[0], u.shape[0]
        values, rest = self._kernel_arguments(x, u, kin, k)
        c = np.ascontiguousarray
        out = (np.zeros((n1, 17)), np.zeros((n, 7)),
               np.zeros((n1, 17, 17)), np.zeros((n, 7, 7)),
               np.zeros((n, 7, 17)))
        if not cost_kernels.cost_derivatives(
                *values, c(kin.p_WE_x), c(kin.V_WE_x),
                c(wrench, dtype=float), c(wrench_x, dtype=float),
                c(wrench_u, dtype=float), *rest, *out):
            raise ValueError("rotation error too close to pi for the SO(3) "
                             "log")
        motion = self._self_motion(x, k)
        if motion is not None:
            r, n_k, weight = motion
            scale = weight * self.knot_weight[k]
            out[0][:, 7:14] += (scale * r)[:, None] * n_k
            out[2][:, 7:14, 7:14] += scale[:, None, None] * np.einsum(
                "ki,kj->kij", n_k, n_k)
        return out

    def calc_numpy(self, x: np.ndarray, u: np.ndarray, kin: Kinematics,
                   wrench: np.ndarray, knots=None) -> np.ndarray:
        """:meth:`calc` in numpy (the reference of the compiled one)."""
        k = self._knots(x, knots)
        cost = np.zeros(x.shape[0])
        for r, weight, _ in self._residuals(x, kin, k, jacobians=False):
            cost += 0.5 * np.sum(weight * r * r, axis=1)
        cost += sum(fk_pose_cost(kin, self.ref.p_WE[k], self.w, self.w_R,
                                 self._R_d(k)))
        cost *= self.knot_weight[k]
        n = u.shape[0]
        e_W = wrench - self.ref.u[k[:n], :6]
        e_tau = u - self.ref.u[k[:n], 6:]
        cost[:n] += 0.5 * (np.sum(self.R_W * e_W * e_W, axis=1)
                           + np.sum(self.R_tau * e_tau * e_tau, axis=1))
        return cost

    def calc_diff_numpy(self, x: np.ndarray, u: np.ndarray,
                        kin: Kinematics, wrench: np.ndarray,
                        wrench_x: np.ndarray, wrench_u: np.ndarray,
                        knots=None) -> tuple:
        """:meth:`calc_diff` in numpy (the reference of the compiled
        one)."""
        k = self._knots(x, knots)
        n1, n = x.shape[0], u.shape[0]
        l_x = np.zeros((n1, 17))
        l_xx = np.zeros((n1, 17, 17))
        for r, weight, J in self._residuals(x, kin, k):
            wr = weight * r
            l_x += np.einsum("kri,kr->ki", J, wr)
            l_xx += _weighted_gram(J, np.broadcast_to(weight, r.shape[1:]),
                                   J)
        g, H, g_R, H_R = fk_pose_cost_derivatives(kin, self.ref.p_WE[k],
                                                  self.w, self.w_R,
                                                  self._R_d(k))
        l_x[:, :14] += g
        l_xx[:, :14, :14] += H
        l_x[:, :7] += g_R
        l_xx[:, :7, :7] += H_R
        l_x *= self.knot_weight[k, None]
        l_xx *= self.knot_weight[k, None, None]
        e_W = self.R_W * (wrench - self.ref.u[k[:n], :6])
        l_x[:n] += np.einsum("kwi,kw->ki", wrench_x, e_W)
        l_xx[:n] += _weighted_gram(wrench_x, self.R_W, wrench_x)
        l_u = (self.R_tau * (u - self.ref.u[k[:n], 6:])
               + np.einsum("kwu,kw->ku", wrench_u, e_W))
        l_uu = _weighted_gram(wrench_u, self.R_W, wrench_u)
        l_uu[:, np.arange(7), np.arange(7)] += self.R_tau
        l_ux = _weighted_gram(wrench_u, self.R_W, wrench_x)
        return l_x, l_u, l_xx, l_uu, l_ux
