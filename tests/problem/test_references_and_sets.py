"""References, projections onto the constraint sets, and derivatives."""

import numpy as np
import pytest
from scipy.optimize import NonlinearConstraint, minimize

from drake_softcto.contact import hertz
from drake_softcto.paper import layout as L
from drake_softcto.paper.problem import SoftContactProblem, task_reference
from drake_softcto.problem import config as cfg
from drake_softcto.problem.constraints import _project_friction_set
from drake_softcto.problem.coupling import coupling, coupling_jacobian
from drake_softcto.problem.references import (
    ForceProfile,
    make_reference,
    path_geometry,
    signed_curvature,
    timing,
)
from drake_softcto.robot.frame_kinematics import Kinematics
from drake_softcto.robot.models import make_arm_plant


def test_timing_starts_and_stops_at_rest():
    t = np.array([0.0, 1.0, 2.0])
    s, ds, dds = timing(t, 2.0)
    np.testing.assert_allclose(s, [0.0, 0.5, 1.0])
    np.testing.assert_allclose(ds[[0, 2]], 0.0)
    np.testing.assert_allclose(dds[[0, 2]], 0.0, atol=1e-12)


def test_curvature_of_the_three_paths():
    s = np.linspace(0.0, 1.0, 201)
    for path, size in (("line", 0.1), ("circle", 0.05), ("eight", 0.06)):
        p, d1, d2, d3 = path_geometry(path, size, s)
        # Derivatives against central differences in s.
        h = 1e-6
        fd = (path_geometry(path, size, s + h)[0]
              - path_geometry(path, size, s - h)[0]) / (2 * h)
        np.testing.assert_allclose(d1, fd, atol=1e-6)
        kappa, kappa_ds = signed_curvature(d1, d2, d3)
        k_p = signed_curvature(*path_geometry(path, size, s + h)[1:])[0]
        k_m = signed_curvature(*path_geometry(path, size, s - h)[1:])[0]
        np.testing.assert_allclose(kappa_ds, (k_p - k_m) / (2 * h),
                                   rtol=1e-5, atol=1e-3)
        if path == "line":
            assert np.all(kappa == 0.0)
        if path == "circle":
            np.testing.assert_allclose(kappa, 1.0 / size)
        if path == "eight":
            assert kappa.min() < -10 and kappa.max() > 10  # changes sign


@pytest.mark.parametrize("kind, amplitude", [("ramp", 2.0), ("sine", 1.5)])
def test_force_profiles_and_the_depth_that_follows_them(kind, amplitude):
    c = cfg.load_config(text="task: {duration: 2.0}\nsolver: {horizon: 40}")
    robot = make_arm_plant(cfg.tool_parameters(c))
    contact = cfg.contact_parameters(c)
    pad = cfg.pad_parameters(c)
    profile = ForceProfile(kind, 5.0, amplitude, 0.8)
    ref = make_reference(robot, contact, pad, "line", 2.0, 40, profile)
    t = ref.times
    expected = (5.0 + amplitude * t / 2.0 if kind == "ramp"
                else 5.0 + amplitude * np.sin(2 * np.pi * t / 0.8))
    np.testing.assert_allclose(ref.normal_force, expected, atol=1e-12)
    np.testing.assert_allclose(ref.force[:, 2], expected, atol=1e-12)
    E_star = c.material.youngs_modulus / (1 - 0.49**2)
    depth = np.array([hertz.indentation_depth(f, E_star, c.tool.radius)
                      for f in expected])
    np.testing.assert_allclose(ref.p_WE[:, 2], pad.surface_height - depth,
                               atol=1e-12)
    # The task's velocity is the path's analytic one, depth rate included.
    dz = np.gradient(ref.p_WE[:, 2], t)
    np.testing.assert_allclose(ref.v_WE[1:-1, 2], dz[1:-1], atol=2e-4)
    assert np.max(np.abs(ref.v_WE[:, 2])) > 1e-4
    # One nominal posture: the start of the IK trajectory.
    np.testing.assert_allclose(ref.q_nominal, ref.q[0])


def test_a_limited_profile_and_its_depth():
    """The MPC's reference (``mpc.limit_reference``): the sine limited to
    the task's force bounds, flat (rate 0) where limited, the tip's depth
    that of the limited force; the unlimited reference is unchanged."""
    c = cfg.load_config(text="task: {duration: 2.0, force_profile: sine, "
                             "force_amplitude: 1.5, force_period: 0.8, "
                             "max_normal_force: 5.8, min_normal_force: 4.0}"
                             "\nsolver: {horizon: 40}")
    robot = make_arm_plant(cfg.tool_parameters(c))
    contact, pad = cfg.contact_parameters(c), cfg.pad_parameters(c)
    full = task_reference(c, robot, contact, pad)
    ref = task_reference(c, robot, contact, pad, limited=True)
    np.testing.assert_allclose(ref.normal_force,
                               np.clip(full.normal_force, 4.0, 5.8))
    assert full.normal_force.max() > 6.4 and full.normal_force.min() < 3.6
    held = (full.normal_force > 5.8) | (full.normal_force < 4.0)
    assert held.sum() > 5
    np.testing.assert_array_equal(ref.v_WE[held, 2], 0.0)
    E_star = c.material.youngs_modulus / (1 - 0.49**2)
    depth = np.array([hertz.indentation_depth(f, E_star, c.tool.radius)
                      for f in ref.normal_force])
    np.testing.assert_allclose(ref.p_WE[:, 2], pad.surface_height - depth,
                               atol=1e-12)
    free = ~held
    np.testing.assert_array_equal(ref.p_WE[free], full.p_WE[free])


def test_a_profile_that_asks_the_pad_to_pull_is_refused():
    with pytest.raises(cfg.ConfigError, match="task.force_amplitude"):
        cfg.load_config(text="task: {force_profile: sine, "
                             "force_amplitude: 5.0}")


def test_reference_height_follows_the_indentation_and_is_consistent():
    c = cfg.load_config(text="task: {duration: 2.0}\nsolver: {horizon: 20}")
    robot = make_arm_plant(cfg.tool_parameters(c))
    contact = cfg.contact_parameters(c)
    pad = cfg.pad_parameters(c)
    ref = make_reference(robot, contact, pad, "circle", 2.0, 20, 5.0)
    depth = hertz.indentation_depth(5.0, c.material.youngs_modulus
                                    / (1 - 0.49**2), c.tool.radius)
    np.testing.assert_allclose(ref.p_WE[:, 2], pad.surface_height - depth)
    # The reference state is on the arm's tool frame, preloaded.
    np.testing.assert_allclose(ref.x[:, L.P_E], ref.p_WE, atol=1e-5)
    np.testing.assert_allclose(ref.x[0, L.F], [0.0, 0.0, 5.0], atol=1e-12)


def test_unreachable_or_off_pad_paths_are_refused():
    c = cfg.load_config(text="pad: {center_x: 1.6}")
    robot = make_arm_plant(cfg.tool_parameters(c))
    with pytest.raises(ValueError, match="unreachable"):
        make_reference(robot, cfg.contact_parameters(c),
                       cfg.pad_parameters(c), "line", 2.0, 10, 5.0)
    c = cfg.load_config()
    with pytest.raises(ValueError, match="task.size"):
        make_reference(robot, cfg.contact_parameters(c),
                       cfg.pad_parameters(c), "circle", 2.0, 10, 5.0,
                       size=0.12)


@pytest.mark.parametrize("f_max", [np.inf, 5.0])
def test_friction_set_projection_against_a_generic_solver(f_max):
    rng = np.random.default_rng(4)
    mu, G, f_min, w_s, w_f = 0.45, 0.1, 0.5, 100.0, 1.0
    upper = 1e6 if np.isinf(f_max) else f_max
    for _ in range(40):
        s0, f0 = rng.uniform(0, 1.5), rng.uniform(-2, 8)
        a = rng.choice([0.0, rng.uniform(1, 30)])
        s, f = _project_friction_set(np.array([s0]), np.array([f0]),
                                     np.array([a]), mu, G, f_min, w_s, w_f,
                                     f_max)
        def objective(z, s0=s0, f0=f0):
            return w_s * (z[0] - s0) ** 2 + w_f * (z[1] - f0) ** 2

        def feasibility(z, a=a):
            return [z[1] - f_min, mu * z[1] + G - a * z[0] ** 2, z[0],
                    upper - z[1]]

        result = minimize(
            objective, [0.0, f_min + 1.0], method="trust-constr",
            constraints=[NonlinearConstraint(feasibility, 0.0, np.inf)],
            options={"gtol": 1e-12, "xtol": 1e-12, "maxiter": 5000})
        # trust-constr stops ~3e-5 inside an active bound; the distance
        # test below is the strict one.
        np.testing.assert_allclose([s[0], f[0]], result.x, atol=1e-4)
        # Nothing feasible is closer (the projection is the nearest point).
        assert (w_s * (s[0] - s0) ** 2 + w_f * (f[0] - f0) ** 2
                <= result.fun + 1e-9)


@pytest.mark.parametrize("per_knot", [False, True])
def test_compiled_contact_rows_equal_numpy_and_differences(per_knot):
    """The compiled contact rows against their numpy reference (one
    normal for every knot, and one per knot) and their derivatives
    against central differences."""
    import dataclasses

    from drake_softcto.problem.constraints import ConstraintSets

    c = cfg.load_config(text="task: {duration: 1.5, size: 0.03}\n"
                             "solver: {horizon: 20, workers: 1}")
    sets = SoftContactProblem(c).sets
    rng = np.random.default_rng(3)
    n = 6
    if per_knot:
        normals = rng.standard_normal((n, 3)) + (0.0, 0.0, 3.0)
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        sets = dataclasses.replace(sets, normal=normals)
    assert isinstance(sets, ConstraintSets)
    v, F = rng.standard_normal((n, 3)), rng.standard_normal((n, 3))
    kappa = rng.standard_normal(n) * 20.0
    knots = rng.permutation(n)
    wide = np.hstack([v, F])  # column views, as the problems pass them
    got = sets.contact_constraints(wide[:, :3], wide[:, 3:], kappa, knots)
    ref = sets.contact_constraints_numpy(v, F, kappa, knots)
    for a, b in zip(got, ref, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-13)
    h = 1e-6
    for j in range(3):
        e = np.zeros((n, 3))
        e[:, j] = h
        d_v = (sets.contact_constraints(v + e, F, kappa, knots)[0]
               - sets.contact_constraints(v - e, F, kappa, knots)[0])
        d_F = (sets.contact_constraints(v, F + e, kappa, knots)[0]
               - sets.contact_constraints(v, F - e, kappa, knots)[0])
        np.testing.assert_allclose(d_v / (2 * h), got[1][:, :, j],
                                   rtol=0, atol=1e-6)
        np.testing.assert_allclose(d_F / (2 * h), got[2][:, :, j],
                                   rtol=0, atol=1e-6)


@pytest.mark.parametrize("per_knot", [False, True])
def test_compiled_violation_equals_numpy(per_knot):
    """Every set's largest violation, compiled, against the numpy
    reference: random iterates that violate each set by different
    amounts, one normal or one per knot, with and without joint-rate
    limits, and a NaN that must stay NaN (as numpy's max keeps it)."""
    import dataclasses

    c = cfg.load_config(text="task: {duration: 1.5, size: 0.03, "
                             "max_normal_force: 5.5}\n"
                             "solver: {horizon: 20, workers: 1}")
    problem = SoftContactProblem(c)
    sets = problem.sets
    x0, u0 = problem.initial_guess()
    problem.close()
    rng = np.random.default_rng(5)
    n = x0.shape[0]
    if per_knot:
        normals = rng.standard_normal((n, 3)) + (0.0, 0.0, 3.0)
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        sets = dataclasses.replace(sets, normal=normals)
    for variant in (sets, dataclasses.replace(sets, v_limit=None)):
        seen = {name: False for name in variant.violation_numpy(x0, u0)}
        for trial in range(60):
            scale = (1e-3, 0.1, 3.0)[trial % 3]
            x = x0 + scale * rng.standard_normal(x0.shape)
            u = u0 + 30.0 * scale * rng.standard_normal(u0.shape)
            if trial == 7:
                x[3, L.F.start] = np.nan
            got, ref = variant.violation(x, u), variant.violation_numpy(x, u)
            assert list(got) == list(ref)
            for name, value in ref.items():
                if np.isnan(value):
                    assert np.isnan(got[name]), name
                    continue
                assert got[name] == pytest.approx(value, rel=1e-12,
                                                  abs=1e-14), name
                seen[name] |= value > 0.0
        assert all(seen.values()), seen  # every set violated somewhere


@pytest.fixture(scope="module")
def problem():
    c = cfg.load_config(text="task: {duration: 1.5, size: 0.03}\n"
                             "solver: {horizon: 20, workers: 1}")
    p = SoftContactProblem(c)
    yield p
    p.close()


def _perturbed(problem, seed):
    rng = np.random.default_rng(seed)
    x, u = problem.initial_guess()
    x = x + rng.normal(0.0, 1e-3, x.shape)
    x[:, L.F] += rng.normal(0.0, 0.05, (x.shape[0], 3))
    return x, u + rng.normal(0.0, 0.05, u.shape)


def test_cost_gradient_against_finite_differences(problem):
    x, u = _perturbed(problem, 5)
    lin = problem.dynamics.linearize(x, u)
    kin = Kinematics.from_linearization(lin.arm)
    l_x, l_u, _, _ = problem.cost.calc_diff(x, u, kin)

    def total(x_, u_):
        return np.sum(problem.cost.calc(x_, u_, problem.kinematics(x_)))

    for k in (0, 5, problem.horizon):
        for j in range(L.NX):
            h = 1e-6
            xp, xm = x.copy(), x.copy()
            xp[k, j] += h
            xm[k, j] -= h
            fd = (total(xp, u) - total(xm, u)) / (2 * h)
            assert l_x[k, j] == pytest.approx(fd, rel=1e-5, abs=1e-6), (k, j)
    k = 3
    for j in range(L.NU):
        up, um = u.copy(), u.copy()
        up[k, j] += 1e-4  # the input terms are quadratic: exact steps
        um[k, j] -= 1e-4
        fd = (total(x, up) - total(x, um)) / 2e-4
        assert l_u[k, j] == pytest.approx(fd, rel=1e-6, abs=1e-8)


def test_coupling_jacobian_against_finite_differences(problem):
    x, u = _perturbed(problem, 6)
    lin = problem.dynamics.linearize(x, u)
    kin = Kinematics.from_linearization(lin.arm)
    dt = problem.dt
    c, J = coupling_jacobian(x, kin, dt)
    np.testing.assert_allclose(c, coupling(x, problem.kinematics(x), dt),
                               atol=1e-12)
    for k in (1, 7):
        fd = np.zeros((12, L.NX))
        for j in range(L.NX):
            xp, xm = x.copy(), x.copy()
            xp[k, j] += 1e-7
            xm[k, j] -= 1e-7
            fd[:, j] = (coupling(xp, problem.kinematics(xp), dt)[k]
                        - coupling(xm, problem.kinematics(xm), dt)[k]) / 2e-7
        err = np.linalg.norm(J[k] - fd) / np.linalg.norm(fd)
        assert err < 1e-6, (k, err)


def test_active_counts_see_a_bound_and_only_it(problem):
    x, u = problem.initial_guess("ik")
    counts = problem.sets.active_counts(x, u)
    assert set(counts) == set(problem.sets.SET_NAMES)
    assert sum(counts.values()) == 0  # the IK trajectory touches nothing
    u = u.copy()
    u[2:5, L.W_FORCE.start] = problem.sets.wrench_limit[3]
    x = x.copy()
    x[4, L.F] = [0.0, 0.0, problem.sets.max_normal_force]
    counts = problem.sets.active_counts(x, u)
    assert counts["wrench_force"] == 3 and counts["max_normal_force"] == 1
    assert sum(counts.values()) == 4


def test_hold_guess_is_still_to_round_off(problem):
    x, u = problem.initial_guess()
    assert problem.config.solver.initial_guess == "hold"
    np.testing.assert_allclose(u, np.tile(problem.u_hold, (len(u), 1)))
    x1 = problem.step(x[0], u[0], 0)
    assert np.max(np.abs(x1 - x[0])) < 1e-9


def test_reference_satisfies_the_coupling_and_the_dynamics(problem):
    x, u = problem.initial_guess("ik")
    c = coupling(x, problem.kinematics(x), problem.dt)
    assert np.max(np.abs(c)) < 1e-9  # exactly coupled, velocities too
    # The inverse-dynamics inputs realize the reference step by step.
    for i in range(problem.horizon):
        x_next = problem.step(x[i], u[i], i)
        np.testing.assert_allclose(x_next[L.ARM], x[i + 1, L.ARM],
                                   atol=1e-9)
        np.testing.assert_allclose(x_next[L.P_E], x[i + 1, L.P_E],
                                   atol=1e-5)
        np.testing.assert_allclose(x_next[L.F], x[i + 1, L.F], atol=1e-3)
