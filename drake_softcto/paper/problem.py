"""The paper's soft-contact optimal control problem, for DDP-ADMM.

:class:`SoftContactProblem` assembles, from a :class:`~drake_softcto.
problem.config.Config`: the arm-alone iiwa14 plant, the reference of the
task (:mod:`drake_softcto.problem.task`), the 29-state discrete dynamics
(:class:`~drake_softcto.paper.dynamics.DiscreteDynamics`), the cost
(:mod:`drake_softcto.problem.costs`), the coupling constraint
(:mod:`drake_softcto.problem.coupling`) and the projection sets
(:mod:`drake_softcto.problem.constraints`). It implements the problem
protocol of :mod:`drake_softcto.solvers.admm` (``step``, ``calc``,
``calc_diff``, the selections, ``project``, the violations); the solvers
know nothing about robots.

The initial state is the reference at ``t = 0``: the tool preloaded in
contact, ``F_z(0) = F_d(0)``, on the arm's tool frame at the IK posture.
The default initial guess (``solver.initial_guess: hold``) holds that
state at every knot with the quasi-static input that keeps it still
(:meth:`~drake_softcto.paper.dynamics.DiscreteDynamics.
quasi_static_input`); the solver has to find the motion and the force.
``ik`` starts at the IK trajectory of :mod:`drake_softcto.problem.
references` instead. Neither is a rollout (the free tool's tilt is
unstable, a held state drifts off), so the first DDP iteration rolls
out around the guess with its LQR feedback (``initial_is_rollout =
False``).
"""

from __future__ import annotations

import numpy as np

from drake_softcto.paper import layout as L
from drake_softcto.paper.dynamics import DiscreteDynamics
from drake_softcto.problem import config as cfg
from drake_softcto.problem.costs import CostTargets, TrackingCost
from drake_softcto.problem.coupling import (
    COUPLING_BAND,
    COUPLING_SCALE,
    coupling,
    coupling_jacobian,
)
from drake_softcto.problem.feasibility import infeasibility_evidence
from drake_softcto.problem.references import Reference, reference_inputs
from drake_softcto.problem.task import constraint_sets, task_reference
from drake_softcto.robot.frame_kinematics import Kinematics
from drake_softcto.robot.models import make_arm_plant
from drake_softcto.robot.tool_contact_step import ContactStepError
from drake_softcto.solvers.admm import shift_knots
from drake_softcto.solvers.ddp import QuadraticModel

#: Rows of the coupling a transcription states (see evaluate_block).
NLP_COUPLING_ROWS = slice(6, 12)


class SoftContactProblem:
    """The planning problem of one task (module docstring)."""

    nx, nu = L.NX, L.NU
    #: Exceptions meaning "the model is undefined at this point", which a
    #: general NLP solver may meet at its trial points.
    evaluation_errors = (ContactStepError,)

    def __init__(self, config: cfg.Config, workers: int | None = None):
        self.config = config
        task, solver = config.task, config.solver
        self.tool = cfg.tool_parameters(config)
        self.pad = cfg.pad_parameters(config)
        self.contact = cfg.contact_parameters(config)
        self.robot = make_arm_plant(self.tool)
        self.horizon = int(solver.horizon)
        self.dt = float(solver.dt)
        self.reference: Reference = task_reference(config, self.robot,
                                                   self.contact, self.pad)
        self.dynamics = DiscreteDynamics(
            self.robot, self.contact, self.dt, self.horizon,
            kappa=self.reference.kappa, kappa_rate=self.reference.kappa_rate,
            max_normal_force=task.max_normal_force,
            workers=solver.workers if workers is None else workers,
            contact_step=config.model.contact_step)
        self.reference.u = reference_inputs(self.dynamics, self.reference)
        self.x0 = self.reference.x[0].copy()
        #: The input that holds x0 still (effort target, ``hold`` guess).
        self.u_hold = self.dynamics.quasi_static_input(self.x0, 0)
        self.cost = TrackingCost(config.cost, self.reference, CostTargets.of(
            config.cost.objective, self.reference, self.u_hold))
        self.sets = constraint_sets(config, self.robot, self.tool.mass,
                                    self.reference.kappa)
        self.state_selection = self.sets.state_selection
        self.state_blocks = self.sets.state_blocks
        self.state_scale = self.sets.state_scale()
        #: The DDP block's input metric: the inputs' units.
        self.regularization_scale = self.sets.input_scale()
        if solver.input_limits == "ddp":
            # Control-limited DDP enforces the input boxes; the ADMM's
            # projection block keeps the state sets only.
            limit = self.sets.input_limit
            self.input_bounds = (-limit, limit)
            self.input_selection = np.zeros(0, dtype=int)
            self.input_blocks = np.zeros(0, dtype=int)
            self.input_scale = np.zeros(0)
        else:
            self.input_bounds = None
            self.input_selection = self.sets.input_selection
            self.input_blocks = self.sets.input_blocks
            self.input_scale = self.sets.input_scale()
        self.path_band = COUPLING_BAND / COUPLING_SCALE
        self._linearized = None

    def close(self) -> None:
        self.dynamics.close()

    def shift(self, knots: int, x0: np.ndarray) -> None:
        """The problem ``knots`` knots later, in place (a receding
        horizon's next problem, for warm-start studies): the reference,
        curvature, targets and sets advanced by ``knots`` (the task's end
        held), starting at ``x0``. Plan times stay ``0..T``."""
        if not (isinstance(knots, int) and 0 <= knots <= self.horizon):
            raise ValueError(f"knots must be an integer in [0, "
                             f"{self.horizon}] (got {knots!r})")
        ref = self.reference
        for name in ("p_WE", "v_WE", "a_WE", "normal_force", "force",
                     "kappa", "kappa_rate", "q", "qdot", "x", "u"):
            setattr(ref, name, shift_knots(getattr(ref, name), knots))
        self.dynamics.kappa[:] = ref.kappa
        self.dynamics.kappa_rate[:] = ref.kappa_rate
        self.x0 = L.check_state(x0, "x0").copy()
        self.cost = TrackingCost(self.config.cost, ref, CostTargets.of(
            self.config.cost.objective, ref, self.u_hold))
        self.sets = constraint_sets(self.config, self.robot, self.tool.mass,
                                    ref.kappa)
        self._linearized = None

    # -- the solver protocol ------------------------------------------------
    def step(self, x: np.ndarray, u: np.ndarray, i: int) -> np.ndarray:
        return self.dynamics.step(x, u, i)

    def kinematics(self, x: np.ndarray) -> Kinematics:
        """Float tool-frame kinematics of the arm at every knot."""
        rows = [self.dynamics.kinematics(x[i], i) for i in range(x.shape[0])]
        return Kinematics(*(np.array([getattr(r, name) for r in rows])
                            for name in ("p_WE", "R_WT", "w_WT", "v_WE",
                                         "p_prev", "R_prev")))

    def calc(self, x: np.ndarray, u: np.ndarray) -> tuple[float, np.ndarray]:
        kin = self.kinematics(x)
        cost = float(np.sum(self.cost.calc(x, u, kin)))
        return cost, coupling(x, kin, self.dt) / COUPLING_SCALE

    def linearize(self, x: np.ndarray, u: np.ndarray):
        """The dynamics' linearization of a whole trajectory, cached on
        the last ``(x, u)`` (a solver's stationarity check and its next
        iteration linearize the same point; only the cost terms
        differ)."""
        key = (x.tobytes(), u.tobytes())
        if self._linearized is None or self._linearized[0] != key:
            self._linearized = (key, self.dynamics.linearize(x, u))
        return self._linearized[1]

    def calc_diff(self, x: np.ndarray, u: np.ndarray) -> tuple:
        lin = self.linearize(x, u)
        kin = Kinematics.from_linearization(lin.arm)
        l_x, l_u, l_xx, l_uu = self.cost.calc_diff(x, u, kin)
        model = QuadraticModel(lin.F_x, lin.F_u, l_x, l_u, l_xx, l_uu,
                               np.zeros((u.shape[0], L.NU, L.NX)))
        c, J = coupling_jacobian(x, kin, self.dt)
        return (model, c / COUPLING_SCALE,
                J / COUPLING_SCALE[None, :, None])

    def dynamics_hessians(self, x: np.ndarray, u: np.ndarray) -> tuple:
        """Dynamics curvature for full DDP (``solver.second_order``).

        The coupling's own curvature stays Gauss-Newton (its Jacobian
        product in :meth:`calc_diff`).
        """
        return self.dynamics.hessians(x, u)

    def infeasibility_evidence(self) -> str | None:
        """As :meth:`~drake_softcto.welded.problem.
        WeldedSoftContactProblem.infeasibility_evidence`."""
        return infeasibility_evidence(self.config, self.reference)

    def project(self, zx: np.ndarray, zu: np.ndarray) -> tuple:
        # With input_bounds the input boxes are the DDP block's.
        return self.sets.project(zx, zu,
                                 project_inputs=self.input_bounds is None)

    def path_constraint_violation(self, x: np.ndarray,
                                  c: np.ndarray | None = None) -> float:
        """Largest coupling residual |c| in natural units (m, rad, m/s);
        from the normalized ``c`` of :meth:`calc` if given."""
        if c is not None:
            return float(np.max(np.abs(c * COUPLING_SCALE)))
        return float(np.max(np.abs(coupling(x, self.kinematics(x),
                                            self.dt))))

    def violations(self, x: np.ndarray, u: np.ndarray) -> dict:
        out = self.sets.violation(x, u)
        out["coupling"] = self.path_constraint_violation(x)
        return out

    def constraint_violation(self, x: np.ndarray, u: np.ndarray) -> float:
        return float(max(self.violations(x, u).values()))

    # -- the transcription protocol (solvers.mathematical_program) --------
    def variable_scale(self) -> tuple[np.ndarray, np.ndarray]:
        """Typical magnitudes of the states and inputs for a solver's
        variable scaling: 1 rad, 0.1 rad/s, 1 cm (the paths' size),
        0.1 rad, 0.1 m/s, 1 rad/s, 1 N; the inputs' units
        (:meth:`~drake_softcto.problem.constraints.ConstraintSets.
        input_scale`)."""
        x = np.concatenate([np.full(7, 1.0), np.full(7, 0.1),
                            np.full(3, 0.01), np.full(3, 0.1),
                            np.full(3, 0.1), np.full(3, 1.0),
                            np.full(3, 1.0)])
        return x, self.sets.input_scale()

    def variable_bounds(self) -> tuple:
        """Boxes ``(x_lower, x_upper, u_lower, u_upper)``, (N+1, 29) and
        (N, 13), ``+-inf`` where free; ``x[0]`` is fixed to ``x0``."""
        n, sets = self.horizon, self.sets
        x_lower = np.full((n + 1, L.NX), -np.inf)
        x_upper = np.full((n + 1, L.NX), np.inf)
        x_lower[:, L.Q], x_upper[:, L.Q] = sets.q_lower, sets.q_upper
        if sets.v_limit is not None:
            x_lower[:, L.V], x_upper[:, L.V] = -sets.v_limit, sets.v_limit
        x_lower[0] = x_upper[0] = self.x0
        limit = np.concatenate([sets.wrench_limit, sets.effort_limit])
        return (x_lower, x_upper, np.tile(-limit, (n, 1)),
                np.tile(limit, (n, 1)))

    def path_constraint_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of the rows of :meth:`evaluate_block`'s path constraints:
        the coupling's rate and velocity rows within the band (6), the
        contact set (2: the normal force within its bounds, the
        centripetal friction margin >= 0)."""
        band = COUPLING_BAND[NLP_COUPLING_ROWS]
        f_lower, f_upper = self.sets.contact_bounds()
        return (np.concatenate([-band, f_lower]),
                np.concatenate([band, f_upper]))

    def jacobian_structure(self) -> tuple[np.ndarray, np.ndarray,
                                          np.ndarray]:
        """Boolean masks of the structural nonzeros of ``F_x``, ``F_u`` and
        ``g_x``: the arm block sees the arm and all inputs, the tool block
        the tool and the wrench; the path rows are taken dense."""
        F_x = np.zeros((L.NX, L.NX), dtype=bool)
        F_x[L.ARM, L.ARM] = True
        F_x[L.TOOL, L.TOOL] = True
        F_u = np.zeros((L.NX, L.NU), dtype=bool)
        F_u[L.ARM, :] = True
        F_u[L.TOOL, L.W_U] = True
        m = self.path_constraint_bounds()[0].shape[0]
        return F_x, F_u, np.ones((m, L.NX), dtype=bool)

    def evaluate_block(self, x: np.ndarray, u: np.ndarray,
                       first_knot: int) -> dict:
        """Everything a transcription needs on knots ``k0..k0+n``.

        ``x`` (n+1, 29) and ``u`` (n, 13) start at ``k0 = first_knot``.
        Returns ``cost`` (knots k0..k0+n-1 with their inputs, and knot N
        when the block ends there) with ``cost_x`` (n+1, 29), ``cost_u``;
        the steps ``x_next`` (n, 29) with ``F_x``, ``F_u``; and the path
        constraints ``g`` (n, 8) at knots k0+1..k0+n with ``g_x`` (n, 8,
        29), bounds in :meth:`path_constraint_bounds`. Natural units.

        Only the coupling's rate and velocity rows are stated: with the
        semi-implicit step and the secant rates, its position and
        orientation rows at knot k+1 follow from those at knot k (and
        hold at the fixed, consistent knot 0), so stating them would
        make the constraint Jacobian rank-deficient (IPOPT's factorization
        then lacked ~3 negative eigenvalues per knot and spent most of its
        time in inertia correction). :func:`~drake_softcto.solvers.
        evaluation.evaluate_solution` still checks all 12 rows.
        """
        n = u.shape[0]
        lin = self.dynamics.linearize(x, u, first_knot=first_knot)
        kin = Kinematics.from_linearization(lin.arm)
        knots = first_knot + np.arange(n + 1)
        last = first_knot + n == self.horizon
        rows = np.arange(n + 1) if last else np.arange(n)
        cost_x = np.zeros((n + 1, L.NX))
        cost = self.cost.calc(x[rows], u, kin.rows(rows), knots[rows])
        l_x, l_u, _, _ = self.cost.calc_diff(x[rows], u, kin.rows(rows),
                                             knots[rows])
        cost_x[rows] = l_x
        c, c_x = coupling_jacobian(x[1:], kin.rows(slice(1, None)), self.dt)
        c, c_x = c[:, NLP_COUPLING_ROWS], c_x[:, NLP_COUPLING_ROWS]
        g_c, g_v, g_F = self.sets.contact_constraints(
            x[1:, L.V_E], x[1:, L.F], self.reference.kappa[knots[1:]])
        g_x = np.zeros((n, c.shape[1] + 2, L.NX))
        g_x[:, :c.shape[1]] = c_x
        g_x[:, c.shape[1]:, L.V_E] = g_v
        g_x[:, c.shape[1]:, L.F] = g_F
        return {"cost": float(np.sum(cost)), "cost_x": cost_x,
                "cost_u": l_u, "x_next": lin.x_next, "F_x": lin.F_x,
                "F_u": lin.F_u, "g": np.hstack([c, g_c]), "g_x": g_x}

    # -- starting point and reports ----------------------------------------
    def initial_guess(self, kind: str | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
        """The solvers' starting trajectory (``solver.initial_guess``).

        ``hold`` (default): the start state at every knot with the input
        that holds it still (:attr:`u_hold`, a defect of round-off only),
        the arm holding the tool on the pad; the solver must find the
        motion. ``ik``: the IK trajectory ``(x_ref, u_ref)`` of the
        reference (kinematically consistent; not the optimum of the
        task-space objective).
        """
        kind = kind or self.config.solver.initial_guess
        if kind == "ik":
            return self.reference.x.copy(), self.reference.u.copy()
        if kind == "hold":
            n = self.horizon
            return (np.tile(self.x0, (n + 1, 1)),
                    np.tile(self.u_hold, (n, 1)))
        raise ValueError("solver.initial_guess must be one of "
                         f"{', '.join(cfg.INITIAL_GUESSES)} (got {kind!r})")

    def metrics(self, x: np.ndarray, u: np.ndarray) -> dict:
        """Tracking errors of a planned trajectory (natural units)."""
        ref = self.reference
        F_z = x[:, L.F] @ self.sets.normal
        return {
            "normal_force_rmse_N": float(np.sqrt(np.mean(
                (F_z - ref.normal_force) ** 2))),
            "path_rmse_m": float(np.sqrt(np.mean(np.sum(
                (x[:, L.P_E] - ref.p_WE) ** 2, axis=1)))),
            "max_normal_force_N": float(np.max(F_z)),
            "min_normal_force_N": float(np.min(F_z)),
        }
