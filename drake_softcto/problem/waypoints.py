"""Custom paths from waypoints (``task.path: waypoints``).

``task.waypoints_file``: a CSV with header ``x,y`` [m], the waypoints on
the pad's top surface relative to the pad's centre, and an optional
``normal_force`` [N] column, the desired normal force at each waypoint
(it replaces ``task.force_profile``). The path is an interpolating cubic
spline through the waypoints in their order, parametrized by the
normalized chord length ``s`` in [0, 1] (``scipy.interpolate.
CubicSpline``, not-a-knot ends: smooth to the third derivative, which
the curvature rate needs), timed by the same start-stop profile as the
built-in paths; the normal force is interpolated linearly in ``s``. A
waypoint whose contact patch would leave the pad, or (checked by the
reference) that the arm cannot reach, is refused naming its row.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from drake_softcto.tables import DataError, read_columns

#: Average tip speed [m/s] for the default duration of a custom path.
DEFAULT_SPEED = 0.04
MIN_WAYPOINTS = 2


@dataclass(frozen=True)
class Waypoints:
    """Waypoints relative to the pad's centre, in order."""

    xy: np.ndarray  # (n, 2)
    normal_force: np.ndarray | None  # (n,)
    source: str = ""

    @property
    def chord(self) -> np.ndarray:
        """Normalized cumulative chord length at each waypoint."""
        steps = np.linalg.norm(np.diff(self.xy, axis=0), axis=1)
        total = np.concatenate([[0.0], np.cumsum(steps)])
        return total / total[-1]

    @property
    def length(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.xy, axis=0),
                                           axis=1)))

    def geometry(self, s: np.ndarray) -> tuple:
        """``(p, dp/ds, d2p/ds2, d3p/ds3)`` at ``s`` (as
        :func:`~.references.path_geometry`)."""
        spline = CubicSpline(self.chord, self.xy, axis=0)
        return tuple(spline(s, nu) for nu in range(4))

    def force(self, s: np.ndarray) -> np.ndarray | None:
        """The desired normal force at ``s``, if the file gives one."""
        if self.normal_force is None:
            return None
        return np.interp(s, self.chord, self.normal_force)


def read_waypoints(path: str | Path) -> Waypoints:
    """A waypoints CSV (module docstring); ``DataError`` naming the row."""
    columns = read_columns(path, ("x", "y"), ("normal_force",),
                           ("normal_force",), MIN_WAYPOINTS,
                           "for a path")
    xy = np.column_stack([columns["x"], columns["y"]])
    steps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    for row, step in enumerate(steps, start=2):
        if step < 1e-6:
            raise DataError(f"{path}: row {row} repeats the waypoint of row "
                            f"{row - 1} (consecutive waypoints must differ)")
    force = columns.get("normal_force")
    if force is not None:
        for row, value in enumerate(force, start=1):
            if not value > 0.0:
                raise DataError(f"{path}: row {row}, column 'normal_force': "
                                f"{value:g} N (the pad cannot pull; valid "
                                "range (0, inf))")
    return Waypoints(xy, force, str(path))


def check_on_pad(waypoints: Waypoints, half_size: tuple[float, float],
                 margin: float) -> None:
    """Every waypoint, and the spline between them, inside the pad less
    the contact patch's ``margin``; ``DataError`` names the row."""
    limit = np.array(half_size) - margin
    for row, point in enumerate(waypoints.xy, start=1):
        if np.any(np.abs(point) > limit):
            raise DataError(
                f"{waypoints.source}: row {row}: waypoint "
                f"({point[0]:g}, {point[1]:g}) m is off the pad (the "
                f"contact patch needs |x| <= {limit[0]:.3f} m and |y| <= "
                f"{limit[1]:.3f} m from the pad's centre)")
    s = np.linspace(0.0, 1.0, 50 * len(waypoints.xy))
    p = waypoints.geometry(s)[0]
    outside = np.any(np.abs(p) > limit, axis=1)
    if outside.any():
        row = int(np.searchsorted(waypoints.chord, s[np.argmax(outside)]))
        raise DataError(
            f"{waypoints.source}: the smoothed path leaves the pad between "
            f"rows {max(row, 1)} and {row + 1} (move those waypoints "
            "inward or add one between them)")
