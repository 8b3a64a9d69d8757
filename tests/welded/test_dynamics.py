"""The welded model's step, derivatives and recovered wrench."""

import numpy as np
import pytest
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce

from drake_softcto.contact.force_model import ContactParameters
from drake_softcto.contact.material import MaterialParameters
from drake_softcto.contact.normal_models import (
    HuntCrossleyModel,
    KelvinVoigtModel,
)
from drake_softcto.robot.linearly_implicit_contact import (
    linearly_implicit_force,
    linearly_implicit_force_float,
)
from drake_softcto.robot.models import make_welded_plant
from drake_softcto.robot.tool import ToolParameters
from drake_softcto.robot.tool_dynamics import (
    ToolInertia,
    tool_accelerations,
    tool_kinematics,
)
from drake_softcto.welded.dynamics import WeldedDynamics

Q0 = np.array([0.0, 0.6, 0.0, -1.3, 0.0, 1.2, 0.0])


@pytest.fixture(scope="module")
def dynamics():
    tool = ToolParameters()
    contact = MaterialParameters().contact_parameters(tool.radius,
                                                      tool.mass)
    return WeldedDynamics(make_welded_plant(tool), contact, 0.04, 10,
                          kappa=np.full(10, 20.0))


def _trajectory(dynamics, n=4, seed=0):
    """A pressing, sliding trajectory that is not a rollout."""
    rng = np.random.default_rng(seed)
    x0 = np.concatenate([Q0, np.zeros(7), [0.0, 0.0, 5.0]])
    tau = dynamics.quasi_static_input(x0)
    u = tau + rng.normal(0.0, 2.0, (n, 7))
    x = dynamics.rollout(x0, u)
    x[:, :14] += rng.normal(0.0, 1e-3, (n + 1, 14))
    x[:, 14:] += rng.normal(0.0, 0.05, (n + 1, 3))
    return x, u


def test_hold_input_keeps_the_state(dynamics):
    x0 = np.concatenate([Q0, np.zeros(7), [0.0, 0.0, 5.0]])
    x1 = dynamics.step(x0, dynamics.quasi_static_input(x0))
    assert np.max(np.abs(x1 - x0)) < 1e-12


def test_arm_accelerations_match_the_drake_plant(dynamics):
    """qddot with a tip force against the continuous plant's own
    dynamics, the force applied through its external-force port."""
    robot = dynamics.robot
    plant = robot.plant
    context = plant.CreateDefaultContext()
    q, v = Q0 + 0.1, np.linspace(-0.2, 0.2, 7)
    tau, F = np.linspace(-5.0, 5.0, 7), np.array([1.0, -2.0, 5.0])
    plant.SetPositionsAndVelocities(context, np.concatenate([q, v]))
    plant.get_actuation_input_port().FixValue(context, tau)
    body = robot.tip_frame.body()
    force = ExternallyAppliedSpatialForce()
    force.body_index = body.index()
    force.p_BoBq_B = robot.tip_frame.GetFixedPoseInBodyFrame().translation()
    force.F_Bq_W = SpatialForce(np.zeros(3), F)
    plant.get_applied_spatial_force_input_port().FixValue(context, [force])
    expected = plant.EvalTimeDerivatives(context).get_vector().CopyToVector()
    terms = dynamics.arm.terms([0], q[None], v[None], tau[None], F[None])
    assert np.max(np.abs(terms.qddot[0] - expected[7:])) < 1e-9


def _numerical(function, z, h=1e-6):
    columns = []
    for j in range(z.size):
        e = np.zeros(z.size)
        e[j] = h
        columns.append((function(z + e) - function(z - e)) / (2 * h))
    return np.stack(columns, axis=-1)


def test_linearization_matches_finite_differences(dynamics):
    x, u = _trajectory(dynamics)
    lin = dynamics.linearize(x, u)
    for i in range(u.shape[0]):
        step = lambda z, i=i: dynamics.step(z[:17], z[17:], i)  # noqa: E731
        wrench = lambda z, i=i: dynamics.wrench(  # noqa: E731
            np.stack([z[:17], z[:17]]), z[None, 17:])[0]
        z = np.concatenate([x[i], u[i]])
        assert np.allclose(lin.x_next[i], step(z), atol=1e-14)
        jac = _numerical(step, z)
        scale = np.max(np.abs(jac))
        assert np.max(np.abs(lin.F_x[i] - jac[:, :17])) < 1e-6 * scale
        assert np.max(np.abs(lin.F_u[i] - jac[:, 17:])) < 1e-6 * scale
        jac = _numerical(wrench, z)
        scale = np.max(np.abs(jac))
        assert np.max(np.abs(lin.wrench_x[i] - jac[:, :17])) < 1e-6 * scale
        assert np.max(np.abs(lin.wrench_u[i] - jac[:, 17:])) < 1e-6 * scale


def test_wrench_after_a_rollout_reuses_its_steps_exactly(dynamics):
    """The rollout's cached steps give the wrench and kinematics that
    the batch step computes from scratch."""
    x, u = _trajectory(dynamics, n=6, seed=3)
    x = dynamics.rollout(x[0], u)
    assert dynamics._stepped(np.arange(6), x[:6], u) is not None
    kin, W_u = dynamics.kinematics_and_wrench(x, u)
    dynamics.forget_steps()
    kin_batch, W_batch = dynamics.kinematics_and_wrench(x, u)
    np.testing.assert_allclose(W_u, W_batch, rtol=0, atol=1e-12)
    np.testing.assert_allclose(kin.v_WE, kin_batch.v_WE, rtol=0,
                               atol=1e-15)
    # Another input at one knot: not the rollout's step any more.
    u[2] += 1.0
    assert dynamics._stepped(np.arange(6), x[:6], u) is None


def test_recovered_wrench_moves_the_free_tool_as_the_arm_does(dynamics):
    """The paper's free-tool dynamics, driven by the recovered wrench and
    the end-of-step force, accelerate the tool exactly as the welded arm
    moves it (J qddot+ + Jdot qdot)."""
    x, u = _trajectory(dynamics, n=3, seed=1)
    n = u.shape[0]
    terms = dynamics.arm.terms(range(n), x[:n, :7], x[:n, 7:14], u,
                               x[:n, 14:])
    step = dynamics._advance(terms, x[:n], np.arange(n), False)
    W = dynamics.wrench(x, u)
    tool = ToolInertia.from_parameters(dynamics.robot.tool)
    for i in range(n):
        from pydrake.math import RollPitchYaw, RotationMatrix

        R = RotationMatrix(terms.R_WT[i])
        rpy = RollPitchYaw(R)
        w = terms.J[i, :3] @ x[i, 7:14]
        rpy_dot = rpy.CalcRpyDtFromAngularVelocityInParent(w)
        kin = tool_kinematics(tuple(rpy.vector()), tuple(rpy_dot), tool)
        a_E, w_dot = tool_accelerations(kin, tool, tuple(W[i, :3]),
                                        tuple(W[i, 3:]),
                                        tuple(step.F_next[i]))
        A = terms.J[i] @ step.qddot_next[i] + terms.bias[i]
        assert np.allclose(w_dot, A[:3], atol=1e-9)
        assert np.allclose(a_E, A[3:], atol=1e-9)


def test_linearly_implicit_step_is_second_order_in_its_residual():
    """``F+`` solves the implicit contact equation up to O(dt^2) (the
    start force is off the friction law by ~3 N, so the residual halves
    twice per halving of dt only once dt is small: 3.4, 3.7, 3.9)."""
    tool = ToolParameters()
    contact = MaterialParameters().contact_parameters(tool.radius,
                                                      tool.mass)
    Lambda = np.diag([0.08, 0.08, 0.05])  # a welded arm's tip mobility
    F = (0.5, -0.3, 5.0)
    v0 = np.array([0.03, 0.01, 0.0])
    residuals = []
    for dt in (0.005, 0.0025, 0.00125):
        v_f = v0 + dt * np.array([0.5, -0.2, -0.3])
        mob = dt * Lambda
        v_p = tuple(v_f + mob @ np.array(F))
        F_next, _, _, _ = linearly_implicit_force(
            F, tuple(v0), v_p, tuple(map(tuple, mob)), 20.0, dt, contact)
        v_next = v_f + mob @ np.array(F_next)
        # The implicit equation's force at the end-of-step velocity.
        exact, _, _, _ = linearly_implicit_force(
            F, tuple(v0), tuple(v_next), ((0.0,) * 3,) * 3, 20.0, dt,
            contact)
        residuals.append(np.max(np.abs(np.array(exact) - F_next)))
    assert residuals[0] / residuals[1] > 3.5
    assert residuals[1] / residuals[2] > 3.5


def test_float_contact_step_equals_the_generic_step():
    """The rollouts' float specialization against the scalar-generic step
    (which the linearization differentiates): equal to round-off for
    each normal law, tilted normals and curvature, and zero exactly where
    the generic step loses contact (at the start, by leaving the pad, or
    with a non-positive end force)."""
    hertz = MaterialParameters().contact_parameters(0.04, 0.3)
    laws = [hertz,
            ContactParameters(KelvinVoigtModel(2e3, 30.0), 0.45, 13.0, 0.49,
                              0.04, 0.3),
            ContactParameters(HuntCrossleyModel(4e4, 1.5, 50.0), 0.45, 13.0,
                              0.3, 0.04, 0.3)]
    rng = np.random.default_rng(1)
    in_contact = 0
    for contact in laws:
        for trial in range(400):
            N = rng.standard_normal(3) if trial % 2 else np.array(
                [0.0, 0.0, 1.0])
            N = tuple(N / np.linalg.norm(N))
            F = tuple(rng.uniform(-1.0, 8.0) * np.array(N)
                      + rng.standard_normal(3))
            v_start = tuple(0.05 * rng.standard_normal(3))
            v_pred = tuple(0.05 * rng.standard_normal(3))
            A = rng.standard_normal((3, 3))
            mob = tuple(map(tuple, 0.04 * (0.1 * A @ A.T
                                           + 0.05 * np.eye(3))))
            kappa = float(rng.uniform(-20.0, 20.0))
            args = (F, v_start, v_pred, mob, kappa, 0.04, contact, N)
            generic = np.array(linearly_implicit_force(*args)[0],
                               dtype=float)
            fast = np.array(linearly_implicit_force_float(*args))
            assert np.all((generic == 0.0) == (fast == 0.0))
            assert np.max(np.abs(fast - generic)) <= 1e-12 * (
                1.0 + np.max(np.abs(generic)))
            in_contact += bool(np.any(generic))
    # Both branches were exercised.
    assert 300 < in_contact < 1100


def test_pinocchio_backend_matches_drake_autodiff(dynamics):
    """The optional backend: same URDF (armature, damping, tool added by
    hand), terms and derivatives equal to Drake's to 1e-8."""
    from drake_softcto.welded.arm_pinocchio import PinocchioWeldedArm

    drake, pin = dynamics.arm, PinocchioWeldedArm(dynamics.robot)
    rng = np.random.default_rng(2)
    n = 4
    q = Q0 + rng.normal(0.0, 0.3, (n, 7))
    v = rng.normal(0.0, 0.5, (n, 7))
    tau = rng.normal(0.0, 5.0, (n, 7))
    F = rng.normal(0.0, 2.0, (n, 3))
    a, b = (arm.terms(range(n), q, v, tau, F) for arm in (drake, pin))
    for name in ("M_inv", "J", "bias", "qddot", "p_WE", "R_WT"):
        assert np.max(np.abs(getattr(a, name) - getattr(b, name))) < 1e-8
    pairs = [(a.qddot, F), (0.5 * a.qddot, 2.0 * F)]
    da = drake.derivatives(q, v, pairs, a.M_inv)
    db = pin.derivatives(q, v, pairs, b.M_inv)
    for name in ("qddot_x", "J_q", "bias_x"):
        assert np.max(np.abs(getattr(da, name) - getattr(db, name))) < 1e-8


def test_revolute_jacobian_derivative_matches_autodiff(dynamics):
    from drake_softcto.welded.arm import revolute_jacobian_derivative

    q = Q0[None] + 0.2
    terms = dynamics.arm.terms([0], q, np.zeros((1, 7)))
    exact = dynamics.arm.derivatives(q, np.zeros((1, 7)), None, None).J_q
    assert np.max(np.abs(revolute_jacobian_derivative(terms.J)
                         - exact)) < 1e-12
