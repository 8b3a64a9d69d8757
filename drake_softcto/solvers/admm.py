"""ADMM around DDP for constrained trajectory optimization (paper Alg. 1).

The problem (no robot knowledge here) provides, besides ``x0``,
``horizon``, ``nx``, ``nu`` and ``step``:

* ``calc(x_trj, u_trj) -> (cost, c)`` and ``calc_diff(x_trj, u_trj) ->
  (QuadraticModel, c, c_x)``: the cost and, optionally, nonlinear path
  constraints on the states, normalized (``(N+1, n_c)``, with Jacobians
  ``(N+1, n_c, nx)``; ``None`` if there are none) to satisfy the band
  ``|c(x)| <= path_band`` componentwise (an equality is the limit of a
  tight band); ``path_constraint_violation(x_trj)`` gives their largest
  violation in natural units;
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
``ddp_iterations`` iterations. The nonlinear path constraints enter the
DDP block as an augmented-Lagrangian term (Gauss-Newton), which is where
their nonlinearity is handled: a nonconvex manifold has no projection,
but its values can be clipped to the band.

Residuals (Boyd Sec. 3.3) in the infinity norm of the scaled variables,
as OSQP does (Stellato et al. 2020; independent of the horizon):
``r = max(|D (z - z_hat)|, |c - c_hat|)`` and ``s = max(rho |D (z_hat -
z_hat_prev)|, rho_c |c_hat - c_hat_prev|)``, over knots 1..N (``rho``
per block). Tolerances ``eps_pri = eps_abs + eps_rel max(|D z|, |D
z_hat|, |c|, |c_hat|)`` and ``eps_dual = eps_abs + eps_rel max(rho |D
w|, rho_c |y|)``.

Penalty updates: residual balancing (Sec. 3.4.1) per block: a block's
``rho`` doubles when its ``r > mu s`` and halves when ``s > mu r`` (``mu =
balancing_ratio``, 2 by default: Boyd's 10 reacts too late here), and its
scaled duals are rescaled by the inverse factor. The coupling's
``rho_c`` follows the method of multipliers instead (Nocedal and Wright,
Alg. 17.4): it doubles (up to ``coupling_penalty_max``, ``y`` rescaled)
when the coupling residual did not fall below ``coupling_decrease`` times
its previous value while above ``eps_pri``; with a zero band its dual
residual vanishes, so balancing would only ever grow it. Balancing each
block on its own residuals lets the penalty of a block whose constraints
are inactive fall away, so that its proximal term stops slowing the DDP
block down.

Stopping conditions (``ADMMResult.status``):

* ``converged``: ``r <= eps_pri``, ``s <= eps_dual``, and the largest
  path-constraint violation (natural units) is below
  ``coupling_tolerance``; then, with ``polish`` (default), the iterate is
  polished (:meth:`ADMMSolver._polish`: DDP without the proximal terms of
  the inactive constraints, kept only if it lowers the cost within the
  constraint sets). Early polish: while no projection is active and the
  residuals are within ``early_polish_factor`` (100) of their tolerances,
  a polish is tried every ``early_polish_interval`` iterations; if its DDP
  converges to a feasible iterate of lower cost whose own primal residual
  is below ``eps_pri``, that iterate is a local optimum (no inequality
  active, the coupling within tolerance) and the status is
  ``converged``;
* ``max_iterations``: ``max_iterations`` ADMM iterations done;
* ``infeasible``: some block's ``rho`` is at its maximum, ``r`` has not
  decreased for ``stall_iterations`` iterations and is above ``1000
  eps_abs``;
* ``diverged``: the DDP block diverged (non-finite cost or trajectory);
* ``numerical_failure``: the DDP block could not start (no finite
  rollout);
* ``time_limit``: ``time_limit`` seconds passed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from drake_softcto.solvers.ddp import DDPOptions, DDPSolver, QuadraticModel


@dataclass
class ADMMOptions:
    max_iterations: int = 200
    ddp_iterations: int = 5
    ddp_tolerance: float = 1e-6
    absolute_tolerance: float = 1e-4
    relative_tolerance: float = 1e-5
    coupling_tolerance: float = 1e-3
    rho: float = 0.1
    rho_min: float = 1e-8
    rho_max: float = 1e6
    coupling_penalty: float = 1e-2
    coupling_penalty_max: float = 1e8
    coupling_decrease: float = 0.9
    residual_balancing: bool = True
    balancing_ratio: float = 2.0
    balancing_factor: float = 2.0
    stall_iterations: int = 10
    over_relaxation: float = 1.6
    time_limit: float = 600.0
    second_order: bool = False
    polish: bool = True
    polish_iterations: int = 30
    polish_tolerance: float = 1e-9
    polish_violation: float = 1e-6
    early_polish_factor: float = 100.0
    early_polish_interval: int = 5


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
    rho: list = field(default_factory=list)
    coupling_penalty: list = field(default_factory=list)
    ddp_iterations: list = field(default_factory=list)
    time: list = field(default_factory=list)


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


class _AugmentedProblem:
    """The DDP block: the problem's cost plus the ADMM and AL terms.

    ``wx``/``wu`` are the per-component proximal weights ``rho_b / s^2``.
    """

    def __init__(self, problem):
        self.base = problem
        self.x0, self.horizon = problem.x0, problem.horizon
        self.nx, self.nu = problem.nx, problem.nu
        self.sx, self.su = problem.state_selection, problem.input_selection
        self.dx = 1.0 / np.asarray(problem.state_scale, dtype=float)
        self.du = 1.0 / np.asarray(problem.input_scale, dtype=float)
        self.target_x = self.target_u = self.target_c = None
        self.wx = np.zeros(self.sx.size)
        self.wu = np.zeros(self.su.size)
        self.rho_c = 0.0

    def step(self, x, u, i):
        return self.base.step(x, u, i)

    def _costs(self, x, u, c) -> float:
        ex = x[1:, self.sx] - self.target_x[1:]
        eu = u[:, self.su] - self.target_u
        cost = 0.5 * (float(np.sum(self.wx * ex * ex))
                      + float(np.sum(self.wu * eu * eu)))
        if c is not None:
            e = c - self.target_c
            cost += 0.5 * self.rho_c * float(np.sum(e * e))
        return cost

    def calc(self, x, u) -> float:
        cost, c = self.base.calc(x, u)
        return cost + self._costs(x, u, c)

    def calc_diff(self, x, u) -> QuadraticModel:
        model, c, c_x = self.base.calc_diff(x, u)
        l_x, l_xx = model.l_x.copy(), model.l_xx.copy()
        l_u, l_uu = model.l_u.copy(), model.l_uu.copy()
        l_x[1:, self.sx] += self.wx * (x[1:, self.sx] - self.target_x[1:])
        l_xx[1:, self.sx, self.sx] += self.wx
        l_u[:, self.su] += self.wu * (u[:, self.su] - self.target_u)
        l_uu[:, self.su, self.su] += self.wu
        if c is not None:
            e = c - self.target_c
            l_x += self.rho_c * np.einsum("kcx,kc->kx", c_x, e)
            l_xx += self.rho_c * np.einsum("kcx,kcy->kxy", c_x, c_x)
        return QuadraticModel(model.F_x, model.F_u, l_x, l_u, l_xx, l_uu,
                              model.l_ux)

    def dynamics_hessians(self, x, u):
        return self.base.dynamics_hessians(x, u)


def _block_max(values: np.ndarray, ids: np.ndarray, n_blocks: int
               ) -> np.ndarray:
    """Max of ``|values|`` (knots x components) per block."""
    per_component = np.max(np.abs(values), axis=0) if values.size else (
        np.zeros(ids.size))
    out = np.zeros(n_blocks)
    np.maximum.at(out, ids, per_component)
    return out


class ADMMSolver:
    """DDP-ADMM (module docstring for the algorithm and stopping rules)."""

    def __init__(self, problem, options: ADMMOptions | None = None):
        self.problem = problem
        self.options = options or ADMMOptions()

    def solve(self, u_init: np.ndarray, x_init: np.ndarray | None = None,
              callback: Callable | None = None,
              initial_is_rollout: bool = True) -> ADMMResult:
        """Solve from ``u_init`` (and ``x_init``, its rollout, or with
        ``initial_is_rollout = False`` any reference; see
        :meth:`DDPSolver.solve`)."""
        o, p = self.options, self.problem
        start = time.perf_counter()
        aug = _AugmentedProblem(p)
        ddp = DDPSolver(aug, DDPOptions(
            max_iterations=o.ddp_iterations, tolerance=o.ddp_tolerance,
            second_order=o.second_order))
        trace = ADMMTrace()
        bx = np.asarray(getattr(p, "state_blocks", np.zeros(aug.sx.size)),
                        dtype=int)
        bu = np.asarray(getattr(p, "input_blocks", np.zeros(aug.su.size)),
                        dtype=int)
        n_blocks = int(max(bx.max(initial=-1), bu.max(initial=-1))) + 1
        rho = np.full(n_blocks, float(o.rho))
        dx, du = aug.dx, aug.du
        u = np.array(u_init, dtype=float)
        x = x_init
        first_is_rollout = initial_is_rollout
        if x is None:
            rolled = ddp.rollout(p.x0, u)
            if rolled is None:
                return self._finish(None, u, "numerical_failure",
                                    "the initial rollout failed", 0, 0,
                                    start, math.inf, math.inf, trace, rho)
            x = rolled[0]
        x = np.array(x, dtype=float)
        zx_hat, zu_hat = p.project(x[:, aug.sx], u[:, aug.su])
        wx, wu = np.zeros_like(zx_hat), np.zeros_like(zu_hat)
        _, c = p.calc(x, u)
        has_c = c is not None
        if has_c:
            band = np.asarray(p.path_band, dtype=float)
            c_hat, y = np.clip(c, -band, band), np.zeros_like(c)
        rho_c = o.coupling_penalty
        ddp_total, best_primal, stalled = 0, math.inf, 0
        next_polish = 1
        r_c_prev = math.inf
        status, message = "max_iterations", "ADMM iteration limit reached"
        r_pri = s_dual = math.inf
        iteration = 0
        a = o.over_relaxation
        for iteration in range(1, o.max_iterations + 1):
            if time.perf_counter() - start > o.time_limit:
                status, message = "time_limit", "time limit reached"
                iteration -= 1
                break
            aug.target_x, aug.target_u = zx_hat - wx, zu_hat - wu
            aug.wx, aug.wu = rho[bx] * dx**2, rho[bu] * du**2
            if has_c:
                aug.target_c, aug.rho_c = c_hat - y, rho_c
            ddp.options.time_limit = o.time_limit - (time.perf_counter()
                                                     - start)
            result = ddp.solve(u, x, initial_is_rollout=first_is_rollout)
            first_is_rollout = True
            ddp_total += result.iterations
            if result.status in ("diverged", "numerical_failure"):
                status = result.status
                message = f"DDP block: {result.message}"
                break
            x, u = result.x_trj, result.u_trj
            zx, zu = x[:, aug.sx], u[:, aug.su]
            zx_prev, zu_prev = zx_hat, zu_hat
            rx = a * zx + (1.0 - a) * zx_prev
            ru = a * zu + (1.0 - a) * zu_prev
            zx_hat, zu_hat = p.project(rx + wx, ru + wu)
            wx = wx + rx - zx_hat
            wu = wu + ru - zu_hat
            cost, c = p.calc(x, u)
            # Per-block residuals (scaled, infinity norm, knots 1..N).
            r_b = np.maximum(
                _block_max((zx[1:] - zx_hat[1:]) * dx, bx, n_blocks),
                _block_max((zu - zu_hat) * du, bu, n_blocks))
            s_b = rho * np.maximum(
                _block_max((zx_hat[1:] - zx_prev[1:]) * dx, bx, n_blocks),
                _block_max((zu_hat - zu_prev) * du, bu, n_blocks))
            level = max(float(np.max(np.abs(zx[1:] * dx))),
                        float(np.max(np.abs(zu * du))),
                        float(np.max(np.abs(zx_hat[1:] * dx))),
                        float(np.max(np.abs(zu_hat * du))))
            dual_level = float(np.max(np.concatenate([
                np.max(np.abs(wx[1:] * dx), axis=0) * rho[bx],
                np.max(np.abs(wu * du), axis=0) * rho[bu]])))
            r_c = s_c = c_max = 0.0
            if has_c:
                c_prev = c_hat
                rc = a * c + (1.0 - a) * c_prev
                c_hat = np.clip(rc + y, -band, band)
                y = y + rc - c_hat
                r_c = float(np.max(np.abs(c[1:] - c_hat[1:])))
                s_c = rho_c * float(np.max(np.abs(c_hat[1:] - c_prev[1:])))
                c_max = float(p.path_constraint_violation(x, c))
                level = max(level, float(np.max(np.abs(c[1:]))))
                dual_level = max(dual_level,
                                 rho_c * float(np.max(np.abs(y[1:]))))
            r_box, s_box = float(np.max(r_b)), float(np.max(s_b))
            r_pri, s_dual = max(r_box, r_c), max(s_box, s_c)
            eps_pri = o.absolute_tolerance + o.relative_tolerance * level
            eps_dual = o.absolute_tolerance + o.relative_tolerance * (
                dual_level)
            elapsed = time.perf_counter() - start
            for name, value in (("cost", cost), ("primal_residual", r_pri),
                                ("dual_residual", s_dual),
                                ("coupling_residual", c_max),
                                ("box_primal", r_box), ("path_primal", r_c),
                                ("box_dual", s_box), ("path_dual", s_c),
                                ("rho", float(np.max(rho))),
                                ("coupling_penalty", rho_c),
                                ("ddp_iterations", result.iterations),
                                ("time", elapsed)):
                getattr(trace, name).append(value)
            if callback is not None:
                callback(iteration, cost, r_pri, s_dual, c_max,
                         float(np.max(rho)), result.iterations, elapsed)
            if (r_pri <= eps_pri and s_dual <= eps_dual
                    and c_max <= o.coupling_tolerance):
                status, message = "converged", "primal and dual residuals " \
                    "below tolerance"
                if o.polish:
                    x, u, spent, accepted = self._polish(
                        aug, ddp, x, u, wx, wu, rho, bx, bu, start)
                    ddp_total += spent
                    if accepted:
                        r_pri = self._primal_residual(aug, x, u)
                        message += f"; polished ({spent} DDP iterations)"
                break
            if (o.polish and o.early_polish_factor > 0.0
                    and iteration >= next_polish
                    and r_pri <= o.early_polish_factor * eps_pri
                    and s_dual <= o.early_polish_factor * eps_dual
                    and c_max <= o.early_polish_factor
                    * o.coupling_tolerance
                    and not any(m.any() for m in self._active(aug, wx,
                                                              wu))):
                next_polish = iteration + o.early_polish_interval
                xp, up, spent, accepted = self._polish(
                    aug, ddp, x, u, wx, wu, rho, bx, bu, start,
                    require_converged=True)
                ddp_total += spent
                r_polished = (self._primal_residual(aug, xp, up)
                              if accepted else math.inf)
                if r_polished <= eps_pri:
                    x, u, r_pri = xp, up, r_polished
                    status, message = "converged", (
                        "no constraint set active; the polished DDP "
                        f"iterate is optimal ({spent} DDP iterations)")
                    break
            if r_pri < 0.999 * best_primal:
                best_primal, stalled = r_pri, 0
            else:
                stalled += 1
            if (np.max(rho) >= o.rho_max and stalled >= o.stall_iterations
                    and r_pri > 1e3 * o.absolute_tolerance):
                status, message = "infeasible", (
                    "the primal residual stalled at the largest penalty: "
                    "the constraints cannot be met")
                break
            if o.residual_balancing:
                factor = o.balancing_factor
                grow = (r_b > o.balancing_ratio * s_b) & (rho < o.rho_max)
                shrink = (s_b > o.balancing_ratio * r_b) & (rho > o.rho_min)
                change = np.where(grow, factor, np.where(shrink,
                                                         1.0 / factor, 1.0))
                rho = rho * change
                wx, wu = wx / change[bx], wu / change[bu]
            if has_c and r_c > 0.0:
                # Method-of-multipliers rule for the coupling (its dual
                # residual vanishes with a zero band, so balancing would
                # only ever grow rho_c): grow when |c| did not shrink
                # enough since the last iteration.
                if (r_c > eps_pri and r_c > o.coupling_decrease * r_c_prev
                        and rho_c < o.coupling_penalty_max):
                    factor = min(o.balancing_factor,
                                 o.coupling_penalty_max / rho_c)
                    rho_c *= factor
                    y = y / factor
                r_c_prev = r_c
        return self._finish(x, u, status, message, iteration, ddp_total,
                            start, r_pri, s_dual, trace, rho)

    def _primal_residual(self, aug, x, u) -> float:
        """``r`` of an iterate against its own projection (polished
        iterates have no ADMM splitting of their own)."""
        p = self.problem
        zx, zu = x[:, aug.sx], u[:, aug.su]
        px, pu = p.project(zx, zu)
        r = max(float(np.max(np.abs((zx[1:] - px[1:]) * aug.dx))),
                float(np.max(np.abs((zu - pu) * aug.du))))
        _, c = p.calc(x, u)
        if c is not None:
            band = np.asarray(p.path_band, dtype=float)
            r = max(r, float(np.max(np.abs(c[1:] - np.clip(c[1:], -band,
                                                           band)))))
        return r

    @staticmethod
    def _active(aug, wx, wu) -> tuple[np.ndarray, np.ndarray]:
        """Masks of the active projections (knots 1..N and inputs): an
        inactive one leaves its scaled dual at exactly zero (``w + r -
        Proj(r + w) = 0``; rounding leaves ~1e-17)."""
        tiny = 1e-12
        return (np.abs(wx[1:]) * aug.dx > tiny, np.abs(wu) * aug.du > tiny)

    def _polish(self, aug, ddp, x, u, wx, wu, rho, bx, bu, start,
                require_converged: bool = False
                ) -> tuple[np.ndarray, np.ndarray, int, bool]:
        """Polishing (as OSQP polishes): at convergence, drop the proximal
        term wherever the projection is inactive (scaled dual ``w = 0`` at
        that knot and component), keep it on the active ones and
        keep the coupling's augmented Lagrangian, then run DDP to
        ``polish_tolerance``. ADMM's tail is slow (its cost is accurate
        only to the residual tolerances); the polished iterate is kept
        only if it lowers the cost and its ``constraint_violation`` is not
        above the ADMM iterate's or ``polish_violation`` (1e-6, natural
        units), with the path violation within ``coupling_tolerance``.
        Returns the iterate, the DDP iterations spent and whether it was
        accepted; ``require_converged`` also requires the DDP to have
        converged (the early polish: with no set active, a converged,
        feasible polished iterate is a local optimum, so ADMM may stop).
        """
        o, p = self.options, self.problem
        active_x, active_u = self._active(aug, wx, wu)
        aug.wx = np.where(active_x, rho[bx] * aug.dx**2, 0.0)
        aug.wu = np.where(active_u, rho[bu] * aug.du**2, 0.0)
        options = ddp.options
        saved = (options.max_iterations, options.tolerance)
        options.max_iterations = o.polish_iterations
        options.tolerance = o.polish_tolerance
        options.time_limit = o.time_limit - (time.perf_counter() - start)
        try:
            result = ddp.solve(u, x, initial_is_rollout=True)
        finally:
            options.max_iterations, options.tolerance = saved
        spent = result.iterations
        if result.status in ("diverged", "numerical_failure") or (
                require_converged and result.status != "converged"):
            return x, u, spent, False
        cost_before = p.calc(x, u)[0]
        cost_after, c = p.calc(result.x_trj, result.u_trj)
        box_before = float(p.constraint_violation(x, u))
        box_after = float(p.constraint_violation(result.x_trj,
                                                 result.u_trj))
        path_after = (float(p.path_constraint_violation(result.x_trj, c))
                      if c is not None else 0.0)
        if (cost_after < cost_before
                and box_after <= max(box_before, o.polish_violation)
                and path_after <= o.coupling_tolerance):
            return result.x_trj, result.u_trj, spent, True
        return x, u, spent, False

    def _finish(self, x, u, status, message, iterations, ddp_total, start,
                r_pri, s_dual, trace, rho) -> ADMMResult:
        p = self.problem
        if x is not None:
            cost, _ = p.calc(x, u)
            violation = float(p.constraint_violation(x, u))
        else:
            cost, violation = math.inf, math.inf
        return ADMMResult(x, u, status, message, iterations, ddp_total,
                          time.perf_counter() - start, float(cost),
                          float(r_pri), float(s_dual), violation, trace, rho)
