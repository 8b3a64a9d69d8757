"""The same optimal control problem through Drake's ``MathematicalProgram``.

A direct transcription by hand, solved by IPOPT or SNOPT (both in the pip
wheel), to answer "why not give this to a general NLP solver?":

* decision variables ``x[0..N]`` (29 each) and ``u[0..N-1]`` (13);
  ``x[0]`` is fixed to the problem's initial state by equal bounds;
* the boxes (joint limits, wrench and effort limits, optional joint-rate
  limits) as bounding-box constraints;
* per window of ``knots_per_binding`` knots, one nonlinear constraint
  binding holding the dynamics defects ``F(x[k], u[k]) - x[k+1] = 0``
  and the path constraints at the window's knots (the coupling within
  its band, ``N.F >= F_min``, the centripetal friction set), and one cost
  binding holding the window's cost terms. Values and Jacobians come from
  the problem's own step and derivatives (``evaluate_block``), returned as
  ``AutoDiffXd`` built from them, so every solver sees the derivatives the
  DDP-ADMM solver sees. Drake's ``DirectTranscription`` would instead
  differentiate the diagram itself. The cost and constraint bindings of a
  window share one evaluation (cached on the window's values); the
  gradient sparsity of every binding is declared, so the solvers get the
  structural zeros.

Windows rather than single knots: Drake seeds each binding's input with a
dense identity gradient, so a binding over all variables would cost
``O((42 N)^2)`` per evaluation; a window of 10 knots costs about what the
batch linearization does (1 ms per knot here, 5 ms for a single knot).

Problem protocol (implemented by :class:`~drake_softcto.paper.problem.
SoftContactProblem`; the module knows nothing about robots): ``nx``,
``nu``, ``horizon``, ``x0``, ``variable_bounds()``,
``path_constraint_bounds()``, ``evaluate_block(x, u, first_knot)`` (path
rows at knot k+1 may depend on the interval's start state and input:
``g_x_start``, ``g_u``), and ``calc``/``step``/``violations`` for
:func:`~.evaluation.
evaluate_solution`, which judges the answer by the same measure as the
ADMM's.

Solver settings (:class:`TranscriptionOptions`), matched to the ADMM's
tolerances (``solver.relative_tolerance`` on optimality, a hundredth of
``solver.coupling_tolerance`` on feasibility), costs unscaled by default
(``normalize_cost`` divides the objective by its value at the guess:
from a far guess that loosened the optimality test and IPOPT stopped at
3500 times the ADMM's cost).

Settings chosen by measurement (circle, N = 50, from ``hold``, this
machine, 2 cores; ADMM optimum 5.0688):

* **variable scaling** (``variable_scaling``, on): the decision variables
  are the states and inputs in their units (:meth:`~drake_softcto.
  paper.problem.SoftContactProblem.variable_scale`: 1 rad, 0.1 rad/s,
  1 cm, 0.1 rad, 0.1 m/s, 1 rad/s, 1 N; 0.1 N m, 1 N, 10 N m) and the
  defect rows are divided by their state's unit. Drake's
  ``SetVariableScaling`` is ignored by its IpoptSolver ("doesn't support
  the feature of variable scaling"; with ``nlp_scaling_method =
  user-scaling`` the solve fails at once), so the change of variables is
  done here, for both solvers. IPOPT at 300 s: unscaled cost 6.476 (28 %
  above the optimum), scaled 5.0699 (0.02 %), violation 1e-8; SNOPT at
  60 s: unscaled 5.934 / 4.2e-4, scaled 5.340 / 1.3e-5;
* linear solver: the wheel's IPOPT has SPRAL only (``mumps``, ``ma27``,
  ``ma57``, ``pardiso`` are refused as settings); ``OMP_NUM_THREADS=1``
  against the default: 12.86 against 12.90 s for 20 iterations (no
  effect);
* ``knots_per_binding``: 5, 10, 25 took 12.7, 12.9, 13.9 s for 20 IPOPT
  iterations (10 kept);
* SNOPT ``Superbasics limit`` 500 (its default) against n + 1: cost
  7.38 against 5.93 at 60 s (n + 1 kept); ``Hessian updates`` 30
  (limited memory, instead of its full-memory default here): 8.72 /
  1.5e-2 at 60 s (default kept). (These SNOPT runs were unscaled.)

* IPOPT: ``mu_strategy = adaptive`` (the monotone default stalled on arm
  problems), ``nlp_scaling_method = none`` (its gradient-based scaling
  divides the objective by the large gradient of a far guess, so that
  ``tol`` applies to a shrunken objective: on a short line it reported
  success at 1300 times the optimum's cost), ``tol``,
  ``constr_viol_tol``, ``max_iter``, ``max_wall_time`` (the 600 s cap);
  Drake gives IPOPT a limited-memory quasi-Newton Hessian (no second
  derivatives of Python functions), which is what makes it slow here: a
  larger ``limited_memory_max_history`` (50) did not help;
* SNOPT: ``Major optimality tolerance``, ``Major feasibility tolerance``,
  ``Major iterations limit``, ``Time limit``, and ``Superbasics limit``
  raised to the number of variables (the default 500 is far below the
  ~13 N degrees of freedom and stops SNOPT early). The wheel's SNOPT
  ignores ``Time limit``; past the cap an evaluation raises, and the last
  iterate is returned with status ``time_limit``.

Status (the ADMM's vocabulary, with the native one in ``message``):
``converged`` (IPOPT: solved, or solved to its acceptable level; SNOPT:
optimality conditions satisfied), ``max_iterations``, ``time_limit``,
``infeasible`` (local infeasibility, infeasible constraints minimized),
``diverged``, ``numerical_failure`` (everything else, e.g. restoration
failure, "requested accuracy could not be achieved", or an exception
raised through the solver). A failed solve is a result, not an
exception. Where the model is undefined (the problem's
``evaluation_errors``, e.g. an implicit contact step without solution at
a trial point far from contact), the evaluation returns NaN, which makes
IPOPT cut its step back; the count is in ``message``.
"""

from __future__ import annotations

import math
import re
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.autodiffutils import (
    ExtractGradient,
    ExtractValue,
    InitializeAutoDiff,
)
from pydrake.solvers import (
    CommonSolverOption,
    IpoptSolver,
    MathematicalProgram,
    SnoptSolver,
    SolverOptions,
)

from drake_softcto.solvers.evaluation import SolveResult, evaluate_solution

SOLVER_NAMES = ("ipopt", "snopt")

# IPOPT's SolverReturn (IpAlgTypes.hpp, 3.14 order: SUCCESS,
# MAXITER_EXCEEDED, CPUTIME_EXCEEDED, WALLTIME_EXCEEDED, STOP_AT_TINY_STEP,
# STOP_AT_ACCEPTABLE_POINT, LOCAL_INFEASIBILITY, USER_REQUESTED_STOP,
# FEASIBLE_POINT_FOUND, DIVERGING_ITERATES, ...) -> our statuses.
_IPOPT_STATUS = {0: "converged", 1: "max_iterations", 2: "time_limit",
                 3: "time_limit", 5: "converged", 6: "infeasible",
                 9: "diverged"}
_SNOPT_INFO = {1: "converged", 11: "infeasible", 12: "infeasible",
               13: "infeasible", 14: "infeasible", 15: "infeasible",
               16: "infeasible", 21: "diverged", 31: "max_iterations",
               32: "max_iterations", 34: "time_limit"}
_SNOPT_MESSAGES = {
    1: "optimality conditions satisfied",
    3: "requested accuracy could not be achieved",
    13: "nonlinear infeasibilities minimized",
    14: "infeasibilities minimized", 31: "iteration limit reached",
    32: "major iteration limit reached", 34: "time limit reached",
    41: "current point cannot be improved",
    42: "singular basis", 43: "cannot satisfy the general constraints",
    44: "ill-conditioned null-space basis"}


@dataclass
class TranscriptionOptions:
    """Settings of the transcription and its solvers (module docstring)."""

    knots_per_binding: int = 10
    max_iterations: int = 3000
    time_limit: float = 600.0
    optimality_tolerance: float = 1e-4
    feasibility_tolerance: float = 1e-5
    normalize_cost: bool = False
    ipopt_scaling: str = "none"
    #: Decision variables in the problem's units (``problem.
    #: variable_scale()``, when it has one): a change of variables done
    #: here, as Drake's IpoptSolver ignores ``SetVariableScaling``.
    variable_scaling: bool = True
    #: Further native options (name -> value), e.g. from a benchmark.
    ipopt_options: dict = field(default_factory=dict)
    snopt_options: dict = field(default_factory=dict)


@dataclass
class NLPResult(SolveResult):
    """What a transcription solve returned (the ADMMResult fields)."""

    max_constraint_violation: float
    violations: dict
    trace: dict = field(default_factory=dict)
    solver: str = ""
    #: The solver's own output file (IPOPT's at print level 5, SNOPT's
    #: print file): written beside the plan as ``<solver>.log``.
    log: str = ""


class _TimeCapReached(Exception):
    """Raised inside an evaluation when the solve's time cap has passed
    (SNOPT 7.4 in the wheel does not honour its own ``Time limit``)."""


class _Window:
    """Knots ``k0..k0+n``: its variables, bindings and shared cache.

    Variables ``z = [x[k0], ..., x[k0+n], u[k0], ..., u[k0+n-1]]``;
    constraint rows: the ``n`` defects, then the path constraints at knots
    ``k0+1..k0+n``.
    """

    def __init__(self, problem, k0: int, n: int, cost_scale: float = 1.0,
                 scale: tuple | None = None):
        self.problem, self.k0, self.n = problem, k0, n
        self.nx, self.nu = problem.nx, problem.nu
        self.n_x, self.n_u = (n + 1) * self.nx, n * self.nu
        self.cost_scale = cost_scale
        #: The variables' units ``z_natural = scale * z`` (ones if None).
        x_s, u_s = scale or (np.ones(self.nx), np.ones(self.nu))
        self.scale = np.concatenate([np.tile(x_s, n + 1), np.tile(u_s, n)])
        self.row_scale = 1.0 / np.concatenate([
            np.tile(x_s, n), np.ones(n * problem.path_constraint_bounds()[
                0].size)])
        self.deadline = math.inf
        self.failed_evaluations = 0
        self._key = None
        self._value = None
        self._outputs: dict = {}

    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Natural-unit ``(x, u)`` of the window's (scaled) variables."""
        z = z * self.scale
        x = z[:self.n_x].reshape(self.n + 1, self.nx)
        return x, z[self.n_x:].reshape(self.n, self.nu)

    def evaluate(self, z: np.ndarray) -> dict:
        key = z.tobytes()
        if key != self._key:
            if time.perf_counter() > self.deadline:
                raise _TimeCapReached
            x, u = self.split(z)
            try:
                self._value = self.problem.evaluate_block(x, u, self.k0)
            except getattr(self.problem, "evaluation_errors", ()):
                # The model is undefined there (e.g. the implicit contact
                # step has no solution): NaN tells IPOPT to cut its step.
                self.failed_evaluations += 1
                self._value = self._undefined()
            self._key = key
            self._outputs = {}
        return self._value

    def _undefined(self) -> dict:
        n, nx, nu = self.n, self.nx, self.nu
        m = self.problem.path_constraint_bounds()[0].size
        nan = np.nan
        return {"cost": nan, "cost_x": np.full((n + 1, nx), nan),
                "cost_u": np.full((n, nu), nan),
                "x_next": np.full((n, nx), nan),
                "F_x": np.full((n, nx, nx), nan),
                "F_u": np.full((n, nx, nu), nan),
                "g": np.full((n, m), nan), "g_x": np.full((n, m, nx), nan),
                "g_x_start": np.full((n, m, nx), nan),
                "g_u": np.full((n, m, nu), nan)}

    def cost(self, z):
        if z.dtype != object:
            e = self.evaluate(np.asarray(z, dtype=float))
            return e["cost"] / self.cost_scale
        e = self.evaluate(ExtractValue(z).reshape(-1))
        if "cost" not in self._outputs:
            gradient = np.concatenate([e["cost_x"].reshape(-1),
                                       e["cost_u"].reshape(-1)]) * self.scale
            self._outputs["cost"] = InitializeAutoDiff(
                np.array([e["cost"]]) / self.cost_scale,
                _chain(gradient[None, :] / self.cost_scale, z))[0, 0]
        return self._outputs["cost"]

    def constraints(self, z):
        autodiff = z.dtype == object
        values = (ExtractValue(z).reshape(-1) if autodiff
                  else np.asarray(z, dtype=float))
        e = self.evaluate(values)
        if not autodiff or "g" not in self._outputs:
            x = self.split(values)[0]
            g = np.concatenate([(e["x_next"] - x[1:]).reshape(-1),
                                e["g"].reshape(-1)]) * self.row_scale
            if not autodiff:
                return g
            J = self._jacobian(e) * self.row_scale[:, None] * self.scale
            self._outputs["g"] = InitializeAutoDiff(
                g, _chain(J, z)).reshape(-1)
        return self._outputs["g"]

    def _jacobian(self, e: dict) -> np.ndarray:
        n, nx, nu = self.n, self.nx, self.nu
        m = e["g"].shape[1]
        J = np.zeros((n * (nx + m), self.n_x + self.n_u))
        minus_eye = -np.eye(nx)
        for j in range(n):
            rows = slice(j * nx, (j + 1) * nx)
            J[rows, j * nx:(j + 1) * nx] = e["F_x"][j]
            J[rows, (j + 1) * nx:(j + 2) * nx] = minus_eye
            J[rows, self.n_x + j * nu:self.n_x + (j + 1) * nu] = e["F_u"][j]
            rows = slice(n * nx + j * m, n * nx + (j + 1) * m)
            J[rows, (j + 1) * nx:(j + 2) * nx] = e["g_x"][j]
            if "g_u" in e:  # rows that depend on the interval's start
                J[rows, j * nx:(j + 1) * nx] = e["g_x_start"][j]
                J[rows, self.n_x + j * nu:self.n_x + (j + 1) * nu] = (
                    e["g_u"][j])
        return J

    def sparsity(self, F_x_mask: np.ndarray, F_u_mask: np.ndarray,
                 g_x_mask: np.ndarray, g_x_start_mask: np.ndarray | None = None,
                 g_u_mask: np.ndarray | None = None
                 ) -> list[tuple[int, int]]:
        """Structural nonzeros of the constraint Jacobian (the optional
        masks: path rows on the interval's start state and input)."""
        n, nx, nu = self.n, self.nx, self.nu
        m = g_x_mask.shape[0]
        mask = np.zeros((n * (nx + m), self.n_x + self.n_u), dtype=bool)
        for j in range(n):
            rows = slice(j * nx, (j + 1) * nx)
            mask[rows, j * nx:(j + 1) * nx] = F_x_mask
            mask[rows, (j + 1) * nx:(j + 2) * nx] |= np.eye(nx, dtype=bool)
            mask[rows, self.n_x + j * nu:self.n_x + (j + 1) * nu] = F_u_mask
            rows = slice(n * nx + j * m, n * nx + (j + 1) * m)
            mask[rows, (j + 1) * nx:(j + 2) * nx] = g_x_mask
            if g_u_mask is not None:
                mask[rows, j * nx:(j + 1) * nx] |= g_x_start_mask
                mask[rows, self.n_x + j * nu:self.n_x + (j + 1) * nu] = (
                    g_u_mask)
        rows, cols = np.nonzero(mask)
        return [(int(r), int(c)) for r, c in zip(rows, cols, strict=True)]


def _chain(jacobian: np.ndarray, z: np.ndarray) -> np.ndarray:
    """``J dz/dvars``; Drake seeds bindings with the identity, skip it."""
    dz = ExtractGradient(z)
    if dz.shape[0] == dz.shape[1] and np.array_equal(
            dz, np.eye(dz.shape[0])):
        return jacobian
    return jacobian @ dz


class Transcription:
    """The ``MathematicalProgram`` of a problem (module docstring)."""

    def __init__(self, problem, options: TranscriptionOptions | None = None,
                 cost_scale: float = 1.0):
        if not (cost_scale > 0.0 and math.isfinite(cost_scale)):
            raise ValueError(f"cost_scale must be > 0 (got {cost_scale})")
        self.problem = problem
        self.options = options or TranscriptionOptions()
        b = int(self.options.knots_per_binding)
        if b < 1:
            raise ValueError("knots_per_binding must be >= 1 (got "
                             f"{self.options.knots_per_binding})")
        N, nx, nu = problem.horizon, problem.nx, problem.nu
        prog = MathematicalProgram()
        self.prog = prog
        self.x = prog.NewContinuousVariables(N + 1, nx, "x")
        self.u = prog.NewContinuousVariables(N, nu, "u")
        self.x_scale, self.u_scale = np.ones(nx), np.ones(nu)
        if self.options.variable_scaling and hasattr(problem,
                                                     "variable_scale"):
            self.x_scale, self.u_scale = (np.asarray(a, dtype=float) for a
                                          in problem.variable_scale())
        x_lower, x_upper, u_lower, u_upper = problem.variable_bounds()
        prog.AddBoundingBoxConstraint(
            (x_lower / self.x_scale).reshape(-1),
            (x_upper / self.x_scale).reshape(-1), self.x.reshape(-1))
        prog.AddBoundingBoxConstraint(
            (u_lower / self.u_scale).reshape(-1),
            (u_upper / self.u_scale).reshape(-1), self.u.reshape(-1))
        g_lower, g_upper = problem.path_constraint_bounds()
        masks = problem.jacobian_structure()
        self.cost_scale = float(cost_scale)
        self.windows = []
        for k0 in range(0, N, b):
            n = min(b, N - k0)
            window = _Window(problem, k0, n, self.cost_scale,
                             (self.x_scale, self.u_scale))
            variables = np.concatenate([self.x[k0:k0 + n + 1].reshape(-1),
                                        self.u[k0:k0 + n].reshape(-1)])
            cost = prog.AddCost(window.cost, variables)
            cost.evaluator().set_description(f"cost {k0}-{k0 + n}")
            zeros = np.zeros(n * nx)
            binding = prog.AddConstraint(
                window.constraints,
                np.concatenate([zeros, np.tile(g_lower, n)]),
                np.concatenate([zeros, np.tile(g_upper, n)]), variables,
                description=f"dynamics and path {k0}-{k0 + n}")
            binding.evaluator().SetGradientSparsityPattern(
                window.sparsity(*masks))
            self.windows.append(window)

    @property
    def num_variables(self) -> int:
        return self.prog.num_vars()

    def initial_guess(self, x_init: np.ndarray, u_init: np.ndarray
                      ) -> np.ndarray:
        guess = np.zeros(self.prog.num_vars())
        guess[self.prog.FindDecisionVariableIndices(self.x.reshape(-1))] = (
            np.asarray(x_init, dtype=float) / self.x_scale).reshape(-1)
        guess[self.prog.FindDecisionVariableIndices(self.u.reshape(-1))] = (
            np.asarray(u_init, dtype=float) / self.u_scale).reshape(-1)
        return guess

    def natural(self, x: np.ndarray, u: np.ndarray) -> tuple:
        """Natural-unit ``(x, u)`` of the program's variable values."""
        return x * self.x_scale, u * self.u_scale


def _solver_options(name: str, o: TranscriptionOptions, n_vars: int,
                    log: Path) -> tuple:
    options = SolverOptions()
    if name == "ipopt":
        solver = IpoptSolver()
        sid = solver.solver_id()
        for key, value in (("mu_strategy", "adaptive"),
                           ("nlp_scaling_method", o.ipopt_scaling),
                           ("tol", o.optimality_tolerance),
                           ("constr_viol_tol", o.feasibility_tolerance),
                           ("max_iter", int(o.max_iterations)),
                           ("max_wall_time", float(o.time_limit)),
                           ("print_level", 0), ("file_print_level", 5),
                           ("output_file", str(log)),
                           *o.ipopt_options.items()):
            options.SetOption(sid, key, value)
    else:
        solver = SnoptSolver()
        sid = solver.solver_id()
        options.SetOption(CommonSolverOption.kPrintFileName, str(log))
        for key, value in (
                ("Major optimality tolerance", o.optimality_tolerance),
                ("Major feasibility tolerance", o.feasibility_tolerance),
                ("Major iterations limit", int(o.max_iterations)),
                ("Iterations limit", int(1e7)),
                ("Superbasics limit", int(n_vars + 1)),
                ("Time limit", float(o.time_limit)),
                ("Major print level", 1), *o.snopt_options.items()):
            options.SetOption(sid, key, value)
    if not solver.available() or not solver.enabled():
        raise RuntimeError(f"{name} is not available in this Drake build")
    return solver, options


_FLOAT = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eEdD][-+]?\d+)?"


def _ipopt_trace(text: str) -> dict:
    """The iteration table of IPOPT's output file, with each row's
    line-search trials (its last column)."""
    trace = {"cost": [], "primal_residual": [], "dual_residual": [],
             "line_search_trials": []}
    row = re.compile(rf"^\s*(\d+)r?\s+({_FLOAT})\s+({_FLOAT})\s+"
                     rf"({_FLOAT})\s+.*\s(\d+)\s*$")
    for line in text.splitlines():
        match = row.match(line)
        if match:
            trace["cost"].append(float(match.group(2)))
            trace["primal_residual"].append(float(match.group(3)))
            trace["dual_residual"].append(float(match.group(4)))
            trace["line_search_trials"].append(int(match.group(5)))
    return trace


def iteration_times(evaluation_times: list, weights: list) -> list:
    """Wall time of each iteration row from the times of the solver's
    cost evaluations (Drake calls the visualization callback at every
    evaluation, several per iteration): row ``k`` is placed at the
    evaluation whose index is the share ``sum(w[:k+1]) / sum(w)`` of all,
    ``w`` the rows' line-search trials (IPOPT) or ones (SNOPT, whose
    table does not count them). The last row is the last evaluation, so
    the time axis spans the whole solve; in between it is an estimate."""
    n = len(weights)
    if n == 0 or not evaluation_times:
        return []
    w = np.maximum(np.asarray(weights, dtype=float), 1.0)
    share = np.cumsum(w) / np.sum(w)
    index = np.rint(share * (len(evaluation_times) - 1)).astype(int)
    return [float(evaluation_times[i]) for i in index]


def _snopt_trace(text: str) -> tuple[dict, int]:
    """The major-iteration table of SNOPT's print file, and its count."""
    trace = {"cost": [], "primal_residual": [], "dual_residual": []}
    major = 0
    in_table = False
    for line in text.splitlines():
        if "Itns Major Minors" in line:
            in_table = True
            continue
        if in_table:
            parts = line.replace("(", " ").replace(")", " ").split()
            if len(parts) >= 7 and parts[0].isdigit() and parts[1].isdigit():
                floats = [p for p in parts[3:] if re.fullmatch(_FLOAT, p)]
                if len(floats) >= 4:
                    # Step (absent on the first row), nCon, Feasible,
                    # Optimal, MeritFunction.
                    off = 1 if len(floats) >= 5 else 0
                    trace["primal_residual"].append(float(floats[off + 1]))
                    trace["dual_residual"].append(float(floats[off + 2]))
                    trace["cost"].append(float(floats[off + 3]))
                    major = int(parts[1])
    match = re.search(r"No\. of major iterations\s+(\d+)", text)
    if match:
        major = int(match.group(1))
    return trace, major


def _status(name: str, result) -> tuple[str, str]:
    details = result.get_solver_details()
    if name == "ipopt":
        code = int(details.status)
        return (_IPOPT_STATUS.get(code, "numerical_failure"),
                f"IPOPT: {details.ConvertStatusToString()}")
    info = int(details.info)
    return (_SNOPT_INFO.get(info, "numerical_failure"),
            f"SNOPT info {info}: "
            f"{_SNOPT_MESSAGES.get(info, 'see the SNOPT manual')}")


def solve_with_mathematical_program(
        problem, solver: str, x_init: np.ndarray, u_init: np.ndarray,
        callback: Callable | None = None,
        options: TranscriptionOptions | None = None,
        on_iterate: Callable | None = None) -> NLPResult:
    """Transcribe ``problem`` and solve it with IPOPT or SNOPT.

    ``(x_init, u_init)`` is the initial guess (every solver of a
    comparison gets the same). ``callback(iteration, cost, violation,
    elapsed)``, if given, is called at each IPOPT iteration and about
    every 2 s of a SNOPT solve (Drake calls SNOPT's callbacks per function
    evaluation) with the iterate's cost and coupling violation.
    ``on_iterate(elapsed, x, u)``, if given, sees every point Drake
    reports (IPOPT: each iteration; SNOPT: each function evaluation,
    trial points of its line search included) and the returned one.
    """
    if solver not in SOLVER_NAMES:
        raise ValueError(f"solver must be one of {', '.join(SOLVER_NAMES)} "
                         f"(got {solver!r})")
    o = options or TranscriptionOptions()
    cost_scale = 1.0
    if o.normalize_cost:
        initial_cost = float(problem.calc(np.asarray(x_init, dtype=float),
                                          np.asarray(u_init, dtype=float))[0])
        if math.isfinite(initial_cost) and initial_cost != 0.0:
            cost_scale = abs(initial_cost)
    transcription = Transcription(problem, o, cost_scale)
    prog = transcription.prog
    start = time.perf_counter()
    times: list[float] = []
    last_report = [-math.inf]
    n_x = transcription.x.size

    def split(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return transcription.natural(z[:n_x].reshape(transcription.x.shape),
                                     z[n_x:].reshape(transcription.u.shape))

    def report(z: np.ndarray) -> None:
        now = time.perf_counter() - start
        times.append(now)
        if callback is None:
            return
        if solver == "snopt" and now - last_report[0] < 2.0:
            return
        last_report[0] = now
        x, u = split(z)
        cost, c = problem.calc(x, u)
        violation = (problem.path_constraint_violation(x, c)
                     if hasattr(problem, "path_constraint_violation")
                     else float("nan"))
        callback(len(times), float(cost), violation, now)

    latest = {"z": None}

    def remember(z: np.ndarray) -> None:
        latest["z"] = np.array(z)
        report(z)
        if on_iterate is not None:
            on_iterate(time.perf_counter() - start, *split(latest["z"]))

    prog.AddVisualizationCallback(
        remember, np.concatenate([transcription.x.reshape(-1),
                                  transcription.u.reshape(-1)]))
    for window in transcription.windows:  # a little after IPOPT's own cap
        window.deadline = start + o.time_limit + 1.0
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / f"{solver}.out"
        nlp_solver, solver_options = _solver_options(
            solver, o, prog.num_vars(), log)
        guess = transcription.initial_guess(x_init, u_init)
        failure = None
        try:
            result = nlp_solver.Solve(prog, guess, solver_options)
        except _TimeCapReached:
            result = None
        except RuntimeError as error:  # raised through the solver
            result = None
            if "_TimeCapReached" not in str(error):
                failure = str(error).strip().splitlines()[0]
        solve_time = time.perf_counter() - start
        text = log.read_text(errors="replace") if log.exists() else ""
    failed = sum(w.failed_evaluations for w in transcription.windows)
    if result is None:
        status = "time_limit" if failure is None else "numerical_failure"
        message = (f"{solver}: stopped at the {o.time_limit:g} s cap; the "
                   "last iterate is returned" if failure is None else
                   f"{solver} failed ({failure}); the last iterate is "
                   "returned")
        x, u = split(latest["z"] if latest["z"] is not None else guess)
    else:
        status, message = _status(solver, result)
        x, u = transcription.natural(
            np.asarray(result.GetSolution(transcription.x), dtype=float),
            np.asarray(result.GetSolution(transcription.u), dtype=float))
    if solver == "ipopt":
        trace = _ipopt_trace(text)
        iterations = max(len(trace["cost"]) - 1, 0)
    else:
        trace, iterations = _snopt_trace(text)
    if on_iterate is not None:
        on_iterate(solve_time, x, u)
    quality = evaluate_solution(problem, x, u)
    primal = trace["primal_residual"][-1] if trace["primal_residual"] else (
        quality.max_constraint_violation)
    dual = trace["dual_residual"][-1] if trace["dual_residual"] else (
        float("nan"))
    trace["time"] = iteration_times(times, trace.get(
        "line_search_trials", [1] * len(trace["cost"])))
    trace["time_source"] = ("cost evaluations spread over the iteration "
                            "rows (an estimate between the first and the "
                            "last)")
    if failed:
        message += (f"; {failed} evaluation(s) where the model is undefined"
                    " were returned as NaN")
    return NLPResult(x, u, status, message, iterations, solve_time,
                     quality.cost, float(primal), float(dual),
                     quality.max_constraint_violation, quality.violations,
                     trace, solver, text)
