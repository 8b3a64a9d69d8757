"""ADMM around DDP for constrained trajectory optimization (paper Alg. 1).

The problem (no robot knowledge here) provides, besides ``x0``,
``horizon``, ``nx``, ``nu`` and ``step``:

* ``calc(x_trj, u_trj) -> (cost, c)`` and ``calc_diff(x_trj, u_trj) ->
  (QuadraticModel, c, c_x)``: the cost and, optionally, nonlinear path
  constraints, normalized (``(N+1, n_c)``, with Jacobians ``c_x``
  ``(N+1, n_c, nx)``, or a pair ``(c_x, c_u)`` with ``c_u`` ``(N, n_c,
  nu)`` for constraints that depend on the knot's input too; ``None`` if
  there are none) to satisfy ``path_lower <= c <= path_upper``
  componentwise (or the band ``|c| <= path_band``; an equality is the
  limit of a tight band); ``path_constraint_violation(x_trj, c)`` gives
  their largest violation in natural units;
* the projection block: ``state_selection`` and ``input_selection``
  (indices of the state and input components ``z = (S_x x, S_u u)`` that
  are constrained), ``state_scale`` and ``input_scale`` (their units, so
  that ``D z = z / scale`` is dimensionless), optionally
  ``state_blocks`` and ``input_blocks`` (a block number per selected
  component; each block has its own penalty, like the paper's ``rho_j,
  rho_u, rho_f``), ``project(z_x, z_u)`` (the Euclidean projection in the
  scaled norm onto the constraint sets) and ``constraint_violation(x_trj,
  u_trj)`` (in natural units, for reports).

Scaled ADMM (Boyd et al. 2011, Sec. 3.1.1), primal variables
``phi = (x, u)`` and ``phi_hat = (z_hat, c_hat)``, scaled duals
``(w, y)``::

    phi     <- argmin  C(x, u) + rho/2 |D (z(x, u) - z_hat + w)|^2
                       + rho_c/2 |c(x) - c_hat + y|^2   s.t. dynamics (DDP)
    z_hat   <- Proj(z(x, u) + w),     c_hat <- clip(c(x) + y, -b, b)
    w       <- w + z(x, u) - z_hat,   y <- y + c(x) - c_hat

with over-relaxation (Sec. 3.4.3): ``z`` in the last two updates is
replaced by ``a z + (1 - a) z_hat_prev``, ``a = over_relaxation`` (1.6).
DDP is warm-started from the previous iterate and runs at most
``ddp_iterations`` iterations; its line search starts from twice the
step it last accepted (``step_growth``). The nonlinear path constraints
enter the DDP block as an augmented-Lagrangian term (Gauss-Newton),
which is where their nonlinearity is handled: a nonconvex manifold has
no projection, but its values can be clipped to the band.

Residuals (Boyd Sec. 3.3) in the infinity norm of the scaled variables,
as OSQP does (Stellato et al. 2020; independent of the horizon):
``r = max(|D (z - z_hat)|, |c - c_hat|)`` and ``s = max(rho |D (z_hat -
z_hat_prev)|, rho_c |c_hat - c_hat_prev|)``, over knots 1..N (``rho``
per block). ADMM's dual residual assumes an exact primal update; the
*stationarity test* checks it: the DDP block's Newton decrement at the
iterate it returned (:class:`~.ddp.DDPResult` ``expected_reduction``,
taken at the least regularization, never at the ``mu`` its line
searches grew) must be below ``ddp_tolerance |J| + 1e-12``, i.e. the augmented
Lagrangian (the coupling's and the proximal terms) is stationary there.
It is the coupling's stationarity test: with a zero band ``c_hat = 0``
and the coupling's split dual residual vanishes identically, while the
decrement does not until the coupling's multiplier is consistent.
Tolerances
``eps_pri = eps_abs + eps_rel max(|D z|, |D z_hat|, |c|, |c_hat|)`` and
``eps_dual = eps_abs + eps_rel max(rho |D w|, rho_c |y|)``.

Penalty updates: residual balancing (Sec. 3.4.1) per block: a block's
``rho`` doubles when its ``r > mu s`` and halves when ``s > mu r`` (``mu =
balancing_ratio``, 2 by default: Boyd's 10 reacts too late here), and its
scaled duals are rescaled by the inverse factor; a block's ``rho`` that
just moved does not move back for ``balancing_hold`` (5) iterations.
Measured (circle, N = 30, effort limited to 17.5 %): without the hold
rho flip-flopped between 0.4 and 0.8 every iteration and 200 iterations
did not converge; with it, 55. Every binding case of the tests converges
with the same settings (``docs/results/planning.md``). The coupling's
``rho_c`` follows the method of multipliers instead (Nocedal and Wright,
Alg. 17.4): it doubles (up to ``coupling_penalty_max``, ``y`` rescaled)
when the coupling residual did not fall below ``coupling_decrease`` times
its previous value while above ``eps_pri``; bounded path constraints
(``path_lower``/``path_upper``, inequalities) are balanced on their own
residuals like a block instead (measured on the welded model: with the
multiplier rule rho_c grew to 4e4 and the dual residual with it).
Balancing each block on its
own residuals lets the penalty of a block whose constraints are inactive
fall away, so that its proximal term stops slowing the DDP block down.

Stopping conditions (``ADMMResult.status``, with the rule that fired in
``ADMMResult.stopping_rule``). Every ``converged`` iterate has passed
the **KKT judge** (:mod:`.kkt`, ``options.kkt``; skipped only for a
problem without the transcription protocol, or with ``kkt = None``):
stationarity of the Lagrangian measured at the least regularization,
feasibility as distances to the sets, complementarity; its report is
``ADMMResult.kkt`` (also for iterates that did not pass). The residual
tests below only say *when* to ask the judge:

* ``converged``, rule ``residuals``: ``r <= eps_pri``, ``s <= eps_dual``,
  the stationarity test, the largest path-constraint violation (natural
  units) ``<= coupling_tolerance``, and, when ``violation_tolerance`` is
  set, the largest violation of every set below it; then, with
  something active and ``polish`` (default), the polished iterate
  (:meth:`ADMMSolver._polish`) if it passes the polish's tests and the
  judge (rule ``residuals+polish``), else the ADMM iterate if the judge
  passes it;
* ``converged``, rule ``kkt`` / ``kkt+polish``: nothing active (no
  active projection, every path constraint strictly inside its bounds),
  the residuals within ``early_polish_factor`` of their tolerances and
  the DDP block stationary or the polish due (every
  ``early_polish_interval`` iterations: a plain eight at N = 100 never
  made its DDP block stationary in 200 iterations, the proximal terms
  slowing it) (over-relaxation leaves
  ``r`` decaying as ``(1 - a)^k`` there): the ADMM iterate if the judge
  passes it, else a finishing DDP on the cost alone (the polish with an
  empty held set: up to ``finishing_iterations``, stopping when its
  decrement is below half the judge's stationarity tolerance, not on a
  small cost change) if the judge passes that;
  when it does not, the ADMM goes on from the finishing DDP's iterate if
  it lowered the cost at no larger violation (the splitting's proximal
  terms slow the DDP block near the end: the welded circle at N = 50
  went from 200 iterations, refused by the judge at a decrement 33x its
  tolerance, to 9);
* ``converged``, rule ``early_polish``: while the residuals are within
  ``early_polish_factor`` (1000) of their tolerances and something is
  active, a polish (the active set held as equalities) is tried every
  ``early_polish_interval`` (5) iterations, the first at that iteration
  (a warm-started solve is within the factor at once, and its own
  iterations reach the accuracy sooner than a polish of the active set
  the duals have not settled yet); its iterate is returned if
  it passes the polish's tests (those of ``residuals`` on its own, and
  its multipliers' signs) and the judge. This is what ends ADMM's
  linear tail on active sets. The factor
  by measurement (benchmark suites, N = 50 and 100, from ``hold``, the
  paper's model): at 1000 instead of 100 the wrench limit converges in
  18 / 26 iterations instead of 56 / 56, the joint limit in 18 / 16
  instead of 46 / 45, the normal-force cap in 17 / 26 instead of 22 /
  25; at 10^4 and above polishes are tried before the active set is
  found and most are refused. After a refused early polish the factor
  is multiplied by ``early_polish_backoff`` (0.1; not below 1), so that
  the next one waits until the splitting is that much nearer, unless
  ``early_polish_wait`` (40) iterations passed since the last polish:
  then the full factor again (with the polish's penalty fixed, the LQ
  problem of the tests plateaued between the two factors and was never
  polished again). Measured on the binding sets (default model, N = 50
  / 100): the wrench limit 490 / 308 -> 304 / 165 DDP iterations, the
  wrench and force sets 673 / 292 -> 457 / 168, every case without a
  refused polish unchanged; the campaign 368 -> 178 s at the same
  converged fraction. 0.3 left the N = 50 wrench cases at 475 / 660,
  0.01 raised the ADMM iterations of eight cases to 38-83, doubling the
  interval instead gave 455 / 713 (``docs/results/certified.md``);
* ``max_iterations``: ``max_iterations`` ADMM iterations done;
* ``infeasible`` and ``stalled`` (rule ``infeasible``): some block's
  ``rho`` is at its maximum, ``r`` has not decreased for
  ``stall_iterations`` iterations and is above ``1000 eps_abs``; the
  status is ``infeasible`` only when the problem gives evidence that its
  sets cannot be met (an optional ``infeasibility_evidence() -> str |
  None``, its reason in the message), else ``stalled``: a stalled
  residual alone is no proof (measured: perturbed starts of the feasible
  circle and eight ended here);
* ``diverged``: the DDP block diverged (non-finite cost or trajectory);
* ``numerical_failure``: the DDP block could not start (no finite
  rollout);
* ``time_limit``: ``time_limit`` seconds passed.

DDP blocks that end other than ``converged`` (``max_iterations`` is the
common, intended case with a few DDP iterations per ADMM iteration;
``stalled`` means no step reduced the cost) are counted per status in
``ADMMResult.ddp_statuses``; the stationarity test above is what makes
an unfinished DDP block visible to the stopping rules.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from drake_softcto.interpolation import RowInterpolant
from drake_softcto.solvers import admm_kernels as K
from drake_softcto.solvers.ddp import DDPOptions, DDPSolver, QuadraticModel
from drake_softcto.solvers.kkt import (
    KKTReport,
    KKTTolerances,
    kkt_report,
    supports_kkt,
)


@dataclass
class ADMMOptions:
    max_iterations: int = 200
    ddp_iterations: int = 5
    #: The stationarity test (module docstring). Off, no iterate is ever
    #: ``converged`` (for a fixed iteration budget, e.g. in MPC, it saves
    #: a local model per DDP block).
    stationarity_test: bool = True
    ddp_tolerance: float = 1e-6
    absolute_tolerance: float = 1e-4
    relative_tolerance: float = 1e-5
    coupling_tolerance: float = 1e-3
    #: Largest constraint violation (``constraint_violation``, natural
    #: units) a ``converged`` iterate may have; None: only the residual
    #: tests (their relative part can exceed an absolute bound).
    violation_tolerance: float | None = None
    rho: float = 0.1
    rho_min: float = 1e-8
    rho_max: float = 1e6
    coupling_penalty: float = 1e-2
    coupling_penalty_max: float = 1e8
    coupling_decrease: float = 0.9
    residual_balancing: bool = True
    balancing_ratio: float = 2.0
    balancing_factor: float = 2.0
    balancing_hold: int = 5
    stall_iterations: int = 10
    over_relaxation: float = 1.6
    time_limit: float = 600.0
    second_order: bool = False
    polish: bool = True
    polish_iterations: int = 30
    #: Measured at 1e-7: the binding sets took fewer DDP iterations
    #: (joint positions at N = 50 262 against 470), but the capped ramp
    #: at N = 50 44 ADMM iterations against 34, and the campaign (seed
    #: 0) lost two capped profiles (cases 000 and 019).
    polish_tolerance: float = 1e-9
    #: DDP iterations of a finishing DDP (the polish with an empty held
    #: set), which stops at the KKT judge's stationarity test. Measured
    #: (N = 100, default guess): with 30 and the test at
    #: ``polish_tolerance`` (1e-9, a thousand times the judge's) the
    #: circle took two finishing DDPs of 30 iterations with five idle
    #: ADMM iterations between them; with 90 and the judge's test, one of
    #: 17 (``polish_armijo`` below).
    finishing_iterations: int = 90
    #: The polish's DDP line search accepts a step that achieves this
    #: fraction of its model's reduction (Crocoddyl's ``th_acceptstep``
    #: 0.1; the ADMM's DDP blocks keep ``DDPOptions.armijo`` 1e-4).
    #: Measured on the circle's finishing DDP: near the optimum the
    #: Gauss-Newton model underestimates the curvature along its step
    #: ~8x (the dynamics' curvature, the regularized friction near
    #: rest), so at 1e-4 every step was 0.25, 2x the step of the most
    #: reduction, and the decrement fell 0.87x per iteration: 44
    #: iterations to the judge's test against 17 at 0.1 (steps of
    #: 0.125). In the DDP blocks too, 0.1 sent the eight to another
    #: minimum (cost 6.85 against 5.93).
    polish_armijo: float = 0.1
    #: Method-of-multipliers rounds of a polish (module docstring of
    #: :meth:`ADMMSolver._polish`). 15 by measurement (the campaign's 21
    #: capped profiles, seed 0): 18 certified against 16 with 6, none
    #: lost, the converged ones in up to 2.3x fewer iterations (the
    #: rounds ran out with the held force rows 1-5e-4 N from their
    #: bounds).
    polish_rounds: int = 15
    polish_penalty_factor: float = 1000.0
    #: The penalty of the held box components (states, inputs) whose
    #: multipliers lie in their normal cones grows by this factor after
    #: a round whose gap did not fall below ``polish_gap_ratio`` of the
    #: previous round's (the method of multipliers' usual rule), up to
    #: ``polish_penalty_max`` times ``polish_penalty_factor``; 1: fixed
    #: (:meth:`ADMMSolver._polish`). Measured (`certified.md`, "The
    #: polish's penalty grows"): the joint-limit circle 470 -> 284 DDP
    #: iterations at N = 50, 400 -> 234 at N = 100, the campaign 90 ->
    #: 91 % certified. Not on the path rows: grown, their polishes
    #: failed the judge's stationarity (the friction set at N = 50, 15
    #: -> 40 ADMM iterations); nor on every held box: a case holding
    #: one that should be released (campaign case 015) diverged.
    polish_penalty_growth: float = 10.0
    polish_gap_ratio: float = 0.25
    polish_penalty_max: float = 100.0
    polish_cost_allowance: float = 1e-5
    #: Active-set steps of a polish: held components released because
    #: their multiplier has the wrong sign (each adds polish_rounds; 2
    #: left the joint-limit circle at N = 200 at 79 iterations, 4 at 44).
    polish_releases: int = 4
    early_polish_factor: float = 1000.0
    early_polish_interval: int = 5
    early_polish_backoff: float = 0.1
    early_polish_wait: int = 40
    #: The DDP block's line search starts from twice its last accepted
    #: step, kept across ADMM iterations (:class:`~.ddp.DDPOptions`
    #: ``step_growth``; 0: from 1). Measured at N = 50 from ``hold``:
    #: the same accepted steps, iterations and costs on the line, circle
    #: and three constrained cases, in 0.58-0.84x the time (the circle's
    #: first 12 ADMM iterations accept steps of 1/64-1/8 after 3-6
    #: refused trials each).
    step_growth: float = 2.0
    #: :class:`~.ddp.DDPOptions` ``expand_steps`` of the DDP block
    #: (receding-horizon updates turn it off).
    expand_steps: bool = True
    #: The KKT judge's tolerances (:mod:`.kkt`): an iterate is returned
    #: ``converged`` only when it passes. None: no judge (the residual
    #: rules alone; for problems without the transcription protocol the
    #: judge is skipped too).
    kkt: KKTTolerances | None = field(default_factory=KKTTolerances)


@dataclass
class ADMMTrace:
    """One row per ADMM iteration (``rho`` is the largest block's)."""

    cost: list = field(default_factory=list)
    primal_residual: list = field(default_factory=list)
    dual_residual: list = field(default_factory=list)
    coupling_residual: list = field(default_factory=list)
    box_primal: list = field(default_factory=list)
    path_primal: list = field(default_factory=list)
    box_dual: list = field(default_factory=list)
    path_dual: list = field(default_factory=list)
    stationarity: list = field(default_factory=list)
    primal_tolerance: list = field(default_factory=list)
    dual_tolerance: list = field(default_factory=list)
    rho: list = field(default_factory=list)
    coupling_penalty: list = field(default_factory=list)
    ddp_iterations: list = field(default_factory=list)
    time: list = field(default_factory=list)


@dataclass
class ADMMDuals:
    """The splitting's state at an iterate, for a warm start: the scaled
    duals ``w_x`` (N+1, |S_x|), ``w_u`` (N, |S_u|), ``y`` (N+1, n_c or
    None), the block penalties ``rho`` and the path penalty ``rho_c``,
    and the projections ``z_x``, ``z_u``, ``c_hat``."""

    w_x: np.ndarray
    w_u: np.ndarray
    y: np.ndarray | None
    rho: np.ndarray
    rho_c: float
    z_x: np.ndarray
    z_u: np.ndarray
    c_hat: np.ndarray | None

    def shifted(self, knots: int = 1) -> ADMMDuals:
        """The same splitting ``knots`` knots later (the last knot's
        values repeated), for a plan shifted as a receding horizon."""
        def shift(a):
            return None if a is None else shift_knots(a, knots)
        return ADMMDuals(shift(self.w_x), shift(self.w_u), shift(self.y),
                         self.rho.copy(), float(self.rho_c),
                         shift(self.z_x), shift(self.z_u), shift(self.c_hat))

    def at_times(self, times: np.ndarray, new_times: np.ndarray
                 ) -> ADMMDuals:
        """The splitting of knots at ``times`` (N+1) carried to knots at
        ``new_times`` (N+1; a receding horizon moved by any fraction of a
        knot): every per-knot array interpolated linearly in time, held
        at its ends; the penalties kept."""
        times = np.asarray(times, dtype=float)
        new_times = np.asarray(new_times, dtype=float)
        found = {}  # the interpolant of the first n knots

        def at(a):
            if a is None:
                return None
            n = np.shape(a)[0]
            if n not in found:
                found[n] = RowInterpolant(new_times[:n], times[:n])
            return found[n](a)

        return ADMMDuals(at(self.w_x), at(self.w_u), at(self.y),
                         self.rho.copy(), float(self.rho_c), at(self.z_x),
                         at(self.z_u), at(self.c_hat))


def shift_knots(a: np.ndarray, knots: int) -> np.ndarray:
    """Per-knot rows ``a`` (first axis) ``knots`` knots later, the last
    row repeated at the end (a new array; a receding horizon's shift)."""
    a = np.asarray(a)
    return np.concatenate([a[knots:], np.repeat(a[-1:], knots, axis=0)])


@dataclass
class ADMMResult:
    x_trj: np.ndarray
    u_trj: np.ndarray
    status: str
    message: str
    iterations: int
    ddp_iterations: int
    solve_time: float
    cost: float
    primal_residual: float
    dual_residual: float
    max_constraint_violation: float
    trace: ADMMTrace
    rho: np.ndarray | None = None
    stopping_rule: str = ""
    ddp_statuses: dict = field(default_factory=dict)
    stationarity: float = math.inf
    coupling_violation: float = math.inf
    #: The last DDP block's feedback gains ``K`` (N, nu, nx) about the
    #: returned trajectory (None if no DDP block ran).
    feedback_gains: np.ndarray | None = None
    #: The splitting at the last iteration (``solve(..., duals=...)``).
    duals: ADMMDuals | None = None
    #: The first trial of the DDP line search that would come next
    #: (``solve(..., first_step=...)`` of a warm-started solve).
    next_step: float = 1.0
    #: The KKT judge's measures of the returned iterate (None without a
    #: judge, or in a solve without the stationarity test).
    kkt: KKTReport | None = None


class _AugmentedProblem:
    """The DDP block: the problem's cost plus the ADMM and AL terms.

    ``wx``/``wu`` are the per-component proximal weights ``rho_b / s^2``.
    """

    def __init__(self, problem):
        self.base = problem
        self.x0, self.horizon = problem.x0, problem.horizon
        self.nx, self.nu = problem.nx, problem.nu
        self.sx, self.su = problem.state_selection, problem.input_selection
        self._sx = np.ascontiguousarray(self.sx, dtype=np.int64)
        self._su = np.ascontiguousarray(self.su, dtype=np.int64)
        self.dx = 1.0 / np.asarray(problem.state_scale, dtype=float)
        self.du = 1.0 / np.asarray(problem.input_scale, dtype=float)
        self.target_x = self.target_u = self.target_c = None
        self.wx = np.zeros(self.sx.size)
        self.wu = np.zeros(self.su.size)
        self.rho_c = 0.0
        #: The DDP block's input metric (the projection's units).
        self.regularization_scale = np.asarray(getattr(
            problem, "regularization_scale", np.ones(self.nu)), dtype=float)
        #: Input boxes the DDP block enforces itself (control-limited DDP).
        self.input_bounds = getattr(problem, "input_bounds", None)
        closed_loop = getattr(problem, "rollout_closed_loop", None)
        if closed_loop is not None:
            #: The problem's one-call forward pass (:mod:`.ddp`).
            self.rollout_closed_loop = closed_loop
        admissible = getattr(problem, "admissible", None)
        if admissible is not None:
            #: The problem's domain test of a line-search trial (:mod:`.ddp`).
            self.admissible = admissible

    def step(self, x, u, i):
        return self.base.step(x, u, i)

    def _costs(self, x, u, c) -> float:
        ex = x[1:, self.sx] - self.target_x[1:]
        eu = u[:, self.su] - self.target_u
        cost = 0.5 * (float(np.sum(self.wx * ex * ex))
                      + float(np.sum(self.wu * eu * eu)))
        if c is not None:
            e = c - self.target_c
            cost += 0.5 * float(np.sum(self.rho_c * e * e))
        return cost

    def calc(self, x, u) -> float:
        cost, c = self.base.calc(x, u)
        return cost + self._costs(x, u, c)

    def calc_diff(self, x, u) -> QuadraticModel:
        """The problem's local model plus the proximal and path-penalty
        terms (Gauss-Newton in ``c``; compiled, :mod:`.admm_kernels`)."""
        model, c, c_x = self.base.calc_diff(x, u)
        l_x, l_xx = model.l_x.copy(), model.l_xx.copy()
        l_u, l_uu = model.l_u.copy(), model.l_uu.copy()
        f = np.ascontiguousarray
        x, u = f(x, dtype=float), f(u, dtype=float)
        # wx, wu: per component, or per knot and component in a polish.
        K.add_proximal(l_x, l_xx, l_u, l_uu, x, u, self._sx, self._su,
                       K.as_rows(self.wx, (u.shape[0], self._sx.size)),
                       K.as_rows(self.wu, (u.shape[0], self._su.size)),
                       f(self.target_x, dtype=float),
                       f(self.target_u, dtype=float))
        l_ux = model.l_ux
        if c is not None:
            c_x, c_u = c_x if isinstance(c_x, tuple) else (c_x, None)
            # rho_c: a scalar, or per row (N+1, n_c) in a polish.
            w = K.as_rows(self.rho_c, c.shape)
            e = f(c - self.target_c, dtype=float)
            c_x = f(c_x, dtype=float)
            K.add_path_penalty(l_x, l_xx, c_x, w, e)
            if c_u is not None:
                l_ux = l_ux.copy()
                K.add_path_penalty_inputs(l_u, l_uu, l_ux, c_x,
                                          f(c_u, dtype=float), w, e)
        return QuadraticModel(model.F_x, model.F_u, l_x, l_u, l_xx, l_uu,
                              l_ux)

    def dynamics_hessians(self, x, u):
        return self.base.dynamics_hessians(x, u)


def path_bounds(problem) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` of a problem's path constraints (its
    ``path_lower``/``path_upper``, or ``-+path_band``)."""
    if hasattr(problem, "path_lower"):
        return (np.asarray(problem.path_lower, dtype=float),
                np.asarray(problem.path_upper, dtype=float))
    band = np.asarray(problem.path_band, dtype=float)
    return -band, band


def _amax(values: np.ndarray) -> float:
    """``max |values|`` (0 for no values)."""
    return float(np.max(np.abs(values), initial=0.0))


class ADMMSolver:
    """DDP-ADMM (module docstring for the algorithm and stopping rules).

    One iteration of :meth:`solve` is, in order: :meth:`_ddp_block` (the
    primal update), :meth:`_project_and_update_duals` (projection block
    and scaled duals), :meth:`_residuals`, :meth:`_record` (trace and
    warm-start splitting), :meth:`_stopping` (the residual rules, the
    early polish :meth:`_polish`, and the KKT judge :mod:`.kkt`),
    :meth:`_infeasible`, :meth:`_balance` (penalty updates). The state
    they share is a :class:`_Splitting`.
    """

    def __init__(self, problem, options: ADMMOptions | None = None):
        self.problem = problem
        self.options = options or ADMMOptions()

    def solve(self, u_init: np.ndarray, x_init: np.ndarray | None = None,
              callback: Callable | None = None,
              initial_is_rollout: bool = True,
              on_iterate: Callable | None = None,
              duals: ADMMDuals | None = None,
              first_step: float = 1.0,
              reproject: bool = False) -> ADMMResult:
        """Solve from ``u_init`` (and ``x_init``, its rollout, or with
        ``initial_is_rollout = False`` any reference; see
        :meth:`DDPSolver.solve`).

        ``on_iterate(elapsed, x, u)``, if given, sees the DDP block's
        trajectory after every iteration and the returned one at the end
        (for traces of time against accuracy; it must not keep
        references to the arrays without copying).
        ``duals``: a previous solve's splitting (:attr:`ADMMResult.
        duals`, e.g. :meth:`ADMMDuals.shifted`) to start from instead of
        zero duals and the default penalties (a warm start of the dual
        side; shapes must match the problem's); with ``reproject`` its
        projections are replaced by the projection step at the new guess
        (``Proj(z + w)``, ``clip(c + y)``; a receding horizon's guess
        starts from a new measurement, where the carried projections are
        stale).
        ``first_step``: the first trial of the DDP's first line search
        (with ``step_growth``; :attr:`ADMMResult.next_step` of a previous
        solve, e.g. the last receding-horizon update's).
        """
        o = self.options
        start = time.perf_counter()
        if not 0.0 < first_step <= 1.0:
            raise ValueError(f"first_step must be in (0, 1] (got "
                             f"{first_step!r})")
        aug = _AugmentedProblem(self.problem)
        ddp = DDPSolver(aug, DDPOptions(
            measure_stationarity=o.stationarity_test,
            max_iterations=o.ddp_iterations, tolerance=o.ddp_tolerance,
            second_order=o.second_order, step_growth=o.step_growth,
            expand_steps=o.expand_steps))
        ddp.next_step = float(first_step)
        run = _Run(trace=ADMMTrace(), on_iterate=on_iterate)
        st = self._initial_splitting(aug, ddp, u_init, x_init,
                                     initial_is_rollout, duals, reproject)
        if st is None:
            return self._finish(None, np.array(u_init, dtype=float),
                                "numerical_failure",
                                "the initial rollout failed", run, start,
                                np.full(1, float(o.rho)))
        status, message = "max_iterations", "ADMM iteration limit reached"
        rule = "max_iterations"
        for iteration in range(1, o.max_iterations + 1):
            if time.perf_counter() - start > o.time_limit:
                status, message = "time_limit", "time limit reached"
                rule = "time_limit"
                break
            run.iterations = iteration
            result = self._ddp_block(st, aug, ddp, start, run)
            if result.status in ("diverged", "numerical_failure"):
                status = result.status
                message = f"DDP block: {result.message}"
                rule = f"ddp_{result.status}"
                break
            if on_iterate is not None:
                on_iterate(time.perf_counter() - start, st.x, st.u)
            previous = self._project_and_update_duals(st, aug)
            res = self._residuals(st, aug, previous, result)
            self._record(st, res, result, run, start, iteration, callback)
            ending = self._stopping(st, aug, ddp, res, iteration, start,
                                    run)
            if ending is not None:
                st.x, st.u, rule, message, run.kkt = ending
                status = "converged"
                break
            if self._infeasible(st, res):
                status, message = self._stall_outcome(st)
                rule = "infeasible"
                break
            self._balance(st, res, iteration)
        result = self._finish(st.x, st.u, status, message, run, start,
                              st.rho)
        result.stopping_rule = rule
        result.next_step = ddp.next_step
        if status == "converged":
            self._check_converged(result, run)
        return result

    # -- the steps of one iteration (paper Alg. 1; module docstring) -------
    def _initial_splitting(self, aug, ddp, u_init, x_init,
                           initial_is_rollout: bool,
                           duals: ADMMDuals | None,
                           reproject: bool = False) -> _Splitting | None:
        """The starting iterate and splitting: projections of the guess,
        zero duals and the default penalties, or a previous solve's
        ``duals``; None when the initial rollout fails."""
        o, p = self.options, self.problem
        bx = np.asarray(getattr(p, "state_blocks", np.zeros(aug.sx.size)),
                        dtype=int)
        bu = np.asarray(getattr(p, "input_blocks", np.zeros(aug.su.size)),
                        dtype=int)
        n_blocks = int(max(bx.max(initial=-1), bu.max(initial=-1))) + 1
        u = np.array(u_init, dtype=float)
        x = x_init
        if x is None:
            rolled = ddp.rollout(p.x0, u)
            if rolled is None:
                return None
            x = rolled[0]
        x = np.array(x, dtype=float)
        zx_hat, zu_hat = p.project(x[:, aug.sx], u[:, aug.su])
        st = _Splitting(
            x=x, u=u, zx_hat=zx_hat, zu_hat=zu_hat,
            wx=np.zeros_like(zx_hat), wu=np.zeros_like(zu_hat), bx=bx, bu=bu,
            rho=np.full(n_blocks, float(o.rho)), rho_c=o.coupling_penalty,
            last_change=np.zeros(n_blocks),
            last_changed=np.full(n_blocks, -(10**9)),
            first_is_rollout=initial_is_rollout,
            next_polish=o.early_polish_interval,
            path_balancing=hasattr(p, "path_lower"),
            polish_factor=o.early_polish_factor)
        _, c = p.calc(x, u)
        if c is not None:
            st.c_lower, st.c_upper = path_bounds(p)
            st.c_hat = np.clip(c, st.c_lower, st.c_upper)
            st.y = np.zeros_like(c)
        if duals is not None:
            _check_duals(duals, st.wx, st.wu, c, st.rho)
            st.wx, st.wu = duals.w_x.copy(), duals.w_u.copy()
            st.zx_hat, st.zu_hat = duals.z_x.copy(), duals.z_u.copy()
            st.rho, st.rho_c = duals.rho.copy(), float(duals.rho_c)
            if c is not None:
                st.c_hat, st.y = duals.c_hat.copy(), duals.y.copy()
            if reproject:
                # The projection step with the carried duals at the new
                # guess: z_hat = Proj(z + w), c_hat = clip(c + y).
                st.zx_hat, st.zu_hat = p.project(x[:, aug.sx] + st.wx,
                                                 u[:, aug.su] + st.wu)
                if c is not None:
                    st.c_hat = np.clip(c + st.y, st.c_lower, st.c_upper)
        return st

    def _ddp_block(self, st: _Splitting, aug, ddp, start, run: _Run):
        """The primal update: DDP on the cost plus the proximal terms
        ``rho/2 |D (z - z_hat + w)|^2`` and the path constraints'
        ``rho_c/2 |c - c_hat + y|^2``, warm-started at the iterate."""
        o = self.options
        aug.target_x, aug.target_u = st.zx_hat - st.wx, st.zu_hat - st.wu
        aug.wx = st.rho[st.bx] * aug.dx**2
        aug.wu = st.rho[st.bu] * aug.du**2
        if st.y is not None:
            aug.target_c, aug.rho_c = st.c_hat - st.y, st.rho_c
        ddp.options.time_limit = o.time_limit - (time.perf_counter()
                                                 - start)
        result = ddp.solve(st.u, st.x, initial_is_rollout=st.first_is_rollout)
        st.first_is_rollout = True
        run.count(result)
        if result.status not in ("diverged", "numerical_failure"):
            st.x, st.u = result.x_trj, result.u_trj
        return result

    def _project_and_update_duals(self, st: _Splitting, aug) -> tuple:
        """The projection block and the scaled dual update, over-relaxed
        (``a z + (1 - a) z_hat_prev`` in place of ``z``): ``z_hat <-
        Proj(z + w)``, ``w <- w + z - z_hat``; likewise ``c_hat`` clipped
        to the path bounds and ``y``. Returns the previous projections
        ``(zx_hat, zu_hat, c_hat)`` for the dual residual."""
        a = self.options.over_relaxation
        zx, zu = st.x[:, aug.sx], st.u[:, aug.su]
        previous = (st.zx_hat, st.zu_hat, st.c_hat)
        rx = a * zx + (1.0 - a) * st.zx_hat
        ru = a * zu + (1.0 - a) * st.zu_hat
        st.zx_hat, st.zu_hat = self.problem.project(rx + st.wx, ru + st.wu)
        st.wx = st.wx + rx - st.zx_hat
        st.wu = st.wu + ru - st.zu_hat
        st.cost, st.c = self.problem.calc(st.x, st.u)
        if st.y is not None:
            rc = a * st.c + (1.0 - a) * st.c_hat
            st.c_hat = np.clip(rc + st.y, st.c_lower, st.c_upper)
            st.y = st.y + rc - st.c_hat
        return previous

    def _residuals(self, st: _Splitting, aug, previous: tuple, result
                   ) -> _Residuals:
        """Primal and dual residuals per block and overall (scaled,
        infinity norm, knots 1..N) with their tolerances, the path
        constraints' violation and the DDP block's stationarity."""
        o, p = self.options, self.problem
        dx, du, bx, bu = aug.dx, aug.du, st.bx, st.bu
        n_blocks = st.rho.size
        zx_prev, zu_prev, c_prev = previous
        f = np.ascontiguousarray
        r_b, s_b = np.zeros(n_blocks), np.zeros(n_blocks)
        level, dual_level = K.box_residuals(
            f(st.x, dtype=float), f(st.u, dtype=float), aug._sx, aug._su,
            f(st.zx_hat, dtype=float), f(st.zu_hat, dtype=float),
            f(zx_prev, dtype=float), f(zu_prev, dtype=float),
            f(st.wx, dtype=float), f(st.wu, dtype=float),
            f(dx, dtype=float), f(du, dtype=float),
            f(bx, dtype=np.int64), f(bu, dtype=np.int64),
            f(st.rho, dtype=float), r_b, s_b)
        r_c = s_c = c_max = 0.0
        if st.y is not None:
            # All knots: a constraint on the first input is free.
            r_c, s_c, c_level, y_level = K.path_residuals(
                f(st.c, dtype=float), f(st.c_hat, dtype=float),
                f(c_prev, dtype=float), f(st.y, dtype=float))
            s_c *= st.rho_c
            c_max = float(p.path_constraint_violation(st.x, st.c))
            level = max(level, c_level)
            dual_level = max(dual_level, st.rho_c * y_level)
        r_box, s_box = float(np.max(r_b)), float(np.max(s_b))
        return _Residuals(
            r_b=r_b, s_b=s_b, r_box=r_box, s_box=s_box, r_c=r_c, s_c=s_c,
            c_max=c_max, r_pri=max(r_box, r_c), s_dual=max(s_box, s_c),
            eps_pri=o.absolute_tolerance + o.relative_tolerance * level,
            eps_dual=o.absolute_tolerance + o.relative_tolerance
            * dual_level,
            stationarity=float(result.expected_reduction),
            stationary=bool(result.stationary))

    def _record(self, st: _Splitting, res: _Residuals, result, run: _Run,
                start, iteration: int, callback) -> None:
        """The iteration's row of the trace, the callback, and the
        splitting kept for a warm start."""
        run.set(res.r_pri, res.s_dual, res.stationarity, res.stationary,
                res.eps_pri, res.eps_dual)
        elapsed = time.perf_counter() - start
        for name, value in (("cost", st.cost), ("primal_residual", res.r_pri),
                            ("dual_residual", res.s_dual),
                            ("coupling_residual", res.c_max),
                            ("box_primal", res.r_box),
                            ("path_primal", res.r_c),
                            ("box_dual", res.s_box), ("path_dual", res.s_c),
                            ("stationarity", res.stationarity),
                            ("primal_tolerance", res.eps_pri),
                            ("dual_tolerance", res.eps_dual),
                            ("rho", float(np.max(st.rho))),
                            ("coupling_penalty", st.rho_c),
                            ("ddp_iterations", result.iterations),
                            ("time", elapsed)):
            getattr(run.trace, name).append(value)
        if callback is not None:
            callback(iteration, st.cost, res.r_pri, res.s_dual, res.c_max,
                     float(np.max(st.rho)), result.iterations, elapsed)
        run.duals = ADMMDuals(st.wx, st.wu, st.y, st.rho.copy(),
                              float(st.rho_c), st.zx_hat, st.zu_hat,
                              st.c_hat)

    def _stopping(self, st: _Splitting, aug, ddp, res: _Residuals,
                  iteration: int, start, run: _Run) -> tuple | None:
        """``(x, u, rule, message, kkt)`` when a stopping rule fires and
        the KKT judge passes the iterate it would return (module
        docstring: rules ``residuals``, ``kkt``, ``early_polish``); None
        to go on (the ADMM then may go on from a finishing DDP's
        iterate)."""
        o, p = self.options, self.problem
        factor = o.early_polish_factor
        if iteration - st.last_polish < o.early_polish_wait:
            factor = st.polish_factor  # lowered after a refused polish
        near = (res.r_pri <= factor * res.eps_pri
                and res.s_dual <= factor * res.eps_dual
                and res.c_max <= factor * o.coupling_tolerance)
        active = self._anything_active(aug, st.wx, st.wu, st.y)
        residuals = (res.r_pri <= res.eps_pri and res.s_dual <= res.eps_dual
                     and res.stationary
                     and res.c_max <= o.coupling_tolerance
                     and self._meets_violation(
                         p.constraint_violation(st.x, st.u)))
        polish_due = o.polish and iteration >= st.next_polish
        if residuals or (near and not active
                         and (res.stationary or polish_due)):
            # The residual rules, or nothing active (over-relaxation
            # leaves r decaying as (1 - a)^k there, and the proximal terms
            # keep the DDP block from stationarity): the judge decides,
            # after a finishing DDP when the polish is due.
            ending = self._certify_plain(
                aug, ddp, st.x, st.u, st.zx_hat, st.zu_hat, st.wx, st.wu,
                st.rho, st.bx, st.bu, start, run, st.y, polish=polish_due,
                active=active, rule="residuals" if residuals else "kkt")
            if polish_due:
                st.next_polish = iteration + o.early_polish_interval
            if ending is None and run.resume is not None:
                st.x, st.u = run.resume
                run.resume = None
                st.zx_hat, st.zu_hat = p.project(st.x[:, aug.sx],
                                                 st.u[:, aug.su])
                if st.y is not None:
                    st.c_hat = np.clip(p.calc(st.x, st.u)[1] + st.y,
                                       st.c_lower, st.c_upper)
            return ending
        if not (polish_due and factor > 0.0 and near and active):
            return None
        st.next_polish = iteration + o.early_polish_interval
        st.last_polish = iteration
        polished = self._polish(aug, ddp, st.x, st.u, st.zx_hat, st.zu_hat,
                                st.wx, st.wu, st.rho, st.bx, st.bu, start,
                                run, st.y)
        # Refused: the next one waits until the splitting is nearer.
        backoff = max(1.0, factor * o.early_polish_backoff)
        if not polished.accepted:
            st.polish_factor = backoff
            return None
        kkt = self._judge(polished.x, polished.u)
        if kkt is not None and not kkt.passed:
            st.polish_factor = backoff
            run.last_refusal = ("early polish refused by the KKT judge: "
                                + "; ".join(kkt.failures()))
            return None
        run.set(polished.primal_residual, run.s_dual, polished.stationarity,
                True, run.eps_pri, run.eps_dual)
        return (polished.x, polished.u, "early_polish",
                "the polished iterate (active set held as equalities) is "
                f"a KKT point ({polished.iterations} DDP iterations)", kkt)

    def _infeasible(self, st: _Splitting, res: _Residuals) -> bool:
        """Rule ``infeasible``: some block's ``rho`` at its maximum and
        ``r`` not decreased for ``stall_iterations`` iterations, above
        ``1000 eps_abs``."""
        o = self.options
        if res.r_pri < 0.999 * st.best_primal:
            st.best_primal, st.stalled = res.r_pri, 0
        else:
            st.stalled += 1
        return bool(np.max(st.rho) >= o.rho_max
                    and st.stalled >= o.stall_iterations
                    and res.r_pri > 1e3 * o.absolute_tolerance)

    def _stall_outcome(self, st: _Splitting) -> tuple[str, str]:
        """``(status, message)`` when rule ``infeasible`` fired:
        ``infeasible`` with the problem's evidence, else ``stalled``
        (module docstring)."""
        stalled = ("the primal residual stalled at the largest penalty "
                   f"(rho {float(np.max(st.rho)):.3g})")
        evidence = getattr(self.problem, "infeasibility_evidence", None)
        reason = evidence() if callable(evidence) else None
        if reason:
            return "infeasible", f"{stalled}: {reason}"
        return "stalled", (f"{stalled}; the problem gives no evidence that "
                           "its constraints cannot be met (a hard case or a "
                           "poor start, not a proof of infeasibility)")

    def _balance(self, st: _Splitting, res: _Residuals, iteration: int
                 ) -> None:
        """Penalty updates (module docstring): residual balancing per
        block with a hold, the scaled duals rescaled; the path
        constraints balanced likewise when bounded, else the coupling's
        method-of-multipliers rule."""
        o = self.options
        if o.residual_balancing:
            factor = o.balancing_factor
            grow = (res.r_b > o.balancing_ratio * res.s_b) & (
                st.rho < o.rho_max)
            shrink = (res.s_b > o.balancing_ratio * res.r_b) & (
                st.rho > o.rho_min)
            # A block's rho that just moved one way does not move back
            # for balancing_hold iterations (without this it can
            # flip-flop between two values every iteration).
            direction = np.where(grow, 1.0, np.where(shrink, -1.0, 0.0))
            hold = (direction * st.last_change < 0.0) & (
                iteration - st.last_changed < o.balancing_hold)
            grow, shrink = grow & ~hold, shrink & ~hold
            change = np.where(grow, factor, np.where(shrink, 1.0 / factor,
                                                     1.0))
            moved = change != 1.0
            st.last_change = np.where(moved, direction, st.last_change)
            st.last_changed = np.where(moved, iteration, st.last_changed)
            st.rho = st.rho * change
            st.wx, st.wu = st.wx / change[st.bx], st.wu / change[st.bu]
        if st.y is None:
            return
        r_c, s_c = res.r_c, res.s_c
        if st.path_balancing and o.residual_balancing:
            # Inequality path constraints: balanced like the boxes
            # (their dual residual does not vanish; the multiplier rule
            # below only ever grows rho_c and the dual residual with it).
            factor = o.balancing_factor
            direction = (1.0 if r_c > o.balancing_ratio * s_c else
                         -1.0 if s_c > o.balancing_ratio * r_c else 0.0)
            if (direction * st.path_change < 0.0 and iteration
                    - st.path_changed < o.balancing_hold):
                direction = 0.0
            if direction > 0.0 and st.rho_c < o.coupling_penalty_max:
                st.rho_c, st.y = st.rho_c * factor, st.y / factor
            elif direction < 0.0 and st.rho_c > o.rho_min:
                st.rho_c, st.y = st.rho_c / factor, st.y * factor
            else:
                direction = 0.0
            if direction != 0.0:
                st.path_change, st.path_changed = direction, iteration
        elif r_c > 0.0:
            # Method-of-multipliers rule for the coupling (its dual
            # residual vanishes with a zero band, so balancing would only
            # ever grow rho_c): grow when |c| did not shrink enough since
            # the last iteration.
            if (r_c > res.eps_pri and r_c > o.coupling_decrease
                    * st.r_c_prev and st.rho_c < o.coupling_penalty_max):
                factor = min(o.balancing_factor,
                             o.coupling_penalty_max / st.rho_c)
                st.rho_c *= factor
                st.y = st.y / factor
            st.r_c_prev = r_c

    def _judge(self, x, u) -> KKTReport | None:
        """The KKT judge's report of ``(x, u)`` (None without one)."""
        if self.options.kkt is None or not supports_kkt(self.problem):
            return None
        return kkt_report(self.problem, x, u, self.options.kkt)

    def _certify_plain(self, aug, ddp, x, u, zx_hat, zu_hat, wx, wu, rho,
                       bx, bu, start, run: _Run, y, polish: bool,
                       rule: str, active: bool) -> tuple | None:
        """``(x, u, rule, message, kkt)`` to return at a candidate stop, or
        None to go on. With something ``active``, the polished iterate
        (with ``polish``) if it passes the polish's tests and the judge,
        else the ADMM iterate if the judge passes it; with nothing
        active, the ADMM iterate first, then (with ``polish``) the
        polished one (a DDP on the cost alone, to the judge's test:
        the proximal terms of the splitting slow the DDP block down near
        the end)."""
        if not active:
            kkt = self._judge(x, u)
            if kkt is None or kkt.passed:
                return x, u, rule, self._message(rule, kkt, run), kkt
            run.last_refusal = ("KKT judge refused the iterate: "
                                + "; ".join(kkt.failures()))
        if polish:
            polished = self._polish(aug, ddp, x, u, zx_hat, zu_hat, wx, wu,
                                    rho, bx, bu, start, run, y)
            if polished.accepted:
                kkt = self._judge(polished.x, polished.u)
                if kkt is None or kkt.passed:
                    run.set(polished.primal_residual, run.s_dual,
                            polished.stationarity, True, run.eps_pri,
                            run.eps_dual)
                    return (polished.x, polished.u, f"{rule}+polish",
                            self._message(rule, None, run)
                            + f"; polished ({polished.iterations} DDP "
                            "iterations); KKT judge passed", kkt)
                run.last_refusal = ("polish refused by the KKT judge: "
                                    + "; ".join(kkt.failures()))
            else:
                run.last_refusal = f"polish rejected ({polished.reason})"
            if not active and polished.tried is not None:
                # Nothing active: the finishing DDP's iterate, if it
                # lowered the cost at no larger violation, is where the
                # ADMM goes on from (else each try restarts behind it).
                xp, up, cost_after, violation_after = polished.tried
                if (cost_after < self.problem.calc(x, u)[0]
                        and violation_after <= max(
                            self.problem.constraint_violation(x, u),
                            _finishing_violation(self.options))):
                    run.resume = (xp, up)
        if not active:
            return None
        kkt = self._judge(x, u)
        if kkt is not None and not kkt.passed:
            run.last_refusal = ("KKT judge refused the iterate: "
                                + "; ".join(kkt.failures()))
            return None
        return x, u, rule, self._message(rule, kkt, run), kkt

    @staticmethod
    def _message(rule: str, kkt, run: _Run) -> str:
        """What fired (``kkt``: the judge's pass is said; the last
        refused candidate, if any, in brackets)."""
        message = ("primal and dual residuals below tolerance"
                   if rule == "residuals" else
                   "nothing active and the DDP block stationary")
        message += "; KKT judge passed" if kkt is not None else ""
        if run.last_refusal and kkt is not None:
            message += f" (earlier: {run.last_refusal})"
        return message

    def _meets_violation(self, violation: float) -> bool:
        """The ``violation_tolerance`` test of a largest violation
        (natural units; true when the tolerance is None)."""
        tolerance = self.options.violation_tolerance
        return tolerance is None or float(violation) <= tolerance

    def _check_converged(self, result: ADMMResult, run: _Run) -> None:
        """The promise of ``converged``, re-tested on the returned iterate
        (raises: a failure here is a bug in the solver, not a status)."""
        o = self.options
        tests = {"coupling": (result.coupling_violation,
                              o.coupling_tolerance)}
        if result.kkt is None:  # without a judge, the DDP block's test
            tests["stationarity"] = (0.0 if run.stationary else 1.0, 0.0)
        if result.stopping_rule == "residuals":
            tests["primal residual"] = (result.primal_residual,
                                        run.eps_pri)
            tests["dual residual"] = (result.dual_residual, run.eps_dual)
        if o.violation_tolerance is not None:
            tests["violation"] = (result.max_constraint_violation,
                                  o.violation_tolerance)
        failed = [f"{name} {value:.3g} > {limit:.3g}"
                  for name, (value, limit) in tests.items()
                  if not value <= limit]
        if result.kkt is not None and not result.kkt.passed:
            failed += result.kkt.failures()
        if failed:
            raise AssertionError("ADMM would return 'converged' for an "
                                 "iterate that fails its stopping rules: "
                                 + "; ".join(failed))

    def _residuals_of(self, aug, x, u) -> tuple[float, float, float]:
        """``(r, path violation, cost)`` of an iterate against its own
        projection (polished iterates have no ADMM splitting of their
        own): the scaled distance to the sets and the band, and the
        largest path-constraint violation in natural units."""
        p = self.problem
        zx, zu = x[:, aug.sx], u[:, aug.su]
        px, pu = p.project(zx, zu)
        r = max(_amax((zx[1:] - px[1:]) * aug.dx), _amax((zu - pu) * aug.du))
        cost, c = p.calc(x, u)
        path = 0.0
        if c is not None:
            r = max(r, _amax(c - np.clip(c, *path_bounds(p))))
            path = float(p.path_constraint_violation(x, c))
        return r, path, float(cost)

    @classmethod
    def _anything_active(cls, aug, wx, wu, y) -> bool:
        """Whether the polish has an active set to hold: an active
        projection, or a path constraint at a bound (nonzero multiplier;
        an equality's tight band always is)."""
        active_x, active_u = cls._active(aug, wx, wu)
        return bool(active_x.any() or active_u.any()
                    or (y is not None and np.any(np.abs(y) > 1e-12)))

    @staticmethod
    def _active(aug, wx, wu) -> tuple[np.ndarray, np.ndarray]:
        """Masks of the active projections (knots 1..N and inputs): an
        inactive one leaves its scaled dual at exactly zero (``w + r -
        Proj(r + w) = 0``; rounding leaves ~1e-17)."""
        tiny = 1e-12
        return (np.abs(wx[1:]) * aug.dx > tiny, np.abs(wu) * aug.du > tiny)

    def _polish(self, aug, ddp, x, u, zx_hat, zu_hat, wx, wu, rho, bx, bu,
                start, run: _Run, y: np.ndarray | None = None) -> _Polish:
        """Polishing: the active set held as equalities.

        Where a projection is active (scaled dual ``w != 0``), the
        component is held at its projection ``z_hat`` (on the set's
        boundary) by an augmented Lagrangian whose multiplier starts at
        the ADMM's ``rho w`` and is updated after each DDP solve (method
        of multipliers, at most ``polish_rounds`` rounds, until the
        active components meet their targets within ``eps_pri / 100``);
        components the iterate pushes out of their sets join the held
        set at their projections; when the held set has settled or its
        rounds are spent, held components whose multiplier leaves their
        set's normal cone are released (an active-set step: at most
        ``polish_releases`` times, each with ``polish_rounds`` more
        rounds; a released component that an iterate pushes back out is
        not released again in the solve, as for one coordinate of a set
        that is not a box). Measured on the joint-limit circle, where the
        ADMM's duals hold knots that should be free and every polish was
        refused for it: N = 100 converges in 45 iterations (200 did not
        before), N = 200 in 44 (600 s did not); the inactive components
        lose their proximal term. Path constraints likewise: the rows at
        a bound (nonzero ``y``) or outside it are held with ``factor *
        rho_c`` and the multiplier ``rho_c y`` (updated in the same
        rounds; rows the iterate pushes out join), the others are free
        (without a term: the ADMM's two-sided clip target would pull
        them to where they were). Measured on a wrench-limited eight (N
        = 100): path rows held with ``rho_c`` alone never met their
        bounds within the rounds (every polish refused for feasibility,
        200 ADMM iterations); held like the boxes, converged in 27.
        After a round whose DDP converged and whose held boxes' gap fell
        to no less than ``polish_gap_ratio`` of the round before, the
        penalty of each held box component whose multiplier lies in its
        normal cone grows by ``polish_penalty_growth`` (at most
        ``polish_penalty_max`` times the first; the multipliers kept),
        the usual rule of the method of multipliers; components the next
        active-set step may release (multiplier outside the cone) and
        the path rows keep theirs.
        Each DDP solve runs to ``polish_tolerance`` (``polish_iterations``
        at most); with an empty held set (a finishing DDP) to half the
        judge's stationarity tolerance instead (``finishing_iterations``
        at most; its decrement is the judge's measure then), not stopped
        by a small cost change. Its line search accepts a step that
        achieves ``polish_armijo`` of its model's reduction. Targets are
        those after the last projection and dual update. (OSQP solves the
        reduced KKT system with the active constraints as equalities; an
        equality-constrained DDP has no cheaper exact form here, and the
        multiplier rounds reach the same point to the tolerance.)

        The polished iterate is accepted only if it passes the ADMM's
        stopping tests on its own (primal residual against its own
        projection ``<= eps_pri``, DDP stationarity unless a KKT judge
        decides it, coupling ``<= coupling_tolerance``), every held
        multiplier lies in its set's
        normal cone (``Proj(z_hat + m) = z_hat``: a KKT point of the
        active set, not one that should release a constraint), and it
        either meets the sets more tightly than the ADMM iterate (which
        approaches them from outside, at a lower cost) or does not cost
        more (``polish_cost_allowance``, 1e-5, relative); the caller then
        asks the KKT judge. ``_Polish.tried`` holds the polished
        trajectory either way.
        """
        o, p = self.options, self.problem
        active_x, active_u = self._active(aug, wx, wu)
        hold_x = np.zeros_like(wx, dtype=bool)
        hold_x[1:] = active_x
        # Held components: penalty factor * rho with the multiplier rho w
        # (scaled: target z_hat - m / factor).
        factor = o.polish_penalty_factor
        # Per component (grown where the method of multipliers is slow).
        fx, fu = np.full(hold_x.shape, factor), np.full(wu.shape, factor)

        def hold(active_x, active_u) -> None:
            aug.wx = np.where(active_x, fx[1:] * rho[bx] * aug.dx**2, 0.0)
            aug.wu = np.where(active_u, fu * rho[bu] * aug.du**2, 0.0)

        hold(active_x, active_u)
        mx, mu_ = wx.copy(), wu.copy()
        saved_rho_c = aug.rho_c
        if y is not None:
            # Path rows: only those at a bound (nonzero multiplier) or
            # outside it keep their augmented term; the others are free
            # (a two-sided clip target would pull them to where they
            # were, a proximal term that stalls the DDP).
            c0 = p.calc(x, u)[1]
            lower_c, upper_c = path_bounds(p)
            held_c = (np.abs(y) > 1e-12) | (c0 < lower_c) | (c0 > upper_c)
            # Held rows as held boxes: penalty factor * rho_c, target
            # c_hat - y / factor (the same multiplier rho_c y).
            aug.rho_c = np.where(held_c, factor * saved_rho_c, 0.0)
            aug.target_c = np.clip(c0 + y / factor, lower_c,
                                   upper_c) - y / factor
        block_options = ddp.options
        polish_options = dataclasses.replace(
            block_options, max_iterations=o.polish_iterations,
            tolerance=o.polish_tolerance, armijo=o.polish_armijo)
        judged = o.kkt is not None and supports_kkt(p)
        # An empty held set: the finishing DDP stops at the judge's own
        # stationarity test, with a margin of 2 (its decrement is the
        # judge's measure then; below that, only round-off is left).
        finishing_options = dataclasses.replace(
            polish_options, max_iterations=o.finishing_iterations,
            tolerance=0.5 * o.kkt.stationarity,
            absolute_tolerance=0.5 * o.kkt.stationarity,
            stop_on_cost_change=False) if judged else polish_options
        spent, result = 0, None
        xp, up = x, u
        released, rounds, budget = 0, 0, max(1, o.polish_rounds)
        last_gap = None  # the previous round's box gap
        if run.keep_x is None:
            run.keep_x = np.zeros_like(hold_x)
            run.keep_u = np.zeros_like(active_u)
        gone_x, gone_u = np.zeros_like(hold_x), np.zeros_like(active_u)
        try:
            while rounds < budget:
                rounds += 1
                aug.target_x = zx_hat - mx / fx
                aug.target_u = zu_hat - mu_ / fu
                empty = not (hold_x.any() or active_u.any() or (
                    y is not None and held_c.any()))
                ddp.options = finishing_options if empty else polish_options
                ddp.options.time_limit = o.time_limit - (
                    time.perf_counter() - start)
                result = ddp.solve(up, xp, initial_is_rollout=True)
                run.count(result)
                spent += result.iterations
                if result.status in ("diverged", "numerical_failure"):
                    return _Polish(False, x, u, spent,
                                   f"its DDP {result.status}")
                xp, up = result.x_trj, result.u_trj
                if y is not None:
                    # y: the multiplier in units of rho_c (held rows'
                    # penalty factor * rho_c, scaled dual y / factor).
                    c = p.calc(xp, up)[1]
                    c_hat = np.clip(c + y / factor, lower_c, upper_c)
                    y = np.where(held_c, y + factor * (c - c_hat), 0.0)
                    aug.target_c = c_hat - y / factor
                    c_gap = _amax(np.where(held_c, c - c_hat, 0.0))
                    out_c = (c < lower_c) | (c > upper_c)
                    if np.any(out_c & ~held_c):
                        held_c = held_c | out_c
                        aug.rho_c = np.where(held_c, factor * saved_rho_c,
                                             0.0)
                else:
                    c_gap = 0.0
                ex = np.where(hold_x, xp[:, aug.sx] - zx_hat, 0.0)
                eu = np.where(active_u, up[:, aug.su] - zu_hat, 0.0)
                box_gap = max(_amax(ex * aug.dx), _amax(eu * aug.du))
                gap = max(box_gap, c_gap)
                mx, mu_ = mx + fx * ex, mu_ + fu * eu
                if (o.polish_penalty_growth > 1.0 and last_gap is not None
                        and result.status == "converged"
                        and box_gap > o.polish_gap_ratio * last_gap):
                    # A slow round: a larger penalty on the held boxes
                    # whose multipliers lie in their normal cones (not on
                    # those the next active-set step may release), their
                    # multipliers rho m kept.
                    excess_x, excess_u = _cone_excess(
                        p, aug, zx_hat, zu_hat, mx, mu_, hold_x, active_u)
                    cap = o.polish_penalty_max * factor
                    fx = np.where(hold_x & (excess_x <= run.eps_pri),
                                  np.minimum(fx * o.polish_penalty_growth,
                                             cap), fx)
                    fu = np.where(active_u & (excess_u <= run.eps_pri),
                                  np.minimum(fu * o.polish_penalty_growth,
                                             cap), fu)
                    hold(hold_x[1:], active_u)
                last_gap = box_gap
                # Components the polished iterate pushes out of their sets
                # join the held set, at their projections.
                zx, zu = xp[:, aug.sx], up[:, aug.su]
                px, pu = p.project(zx, zu)
                out_x = np.abs(zx - px) * aug.dx > 1e-2 * run.eps_pri
                out_x[0] = False
                out_u = np.abs(zu - pu) * aug.du > 1e-2 * run.eps_pri
                new_x, new_u = out_x & ~hold_x, out_u & ~active_u
                grown = new_x.any() or new_u.any()
                settled = gap <= 1e-2 * run.eps_pri and not grown
                if settled or rounds == budget:
                    # Done with this held set: held components whose
                    # multiplier points into their set are released (an
                    # active-set step), with polish_rounds more rounds.
                    excess_x, excess_u = _cone_excess(
                        p, aug, zx_hat, zu_hat, mx, mu_, hold_x, active_u)
                    free_x = (excess_x > run.eps_pri) & ~run.keep_x
                    free_u = (excess_u > run.eps_pri) & ~run.keep_u
                    if (released < o.polish_releases
                            and (free_x.any() or free_u.any())):
                        released += 1
                        budget += max(1, o.polish_rounds)
                        gone_x, gone_u = gone_x | free_x, gone_u | free_u
                        hold_x = hold_x & ~free_x
                        active_u = active_u & ~free_u
                        mx = np.where(free_x, 0.0, mx)
                        mu_ = np.where(free_u, 0.0, mu_)
                        fx = np.where(free_x, factor, fx)
                        fu = np.where(free_u, factor, fu)
                        hold(hold_x[1:], active_u)
                        last_gap = None
                        continue
                    if settled:
                        break
                if grown:
                    run.keep_x |= new_x & gone_x
                    run.keep_u |= new_u & gone_u
                    zx_hat = np.where(new_x, px, zx_hat)
                    zu_hat = np.where(new_u, pu, zu_hat)
                    hold_x, active_u = hold_x | new_x, active_u | new_u
                    hold(hold_x[1:], active_u)
        finally:
            ddp.options = block_options
            aug.rho_c = saved_rho_c
        r, path, cost_after = self._residuals_of(aug, xp, up)
        cost_before = p.calc(x, u)[0]
        violation_before = float(p.constraint_violation(x, u))
        violation_after = float(p.constraint_violation(xp, up))
        # Dual feasibility of the held set: each multiplier in the normal
        # cone of its set at z_hat (a wrong sign means the constraint
        # should have been released).
        wrong_sign = max(_amax(a) for a in _cone_excess(
            p, aug, zx_hat, zu_hat, mx, mu_, hold_x, active_u))
        reasons = []
        if not r <= run.eps_pri:
            reasons.append(f"primal residual {r:.2g} > {run.eps_pri:.2g}")
        if not result.stationary and not judged:
            # (With a KKT judge, stationarity is the judge's test.)
            reasons.append("its DDP is not stationary (expected reduction "
                           f"{result.expected_reduction:.2g})")
        if not path <= o.coupling_tolerance:
            reasons.append(f"coupling {path:.2g} > "
                           f"{o.coupling_tolerance:.2g}")
        if not self._meets_violation(violation_after):
            reasons.append(f"violation {violation_after:.2g} > "
                           f"{o.violation_tolerance:.2g}")
        if wrong_sign > run.eps_pri:
            reasons.append("a held constraint's multiplier has the wrong "
                           f"sign ({wrong_sign:.2g})")
        # A polished iterate that meets the sets more tightly than the
        # ADMM's (which approaches them from outside, at a lower cost) is
        # a KKT point by the tests above; otherwise it must not cost more.
        if not (cost_after <= cost_before + o.polish_cost_allowance
                * abs(cost_before) or violation_after < violation_before):
            reasons.append(f"cost {cost_after:.8g} > {cost_before:.8g} "
                           "at no smaller violation")
        if reasons:
            return _Polish(False, x, u, spent, ", ".join(reasons),
                           tried=(xp, up, cost_after, violation_after))
        return _Polish(True, xp, up, spent, "", r,
                       float(result.expected_reduction),
                       tried=(xp, up, cost_after, violation_after))

    def _finish(self, x, u, status, message, run: _Run, start, rho
                ) -> ADMMResult:
        p = self.problem
        if x is not None:
            cost, c = p.calc(x, u)
            violation = float(p.constraint_violation(x, u))
            coupling = (float(p.path_constraint_violation(x, c))
                        if c is not None else 0.0)
        else:
            cost, violation, coupling = math.inf, math.inf, math.inf
        solve_time = time.perf_counter() - start
        if x is not None and run.on_iterate is not None:
            run.on_iterate(solve_time, x, u)
        kkt = run.kkt
        if (kkt is None and x is not None and status != "converged"
                and self.options.stationarity_test):
            kkt = self._judge(x, u)  # what the returned iterate lacks
            if kkt is not None and run.last_refusal:
                message += f" (last candidate: {run.last_refusal})"
        return ADMMResult(
            x, u, status, message, run.iterations, run.ddp_iterations,
            solve_time, float(cost), float(run.r_pri),
            float(run.s_dual), violation, run.trace, rho,
            ddp_statuses=dict(run.statuses),
            stationarity=float(run.stationarity),
            coupling_violation=coupling, feedback_gains=run.gains,
            duals=run.duals, kkt=kkt)


def _finishing_violation(options: ADMMOptions) -> float:
    """The violation a finishing DDP may leave (``violation_tolerance``,
    else the KKT judge's feasibility bound, else 0)."""
    if options.violation_tolerance is not None:
        return float(options.violation_tolerance)
    return float(options.kkt.feasibility) if options.kkt else 0.0


def _cone_excess(p, aug, zx_hat, zu_hat, mx, mu_, hold_x, hold_u
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Per held component, how far its multiplier ``m`` leaves the
    normal cone of its set at ``z_hat``: ``|Proj(z_hat + m) - z_hat|``
    (scaled; zero where not held and at knot 0). Positive: the
    constraint pushes into its set and should be released."""
    px, pu = p.project(zx_hat + np.where(hold_x, mx, 0.0),
                       zu_hat + np.where(hold_u, mu_, 0.0))
    out_x = np.where(hold_x, np.abs(px - zx_hat) * aug.dx, 0.0)
    out_x[0] = 0.0
    return out_x, np.where(hold_u, np.abs(pu - zu_hat) * aug.du, 0.0)


def _check_duals(duals: ADMMDuals, wx, wu, c, rho) -> None:
    """``ValueError`` naming the first array of a warm start's duals whose
    shape differs from the problem's."""
    expected = {"w_x": wx.shape, "w_u": wu.shape, "z_x": wx.shape,
                "z_u": wu.shape, "rho": rho.shape}
    if c is not None:
        expected.update(y=c.shape, c_hat=c.shape)
    for name, shape in expected.items():
        value = getattr(duals, name)
        if value is None or value.shape != shape:
            raise ValueError(
                f"duals.{name} has shape "
                f"{None if value is None else value.shape}, the problem "
                f"needs {shape}")


@dataclass
class _Run:
    """Book-keeping of one solve: counts, and the residuals and
    tolerances of the iterate that would be returned."""

    trace: ADMMTrace
    iterations: int = 0
    ddp_iterations: int = 0
    statuses: dict = field(default_factory=dict)
    r_pri: float = math.inf
    s_dual: float = math.inf
    stationarity: float = math.inf
    stationary: bool = False
    eps_pri: float = 0.0
    eps_dual: float = 0.0
    gains: np.ndarray | None = None
    duals: ADMMDuals | None = None
    #: The caller's ``on_iterate`` of this solve (also sees the result).
    on_iterate: Callable | None = None
    #: Components (of ``w_x``, ``w_u``) the polish no longer releases: a
    #: released component that an iterate pushed back out of its set
    #: (e.g. one coordinate of a set that is not a box) cycles.
    keep_x: np.ndarray | None = None
    keep_u: np.ndarray | None = None
    #: The judge's report of the iterate returned ``converged``.
    kkt: KKTReport | None = None
    #: Why the last candidate stop was refused (for the message).
    last_refusal: str = ""
    #: A finishing DDP's iterate the ADMM goes on from, or None.
    resume: tuple | None = None

    def count(self, result) -> None:
        self.ddp_iterations += result.iterations
        if getattr(result, "K_trj", None) is not None and (
                np.ndim(result.K_trj) == 3):
            self.gains = result.K_trj
        self.statuses[result.status] = self.statuses.get(result.status,
                                                         0) + 1

    def set(self, r_pri, s_dual, stationarity, stationary, eps_pri,
            eps_dual) -> None:
        self.r_pri, self.s_dual = float(r_pri), float(s_dual)
        self.stationarity, self.stationary = float(stationarity), stationary
        self.eps_pri, self.eps_dual = float(eps_pri), float(eps_dual)


@dataclass
class _Splitting:
    """The ADMM's state during one solve: the primal iterate ``(x, u)``,
    the projections ``z_hat`` and ``c_hat``, the scaled duals ``w`` and
    ``y``, the block penalties ``rho`` (block ids ``bx``, ``bu``) and
    the path penalty ``rho_c``, and the penalty updates' memory."""

    x: np.ndarray
    u: np.ndarray
    zx_hat: np.ndarray
    zu_hat: np.ndarray
    wx: np.ndarray
    wu: np.ndarray
    bx: np.ndarray
    bu: np.ndarray
    rho: np.ndarray
    rho_c: float
    last_change: np.ndarray  # +1 grew, -1 shrank, per block
    last_changed: np.ndarray
    first_is_rollout: bool
    next_polish: int
    path_balancing: bool
    c_hat: np.ndarray | None = None
    y: np.ndarray | None = None
    c_lower: np.ndarray | None = None
    c_upper: np.ndarray | None = None
    cost: float = math.inf
    c: np.ndarray | None = None
    path_change: float = 0.0
    path_changed: int = -(10**9)
    r_c_prev: float = math.inf
    best_primal: float = math.inf
    stalled: int = 0
    #: The early polish's factor (lowered after a refused one) and the
    #: iteration of the last early polish.
    polish_factor: float = 1000.0
    last_polish: int = 0


@dataclass
class _Residuals:
    """One iteration's measures (:meth:`ADMMSolver._residuals`)."""

    r_b: np.ndarray
    s_b: np.ndarray
    r_box: float
    s_box: float
    r_c: float
    s_c: float
    c_max: float
    r_pri: float
    s_dual: float
    eps_pri: float
    eps_dual: float
    stationarity: float
    stationary: bool


@dataclass
class _Polish:
    accepted: bool
    x: np.ndarray
    u: np.ndarray
    iterations: int
    reason: str
    #: Measured at the polished iterate: its primal residual against its
    #: own projection and its DDP's decrement.
    primal_residual: float = math.inf
    stationarity: float = math.inf
    #: The polished trajectory, accepted or not, with its cost and
    #: largest violation (None when its DDP failed).
    tried: tuple | None = None
