"""The planning problem on the welded model (``model.kind: welded``).

Same task, reference, cost terms and constraint sets as
:class:`~drake_softcto.paper.problem.SoftContactProblem`, on the 17-state
model of :mod:`drake_softcto.welded.dynamics` (state ``[q, qdot,
F_e]``, input the joint torques). What the paper's model has as states
or inputs is here a function of them:

* the tool's pose and twist are the arm's forward kinematics, so the
  tool-tracking terms of the cost act on FK (tip position and velocity,
  the tool frame's orientation and angular velocity) and there is no
  coupling constraint;
* the flange wrench ``W_u`` is the tool's inverse dynamics at each step
  (:func:`~drake_softcto.welded.dynamics.tool_wrench`); its effort
  term is Gauss-Newton through its Jacobian.

Constraint sets. The joint-position and joint-rate boxes and the effort
box are the projection block's (linear selections of ``x`` and ``u``);
on a curved surface the contact rows and the wrench box are in the
path's local frame at each knot (:meth:`WeldedSoftContactProblem.
_local_wrench`);
the contact set (normal force within ``[F_min, F_max]``, centripetal
friction on the FK tip velocity) and the wrench boxes on the recovered
``W_u`` are nonlinear path constraints ``c(x, u)`` with bounds, which the
ADMM handles by its augmented-Lagrangian split (:mod:`drake_softcto.
solvers.admm`). Violations and active counts are those of the plan in
the paper's layout (:meth:`to_paper_layout`), so both models report the
same quantities.

Only ``cost.objective: task_space`` is wired for this model (the other
objective raises an error naming the key). The transcription protocol
(:mod:`drake_softcto.solvers.mathematical_program`) is implemented too,
so IPOPT and SNOPT solve the same problem.
"""

from __future__ import annotations

import copy
import dataclasses
from types import SimpleNamespace

import numpy as np

from drake_softcto.interpolation import RowInterpolant
from drake_softcto.paper import layout as L
from drake_softcto.problem import config as cfg
from drake_softcto.problem.costs import CostTargets, WeldedTrackingCost
from drake_softcto.problem.feasibility import infeasibility_evidence
from drake_softcto.problem.references import Reference
from drake_softcto.problem.task import constraint_sets, task_reference
from drake_softcto.robot.models import make_welded_plant
from drake_softcto.solvers.ddp import QuadraticModel
from drake_softcto.welded import layout as W
from drake_softcto.welded.dynamics import WeldedDynamics

#: Units of the path-constraint rows: normal force and friction margin
#: [N], wrench torque [0.1 N m] and force [1 N].
PATH_SCALE = np.array([1.0, 1.0, 0.1, 0.1, 0.1, 1.0, 1.0, 1.0])


#: :meth:`WeldedSoftContactProblem.chatter` above which a plan that did
#: not converge is said to chatter (smooth plans <= 0.10, the stick-slip
#: plans of the campaign's wrench limits 0.7-1.7; two smooth failures
#: 0.36 and 0.48).
CHATTER_RATIO = 0.5


class WeldedSoftContactProblem:
    """The planning problem of one task on the welded model."""

    nx, nu = W.NX, W.NU
    evaluation_errors: tuple = ()
    model_kind = "welded"

    def __init__(self, config: cfg.Config, workers: int | None = None,
                 limit_reference: bool = False, probe: bool = False,
                 reference_margin: float = 0.0):
        """``limit_reference``: track the force profile limited to the
        task's force bounds, tightened by ``reference_margin`` [N];
        ``probe``: with the MPC's force probe (:func:`~drake_softcto.
        problem.task.task_reference`; the MPC's ``mpc.limit_reference``,
        ``mpc.force_margin`` and ``mpc.probe_*``)."""
        self.config = config
        solver = config.solver
        if config.cost.objective != "task_space":
            raise ValueError("model.kind: welded supports cost.objective: "
                             f"task_space only (got "
                             f"{config.cost.objective!r})")
        self.tool = cfg.tool_parameters(config)
        self.pad = cfg.pad_parameters(config)
        self.contact = cfg.contact_parameters(config)
        #: The surface (:mod:`~drake_softcto.contact.surfaces`): the
        #: dynamics' normal at the tip, the reference's path and frames.
        self.surface = cfg.surface_of(config)
        self.robot = make_welded_plant(self.tool)
        self.horizon = int(solver.horizon)
        self.dt = float(solver.dt)
        self.reference: Reference = task_reference(
            config, self.robot, self.contact, self.pad, limit_reference,
            probe, reference_margin)
        self.backend = (config.model.derivatives
                        or cfg.DEFAULT_DERIVATIVES["welded"])
        self.kappa = self.reference.kappa
        self.dynamics = self._make_dynamics(self.horizon, self.kappa)
        x_ref = self.reference.x[0]
        self.x0 = np.concatenate([x_ref[L.Q], x_ref[L.V], x_ref[L.F]])
        self.dynamics.check_time_step(self.x0[W.Q])
        self.u_hold = self.dynamics.quasi_static_input(self.x0)
        self.wrench_hold = self.dynamics.wrench(
            np.tile(self.x0, (2, 1)), self.u_hold[None])[0]
        targets = dataclasses.replace(
            CostTargets.of("task_space", self.reference,
                           np.concatenate([self.wrench_hold, self.u_hold])),
            self_motion=self._self_motion_directions(self.reference.q))
        self.cost = WeldedTrackingCost(config.cost, self.reference, targets)
        # The paper's sets, for reports on the plan in the paper's layout.
        self.sets = constraint_sets(config, self.robot, self.tool.mass,
                                    self.reference.kappa)
        if self.reference.normal is not None:  # the rows in the path's frame
            self.sets.normal = self.reference.normal
        sets = self.sets
        n_box = 14 if sets.v_limit is not None else 7
        self.state_selection = np.arange(n_box)
        self.state_blocks = np.zeros(n_box, dtype=int)
        self.state_scale = np.ones(n_box)
        self._x_lower = np.concatenate(
            [sets.q_lower] + ([-sets.v_limit] if n_box == 14 else []))
        self._x_upper = np.concatenate(
            [sets.q_upper] + ([sets.v_limit] if n_box == 14 else []))
        self._u_limit = sets.effort_limit
        self.input_selection = np.arange(W.NU)
        self.input_blocks = np.ones(W.NU, dtype=int)
        self.input_scale = np.full(W.NU, 10.0)
        self.regularization_scale = self.input_scale
        self.input_bounds = None
        if solver.input_limits == "ddp":
            self.input_bounds = (-self._u_limit, self._u_limit)
            self.input_selection = np.zeros(0, dtype=int)
            self.input_blocks = np.zeros(0, dtype=int)
            self.input_scale = np.zeros(0)
        f_lower, f_upper = sets.contact_bounds()
        w_limit = sets.wrench_limit
        self.path_lower = np.concatenate([f_lower, -w_limit]) / PATH_SCALE
        self.path_upper = np.concatenate([f_upper, w_limit]) / PATH_SCALE
        self._linearized = self._calculated = self._converted = None

    def _make_dynamics(self, horizon: int, kappa) -> WeldedDynamics:
        """The model of ``model.derivatives`` (``compiled``: Pinocchio
        and the compiled core; ``pinocchio``: Pinocchio's arm terms;
        ``drake_autodiff``: the reference) on ``horizon`` knots."""
        if self.backend == "compiled":
            from drake_softcto.welded.compiled import (
                CompiledWeldedDynamics,
            )

            return CompiledWeldedDynamics(self.robot, self.contact,
                                          self.dt, horizon, kappa=kappa,
                                          surface=self.surface)
        arm = None
        if self.backend == "pinocchio":
            from drake_softcto.welded.arm_pinocchio import (
                PinocchioWeldedArm,
            )

            arm = PinocchioWeldedArm(self.robot, horizon + 1)
        return WeldedDynamics(self.robot, self.contact, self.dt, horizon,
                              kappa=kappa, arm=arm, surface=self.surface)

    def _self_motion_directions(self, q: np.ndarray) -> np.ndarray:
        """Unit null-space directions of the tool's Jacobian at postures
        ``q`` (n, 7), signs kept continuous along the knots (the cost's
        self-motion term; a window interpolates them)."""
        J = self.dynamics.arm.terms([0] * q.shape[0], q,
                                    np.zeros_like(q)).J
        n = np.linalg.svd(J)[2][:, -1, :]
        for i in range(1, n.shape[0]):
            if n[i] @ n[i - 1] < 0.0:
                n[i] = -n[i]
        return n

    def close(self) -> None:
        pass

    # -- receding horizon ---------------------------------------------------
    def window(self, horizon: int) -> WeldedSoftContactProblem:
        """A ``horizon``-knot copy for receding-horizon control: the same
        robot, weights and sets, its own dynamics (contexts made once,
        here); :meth:`retarget` sets its start state and targets."""
        if not (isinstance(horizon, int) and horizon >= 2):
            raise ValueError(f"mpc.horizon must be an integer >= 2 (got "
                             f"{horizon!r})")
        w = copy.copy(self)
        w.horizon = horizon
        w.kappa = np.zeros(horizon + 1)
        w.dynamics = self._make_dynamics(horizon, w.kappa)
        w.cost = WeldedTrackingCost(self.config.cost,
                                    SimpleNamespace(horizon=horizon),
                                    self.cost.ref)
        w._linearized = w._calculated = w._converted = None
        w._full = self
        w.pad_belief = (1.0, 0.0)
        return w

    def infeasibility_evidence(self) -> str | None:
        """Why no plan can meet the sets, when the bound analysis shows
        it (:func:`~drake_softcto.problem.feasibility.sliding_window`: no
        normal force lets the tool slide at the path's speed within the
        limits), else None (the ADMM's ``infeasible`` needs it)."""
        return infeasibility_evidence(self.config, self.reference)

    def normal_at(self, q: np.ndarray) -> np.ndarray:
        """The surface's normal at the tip of posture ``q`` (the plane's
        ``N`` on the plane)."""
        if self.surface.kind == "plane":
            return np.asarray(self.dynamics.N, dtype=float)
        p, _ = self.dynamics.arm.tip_points(np.asarray(q)[None])
        return self.surface.normal(p)[0]

    def set_pad_belief(self, stiffness_ratio: float,
                       surface_offset: float) -> None:
        """Of a :meth:`window`: model the pad's normal law with its
        stiffness times ``stiffness_ratio`` and its surface
        ``surface_offset`` [m] above the config's (an online estimate,
        :mod:`~drake_softcto.control.estimation`), from the next
        :meth:`retarget` on: the dynamics' law, and the reference's tip
        height ``z = h + dh - d(F_d)`` with the depth of the scaled law,
        ``d = d_0 s^(-1/n)`` (a power law ``F = s K d^n``; on a curved
        surface, raised by ``dh``, the offset ``dh N_z`` and the depth
        along the path's normal)."""
        from drake_softcto.control.estimation import scaled_contact

        self.pad_belief = (float(stiffness_ratio), float(surface_offset))
        self.dynamics.set_contact(scaled_contact(self._full.contact,
                                                 stiffness_ratio))

    def retarget(self, x0: np.ndarray, t0: float, hold: bool = False
                 ) -> None:
        """Start at state ``x0`` and track the task's reference from time
        ``t0`` (interpolated at ``t0 + i dt``, held after its end); with
        ``hold`` its value at ``t0`` at every knot (the settling before
        the task: the start held still, not the path's first motion)."""
        ref, n = self._full.reference, self.horizon
        t = t0 + (0.0 if hold else self.dt) * np.arange(n + 1)

        at = RowInterpolant(t, ref.times)
        full = self._full.cost.ref
        self.x0 = np.asarray(x0, dtype=float).copy()
        self.kappa[:] = np.interp(t, ref.times, ref.kappa)
        p_WE, v_WE = at(full.p_WE), at(full.v_WE)
        curved = ref.normal is not None
        N = R_WS = w_WS = None
        if curved:  # the window's normals, frames and frame rates
            N = at(ref.normal)
            N /= np.linalg.norm(N, axis=1)[:, None]
            R_WS = self.surface.local_frames(N)
            w_WS = at(ref.w_WS)
        ratio, offset = self.pad_belief
        if (ratio, offset) != (1.0, 0.0):
            from drake_softcto.control.estimation import power_law

            depth_scale = ratio ** (-1.0 / power_law(self._full.contact)[1])
            if curved:  # along the normal: p = p_S + (dh N_z - s d) N
                p_S, v_S = at(ref.p_surface), at(ref.v_surface)
                depth = np.sum((p_S - p_WE) * N, axis=1)
                p_WE = p_S + (offset * N[:, 2]
                              - depth_scale * depth)[:, None] * N
                v_WE = v_S + depth_scale * (v_WE - v_S)
            else:
                h = self.config.pad.surface_height
                p_WE[:, 2] = h + offset - (h - p_WE[:, 2]) * depth_scale
                v_WE[:, 2] *= depth_scale
        # Posture, rate and effort targets are constant along the task
        # (tiled once; read-only).
        constant = getattr(self, "_constant_targets", None)
        if constant is None or constant[0].shape[0] != n + 1:
            constant = tuple(np.tile(r[0], (m, 1)) for r, m in (
                (full.q, n + 1), (full.qdot, n + 1), (full.u, n)))
            for a in constant:
                a.flags.writeable = False
            self._constant_targets = constant
        motion = None
        if full.self_motion is not None:
            motion = at(full.self_motion)
            motion /= np.linalg.norm(motion, axis=1)[:, None]
        self.cost.ref = CostTargets(at(full.force), p_WE, v_WE, *constant,
                                    R_WS, w_WS, motion)
        # The window's sets hold its kappa (updated in place above).
        if getattr(self.sets, "kappa", None) is not self.kappa:
            self.sets = dataclasses.replace(self._full.sets,
                                            kappa=self.kappa)
        if curved:
            self.sets.normal = N
        self._linearized = self._calculated = self._converted = None
        self.dynamics.forget_steps()  # their curvature changed

    # -- the solver protocol ------------------------------------------------
    def step(self, x: np.ndarray, u: np.ndarray, i: int) -> np.ndarray:
        return self.dynamics.step(x, u, i)

    @property
    def rollout_closed_loop(self):
        """DDP's forward pass in one call (:mod:`~drake_softcto.solvers.
        ddp`) when the dynamics are compiled (``model.derivatives:
        compiled``), else None: DDP then steps knot by knot."""
        return getattr(self.dynamics, "rollout_closed_loop", None)

    def linearize(self, x: np.ndarray, u: np.ndarray):
        """The dynamics' linearization, cached on the last ``(x, u)``."""
        key = (x.tobytes(), u.tobytes())
        if self._linearized is None or self._linearized[0] != key:
            self._linearized = (key, self.dynamics.linearize(x, u))
        return self._linearized[1]

    def _path(self, x: np.ndarray, kin, wrench: np.ndarray) -> np.ndarray:
        """Path constraints (N+1, 8), normalized: contact rows at every
        knot, the wrench at knots 0..N-1 (0 at N)."""
        g, _, _ = self.sets.contact_constraints(
            kin.v_WE, x[:, W.F], self.kappa[:x.shape[0]])
        c = np.zeros((x.shape[0], PATH_SCALE.size))
        c[:, :2] = g
        c[:-1, 2:] = self._local_wrench(wrench)
        return c / PATH_SCALE

    def calc(self, x: np.ndarray, u: np.ndarray) -> tuple[float, np.ndarray]:
        """Cost and path constraints, cached on the last ``(x, u)`` (the
        ADMM and its DDP block evaluate the same iterate)."""
        key = (x.tobytes(), u.tobytes())
        if self._calculated is None or self._calculated[0] != key:
            kin, wrench = self.dynamics.kinematics_and_wrench(x, u)
            cost = float(np.sum(self.cost.calc(x, u, kin, wrench)))
            self._calculated = (key, cost, self._path(x, kin, wrench), kin,
                                wrench)
        return self._calculated[1], self._calculated[2].copy()

    def calc_diff(self, x: np.ndarray, u: np.ndarray) -> tuple:
        lin = self.linearize(x, u)
        kin = lin.kinematics
        l_x, l_u, l_xx, l_uu, l_ux = self.cost.calc_diff(
            x, u, kin, lin.wrench, lin.wrench_x, lin.wrench_u)
        model = QuadraticModel(lin.F_x, lin.F_u, l_x, l_u, l_xx, l_uu,
                               l_ux)
        n1 = x.shape[0]
        c = self._path(x, kin, lin.wrench)
        c_x = np.zeros((n1, PATH_SCALE.size, W.NX))
        _, g_v, g_F = self.sets.contact_constraints(
            kin.v_WE, x[:, W.F], self.kappa[:n1])
        c_x[:, :2, W.ARM] = g_v @ kin.V_WE_x[:, 3:]
        c_x[:, :2, W.F] = g_F
        c_x[:-1, 2:] = self._local_wrench(lin.wrench_x)
        c_u = np.zeros((n1 - 1, PATH_SCALE.size, W.NU))
        c_u[:, 2:] = self._local_wrench(lin.wrench_u)
        return (model, c, (c_x / PATH_SCALE[None, :, None],
                           c_u / PATH_SCALE[None, :, None]))

    def dynamics_hessians(self, x, u):
        raise ValueError("solver.second_order is not available with "
                         "model.kind: welded")

    def project(self, zx: np.ndarray, zu: np.ndarray) -> tuple:
        zx = np.clip(zx, self._x_lower, self._x_upper)
        if self.input_bounds is None:
            zu = np.clip(zu, -self._u_limit, self._u_limit)
        return zx, zu

    def admissible(self, x_bar: np.ndarray, x: np.ndarray) -> bool:
        """Whether DDP may accept the trial ``x`` from ``x_bar``
        (:mod:`~drake_softcto.solvers.ddp`): not when it loses contact
        (normal force state <= 0) at a knot in contact in ``x_bar``. Out
        of contact the normal law's force and derivatives are zero, so
        nothing in the local model leads back, and a force floor's rows
        stay violated while their penalty grows (campaign case 098).
        It forbids no feasible plan: every config's
        ``task.min_normal_force`` is positive (checked on load), so a
        knot out of contact violates the force floor anyway."""
        before, after = self.normal_forces(x_bar), self.normal_forces(x)
        return not bool(np.any((before > 0.0) & (after <= 0.0)))

    def normal_forces(self, x: np.ndarray) -> np.ndarray:
        """The normal component of the force state at each knot."""
        return np.einsum("ki,ki->k", x[:, W.F],
                         self.sets.normals(x.shape[0]))

    def path_constraint_violation(self, x: np.ndarray,
                                  c: np.ndarray | None = None) -> float:
        """Largest violation of the path constraints' bounds in natural
        units (N, N m)."""
        if c is None:
            c = self.calc(x, np.zeros((x.shape[0] - 1, W.NU)))[1]
        excess = np.maximum(c - self.path_upper, self.path_lower - c)
        return float(max(np.max(excess * PATH_SCALE), 0.0))

    def to_paper_layout(self, x: np.ndarray, u: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
        """The plan as the paper's 29 states and 13 inputs (what
        ``trajectory.npz``, validation and the figures read); cached on
        the last ``(x, u)``."""
        key = (x.tobytes(), u.tobytes())
        if self._converted is None or self._converted[0] != key:
            self._converted = (key, self.dynamics.to_paper_layout(
                x, u, *self._calculated_kinematics(key)))
        x29, u13 = self._converted[1]
        return x29.copy(), u13.copy()

    def _calculated_kinematics(self, key: tuple) -> tuple:
        """``(kinematics, wrench)`` of a :meth:`calc` of the iterate with
        ``key``, or ``(None, None)``."""
        if self._calculated is not None and self._calculated[0] == key:
            return self._calculated[3:]
        return None, None

    def _constrained_layout(self, x: np.ndarray, u: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray]:
        """The paper's layout as the constraint sets read it (joint
        positions, tip velocity, force, inputs): no orientation states
        (their per-knot conversion is most of the cost; NaN there), or the
        full conversion if cached."""
        key = (x.tobytes(), u.tobytes())
        if self._converted is not None and self._converted[0] == key:
            return self._converted[1]
        return self.dynamics.to_paper_layout(
            x, u, *self._calculated_kinematics(key), orientation=False)

    def _local_wrench(self, W: np.ndarray, knots=None) -> np.ndarray:
        """Flange wrenches (n, 6, ...: values or Jacobian rows) at
        ``knots`` (default ``0..n-1``) as the wrench box reads them: in
        the world on the plane, in the path's local frames ``R_WS`` on a
        curved surface (torque and force each ``R_WS' w``)."""
        R_WS = self.cost.ref.R_WS
        if R_WS is None:
            return W
        k = np.arange(W.shape[0]) if knots is None else np.asarray(knots)
        R_T = np.swapaxes(R_WS[k], 1, 2)
        out = np.empty_like(W)
        for part in (slice(0, 3), slice(3, 6)):
            out[:, part] = np.einsum("kij,kj...->ki...", R_T, W[:, part])
        return out

    def _sets_layout(self, x: np.ndarray, u: np.ndarray) -> tuple:
        """:meth:`_constrained_layout` with the wrench in the frames the
        box reads it in (:meth:`_local_wrench`)."""
        x29, u13 = self._constrained_layout(x, u)
        if self.cost.ref.R_WS is not None:
            u13 = u13.copy()
            u13[:, L.W_U] = self._local_wrench(u13[:, L.W_U])
        return x29, u13

    def violations(self, x: np.ndarray, u: np.ndarray) -> dict:
        return self.sets.violation(*self._sets_layout(x, u))

    def constraint_violation(self, x: np.ndarray, u: np.ndarray) -> float:
        return float(max(self.violations(x, u).values()))

    def active_counts(self, x: np.ndarray, u: np.ndarray) -> dict:
        return self.sets.active_counts(*self._sets_layout(x, u))

    # -- the transcription protocol (solvers.mathematical_program) --------
    #: Units of the path rows of :meth:`evaluate_block` (natural units:
    #: N, N, then the wrench's N m and N).
    path_scale = PATH_SCALE

    def variable_scale(self) -> tuple[np.ndarray, np.ndarray]:
        """Units of the states (1 rad, 1 rad/s, 1 N: the projection
        block's) and of the inputs (10 N m), for a solver's variable
        scaling and the KKT judge's measures."""
        return np.ones(W.NX), np.full(W.NU, 10.0)

    def variable_bounds(self) -> tuple:
        """Boxes ``(x_lower, x_upper, u_lower, u_upper)``; ``x[0] =
        x0``."""
        n = self.horizon
        x_lower = np.full((n + 1, W.NX), -np.inf)
        x_upper = np.full((n + 1, W.NX), np.inf)
        m = self._x_lower.size
        x_lower[:, :m], x_upper[:, :m] = self._x_lower, self._x_upper
        x_lower[0] = x_upper[0] = self.x0
        return (x_lower, x_upper, np.tile(-self._u_limit, (n, 1)),
                np.tile(self._u_limit, (n, 1)))

    def path_constraint_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Rows at knot k+1: the contact set at ``x[k+1]`` (2) and the
        wrench of step k (6), natural units."""
        return self.path_lower * PATH_SCALE, self.path_upper * PATH_SCALE

    def jacobian_structure(self) -> tuple:
        """Masks of ``F_x``, ``F_u``, and of the path rows on ``x[k+1]``,
        on ``x[k]`` and on ``u[k]``."""
        m = PATH_SCALE.size
        g_x = np.zeros((m, W.NX), dtype=bool)
        g_x[:2] = True
        g_start = np.zeros((m, W.NX), dtype=bool)
        g_start[2:] = True
        g_u = np.zeros((m, W.NU), dtype=bool)
        g_u[2:] = True
        return (np.ones((W.NX, W.NX), dtype=bool),
                np.ones((W.NX, W.NU), dtype=bool), g_x, g_start, g_u)

    def evaluate_block(self, x: np.ndarray, u: np.ndarray,
                       first_knot: int) -> dict:
        """Cost, steps and path rows of knots ``k0..k0+n`` (see
        :meth:`~drake_softcto.paper.problem.SoftContactProblem.
        evaluate_block`; here the wrench rows depend on the interval's
        start and input)."""
        n = u.shape[0]
        lin = (self.linearize(x, u) if first_knot == 0 and n == self.horizon
               else self.dynamics.linearize(x, u, first_knot=first_knot))
        kin = lin.kinematics
        knots = first_knot + np.arange(n + 1)
        rows = (np.arange(n + 1) if first_knot + n == self.horizon
                else np.arange(n))
        cost = self.cost.calc(x[rows], u, kin.rows(rows), lin.wrench,
                              knots[rows])
        l_x, l_u, _, _, _ = self.cost.calc_diff(
            x[rows], u, kin.rows(rows), lin.wrench, lin.wrench_x,
            lin.wrench_u, knots[rows])
        cost_x = np.zeros((n + 1, W.NX))
        cost_x[rows] = l_x
        later = kin.rows(slice(1, None))
        g_c, g_v, g_F = self.sets.contact_constraints(
            later.v_WE, x[1:, W.F], self.kappa[knots[1:]], knots[1:])
        m = PATH_SCALE.size
        g_x = np.zeros((n, m, W.NX))
        g_x[:, :2, W.ARM] = g_v @ later.V_WE_x[:, 3:]
        g_x[:, :2, W.F] = g_F
        g_x_start = np.zeros((n, m, W.NX))
        g_x_start[:, 2:] = self._local_wrench(lin.wrench_x, knots[:n])
        g_u = np.zeros((n, m, W.NU))
        g_u[:, 2:] = self._local_wrench(lin.wrench_u, knots[:n])
        return {"cost": float(np.sum(cost)), "cost_x": cost_x,
                "cost_u": l_u, "x_next": lin.x_next, "F_x": lin.F_x,
                "F_u": lin.F_u,
                "g": np.hstack([g_c, self._local_wrench(lin.wrench,
                                                        knots[:n])]),
                "g_x": g_x, "g_x_start": g_x_start, "g_u": g_u}

    def evaluate_values(self, x: np.ndarray, u: np.ndarray) -> dict:
        """:meth:`evaluate_block` over the whole horizon without
        derivatives (``cost``, ``x_next``, ``g``): a line search's trial
        point, one step per knot from its own state (multiple
        shooting)."""
        n = u.shape[0]
        x_next = np.empty((n, W.NX))
        for k in range(n):
            x_next[k] = self.dynamics.step(x[k], u[k], k)
        cost, c = self.calc(x, u)
        c = c * PATH_SCALE
        return {"cost": cost, "x_next": x_next,
                "g": np.hstack([c[1:, :2], c[:-1, 2:]])}

    # -- the per-knot protocol (solvers.crocoddyl_solvers) -----------------
    def knot_terms(self, x: np.ndarray, u: np.ndarray | None, k: int
                   ) -> dict:
        """Knot ``k`` alone, as a per-knot action model sees it: the
        step's ``x_next`` from ``(x, u)``, the knot's ``cost`` term and
        its path rows ``g`` in :meth:`calc_diff`'s layout (natural
        units: the contact rows at ``x`` itself, the wrench rows of step
        ``k``). ``u = None``: the terminal knot ``N`` (cost and contact
        rows; the wrench rows 0). The derivatives come from
        :meth:`calc_diff` of the whole trajectory (one batch)."""
        x = np.asarray(x, dtype=float)
        terminal = u is None
        if terminal:
            kin = self.dynamics.kinematics(x[None], first_knot=k)
            wrench = np.zeros((0, 6))
            u1 = np.zeros((0, W.NU))
            x_next = None
        else:
            u1 = np.asarray(u, dtype=float)[None]
            x_next = self.dynamics.step(x, u1[0], k)
            kin, wrench = self.dynamics.kinematics_and_wrench(
                np.stack([x, x_next]), u1, first_knot=k)
            kin = kin.rows([0])
        cost = float(self.cost.calc(x[None], u1, kin, wrench, [k])[0])
        g_c, _, _ = self.sets.contact_constraints(
            kin.v_WE, x[None, W.F], self.kappa[[k]], [k])
        g = np.zeros(PATH_SCALE.size)
        g[:2] = g_c[0]
        if not terminal:
            g[2:] = self._local_wrench(wrench, [k])[0]
        return {"x_next": x_next, "cost": cost, "g": g}

    # -- starting point and reports ----------------------------------------
    def initial_guess(self, kind: str | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
        """``hold``: ``x0`` at every knot with the torques that hold it
        (a rollout, to round-off); ``ik``: the IK trajectory's arm
        states and forces with the hold torques."""
        kind = kind or self.config.solver.initial_guess
        n = self.horizon
        u = np.tile(self.u_hold, (n, 1))
        if kind == "hold":
            return np.tile(self.x0, (n + 1, 1)), u
        if kind == "ik":
            ref = self.reference.x
            return (np.hstack([ref[:, L.Q], ref[:, L.V], ref[:, L.F]]), u)
        raise ValueError("solver.initial_guess must be one of "
                         f"{', '.join(cfg.INITIAL_GUESSES)} (got {kind!r})")

    def chatter(self, x: np.ndarray, kin=None) -> tuple[float, float]:
        """``(tip_speed, rolling)``: how much the plan alternates knot to
        knot, each the RMS second difference over the knots, divided by
        the reference's peak tangential tip speed, of the tip's
        tangential speed less the reference's and of the tool sphere's
        rolling speed ``R |w_t|`` (the tangential angular velocity times
        the radius). Near 0 for a smooth plan (the default tasks
        0.004-0.10); 1.3-1.7 for the stick-slip plans of the wrench-
        limited lines, through the speed or the rolling
        (``docs/results/certified.md``)."""
        kin = kin if kin is not None else self.dynamics.kinematics(x)
        N = self.sets.normals(x.shape[0])

        def tangential(v):
            return np.linalg.norm(
                v - np.sum(v * N, axis=1)[:, None] * N, axis=1)

        v_ref = tangential(self.reference.v_WE[:x.shape[0]])
        peak = max(float(np.max(v_ref)), 1e-9)

        def alternation(a):
            if a.shape[0] < 3:
                return 0.0
            return float(np.sqrt(np.mean(np.diff(a, 2) ** 2))) / peak

        return (alternation(tangential(kin.v_WE) - v_ref),
                alternation(self.contact.radius * tangential(kin.w_WT)))

    @staticmethod
    def chatter_message(speed: float, rolling: float) -> str | None:
        """A line for a plan that did not converge and alternates knot to
        knot (:meth:`chatter`'s ``speed`` or ``rolling`` above
        :data:`CHATTER_RATIO`), else None."""
        if max(speed, rolling) <= CHATTER_RATIO:
            return None
        return (f"the plan alternates knot to knot (stick-slip: tip-speed "
                f"alternation {speed:.2f}, rolling {rolling:.2f} of the "
                f"reference's peak speed, above {CHATTER_RATIO:g}): the "
                "regularized friction gives less friction at a slow knot "
                "than at a fast one, which the force and wrench terms "
                "reward; docs/results/certified.md")

    def metrics(self, x: np.ndarray, u: np.ndarray) -> dict:
        """Force and path errors against the reference, the knot-rate
        alternation (:meth:`chatter`); on a curved surface also
        :func:`surface_metrics`."""
        ref = self.reference
        F_z = self.normal_forces(x)
        kin = self.dynamics.kinematics(x)
        speed, rolling = self.chatter(x, kin)
        out = {
            "tip_speed_chatter": speed,
            "rolling_chatter": rolling,
            "normal_force_rmse_N": float(np.sqrt(np.mean(
                (F_z - ref.normal_force) ** 2))),
            "path_rmse_m": float(np.sqrt(np.mean(np.sum(
                (kin.p_WE - ref.p_WE) ** 2, axis=1)))),
            "max_normal_force_N": float(np.max(F_z)),
            "min_normal_force_N": float(np.min(F_z)),
        }
        if self.surface.kind != "plane":
            out.update(surface_metrics(self.surface, ref, kin.p_WE,
                                       kin.R_WT))
        return out


def surface_metrics(surface, reference: Reference, p_WE: np.ndarray,
                    R_WT: np.ndarray) -> dict:
    """On a curved surface: ``path_max_error_on_surface_m`` (the largest
    tip error along the surface, the part of ``p - p_d`` in the tangent
    plane of the path's normal), ``tool_axis_max_angle_deg`` (the largest
    angle between the tool's axis and the surface's normal at the tip)
    and ``max_depth_error_m`` (the tip's signed distance against the
    reference's, ``-d(F_d)``)."""
    N = reference.normal
    e = p_WE - reference.p_WE
    e_t = e - np.sum(e * N, axis=1)[:, None] * N
    phi, N_tip, _ = surface.frame(p_WE)
    phi_ref, _, _ = surface.frame(reference.p_WE)
    cos = np.clip(np.sum(R_WT[:, :, 2] * N_tip, axis=1), -1.0, 1.0)
    return {"path_max_error_on_surface_m": float(np.max(np.linalg.norm(
                e_t, axis=1))),
            "tool_axis_max_angle_deg": float(np.degrees(np.max(np.arccos(
                cos)))),
            "max_depth_error_m": float(np.max(np.abs(phi - phi_ref)))}
