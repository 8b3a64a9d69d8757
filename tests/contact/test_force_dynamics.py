"""Derivative forms against finite differences of the static relations."""

import numpy as np
import pytest

from drake_softcto.autodiff import BatchDual, ops
from drake_softcto.contact import (
    ContactParameters,
    HertzModel,
    HuntCrossleyModel,
    KelvinVoigtModel,
    hertz,
)
from drake_softcto.contact.force_model import (
    contact_force,
    contact_force_rate,
    contact_force_rate_coefficients,
    contact_force_with_partials,
)

E_STAR = hertz.reduced_modulus(80e3, 0.49)
R, NU, MU, KD, M = 0.04, 0.49, 0.4512, 13.1315, 0.3
H = 1e-6  # central-difference step in time [s]


def _central(f, t, h=H):
    return (np.asarray(f(t + h)) - np.asarray(f(t - h))) / (2 * h)


def _depth(t):
    return 3e-3 + 5e-4 * np.sin(2.0 * t)


def _depth_rate(t):
    return 1e-3 * np.cos(2.0 * t)


def test_normal_stiffness_is_slope_of_force_depth():
    d = 3e-3
    fd = _central(lambda x: hertz.normal_force_from_depth(x, E_STAR, R), d,
                  1e-8)
    force = hertz.normal_force_from_depth(d, E_STAR, R)
    assert hertz.normal_stiffness(force, E_STAR, R) == pytest.approx(
        fd, rel=1e-7)


def test_normal_and_depth_rates_along_a_motion():
    t = 0.3
    def force(s):
        return hertz.normal_force_from_depth(_depth(s), E_STAR, R)

    F_dot_fd = _central(force, t)
    F_dot = hertz.normal_force_rate(force(t), _depth_rate(t), E_STAR, R)
    assert F_dot == pytest.approx(F_dot_fd, rel=1e-7)
    assert hertz.depth_rate(force(t), F_dot, E_STAR, R) == pytest.approx(
        _depth_rate(t), rel=1e-12)


def test_friction_force_rate_along_a_motion():
    def speed(s):
        return 0.05 + 0.02 * np.sin(3.0 * s)

    def speed_rate(s):
        return 0.06 * np.cos(3.0 * s)

    def force(s):
        return hertz.normal_force_from_depth(_depth(s), E_STAR, R)

    def friction(s):
        return hertz.friction_force(force(s), _depth(s), R, NU, MU, KD,
                                    speed(s))

    t = 0.7
    F_dot = hertz.normal_force_rate(force(t), _depth_rate(t), E_STAR, R)
    rate = hertz.friction_force_rate(force(t), F_dot, _depth(t),
                                     _depth_rate(t), R, NU, MU, KD,
                                     speed_rate(t))
    assert rate == pytest.approx(_central(friction, t), rel=1e-7)


def test_lateral_force_rate_along_a_motion():
    def speed(s):
        return 0.05 + 0.02 * np.sin(3.0 * s)

    def kappa(s):
        return 20.0 * np.cos(s)

    t = 0.4
    rate = hertz.lateral_force_rate(M, speed(t), 0.06 * np.cos(3.0 * t),
                                    kappa(t), -20.0 * np.sin(t))
    fd = _central(lambda s: hertz.lateral_force(M, speed(s), kappa(s)), t)
    assert rate == pytest.approx(fd, rel=1e-7)


LAWS = {
    "hertz": HertzModel(E_STAR, R),
    "kelvin_voigt": KelvinVoigtModel(1500.0, 20.0),
    "hunt_crossley": HuntCrossleyModel(2.0e5, 1.7, 300.0),
}


def _path(t):
    """A curved, speeding-up, pressing motion of the contact point."""
    p = np.array([0.1 * np.sin(0.8 * t) + 0.02 * t,
                  0.05 * (1 - np.cos(1.1 * t)), -_depth(t)])
    return p


def _velocity(t):
    return _central(_path, t, 1e-5)


def _acceleration(t):
    return _central(_velocity, t, 1e-4)


@pytest.mark.parametrize("law_name", sorted(LAWS))
def test_vector_force_rate_is_derivative_of_force(law_name):
    params = ContactParameters(LAWS[law_name], MU, KD, NU, R, M)
    N = (0.0, 0.0, 1.0)
    def kappa(s):
        return 15.0 * np.sin(0.5 * s)

    def kappa_rate(s):
        return 7.5 * np.cos(0.5 * s)

    def force(s):
        v = ops.as_vec3(_velocity(s))
        # The normal force follows the law at the geometric depth.
        F_z = params.normal_model.force(_depth(s), -v[2])
        return ops.stack(contact_force(F_z, v, N, kappa(s), params))

    for t in (0.3, 1.2, 2.5):
        v = ops.as_vec3(_velocity(t))
        a = ops.as_vec3(_acceleration(t))
        F = force(t)
        rate = ops.stack(contact_force_rate(F[2], v, a, N, kappa(t),
                                            kappa_rate(t), params))
        fd = _central(force, t, 1e-4)
        np.testing.assert_allclose(rate, fd, rtol=2e-5,
                                   atol=2e-5 * np.abs(fd).max())


@pytest.mark.parametrize("law_name", sorted(LAWS))
def test_force_with_partials_against_central_differences(law_name):
    """``contact_force_with_partials``: the force is ``contact_force``'s
    to round-off, its partials central differences in ``F_z`` and ``v``
    (a tilted normal; floats), and none off contact."""
    params = ContactParameters(LAWS[law_name], MU, KD, NU, R, M)
    N = tuple(np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0]))
    F_z, v, kappa = 4.0, (0.03, -0.02, -1e-3), 12.0
    F, d_dFz, d_dv = contact_force_with_partials(F_z, v, N, kappa, params)
    np.testing.assert_allclose(F, contact_force(F_z, v, N, kappa, params),
                               rtol=1e-14, atol=1e-14)

    def f(F_z_, v_):
        return np.array(contact_force(F_z_, tuple(v_), N, kappa, params))

    h = 1e-6
    np.testing.assert_allclose(d_dFz, (f(F_z + h, v) - f(F_z - h, v))
                               / (2 * h), rtol=1e-6, atol=1e-8)
    fd = np.column_stack([(f(F_z, v + h * e) - f(F_z, v - h * e)) / (2 * h)
                          for e in np.eye(3)])
    np.testing.assert_allclose(d_dv, fd, rtol=1e-6, atol=1e-6)
    off = contact_force_with_partials(-1.0, v, N, kappa, params)
    assert np.all(np.array(off[0]) == 0.0) and np.all(
        np.array(off[2]) == 0.0)


def test_affine_decomposition_is_exact():
    params = ContactParameters(LAWS["hertz"], MU, KD, NU, R, M)
    N = (0.0, 0.0, 1.0)
    v = (0.04, -0.02, 0.003)
    G_a, G_n, g_0, active = contact_force_rate_coefficients(
        4.0, v, N, 12.0, -3.0, params)
    assert active
    rng = np.random.default_rng(0)
    for _ in range(3):
        a = tuple(rng.normal(size=3))
        direct = ops.stack(contact_force_rate(4.0, v, a, N, 12.0, -3.0,
                                              params))
        affine = (np.array(G_a) @ np.array(a) + v[2] * np.array(G_n)
                  + np.array(g_0))
        np.testing.assert_allclose(direct, affine, rtol=1e-13)


def test_lost_contact_has_zero_force_and_rate():
    params = ContactParameters(LAWS["hertz"], MU, KD, NU, R, M)
    N = (0.0, 0.0, 1.0)
    for F_z in (0.0, -1.0):
        assert ops.stack(contact_force(F_z, (0.1, 0, 0), N, 5.0,
                                       params)).tolist() == [0, 0, 0]
        rate = contact_force_rate(F_z, (0.1, 0.0, -0.1), (1.0, 2.0, 3.0), N,
                                  5.0, 1.0, params)
        assert ops.stack(rate).tolist() == [0.0, 0.0, 0.0]


def test_batch_dual_matches_scalar_evaluation():
    params = ContactParameters(LAWS["hunt_crossley"], MU, KD, NU, R, M)
    rng = np.random.default_rng(1)
    n = 5
    values = np.column_stack([
        rng.uniform(1, 8, n),  # F_z
        rng.normal(0, 0.05, (n, 3)),  # v
        rng.normal(0, 0.5, (n, 3)),  # a
    ])
    seeded = BatchDual.seed(values)
    F_z, v, a = seeded[0], tuple(seeded[1:4]), tuple(seeded[4:7])
    out = contact_force_rate(F_z, v, a, (0.0, 0.0, 1.0), 8.0, 0.0, params)
    jac = BatchDual.jacobian(list(out))
    vals = BatchDual.values(list(out))

    def f(x):
        return ops.stack(contact_force_rate(
            x[0], tuple(x[1:4]), tuple(x[4:7]), (0.0, 0.0, 1.0), 8.0, 0.0,
            params))

    for i in range(n):
        np.testing.assert_allclose(vals[i], f(values[i]), rtol=1e-14)
        fd = np.column_stack([
            (f(values[i] + h) - f(values[i] - h)) / (2 * 1e-7)
            for h in 1e-7 * np.eye(7)])
        np.testing.assert_allclose(jac[i], fd, rtol=1e-5,
                                   atol=1e-6 * np.abs(fd).max())


@pytest.mark.parametrize("call, name", [
    (lambda: ContactParameters(LAWS["hertz"], -0.1, KD, NU, R, M),
     "friction_coefficient"),
    (lambda: ContactParameters(LAWS["hertz"], MU, -1.0, NU, R, M),
     "damping"),
    (lambda: ContactParameters(LAWS["hertz"], MU, KD, 0.6, R, M),
     "poisson_ratio"),
    (lambda: ContactParameters(LAWS["hertz"], MU, KD, NU, 0.0, M), "radius"),
    (lambda: ContactParameters(LAWS["hertz"], MU, KD, NU, R, 0.0),
     "tool_mass"),
    (lambda: HertzModel(0.0, R), "reduced_modulus"),
    (lambda: KelvinVoigtModel(-1.0), "stiffness_coefficient"),
    (lambda: HuntCrossleyModel(1e5, 0.5), "exponent"),
])
def test_bad_parameters_are_refused(call, name):
    with pytest.raises(ValueError, match=name):
        call()
