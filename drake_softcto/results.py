"""Result files a person can open, and reading them back.

A plan directory holds:

* ``summary.json``: the fields of :meth:`~.planning.PlanResult.summary`
  plus ``trace`` (the solver's per-iteration traces);
* ``trajectory.npz``: ``times`` (N+1), ``states`` (N+1, 29), ``inputs``
  (N, 13), ``reference_tip_position`` (N+1, 3), ``reference_force``
  (N+1, 3), ``state_names``, ``input_names``, ``task`` (string arrays;
  loadable with ``allow_pickle=False``) and the bounds the plan was made
  under, ``limit_q_lower``, ``limit_q_upper``, ``limit_v_limit``,
  ``limit_effort_limit``, ``limit_wrench_limit``; on a curved surface
  also ``reference_normal`` (N+1, 3), the surface's normal along the
  path, and ``reference_surface_point`` (N+1, 3), the path on it;
* PNG figures (:mod:`drake_softcto.visualization.figures`) and, on
  request, ``plan.html`` (:mod:`drake_softcto.visualization.meshcat`).
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from drake_softcto.interpolation import linear_rows
from drake_softcto.paper import layout as L


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if np.isfinite(v) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    return value


def write_json(path: Path, data: dict, config=None) -> None:
    """``data`` as JSON, with a ``provenance`` block
    (:func:`~drake_softcto.provenance.provenance` of ``config``)."""
    from drake_softcto.provenance import provenance

    data = dict(data, provenance=provenance(config))
    path.write_text(json.dumps(_jsonable(data), indent=2) + "\n")


def write_plan(result, out: str | Path) -> Path:
    """Write ``summary.json`` and ``trajectory.npz`` of a plan (and
    IPOPT's or SNOPT's output as ``<solver>.log``)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = result.summary()
    summary["trace"] = result.trace
    write_json(out / "summary.json", summary, result.config)
    ref = result.reference
    np.savez(out / "trajectory.npz", times=result.times,
             states=result.x_trj, inputs=result.u_trj,
             reference_tip_position=ref.p_WE, reference_force=ref.force,
             reference_joint_positions=ref.q,
             state_names=np.array(L.STATE_NAMES),
             input_names=np.array(L.INPUT_NAMES),
             task=np.array(result.config.task.path),
             model=np.array(result.config.model.kind),
             model_states=result.model_x, model_inputs=result.model_u,
             **({} if getattr(result, "feedback_gains", None) is None
                else {"feedback_gains": result.feedback_gains}),
             **({} if getattr(ref, "waypoints_xy", None) is None
                else {"waypoints": ref.waypoints_xy}),
             **({} if getattr(ref, "normal", None) is None
                else {"reference_normal": ref.normal,
                      "reference_surface_point": ref.p_surface}),
             **{f"limit_{k}": v for k, v in result.limits.items()})
    if getattr(result, "solver_log", ""):
        (out / f"{result.solver}.log").write_text(result.solver_log)
    return out


def knot_values(times: np.ndarray, knot_times: np.ndarray,
                values: np.ndarray) -> np.ndarray:
    """Per-knot ``values`` (n, k) linear between knots at ``times``."""
    return linear_rows(times, knot_times, values)


def reference_normals(trajectory: dict, times: np.ndarray) -> np.ndarray:
    """A plan's surface normal along its path at ``times``
    (``reference_normal`` linear between knots, renormalized; ``+z`` on
    the plane, whose plans carry none)."""
    if "reference_normal" not in trajectory:
        N = np.zeros((times.size, 3))
        N[:, 2] = 1.0
        return N
    N = knot_values(times, np.asarray(trajectory["times"], dtype=float),
                    np.asarray(trajectory["reference_normal"], dtype=float))
    return N / np.linalg.norm(N, axis=1)[:, None]


def along(a: np.ndarray, N: np.ndarray) -> np.ndarray:
    """Components of ``a`` (n, 3) along the unit normals ``N`` (n, 3)."""
    if N[:, :2].any():
        return np.sum(a * N, axis=1)
    return a[:, 2]  # the plane: exactly the z components


def read_summary(out: str | Path) -> dict:
    path = Path(out) / "summary.json"
    if not path.is_file():
        raise FileNotFoundError(f"no summary.json in {out}")
    return json.loads(path.read_text())


def read_trajectory(path: str | Path) -> dict:
    """A ``trajectory.npz`` (file or its directory) as plain arrays."""
    path = Path(path)
    if path.is_dir():
        path = path / "trajectory.npz"
    if not path.is_file():
        raise FileNotFoundError(f"no trajectory file at {path}")
    try:
        with np.load(path, allow_pickle=False) as data:
            if not hasattr(data, "files"):
                raise ValueError("a single array")
            out = {k: data[k] for k in data.files}
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as error:
        # numpy reads a file that is no archive as a pickle and then
        # advises allow_pickle: not advice to give about a plan file.
        reason = ("not a numpy .npz archive" if "pickle" in str(error)
                  else str(error))
        raise ValueError(f"{path} is not a plan (a trajectory.npz written "
                         f"by softcto plan): {reason}") from None
    for key in ("times", "states", "inputs"):
        if key not in out:
            raise ValueError(f"{path} is not a plan: it has no '{key}' "
                             "array")
    if out["states"].shape[1] != L.NX or out["inputs"].shape[1] != L.NU:
        raise ValueError(f"{path}: states must be (N+1, {L.NX}) and inputs "
                         f"(N, {L.NU})")
    return out
