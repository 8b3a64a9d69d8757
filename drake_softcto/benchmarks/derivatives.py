"""Benchmark of the models' linearizations (a script, not a test).

Measures, in one run on one trajectory:

* ``models.{paper, welded, welded_pinocchio, welded_compiled}``: per
  knot, ``linearize_us_per_knot``, ``step_us_per_knot`` (float steps
  from the trajectory's states; the Pinocchio backends' linearization
  timed after them, as DDP linearizes what it rolled out and reads the
  steps' cached terms, and without them, ``linearize_cold_us_per_knot``)
  and ``backward_us_per_knot`` (one DDP
  backward pass on the model's sizes, compiled or Python as ``backend``
  says) of the paper's 29-state model and of the welded 17-state model
  (:mod:`drake_softcto.welded.dynamics`) with each backend: Drake
  AutoDiffXd, Pinocchio with numpy, Pinocchio with the compiled core
  (:mod:`drake_softcto.welded.compiled`, also
  ``rollout_us_per_knot``), on the same arm states, forces and torques;
* ``solve.{paper,welded}``: the circle (N = 100, default config and
  guess) planned with each model in the same run: time, iterations,
  tracking errors, and the welded plan's distance from the paper's
  (tip path and normal force);

* ``linearize_us_per_knot``: wall time of
  :meth:`~drake_softcto.paper.dynamics.DiscreteDynamics.linearize` on a
  trajectory of ``knots`` knots divided by ``knots``, median of
  ``repeats`` calls (arm derivatives on ``workers`` processes);
* ``naive_autodiff_us_per_knot``: the same Jacobians by plain AutoDiffXd
  through the dynamics diagram, all 42 variables seeded, same integrator
  (:meth:`~..DiscreteDynamics.linearize_naive`);
* their ratio, the float step, and a profile of the fast path: the arm's
  AutoDiffXd inverse-dynamics pass, its float pass and kinematics, the
  BatchDual tool block and the assembly, each timed separately inline.

The trajectory is a tool-down circle of 5 cm radius on the pad at the
default force: IK at every knot, consistent tool states and quasi-static
inputs.
"""

from __future__ import annotations

import statistics
import time
from types import SimpleNamespace

import numpy as np

from drake_softcto.contact import hertz
from drake_softcto.contact.material import MaterialParameters
from drake_softcto.paper import layout as L
from drake_softcto.paper.dynamics import DiscreteDynamics
from drake_softcto.robot.kinematics import consistent_state, solve_tip_ik
from drake_softcto.robot.models import (
    PadParameters,
    make_arm_plant,
    make_welded_plant,
)
from drake_softcto.robot.tool import ToolParameters
from drake_softcto.solvers.ddp import DDPOptions, DDPSolver, QuadraticModel
from drake_softcto.welded.dynamics import WeldedDynamics


def circle_trajectory(dynamics: DiscreteDynamics, knots: int,
                      normal_force: float = 5.0, radius: float = 0.05,
                      pad: PadParameters | None = None):
    """A consistent tool-down circle and its quasi-static inputs."""
    pad = pad or PadParameters()
    robot = dynamics.robot
    material = dynamics.contact
    depth = hertz.indentation_depth(
        normal_force, material.normal_model.reduced_modulus, material.radius)
    t = np.linspace(0.0, 1.0, knots + 1)
    angle = 2 * np.pi * (3 * t**2 - 2 * t**3)  # smooth start and stop
    centre = np.array([pad.center_xy[0], pad.center_xy[1]])
    tips = np.column_stack([centre[0] + radius * np.cos(angle),
                            centre[1] + radius * np.sin(angle),
                            np.full_like(t, pad.surface_height - depth)])
    q = np.zeros((knots + 1, 7))
    seed = None
    context = robot.plant.CreateDefaultContext()
    for i, p in enumerate(tips):
        q[i] = seed = solve_tip_ik(robot, p, q_seed=seed, context=context)
    qdot = np.gradient(q, dynamics.dt, axis=0)
    x = np.array([consistent_state(robot, dynamics.contact, q[i], qdot[i],
                                   normal_force, 1.0 / radius,
                                   context=context)
                  for i in range(knots + 1)])
    u = np.array([dynamics.quasi_static_input(x[i], i)
                  for i in range(knots)])
    return x, u


def _median_time(function, repeats: int, before=None) -> float:
    """The median wall time of ``repeats`` calls of ``function``
    (``before`` called untimed ahead of each)."""
    times = []
    for _ in range(repeats):
        if before is not None:
            before()
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def run(knots: int = 200, repeats: int = 5, naive_repeats: int = 3,
        workers: int = 2, dt: float = 0.02) -> dict:
    """Run the benchmark and return the ``derivatives`` section."""
    tool = ToolParameters()
    contact = MaterialParameters().contact_parameters(tool.radius,
                                                      tool.mass)
    dynamics = DiscreteDynamics(make_arm_plant(tool), contact, dt, knots,
                                kappa=np.full(knots, 20.0), workers=workers)
    inline = DiscreteDynamics(make_arm_plant(tool), contact, dt, knots,
                              kappa=np.full(knots, 20.0), workers=1)
    try:
        x, u = circle_trajectory(dynamics, knots)
        dynamics.linearize(x, u)  # start the workers, warm caches
        fast = _median_time(lambda: dynamics.linearize(x, u), repeats)
        single = _median_time(lambda: inline.linearize(x, u), repeats)
        naive = _median_time(lambda: dynamics.linearize_naive(x, u),
                             naive_repeats)
        arm = inline.arm
        a = _median_time(lambda: arm.linearize(
            range(knots + 1), x[:, L.Q], x[:, L.V],
            np.vstack([u[:, L.W_U], np.zeros((1, 6))]),
            np.vstack([u[:, L.TAU_U], np.zeros((1, 7))])), repeats)
        float_pass = _median_time(lambda: [
            arm.accelerations(i, x[i, L.Q], x[i, L.V], u[i, L.W_U],
                              u[i, L.TAU_U]) for i in range(knots)], repeats)
        tool_block = _median_time(lambda: inline._tool_jacobians(
            x[:knots, L.TOOL], u[:, L.W_U]), repeats)
        # Steps from the reference states (an open-loop rollout of the
        # unstable free tool would leave the reference).
        steps = _median_time(lambda: [inline.step(x[i], u[i], i)
                                      for i in range(knots)], repeats)
        welded = WeldedDynamics(make_welded_plant(tool), contact, dt, knots,
                                kappa=np.full(knots, 20.0))
        xw = np.hstack([x[:, L.Q], x[:, L.V], x[:, L.F]])
        uw = u[:, L.TAU_U]
        welded.linearize(xw, uw)
        welded_lin = _median_time(lambda: welded.linearize(xw, uw), repeats)
        welded_steps = _median_time(lambda: [welded.step(xw[i], uw[i], i)
                                             for i in range(knots)],
                                    repeats)
        backends = {}
        if pinocchio_available():
            from drake_softcto.welded.arm_pinocchio import (
                PinocchioWeldedArm,
            )
            from drake_softcto.welded.compiled import (
                CompiledWeldedDynamics,
            )

            variants = {
                "pinocchio": WeldedDynamics(
                    welded.robot, contact, dt, knots,
                    kappa=np.full(knots, 20.0),
                    arm=PinocchioWeldedArm(welded.robot)),
                "compiled": CompiledWeldedDynamics(
                    welded.robot, contact, dt, knots,
                    kappa=np.full(knots, 20.0))}
            for name, model in variants.items():
                model.linearize(xw, uw)  # compile, warm caches
                # The steps first: as in DDP, where a linearization
                # follows the rollout that made its trajectory, the
                # linearization reads their cached terms; the cold
                # figure forgets them before each call.
                step_time = _median_time(lambda m=model: [
                    m.step(xw[i], uw[i], i) for i in range(knots)],
                    repeats)
                backends[name] = (
                    _median_time(lambda m=model: m.linearize(xw, uw),
                                 repeats),
                    step_time,
                    _median_time(lambda m=model: m.linearize(xw, uw),
                                 repeats, before=model.forget_steps))
            compiled = variants["compiled"]
            rollout = _median_time(lambda: compiled.rollout(xw[0], uw),
                                   repeats)
        welded_model = _quadratic_model(welded.linearize(xw, uw))
        backward = {kind: _backward_times(model, repeats) for kind, model in
                    (("welded", welded_model),
                     ("paper", _paper_sized_model(knots)))}
    finally:
        dynamics.close()
        inline.close()
    per = 1e6 / knots
    # The process pool only pays on a machine with cores to spare: the
    # figure compared is the faster of the two, and says which it is.
    best = min(fast, single)
    best_of = f"{workers} processes" if fast <= single else "1 process"
    models = {
        "paper": {"linearize_us_per_knot": best * per,
                  "linearize_best_of": best_of,
                  "linearize_single_process_us_per_knot": single * per,
                  "step_us_per_knot": steps * per,
                  "backward_us_per_knot": backward["paper"][1] * per,
                  "backward_python_us_per_knot": backward["paper"][0] * per,
                  "backend": f"drake_autodiff, {workers} processes; "
                             "compiled backward pass"},
        "welded": {"linearize_us_per_knot": welded_lin * per,
                   "step_us_per_knot": welded_steps * per,
                   "backward_us_per_knot": backward["welded"][0] * per,
                   "backend": "drake_autodiff, 1 process; Python backward "
                              "pass"},
    }
    labels = {"pinocchio": "pinocchio + numpy, 1 process; Python backward "
                           "pass",
              "compiled": "pinocchio + numba, 1 process; compiled backward "
                          "pass"}
    for name, (lin_time, step_time, cold_time) in backends.items():
        models[f"welded_{name}"] = {
            "linearize_us_per_knot": lin_time * per,
            "linearize_cold_us_per_knot": cold_time * per,
            "step_us_per_knot": step_time * per,
            "backward_us_per_knot": backward["welded"][
                int(name == "compiled")] * per,
            "backend": labels[name]}
    if "compiled" in backends:
        models["welded_compiled"]["rollout_us_per_knot"] = rollout * per
    for kind in [k for k in models if k != "paper"]:
        models[f"{kind}_vs_paper_linearize_speedup"] = (
            models["paper"]["linearize_us_per_knot"]
            / models[kind]["linearize_us_per_knot"])
    models["welded_vs_paper_single_process_speedup"] = single / welded_lin
    return {
        "knots": knots,
        "dt_s": dt,
        "workers": workers,
        "linearize_us_per_knot": fast * per,
        "linearize_single_process_us_per_knot": single * per,
        "naive_autodiff_us_per_knot": naive * per,
        "linearize_speedup_vs_naive": naive / best,
        "linearize_best_of": best_of,
        "step_us_per_knot": steps * per,
        "profile_us_per_knot_single_process": {
            "arm_total": a * per,
            "arm_float_pass": float_pass * per,
            "arm_autodiff_and_kinematics": (a - float_pass) * per,
            "tool_block_batch_dual": tool_block * per,
            # The parts are timed apart: their sum can exceed the whole
            # by the timing noise, and then no remainder is claimed.
            "assembly_and_other": ((single - a - tool_block) * per
                                   if single >= a + tool_block else None),
            "parts_exceed_whole_by": (max(a + tool_block - single, 0.0)
                                      * per),
        },
        "models": models,
        "targets": {"linearize_us_per_knot_max": 300.0,
                    "linearize_speedup_vs_naive_min": 3.0},
    }


def _quadratic_model(lin) -> QuadraticModel:
    """A DDP local model with the welded linearization's dynamics and a
    positive definite cost (the backward pass's work does not depend on
    the cost's values)."""
    n, nx, nu = lin.F_u.shape
    rng = np.random.default_rng(0)
    A = rng.standard_normal((n + 1, nx, nx))
    B = rng.standard_normal((n, nu, nu))
    return QuadraticModel(
        lin.F_x, lin.F_u, rng.standard_normal((n + 1, nx)),
        rng.standard_normal((n, nu)),
        A @ np.transpose(A, (0, 2, 1)) + np.eye(nx),
        B @ np.transpose(B, (0, 2, 1)) + np.eye(nu),
        0.01 * rng.standard_normal((n, nu, nx)))


def _paper_sized_model(knots: int) -> QuadraticModel:
    """A stable random model of the paper's sizes (29 states, 13
    inputs)."""
    rng = np.random.default_rng(1)
    F_x = np.eye(L.NX) + 0.01 * rng.standard_normal((knots, L.NX, L.NX))
    F_u = 0.1 * rng.standard_normal((knots, L.NX, L.NU))
    return _quadratic_model(SimpleNamespace(F_x=F_x, F_u=F_u))


def _backward_times(model: QuadraticModel, repeats: int
                    ) -> tuple[float, float]:
    """``(python, compiled)`` median times of one DDP backward pass."""
    out = []
    nx, nu = model.F_u.shape[1:]
    problem = SimpleNamespace(nx=nx, nu=nu)
    for compiled in (False, True):
        solver = DDPSolver(problem, DDPOptions(compiled_backward=compiled))
        solver.backward_pass(model)  # compile
        out.append(_median_time(lambda s=solver: s.backward_pass(model),
                                max(repeats, 5)))
    return out[0], out[1]


def pinocchio_available() -> bool:
    try:
        import pinocchio  # noqa: F401
    except ImportError:
        return False
    return True


#: The model variants of :func:`solve_both_models`: (kind, derivatives).
MODEL_VARIANTS = {"paper": ("paper", "drake_autodiff"),
                  "welded": ("welded", "drake_autodiff"),
                  "welded_pinocchio": ("welded", "pinocchio"),
                  "welded_compiled": ("welded", "compiled")}


def solve_both_models(task: str = "circle", horizon: int = 100,
                      progress=None) -> dict:
    """Plan ``task`` with each model (default config and guess) in this
    run; the welded plans' distance from the paper's plan."""
    from drake_softcto.planning import plan
    from drake_softcto.problem.config import load_config

    out, plans = {}, {}
    variants = [v for v in MODEL_VARIANTS
                if not v.startswith("welded_") or pinocchio_available()]
    for variant in variants:
        kind, backend = MODEL_VARIANTS[variant]
        if progress:
            progress(f"solving the {task} (N = {horizon}) with the {kind} "
                     f"model ({backend})")
        result = plan(load_config(text=(
            f"task: {{path: {task}}}\nsolver: {{horizon: {horizon}}}\n"
            f"model: {{kind: {kind}, derivatives: {backend}}}\n")))
        plans[variant] = result
        out[variant] = {"status": result.status,
                     "time_s": result.solve_time,
                     "iterations": result.iterations,
                     "cost": result.cost,
                     "normal_force_rmse_N": result.metrics[
                         "normal_force_rmse_N"],
                     "path_rmse_mm": 1e3 * result.metrics["path_rmse_m"],
                     "max_constraint_violation":
                         result.max_constraint_violation}
    a = plans["paper"].x_trj
    for variant in variants[1:]:
        b = plans[variant].x_trj
        out[f"{variant}_vs_paper"] = {
            "speedup": out["paper"]["time_s"] / out[variant]["time_s"],
            "tip_path_difference_max_mm": 1e3 * float(np.max(
                np.linalg.norm(a[:, L.P_E] - b[:, L.P_E], axis=1))),
            "normal_force_difference_max_N": float(np.max(np.abs(
                a[:, L.F][:, 2] - b[:, L.F][:, 2]))),
        }
    return out


def format_table(section: dict) -> str:
    lines = [
        f"linearization of a {section['knots']}-knot trajectory "
        f"(dt = {section['dt_s']} s), per knot:",
        f"  fast ({section['workers']} processes): "
        f"{section['linearize_us_per_knot']:8.1f} us",
        f"  fast (1 process):  "
        f"{section['linearize_single_process_us_per_knot']:8.1f} us",
        f"  naive AutoDiffXd:  "
        f"{section['naive_autodiff_us_per_knot']:8.1f} us",
        f"  speedup vs naive:  {section['linearize_speedup_vs_naive']:8.1f}x"
        f" (the faster of the two: "
        f"{section.get('linearize_best_of', 'pool')})",
        f"  float step:        {section['step_us_per_knot']:8.1f} us",
        "  profile (1 process):",
    ]
    profile = section["profile_us_per_knot_single_process"]
    for name, value in profile.items():
        if name == "parts_exceed_whole_by":
            continue
        lines.append(f"    {name:30s} " + (
            f"{value:8.1f} us" if value is not None else
            f"     n/a (the parts, timed apart, exceed the whole by "
            f"{profile.get('parts_exceed_whole_by', 0.0):.1f} us)"))
    models, solve = section.get("models"), section.get("solve")
    per_model = []
    if models:
        lines.append("  models (same trajectory, per knot):")
        per_model.append((models, "    {kind:16s} linearize "
                          "{linearize_us_per_knot:8.1f} us, step "
                          "{step_us_per_knot:7.1f} us, backward "
                          "{backward_us_per_knot:6.1f} us ({backend})"))
    if solve:
        per_model.append((solve, "  solve {kind:16s}: {status}, "
                          "{iterations} iterations, {time_s:.2f} s, F RMSE "
                          "{normal_force_rmse_N:.2e} N, path RMSE "
                          "{path_rmse_mm:.3f} mm"))
    for data, row in per_model:
        lines += [row.format(kind=kind, **data[kind])
                  for kind in MODEL_VARIANTS if kind in data]
    for kind in [k for k in MODEL_VARIANTS if k != "paper"]:
        if models and "linearize_cold_us_per_knot" in models.get(kind, {}):
            lines.append(
                f"  {kind} linearization without cached steps: "
                f"{models[kind]['linearize_cold_us_per_knot']:.1f} us")
        if models and kind in models:
            lines.append(
                f"  {kind} vs paper linearization: "
                f"{models[f'{kind}_vs_paper_linearize_speedup']:.2f}x")
        if solve and kind in solve:
            d = solve[f"{kind}_vs_paper"]
            lines.append(
                f"  {kind} vs paper solve: {d['speedup']:.2f}x; plans "
                f"differ by <= {d['tip_path_difference_max_mm']:.3f} mm, "
                f"<= {d['normal_force_difference_max_N']:.2e} N")
    return "\n".join(lines)
