"""The 29-state model: diagram, discrete step, Jacobians, sanity checks."""

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import (
    ExternallyAppliedSpatialForce,
    MultibodyPlant,
)
from pydrake.multibody.tree import RotationalInertia, SpatialInertia

from drake_softcto.autodiff import BatchDual, ops
from drake_softcto.contact import hertz
from drake_softcto.contact.force_model import contact_force
from drake_softcto.contact.material import MaterialParameters
from drake_softcto.paper import layout as L
from drake_softcto.paper.diagram import make_dynamics_diagram
from drake_softcto.paper.dynamics import (
    DiscreteDynamics,
    max_stable_time_step,
    seed_autodiff,
)
from drake_softcto.robot.arm_dynamics import ParallelArmLinearizer
from drake_softcto.robot.models import make_arm_plant
from drake_softcto.robot.tool import ToolParameters
from drake_softcto.robot.tool_contact_step import (
    _inverse3,
    tool_contact_derivatives,
    tool_contact_step,
)
from drake_softcto.robot.tool_dynamics import (
    ToolInertia,
    angular_velocity_from_rpy_rates,
    mobilities,
    rotation_from_rpy,
    rpy_accelerations,
    tool_accelerations,
    tool_kinematics,
)

TOOL = ToolParameters()
MATERIAL = MaterialParameters()
CONTACT = MATERIAL.contact_parameters(TOOL.radius, TOOL.mass)
INERTIA = ToolInertia.from_parameters(TOOL)
SURFACE_Z = 0.1
N_KNOTS = 5


def _states(rng, n):
    """Random but physical states: the tool in contact, sliding."""
    x = np.zeros((n, L.NX))
    u = np.zeros((n, L.NU))
    for i in range(n):
        x[i, L.Q] = rng.uniform(-1.2, 1.2, 7)
        x[i, L.V] = rng.normal(0.0, 0.3, 7)
        x[i, L.RPY] = rng.normal(0.0, 0.05, 3)
        x[i, L.RPY_DOT] = rng.normal(0.0, 0.1, 3)
        v = np.array([rng.normal(0, 0.06), rng.normal(0, 0.06),
                      rng.normal(0, 0.002)])
        F_z = rng.uniform(2.0, 6.0)
        d = hertz.indentation_depth(F_z, MATERIAL.reduced_modulus,
                                    TOOL.radius)
        x[i, L.P_E] = [0.55, 0.0, SURFACE_Z - d]
        x[i, L.V_E] = v
        x[i, L.F] = ops.stack(contact_force(F_z, ops.as_vec3(v),
                                            (0.0, 0.0, 1.0), 8.0, CONTACT))
        f_B = -x[i, L.F] + TOOL.mass * np.array([0, 0, 9.81])
        u[i, L.W_U] = np.concatenate([rng.normal(0, 0.02, 3),
                                      f_B + rng.normal(0, 0.3, 3)])
        u[i, L.TAU_U] = rng.normal(0.0, 10.0, 7)
    return x, u


@pytest.fixture(scope="module")
def dynamics():
    dyn = DiscreteDynamics(make_arm_plant(TOOL), CONTACT, 0.02, N_KNOTS,
                           kappa=np.linspace(-15, 15, N_KNOTS),
                           kappa_rate=np.full(N_KNOTS, 2.0))
    yield dyn
    dyn.close()


def _fd_jacobian(dyn, x, u, knot):
    z0 = np.concatenate([x, u])
    J = np.zeros((L.NX, L.NX + L.NU))
    for j in range(z0.size):
        h = 1e-6 * max(1.0, abs(z0[j]))
        zp, zm = z0.copy(), z0.copy()
        zp[j] += h
        zm[j] -= h
        J[:, j] = (dyn.step(zp[:L.NX], zp[L.NX:], knot)
                   - dyn.step(zm[:L.NX], zm[L.NX:], knot)) / (2 * h)
    return J


BLOCKS = {
    "arm/x": (L.ARM, slice(0, 14)), "arm/W": (L.ARM, slice(29, 35)),
    "arm/tau": (L.ARM, slice(35, 42)), "tool/x": (L.TOOL, slice(14, 29)),
    "tool/W": (L.TOOL, slice(29, 35)),
}


def _check_jacobians(dyn, x, u):
    """Every block of the step's Jacobians against central differences,
    and the blocks' decoupling; returns the linearization."""
    lin = dyn.linearize(x, u[:N_KNOTS])
    for i in range(N_KNOTS):
        fast = np.hstack([lin.F_x[i], lin.F_u[i]])
        fd = _fd_jacobian(dyn, x[i], u[i], i)
        for name, (rows, cols) in BLOCKS.items():
            err = np.linalg.norm(fast[rows, cols] - fd[rows, cols]) / (
                np.linalg.norm(fd[rows, cols]))
            assert err < 1e-5, (i, name, err)
        # The blocks are decoupled: arm rows see no tool state, tool rows
        # neither arm states nor joint torques.
        assert np.all(fast[L.ARM, 14:29] == 0.0)
        assert np.all(fast[L.TOOL, :14] == 0.0)
        assert np.all(fast[L.TOOL, 35:] == 0.0)
    return lin


def test_jacobians_against_central_differences(dynamics):
    rng = np.random.default_rng(7)
    x, u = _states(rng, N_KNOTS + 1)
    _check_jacobians(dynamics, x, u)


def test_naive_autodiff_matches_and_values_agree(dynamics):
    rng = np.random.default_rng(8)
    x, u = _states(rng, 3)
    F_x, F_u = dynamics.linearize_naive(x[:2], u[:2])
    lin = dynamics.linearize(x, u[:2])
    for i in range(2):
        np.testing.assert_allclose(F_x[i], lin.F_x[i], rtol=1e-9,
                                   atol=1e-9 * np.abs(lin.F_x[i]).max())
        np.testing.assert_allclose(F_u[i], lin.F_u[i], rtol=1e-9,
                                   atol=1e-9 * np.abs(lin.F_u[i]).max())
        # AutoDiff and float values of the step agree to 1e-12.
        naive = dynamics._naive
        x_ad, u_ad = seed_autodiff(x[i], u[i])
        context = naive._contexts[i]
        context.SetContinuousState(x_ad)
        naive._ports["W_u"].FixValue(context, u_ad[L.W_U])
        naive._ports["tau_u"].FixValue(context, u_ad[L.TAU_U])
        qddot = naive.diagram.EvalTimeDerivatives(context).CopyToVector()
        x_next = dynamics.step_autodiff(x_ad, u_ad, i, qddot[L.V])
        value = ExtractValue(x_next).reshape(-1)
        expected = dynamics.step(x[i], u[i], i)
        np.testing.assert_allclose(value, expected, rtol=1e-12, atol=1e-14)


def test_arm_block_matches_drake_time_derivatives():
    robot = make_arm_plant(TOOL)
    plant = robot.plant
    dyn = DiscreteDynamics(robot, CONTACT, 0.02, 1)
    rng = np.random.default_rng(9)
    context = plant.CreateDefaultContext()
    for _ in range(4):
        q, v = rng.uniform(-1, 1, 7), rng.normal(0, 0.5, 7)
        tau = rng.uniform(-20, 20, 7)  # well inside the effort limits
        W = rng.normal(0, 3, 6)
        plant.SetPositionsAndVelocities(context, np.concatenate([q, v]))
        plant.get_actuation_input_port().FixValue(context, tau)
        force = ExternallyAppliedSpatialForce()
        force.body_index = robot.flange_body.index()
        force.p_BoBq_B = robot.flange_frame.GetFixedPoseInBodyFrame(
        ).translation()
        force.F_Bq_W = SpatialForce(-W[:3], -W[3:])
        plant.get_applied_spatial_force_input_port().FixValue(context,
                                                              [force])
        expected = plant.EvalTimeDerivatives(context).CopyToVector()[7:]
        qddot, _ = dyn.arm.accelerations(0, q, v, W, tau)
        np.testing.assert_allclose(qddot, expected, rtol=1e-10,
                                   atol=1e-10)
    dyn.close()


def test_diagram_layout_and_scalar_conversion():
    robot = make_arm_plant(TOOL)
    diagram = make_dynamics_diagram(robot, CONTACT)
    assert diagram.CreateDefaultContext().num_continuous_states() == L.NX
    rng = np.random.default_rng(10)
    x, u = _states(rng, 1)
    context = diagram.CreateDefaultContext()
    context.SetContinuousState(x[0])
    diagram.GetInputPort("W_u").FixValue(context, u[0, L.W_U])
    diagram.GetInputPort("tau_u").FixValue(context, u[0, L.TAU_U])
    diagram.GetInputPort("kappa").FixValue(context, [8.0])
    diagram.GetInputPort("kappa_rate").FixValue(context, [0.5])
    xdot = diagram.EvalTimeDerivatives(context).CopyToVector()
    dyn = DiscreteDynamics(make_arm_plant(TOOL), CONTACT, 0.02, 1)
    qddot, _ = dyn.arm.accelerations(0, x[0, L.Q], x[0, L.V],
                                     u[0, L.W_U], u[0, L.TAU_U])
    np.testing.assert_allclose(xdot[L.Q], x[0, L.V])
    np.testing.assert_allclose(xdot[L.V], qddot, rtol=1e-10, atol=1e-10)
    y, W = x[0, L.TOOL], u[0, L.W_U]
    parts = tool_contact_derivatives(
        tuple(y[0:3]), tuple(y[3:6]), tuple(y[6:9]), tuple(y[9:12]),
        tuple(y[12:15]), tuple(W[:3]), tuple(W[3:]), 8.0, 0.5, INERTIA,
        CONTACT)
    np.testing.assert_allclose(
        xdot[L.TOOL], np.concatenate([ops.stack(p) for p in parts]),
        rtol=1e-12, atol=1e-12)
    ad = diagram.ToAutoDiffXd()
    ad_context = ad.CreateDefaultContext()
    assert ad_context.num_continuous_states() == L.NX
    dyn.close()


def test_rpy_kinematics_against_drake():
    rng = np.random.default_rng(11)
    for _ in range(5):
        rpy, rpy_dot = rng.normal(0, 0.6, 3), rng.normal(0, 1.0, 3)
        drake_rpy = RollPitchYaw(rpy)
        np.testing.assert_allclose(
            np.array(rotation_from_rpy(tuple(rpy))),
            drake_rpy.ToRotationMatrix().matrix(), atol=1e-15)
        w = angular_velocity_from_rpy_rates(tuple(rpy), tuple(rpy_dot))
        np.testing.assert_allclose(
            w, drake_rpy.CalcAngularVelocityInParentFromRpyDt(rpy_dot),
            atol=1e-14)
        w_dot = rng.normal(0, 2.0, 3)
        kin = tool_kinematics(tuple(rpy), tuple(rpy_dot), INERTIA)
        np.testing.assert_allclose(
            rpy_accelerations(tuple(rpy), kin, tuple(w_dot)),
            drake_rpy.CalcRpyDDtFromRpyDtAndAngularAccelInParent(
                rpy_dot, w_dot), rtol=1e-12, atol=1e-12)


def test_tool_accelerations_against_a_free_body_plant():
    """Newton-Euler of the tool against a floating MultibodyPlant body."""
    plant = MultibodyPlant(0.0)
    body = plant.AddRigidBody("tool", SpatialInertia.MakeFromCentralInertia(
        TOOL.mass, TOOL.p_TC, RotationalInertia(*np.diag(TOOL.I_C_T))))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(12)
    for _ in range(4):
        rpy, rpy_dot = rng.normal(0, 0.3, 3), rng.normal(0, 0.8, 3)
        tau_B, f_B, F_e = (rng.normal(0, 0.1, 3), rng.normal(0, 3, 3),
                           rng.normal(0, 3, 3))
        R = RollPitchYaw(rpy).ToRotationMatrix()
        w = RollPitchYaw(rpy).CalcAngularVelocityInParentFromRpyDt(rpy_dot)
        p_WT = np.array([0.3, -0.1, 0.4])
        plant.SetFreeBodyPose(context, body, RigidTransform(R, p_WT))
        plant.SetFreeBodySpatialVelocity(
            context, body, SpatialVelocity(w, rng.normal(0, 0.1, 3)))
        base = ExternallyAppliedSpatialForce()
        base.body_index = body.index()
        base.p_BoBq_B = np.zeros(3)
        base.F_Bq_W = SpatialForce(tau_B, f_B)
        tip = ExternallyAppliedSpatialForce()
        tip.body_index = body.index()
        tip.p_BoBq_B = TOOL.p_TE
        tip.F_Bq_W = SpatialForce(np.zeros(3), F_e)
        plant.get_applied_spatial_force_input_port().FixValue(
            context, [base, tip])
        accel = plant.EvalBodySpatialAccelerationInWorld(context, body)
        # Tip acceleration from the body's spatial acceleration.
        r = R.matrix() @ TOOL.p_TE
        a_tip = (accel.translational() + np.cross(accel.rotational(), r)
                 + np.cross(w, np.cross(w, r)))
        kin = tool_kinematics(tuple(rpy), tuple(rpy_dot), INERTIA)
        a_E, w_dot = tool_accelerations(kin, INERTIA, tuple(tau_B),
                                        tuple(f_B), tuple(F_e))
        np.testing.assert_allclose(w_dot, accel.rotational(), rtol=1e-10,
                                   atol=1e-10)
        np.testing.assert_allclose(a_E, a_tip, rtol=1e-10, atol=1e-10)


def test_mobilities_are_the_derivatives_of_the_accelerations():
    """``(A, A_w)`` against central differences of ``(a_E, w_dot)`` in
    the contact force (affine, so to round-off); ``A`` symmetric."""
    rng = np.random.default_rng(5)
    for _ in range(3):
        kin = tool_kinematics(tuple(rng.normal(0, 0.3, 3)),
                              tuple(rng.normal(0, 0.8, 3)), INERTIA)
        tau_B, f_B = tuple(rng.normal(0, 0.1, 3)), tuple(rng.normal(0, 3, 3))
        F_e = rng.normal(0, 3, 3)
        A, A_w = (np.array(m) for m in mobilities(kin, INERTIA))
        h = 1e-3
        for j in range(3):
            e = h * np.eye(3)[j]
            plus = tool_accelerations(kin, INERTIA, tau_B, f_B,
                                      tuple(F_e + e))
            minus = tool_accelerations(kin, INERTIA, tau_B, f_B,
                                       tuple(F_e - e))
            np.testing.assert_allclose(
                (np.array(plus[0]) - minus[0]) / (2 * h), A[:, j],
                rtol=1e-8, atol=1e-8)
            np.testing.assert_allclose(
                (np.array(plus[1]) - minus[1]) / (2 * h), A_w[:, j],
                rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(A, A.T, rtol=1e-12, atol=1e-12)
        m = A + rng.normal(0, 1.0, (3, 3))  # not symmetric
        np.testing.assert_allclose(np.array(_inverse3(tuple(map(tuple, m)))),
                                   np.linalg.inv(m), rtol=1e-10, atol=1e-12)


def test_tool_falling_under_gravity():
    dt, n = 0.01, 30
    y = [(0.5, 0.0, 0.5), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
         (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)]
    z0 = y[0][2]
    for _ in range(n):
        y = tool_contact_step(*y, (0.0,) * 3, (0.0,) * 3, 0.0, 0.0, dt,
                              INERTIA, CONTACT)
    # Semi-implicit Euler: z_n = z_0 - g dt^2 n (n + 1) / 2, exactly.
    assert y[0][2] == pytest.approx(z0 - 9.81 * dt**2 * n * (n + 1) / 2,
                                    rel=1e-12)
    assert y[2][2] == pytest.approx(-9.81 * dt * n, rel=1e-12)
    assert y[4] == (0.0, 0.0, 0.0)


def test_arm_energy_is_conserved_without_damping():
    def energy_drift(dt, steps):
        robot = make_arm_plant(TOOL)
        dyn = DiscreteDynamics(robot, CONTACT, dt, steps)
        plant = robot.plant
        for k in range(steps + 1):
            for j in plant.GetJointIndices(robot.iiwa):
                joint = plant.get_joint(j)
                if joint.num_velocities() == 1:
                    joint.SetDampingVector(dyn.arm.context(k), [0.0])
        x = np.zeros(L.NX)
        x[L.Q] = [0.3, 0.8, -0.4, -1.2, 0.2, 0.9, 0.0]
        x[L.V] = [0.1, -0.2, 0.3, 0.1, -0.1, 0.2, 0.4]
        x_trj = dyn.rollout(x, np.zeros((steps, L.NU)))
        kinetic, potential = [], []
        for k in range(steps + 1):
            context = dyn.arm.context(k)
            plant.SetPositionsAndVelocities(context, x_trj[k, :14])
            kinetic.append(plant.CalcKineticEnergy(context))
            potential.append(plant.CalcPotentialEnergy(context))
        dyn.close()
        total = np.array(kinetic) + np.array(potential)
        swing = np.max(np.abs(np.array(potential) - potential[0]))
        return np.max(np.abs(total - total[0])), swing

    coarse, swing = energy_drift(0.004, 100)
    fine, _ = energy_drift(0.002, 200)
    # Bounded O(dt) error of the symplectic step: halving dt halves it,
    # and it is a small fraction of the energy exchanged.
    assert 1.6 < coarse / fine < 2.6
    assert coarse < 0.02 * swing


def test_normal_force_stays_consistent_with_depth():
    dt, n = 0.02, 150
    d0 = hertz.indentation_depth(3.0, MATERIAL.reduced_modulus,
                                 TOOL.radius)
    F0 = (0.0, 0.0, 3.0)
    y = [(0.55, 0.0, SURFACE_Z - d0), (0.0,) * 3, (0.0,) * 3, (0.0,) * 3,
         F0]
    worst = 0.0
    for k in range(n):
        # Press harder, then slide and release a little.
        push = 3.0 + 2.0 * np.sin(0.02 * k * np.pi)
        f_B = (0.5 * np.sin(0.05 * k), 0.0, -push + TOOL.mass * 9.81)
        # The free tool balanced on its tip tilts over unless held: a PD
        # torque on its orientation stands in for the arm.
        tau_B = tuple(-2.0 * a - 0.2 * b for a, b in zip(y[1], y[3],
                                                          strict=True))
        y = tool_contact_step(*y, tau_B, f_B, 0.0, 0.0, dt, INERTIA,
                              CONTACT)
        depth = SURFACE_Z - y[0][2]
        expected = hertz.normal_force_from_depth(
            depth, MATERIAL.reduced_modulus, TOOL.radius)
        worst = max(worst, abs(y[4][2] - expected) / expected)
    assert worst < 1e-3


def test_time_step_beyond_the_bound_is_refused():
    bound = max_stable_time_step(INERTIA, CONTACT, 6.0)
    assert 0.05 < bound < 0.2
    with pytest.raises(ValueError, match="solver.dt"):
        DiscreteDynamics(make_arm_plant(TOOL), CONTACT, 1.5 * bound, 3)
    with pytest.raises(ValueError, match="solver.dt"):
        DiscreteDynamics(make_arm_plant(TOOL), CONTACT, -0.01, 3)


@pytest.mark.parametrize("dt", [0.005, 0.05, 0.09])
def test_step_adds_no_spurious_growth(dt):
    """Discrete spectral radius <= exp(max Re(lambda) dt) of the flow."""
    rng = np.random.default_rng(13)
    x, u = _states(rng, 4)
    for i in range(4):
        z = np.concatenate([x[i, L.TOOL], u[i, L.W_U]])[None, :]
        s = BatchDual.seed(z)
        args = [tuple(s[a:a + 3]) for a in range(0, 21, 3)]
        rates = tool_contact_derivatives(*args, 8.0, 0.0, INERTIA, CONTACT)
        A = BatchDual.jacobian([c for p in rates for c in p])[0][:, :15]
        step = tool_contact_step(*args, 8.0, 0.0, dt, INERTIA, CONTACT)
        J = BatchDual.jacobian([c for p in step for c in p])[0][:, :15]
        growth = np.exp(np.max(np.linalg.eigvals(A).real) * dt)
        assert np.max(np.abs(np.linalg.eigvals(J))) <= growth * (1 + 1e-6)


def test_parallel_workers_give_the_inline_result(dynamics):
    rng = np.random.default_rng(14)
    x, u = _states(rng, 12)
    inline = dynamics.arm.linearize(range(12), x[:, L.Q], x[:, L.V],
                                    u[:, L.W_U], u[:, L.TAU_U])
    parallel = ParallelArmLinearizer(dynamics.arm, workers=2)
    try:
        result = parallel.linearize(x[:, L.Q], x[:, L.V], u[:, L.W_U],
                                    u[:, L.TAU_U])
    finally:
        parallel.close()
    for name in ("qddot_x", "qddot_W", "p_WE_x", "V_WE_x"):
        np.testing.assert_allclose(getattr(result, name),
                                   getattr(inline, name), rtol=1e-12)


def test_autodiff_contact_step_derivatives_match_batch_dual():
    rng = np.random.default_rng(15)
    x, u = _states(rng, 1)
    z = np.concatenate([x[0, L.TOOL], u[0, L.W_U]])
    ad = [AutoDiffXd(z[j], np.eye(21)[j]) for j in range(21)]
    args = [tuple(ad[a:a + 3]) for a in range(0, 21, 3)]
    out = tool_contact_step(*args, 5.0, 0.0, 0.03, INERTIA, CONTACT)
    jac_ad = ExtractGradient(np.array([c for p in out for c in p]))
    s = BatchDual.seed(z[None, :])
    out = tool_contact_step(*[tuple(s[a:a + 3]) for a in range(0, 21, 3)],
                            5.0, 0.0, 0.03, INERTIA, CONTACT)
    jac = BatchDual.jacobian([c for p in out for c in p])[0]
    np.testing.assert_allclose(jac_ad, jac, rtol=1e-9,
                               atol=1e-10 * np.abs(jac).max())


def test_second_derivatives_against_second_differences(dynamics):
    rng = np.random.default_rng(11)
    x, u = _states(rng, N_KNOTS + 1)
    F_xx, F_ux, F_uu = dynamics.hessians(x, u[:N_KNOTS])
    assert np.allclose(F_xx, F_xx.transpose(0, 1, 3, 2))
    for i in range(N_KNOTS):
        dx = rng.normal(size=L.NX) * 1e-2
        dx[L.P_E] *= 0.01  # stay in contact
        du = rng.normal(size=L.NU)
        h = 1e-3  # truncation O(h^2) ~ 1e-4 relative here
        f = [dynamics.step(x[i] + s * h * dx, u[i] + s * h * du, i)
             for s in (-1.0, 0.0, 1.0)]
        second_difference = (f[0] - 2.0 * f[1] + f[2]) / h**2
        quadratic_form = (np.einsum("kab,a,b->k", F_xx[i], dx, dx)
                          + 2.0 * np.einsum("kab,a,b->k", F_ux[i], du, dx)
                          + np.einsum("kab,a,b->k", F_uu[i], du, du))
        err = np.linalg.norm(quadratic_form - second_difference)
        assert err < 2e-3 * np.linalg.norm(second_difference), (i, err)


def test_the_step_does_not_depend_on_its_warm_start():
    rng = np.random.default_rng(5)
    x, u = _states(rng, 4)
    for i in range(4):
        y, W = x[i, L.TOOL], u[i, L.W_U]

        def step(guess, y=y, W=W):
            out = tool_contact_step(
                tuple(y[0:3]), tuple(y[3:6]), tuple(y[6:9]),
                tuple(y[9:12]), tuple(y[12:15]), tuple(W[0:3]),
                tuple(W[3:6]), 8.0, 0.0, 0.02, INERTIA, CONTACT,
                v_guess=guess)
            return np.concatenate([np.asarray(part, float) for part in out])

        reference = step(None)
        # Warm starts from other states, some lifting the tip off the pad.
        for scale in (1e-3, 0.1, 1.0):
            for _ in range(10):
                guess = tuple(y[6:9] + rng.normal(size=3) * scale)
                np.testing.assert_allclose(step(guess), reference,
                                           rtol=1e-9, atol=1e-11)


def test_linearly_implicit_tool_step_jacobians_and_cost():
    """``contact_step: linearly_implicit`` on the paper's model: its own
    Jacobians against central differences; one solve, no loop."""
    dyn = DiscreteDynamics(make_arm_plant(TOOL), CONTACT, 0.02, N_KNOTS,
                           kappa=np.linspace(-15, 15, N_KNOTS),
                           kappa_rate=np.full(N_KNOTS, 2.0),
                           contact_step="linearly_implicit")
    try:
        rng = np.random.default_rng(8)
        x, u = _states(rng, N_KNOTS + 1)
        lin = _check_jacobians(dyn, x, u)
        for i in range(N_KNOTS):
            assert np.allclose(lin.x_next[i], dyn.step(x[i], u[i], i))
    finally:
        dyn.close()
    with pytest.raises(ValueError, match="model.contact_step"):
        DiscreteDynamics(make_arm_plant(TOOL), CONTACT, 0.02, 2,
                         contact_step="newton")
