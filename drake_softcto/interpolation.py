"""Per-knot arrays interpolated in time, vectorized over their columns.

``np.interp`` takes one column at a time; the receding horizon carries
every per-knot array (states, inputs, duals, references) to new knot
times at every update, where a column loop of ``np.interp`` measured
~0.7 ms of a ~5.5 ms MPC update (N = 25).
"""

from __future__ import annotations

import numpy as np


class RowInterpolant:
    """Knots at ``new_times`` (m) within knots at increasing ``times``
    (n): the interval and weight of each, found once, then applied to any
    number of per-knot arrays (:meth:`__call__`); linear in time and
    held at the ends, as ``np.interp`` of every column."""

    def __init__(self, new_times: np.ndarray, times: np.ndarray):
        times = np.asarray(times, dtype=float)
        new_times = np.asarray(new_times, dtype=float)
        self.n, self.m = times.shape[0], new_times.shape[0]
        if self.n == 1:
            self.i = np.zeros(self.m, dtype=int)
            self.a = np.zeros(self.m)
            return
        # np.minimum / np.maximum: np.clip costs ~5x more at these sizes.
        i = np.searchsorted(times, new_times, side="right") - 1
        self.i = np.minimum(np.maximum(i, 0), self.n - 2)
        t_i = times[self.i]
        self.a = np.minimum(np.maximum(
            (new_times - t_i) / (times[self.i + 1] - t_i), 0.0), 1.0)

    def __call__(self, values: np.ndarray) -> np.ndarray:
        """``values`` (n, ...) at the new times, shape (m, ...)."""
        values = np.asarray(values, dtype=float)
        if values.shape[0] != self.n:
            raise ValueError(f"{values.shape[0]} rows for {self.n} times")
        if self.n == 1:
            return np.repeat(values, self.m, axis=0)
        a = self.a.reshape(self.a.shape + (1,) * (values.ndim - 1))
        lo = values[self.i]
        return lo + a * (values[self.i + 1] - lo)


def linear_rows(new_times: np.ndarray, times: np.ndarray,
                values: np.ndarray) -> np.ndarray:
    """``values`` (n, ...) given at increasing ``times`` (n), linear in
    time at ``new_times`` (m) and held at the ends: ``np.interp`` of
    every column at once (equal to it to round-off), shape (m, ...)."""
    return RowInterpolant(new_times, times)(values)
