"""Peer check against Crocoddyl: iiwa14 end-effector reaching, arm only.

A problem both libraries can state exactly:

* dynamics: the iiwa14 of Drake's model library (joint damping 0.5 N m s,
  reflected rotor inertia) with no tool mass; semi-implicit Euler with
  ``dt = 0.01 s``: ``qdot+ = qdot + dt qddot``, ``q+ = q + dt qdot+``,
  which is Crocoddyl's ``IntegratedActionModelEuler``. Ours:
  :class:`~drake_softcto.robot.arm_dynamics.ArmDynamics` (Drake,
  derivatives from one AutoDiffXd pass per knot). Crocoddyl's: Pinocchio
  from the same URDF (resolved through Drake's package map), with the
  model's ``armature`` set to Drake's reflected inertia
  (:func:`~drake_softcto.welded.arm_pinocchio.
  iiwa_pinocchio_model`); Pinocchio's ABA ignores joint damping, so a
  small Python actuation model applies ``tau = u - b qdot`` (its time is
  measured and reported);
* cost (Crocoddyl's convention: running terms times ``dt``): running
  ``1/2 w_p |p_E(q) - p*|^2 + 1/2 w_x |x - x0|^2 + 1/2 w_u |u - g(q0)|^2``
  and terminal ``1/2 W_p |p_E(q_N) - p*|^2 + 1/2 w_x |x_N - x0|^2``, with
  ``p_E`` the tool tip frame of our models (the same placement on link 7
  in Pinocchio) and ``g(q0)`` the gravity torques at the start;
* start: ``x0 = (q0, 0)``, inputs ``g(q0)``, the rollout as initial
  trajectory for both.

Our DDP (Gauss-Newton iLQR, :mod:`drake_softcto.solvers.ddp`) against
Crocoddyl's FDDP, both to convergence; times exclude building the models.
Ours runs twice: on Drake (AutoDiffXd, the reference) and on the same
arm through Pinocchio's analytic ABA derivatives
(:class:`PinocchioArmReachingProblem`, the welded model's optional
backend), so that the solver itself is compared with the same
derivatives Crocoddyl uses.

Crocoddyl at its best: Pinocchio's ABA has no joint damping, so the
damped problem needs the Python actuation above on Crocoddyl's side.
The rows with ``crocoddyl_actuation: cpp`` compare the same problem
without damping (``ReachingTask(joint_damping=False)``, on both sides),
where Crocoddyl runs its C++ ``ActuationModelFull`` with no Python in
its loop, against our DDP on :class:`CompiledArmReachingProblem` (each
the median of three solves in one run, interleaved; both to
convergence). Ours runs with Crocoddyl's FDDP settings
(``ours_settings: crocoddyl``, :data:`CROCODDYL_SETTINGS`: its first
regularization 1e-9 and its ``th_stop`` 1e-9 as our threshold on the
decrement, each solver its own test) and with our defaults (first
regularization 1e-6, the relative decrement 1e-9: ``ours_default_*``).
Iterations count linearizations (backward passes) on both sides; the
returned costs' distance to the best of the three is beside them. The
damped rows (``crocoddyl_actuation: python``) are the labelled extra.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from drake_softcto.robot.arm_dynamics import (
    ArmDynamics,
    ParallelArmLinearizer,
)
from drake_softcto.robot.models import make_arm_plant
from drake_softcto.solvers.ddp import DDPOptions, DDPSolver, QuadraticModel


@dataclass
class ReachingTask:
    """The reaching problem (module docstring)."""

    dt: float = 0.01
    q0: tuple = (0.0, 0.6, 0.0, -1.4, 0.0, 0.9, 0.0)
    goal_offset: tuple = (0.10, 0.15, 0.10)  # p* - p_E(q0) [m]
    goal_weight: float = 1.0
    terminal_goal_weight: float = 1e3
    state_weight: float = 1e-2
    input_weight: float = 1e-4
    #: The URDF's joint damping in the dynamics. Off: the problem
    #: Crocoddyl states with its C++ ``ActuationModelFull`` (Pinocchio's
    #: ABA applies no damping), for a comparison without Python
    #: callbacks on its side.
    joint_damping: bool = True


class ArmReachingProblem:
    """Our side: the DDP problem protocol on Drake's arm dynamics."""

    nx, nu = 14, 7

    def __init__(self, task: ReachingTask, horizon: int, workers: int = 2):
        self.task, self.horizon = task, int(horizon)
        self.robot = make_arm_plant()
        self.arm = ArmDynamics(self.robot, self.horizon + 1, task.dt)
        self.parallel = ParallelArmLinearizer(self.arm, workers)
        plant = self.robot.plant
        context = plant.CreateDefaultContext()
        q0 = np.asarray(task.q0, dtype=float)
        plant.SetPositions(context, q0)
        self.u_ref = -plant.CalcGravityGeneralizedForces(context)
        self.x0 = np.concatenate([q0, np.zeros(7)])
        p0 = self.robot.tip_frame.CalcPoseInWorld(context).translation()
        self.goal = p0 + np.asarray(task.goal_offset, dtype=float)
        self.X_L7E = self.robot.tip_frame.CalcPose(
            context, plant.GetFrameByName("iiwa_link_7", self.robot.iiwa))
        self.damping = (self.arm.damping.copy() if task.joint_damping
                        else np.zeros(7))

    def close(self) -> None:
        self.parallel.close()

    def step(self, x, u, i):
        qddot, _ = self.arm.accelerations(i, x[:7], x[7:], np.zeros(6), u)
        v = x[7:] + self.task.dt * qddot
        return np.concatenate([x[:7] + self.task.dt * v, v])

    def _tip(self, x: np.ndarray) -> np.ndarray:
        out = np.empty((x.shape[0], 3))
        for k, xk in enumerate(x):
            context = self.arm.set_state(k, xk[:7], xk[7:])
            out[k] = self.robot.tip_frame.CalcPoseInWorld(
                context).translation()
        return out

    def _weights(self):
        t = self.task
        n = self.horizon
        w_p = np.full(n + 1, t.dt * t.goal_weight)
        w_p[n] = t.terminal_goal_weight
        w_x = np.full(n + 1, t.dt * t.state_weight)
        w_x[n] = t.state_weight
        return w_p, w_x, t.dt * t.input_weight

    def calc(self, x: np.ndarray, u: np.ndarray) -> float:
        w_p, w_x, w_u = self._weights()
        e = self._tip(x) - self.goal
        dx = x - self.x0
        du = u - self.u_ref
        return float(0.5 * (np.sum(w_p * np.sum(e * e, axis=1))
                            + np.sum(w_x * np.sum(dx * dx, axis=1))
                            + w_u * np.sum(du * du)))

    def calc_diff(self, x: np.ndarray, u: np.ndarray) -> QuadraticModel:
        n = self.horizon
        W = np.zeros((n + 1, 6))
        tau = np.vstack([u, np.zeros((1, 7))])
        lin = self.parallel.linearize(x[:, :7], x[:, 7:], W, tau)
        return self._model(x, u, lin.qddot_x[:n], lin.qddot_tau[:n],
                           lin.p_WE, lin.p_WE_x)

    def _model(self, x: np.ndarray, u: np.ndarray, qddot_x: np.ndarray,
               M_inv: np.ndarray, p_WE: np.ndarray, p_WE_x: np.ndarray
               ) -> QuadraticModel:
        """The local model from the arm's derivatives at knots 0..N-1
        (``qddot_x`` (N, 7, 14), ``M_inv``) and the tip with its Jacobian
        at knots 0..N: semi-implicit Euler and the Gauss-Newton cost."""
        n, dt = self.horizon, self.task.dt
        eye = np.eye(7)
        Q_q, Q_v = qddot_x[:, :, :7], qddot_x[:, :, 7:]
        F_x = np.zeros((n, 14, 14))
        F_x[:, 7:, :7] = dt * Q_q
        F_x[:, 7:, 7:] = eye + dt * Q_v
        F_x[:, :7, :7] = eye + dt * dt * Q_q
        F_x[:, :7, 7:] = dt * (eye + dt * Q_v)
        F_u = np.zeros((n, 14, 7))
        F_u[:, 7:] = dt * M_inv
        F_u[:, :7] = dt * dt * M_inv
        w_p, w_x, w_u = self._weights()
        e = p_WE - self.goal
        J = p_WE_x  # (n+1, 3, 14)
        l_x = (w_p[:, None] * np.einsum("kij,ki->kj", J, e)
               + w_x[:, None] * (x - self.x0))
        l_xx = (w_p[:, None, None] * np.einsum("kia,kib->kab", J, J)
                + w_x[:, None, None] * np.eye(14))
        return QuadraticModel(F_x, F_u, l_x, w_u * (u - self.u_ref), l_xx,
                              np.repeat(w_u * eye[None], n, axis=0),
                              np.zeros((n, 7, 14)))

    def initial_guess(self) -> tuple[np.ndarray, np.ndarray]:
        u = np.tile(self.u_ref, (self.horizon, 1))
        x = np.empty((self.horizon + 1, 14))
        x[0] = self.x0
        for k in range(self.horizon):
            x[k + 1] = self.step(x[k], u[k], k)
        return x, u


class PinocchioArmReachingProblem(ArmReachingProblem):
    """The same problem with Pinocchio's dynamics and analytic
    derivatives (same URDF, armature and damping as Drake's)."""

    def __init__(self, task: ReachingTask, horizon: int):
        super().__init__(task, horizon, workers=1)
        import pinocchio

        self.pin = pinocchio
        self.model, self.frame = _pinocchio_model(self)
        self.data = self.model.createData()
        self._D = np.diag(self.damping)

    def step(self, x, u, i):
        pin = self.pin
        qddot = pin.aba(self.model, self.data, x[:7], x[7:],
                        u - self.damping * x[7:])
        v = x[7:] + self.task.dt * qddot
        return np.concatenate([x[:7] + self.task.dt * v, v])

    def _tip(self, x: np.ndarray) -> np.ndarray:
        pin, model, data = self.pin, self.model, self.data
        out = np.empty((x.shape[0], 3))
        for k, xk in enumerate(x):
            pin.framesForwardKinematics(model, data, xk[:7])
            out[k] = data.oMf[self.frame].translation
        return out

    def _model_arrays(self) -> tuple:
        """Empty ``(qddot_x, M_inv, p, J)`` of a local model."""
        n = self.horizon
        return (np.zeros((n, 7, 14)), np.zeros((n, 7, 7)),
                np.empty((n + 1, 3)), np.zeros((n + 1, 3, 14)))

    def calc_diff(self, x: np.ndarray, u: np.ndarray) -> QuadraticModel:
        pin, model, data = self.pin, self.model, self.data
        n = self.horizon
        qddot_x, M_inv, p, J = self._model_arrays()
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for k in range(n + 1):
            q, v = x[k, :7], x[k, 7:]
            if k < n:
                pin.computeABADerivatives(model, data, q, v,
                                          u[k] - self.damping * v)
                qddot_x[k, :, :7] = data.ddq_dq
                qddot_x[k, :, 7:] = data.ddq_dv - data.Minv @ self._D
                M_inv[k] = np.triu(data.Minv) + np.triu(data.Minv, 1).T
            J[k, :, :7] = pin.computeFrameJacobian(model, data, q,
                                                   self.frame, world)[:3]
            p[k] = data.oMf[self.frame].translation
        return self._model(x, u, qddot_x, M_inv, p, J)


class CompiledArmReachingProblem(PinocchioArmReachingProblem):
    """The Pinocchio problem with the hot paths of the welded model's
    compiled core: each forward pass in one call (``crba``,
    ``nonLinearEffects``, the tip's placement and frame Jacobian per
    knot from Pinocchio, the solve and the feedback compiled:
    :func:`~drake_softcto.welded.kernels.arm_step`), the cost reading the
    tips that pass computed. The linearization of a trajectory that
    pass rolled out (DDP linearizes the one it accepted) is one
    ``computeRNEADerivatives`` per knot at the pass's acceleration
    (``qddot = (qdot+ - qdot) / dt``): ``d qddot / d(q, qdot) = -M^-1
    (dRNEA/dq, dRNEA/dqdot + D)``, ``M`` from the same call and inverted
    for all knots at once, the tip's terms from the pass (7.8 us a
    knot against 9.8 for ``computeABADerivatives`` alone, measured);
    any other trajectory, one ``computeABADerivatives`` and one frame
    Jacobian per knot. Its Drake twin (``joint_damping`` on) is
    :class:`ArmReachingProblem`; the Drake-side problem only supplies
    the start, goal and gravity torques."""

    def __init__(self, task: ReachingTask, horizon: int):
        super().__init__(task, horizon)
        self._tips: tuple | None = None  # (x bytes, tips)
        #: The last forward pass: ``(x bytes, u bytes, tip Jacobians)``.
        self._rolled: tuple | None = None
        self._world = self.pin.Convention.WORLD
        self._lwa = self.pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._no_gain = np.zeros((1, 7, 14))

    def rollout_closed_loop(self, x0, u_ff, x_bar=None, K=None,
                            bounds=None):
        from drake_softcto.welded.kernels import arm_step

        if bounds is not None:
            raise ValueError("the reaching problem has no input bounds")
        pin, model, data, frame = self.pin, self.model, self.data, \
            self.frame
        n = u_ff.shape[0]
        x = np.empty((n + 1, 14))
        u = np.empty((n, 7))
        x[0] = x0
        tips = np.empty((n + 1, 3))
        J = np.empty((n + 1, 3, 7))
        c = np.ascontiguousarray
        u_ff = c(u_ff, dtype=float)
        feedback = K is not None
        if feedback:
            x_bar, K = c(x_bar, dtype=float), c(K, dtype=float)
        else:
            x_bar, K = x, self._no_gain
        for i in range(n):
            q = x[i, :7]
            M = pin.crba(model, data, q, self._world)
            tips[i] = pin.updateFramePlacement(model, data,
                                               frame).translation
            J[i] = pin.getFrameJacobian(model, data, frame, self._lwa)[:3]
            nle = pin.nonLinearEffects(model, data, q, x[i, 7:])
            if not arm_step(M, nle, i, x, u, u_ff, x_bar, K, feedback,
                            self.damping, self.task.dt):
                return None
        J[n] = pin.computeFrameJacobian(model, data, x[n, :7], frame,
                                        self._lwa)[:3]
        tips[n] = data.oMf[frame].translation
        self._tips = (x.tobytes(), tips)
        self._rolled = (self._tips[0], u.tobytes(), J)
        return x, u

    def initial_guess(self) -> tuple[np.ndarray, np.ndarray]:
        """The parent's guess (gravity torques held) in one forward pass,
        so that DDP's first linearization is of a pass's trajectory."""
        out = self.rollout_closed_loop(
            self.x0, np.tile(self.u_ref, (self.horizon, 1)))
        if out is None:
            raise ArithmeticError("the initial rollout is not finite")
        return out

    def step(self, x, u, i):
        out = self.rollout_closed_loop(x, np.asarray(u)[None])
        if out is None:
            raise ArithmeticError("the step is not finite")
        return out[0][1]

    def _tip(self, x: np.ndarray) -> np.ndarray:
        if self._tips is not None and self._tips[0] == x.tobytes():
            return self._tips[1]
        return super()._tip(x)

    def calc_diff(self, x: np.ndarray, u: np.ndarray) -> QuadraticModel:
        rolled = self._rolled
        if (rolled is not None and x.shape[0] == self.horizon + 1
                and rolled[0] == x.tobytes() and rolled[1] == u.tobytes()):
            return self._calc_diff_rolled(x, u, rolled[2])
        pin, model, data = self.pin, self.model, self.data
        n = self.horizon
        qddot_x, M_inv, p, J = self._model_arrays()
        world = self._lwa
        tau = u - self.damping * x[:n, 7:]
        for k in range(n):
            a_q, a_v, M_inv[k] = pin.computeABADerivatives(
                model, data, x[k, :7], x[k, 7:], tau[k])
            qddot_x[k, :, :7] = a_q
            qddot_x[k, :, 7:] = a_v
            J[k, :, :7] = pin.getFrameJacobian(model, data, self.frame,
                                               world)[:3]
            p[k] = pin.updateFramePlacement(model, data,
                                            self.frame).translation
        qddot_x[:, :, 7:] -= M_inv * self.damping[None, None, :]
        J[n, :, :7] = pin.computeFrameJacobian(model, data, x[n, :7],
                                               self.frame, world)[:3]
        p[n] = pin.updateFramePlacement(model, data, self.frame).translation
        return self._model(x, u, qddot_x, M_inv, p, J)

    def _calc_diff_rolled(self, x: np.ndarray, u: np.ndarray,
                          J_tip: np.ndarray) -> QuadraticModel:
        """The local model of the last forward pass's trajectory (class
        docstring): RNEA's derivatives at the pass's accelerations."""
        pin, model, data = self.pin, self.model, self.data
        n = self.horizon
        qddot = (x[1:, 7:] - x[:-1, 7:]) / self.task.dt
        dtau = np.empty((n, 7, 14))
        M = np.empty((n, 7, 7))
        for k in range(n):
            dq, dv, M[k] = pin.computeRNEADerivatives(
                model, data, x[k, :7], x[k, 7:], qddot[k])
            dtau[k, :, :7] = dq
            dtau[k, :, 7:] = dv
        dtau[:, :, 7:] += self._D
        M_inv = np.linalg.inv(M)
        J = np.zeros((n + 1, 3, 14))
        J[:, :, :7] = J_tip
        return self._model(x, u, -M_inv @ dtau, M_inv, self._tips[1], J)


#: Our DDP with Crocoddyl's FDDP settings (its ``reg_min`` 1e-9 as the
#: first regularization, its ``th_stop`` 1e-9 as an absolute threshold
#: on our decrement): the ``settings: crocoddyl`` runs of the C++ rows.
CROCODDYL_SETTINGS = {"initial_regularization": 1e-9,
                      "absolute_tolerance": 1e-9}


def solve_ours(problem: ArmReachingProblem, tolerance: float = 1e-9,
               max_iterations: int = 200, **options) -> dict:
    """Our DDP on the reaching problem (after one warm-up linearization,
    which starts the worker processes); ``options``: more
    :class:`~drake_softcto.solvers.ddp.DDPOptions` (e.g.
    :data:`CROCODDYL_SETTINGS`). ``iterations`` counts linearizations
    (backward passes), ``steps`` the accepted steps."""
    x, u = problem.initial_guess()
    problem.calc_diff(x, u)
    start = time.perf_counter()
    result = DDPSolver(problem, DDPOptions(
        max_iterations=max_iterations, tolerance=tolerance,
        **options)).solve(u, x)
    elapsed = time.perf_counter() - start
    return {"time_s": elapsed, "iterations": int(result.iterations),
            "steps": int(sum(a > 0.0 for a in result.trace.step_size)),
            "cost": float(result.cost), "status": result.status,
            "x_trj": result.x_trj, "u_trj": result.u_trj}


def crocoddyl_available() -> bool:
    try:
        import crocoddyl  # noqa: F401
        import pinocchio  # noqa: F401
    except ImportError:
        return False
    return True


def _pinocchio_model(problem: ArmReachingProblem):
    from drake_softcto.welded.arm_pinocchio import iiwa_pinocchio_model

    pinocchio, model, _ = iiwa_pinocchio_model(problem.robot)
    joint = model.getJointId("iiwa_joint_7")
    X = problem.X_L7E
    placement = pinocchio.SE3(X.rotation().matrix(), X.translation())
    frame = model.addFrame(pinocchio.Frame(
        "tool_tip", joint, model.getFrameId("iiwa_link_7"), placement,
        pinocchio.FrameType.OP_FRAME))
    return model, frame


def solve_crocoddyl(problem: ArmReachingProblem, max_iterations: int = 200,
                    threshold: float = 1e-9) -> dict:
    """Crocoddyl's FDDP on the same problem (module docstring)."""
    import crocoddyl
    import pinocchio  # noqa: F401

    from drake_softcto.solvers.crocoddyl_solvers import linearizations

    model, frame = _pinocchio_model(problem)
    state = crocoddyl.StateMultibody(model)
    damping = problem.damping
    nv = 7
    timer = {"s": 0.0}

    class DampedActuation(crocoddyl.ActuationModelAbstract):
        """``tau = u - b qdot`` (Pinocchio's ABA has no damping)."""

        def __init__(self):
            crocoddyl.ActuationModelAbstract.__init__(self, state, nv)

        def calc(self, data, x, u):
            t0 = time.perf_counter()
            data.tau[:] = u - damping * x[nv:]
            timer["s"] += time.perf_counter() - t0

        def calcDiff(self, data, x, u):  # noqa: N802 (Crocoddyl's name)
            t0 = time.perf_counter()
            data.dtau_dx[:, nv:] = -np.diag(damping)
            data.dtau_du[:, :] = np.eye(nv)
            timer["s"] += time.perf_counter() - t0

        def commands(self, data, x, tau):
            data.u[:] = tau + damping * x[nv:]

        def torqueTransform(self, data, x, u):  # noqa: N802
            data.Mtau[:, :] = np.eye(nv)

    t = problem.task
    # Without joint damping Crocoddyl's own C++ actuation states the
    # problem exactly (no Python callback in its loop).
    actuation = (DampedActuation() if t.joint_damping
                 else crocoddyl.ActuationModelFull(state))

    def costs(goal_weight: float, with_input: bool):
        total = crocoddyl.CostModelSum(state, nv)
        total.addCost("goal", crocoddyl.CostModelResidual(
            state, crocoddyl.ResidualModelFrameTranslation(
                state, frame, problem.goal, nv)), goal_weight)
        total.addCost("state", crocoddyl.CostModelResidual(
            state, crocoddyl.ResidualModelState(state, problem.x0, nv)),
            t.state_weight)
        if with_input:
            total.addCost("input", crocoddyl.CostModelResidual(
                state, crocoddyl.ResidualModelControl(state, problem.u_ref)),
                t.input_weight)
        return total

    def action(cost_sum, dt):
        # The armature is in the Pinocchio model (its ABA and CRBA use
        # it); setting the action model's as well would count it twice.
        dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(
            state, actuation, cost_sum)
        return crocoddyl.IntegratedActionModelEuler(dam, dt)

    running = action(costs(t.goal_weight, True), t.dt)
    terminal = action(costs(t.terminal_goal_weight, False), 0.0)
    shooting = crocoddyl.ShootingProblem(problem.x0,
                                         [running] * problem.horizon,
                                         terminal)
    solver = crocoddyl.SolverFDDP(shooting)
    solver.th_stop = threshold
    x, u = problem.initial_guess()
    start = time.perf_counter()
    converged = solver.solve(list(x), list(u), max_iterations, False)
    elapsed = time.perf_counter() - start
    # Linearizations and steps alike (checked against a callback in the
    # tests).
    return {"time_s": elapsed,
            "iterations": linearizations(solver, max_iterations),
            "converged": bool(converged),
            "cost": float(solver.cost),
            "python_actuation_time_s": timer["s"],
            "x_trj": np.array(solver.xs), "u_trj": np.array(solver.us)}


def run(horizons=(100, 200), workers: int = 2) -> dict:
    """Both solvers at each horizon, in this process (one run): per
    horizon a row with ``crocoddyl_actuation: cpp`` (the problem without
    joint damping, Crocoddyl's C++ ``ActuationModelFull`` against our
    compiled problem: the comparison at Crocoddyl's best) and a labelled
    extra row ``crocoddyl_actuation: python`` (the damped problem, a
    Python actuation callback on Crocoddyl's side, our DDP on Drake
    AutoDiff and on Pinocchio). Each row has ``ours_over_crocoddyl_time``
    beside ``crocoddyl_actuation``."""
    rows = []
    have = crocoddyl_available()
    for n in horizons:
        if have:
            rows.append(dict(horizon=int(n), crocoddyl_actuation="cpp",
                             joint_damping=False, **_cpp_comparison(n)))
        problem = ArmReachingProblem(ReachingTask(), n, workers)
        try:
            ours = solve_ours(problem)
            row = {"horizon": int(n), "crocoddyl_actuation": "python",
                   "joint_damping": True, "ours_backend": "drake_autodiff",
                   "ours_time_s": ours["time_s"],
                   "ours_iterations": ours["iterations"],
                   "ours_cost": ours["cost"],
                   "ours_final_error_m": float(np.linalg.norm(
                       problem._tip(ours["x_trj"][-1:])[0] - problem.goal))}
            if have:
                pin_problem = PinocchioArmReachingProblem(ReachingTask(), n)
                mine = solve_ours(pin_problem)
                croc = solve_crocoddyl(problem)
                x_c = croc["x_trj"]
                row.update({
                    "ours_pinocchio_time_s": mine["time_s"],
                    "ours_pinocchio_iterations": mine["iterations"],
                    "ours_pinocchio_cost": mine["cost"],
                    "crocoddyl_time_s": croc["time_s"],
                    "crocoddyl_iterations": croc["iterations"],
                    "crocoddyl_cost": croc["cost"],
                    "crocoddyl_python_actuation_time_s":
                        croc["python_actuation_time_s"],
                    "our_cost_of_crocoddyl_solution": problem.calc(
                        x_c, croc["u_trj"]),
                    "ours_over_crocoddyl_time":
                        ours["time_s"] / croc["time_s"],
                    "ours_pinocchio_over_crocoddyl_time":
                        mine["time_s"] / croc["time_s"],
                    "max_state_difference": float(np.max(np.abs(
                        x_c - ours["x_trj"]))),
                })
            rows.append(row)
        finally:
            problem.close()
    return {"task": "iiwa14 reaching, arm only, dt 0.01 s",
            "crocoddyl": have, "cases": rows}


def _cpp_comparison(n: int, repeats: int = 3) -> dict:
    """The problem without joint damping: our DDP on the compiled
    problem against Crocoddyl's FDDP with its C++ ``ActuationModelFull``
    (median of ``repeats`` solves each, in this run)."""
    task = ReachingTask(joint_damping=False)
    ours_problem = CompiledArmReachingProblem(task, n)
    croc_problem = ArmReachingProblem(task, n, workers=1)
    ours, mine, croc = [], [], []
    try:
        for _ in range(repeats):  # interleaved: the same machine state
            ours.append(solve_ours(ours_problem, **CROCODDYL_SETTINGS))
            mine.append(solve_ours(ours_problem))
            croc.append(solve_crocoddyl(croc_problem))
    finally:
        ours_problem.close()
        croc_problem.close()

    def median(runs):
        return float(np.median([r["time_s"] for r in runs]))

    t_ours, t_mine, t_croc = median(ours), median(mine), median(croc)
    best = min(r[0]["cost"] for r in (ours, mine, croc))
    return {
        "ours_backend": "compiled",
        "ours_settings": "crocoddyl",
        "ours_options": dict(CROCODDYL_SETTINGS, tolerance=1e-9),
        "ours_time_s": t_ours,
        "ours_iterations": ours[0]["iterations"],
        "ours_steps": ours[0]["steps"],
        "ours_cost": ours[0]["cost"],
        "ours_cost_above_best": ours[0]["cost"] - best,
        "ours_status": ours[0]["status"],
        "ours_default_time_s": t_mine,
        "ours_default_iterations": mine[0]["iterations"],
        "ours_default_steps": mine[0]["steps"],
        "ours_default_cost_above_best": mine[0]["cost"] - best,
        "ours_default_over_crocoddyl_time": t_mine / t_croc,
        "crocoddyl_time_s": t_croc,
        "crocoddyl_iterations": croc[0]["iterations"],
        "crocoddyl_steps": croc[0]["iterations"],
        "crocoddyl_cost": croc[0]["cost"],
        "crocoddyl_cost_above_best": croc[0]["cost"] - best,
        "our_cost_of_crocoddyl_solution": ours_problem.calc(
            croc[0]["x_trj"], croc[0]["u_trj"]),
        "ours_over_crocoddyl_time": t_ours / t_croc,
        "max_state_difference": float(np.max(np.abs(
            croc[0]["x_trj"] - ours[0]["x_trj"]))),
        "repeats": int(repeats),
    }
