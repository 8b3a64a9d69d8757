"""The surface the tool slides on: a plane, a sphere or a cylinder.

``surface.kind`` (:class:`Surface`): ``plane`` (today's pad, normal
``+z``), ``sphere`` (centre ``c``, radius ``R``, convex: the tool on its
outside) or ``cylinder`` (a point ``c`` on its axis, unit axis ``a``,
radius ``R``, the tool on its outside). For a point ``p`` near the
surface (the tool's tip, on its axis):

* the signed distance ``phi(p) = rho - R`` with ``rho = |p - c|``
  (sphere) or ``|P_a (p - c)|``, ``P_a = I - a a'`` (cylinder), and the
  normal ``N = grad phi``, the unit vector from the centre (or the axis)
  to ``p``; ``dN/dp = (I - N N') / rho`` (sphere) or ``(P_a - N N') /
  rho`` (cylinder), ``d rho / dp = N``;
* the depth changes at the rate ``-N(p).v`` (``d phi / dt = N.v``);
  over a step of the welded model the contact step takes the geometric
  change ``phi(p_pred) - phi(p)`` to the tip's predicted end (:mod:`~
  drake_softcto.welded.dynamics`): the first-order ``dt N.v`` alone
  misses ``dt^2/2 v' H v`` (``H = dN/dp``), 4 mm over a 4 s circle on a
  0.3 m sphere at 100 knots.

The Hertz law of a tool sphere of radius ``r`` on the surface
(:func:`hertz_effective_radius`, Johnson, *Contact Mechanics*, Sec.
4.2): on the plane ``R_e = r``; on the sphere one relative radius
``R_e = r R / (r + R)``; on the cylinder the contact is an ellipse with
principal relative radii ``R' = r`` (along the axis) and ``R'' = r R /
(r + R)``, and ``F = 4/3 E* sqrt(R_e) d^(3/2)`` holds exactly with the
load-independent ``R_e`` of :func:`elliptical_effective_radius` (the
eccentricity depends on the curvatures only, Johnson Sec. 4.2, with the
complete elliptic integrals). Johnson's equivalent sphere ``sqrt(R'
R'')`` is the approximation; its error is tested (0.17 % of the force for
the 40 mm tool on a 0.12 m cylinder, 5.1 % at a curvature ratio of 5),
not used.

Surface coordinates (:meth:`Surface.embed`): a path ``(x, y)`` drawn in
the world's x-y plane about the surface's top point ``o`` (the pad's
centre at its height; above the sphere's centre; on the cylinder's top
line above ``c``) is carried onto the surface: the plane keeps it; the
cylinder is unrolled (``x, y`` projected on the axis and across it, the
across coordinate an arc length: an isometry, speeds unchanged); the
sphere is the central projection of the tangent plane at ``o`` onto it
(``p = c + R w / |w|``, ``w = x e_x + y e_y + R e_z``): speeds along the
surface are those of the plane times ``R / |w|`` around the top and
``R^2 / |w|^2`` away from it (1.4 % and 2.7 % slower 5 cm from the top of
a 0.3 m sphere).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy import optimize, special

PLANE, SPHERE, CYLINDER = 0, 1, 2
KINDS = {"plane": PLANE, "sphere": SPHERE, "cylinder": CYLINDER}
#: Entries of :meth:`Surface.parameters`: kind, R, c (3), a (3).
NUM_PARAMETERS = 8


@dataclass(frozen=True)
class Surface:
    """A contact surface (module docstring). ``center`` is a point of the
    plane (its top point), the sphere's centre or a point on the
    cylinder's axis; ``axis`` the cylinder's (normalized here)."""

    kind: str = "plane"
    radius: float = math.inf
    center: tuple = (0.55, 0.0, 0.10)
    axis: tuple = (1.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"surface.kind must be plane, sphere or "
                             f"cylinder (got {self.kind!r})")
        if self.kind != "plane" and not (math.isfinite(self.radius)
                                         and self.radius > 0.0):
            raise ValueError(f"surface.radius must be > 0 for a "
                             f"{self.kind} (got {self.radius!r})")
        a = np.asarray(self.axis, dtype=float)
        if self.kind == "cylinder":
            norm = float(np.linalg.norm(a))
            if not norm > 0.0 or abs(a[2]) / norm > 0.999:
                raise ValueError(
                    "surface.axis must be a nonzero vector not along z "
                    f"(the tool presses from above; got {list(self.axis)})")
            object.__setattr__(self, "axis",
                               tuple(float(c) for c in a / norm))

    # -- geometry ---------------------------------------------------------
    @property
    def code(self) -> int:
        return KINDS[self.kind]

    def parameters(self) -> np.ndarray:
        """``[kind, R, c, a]`` for the compiled kernels (R = 0: plane)."""
        radius = 0.0 if self.kind == "plane" else self.radius
        return np.array([self.code, radius, *self.center, *self.axis],
                        dtype=float)

    @property
    def up(self) -> np.ndarray:
        """The cylinder's top direction ``e_z - (e_z.a) a``, normalized
        (``e_z`` for the plane and the sphere)."""
        if self.kind != "cylinder":
            return np.array([0.0, 0.0, 1.0])
        a = np.asarray(self.axis)
        u = np.array([0.0, 0.0, 1.0]) - a[2] * a
        return u / np.linalg.norm(u)

    @property
    def top(self) -> np.ndarray:
        """The point ``o`` the paths are centred on (module docstring)."""
        c = np.asarray(self.center, dtype=float)
        if self.kind == "plane":
            return c.copy()
        return c + self.radius * self.up

    def frame(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                            np.ndarray]:
        """``(phi, N, dN/dp)`` at points ``p`` (n, 3): the signed
        distance (n,), the normal (n, 3) and its derivative (n, 3, 3)."""
        p = np.atleast_2d(np.asarray(p, dtype=float))
        n = p.shape[0]
        if self.kind == "plane":
            N = np.tile([0.0, 0.0, 1.0], (n, 1))
            return p[:, 2] - self.center[2], N, np.zeros((n, 3, 3))
        r = p - np.asarray(self.center)
        P = np.eye(3)
        if self.kind == "cylinder":
            a = np.asarray(self.axis)
            P = P - np.outer(a, a)
            r = r @ P
        rho = np.linalg.norm(r, axis=1)
        N = r / rho[:, None]
        dN = (P[None] - np.einsum("ki,kj->kij", N, N)) / rho[:, None, None]
        return rho - self.radius, N, dN

    def normal(self, p: np.ndarray) -> np.ndarray:
        """The normal at points ``p`` (n, 3)."""
        return self.frame(p)[1]

    def local_frames(self, N: np.ndarray) -> np.ndarray:
        """:func:`tangent_frames` of the normals ``N`` (n, 3); the
        identity on the plane. The tool points along ``-N``: its desired
        orientation is ``R_WS`` (the tool frame's z down the tool's axis
        is the world's -z at ``R_WT = I``)."""
        N = np.atleast_2d(N)
        if self.kind == "plane":
            return np.tile(np.eye(3), (N.shape[0], 1, 1))
        return tangent_frames(N)

    def frame_rates(self, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The angular velocity (n, 3) of :meth:`local_frames` at the
        path points ``p`` moving at ``v``: ``w = 1/2 sum_i r_i x
        dr_i/dt`` over the frame's columns, with ``dN/dt = dN/dp v``,
        ``t1 = u / |u|``, ``u = e_x - (N.e_x) N``, ``t2 = N x t1``."""
        n = np.atleast_2d(p).shape[0]
        if self.kind == "plane":
            return np.zeros((n, 3))
        _, N, dN = self.frame(p)
        R = tangent_frames(N)
        t1, t2 = R[:, :, 0], R[:, :, 1]
        N_dot = np.einsum("kij,kj->ki", dN, v)
        ex = np.array([1.0, 0.0, 0.0])
        u_dot = -(N_dot @ ex)[:, None] * N - (N @ ex)[:, None] * N_dot
        norm = np.linalg.norm(ex - (N @ ex)[:, None] * N, axis=1)[:, None]
        t1_dot = (u_dot - t1 * np.sum(t1 * u_dot, axis=1)[:, None]) / norm
        t2_dot = np.cross(N_dot, t1) + np.cross(N, t1_dot)
        return 0.5 * (np.cross(t1, t1_dot) + np.cross(t2, t2_dot)
                      + np.cross(N, N_dot))

    def embed(self, xy: np.ndarray, d1: np.ndarray, d2: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A planar path and its first two derivatives in ``s`` (n, 2
        each, about :attr:`top`) carried onto the surface (module
        docstring): ``(p, dp/ds, d2p/ds2, N)`` (n, 3 each)."""
        x, y = _Jet.path(xy, d1, d2)
        o = self.top
        if self.kind == "plane":
            p = [x + o[0], y + o[1], _Jet.const(o[2], xy.shape[0])]
        elif self.kind == "sphere":
            R, c = self.radius, self.center
            scale = (x * x + y * y + R * R).sqrt().reciprocal() * R
            p = [x * scale + c[0], y * scale + c[1], scale * R + c[2]]
        else:
            a, up = np.asarray(self.axis), self.up
            b = np.cross(up, a)
            along = x * a[0] + y * a[1]
            th = (x * b[0] + y * b[1]) * (1.0 / self.radius)
            cos, sin = th.cos(), th.sin()
            p = [along * a[i] + cos * (self.radius * up[i])
                 + sin * (self.radius * b[i]) + float(self.center[i])
                 for i in range(3)]
        P = np.stack([np.column_stack([c.value for c in p]),
                      np.column_stack([c.d1 for c in p]),
                      np.column_stack([c.d2 for c in p])])
        return P[0], P[1], P[2], self.normal(P[0])


def tangent_frames(N: np.ndarray) -> np.ndarray:
    """Rotations ``R_WS`` (n, 3, 3) whose third column is the unit normal
    ``N`` (n, 3) and whose first is the world's x direction with its
    normal part removed (a cylinder's axis when that is x)."""
    N = np.atleast_2d(N)
    ex = np.array([1.0, 0.0, 0.0])
    t1 = ex - (N @ ex)[:, None] * N
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    return np.stack([t1, np.cross(N, t1), N], axis=2)


def geodesic_curvature(N: np.ndarray, d1: np.ndarray, d2: np.ndarray
                       ) -> np.ndarray:
    """Signed geodesic curvature ``det(N, p', p'') / |p'|^3`` of a curve
    on a surface (left turns about ``N`` positive; the plane's signed
    curvature when ``N = e_z``); 0 where ``p' = 0``."""
    cross = np.cross(d1, d2)
    speed = np.linalg.norm(d1, axis=1)
    out = np.zeros(N.shape[0])
    moving = speed > 1e-12
    out[moving] = (np.sum(N * cross, axis=1)[moving]
                   / speed[moving] ** 3)
    return out


class _Jet:
    """Truncated Taylor jets ``(f, f', f'')`` in one variable over
    arrays: the path's derivatives carried through the surface map."""

    def __init__(self, value, d1, d2):
        self.value, self.d1, self.d2 = value, d1, d2

    @classmethod
    def path(cls, xy, d1, d2):
        return (cls(xy[:, 0], d1[:, 0], d2[:, 0]),
                cls(xy[:, 1], d1[:, 1], d2[:, 1]))

    @classmethod
    def const(cls, c, n):
        z = np.zeros(n)
        return cls(np.full(n, float(c)), z, z)

    def _lift(self, o):
        if isinstance(o, _Jet):
            return o
        z = np.zeros_like(self.value)
        return _Jet(z + o, z, z)

    def __add__(self, o):
        o = self._lift(o)
        return _Jet(self.value + o.value, self.d1 + o.d1, self.d2 + o.d2)

    __radd__ = __add__

    def __mul__(self, o):
        o = self._lift(o)
        return _Jet(self.value * o.value,
                    self.d1 * o.value + self.value * o.d1,
                    self.d2 * o.value + 2.0 * self.d1 * o.d1
                    + self.value * o.d2)

    __rmul__ = __mul__

    def _chain(self, f, df, ddf):
        return _Jet(f, df * self.d1, ddf * self.d1**2 + df * self.d2)

    def reciprocal(self):
        v = self.value
        return self._chain(1.0 / v, -1.0 / v**2, 2.0 / v**3)

    def sqrt(self):
        r = np.sqrt(self.value)
        return self._chain(r, 0.5 / r, -0.25 / r**3)

    def sin(self):
        return self._chain(np.sin(self.value), np.cos(self.value),
                           -np.sin(self.value))

    def cos(self):
        return self._chain(np.cos(self.value), -np.sin(self.value),
                           -np.cos(self.value))


# -- Hertz theory of two curved bodies ----------------------------------------
def elliptical_effective_radius(R1: float, R2: float) -> tuple[float, float]:
    """``(R_e, b/a)`` of the elliptical Hertz contact with principal
    relative radii ``R1 >= R2`` (Johnson Sec. 4.2): ``F = 4/3 E*
    sqrt(R_e) d^(3/2)`` exactly, with (``A = 1/(2 R1) <= B = 1/(2 R2)``,
    ``e^2 = 1 - b^2/a^2``, ``K, E`` the complete elliptic integrals of
    parameter ``e^2``) the eccentricity from ``B/A = ((a/b)^2 E - K) / (K
    - E)`` and, from ``d = A a^2 e^2 K / (K - E)`` and
    ``F = 2/3 pi A E* a^3 e^2 / (K - E)``: ``sqrt(R_e) = (pi / 2) (K -
    E)^(1/2) / (A^(1/2) e K^(3/2))`` (``R_e = R1`` as ``e -> 0``)."""
    if not (R1 > 0.0 and R2 > 0.0):
        raise ValueError(f"relative radii must be > 0 (got {R1}, {R2})")
    R1, R2 = max(R1, R2), min(R1, R2)
    A, B = 0.5 / R1, 0.5 / R2
    if B / A - 1.0 < 1e-6:
        # Nearly circular: the integrals' differences cancel; R_e =
        # sqrt(R1 R2) to O((B/A - 1)^2) (< 1e-12 relative here).
        return (R1 * R2) ** 0.5 if R1 != R2 else R1, 1.0

    def ratio(m):
        K, E = special.ellipk(m), special.ellipe(m)
        return (E / (1.0 - m) - K) / (K - E) - B / A

    # e^2 ~ 4/3 (B/A - 1) for small eccentricity: bracket well above the
    # cancellation at tiny e^2.
    low = min(0.1 * (B / A - 1.0), 0.5)
    m = optimize.brentq(ratio, low, 1.0 - 1e-15, xtol=1e-15, rtol=1e-15)
    K, E = special.ellipk(m), special.ellipe(m)
    root = 0.5 * math.pi * math.sqrt(K - E) / (
        math.sqrt(A) * math.sqrt(m) * K**1.5)
    return root * root, math.sqrt(1.0 - m)


def equivalent_sphere_radius(R1: float, R2: float) -> float:
    """Johnson's approximation ``R_e ~ sqrt(R' R'')`` (Sec. 4.2): the
    elliptical contact as a sphere of the curvatures' geometric mean."""
    return math.sqrt(R1 * R2)


def hertz_effective_radius(tool_radius: float, surface: Surface) -> float:
    """The Hertz law's radius of a tool sphere on ``surface`` (module
    docstring; the exact elliptical value on a cylinder)."""
    r = float(tool_radius)
    if surface.kind == "plane":
        return r
    across = r * surface.radius / (r + surface.radius)
    if surface.kind == "sphere":
        return across
    return elliptical_effective_radius(r, across)[0]


# -- compiled: the frame ---------------------------------------------------
@njit(cache=True)
def frame_at(surf, p, N, dN):
    """Normal ``N`` (3,) and ``dN/dp`` (3, 3) at ``p`` into the buffers;
    returns ``1 / rho`` (0 on the plane). ``surf`` of
    :meth:`Surface.parameters`."""
    kind = int(surf[0])
    dN[:] = 0.0
    if kind == PLANE:
        N[0], N[1], N[2] = 0.0, 0.0, 1.0
        return 0.0
    r = np.empty(3)
    for i in range(3):
        r[i] = p[i] - surf[2 + i]
    if kind == CYLINDER:
        s = r[0] * surf[5] + r[1] * surf[6] + r[2] * surf[7]
        for i in range(3):
            r[i] -= s * surf[5 + i]
    rho = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    inv = 1.0 / rho
    for i in range(3):
        N[i] = r[i] * inv
    for i in range(3):
        for j in range(3):
            e = 1.0 if i == j else 0.0
            if kind == CYLINDER:
                e -= surf[5 + i] * surf[5 + j]
            dN[i, j] = (e - N[i] * N[j]) * inv
    return inv


# -- scalar-generic (floats over knots, BatchDual): the reference -----------
def generic_frame(surface: Surface, p: tuple) -> tuple[tuple, object]:
    """``(N, 1 / rho)`` at the tip ``p`` (3 scalars: floats, arrays over
    knots or BatchDual), as :func:`frame_at`."""
    from drake_softcto.autodiff import ops

    c = surface.center
    r = tuple(p[i] - c[i] for i in range(3))
    if surface.kind == "cylinder":
        a = surface.axis
        s = ops.dot(r, a)
        r = tuple(r[i] - s * a[i] for i in range(3))
    inv = 1.0 / ops.sqrt(ops.dot(r, r))
    return tuple(r[i] * inv for i in range(3)), inv
