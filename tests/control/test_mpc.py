"""Receding-horizon MPC: the planner on its own model and in the
station."""

import numpy as np
import pytest

from drake_softcto.control.evaluation import run_mpc, world_config
from drake_softcto.control.mpc import (
    MpcController,
    MpcPlan,
    RecedingHorizonPlanner,
)
from drake_softcto.problem.config import ConfigError, load_config

LINE = ("task: {path: line, duration: 1.0}\n"
        "model: {kind: welded, derivatives: pinocchio}\n")


@pytest.fixture(scope="module")
def config():
    return load_config(text=LINE)


def test_planner_closes_the_loop_on_its_own_model(config):
    """Measurements taken from the planner's own model: the force stays
    on its reference and every update starts at the measurement."""
    planner = RecedingHorizonPlanner(config)
    x = planner.full.x0.copy()
    t = 0.0
    planner.plan_at(t, x[:7], x[7:14], x[14:], converge=True)
    for _ in range(10):
        plan = planner.plan_at(t, x[:7], x[7:14], x[14:])
        assert np.allclose(plan.model_x[0], x)
        assert plan.K.shape == (config.mpc.horizon, 7, 17)
        assert np.any(plan.K != 0.0)
        x = planner.window.dynamics.step(x, plan.model_u[0], 0)
        t += planner.dt
        assert abs(x[16] - config.task.desired_normal_force) < 0.05
    # The paper's layout, on demand: the same joints, the torques as
    # tau_u.
    assert plan.x.shape == (config.mpc.horizon + 1, 29)
    np.testing.assert_array_equal(plan.x[:, :14], plan.model_x[:, :14])
    np.testing.assert_array_equal(plan.u[:, 6:], plan.model_u)


def test_mpc_in_the_station_tracks_force_through_a_mismatch(config):
    world = world_config(config, "pad: {hydroelastic_modulus: 1.4e5, "
                                 "surface_height: 0.1015}\n")
    rollout, controller = run_mpc(config, world)
    m = rollout.during_plan()
    F = rollout.F_W[m, 2]
    assert np.sqrt(np.mean((F - 5.0) ** 2)) < 0.5
    record = controller.record
    assert len(record.times) > 0
    # Honest timing: each plan is applied after its compute time.
    for (apply_at, plan), s in zip(controller.plans[1:], record.times,
                                   strict=True):
        assert apply_at >= s + max(controller.period, plan.compute_s) - 1e-9
    assert record.overruns == sum(c > controller.period
                                  for c in record.compute_s)


def test_mpc_needs_the_welded_model():
    with pytest.raises(ValueError, match="model.kind: welded"):
        RecedingHorizonPlanner(load_config(
            text="task: {path: line}\nmodel: {kind: paper}\n"))
    config = load_config(text=LINE)
    assert isinstance(MpcController(RecedingHorizonPlanner(config), 0.5,
                                    1.0).first_plan.status, str)


def test_duals_carried_to_the_next_update_times():
    """The splitting moves with the horizon: at the same knot times it is
    unchanged, one knot later it is :meth:`ADMMDuals.shifted`, half a
    knot later the average of the two, the penalties kept."""
    from drake_softcto.solvers.admm import ADMMDuals

    rng = np.random.default_rng(3)
    n = 6
    times = 0.04 * np.arange(n + 1)
    d = ADMMDuals(rng.standard_normal((n + 1, 4)), rng.standard_normal(
        (n, 2)), rng.standard_normal((n + 1, 3)), np.array([0.1, 0.3]),
        0.02, rng.standard_normal((n + 1, 4)), rng.standard_normal((n, 2)),
        rng.standard_normal((n + 1, 3)))
    same = d.at_times(times, times)
    one = d.at_times(times, times + 0.04)
    half = d.at_times(times, times + 0.02)
    for name in ("w_x", "w_u", "y", "z_x", "z_u", "c_hat"):
        a = getattr(d, name)
        np.testing.assert_allclose(getattr(same, name), a, atol=1e-15)
        np.testing.assert_allclose(getattr(one, name),
                                   getattr(d.shifted(1), name), atol=1e-15)
        expected = 0.5 * (a + getattr(d.shifted(1), name))
        np.testing.assert_allclose(getattr(half, name), expected,
                                   atol=1e-12)
    np.testing.assert_array_equal(half.rho, d.rho)
    assert half.rho_c == d.rho_c


def test_planner_carries_its_splitting_unless_told_not_to(config):
    """Each update starts from the last one's splitting (nonzero duals
    on a capped profile), or from zero duals with ``mpc.carry_duals:
    false``."""
    import dataclasses

    from drake_softcto.solvers import admm

    capped = load_config(text=LINE + "task: {path: line, duration: 1.0, "
                         "force_profile: sine, force_amplitude: 1.0, "
                         "max_normal_force: 5.5}\n")
    seen = []
    original = admm.ADMMSolver.solve

    def solve(self, *args, duals=None, **kwargs):
        seen.append(duals)
        return original(self, *args, duals=duals, **kwargs)

    for carry in (True, False):
        seen.clear()
        cfg = dataclasses.replace(capped, mpc=dataclasses.replace(
            capped.mpc, carry_duals=carry))
        planner = RecedingHorizonPlanner(cfg)
        x = planner.full.x0.copy()
        admm.ADMMSolver.solve = solve
        try:
            planner.plan_at(0.0, x[:7], x[7:14], x[14:], converge=True)
            for k in range(1, 4):
                planner.plan_at(0.02 * k, x[:7], x[7:14], x[14:])
        finally:
            admm.ADMMSolver.solve = original
        assert seen[0] is None
        if carry:
            assert all(d is not None for d in seen[1:])
            assert np.any(seen[-1].y != 0.0)
        else:
            assert all(d is None for d in seen)


def test_delay_prediction_steps_the_model_under_the_plan_in_force(config):
    """The state a plan will start from: a whole step of the planner's
    model under the command of the plan in force, half a step its
    linear interpolation, no time the measurement itself."""
    planner = RecedingHorizonPlanner(config)
    controller = MpcController(planner, settle_time=0.5, duration=1.0)
    x = planner.full.x0 + 1e-3
    s = 0.6
    plan = controller._active(s)
    u = controller._command(plan, s, x)
    full = planner.window.dynamics.step(x, u, 0)
    np.testing.assert_allclose(controller._predict(s, x, planner.dt), full,
                               atol=1e-12)
    np.testing.assert_allclose(controller._predict(s, x, 0.5 * planner.dt),
                               0.5 * (x + full), atol=1e-12)
    np.testing.assert_array_equal(controller._predict(s, x, 0.0), x)


def test_a_fixed_plan_is_executed_with_its_gains_and_never_replanned(
        config):
    """``plan_gains``: the controller's law on one plan (its torques and
    gains, first-order hold of its states), no update ever."""
    from drake_softcto.control.mpc import MpcPlan

    planner = RecedingHorizonPlanner(config)
    n, dt = 5, planner.dt
    rng = np.random.default_rng(4)
    fixed = MpcPlan(dt * np.arange(n + 1), rng.standard_normal((n + 1, 17)),
                    rng.standard_normal((n, 7)),
                    rng.standard_normal((n, 7, 17)), "offline", 0, 0.0)
    controller = MpcController(planner, settle_time=0.5, duration=n * dt,
                               fixed_plan=fixed)
    assert controller.first_plan is fixed
    s = 0.5 + 2.5 * dt  # plan time 2.5 dt: knot 2, half way
    context = controller.CreateDefaultContext()
    context.SetTime(s)
    controller._update(context)
    assert controller.plans == [(-np.inf, fixed)]
    assert not controller.record.times
    x = rng.standard_normal(17)
    expected = fixed.model_u[2] + fixed.K[2] @ (
        x - 0.5 * (fixed.model_x[2] + fixed.model_x[3]))
    np.testing.assert_allclose(controller._command(fixed, s, x), expected,
                               atol=1e-10)


def test_force_margin_tightens_the_plans_normal_force_bounds():
    config = load_config(text="task: {path: line, duration: 1.0}\n"
                              "mpc: {force_margin: 0.2}\n")
    planner = RecedingHorizonPlanner(config)
    full, w = planner.full, planner.window
    assert w.path_upper[0] == pytest.approx(full.path_upper[0] - 0.2)
    assert w.path_lower[0] == pytest.approx(full.path_lower[0] + 0.2)
    np.testing.assert_array_equal(w.path_upper[1:], full.path_upper[1:])
    # The judge of the plans keeps the true bounds.
    assert w.sets.max_normal_force == config.task.max_normal_force
    with pytest.raises(ValueError, match="mpc.force_margin"):
        load_config(text="mpc: {force_margin: 3.0}\n")


def test_plans_starting_outside_the_force_bounds_are_counted_apart():
    """A plan whose first knot (the measured state) is over the cap is
    counted in ``plans_starting_outside_fraction``; the violating
    fraction of the others is of the plans that started inside."""
    config = load_config(text=LINE.replace(
        "duration: 1.0", "duration: 1.0, max_normal_force: 5.5"))
    planner = RecedingHorizonPlanner(config)
    controller = MpcController(planner, settle_time=0.5, duration=1.0)
    x0 = planner.full.x0.copy()
    x0[14:] = 0.0
    tol = controller.record.plan_tolerances["max_normal_force"]
    for f, expected in ((5.5, False), (5.5 + 2 * tol, True),
                        (5.5 + 0.5 * tol, False)):
        x0[16] = f
        assert controller._start_outside(x0) is expected
    r = controller.record
    clean = dict.fromkeys(r.plan_tolerances, 0.0)
    over = dict(clean, max_normal_force=1e-2)
    r.plan_violations = [over, over, clean, over, clean]
    r.plan_starts_outside = [True, False, False, False, True]
    summary = r.plan_summary()
    assert summary["plans_violating_fraction"] == pytest.approx(0.6)
    assert summary["plans_starting_outside_fraction"] == pytest.approx(0.4)
    assert summary["plans_violating_fraction_of_inside_starts"] == (
        pytest.approx(2 / 3))


@pytest.mark.parametrize("derivatives", ["pinocchio", "compiled"])
def test_warm_start_closes_the_loop_with_the_last_plans_gains(derivatives):
    """``mpc.warm_start: closed_loop``: the shifted guess rolled out from
    a measurement off the last plan under ``u + K (x - x_bar)``, the gains
    of the interval each new knot falls in (both backends, against a
    loop written here); ``open_loop`` and the settling: the inputs as
    they were."""
    config = load_config(text=LINE.replace("pinocchio", derivatives))
    planner = RecedingHorizonPlanner(config)
    x = planner.full.x0.copy()
    plan = planner.plan_at(0.0, x[:7], x[7:14], x[14:], converge=True)
    dt = planner.dt
    times = plan.times + 0.5 * dt  # half a knot later
    x_bar, u_bar = planner._guess(x, times)
    x0 = plan.model_x[0].copy()
    x0[16] += 0.3  # the measured force 0.3 N off the plan
    x0[7:14] += 0.01
    K = plan.K
    x_cl, u_cl = planner._warm_start(x0, x_bar, u_bar, times, hold=False)
    step = planner.window.dynamics.step
    x_ref, u_ref = np.empty_like(x_bar), np.empty_like(u_bar)
    x_ref[0] = x0
    for i in range(u_bar.shape[0]):
        gains = K[min(i, K.shape[0] - 1)]  # t_i + dt/2 is in interval i
        u_ref[i] = u_bar[i] + gains @ (x_ref[i] - x_bar[i])
        x_ref[i + 1] = step(x_ref[i], u_ref[i], i)
    np.testing.assert_allclose(u_cl, u_ref, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(x_cl, x_ref, rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(u_cl - u_bar)) > 0.1  # the gains acted
    x_open = planner.window.dynamics.rollout(x0, u_bar)
    x_h, u_h = planner._warm_start(x0, x_bar, u_bar, times, hold=True)
    np.testing.assert_array_equal(u_h, u_bar)
    np.testing.assert_array_equal(x_h, x_open)
    open_config = load_config(text="mpc: {warm_start: open_loop}",
                              defaults=config)
    planner.config = open_config
    x_o, u_o = planner._warm_start(x0, x_bar, u_bar, times, hold=False)
    np.testing.assert_array_equal(u_o, u_bar)
    np.testing.assert_array_equal(x_o, x_open)


def test_mpc_warm_start_and_limited_reference_keys():
    from drake_softcto.problem.config import ConfigError

    with pytest.raises(ConfigError, match="mpc.warm_start must be one of "
                                          "open_loop, closed_loop"):
        load_config(text="mpc: {warm_start: shifted}")
    capped = load_config(text="task: {force_profile: sine, force_amplitude: "
                         "1.0, max_normal_force: 5.5}",
                         defaults=load_config(text=LINE))
    assert capped.task.path == "line"
    planner = RecedingHorizonPlanner(capped)
    assert planner.full.reference.normal_force.max() == pytest.approx(5.5)
    off = load_config(text="mpc: {limit_reference: false}", defaults=capped)
    assert RecedingHorizonPlanner(off).full.reference.normal_force.max() > 5.9
    # With a margin the profile is limited to the tightened window.
    tight = load_config(text="mpc: {force_margin: 0.02}", defaults=capped)
    reference = RecedingHorizonPlanner(tight).full.reference
    assert reference.normal_force.max() == pytest.approx(5.48)


def test_feasibility_iterations_continue_a_plan_over_its_bounds():
    """``mpc.feasibility_iterations``: an update whose plan is over the
    cap (beyond the judge's tolerance, world terms) continues its
    splitting, one ADMM iteration at a time, until the plan is inside
    or the iterations or the budget are spent; a plan inside takes
    none."""
    text = LINE.replace("duration: 1.0", "duration: 1.0, max_normal_force: "
                        "5.02") + "mpc: {period: 1.0, feasibility_budget: 1.0"
    base = RecedingHorizonPlanner(load_config(text=text + "}\n"))
    more = RecedingHorizonPlanner(load_config(
        text=text + ", feasibility_iterations: 3}\n"))
    x0 = base.full.x0.copy()
    x0[16] = 5.3  # pressing 0.28 N over the cap
    plans = []
    for planner in (base, more):
        planner.plan_at(0.0, x0[:7], x0[7:14], x0[14:], converge=True)
        plans.append(planner.plan_at(0.02, x0[:7], x0[7:14], x0[14:]))
    first, continued = plans
    assert first.iterations == 1
    assert base.plan_outside(first.model_x, first.model_u)
    assert 2 <= continued.iterations <= 4
    assert (continued.iterations == 4
            or not more.plan_outside(continued.model_x, continued.model_u))
    excess = [p.window.violations(q.model_x, q.model_u)["max_normal_force"]
              for p, q in ((base, first), (more, continued))]
    assert excess[1] < excess[0]
    # A plan inside its bounds takes no extra iteration.
    free = RecedingHorizonPlanner(load_config(text=text.replace(
        "5.02", "6.5") + ", feasibility_iterations: 3}\n"))
    x0 = free.full.x0
    free.plan_at(0.0, x0[:7], x0[7:14], x0[14:], converge=True)
    plan = free.plan_at(0.02, x0[:7], x0[7:14], x0[14:])
    assert not free.plan_outside(plan.model_x, plan.model_u)
    assert plan.iterations == 1
    with pytest.raises(ConfigError, match="mpc.feasibility_iterations"):
        load_config(text="mpc: {feasibility_iterations: -1}")
    with pytest.raises(ConfigError, match="mpc.feasibility_budget"):
        load_config(text="mpc: {feasibility_budget: 1.5}")


def test_force_offset_shifts_the_plans_force_target_and_bounds(config):
    """``mpc.force_offset``: the planner aims ``d`` below the reference
    and keeps ``d`` inside the world's force bounds (the friction row
    by ``mu d``); back to the config's at ``d = 0``."""
    planner = RecedingHorizonPlanner(config)
    x = planner.full.x0
    planner.plan_at(0.0, x[:7], x[7:14], x[14:], converge=True)
    w = planner.window
    lower, upper = w.path_lower.copy(), w.path_upper.copy()
    target = w.cost.ref.force.copy()
    planner.force_offset = 0.3
    planner.plan_at(0.0, x[:7], x[7:14], x[14:])
    np.testing.assert_allclose(w.cost.ref.force[:, 2], target[:, 2] - 0.3)
    np.testing.assert_array_equal(w.cost.ref.force[:, :2], target[:, :2])
    mu = w.sets.friction_coefficient
    np.testing.assert_allclose(w.path_upper[0], upper[0] - 0.3)
    np.testing.assert_allclose(w.path_lower[:2],
                               lower[:2] - [0.3, mu * 0.3])
    np.testing.assert_array_equal(w.path_upper[2:], upper[2:])
    planner.force_offset = 0.0
    planner.plan_at(0.0, x[:7], x[7:14], x[14:])
    np.testing.assert_array_equal(w.path_lower, lower)
    np.testing.assert_array_equal(w.path_upper, upper)
    np.testing.assert_array_equal(w.cost.ref.force, target)


def test_force_offset_integrates_the_force_error_in_contact_only():
    """The offset integrates the normal force's error against the
    reference at ``period / tau`` a period: not in the settling, not
    out of contact; reset with the controller."""
    config = load_config(text=LINE + "mpc: {force_offset: true, "
                         "force_offset_time_constant: 0.1}\n")
    planner = RecedingHorizonPlanner(config)
    controller = MpcController(planner, settle_time=0.5, duration=1.0)
    T = controller.period
    x = planner.full.x0.copy()
    f_ref = config.task.desired_normal_force
    x[16] = f_ref + 0.4  # the reference is constant on this line
    for s in (0.3, 0.4, 0.5 - T):  # the settling: held at zero
        controller._update_offset(s, x)
    assert planner.force_offset == 0.0
    for k in range(1, 4):  # from the task's start, one period apart
        controller._update_offset(0.5 + (k - 1) * T, x)
        assert planner.force_offset == pytest.approx(k * 0.4 * T / 0.1)
    off = x.copy()
    off[16] = 0.0  # off the pad: no error to integrate
    controller._update_offset(0.5 + 3 * T, off)
    assert planner.force_offset == pytest.approx(3 * 0.4 * T / 0.1)
    assert [d for _, d in controller.offsets][-1] == planner.force_offset
    controller.reset()
    assert planner.force_offset == 0.0 and controller.offsets == []


def test_force_offset_against_the_plan_integrates_its_prediction_error():
    """``mpc.force_offset_error: plan``: the error is the measured normal
    force less what the plan in force predicts at that time (its
    first-order hold, plus the offset it was planned with), not less the
    reference: a loop on its rising plan integrates nothing, whatever
    the reference; 0.3 N above it integrates 0.3 N at ``period / tau``."""
    config = load_config(text=LINE + "mpc: {force_offset: true, "
                         "force_offset_time_constant: 0.1, "
                         "force_offset_error: plan}\n")
    planner = RecedingHorizonPlanner(config)
    controller = MpcController(planner, settle_time=0.5, duration=1.0)
    T, dt = controller.period, planner.dt
    H = planner.window.horizon
    model_x = np.tile(planner.full.x0, (H + 1, 1))
    f_plan = 3.0 + 0.5 * np.arange(H + 1)  # a rising plan, N = +z
    model_x[:, 14:] = 0.0
    model_x[:, 16] = f_plan
    plan = MpcPlan(
        dt * np.arange(H + 1), model_x, np.zeros((H, 7)),
        np.zeros((H, 7, 17)), "converged", 1, 0.0, force_offset=0.2)
    controller.plans = [(-np.inf, plan)]
    x = planner.full.x0.copy()
    s = 0.5 + 1.5 * dt  # halfway between knots 1 and 2
    x[14:] = 0.0
    x[16] = 0.5 * (f_plan[1] + f_plan[2]) + 0.2  # on the plan
    controller._update_offset(s - T, x)
    controller._update_offset(s, x)
    assert planner.force_offset == pytest.approx(0.0, abs=1e-12)
    k, a = controller._interval(plan, s + T)
    x[16] = (1 - a) * f_plan[k] + a * f_plan[k + 1] + 0.2 + 0.3
    controller._update_offset(s + T, x)
    assert planner.force_offset == pytest.approx(0.3 * T / 0.1, rel=1e-9)
    with pytest.raises(ConfigError, match="mpc.force_offset_error"):
        load_config(text=LINE + "mpc: {force_offset_error: model}\n")


def test_force_offset_removes_the_loops_steady_force_error():
    """In the station, a pad softer and higher than believed leaves the
    100 Hz loop a steady normal-force error (measured 4.9 mN over the
    line's second half); the integral action removes it (0.0 mN)."""
    late = {}
    for on in (False, True):
        config = load_config(
            text="task: {path: line, duration: 1.0}\n"
                 "model: {kind: welded, derivatives: compiled}\n"
                 f"mpc: {{period: 0.01, force_offset: {str(on).lower()}}}\n")
        world = world_config(config, "pad: {hydroelastic_modulus: 1.4e5, "
                                     "surface_height: 0.1015}\n")
        rollout, controller = run_mpc(config, world)
        m = rollout.during_plan()
        t, F = rollout.times[m], rollout.F_W[m, 2]
        error = F[t >= t[0] + 0.5] - config.task.desired_normal_force
        late[on] = float(np.mean(error))
        assert bool(controller.offsets) == on
    assert late[False] > 2e-3  # the error the integral has to remove
    assert abs(late[True]) < 0.2 * late[False]
