"""Scalar-generic math used by the contact and tool models.

The models in :mod:`drake_softcto.contact` and :mod:`drake_softcto.robot`
are written once and evaluated with four scalar types:

* Python ``float`` (fast scalar rollouts),
* ``numpy`` float arrays (many knots at once),
* Drake ``AutoDiffXd`` scalars (inside the ``LeafSystem`` instantiations),
* :class:`~drake_softcto.autodiff.batch_dual.BatchDual` (Jacobians of many
  knots at once).

Vectors are tuples of three scalars and 3x3 matrices are tuples of three
row tuples, so that only ``+ - * /`` and the few functions below are needed.
The functions dispatch on the argument type; they never copy or validate.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydrake.autodiffutils import AutoDiffXd

from drake_softcto.autodiff.batch_dual import BatchDual

#: Scalar types of the package's Drake systems (no symbolic Expression:
#: the models branch on values, e.g. for lost contact).
SCALAR_TYPES = [float, AutoDiffXd]

Scalar = Any
Vec3 = tuple
Mat3 = tuple


def sqrt(x: Scalar) -> Scalar:
    """Square root for any supported scalar type."""
    if type(x) is float:
        return math.sqrt(x)
    return np.sqrt(x)


def cbrt(x: Scalar) -> Scalar:
    """Real cube root of a positive argument (``x ** (1/3)``)."""
    if type(x) is float:
        return x ** (1.0 / 3.0)
    if isinstance(x, np.ndarray) and x.dtype != object:
        return np.cbrt(x)
    return x ** (1.0 / 3.0)


def sin(x: Scalar) -> Scalar:
    if type(x) is float:
        return math.sin(x)
    return np.sin(x)


def cos(x: Scalar) -> Scalar:
    if type(x) is float:
        return math.cos(x)
    return np.cos(x)


def value_of(x: Scalar) -> float | np.ndarray:
    """The float value(s) of ``x`` with derivatives dropped."""
    if type(x) is float:  # the scalar rollouts' hot path
        return x
    if isinstance(x, (float, int)):
        return float(x)
    if hasattr(x, "value") and callable(x.value):  # AutoDiffXd
        return x.value()
    if isinstance(x, BatchDual):
        return x.val
    x = np.asarray(x)
    if x.dtype == object:
        return np.vectorize(value_of, otypes=[float])(x)
    return x


def where(condition: Any, if_true: Scalar, if_false: Scalar) -> Scalar:
    """Select ``if_true`` where ``condition`` holds (a boolean or mask).

    The condition must be computed from values (never from derivatives),
    e.g. ``value_of(x) > 0``.
    """
    if condition is True:  # the scalar rollouts' hot path
        return if_true
    if condition is False:
        return if_false
    if isinstance(condition, np.bool_):
        return if_true if condition else if_false
    if isinstance(if_true, BatchDual) or isinstance(if_false, BatchDual):
        return BatchDual.select(condition, if_true, if_false)
    return np.where(condition, if_true, if_false)


def maximum(a: Scalar, b: Scalar) -> Scalar:
    """Elementwise maximum of float values (no derivatives)."""
    if type(a) is float and type(b) is float:
        return a if a >= b else b
    return np.maximum(a, b)


def all_true(condition: Any) -> bool:
    """``condition`` (a bool or a boolean array) holds everywhere."""
    if isinstance(condition, (bool, np.bool_)):
        return bool(condition)
    return bool(np.all(condition))


def dot(a: Vec3, b: Vec3) -> Scalar:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec3, b: Vec3) -> Vec3:
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def add(*vectors: Vec3) -> Vec3:
    x, y, z = vectors[0]
    for v in vectors[1:]:
        x, y, z = x + v[0], y + v[1], z + v[2]
    return (x, y, z)


def sub(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(s: Scalar, a: Vec3) -> Vec3:
    return (s * a[0], s * a[1], s * a[2])


def matvec(m: Mat3, v: Vec3) -> Vec3:
    return (dot(m[0], v), dot(m[1], v), dot(m[2], v))


def matTvec(m: Mat3, v: Vec3) -> Vec3:
    """``m.T @ v``."""
    return (
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    )


def transpose(m: Mat3) -> Mat3:
    return tuple(tuple(m[j][i] for j in range(3)) for i in range(3))


def matmul(a: Mat3, b: Mat3) -> Mat3:
    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = b
    return tuple((r0 * b00 + r1 * b10 + r2 * b20,
                  r0 * b01 + r1 * b11 + r2 * b21,
                  r0 * b02 + r1 * b12 + r2 * b22) for r0, r1, r2 in a)


def outer(a: Vec3, b: Vec3) -> Mat3:
    return tuple(tuple(a[i] * b[j] for j in range(3)) for i in range(3))


def mat_add(a: Mat3, b: Mat3) -> Mat3:
    return tuple((ra[0] + rb[0], ra[1] + rb[1], ra[2] + rb[2])
                 for ra, rb in zip(a, b, strict=True))


def mat_scale(s: Scalar, a: Mat3) -> Mat3:
    return tuple(tuple(s * a[i][j] for j in range(3)) for i in range(3))


def skew(a: Vec3) -> Mat3:
    """``[a]x`` so that ``skew(a) @ b == cross(a, b)``."""
    zero = 0.0 * a[0]
    return ((zero, -a[2], a[1]), (a[2], zero, -a[0]), (-a[1], a[0], zero))


def solve3(m: Mat3, b: Vec3) -> Vec3:
    """Solve ``m x = b`` for a 3x3 system by Cramer's rule (generic)."""
    c0 = cross(m[1], m[2])
    c1 = cross(m[2], m[0])
    c2 = cross(m[0], m[1])
    inv_det = 1.0 / dot(m[0], c0)
    # rows of inv(m).T are c0, c1, c2 scaled by 1/det.
    return (
        (c0[0] * b[0] + c1[0] * b[1] + c2[0] * b[2]) * inv_det,
        (c0[1] * b[0] + c1[1] * b[1] + c2[1] * b[2]) * inv_det,
        (c0[2] * b[0] + c1[2] * b[1] + c2[2] * b[2]) * inv_det,
    )


def as_vec3(array: Any) -> Vec3:
    """A length-3 array (or an ``(..., 3)`` batch) as a tuple of components."""
    if isinstance(array, tuple):
        return array
    a = np.asarray(array)
    if a.dtype == object and a.ndim == 1:
        return (a[0], a[1], a[2])
    if a.ndim == 1:
        return (float(a[0]), float(a[1]), float(a[2]))
    return (a[..., 0], a[..., 1], a[..., 2])


def stack(vec: Vec3) -> np.ndarray:
    """Inverse of :func:`as_vec3` for float or object scalars."""
    first = vec[0]
    if isinstance(first, np.ndarray) and first.ndim > 0:
        return np.stack(vec, axis=-1)
    dtype = float if all(isinstance(c, (float, int)) for c in vec) else object
    return np.array(vec, dtype=dtype)
