"""The compiled welded core against the Drake AutoDiff reference."""

import numpy as np
import pytest

from drake_softcto.autodiff import BatchDual
from drake_softcto.contact.compiled import contact_step, law_parameters
from drake_softcto.contact.force_model import ContactParameters
from drake_softcto.contact.material import MaterialParameters
from drake_softcto.contact.normal_models import (
    HuntCrossleyModel,
    KelvinVoigtModel,
)
from drake_softcto.contact.surfaces import Surface
from drake_softcto.robot.linearly_implicit_contact import (
    linearly_implicit_force,
)
from drake_softcto.robot.models import make_welded_plant
from drake_softcto.robot.tool import ToolParameters
from drake_softcto.welded import kernels
from drake_softcto.welded.compiled import CompiledWeldedDynamics
from drake_softcto.welded.dynamics import WeldedDynamics

Q0 = np.array([0.0, 0.6, 0.0, -1.3, 0.0, 1.2, 0.0])
HERTZ = MaterialParameters().contact_parameters(0.04, 0.3)
LAWS = {"hertz": HERTZ,
        "kelvin_voigt": ContactParameters(KelvinVoigtModel(2e3, 30.0), 0.45,
                                          13.0, 0.49, 0.04, 0.3),
        "hunt_crossley": ContactParameters(HuntCrossleyModel(4e4, 1.5, 50.0),
                                           0.45, 13.0, 0.3, 0.04, 0.3)}


@pytest.fixture(scope="module")
def robot():
    return make_welded_plant(ToolParameters())


@pytest.mark.parametrize("law", sorted(LAWS))
def test_compiled_contact_step_equals_the_generic_step(law):
    """Values, ``dF+/d(v_E, F, v_p)`` and ``S^-1 Phi'`` against the
    scalar-generic step under BatchDual, random forces (some lost at the
    start or at the end), velocities, mobilities, tilted normals and
    curvatures; both branches exercised."""
    contact = LAWS[law]
    prm = law_parameters(contact)
    rng = np.random.default_rng(4)
    dF, S_phi = np.zeros((3, 9)), np.zeros((3, 3))
    pressed = 0
    for trial in range(200):
        N = rng.standard_normal(3) if trial % 2 else np.array([0., 0., 1.])
        N /= np.linalg.norm(N)
        F = rng.uniform(-1.0, 8.0) * N + rng.standard_normal(3)
        v_E, v_p = 0.05 * rng.standard_normal((2, 3))
        A = rng.standard_normal((3, 3))
        mob = 0.04 * (0.1 * A @ A.T + 0.05 * np.eye(3))
        kappa = float(rng.uniform(-20.0, 20.0))
        # A curved surface's step: another start normal, a depth loss.
        N_start, loss = N, 0.0
        if trial % 4 == 1:
            N_start = N + 0.05 * rng.standard_normal(3)
            N_start /= np.linalg.norm(N_start)
            loss = float(rng.uniform(-3e-4, 3e-4))
        F_next, keep = contact_step(prm, F, v_E, v_p, mob, kappa, 0.04, N,
                                    dF, S_phi, True, N_start, loss,
                                    np.zeros(3), np.zeros(2))
        y = BatchDual.seed(np.hstack([v_E, F, v_p])[None])
        out = linearly_implicit_force(
            tuple(y[3:6]), tuple(y[0:3]), tuple(y[6:9]),
            tuple(map(tuple, mob[:, :, None])), np.array([kappa]), 0.04,
            contact, tuple(N), loss, tuple(N_start))
        assert keep == bool(np.asarray(out[3]).reshape(-1)[0])
        exact = BatchDual.values(list(out[0]))[0]
        assert np.max(np.abs(F_next - exact)) <= 1e-12 * (1 + np.max(
            np.abs(exact)))
        if not keep:
            assert not F_next.any() and not dF.any()
            continue
        pressed += 1
        jac = BatchDual.jacobian(list(out[0]))[0]
        assert np.max(np.abs(dF - jac)) <= 1e-11 * (1 + np.max(np.abs(jac)))
        S = np.array(out[1])[:, :, 0]
        phi_v = np.array(out[2])[:, :, 0]
        assert np.allclose(S_phi, np.linalg.solve(S, phi_v), rtol=0,
                           atol=1e-11)
    assert 40 < pressed < 190


def _trajectory(reference, n, seed):
    """A pressing, sliding trajectory that is not a rollout."""
    rng = np.random.default_rng(seed)
    x0 = np.concatenate([Q0, np.zeros(7), [0.0, 0.0, 5.0]])
    u = reference.quasi_static_input(x0) + rng.normal(0.0, 2.0, (n, 7))
    x = reference.rollout(x0, u)
    x[:, :14] += rng.normal(0.0, 1e-3, (n + 1, 14))
    x[:, 14:] += rng.normal(0.0, 0.05, (n + 1, 3))
    return x, u


@pytest.mark.parametrize("law", sorted(LAWS))
def test_compiled_model_equals_drake_autodiff(robot, law):
    """Rollout, kinematics, wrench and every Jacobian of the compiled
    model against the Drake AutoDiffXd model (``model.derivatives:
    drake_autodiff``), at random states off any rollout, for each normal
    law, with curvature, from the step cache and from scratch."""
    n, dt = 6, 0.04
    kappa = np.linspace(-15.0, 20.0, n)
    reference = WeldedDynamics(robot, LAWS[law], dt, n, kappa=kappa)
    compiled = CompiledWeldedDynamics(robot, LAWS[law], dt, n, kappa=kappa)
    x, u = _trajectory(reference, n, seed=5)
    assert np.max(np.abs(compiled.rollout(x[0], u)
                         - reference.rollout(x[0], u))) < 1e-11
    for cached in (False, True):
        if cached:  # the linearization reads the steps just taken
            for i in range(n):
                compiled.step(x[i], u[i], i)
        a, b = reference.linearize(x, u), compiled.linearize(x, u)
        for name in ("F_x", "F_u", "x_next", "wrench", "wrench_x",
                     "wrench_u"):
            A, B = getattr(a, name), getattr(b, name)
            assert np.max(np.abs(A - B)) <= 1e-10 * (1 + np.max(np.abs(A)))
        for name in ("p_WE", "R_WT", "v_WE", "w_WT", "p_WE_x", "R_WT_x",
                     "V_WE_x"):
            A, B = getattr(a.kinematics, name), getattr(b.kinematics, name)
            assert np.max(np.abs(A - B)) < 1e-11
    ka, wa = reference.kinematics_and_wrench(x, u)
    compiled.rollout(x[0], u)
    kb, wb = compiled.kinematics_and_wrench(x, u)
    assert np.max(np.abs(wa - wb)) < 1e-11


def test_bias_and_its_partials_equal_drake_autodiff(robot):
    """``Jdot qdot`` and ``d(Jdot qdot)/d(q, qdot)`` in closed form
    against Drake's bias acceleration and its AutoDiffXd derivatives."""
    reference = WeldedDynamics(robot, HERTZ, 0.04, 3)
    rng = np.random.default_rng(6)
    q = Q0 + rng.normal(0.0, 0.4, (3, 7))
    v = rng.normal(0.0, 0.8, (3, 7))
    terms = reference.arm.terms(range(3), q, v, np.zeros((3, 7)),
                                np.zeros((3, 3)))
    exact = reference.arm.derivatives(q, v, [(terms.qddot, np.zeros(
        (3, 3)))], terms.M_inv)
    for i in range(3):
        J_q, b, b_x = np.empty((6, 7, 7)), np.empty(6), np.empty((6, 14))
        kernels.jacobian_derivative(terms.J[i], J_q)
        kernels.bias(terms.J[i], v[i], b)
        kernels.bias_partials(terms.J[i], J_q, v[i], b_x)
        assert np.max(np.abs(J_q - exact.J_q[i])) < 1e-12
        assert np.max(np.abs(b - terms.bias[i])) < 1e-11
        assert np.max(np.abs(b_x - exact.bias_x[i])) < 1e-10


def _check_against_differences(dynamics, x, u, h=1e-6):
    """Every step's Jacobians against central differences of the step."""
    lin = dynamics.linearize(x, u)
    for i in range(u.shape[0]):
        z = np.concatenate([x[i], u[i]])
        jac = np.stack([(dynamics.step((z + e)[:17], (z + e)[17:], i)
                         - dynamics.step((z - e)[:17], (z - e)[17:], i))
                        / (2 * h) for e in h * np.eye(24)], axis=1)
        scale = np.max(np.abs(jac))
        assert np.max(np.abs(lin.F_x[i] - jac[:, :17])) < 1e-6 * scale
        assert np.max(np.abs(lin.F_u[i] - jac[:, 17:])) < 1e-6 * scale


def test_compiled_linearization_matches_finite_differences(robot):
    n = 3
    compiled = CompiledWeldedDynamics(robot, HERTZ, 0.04, n,
                                      kappa=np.full(n, 10.0))
    x, u = _trajectory(compiled, n, seed=7)
    _check_against_differences(compiled, x, u)


def test_no_kernel_compiles_inside_a_solve():
    """Building the compiled model compiles (or loads) every kernel with
    the argument types a plan uses: a plan adds no numba signature (a
    first run's ~30 s of compiling is never part of a solve's time)."""
    from drake_softcto import linalg
    from drake_softcto.contact import compiled
    from drake_softcto.planning import make_problem, plan
    from drake_softcto.problem import constraints, cost_kernels
    from drake_softcto.problem.config import load_config
    from drake_softcto.solvers import riccati

    def signatures():
        return {f"{m.__name__}.{n}": len(getattr(m, n).signatures)
                for m in (kernels, riccati, compiled, linalg,
                          cost_kernels, constraints)
                for n in dir(m) if hasattr(getattr(m, n), "signatures")}

    config = load_config(text="task: {path: line, duration: 0.8, "
                         "size: 0.02}\nsolver: {horizon: 8}\n")
    problem = make_problem(config)
    before = signatures()
    result = plan(config, problem=problem)
    assert result.status == "converged", result.message
    after = signatures()
    assert {k: (before.get(k), v) for k, v in after.items()
            if before.get(k) != v} == {}


def _curved(reference, x, kind):
    """A sphere (0.3 m) or a cylinder (0.12 m, axis skewed in the
    horizontal plane) under the trajectory's first tip, tilted so that
    the normals are not vertical."""
    p = reference.kinematics(x).p_WE[0]
    if kind == "sphere":
        return Surface("sphere", 0.3, tuple(p + [0.05, 0.02, -0.3]))
    return Surface("cylinder", 0.12, tuple(p + [0.0, 0.03, -0.12]),
                   (1.0, 0.2, 0.0))


@pytest.mark.parametrize("kind", ["sphere", "cylinder"])
@pytest.mark.parametrize("law", sorted(LAWS))
def test_curved_surface_step_equals_drake_autodiff(robot, law, kind):
    """On a curved surface (normals at the tip and its predicted end, the
    geometric depth loss): the compiled model's rollout and Jacobians
    (their normal terms by rotation equivariance, :func:`~drake_softcto.
    welded.kernels.surface_partials`) against the Drake AutoDiffXd
    model, whose contact step carries BatchDual through the surface's
    geometry; and the step differs from the plane's."""
    n, dt = 5, 0.04
    kappa = np.linspace(-15.0, 20.0, n)
    plane = WeldedDynamics(robot, LAWS[law], dt, n, kappa=kappa)
    x, u = _trajectory(plane, n, seed=8)
    surface = _curved(plane, x, kind)
    reference = WeldedDynamics(robot, LAWS[law], dt, n, kappa=kappa,
                               surface=surface)
    compiled = CompiledWeldedDynamics(robot, LAWS[law], dt, n, kappa=kappa,
                                      surface=surface)
    rolled = reference.rollout(x[0], u)
    assert np.max(np.abs(compiled.rollout(x[0], u) - rolled)) < 1e-11
    assert np.max(np.abs(rolled - plane.rollout(x[0], u))) > 1e-3
    for cached in (False, True):
        if cached:
            for i in range(n):
                compiled.step(x[i], u[i], i)
        a, b = reference.linearize(x, u), compiled.linearize(x, u)
        for name in ("F_x", "F_u", "x_next", "wrench_x", "wrench_u"):
            A, B = getattr(a, name), getattr(b, name)
            assert np.max(np.abs(A - B)) <= 1e-10 * (1 + np.max(np.abs(A)))


@pytest.mark.parametrize("kind", ["sphere", "cylinder"])
def test_curved_surface_linearization_matches_finite_differences(robot,
                                                                 kind):
    n = 3
    plane = WeldedDynamics(robot, HERTZ, 0.04, n)
    x, u = _trajectory(plane, n, seed=9)
    compiled = CompiledWeldedDynamics(robot, HERTZ, 0.04, n,
                                      kappa=np.full(n, 10.0),
                                      surface=_curved(plane, x, kind))
    _check_against_differences(compiled, x, u)


def test_large_spheres_converge_and_the_plane_is_kept(robot):
    """Spheres of 1 km and 10 km under the tip step alike (the curvature's
    share vanishes as 1/R); they differ from the plane by the arm's
    second-order motion in the depth (geometric on a curved surface, left
    out of the plane's model, which is kept bit for bit: ``surface``
    None takes no surface code)."""
    n = 4
    plane = CompiledWeldedDynamics(robot, HERTZ, 0.04, n)
    assert plane.surface is None
    x, u = _trajectory(plane, n, seed=10)
    p = plane.kinematics(x).p_WE[0]

    def sphere(R):
        return CompiledWeldedDynamics(
            robot, HERTZ, 0.04, n,
            surface=Surface("sphere", R, tuple(p - [0.0, 0.0, R - 3e-3])))

    a, b = sphere(1e3).rollout(x[0], u), sphere(1e4).rollout(x[0], u)
    flat = plane.rollout(x[0], u)
    assert np.max(np.abs(a - b)) < 2e-3 * np.max(np.abs(a - flat))
    assert np.max(np.abs(a - flat)) < 1e-2 * np.max(np.abs(flat))


@pytest.mark.parametrize("surface", ["plane", "sphere"])
def test_compiled_cost_equals_the_numpy_cost(surface):
    """The welded cost's values and derivatives by the compiled kernels
    against its numpy methods, at a perturbed trajectory (all knots, and
    a subset of knots as the transcription evaluates them), on the plane
    and on a sphere (local frames and angular-velocity targets)."""
    from drake_softcto.planning import make_problem
    from drake_softcto.problem.config import load_config

    text = "task: {path: circle, size: 0.02}\nsolver: {horizon: 12}\n"
    if surface == "sphere":
        text += "surface: {kind: sphere, radius: 0.3}\n"
    problem = make_problem(load_config(text=text))
    rng = np.random.default_rng(7)
    x, u = problem.initial_guess()
    x = x + 1e-3 * rng.standard_normal(x.shape)
    u = u + 0.1 * rng.standard_normal(u.shape)
    lin = problem.dynamics.linearize(x, u)
    kin, cost = lin.kinematics, problem.cost
    if surface == "sphere":
        assert cost.ref.R_WS is not None and cost.ref.w_WS is not None
    args = (x, u, kin, lin.wrench)
    np.testing.assert_allclose(cost.calc(*args), cost.calc_numpy(*args),
                               rtol=1e-12, atol=1e-12)
    d_args = (*args, lin.wrench_x, lin.wrench_u)
    for a, b in zip(cost.calc_diff(*d_args), cost.calc_diff_numpy(*d_args),
                    strict=True):
        scale = 1.0 + np.max(np.abs(b))
        assert np.max(np.abs(a - b)) <= 1e-12 * scale
    knots = np.array([3, 7, 12])
    sub = (x[knots], u[knots[:2]], kin.rows(knots), lin.wrench[knots[:2]])
    np.testing.assert_allclose(cost.calc(*sub, knots),
                               cost.calc_numpy(*sub, knots), rtol=1e-12,
                               atol=1e-12)
    d_sub = (*sub, lin.wrench_x[knots[:2]], lin.wrench_u[knots[:2]])
    for a, b in zip(cost.calc_diff(*d_sub, knots),
                    cost.calc_diff_numpy(*d_sub, knots), strict=True):
        assert np.max(np.abs(a - b)) <= 1e-12 * (1.0 + np.max(np.abs(b)))


def test_self_motion_term_prices_the_null_space_rate_only():
    """``cost.self_motion_velocity``: ``0.5 w (n_k' qdot_k)^2`` with
    ``n_k`` the unit null space of the tool's Jacobian at knot ``k``'s
    reference posture: a joint rate along ``n_k`` moves no tool
    coordinate and costs exactly that; its derivatives match central
    differences of the cost; at weight 0 the term is gone."""
    from drake_softcto.planning import make_problem
    from drake_softcto.problem.config import load_config

    text = "task: {path: circle, size: 0.02}\nsolver: {horizon: 12}\n"
    problem = make_problem(load_config(text=text))
    off = make_problem(load_config(
        text=text + "cost: {self_motion_velocity: 0.0}\n"))
    n = problem.cost.ref.self_motion
    assert off.cost.ref.self_motion is not None
    J = problem.dynamics.arm.terms([0] * n.shape[0], problem.reference.q,
                                   np.zeros_like(n)).J
    assert np.max(np.abs(np.einsum("kij,kj->ki", J, n))) < 1e-12
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    x, u = problem.initial_guess()
    rng = np.random.default_rng(3)
    x = x + 1e-3 * rng.standard_normal(x.shape)

    def costs(p, x):
        lin = p.dynamics.linearize(x, u)
        return p.cost.calc(x, u, lin.kinematics, lin.wrench), lin

    c_on, lin = costs(problem, x)
    c_off, _ = costs(off, x)
    w = problem.config.cost.self_motion_velocity
    r = np.einsum("ki,ki->k", n, x[:, 7:14])
    np.testing.assert_allclose(
        c_on - c_off, 0.5 * w * problem.cost.knot_weight * r**2,
        rtol=1e-10, atol=1e-14)
    l_x = problem.cost.calc_diff(x, u, lin.kinematics, lin.wrench,
                                 lin.wrench_x, lin.wrench_u)[0]
    l_x_off = off.cost.calc_diff(x, u, lin.kinematics, lin.wrench,
                                 lin.wrench_x, lin.wrench_u)[0]
    d = np.zeros_like(x)
    d[:, 7:14] = rng.standard_normal((x.shape[0], 7))
    h = 1e-6
    fd = (np.sum(costs(problem, x + h * d)[0] - costs(off, x + h * d)[0])
          - np.sum(costs(problem, x - h * d)[0]
                   - costs(off, x - h * d)[0])) / (2 * h)
    assert np.sum((l_x - l_x_off) * d) == pytest.approx(fd, rel=1e-6)
