"""One KKT judge for every solver's answer (no robot knowledge here).

The problem is the shooting form of the transcription every solver
sees: inputs ``u`` (N, nu), states ``x`` their rollout, and constraint
rows ``lower_i <= g_i(x, u) <= upper_i``: the boxes of
``variable_bounds()`` (states at knots 1..N, inputs 0..N-1) and the path
rows of ``evaluate_block(x, u, 0)`` (bounds ``path_constraint_bounds()``;
row block k at knot k+1 may depend on ``x[k+1]``, ``x[k]`` and
``u[k]``). The Lagrangian is ``L = J + sum_i lambda_i g_i``, with
``lambda_i >= 0`` at an upper bound and ``<= 0`` at a lower one. Given an
iterate, whichever solver returned it, :func:`kkt_report` measures:

* **feasibility**: the largest violation of every row and of the
  dynamics (``|x[k+1] - F(x[k], u[k])|``, ``|x[0] - x0|``), each divided
  by its row's unit (``variable_scale()`` and ``path_scale`` where the
  problem has them, else 1): a distance to each set, not a relaxed
  residual;
* **stationarity**: the Newton decrement ``1/2 r' H^-1 r`` of the
  Lagrangian's reduced gradient ``r = dJ/du + sum_i lambda_i dg_i/du``
  (through the dynamics' Jacobians), with ``H`` the cost's Gauss-Newton
  Hessian from ``calc_diff`` regularized by only ``regularization``
  (1e-9, in the inputs' units; grown tenfold only while ``H`` is not
  positive definite, and reported), divided by ``max(|J|, 1)``: the
  cost decrease the linearized problem, its near-active rows held as
  inequalities, still promises. A regularization that a solver grew
  cannot shrink it (a decrement taken at ``mu = 1e8`` is ~1e-8 of this
  one);
* **complementarity**: ``max_i |lambda_i| max(slack_i - eps_f, 0) /
  max(|J|, 1)``, the slack in the row's unit, ``eps_f`` the
  feasibility tolerance (a row that may be ``eps_f`` outside its bound
  and count as feasible may also be ``eps_f`` inside it and count as
  at it).

The multipliers are estimated, not taken from the solver: over the rows
within ``active_margin`` of a bound (in their units) they minimize that
decrement, ``min (g + A' l)' H^-1 (g + A' l)`` with the signs above (the
dual of the linearized QP; ``H^-1 [g, A']`` from one Riccati
factorization with a forward pass per column, then a bounded least
squares in the Cholesky factor of the multipliers' block,
:func:`scipy.optimize.lsq_linear`); rows farther from their bounds have
none. (Multipliers fitted in the Euclidean metric instead left a
wrench-limited eight at a decrement 0.09 of its cost where the metric
of the decrement itself gives the true remainder.) ``passed`` is every
measure within its tolerance.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.optimize import lsq_linear

from drake_softcto.solvers import riccati


@dataclass
class KKTTolerances:
    """Bounds of a pass (module docstring for each measure)."""

    stationarity: float = 1e-6
    feasibility: float = 1e-4
    complementarity: float = 1e-6
    #: Rows within this distance of a bound (their units) may carry a
    #: multiplier.
    active_margin: float = 1e-3
    #: The Hessian's regularization in the inputs' units.
    regularization: float = 1e-9


@dataclass
class KKTReport:
    """The judge's measures of one iterate (``as_dict`` for
    ``summary.json``)."""

    stationarity: float
    feasibility: float
    complementarity: float
    tolerances: KKTTolerances
    passed: bool
    cost: float = math.nan
    active_rows: int = 0
    regularization: float = math.nan
    #: Per measure, the row or term where it is largest (for messages).
    where: dict = field(default_factory=dict)

    def failures(self) -> list[str]:
        """One phrase per measure above its tolerance."""
        out = []
        for name in ("stationarity", "feasibility", "complementarity"):
            value, limit = getattr(self, name), getattr(self.tolerances,
                                                        name)
            if not value <= limit:
                at = self.where.get(name)
                out.append(f"{name} {value:.3g} > {limit:.3g}"
                           + (f" ({at})" if at else ""))
        return out

    def as_dict(self) -> dict:
        return {"stationarity": _finite(self.stationarity),
                "feasibility": _finite(self.feasibility),
                "complementarity": _finite(self.complementarity),
                "tolerances": asdict(self.tolerances),
                "passed": bool(self.passed),
                "active_rows": int(self.active_rows),
                "regularization": _finite(self.regularization),
                "where": dict(self.where)}


class _Rows:
    """The judge's constraint rows, collected block by block: only
    bounded components, with ``what(i)`` = (kind, knot index, component)
    and ``name(i)`` for row i."""

    def __init__(self):
        self._blocks = []  # (kind, knots, components, label, knot shift)
        self._value, self._lower, self._upper, self._unit = [], [], [], []

    def add(self, kind: str, knots: np.ndarray, values, lower, upper,
            units, label: str, shift: int = 0) -> None:
        """Rows of ``values`` (len(knots), m) at ``knots`` with bounds
        ``lower``/``upper`` (same shape, or (m,) for every knot) and
        ``units`` (m,); named at knot ``k + shift``."""
        values = np.asarray(values, dtype=float)
        lower = np.broadcast_to(np.asarray(lower, dtype=float),
                                values.shape)
        upper = np.broadcast_to(np.asarray(upper, dtype=float),
                                values.shape)
        k, j = np.nonzero(np.isfinite(lower) | np.isfinite(upper))
        self._blocks.append((kind, np.asarray(knots)[k], j, label, shift))
        self._value.append(values[k, j])
        self._lower.append(lower[k, j])
        self._upper.append(upper[k, j])
        self._unit.append(np.asarray(units, dtype=float)[j])

    def arrays(self) -> tuple:
        """``(value, lower, upper, unit)`` of every row."""
        return tuple(np.concatenate(parts) if parts else np.zeros(0)
                     for parts in (self._value, self._lower, self._upper,
                                   self._unit))

    def _locate(self, i: int) -> tuple:
        for kind, knots, comps, label, shift in self._blocks:
            if i < knots.size:
                return kind, int(knots[i]), int(comps[i]), label, shift
            i -= knots.size
        raise IndexError(i)

    def what(self, i: int) -> tuple:
        kind, k, j, _, _ = self._locate(i)
        return kind, k, j

    def name(self, i: int) -> str:
        _, k, j, label, shift = self._locate(i)
        return f"{label} {j} at knot {k + shift}"


def _finite(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def supports_kkt(problem) -> bool:
    """Whether ``problem`` has the transcription protocol the judge
    reads."""
    return all(hasattr(problem, name) for name in (
        "variable_bounds", "path_constraint_bounds", "evaluate_block",
        "calc_diff", "calc"))


def _failed(tolerances: KKTTolerances, why: str) -> KKTReport:
    return KKTReport(math.inf, math.inf, math.inf, tolerances, False,
                     where={"feasibility": why})


def kkt_report(problem, x_trj: np.ndarray, u_trj: np.ndarray,
               tolerances: KKTTolerances | None = None) -> KKTReport:
    """The KKT measures of ``(x_trj, u_trj)`` (module docstring)."""
    tol = tolerances or KKTTolerances()
    x = np.asarray(x_trj, dtype=float)
    u = np.asarray(u_trj, dtype=float)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
        return _failed(tol, "non-finite iterate")
    n, nx = u.shape[0], x.shape[1]
    nu = u.shape[1]
    try:
        cost = problem.calc(x, u)
        cost = float(cost[0] if isinstance(cost, tuple) else cost)
        diff = problem.calc_diff(x, u)
        block = problem.evaluate_block(x, u, 0)
    except (ArithmeticError, RuntimeError, ValueError) as error:
        return _failed(tol, f"the local model failed: {error}")
    model = diff[0] if isinstance(diff, tuple) else diff
    x_unit, u_unit = _units(problem, nx, nu)
    scale_J = max(abs(cost), 1.0)

    # Dynamics defects.
    defect = np.abs(block["x_next"] - x[1:]) / x_unit
    defect0 = np.abs(x[0] - problem.x0) / x_unit
    worst = {"dynamics": float(max(np.max(defect), np.max(defect0)))}

    # Rows: value, bounds, unit, what they constrain and a name.
    rows = _Rows()
    x_lower, x_upper, u_lower, u_upper = (np.asarray(b, dtype=float)
                                          for b in problem.variable_bounds())
    rows.add("x", np.arange(1, n + 1), x[1:], x_lower[1:], x_upper[1:],
             x_unit, "state")
    rows.add("u", np.arange(n), u, u_lower, u_upper, u_unit, "input")
    p_lower, p_upper = (np.asarray(b, dtype=float)
                        for b in problem.path_constraint_bounds())
    p_unit = np.asarray(getattr(problem, "path_scale",
                                np.ones(p_lower.size)), dtype=float)
    g = np.asarray(block["g"], dtype=float)
    # Rows that read only x[k+1] may leave out the other two Jacobians.
    g_x = block["g_x"]
    g_x0 = block.get("g_x_start", np.zeros_like(g_x))
    g_uk = block.get("g_u", np.zeros((n, p_lower.size, nu)))
    rows.add("path", np.arange(n), g[:n], p_lower, p_upper, p_unit,
             "path row", shift=1)
    value, lower, upper, unit = rows.arrays()
    to_lower, to_upper = (value - lower) / unit, (upper - value) / unit
    slack = np.minimum(to_lower, to_upper)
    if slack.size:
        i = int(np.argmin(slack))
        if -slack[i] > worst["dynamics"]:
            worst = {rows.name(i): float(-slack[i])}
    feasibility = max(max(worst.values()), 0.0)
    where = {"feasibility": next(iter(worst))}

    # Multipliers of the rows near a bound (per unit of the row).
    near = np.flatnonzero(slack <= tol.active_margin)
    # Columns G = [g, A'] as per-knot terms (never as reduced vectors:
    # the open-loop sensitivities dx/du of a stiff contact grow to 1e24
    # over 100 knots and leave round-off), M = G' H^-1 G from one Riccati
    # factorization and the closed-loop perturbations of its forward
    # pass, which the feedback keeps bounded.
    m1 = 1 + near.size
    c_x = np.zeros((n + 1, nx, m1))
    c_u = np.zeros((n, nu, m1))
    c_x[:, :, 0], c_u[:, :, 0] = model.l_x, model.l_u
    for a, i in enumerate(near):
        kind, k, j = rows.what(i)
        if kind == "x":
            c_x[k, j, 1 + a] = unit[i]
        elif kind == "u":
            c_u[k, j, 1 + a] = unit[i]
        else:
            c_x[k + 1, :, 1 + a] += unit[i] * g_x[k][j]
            c_x[k, :, 1 + a] += unit[i] * g_x0[k][j]
            c_u[k, :, 1 + a] += unit[i] * g_uk[k][j]
    metric = np.diag(1.0 / u_unit**2)
    mu = tol.regularization
    M = None
    while M is None:
        M = _gram(model, c_x, c_u, mu * metric)
        if M is None:
            mu *= 10.0
            if mu > 1e10:
                return KKTReport(math.inf, feasibility, math.inf, tol,
                                 False, cost, int(near.size), math.inf,
                                 {**where, "stationarity": "Hessian not "
                                  "positive definite"})
    M = 0.5 * (M + M.T)
    lam = np.zeros(near.size)
    if near.size:
        # min over lambda (signed) of [1; l]' M [1; l]: a bounded least
        # squares in the Cholesky factor of M's multiplier block.
        band = (upper[near] - lower[near]) / unit[near] <= \
            2.0 * tol.active_margin
        at_upper = to_upper[near] <= to_lower[near]
        lo = np.where(band | ~at_upper, -np.inf, 0.0)
        hi = np.where(band | at_upper, np.inf, 0.0)
        R, target = _factor(M[1:, 1:], M[1:, 0])
        fit = lsq_linear(R, target, bounds=(lo, hi),
                         method="bvls" if near.size < 400 else "trf",
                         lsmr_tol="auto")
        lam = fit.x
    weights = np.concatenate([[1.0], lam])
    # The decrement 1/2 r' H^-1 r of the Lagrangian's gradient r = g + A'l
    # (the step the linearized problem, the near-active rows held as
    # inequalities, would still take).
    decrement = 0.5 * float(weights @ M @ weights)
    if decrement < -1e-9 * max(abs(float(M[0, 0])), 1e-300):
        # G' H^-1 G is positive semidefinite: a negative value is
        # round-off beyond use, and never a pass.
        return KKTReport(math.inf, feasibility, math.inf, tol, False, cost,
                         int(near.size), float(mu),
                         {**where, "stationarity": "the decrement lost to "
                          "round-off"})
    # Complementarity: multiplier (per unit) times slack (units).
    comp = np.abs(lam) * np.maximum(slack[near] - tol.feasibility,
                                    0.0) / scale_J
    complementarity = float(np.max(comp, initial=0.0))
    if comp.size and complementarity > 0.0:
        where["complementarity"] = rows.name(int(near[int(np.argmax(
            comp))]))
    stationarity = max(decrement, 0.0) / scale_J
    passed = (stationarity <= tol.stationarity
              and feasibility <= tol.feasibility
              and complementarity <= tol.complementarity)
    return KKTReport(stationarity, feasibility, complementarity, tol,
                     bool(passed), cost, int(near.size), float(mu), where)


def _factor(M_ll: np.ndarray, m_g: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """``(R, t)`` with ``l' M_ll l + 2 l' m_g = |R l - t|^2 + const``:
    ``M_ll = R' R`` by Cholesky, or (positive semidefinite, e.g. two
    rows with the same gradient) by its eigenvectors, eigenvalues below
    1e-12 of the largest raised to it."""
    try:
        R = np.linalg.cholesky(M_ll).T
        return R, -np.linalg.solve(R.T, m_g)
    except np.linalg.LinAlgError:
        w, V = np.linalg.eigh(M_ll)
        w = np.maximum(w, 1e-12 * max(float(np.max(w)), 1e-300))
        R = np.sqrt(w)[:, None] * V.T
        return R, -(V.T @ m_g) / np.sqrt(w)


def _gram(model, c_x: np.ndarray, c_u: np.ndarray, reg: np.ndarray
          ) -> np.ndarray | None:
    """:func:`_riccati_solve` compiled (:func:`~drake_softcto.solvers.
    riccati.reduced_gram`; equal to it to round-off, tested)."""
    c = np.ascontiguousarray
    ok, M = riccati.reduced_gram(
        c(model.F_x, dtype=float), c(model.F_u, dtype=float),
        c(model.l_xx, dtype=float), c(model.l_uu, dtype=float),
        c(model.l_ux, dtype=float), c(c_x), c(c_u), c(reg, dtype=float))
    return M if ok else None


def _riccati_solve(model, c_x: np.ndarray, c_u: np.ndarray,
                   reg: np.ndarray) -> np.ndarray | None:
    """``M = G' H^-1 G`` (m, m) for the reduced Gauss-Newton Hessian
    ``H`` of ``model`` (regularized by ``reg`` in the inputs) and columns
    ``G`` given as per-knot terms ``c_x`` (N+1, nx, m), ``c_u`` (N, nu,
    m): with ``(dx_j, du_j)`` the minimizer of ``1/2 d' H d + G_j' d``
    (one backward Riccati factorization, a closed-loop forward pass per
    column), ``M_ij = -G_i' d_j = -sum_k c_x[k, :, i] . dx_j[k] + c_u[k,
    :, i] . du_j[k]``. None when ``Q_uu`` is not positive definite."""
    from scipy.linalg import cho_factor, cho_solve

    F_x, F_u = model.F_x, model.F_u
    n, nx, nu = F_x.shape[0], F_x.shape[1], F_u.shape[2]
    V_xx = model.l_xx[n].copy()
    V_x = c_x[n].copy()
    k = np.empty((n, nu, c_x.shape[2]))
    K = np.empty((n, nu, nx))
    for i in range(n - 1, -1, -1):
        A_, B_ = F_x[i], F_u[i]
        VB = V_xx @ B_
        Q_uu = model.l_uu[i] + B_.T @ VB + reg
        Q_ux = model.l_ux[i] + VB.T @ A_
        Q_xx = model.l_xx[i] + A_.T @ V_xx @ A_
        Q_x = c_x[i] + A_.T @ V_x
        Q_u = c_u[i] + B_.T @ V_x
        try:
            factor = cho_factor(Q_uu)
        except np.linalg.LinAlgError:
            return None
        K[i] = -cho_solve(factor, Q_ux)
        k[i] = -cho_solve(factor, Q_u)
        V_x = Q_x + Q_ux.T @ k[i]
        V_xx = Q_xx + Q_ux.T @ K[i]
        V_xx = 0.5 * (V_xx + V_xx.T)
    M = np.zeros((c_x.shape[2], c_x.shape[2]))
    dx = np.zeros((nx, c_x.shape[2]))
    for i in range(n):
        du = k[i] + K[i] @ dx
        M -= c_x[i].T @ dx + c_u[i].T @ du
        dx = F_x[i] @ dx + F_u[i] @ du
    M -= c_x[n].T @ dx
    return M


def _units(problem, nx: int, nu: int) -> tuple[np.ndarray, np.ndarray]:
    """The states' and inputs' units (``variable_scale()``, else 1)."""
    if hasattr(problem, "variable_scale"):
        x_unit, u_unit = problem.variable_scale()
        return (np.asarray(x_unit, dtype=float),
                np.asarray(u_unit, dtype=float))
    return np.ones(nx), np.ones(nu)
