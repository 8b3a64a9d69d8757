"""Curved contact surfaces: geometry, paths on them and Hertz theory of
two curved bodies (:mod:`drake_softcto.contact.surfaces`)."""

import math

import numpy as np
import pytest
from scipy import integrate

from drake_softcto.contact.surfaces import (
    Surface,
    elliptical_effective_radius,
    equivalent_sphere_radius,
    frame_at,
    geodesic_curvature,
    hertz_effective_radius,
)

SPHERE = Surface("sphere", 0.3, (0.55, 0.0, -0.2))
CYLINDER = Surface("cylinder", 0.12, (0.55, 0.0, -0.02), (1.0, 0.2, 0.0))


@pytest.mark.parametrize("surface", [SPHERE, CYLINDER], ids=["sphere",
                                                             "cylinder"])
def test_frame_is_the_signed_distance_gradient(surface):
    """``N = grad phi`` and ``dN/dp`` against central differences, and
    the compiled frame equal to the NumPy one."""
    rng = np.random.default_rng(0)
    p = surface.top + rng.normal(0.0, 0.03, (5, 3))
    phi, N, dN = surface.frame(p)
    h = 1e-6
    for i in range(5):
        grad = np.array([(surface.frame(p[i] + h * e)[0][0]
                          - surface.frame(p[i] - h * e)[0][0]) / (2 * h)
                         for e in np.eye(3)])
        assert np.allclose(grad, N[i], atol=1e-8)
        jac = np.stack([(surface.frame(p[i] + h * e)[1][0]
                         - surface.frame(p[i] - h * e)[1][0]) / (2 * h)
                        for e in np.eye(3)], axis=1)
        assert np.allclose(jac, dN[i], atol=1e-6)
        N_c, dN_c = np.empty(3), np.empty((3, 3))
        inv = frame_at(surface.parameters(), p[i], N_c, dN_c)
        assert np.allclose(N_c, N[i], atol=1e-15)
        assert np.allclose(dN_c, dN[i], atol=1e-13)
        assert abs(1.0 / inv - surface.radius - phi[i]) < 1e-15


@pytest.mark.parametrize("surface", [SPHERE, CYLINDER], ids=["sphere",
                                                             "cylinder"])
def test_embedded_path_lies_on_the_surface_with_its_derivatives(surface):
    """The circle carried onto the surface: on it (``phi = 0``), its
    derivatives against differences in ``s``, the normal the surface's;
    on the cylinder the map is an isometry (speeds kept)."""
    s = np.linspace(0.0, 1.0, 201)
    w = 2 * math.pi

    def planar(s):
        th = w * s
        return (0.05 * np.column_stack([np.cos(th), np.sin(th)]),
                0.05 * w * np.column_stack([-np.sin(th), np.cos(th)]),
                -0.05 * w**2 * np.column_stack([np.cos(th), np.sin(th)]))

    p, d1, d2, N = surface.embed(*planar(s))
    assert np.max(np.abs(surface.frame(p)[0])) < 1e-14
    assert np.allclose(N, surface.frame(p)[1])
    h = 1e-6
    p_plus = surface.embed(*planar(s + h))[0]
    p_minus = surface.embed(*planar(s - h))[0]
    assert np.allclose((p_plus - p_minus) / (2 * h), d1, atol=1e-7)
    d1_plus = surface.embed(*planar(s + h))[1]
    d1_minus = surface.embed(*planar(s - h))[1]
    assert np.allclose((d1_plus - d1_minus) / (2 * h), d2, atol=1e-5)
    speed = np.linalg.norm(d1, axis=1)
    if surface.kind == "cylinder":
        assert np.allclose(speed, 0.05 * w, rtol=1e-12)
    else:  # the central projection: slower away from the top
        assert np.all(speed < 0.05 * w) and np.all(speed > 0.98 * 0.05 * w)


def test_geodesic_curvature_of_known_curves():
    """A plane circle: 1/r; a line along the cylinder's axis: 0; the
    sphere's circle about its top (a latitude at polar angle alpha,
    ``tan alpha = r / R`` under the central projection): cot(alpha) / R."""
    s = np.linspace(0.0, 1.0, 50)
    th = 2 * math.pi * s
    r = 0.05
    xy = r * np.column_stack([np.cos(th), np.sin(th)])
    d1 = r * 2 * math.pi * np.column_stack([-np.sin(th), np.cos(th)])
    d2 = -(2 * math.pi) ** 2 * xy
    plane = Surface()
    k = geodesic_curvature(*_on(plane, xy, d1, d2))
    assert np.allclose(k, 1.0 / r)
    alpha = math.atan(r / SPHERE.radius)
    k = geodesic_curvature(*_on(SPHERE, xy, d1, d2))
    assert np.allclose(k, 1.0 / (SPHERE.radius * math.tan(alpha)))
    axis = Surface("cylinder", 0.12, (0.55, 0.0, -0.02))
    line = np.column_stack([0.1 * s, np.zeros_like(s)])
    k = geodesic_curvature(*_on(axis, line, np.tile([0.1, 0.0], (50, 1)),
                                np.zeros((50, 2))))
    assert np.max(np.abs(k)) < 1e-12


def _on(surface, xy, d1, d2):
    p, P1, P2, N = surface.embed(xy, d1, d2)
    return N, P1, P2


def test_local_frames_and_their_rates():
    """``R_WS`` is a rotation with ``N`` as its third column; its angular
    velocity against differences of the frames along a moving point."""
    t = np.linspace(0.0, 1.0, 2001)
    xy = np.column_stack([0.05 * np.sin(3 * t), 0.04 * np.cos(2 * t)])
    v2 = np.column_stack([0.15 * np.cos(3 * t), -0.08 * np.sin(2 * t)])
    for surface in (SPHERE, CYLINDER):
        p, v, _, N = surface.embed(xy, v2, np.zeros_like(xy))
        R = surface.local_frames(N)
        assert np.allclose(R @ np.swapaxes(R, 1, 2), np.eye(3), atol=1e-12)
        assert np.allclose(np.linalg.det(R), 1.0)
        assert np.allclose(R[:, :, 2], N)
        w = surface.frame_rates(p, v)
        dt = t[1] - t[0]
        dR = (R[2:] - R[:-2]) / (2 * dt)
        W = dR @ np.swapaxes(R[1:-1], 1, 2)  # [w]x
        w_fd = np.column_stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]])
        assert np.allclose(w_fd, w[1:-1], atol=1e-5)


def test_elliptical_hertz_contact_against_the_pressure_integrals():
    """The exact elliptical contact (Johnson Sec. 4.2) checked by
    integrating the Hertz pressure ``p0 sqrt(1 - x^2/a^2 - y^2/b^2)``
    over the half-space's Green's function ``1 / (pi E* r)``: the
    approach ``d`` at the centre, and the gap closing as ``A x^2`` and
    ``B y^2`` inside the contact (the relative curvatures)."""
    R1, R2 = 0.04, 0.04 * 0.12 / 0.16  # a 40 mm sphere on a 120 mm cylinder
    R_e, ratio = elliptical_effective_radius(R1, R2)
    A, B = 0.5 / R1, 0.5 / R2
    E_star, P = 1.0e5, 5.0
    m = 1.0 - ratio**2
    from scipy.special import ellipe, ellipk

    K, E = ellipk(m), ellipe(m)
    a = (P * (K - E) / (2.0 / 3.0 * math.pi * A * E_star * m)) ** (1 / 3)
    b = ratio * a
    p0 = 3.0 * P / (2.0 * math.pi * a * b)

    def displacement(x0, y0):
        def inner(theta):
            c, s = math.cos(theta), math.sin(theta)
            # |x0 + rho u|^2 in the ellipse's metric: alpha rho^2 + 2 beta
            # rho + gamma, positive-definite in rho, 1 at the boundary.
            alpha = (c / a) ** 2 + (s / b) ** 2
            beta = x0 * c / a**2 + y0 * s / b**2
            gamma = (x0 / a) ** 2 + (y0 / b) ** 2
            rho_max = (-beta + math.sqrt(beta**2 + alpha * (1 - gamma))
                       ) / alpha
            return integrate.quad(lambda rho: math.sqrt(max(
                1.0 - (alpha * rho**2 + 2 * beta * rho + gamma), 0.0)),
                0.0, rho_max, epsabs=1e-13)[0]

        return p0 / (math.pi * E_star) * integrate.quad(
            inner, 0.0, 2 * math.pi, limit=200, epsabs=1e-13)[0]

    d = displacement(0.0, 0.0)
    assert abs(d - (9 * P**2 / (16 * E_star**2 * R_e)) ** (1 / 3)) < 1e-6 * d
    x, y = 0.5 * a, 0.5 * b
    assert abs((d - displacement(x, 0.0)) - A * x**2) < 1e-5 * A * x**2
    assert abs((d - displacement(0.0, y)) - B * y**2) < 1e-5 * B * y**2


def test_equivalent_sphere_approximation_error():
    """Johnson's ``R_e ~ sqrt(R' R'')`` against the exact elliptical
    contact: the force at a given depth (``~ sqrt(R_e)``) within 0.2 %
    for the 40 mm tool on the 120 mm cylinder (curvature ratio 1.33),
    5.1 % at ratio 5 (it is not used); the sphere limit exact."""
    def force_error(R1, R2):
        exact, _ = elliptical_effective_radius(R1, R2)
        return abs(math.sqrt(equivalent_sphere_radius(R1, R2) / exact) - 1)

    assert force_error(0.04, 0.03) < 2e-3
    assert 0.05 < force_error(1.0, 0.2) < 0.052
    assert elliptical_effective_radius(0.05, 0.05) == (0.05, 1.0)
    for d in (1e-7, 1e-6, 2e-6, 1e-4):  # both sides of the series switch
        R_e = elliptical_effective_radius(0.05, 0.05 * (1 - d))[0]
        assert abs(R_e / (0.05 * math.sqrt(1 - d)) - 1) < 1e-9
    assert hertz_effective_radius(0.04, Surface()) == 0.04
    assert math.isclose(hertz_effective_radius(0.04, SPHERE),
                        0.04 * 0.3 / 0.34)
    assert hertz_effective_radius(0.04, CYLINDER) == pytest.approx(
        elliptical_effective_radius(0.04, 0.04 * 0.12 / 0.16)[0])


@pytest.mark.parametrize("kind, kwargs, message", [
    ("cone", {}, "surface.kind must be plane, sphere or cylinder"),
    ("sphere", {"radius": -1.0}, "surface.radius must be > 0"),
    ("cylinder", {"radius": 0.1, "axis": (0.0, 0.0, 1.0)},
     "surface.axis must be a nonzero vector not along z"),
])
def test_bad_surfaces_are_refused(kind, kwargs, message):
    with pytest.raises(ValueError, match=message):
        Surface(kind, **kwargs)
