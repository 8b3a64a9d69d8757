"""The discrete-time model ``x[i+1] = F(x[i], u[i])`` and its Jacobians.

Integrator (documented once here, used by every solver):

* arm block (14 states): semi-implicit Euler,
  ``qdot+ = qdot + dt qddot(q, qdot, u)``, ``q+ = q + dt qdot+``;
* tool + contact block (15 states): linearly implicit in the contact
  force with semi-implicit positions
  (:mod:`drake_softcto.robot.tool_contact_step`).

Both blocks update positions with end-of-step velocities, so the arm's
tool frame and the free tool can coincide at every knot (the coupling
constraint of the optimal control problem).

Stability bound. The stiff couplings (Hertz spring, friction, the
turning friction direction) are implicit: the step adds no growth to any
mode at any ``dt`` (tested: the discrete spectral radius never exceeds
``exp(max Re(lambda) dt)`` of the continuous linearization). What limits
``dt`` is the one unstable physical mode of the free tool, its tilt on the
tip: pushed from above its centre of mass it pivots with rate
``lambda = sqrt(F_max |r_CE| / I_t)`` (25/s at 5 N). The step, explicit in
the pose, tracks that growth within 10% per step up to ``lambda dt ~
1.4`` and within a factor 2 up to :data:`MAX_TILT_RATE_TIMES_DT`; beyond,
the plan's tool dynamics are not the tool's.
:func:`max_stable_time_step` returns that bound and
:class:`DiscreteDynamics` refuses a larger ``solver.dt``.

Derivatives (:meth:`DiscreteDynamics.linearize`): the arm block from one
AutoDiffXd inverse-dynamics pass per knot with closed-form input
Jacobians (:mod:`drake_softcto.robot.arm_dynamics`); the tool block from a
BatchDual pass over all knots at once. :meth:`linearize_naive` is the
reference: the same step with every variable an AutoDiffXd seeded on all
42 state and input variables, the arm through the AutoDiffXd dynamics
diagram.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.autodiffutils import InitializeAutoDiff

from drake_softcto.autodiff import BatchDual, ops
from drake_softcto.contact.force_model import ContactParameters
from drake_softcto.paper import layout as L
from drake_softcto.robot.arm_dynamics import (
    ArmDynamics,
    ArmKinematics,
    ArmLinearization,
    ParallelArmLinearizer,
)
from drake_softcto.robot.models import RobotModel
from drake_softcto.robot.tool_contact_step import (
    ContactStepError,
    tool_contact_step,
)
from drake_softcto.robot.tool_dynamics import (
    ToolInertia,
    angular_velocity_from_rpy_rates,
    tool_kinematics,
)

#: Largest ``lambda dt`` of the tool's tilt mode (module docstring).
MAX_TILT_RATE_TIMES_DT = 2.5


def max_stable_time_step(tool: ToolInertia, contact: ContactParameters,
                         max_normal_force: float) -> float:
    """Largest ``dt`` the discrete model accepts (module docstring)."""
    return MAX_TILT_RATE_TIMES_DT / tilt_rate(tool, max_normal_force)


def tilt_rate(tool: ToolInertia, normal_force: float) -> float:
    """Growth rate [1/s] of the free tool's tilt at this normal force."""
    r_CE = math.sqrt(sum(c * c for c in tool.p_CE_T))
    transverse = min(tool.inertia_T[0], tool.inertia_T[1])
    return math.sqrt(normal_force * r_CE / transverse)


@dataclass
class Linearization:
    """Stacked Jacobians of a trajectory.

    ``F_x`` (N, 29, 29) and ``F_u`` (N, 29, 13) of the step at knots
    0..N-1, ``x_next`` (N, 29) the steps' values, and ``arm``: the arm
    block with the tool-frame kinematics and their derivatives at knots
    0..N (:class:`~drake_softcto.robot.arm_dynamics.ArmLinearization`).
    """

    F_x: np.ndarray
    F_u: np.ndarray
    arm: ArmLinearization
    x_next: np.ndarray | None = None

    def kinematics(self, i: int) -> ArmKinematics:
        return self.arm.kinematics(i)


class DiscreteDynamics:
    """The 29-state discrete model of one planning problem.

    Args:
        robot: the arm-alone model (its ``tool`` parameters are used for
            the tool block).
        contact: the contact parameters.
        dt: time step [s] (``solver.dt``).
        horizon: number of intervals N (contexts are made for N+1 knots).
        kappa, kappa_rate: signed path curvature and its rate at the knots
            (length >= N; zeros for straight paths).
        surface_normal: N in world.
        max_normal_force: the largest normal force the plan may reach
            [N], for the stability bound (default 6 N: 1.2 x the default
            desired force).
        workers: processes for the arm derivatives (1 = inline).
        contact_step: ``implicit`` (the step equation solved) or
            ``linearly_implicit`` (one Newton step on it; see
            :func:`~drake_softcto.robot.tool_contact_step.
            tool_contact_step`).
    """

    def __init__(self, robot: RobotModel, contact: ContactParameters,
                 dt: float, horizon: int, kappa=None, kappa_rate=None,
                 surface_normal=(0.0, 0.0, 1.0),
                 max_normal_force: float = 6.0, workers: int = 1,
                 contact_step: str = "implicit"):
        if not (isinstance(horizon, int) and horizon >= 1):
            raise ValueError(f"solver.horizon must be an integer >= 1 "
                             f"(got {horizon!r})")
        self.tool = ToolInertia.from_parameters(robot.tool)
        self.contact = contact
        bound = max_stable_time_step(self.tool, contact, max_normal_force)
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"solver.dt must be > 0 (got {dt!r})")
        if dt > bound:
            raise ValueError(
                f"solver.dt = {dt:g} s exceeds the stability bound "
                f"{bound:.4g} s of the discrete tool model at normal forces "
                f"up to {max_normal_force:g} N (see drake_softcto.robot."
                "discrete); use a smaller solver.dt (a larger "
                "solver.horizon)")
        if contact_step not in ("implicit", "linearly_implicit"):
            raise ValueError("model.contact_step must be implicit or "
                             f"linearly_implicit (got {contact_step!r})")
        self.linearly_implicit = contact_step == "linearly_implicit"
        self.dt = float(dt)
        self.horizon = horizon
        self.max_time_step = bound
        self.robot = robot
        self.arm = ArmDynamics(robot, horizon + 1, self.dt)
        # The last end-of-step tip velocity solved at each knot: a warm
        # start for the implicit contact step (the result does not depend
        # on it; line-search trials and linearizations revisit each knot).
        self._v_warm = np.full((horizon + 1, 3), np.nan)
        self._parallel = ParallelArmLinearizer(self.arm, workers)
        self.N = tuple(float(c) for c in surface_normal)
        self.kappa = self._per_knot(kappa, "kappa")
        self.kappa_rate = self._per_knot(kappa_rate, "kappa_rate")
        self._naive = None

    def _per_knot(self, values, name: str) -> np.ndarray:
        if values is None:
            return np.zeros(self.horizon + 1)
        values = np.asarray(values, dtype=float)
        if values.shape[0] < self.horizon:
            raise ValueError(f"{name} needs {self.horizon} knot values "
                             f"(got {values.shape[0]})")
        if values.shape[0] == self.horizon:
            values = np.append(values, values[-1])
        return values

    # -- simulation ---------------------------------------------------------
    def step(self, x: np.ndarray, u: np.ndarray, knot: int = 0
             ) -> np.ndarray:
        """One step from knot ``knot`` (which selects kappa and contexts)."""
        x_next = np.empty(L.NX)
        q, v = x[L.Q], x[L.V]
        qddot, _ = self.arm.accelerations(knot, q, v, u[L.W_U], u[L.TAU_U])
        v_next = v + self.dt * qddot
        x_next[L.V] = v_next
        x_next[L.Q] = q + self.dt * v_next
        x_next[L.TOOL] = self._tool_step(x[L.TOOL].tolist(),
                                         u[L.W_U].tolist(), knot)
        return x_next

    def _warm(self, knot: int):
        if knot >= self._v_warm.shape[0]:
            return None
        guess = self._v_warm[knot]
        return None if np.isnan(guess[0]) else tuple(guess.tolist())

    def _tool_step(self, y: list, W: list, knot: int) -> list:
        out = tool_contact_step(
            tuple(y[0:3]), tuple(y[3:6]), tuple(y[6:9]), tuple(y[9:12]),
            tuple(y[12:15]), tuple(W[0:3]), tuple(W[3:6]),
            float(self.kappa[knot]), float(self.kappa_rate[knot]), self.dt,
            self.tool, self.contact, self.N, v_guess=self._warm(knot),
            linearly_implicit=self.linearly_implicit)
        if knot < self._v_warm.shape[0]:
            self._v_warm[knot] = out[2]
        return [c for part in out for c in part]

    def rollout(self, x0: np.ndarray, u_trj: np.ndarray) -> np.ndarray:
        """States at knots 0..N for inputs at knots 0..N-1."""
        x0 = L.check_state(x0, "x0")
        u_trj = L.check_input(u_trj, "u_trj")
        x_trj = np.empty((u_trj.shape[0] + 1, L.NX))
        x_trj[0] = x0
        for i, u in enumerate(u_trj):
            x_trj[i + 1] = self.step(x_trj[i], u, i)
        return x_trj

    def quasi_static_input(self, x: np.ndarray, knot: int = 0) -> np.ndarray:
        """Inputs that hold state ``x`` still: ``qddot = 0``, ``a_E = 0``.

        The flange wrench balances gravity and the contact force on the
        tool (force and moment about its centre of mass, gyroscopic term
        included) and the joint torques hold the arm against gravity,
        damping, Coriolis terms and the tool's reaction ``-W_u``.
        """
        tool = self.tool
        kin = tool_kinematics(tuple(x[L.RPY]), tuple(x[L.RPY_DOT]), tool)
        F = tuple(x[L.F])
        f_B = tuple(-F[i] - tool.mass * tool.gravity[i] for i in range(3))
        tau_B = tuple(-c for c in ops.add(
            ops.cross(kin.r_CB, f_B), ops.cross(kin.r_CE, F),
            kin.torque_bias))
        u = np.zeros(L.NU)
        u[L.W_TAU], u[L.W_FORCE] = tau_B, f_B
        # With zero torques qddot = -M^-1 tau_id, so tau_u = tau_id.
        qddot, m_inv = self.arm.accelerations(knot, x[L.Q], x[L.V],
                                              u[L.W_U], np.zeros(7))
        u[L.TAU_U] = -np.linalg.solve(m_inv, qddot)
        return u

    def inverse_dynamics_input(self, x: np.ndarray, x_next: np.ndarray,
                               knot: int = 0) -> np.ndarray:
        """The input that steps ``x`` to ``x_next`` (as far as possible).

        Arm: ``tau_u`` realizing ``qddot = (qdot_next - qdot) / dt``
        exactly (given the wrench). Tool: the wrench realizing the tip and
        angular accelerations ``(v_next - v) / dt`` and the rpy-rate change
        with the end-of-step contact force ``F_next`` (the step uses it),
        from Newton-Euler about the centre of mass. The positions then
        follow with the end-of-step velocities; a target whose positions
        do not (e.g. ``p_next != p + dt v_next``) is met only there.
        """
        tool, dt = self.tool, self.dt
        rpy, rpy_dot = tuple(x[L.RPY]), tuple(x[L.RPY_DOT])
        kin = tool_kinematics(rpy, rpy_dot, tool)
        F = tuple(x_next[L.F])
        a_E = tuple((x_next[L.V_E] - x[L.V_E]) / dt)
        rpy_ddot = (x_next[L.RPY_DOT] - x[L.RPY_DOT]) / dt
        # w_dot = T(rpy) rpy_ddot + T_dot rpy_dot.
        w_dot = ops.add(angular_velocity_from_rpy_rates(rpy, tuple(rpy_ddot)),
                        kin.rpy_bias)
        I_T = tool.inertia_T
        w_dot_T = ops.matTvec(kin.R, w_dot)
        Iw_dot = ops.matvec(kin.R, tuple(I_T[i] * w_dot_T[i]
                                         for i in range(3)))
        a_C = ops.sub(ops.sub(a_E, ops.cross(w_dot, kin.r_CE)),
                      kin.gyro_bias)
        f_B = tuple(tool.mass * (a_C[i] - tool.gravity[i]) - F[i]
                    for i in range(3))
        tau_B = ops.sub(ops.sub(ops.sub(Iw_dot, ops.cross(kin.r_CB, f_B)),
                                ops.cross(kin.r_CE, F)), kin.torque_bias)
        u = np.zeros(L.NU)
        u[L.W_TAU], u[L.W_FORCE] = tau_B, f_B
        qddot_free, m_inv = self.arm.accelerations(knot, x[L.Q], x[L.V],
                                                   u[L.W_U], np.zeros(7))
        qddot = (x_next[L.V] - x[L.V]) / dt
        u[L.TAU_U] = np.linalg.solve(m_inv, qddot - qddot_free)
        return u

    def kinematics(self, x: np.ndarray, knot: int) -> ArmKinematics:
        """Float tool-frame kinematics of the arm at state ``x``."""
        self.arm.set_state(knot, x[L.Q], x[L.V])
        return self.arm.kinematics(knot)

    # -- derivatives ----------------------------------------------------------
    def linearize(self, x_trj: np.ndarray, u_trj: np.ndarray,
                  first_knot: int = 0) -> Linearization:
        """Jacobians of every step of a trajectory (module docstring).

        ``x_trj`` (n+1 knots) and ``u_trj`` (n) may be a window of the
        horizon starting at ``first_knot`` (which selects the curvature).
        """
        x_trj = L.check_state(x_trj, "x_trj")
        u_trj = L.check_input(u_trj, "u_trj")
        n = u_trj.shape[0]
        if x_trj.shape[0] != n + 1:
            raise ValueError(f"x_trj needs {n + 1} knots for {n} inputs "
                             f"(got {x_trj.shape[0]})")
        dt = self.dt
        u_arm = np.vstack([u_trj, np.zeros((1, L.NU))])  # last: kinematics
        handle = self._parallel.submit(x_trj[:, L.Q], x_trj[:, L.V],
                                       u_arm[:, L.W_U], u_arm[:, L.TAU_U])
        try:
            tool_next, tool_jac = self._tool_jacobians(
                x_trj[:n, L.TOOL], u_trj[:, L.W_U],
                first_knot + np.arange(n), x_trj[1:, L.V_E])
        except BaseException:
            self._parallel.collect(handle)  # drain the workers' pipes
            raise
        arm = self._parallel.collect(handle)
        F_x, F_u = self._assemble(arm, tool_jac, n)
        x_next = np.empty((n, L.NX))
        x_next[:, L.V] = x_trj[:n, L.V] + dt * arm.qddot[:n]
        x_next[:, L.Q] = x_trj[:n, L.Q] + dt * x_next[:, L.V]
        x_next[:, L.TOOL] = tool_next
        return Linearization(F_x, F_u, arm, x_next)

    def _assemble(self, arm: ArmLinearization, tool_jac: np.ndarray, n: int
                  ) -> tuple[np.ndarray, np.ndarray]:
        """``F_x`` (n, 29, 29), ``F_u`` (n, 29, 13) from the blocks."""
        dt = self.dt
        F_x = np.zeros((n, L.NX, L.NX))
        F_u = np.zeros((n, L.NX, L.NU))
        eye = np.eye(7)
        Q_q, Q_v = arm.qddot_x[:n, :, :7], arm.qddot_x[:n, :, 7:]
        # qdot+ = qdot + dt qddot;  q+ = q + dt qdot+.
        F_x[:, L.V, L.Q] = dt * Q_q
        F_x[:, L.V, L.V] = eye + dt * Q_v
        F_x[:, L.Q, L.Q] = eye + dt * dt * Q_q
        F_x[:, L.Q, L.V] = dt * (eye + dt * Q_v)
        F_u[:, L.V, L.W_U] = dt * arm.qddot_W[:n]
        F_u[:, L.V, L.TAU_U] = dt * arm.qddot_tau[:n]
        F_u[:, L.Q, L.W_U] = dt * dt * arm.qddot_W[:n]
        F_u[:, L.Q, L.TAU_U] = dt * dt * arm.qddot_tau[:n]
        F_x[:, L.TOOL, L.TOOL] = tool_jac[:, :, :15]
        F_u[:, L.TOOL, L.W_U] = tool_jac[:, :, 15:]
        return F_x, F_u

    def hessians(self, x_trj: np.ndarray, u_trj: np.ndarray,
                 relative_step: float = 1e-6
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Second derivatives ``(F_xx, F_ux, F_uu)`` of every step.

        Central differences of the exact Jacobians of :meth:`linearize`
        (step ``relative_step * (1 + |z|)``), symmetrized. The joint
        torques are not perturbed: ``qddot`` is affine in ``tau_u`` and the
        tool block does not see it, so every Jacobian is independent of
        ``tau_u``. Cost: 70 linearizations of the trajectory; this is the
        optional full-DDP mode (``solver.second_order``).
        """
        x_trj = L.check_state(x_trj, "x_trj")
        u_trj = L.check_input(u_trj, "u_trj")
        n, nz = u_trj.shape[0], L.NX + L.NU
        z = np.hstack([x_trj[:n], u_trj])
        tau = set(range(L.NX, nz)[L.TAU_U])
        H = np.zeros((n, L.NX, nz, nz))
        for j in range(nz):
            if j in tau:
                continue
            h = relative_step * (1.0 + np.abs(z[:, j]))
            columns = []
            for sign in (1.0, -1.0):
                x, u = x_trj.copy(), u_trj.copy()
                if j < L.NX:
                    x[:n, j] += sign * h
                else:
                    u[:, j - L.NX] += sign * h
                lin = self.linearize(x, u)
                columns.append(np.concatenate([lin.F_x, lin.F_u], axis=2))
            H[:, :, :, j] = (columns[0] - columns[1]) / (2.0 * h[:, None,
                                                                  None])
        for j in tau:  # d2F/(dtau dz) from the perturbations of z
            H[:, :, :, j] = H[:, :, j, :]
        H = 0.5 * (H + H.transpose(0, 1, 3, 2))
        nx = L.NX
        return (H[:, :, :nx, :nx], H[:, :, nx:, :nx], H[:, :, nx:, nx:])

    def close(self) -> None:
        """Stop the worker processes, if any."""
        self._parallel.close()

    def _tool_jacobians(self, y: np.ndarray, W: np.ndarray,
                        knots: np.ndarray | None = None,
                        v_next: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray]:
        """Values (n, 15) and Jacobians (n, 15, 21) w.r.t. (y, W) of the
        tool step at knots (default 0..n-1).

        ``v_next``: the next knots' tool velocities, the first guess of the
        end-of-step velocity (exact on a rollout, whose step solved it);
        then the last solution at each knot; then the start velocity.
        """
        n = y.shape[0]
        knots = np.arange(n) if knots is None else knots
        s = BatchDual.seed(np.hstack([y, W]))

        def solve(guess):
            return tool_contact_step(
                tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:9]),
                tuple(s[9:12]), tuple(s[12:15]), tuple(s[15:18]),
                tuple(s[18:21]), self.kappa[knots], self.kappa_rate[knots],
                self.dt, self.tool, self.contact, self.N,
                v_guess=tuple(guess.T),
                linearly_implicit=self.linearly_implicit)

        warm = self._v_warm[knots]
        warm = np.where(np.isnan(warm), y[:, 6:9], warm)
        guesses = ([v_next] if v_next is not None else []) + [warm]
        for attempt, guess in enumerate(guesses):
            try:
                out = solve(guess)
                break
            except ContactStepError:
                if attempt == len(guesses) - 1:
                    raise
        outputs = [c for part in out for c in part]
        return BatchDual.values(outputs), BatchDual.jacobian(outputs)

    def linearize_naive(self, x_trj: np.ndarray, u_trj: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
        """Reference Jacobians: plain AutoDiffXd on all 42 variables."""
        from drake_softcto.paper.diagram import NaiveAutoDiffStep

        if self._naive is None:
            self._naive = NaiveAutoDiffStep(self)
        x_trj = L.check_state(x_trj, "x_trj")
        u_trj = L.check_input(u_trj, "u_trj")
        n = u_trj.shape[0]
        F_x = np.zeros((n, L.NX, L.NX))
        F_u = np.zeros((n, L.NX, L.NU))
        for i in range(n):
            jac = self._naive.jacobian(x_trj[i], u_trj[i], i)
            F_x[i], F_u[i] = jac[:, :L.NX], jac[:, L.NX:]
        return F_x, F_u

    def step_autodiff(self, x_ad: np.ndarray, u_ad: np.ndarray, knot: int,
                      qddot_ad: np.ndarray) -> np.ndarray:
        """The step with AutoDiffXd scalars, given the arm's ``qddot``.

        Used by the reference derivatives and the float/AutoDiff agreement
        tests; ``qddot_ad`` comes from the AutoDiffXd dynamics diagram.
        """
        dt = self.dt
        v_next = x_ad[L.V] + dt * qddot_ad
        q_next = x_ad[L.Q] + dt * v_next
        y, W = x_ad[L.TOOL], u_ad[L.W_U]
        out = tool_contact_step(
            tuple(y[0:3]), tuple(y[3:6]), tuple(y[6:9]), tuple(y[9:12]),
            tuple(y[12:15]), tuple(W[0:3]), tuple(W[3:6]),
            float(self.kappa[knot]), float(self.kappa_rate[knot]), dt,
            self.tool, self.contact, self.N,
            linearly_implicit=self.linearly_implicit)
        x_next = np.empty(L.NX, dtype=object)
        x_next[L.Q], x_next[L.V] = q_next, v_next
        x_next[L.TOOL] = [c for part in out for c in part]
        return x_next


def seed_autodiff(x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray,
                                                          np.ndarray]:
    """``x`` and ``u`` as AutoDiffXd seeded on all 42 variables."""
    z = InitializeAutoDiff(np.concatenate([x, u])).reshape(-1)
    return z[:L.NX], z[L.NX:]

