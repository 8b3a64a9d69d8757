"""Receding-horizon MPC in the loop (the paper's next step).

:class:`RecedingHorizonPlanner` (no Drake systems): every update, at
plan time ``t``, from the measured arm state and contact force, it plans
``mpc.horizon`` knots of ``solver.dt`` of the welded model toward the
task's reference from ``t`` (:meth:`~drake_softcto.welded.problem.
WeldedSoftContactProblem.window`; with ``mpc.limit_reference`` the force
profile limited to the task's force bounds), warm-started from the
previous solution shifted by the elapsed time (rolled out from the
measurement with that solution's DDP gains, ``mpc.warm_start``:
:meth:`RecedingHorizonPlanner._warm_start`), with at most
``mpc.iterations`` ADMM iterations of ``mpc.ddp_iterations`` DDP
iterations (no polish, no stationarity test:
the budget, not a tolerance, ends the solve; with
``mpc.feasibility_iterations`` a plan still outside a set beyond the KKT
judge's feasibility tolerance continues its splitting one ADMM iteration
at a time while the update's time, one more iteration as long as the
last included, stays within ``mpc.feasibility_budget`` of the period:
with the profile limited to the tightened force window, the
maximum-force case at 100 Hz went from 8 plans in 401 over its cap to
0-1, docs/results/mpc.md), its splitting (scaled
duals, projections, penalties) carried from the last update to the new
knot times (:meth:`~drake_softcto.solvers.admm.ADMMDuals.at_times`):
fresh zero duals at every update made each bound a weak quadratic pull
(57 % of the plans over a 5.5 N cap, 6.04 N in the loop). Its line search starts
from the step the last update left (:attr:`~drake_softcto.solvers.admm.
ADMMResult.next_step`) and takes the first accepted trial (``DDPOptions.
expand_steps`` off): on the eight with mismatch 1.56 rollouts per update
instead of 2.39 from 1, force RMSE 0.140 N against 0.153 N.
Its first plan, before the task starts, is solved to convergence from
the nominal start (as the offline plan is) and drives the first period.
The settling before the task is re-planned too, every period, holding
the task's start (its reference at plan time 0 at every knot:
:meth:`~drake_softcto.welded.problem.WeldedSoftContactProblem.
retarget` with ``hold``). Measured against the alternatives: one plan's
gains held for the whole settling, with the force 4 N off its plan on a
pad 2 mm lower (DDP's force gains are ~24 N m per N), threw the tool off
the pad and the arm into a diverging swing; re-planning the path's
first motion at plan time 0 from a start that never advances made the
settling swing by +-1 N (the maximum-force case peaked at 6.49 N);
planning the settling at its negative plan time (the start held until
plan time 0 enters the horizon) left 8 of the 35 sweep cells above 5 %
of the desired force (the stiff pads above the belief, up to 40 %).

Contact from no contact: the welded model's contact is its force state,
so a plan from a measured zero force could never press back; a measured
normal force below ``task.min_normal_force`` is raised to it for the
plan (:meth:`RecedingHorizonPlanner._seeded`, counted in
:attr:`MpcRecord.seeded`).

With ``mpc.estimate`` (:mod:`~drake_softcto.control.estimation`) the
controller samples the measured force and the tip's height every period
from station time 0, and each update plans with the latest estimate of
the pad's stiffness and surface height
(:meth:`~drake_softcto.welded.problem.WeldedSoftContactProblem.
set_pad_belief`: the model's law and the reference's tip height).

With ``mpc.force_offset`` the controller integrates the measured
normal force's error during the task (against the reference, or against
the plan in force's prediction: ``mpc.force_offset_error``) and each
update plans that far below the reference and inside the force bounds
(:meth:`MpcController._update_offset`: integral action, measured at 100
Hz; docs/results/mpc.md).
:class:`MpcController` (a Drake ``LeafSystem``) runs it in the station
(:func:`~drake_softcto.simulation.station.make_station` with
``torque_source``: the same plant, pad and force sensor as ``softcto
validate``): a periodic event every ``mpc.period`` reads
``estimated_state`` and ``force``; its ``joint_torques`` output, at the
plant's 1 kHz, is the plan's torques plus its DDP gains times the
measured state ``[q, qdot, F_measured]`` less the planned one
(first-order hold between knots). Feeding the plan instead as targets to
the station's Cartesian wrench controller, without the gains, was
measured to run the force away (5 to 28 N in 0.5 s on the circle: the
desired pose restarts at the measured pose every update).

Honest timing: a plan computed from the measurement at station time
``s`` (taking ``c`` seconds of wall time) is applied from ``s + max(
period, c)``; while a solve is running (``s + c``) no new update starts,
and updates skipped so are counted. ``c > period`` is an overrun.

The controller keeps its plans and records in Python attributes: one
instance belongs to one simulation (:meth:`MpcController.reset`).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_softcto.control.estimation import PadEstimator
from drake_softcto.interpolation import linear_rows
from drake_softcto.problem import config as cfg
from drake_softcto.solvers.admm import ADMMSolver
from drake_softcto.welded.problem import WeldedSoftContactProblem


@dataclass
class MpcPlan:
    """One update's plan: ``times`` (H+1) plan times of its knots, the
    model's ``model_x`` (H+1, 17) and ``model_u`` (H, 7), the DDP gains
    ``K`` (H, 7, 17), and how it was found. :attr:`x` (H+1, 29) and
    :attr:`u` (H, 13), the paper's layout, are computed when first read
    (not in the loop: the conversion costs about half a linearization)."""

    times: np.ndarray
    model_x: np.ndarray
    model_u: np.ndarray
    K: np.ndarray
    status: str
    iterations: int
    compute_s: float
    to_paper_layout: object = None
    _paper: tuple | None = None
    #: The planner's force offset ``d`` when it was made [N]
    #: (``mpc.force_offset``: its world force is ``N.F + d``).
    force_offset: float = 0.0

    def _converted(self) -> tuple:
        if self._paper is None:
            self._paper = self.to_paper_layout(self.model_x, self.model_u)
        return self._paper

    @property
    def x(self) -> np.ndarray:
        return self._converted()[0]

    @property
    def u(self) -> np.ndarray:
        return self._converted()[1]


class RecedingHorizonPlanner:
    """Plans from measurements (module docstring)."""

    def __init__(self, config: cfg.Config,
                 problem: WeldedSoftContactProblem | None = None):
        from drake_softcto.planning import admm_options

        if config.model.kind != "welded":
            raise ValueError(
                "MPC needs model.kind: welded (the paper's model has an "
                "unstable free-tool mode open loop and solves ~3x slower)")
        self.config = config
        m = config.mpc
        self.full = problem or WeldedSoftContactProblem(
            config, limit_reference=m.limit_reference,
            probe=m.probe_amplitude > 0.0, reference_margin=m.force_margin)
        self.window = self.full.window(m.horizon)
        if m.force_margin > 0.0:
            # Constraint tightening of the normal-force row (row 0 of the
            # path constraints, in newtons).
            w = self.window
            w.path_lower, w.path_upper = (w.path_lower.copy(),
                                          w.path_upper.copy())
            w.path_lower[0] += m.force_margin
            w.path_upper[0] -= m.force_margin
        self.dt = self.full.dt
        #: The window's path bounds without an offset (``force_offset``).
        self._path_bounds = (self.window.path_lower.copy(),
                             self.window.path_upper.copy())
        #: The normal force's offset, measured less model [N]
        #: (``mpc.force_offset``; :class:`MpcController` estimates it).
        self.force_offset = 0.0
        self._converged_options = admm_options(config)
        self.options = dataclasses.replace(
            self._converged_options, max_iterations=m.iterations,
            ddp_iterations=m.ddp_iterations, polish=False,
            stationarity_test=False, expand_steps=False)
        self._previous: tuple | None = None
        #: Whether the last plan started from a seeded force
        #: (:meth:`_seeded`).
        self.seeded = False
        self._first_step = 1.0
        #: The last update's splitting and knot times (duals carried).
        self._duals: tuple | None = None

    def reset(self) -> None:
        self._previous = None
        self._first_step = 1.0
        self._duals = None
        self.force_offset = 0.0
        if self.window.pad_belief != (1.0, 0.0):
            self.window.set_pad_belief(1.0, 0.0)  # the config's pad

    def _seeded(self, F: np.ndarray) -> tuple[np.ndarray, bool]:
        """``F``, or ``F`` with its normal component raised to
        ``task.min_normal_force`` when it is below (True): the welded
        model's contact is its force state, so from a measured zero (the
        tool off the pad) it could never plan its way back into contact;
        from the seed its plan presses toward the reference force and the
        measurement takes over once the tool touches."""
        N = self._normal
        f_min = self.config.task.min_normal_force
        f_n = float(N @ F)
        if f_n >= f_min:
            return F, False
        return F + (f_min - f_n) * N, True

    def _offset_targets(self) -> None:
        """The window's force target and its normal-force and friction
        rows in the model's terms: the world's less :attr:`force_offset`
        along the normal (``mpc.force_offset``)."""
        w, d = self.window, self.force_offset
        lower, upper = self._path_bounds
        if d == 0.0:
            w.path_lower, w.path_upper = lower, upper
            return
        force = w.cost.ref.force  # along each knot's normal, as row 0
        w.cost.ref.force = force - d * w.sets.normals(force.shape[0])
        shift = np.zeros_like(lower)
        shift[0] = d  # N.F in [F_min, F_max] (row 0, in newtons)
        shift[1] = w.sets.friction_coefficient * d  # mu N.F + ... >= 0
        w.path_lower, w.path_upper = lower - shift, upper - shift

    def _guess(self, x0: np.ndarray, times: np.ndarray):
        w = self.window
        if self._previous is None:
            u = np.tile(w.dynamics.quasi_static_input(x0), (w.horizon, 1))
            return np.tile(x0, (w.horizon + 1, 1)), u
        t_prev, x_prev, u_prev, _ = self._previous
        x = linear_rows(times, t_prev, x_prev)
        u = linear_rows(times[:-1], t_prev[:u_prev.shape[0]], u_prev)
        x[0] = x0
        return x, u

    def _warm_start(self, x0: np.ndarray, x_bar: np.ndarray,
                    u_bar: np.ndarray, times: np.ndarray, hold: bool
                    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The guess ``(x, u)`` from the measured ``x0`` and the last plan
        at the new knot times ``(x_bar, u_bar)`` (``mpc.warm_start``):
        ``u_bar`` rolled out, or ``u_bar + K (x - x_bar)`` with the last
        plan's gains ``K`` (of the knot interval each new knot falls in)
        during the task. The welded model has no unstable mode, so an
        open-loop rollout of a plan's own inputs stays finite; but its
        force state integrates the inputs' error, and over the horizon
        the guess drifted from the plan (the maximum-force case's
        settling plans reached 10 N at their end). None when neither
        rollout is finite (a loop that ran away from its plans: the
        2 mm-lower circle with the force offset's integral too fast for
        a 50 Hz loop ended in a traceback here); the caller then holds
        the start."""
        w = self.window
        t_prev, _, _, K = self._previous
        if (self.config.mpc.warm_start == "open_loop" or hold
                or K is None):
            return self._open_loop(x0, u_bar)
        knot = np.clip(np.searchsorted(t_prev[:K.shape[0]],
                                       times[:-1] + 1e-9, side="right") - 1,
                       0, K.shape[0] - 1)
        K = K[knot]
        closed_loop = getattr(w.dynamics, "rollout_closed_loop", None)
        if closed_loop is not None:
            out = closed_loop(x0, u_bar, x_bar, K)
        else:  # the per-knot backends
            x, u = np.empty_like(x_bar), np.empty_like(u_bar)
            x[0] = x0
            for i in range(u.shape[0]):
                u[i] = u_bar[i] + K[i] @ (x[i] - x_bar[i])
                x[i + 1] = w.dynamics.step(x[i], u[i], i)
            out = (x, u) if np.all(np.isfinite(x)) else None
        if out is None:  # not finite: the inputs as they were
            return self._open_loop(x0, u_bar)
        return out

    def _open_loop(self, x0: np.ndarray, u: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray] | None:
        """``u`` rolled out from ``x0``, or None where a step is not
        finite (a loop that ran away from its plans)."""
        try:
            return self.window.dynamics.rollout(x0, u), u
        except ArithmeticError:
            return None

    def plan_tolerances(self) -> dict:
        """The violation a plan may have in each set and still count as
        feasible: the KKT judge's feasibility tolerance in the set's unit
        (1 rad, 1 N; 10 N m for the torques, as the judge's)."""
        tol = self.config.solver.kkt_feasibility_tolerance
        return {"joint_limits": tol, "input_limits": 10.0 * tol,
                "min_normal_force": tol, "max_normal_force": tol,
                "centripetal_friction": tol}

    def world_states(self, x_model: np.ndarray) -> np.ndarray:
        """Planned states with the force raised by the offset (``F + d
        N``, ``mpc.force_offset``; unchanged without)."""
        d = self.force_offset
        if d == 0.0:
            return x_model
        x = x_model.copy()
        x[:, 14:] += d * self.window.sets.normals(x.shape[0])
        return x

    def plan_outside(self, x: np.ndarray, u: np.ndarray) -> bool:
        """Whether a plan (model terms) is outside a set by more than
        :meth:`plan_tolerances` in the world's terms (its force plus
        the offset), at a knot after the first (the first is the
        measurement's)."""
        tol = self.plan_tolerances()
        violations = self.window.violations(self.world_states(x), u)
        return any(v > tol.get(name, 0.0) for name, v in violations.items())

    def plan_at(self, t: float, q: np.ndarray, v: np.ndarray,
                F: np.ndarray, converge: bool = False, hold: bool = False
                ) -> MpcPlan:
        """A plan from the measured state at plan time ``t``
        (``converge``: full solver settings, for the first plan; ``hold``:
        the reference at ``t`` at every knot, for the settling)."""
        start = time.perf_counter()
        w = self.window
        self._normal = w.normal_at(q)
        F, self.seeded = self._seeded(F)
        x0 = np.concatenate([q, v, F])
        w.retarget(x0, t, hold=hold)
        self._offset_targets()
        times = t + self.dt * np.arange(w.horizon + 1)
        x, u = self._guess(x0, times)
        options = self._converged_options if converge else self.options
        rollout = False
        if self._previous is not None:
            guess = self._warm_start(x0, x, u, times, hold)
            if guess is not None:
                (x, u), rollout = guess, True
            else:  # no finite rollout of the last plan: the start held
                x = np.tile(x0, (w.horizon + 1, 1))
                u = np.tile(w.dynamics.quasi_static_input(x0),
                            (w.horizon, 1))
        duals = None
        if self._duals is not None and self.config.mpc.carry_duals:
            duals = self._duals[1].at_times(self._duals[0], times)
        solver = ADMMSolver(w, options)
        result = solver.solve(
            u, x, initial_is_rollout=rollout,
            first_step=self._first_step, duals=duals, reproject=True)
        iterations = result.iterations
        m = self.config.mpc
        extra = 0
        # One more iteration takes about what the last one took.
        last = result.solve_time / max(result.iterations, 1)
        while (not converge and extra < m.feasibility_iterations
               and time.perf_counter() - start + last
               <= m.feasibility_budget * m.period
               and result.x_trj is not None
               and self.plan_outside(result.x_trj, result.u_trj)):
            # The splitting continued (module docstring): DDP's iterate
            # is its own rollout, the duals and penalties as they are.
            began = time.perf_counter()
            result = solver.solve(
                result.u_trj, result.x_trj, initial_is_rollout=True,
                first_step=result.next_step, duals=result.duals)
            last = time.perf_counter() - began
            iterations += result.iterations
            extra += 1
        self._first_step = result.next_step
        if result.duals is not None:
            self._duals = (times, result.duals)
        if result.x_trj is not None and np.all(np.isfinite(result.x_trj)):
            x, u = result.x_trj, result.u_trj
        K = result.feedback_gains
        self._previous = (times, x, u, K)
        return MpcPlan(times, x, u,
                       np.zeros((w.horizon, 7, 17)) if K is None else K,
                       result.status, iterations,
                       time.perf_counter() - start,
                       w.dynamics.to_paper_layout,
                       force_offset=self.force_offset)


@dataclass
class MpcRecord:
    """What the updates did: station times, compute times [s], overruns
    and skipped updates, ADMM iterations and statuses per update."""

    times: list = field(default_factory=list)
    compute_s: list = field(default_factory=list)
    iterations: list = field(default_factory=list)
    statuses: list = field(default_factory=list)
    overruns: int = 0
    skipped: int = 0
    #: Updates planned from a seeded force (the tool measured off the
    #: pad, :meth:`RecedingHorizonPlanner._seeded`).
    seeded: int = 0
    #: Each plan's largest violation per set (natural units).
    plan_violations: list = field(default_factory=list)
    #: The violation a plan may have and still count as feasible: the
    #: KKT judge's feasibility tolerance in each set's unit.
    plan_tolerances: dict = field(default_factory=dict)
    #: Per plan, whether its first knot (the measured or predicted state,
    #: not the plan's to choose) is outside the normal-force bounds by
    #: more than their tolerance.
    plan_starts_outside: list = field(default_factory=list)

    def plan_summary(self) -> dict:
        """``plans_violating_fraction`` (plans with any set beyond its
        tolerance), per set, and each set's largest plan violation."""
        if not self.plan_violations:
            return {"plans_violating_fraction": None}
        names = list(self.plan_violations[0])
        tol = self.plan_tolerances

        def over(v, name):
            return v[name] > tol.get(name, 0.0)

        violating = np.array([any(over(v, n) for n in names)
                              for v in self.plan_violations])
        outside = np.array(self.plan_starts_outside, dtype=bool)
        inside = ~outside if outside.size == violating.size else None
        return {
            "plans_violating_fraction": float(np.mean(violating)),
            # The plans whose first knot (the measured state) is outside
            # the force bounds, and of the others the fraction that still
            # exceeds a set: what the planner chose, not what it measured.
            "plans_starting_outside_fraction": (
                None if inside is None else float(np.mean(outside))),
            "plans_violating_fraction_of_inside_starts": (
                None if inside is None or not inside.any()
                else float(np.mean(violating[inside]))),
            "plans_violating_fraction_per_set": {
                n: float(np.mean([over(v, n) for v in self.plan_violations]))
                for n in names},
            "plan_violation_max": {
                n: float(max(v[n] for v in self.plan_violations))
                for n in names},
        }

    def summary(self, period: float) -> dict:
        c = 1e3 * np.asarray(self.compute_s)
        statuses = {}
        for s in self.statuses:
            statuses[s] = statuses.get(s, 0) + 1
        return {
            "updates": len(self.times),
            "update_time_ms": {
                "median": float(np.median(c)) if c.size else None,
                "p95": float(np.percentile(c, 95)) if c.size else None,
                "max": float(np.max(c)) if c.size else None},
            "overruns": int(self.overruns),
            "skipped_updates": int(self.skipped),
            "seeded_updates": int(self.seeded),
            "iterations_per_update": (float(np.mean(self.iterations))
                                      if self.iterations else None),
            "statuses": statuses,
            "period_s": period,
        }


class MpcController(LeafSystem):
    """The planner in the loop (module docstring); with ``fixed_plan``
    the same output law on one plan, never re-planned.

    Input ports ``estimated_state`` (14) and ``force`` (6, the sensor's
    ``[F_W, p_WC]``); output port ``joint_torques`` (7). ``settle_time``:
    station time of plan time 0 (before it the station settles on the
    task's start, re-planned every period; with ``fixed_plan`` on its
    first knot's torques and gains).
    """

    def __init__(self, planner: RecedingHorizonPlanner, settle_time: float,
                 duration: float, fixed_plan: MpcPlan | None = None):
        super().__init__()
        self.planner = planner
        #: A plan executed with its gains and never re-planned (the
        #: ``plan_gains`` mode), or None.
        self.fixed_plan = fixed_plan
        self.period = float(planner.config.mpc.period)
        self.settle_time = float(settle_time)
        self.duration = float(duration)
        self._state = self.DeclareVectorInputPort("estimated_state", 14)
        self._force = self.DeclareVectorInputPort("force", 6)
        self.DeclareVectorOutputPort("joint_torques", 7, self._torques)
        # From the first period on: the settling is re-planned too
        # (holding the task's start), not one plan's gains for
        # ``settle_time``. (At station time 0 the force sensor has no
        # contact result yet: the first, converged plan runs until then.)
        self.DeclarePeriodicPublishEvent(self.period, self.period,
                                         self._update)
        m = planner.config.mpc
        #: Offset-free force (``mpc.force_offset``): the time constant of
        #: the offset's estimate [s], or None.
        self.offset_time_constant = (
            float(m.force_offset_time_constant)
            if m.force_offset and fixed_plan is None else None)
        #: The pad's online estimate (``mpc.estimate``), or None.
        self.estimator = None
        if m.estimate != "off" and fixed_plan is None:
            self.estimator = PadEstimator(
                planner.full.contact, float(planner.full.surface.top[2]),
                m.estimate, self.period, m.estimate_time_constant,
                m.estimate_force_noise, m.estimate_prior_stiffness,
                m.estimate_prior_height, m.estimate_min_force)
            # Sampled from the start (the settling's contact too), not
            # only at the updates.
            self.DeclarePeriodicPublishEvent(self.period, 0.0,
                                             self._sample)
        self.reset()

    def reset(self) -> None:
        """Plans and records for a new simulation; the first plan (plan
        time 0, from the nominal start) is solved to convergence."""
        self.planner.reset()
        x0 = self.planner.full.x0
        first = self.fixed_plan or self.planner.plan_at(
            0.0, x0[:7], x0[7:14], x0[14:], converge=True)
        self.first_plan = first
        self.plans = [(-np.inf, first)]
        self.busy_until = -np.inf
        self.record = MpcRecord(
            plan_tolerances=self.planner.plan_tolerances())
        if self.estimator is not None:
            self.estimator.reset()
        #: ``mpc.force_offset``: the station time of the last update and,
        #: per update, station time and offset [N].
        self._last_offset_update: float | None = None
        self.offsets: list = []
        #: Every sample: station time [s], the :class:`~drake_softcto.
        #: control.estimation.PadEstimate` after it, the tip's lowest point
        #: along the normal [m], the normal force [N], the depth rate
        #: [m/s], the normal's vertical component.
        self.estimates: list = []

    def _sample(self, context) -> None:
        """One sample of the pad's estimator (the measured normal force
        and the tip's height by forward kinematics)."""
        qv = self._state.Eval(context)
        F = self._force.Eval(context)[:3]
        window = self.planner.window
        dynamics = window.dynamics
        terms = dynamics.arm.terms([0], qv[None, :7], qv[None, 7:])
        R = self.planner.full.contact.radius
        centre = terms.p_WE[0] + R * terms.R_WT[0][:, 2]  # the tool sphere's
        if window.surface.kind == "plane":
            N = np.asarray(dynamics.N)
            # The sphere's lowest point along N (p_WE is the tip on the
            # tool's axis: R (1 - cos(tilt)) above it when tilted).
            z = float(N @ centre) - R
        else:  # its distance to the surface, as a height over the top
            phi, N, _ = window.surface.frame(centre)
            N = N[0]
            z = self.estimator.h_b + float(phi[0]) - R
        rate = -float(N @ (terms.J[0, 3:] @ qv[7:]))  # J: angular first
        f_n = float(N @ F)
        self.estimator.update(z, f_n, rate, float(N[2]))
        self.estimates.append((context.get_time(),
                               self.estimator.estimate(), z, f_n, rate,
                               float(N[2])))

    def _update(self, context) -> None:
        if self.fixed_plan is not None:
            return
        s = context.get_time()
        t = s - self.settle_time
        if t > self.duration + 1e-9:
            return
        if s < self.busy_until - 1e-12:
            self.record.skipped += 1
            return
        x = np.concatenate([self._state.Eval(context),
                            self._force.Eval(context)[:3]])
        if self.offset_time_constant is not None:
            self._update_offset(s, x)
        t_plan = max(t, 0.0)  # settling: the task's start, held
        if self.planner.config.mpc.compensate_delay:
            # The plan applies from s + period (without an overrun): plan
            # from the state predicted then, through the plan in force.
            x = self._predict(s, x, self.period)
            t_plan = max(t + self.period, 0.0)
        if self.estimator is not None and self.estimates:
            e = self.estimates[-1][1]
            self.planner.window.set_pad_belief(e.stiffness_ratio,
                                               e.surface_offset_m)
        plan = self.planner.plan_at(t_plan, x[:7], x[7:14], x[14:],
                                    hold=t < 0.0)
        c = plan.compute_s
        self.busy_until = s + c
        self.plans.append((s + max(self.period, c), plan))
        if c > self.period:
            self.record.overruns += 1
        r = self.record
        if t >= 0.0:  # the task's plans (the settling's hold the start)
            # In the world's terms: the plan's force plus the offset
            # (what the loop's integral action expects of it).
            x_world = self.planner.world_states(plan.model_x)
            r.plan_violations.append(self.planner.window.violations(
                x_world, plan.model_u))
            r.plan_starts_outside.append(self._start_outside(x_world[0]))
        r.times.append(s)
        r.compute_s.append(c)
        r.iterations.append(plan.iterations)
        r.statuses.append(plan.status)
        r.seeded += int(self.planner.seeded)

    def _update_offset(self, s: float, x: np.ndarray) -> None:
        """Integral action on the normal force (``mpc.force_offset``):
        the offset ``d`` by which the planner's force target and bounds
        are lowered (:meth:`RecedingHorizonPlanner._offset_targets`)
        integrates the measured normal force's error, ``d += min(1, (s -
        s_last) / tau) e``, while in contact (at least
        ``task.min_normal_force``): a steady error of the loop (the
        station's pad law against the belief, varying along the path) is
        removed, as the integral action of offset-free MPC (Pannocchia
        and Rawlings 2003) removes a constant disturbance. ``e`` (``mpc.
        force_offset_error``): against the limited reference at plan
        time, ``F_n - F_ref``, or against the plan in force at ``s``,
        ``F_n - (N.F_plan + d_plan)`` (its first-order hold, in the
        world's terms), the disturbance observer's form: the loop's lag
        behind a rising reference is no disturbance (against the
        reference it wound ``d`` to -0.06 N on the maximum-force case's
        first rise and the loop overshot the cap after it). From the
        task's start only: the settling's first contact (the tool
        landing, up to 8.5 N) is no steady error."""
        planner = self.planner
        N = planner.window.normal_at(x[:7])
        f_meas = float(N @ x[14:])
        last, self._last_offset_update = self._last_offset_update, s
        t = s - self.settle_time
        if (last is not None and t >= 0.0
                and f_meas >= planner.config.task.min_normal_force):
            if planner.config.mpc.force_offset_error == "plan":
                plan = self._active(s)
                k, a = self._interval(plan, s)
                F_plan = ((1.0 - a) * plan.model_x[k, 14:]
                          + a * plan.model_x[k + 1, 14:])
                f_expected = float(N @ F_plan) + plan.force_offset
            else:
                ref = planner.full.reference
                t = min(t, float(ref.times[-1]))
                f_expected = float(np.interp(t, ref.times,
                                             ref.normal_force))
            gain = min(1.0, (s - last) / self.offset_time_constant)
            planner.force_offset += gain * (f_meas - f_expected)
        self.offsets.append((s, planner.force_offset))

    def _start_outside(self, x0: np.ndarray) -> bool:
        """Whether the normal force of a plan's first knot (world terms)
        is outside the task's force bounds by more than the judge's
        tolerance."""
        window = self.planner.window
        sets = window.sets
        f = float(window.normal_forces(x0[None])[0])
        tol = self.record.plan_tolerances["max_normal_force"]
        return bool(f > sets.max_normal_force + tol
                    or f < sets.min_normal_force - tol)

    def _predict(self, s: float, x: np.ndarray, horizon: float
                 ) -> np.ndarray:
        """The state ``horizon`` seconds after station time ``s`` from
        ``x = [q, qdot, F]``: the planner's model stepped under the
        commands of the plan in force (:meth:`_command`), whole steps of
        ``solver.dt`` and the last one's fraction by linear
        interpolation."""
        dt = self.planner.dt
        dynamics = self.planner.window.dynamics
        remaining, time_s = horizon, s
        while remaining > 1e-12:
            plan = self._active(time_s)
            u = self._command(plan, time_s, x)
            x_next = dynamics.step(x, u, 0)
            fraction = min(1.0, remaining / dt)
            x = x + fraction * (x_next - x)
            remaining -= fraction * dt
            time_s += fraction * dt
        return x

    def _command(self, plan: MpcPlan, s: float, x: np.ndarray
                 ) -> np.ndarray:
        """``tau_k + K_k (x - x_plan(t))`` of ``plan`` at station time
        ``s`` (first-order hold of the planned state; before a plan's
        first knot, that knot's torques and gains)."""
        k, a = self._interval(plan, s)
        x_plan = (1.0 - a) * plan.model_x[k] + a * plan.model_x[k + 1]
        return plan.model_u[k] + plan.K[k] @ (x - x_plan)

    def _active(self, s: float) -> MpcPlan:
        for apply_at, plan in reversed(self.plans):
            if apply_at <= s + 1e-12:
                return plan
        return self.plans[0][1]

    def _interval(self, plan: MpcPlan, s: float) -> tuple[int, float]:
        """Knot interval and fraction of plan time ``s - settle``."""
        t = s - self.settle_time
        n = plan.model_u.shape[0]
        k = int(np.clip(np.floor((t - plan.times[0]) / self.planner.dt),
                        0, n - 1))
        return k, float(np.clip((t - plan.times[k]) / self.planner.dt,
                                0.0, 1.0))

    def _torques(self, context, output) -> None:
        """``tau = tau_k + K_k (x - x_plan(t))`` with ``x = [q, qdot,
        F_measured]`` (first-order hold of the planned state; before the
        task starts, the first knot's hold torques and gains)."""
        s = context.get_time()
        x = np.concatenate([self._state.Eval(context),
                            self._force.Eval(context)[:3]])
        output.SetFromVector(self._command(self._active(s), s, x))
