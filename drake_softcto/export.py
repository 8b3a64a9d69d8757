"""A plan for a real controller: Drake trajectories and a sampled file.

:func:`plan_trajectories` turns a saved plan (``trajectory.npz``) into
Drake ``PiecewisePolynomial`` s, as they are executed: joint positions
cubic Hermite through the knots with the planned joint rates (so ``q``
and ``qdot`` are each other's derivative between knots, to the plan's
discretization), the commanded wrench ``W_u`` and the joint torques held
over each interval (the plan's zero-order hold), the expected contact
force and the tip path linear between knots (on a curved surface also
the path's normal). :func:`sample_plan`
samples them at a controller's rate (1 kHz for the KUKA FRI by default)
and :func:`write_export` writes CSV (one header row, SI units) or
``.npz``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from drake_softcto.paper import layout as L

#: The KUKA FRI's rate [Hz].
DEFAULT_RATE = 1000.0
FORMATS = ("csv", "npz")


def plan_trajectories(plan: dict) -> dict[str, PiecewisePolynomial]:
    """``q``, ``qdot``, ``W_u``, ``tau``, ``force`` and ``p_WE`` of a plan
    (the arrays of :func:`~drake_softcto.results.read_trajectory`)."""
    t = np.asarray(plan["times"], dtype=float)
    x, u = np.asarray(plan["states"]), np.asarray(plan["inputs"])
    q, qdot = x[:, L.Q].T, x[:, L.V].T
    q_trj = PiecewisePolynomial.CubicHermite(t, q, qdot)
    held = np.vstack([u, u[-1:]]).T  # the last input held to the end
    return {
        "q": q_trj,
        "qdot": q_trj.derivative(1),
        "W_u": PiecewisePolynomial.ZeroOrderHold(t, held[L.W_U]),
        "tau": PiecewisePolynomial.ZeroOrderHold(t, held[L.TAU_U]),
        "force": PiecewisePolynomial.FirstOrderHold(t, x[:, L.F].T),
        "p_WE": PiecewisePolynomial.FirstOrderHold(t, x[:, L.P_E].T),
        # On a curved surface: the path's normal (the force's frame).
        **({} if "reference_normal" not in plan else {
            "normal": PiecewisePolynomial.FirstOrderHold(
                t, np.asarray(plan["reference_normal"]).T)}),
    }


def sample_plan(plan: dict, rate: float = DEFAULT_RATE) -> dict:
    """The trajectories at ``rate`` [Hz] from the plan's start to its
    end: ``time`` (n,) and one (n, k) array per trajectory."""
    if not (rate > 0.0 and math.isfinite(rate)):
        raise ValueError(f"--rate must be > 0 Hz (got {rate})")
    trajectories = plan_trajectories(plan)
    t0, t1 = float(plan["times"][0]), float(plan["times"][-1])
    n = int(math.floor((t1 - t0) * rate + 1e-9)) + 1
    times = t0 + np.arange(n) / rate
    out = {"time": times}
    for name, trj in trajectories.items():
        out[name] = np.array([trj.value(ti).ravel() for ti in times])
    return out


def column_names(normal: bool = False) -> list[str]:
    """The CSV header (units in the names); with ``normal`` (a plan on
    a curved surface) the path's unit normal last, ``n_x, n_y, n_z``."""
    return (["time_s"] + [f"q{i + 1}_rad" for i in range(7)]
            + [f"qdot{i + 1}_rad_per_s" for i in range(7)]
            + ["W_tau_x_Nm", "W_tau_y_Nm", "W_tau_z_Nm", "W_f_x_N",
               "W_f_y_N", "W_f_z_N"]
            + [f"tau{i + 1}_Nm" for i in range(7)]
            + ["F_x_N", "F_y_N", "F_z_N", "p_x_m", "p_y_m", "p_z_m"]
            + (["n_x", "n_y", "n_z"] if normal else []))


def write_export(samples: dict, path: str | Path, fmt: str = "csv"
                 ) -> Path:
    """Write :func:`sample_plan`'s output as CSV or ``.npz``."""
    if fmt not in FORMATS:
        raise ValueError(f"--format must be csv or npz (got {fmt!r})")
    path = Path(path)
    if fmt == "npz":
        np.savez(path, **samples)
        return path
    normal = "normal" in samples
    table = np.column_stack([samples["time"]] + [
        samples[k] for k in ("q", "qdot", "W_u", "tau", "force", "p_WE")
        + (("normal",) if normal else ())])
    np.savetxt(path, table, delimiter=",",
               header=",".join(column_names(normal)), comments="",
               fmt="%.9g")
    return path
