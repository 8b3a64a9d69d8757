"""Per-knot arrays interpolated in time, vectorized over their columns.

``np.interp`` takes one column at a time; the receding horizon carries
every per-knot array (states, inputs, duals, references) to new knot
times at every update, where a column loop of ``np.interp`` measured
~0.7 ms of a ~5.5 ms MPC update (N = 25).
"""

from __future__ import annotations

import numpy as np


def linear_rows(new_times: np.ndarray, times: np.ndarray,
                values: np.ndarray) -> np.ndarray:
    """``values`` (n, ...) given at increasing ``times`` (n), linear in
    time at ``new_times`` (m) and held at the ends: ``np.interp`` of
    every column at once (equal to it to round-off), shape (m, ...)."""
    times = np.asarray(times, dtype=float)
    new_times = np.asarray(new_times, dtype=float)
    values = np.asarray(values, dtype=float)
    n = times.shape[0]
    if values.shape[0] != n:
        raise ValueError(f"{values.shape[0]} rows for {n} times")
    if n == 1:
        return np.repeat(values, new_times.shape[0], axis=0)
    i = np.clip(np.searchsorted(times, new_times, side="right") - 1, 0,
                n - 2)
    a = np.clip((new_times - times[i]) / (times[i + 1] - times[i]), 0.0,
                1.0)
    a = a.reshape(a.shape + (1,) * (values.ndim - 1))
    return values[i] + a * (values[i + 1] - values[i])
