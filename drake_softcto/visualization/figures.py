"""Figures drawn from saved results (never by solving).

``plan_figures(out)`` reads ``summary.json`` and ``trajectory.npz`` from a
plan directory and writes, like the paper's results figure:

* ``path.png``: the planned tool-tip path against the desired one, seen
  from above;
* ``forces.png``: planned contact forces ``F_x, F_y, F_z`` against their
  references over time;
* ``convergence.png``: the ADMM residuals (primal, dual, coupling) per
  iteration (for IPOPT/SNOPT: their constraint violation, if traced).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from drake_softcto.contact.surfaces import tangent_frames  # noqa: E402
from drake_softcto.paper import layout as L  # noqa: E402
from drake_softcto.results import (  # noqa: E402
    along,
    read_summary,
    read_trajectory,
    reference_normals,
)


def _save(fig, path: str | Path, dpi: int = 110) -> Path:
    """Lay out (unless the figure has its own layout engine), write and
    close a figure."""
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _path_axes(ax, states, reference, title, waypoints=None):
    ax.plot(1e3 * reference[:, 0], 1e3 * reference[:, 1], "k--", lw=1.5,
            label="desired")
    if waypoints is not None and len(waypoints):
        ax.plot(1e3 * waypoints[:, 0], 1e3 * waypoints[:, 1], "ks", ms=5,
                mfc="none", label="waypoints")
    ax.plot(1e3 * states[:, L.P_E][:, 0], 1e3 * states[:, L.P_E][:, 1],
            "C0", lw=1.2, label="planned tip")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)


def _local(F: np.ndarray, normal: np.ndarray | None) -> np.ndarray:
    """Forces (n, 3) in the surface's local frames along the path (two
    tangents, the normal; :func:`~drake_softcto.contact.surfaces.
    tangent_frames`), or as they are on the plane (``normal`` None)."""
    if normal is None:
        return F
    return np.einsum("kji,kj->ki", tangent_frames(normal), F)


def _normal_and_tangential(trajectory: dict, times: np.ndarray,
                           F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Forces (n, 3) at ``times``: their component along the plan's path
    normal and the magnitude of the rest (``z`` and ``|F_xy|`` on the
    plane)."""
    N = reference_normals(trajectory, times)
    f = along(F, N)
    return f, np.linalg.norm(F - f[:, None] * N, axis=1)


def _force_axes(axes, times, states, reference, label="planned",
                normal=None):
    names = (("F_x", "F_y", "F_z") if normal is None
             else ("F_t1", "F_t2", "F_n"))
    F_ref, F = _local(reference, normal), _local(states[:, L.F], normal)
    for i, (ax, name) in enumerate(zip(axes, names, strict=True)):
        ax.plot(times, F_ref[:, i], "k--", lw=1.2, label="reference")
        ax.plot(times, F[:, i], "C1", lw=1.2, label=label)
        ax.set_ylabel(f"${name[0]}_{{{name[2:]}}}$ [N]")
        ax.grid(alpha=0.3)
        # No offset notation (1e-11+5) on a nearly constant force.
        ax.ticklabel_format(axis="y", useOffset=False, style="plain")
    axes[-1].set_xlabel("t [s]")
    axes[0].legend(loc="best", fontsize=8)


def plan_figures(out: str | Path) -> list[Path]:
    """Write the plan figures into ``out``; returns their paths."""
    out = Path(out)
    summary = read_summary(out)
    traj = read_trajectory(out)
    times, x = traj["times"], traj["states"]
    p_ref, F_ref = traj["reference_tip_position"], traj["reference_force"]
    task = summary.get("task", "")
    written = []

    fig, ax = plt.subplots(figsize=(5, 5))
    _path_axes(ax, x, p_ref, f"{task}: tip path (path RMSE "
               f"{1e3 * summary['path_rmse_m']:.3f} mm)",
               traj.get("waypoints"))
    written.append(_save(fig, out / "path.png", dpi=120))

    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    _force_axes(axes, times, x, F_ref, normal=traj.get("reference_normal"))
    axes[0].set_title(f"{task}: contact force (normal-force RMSE "
                      f"{summary['normal_force_rmse_N']:.2e} N)")
    written.append(_save(fig, out / "forces.png", dpi=120))

    written.append(convergence_figure(summary, out / "convergence.png"))
    if "limit_q_lower" in traj:
        written.append(joint_space_figure(
            times, x[:, L.Q], x[:, L.V], traj["inputs"][:, L.TAU_U], traj,
            out / "joints.png", W=traj["inputs"][:, L.W_U],
            title=f"{task}: planned joint space and wrench"))
    return written


def _limit_axes(ax, t, values, lower, upper, label, unit, tolerance,
                names=None):
    """Curves with their bounds (dashed) and active points marked; the
    legend beside the axes (not over the bounds)."""
    for j in range(values.shape[1]):
        name = names[j] if names else f"{label}{j + 1}"
        line, = ax.plot(t, values[:, j], lw=1.0, label=name)
        color = line.get_color()
        for bound in (lower[j], upper[j]):
            if np.isfinite(bound):
                ax.axhline(bound, color=color, ls="--", lw=0.7, alpha=0.6)
        near = ((values[:, j] - lower[j] <= tolerance)
                | (upper[j] - values[:, j] <= tolerance))
        if near.any():
            ax.plot(t[near], values[near, j], "o", color=color, ms=4,
                    mfc="none")
    ax.set_ylabel(unit)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              borderaxespad=0.0)


def joint_space_figure(times, q, qdot, tau, limits: dict, path,
                       W=None, title: str = "") -> Path:
    """``q``, ``qdot``, joint torques (and the wrench ``W``) against
    their limits (dashed, from a plan's ``limit_*`` arrays); points at
    a bound (within 1e-3 of its unit) circled. For plans and executed
    rollouts alike (inputs have one row less than the knots)."""
    rows = 5 if W is not None else 3
    fig, axes = plt.subplots(rows, 1, figsize=(8.8, 2.3 * rows), sharex=True)
    t_u = times[:tau.shape[0]]
    v = np.asarray(limits["limit_v_limit"], dtype=float)
    effort = np.asarray(limits["limit_effort_limit"], dtype=float)
    _limit_axes(axes[0], times[:q.shape[0]], q, limits["limit_q_lower"],
                limits["limit_q_upper"], "q", "q [rad]", 1e-3)
    _limit_axes(axes[1], times[:qdot.shape[0]], qdot, -v, v, "qdot",
                "qdot [rad/s]", 1e-3)
    _limit_axes(axes[2], t_u, tau, -effort, effort, "tau", "tau [N m]",
                1e-2)
    if W is not None:
        # The flange wrench, angular first (``W = [tau; f]``).
        w = np.asarray(limits["limit_wrench_limit"], dtype=float)
        _limit_axes(axes[3], t_u, W[:, 3:6], -w[3:6], w[3:6], "W_f",
                    "wrench force [N]", 1e-3,
                    names=("$f_x$", "$f_y$", "$f_z$"))
        _limit_axes(axes[4], t_u, W[:, 0:3], -w[0:3], w[0:3], "W_tau",
                    "wrench torque [N m]", 1e-3,
                    names=(r"$\tau_x$", r"$\tau_y$", r"$\tau_z$"))
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(title)
    return _save(fig, path)


_RESIDUALS = (("primal_residual", "primal r", "C0", "-"),
              ("primal_tolerance", "eps_pri", "C0", ":"),
              ("dual_residual", "dual s", "C1", "-"),
              ("dual_tolerance", "eps_dual", "C1", ":"),
              ("coupling_residual", "coupling |c| [m]", "C2", "-"),
              ("constraint_violation", "constraint violation", "C3", "-"))


def _iteration_label(summary: dict) -> str:
    """What one row of a summary's trace is, by solver."""
    return {"ipopt": "IPOPT iteration", "snopt": "SNOPT major iteration",
            "sqp": "SQP iteration", "sqp_osqp": "SQP iteration",
            "boxfddp": "BoxFDDP iteration", "csqp": "CSQP iteration",
            }.get(summary.get("solver", ""), "ADMM iteration")


#: The trace's ``primal_residual`` by solver (the ADMM's: ``primal r``).
_PRIMAL_LABELS = {"sqp": "max violation (units)",
                  "sqp_osqp": "max violation (units)",
                  "boxfddp": "dynamics gaps", "csqp": "gaps + violation (l1)",
                  "ipopt": "IPOPT inf_pr", "snopt": "SNOPT feasibility"}


def convergence_figure(summary: dict, path: Path) -> Path:
    """Residuals (with their tolerances) and cost against iterations and
    against wall time, from a summary's ``trace``. Markers on every point
    so that a 1-iteration solve shows; the stopping rule in the title."""
    trace = summary.get("trace") or {}
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex="col")
    times = np.asarray([v if v is not None else np.nan
                        for v in trace.get("time", [])], dtype=float)
    for col in range(2):
        ax_r, ax_c = axes[0, col], axes[1, col]
        for key, label, color, style in _RESIDUALS:
            if key == "primal_residual":
                label = _PRIMAL_LABELS.get(summary.get("solver", ""), label)
            values = np.asarray([v if v is not None else np.nan
                                 for v in trace.get(key, [])], dtype=float)
            if not values.size:
                continue
            x = (np.arange(1, values.size + 1) if col == 0
                 else times[:values.size])
            if x.size != values.size:
                continue
            positive = np.where(values > 0, values, np.nan)
            if not np.any(np.isfinite(positive)):
                continue  # nothing to draw: no legend entry either
            ax_r.semilogy(x, positive, style, color=color, label=label,
                          marker="." if style == "-" else None, ms=4)
        final = summary.get("primal_residual")
        n_rows = len(trace.get("primal_residual", []))
        if final is not None and n_rows and final > 0:
            # The returned iterate (after a polish, not the last row).
            x_end = n_rows if col == 0 else times[n_rows - 1]
            ax_r.semilogy([x_end], [final], "*", color="C0", ms=11,
                          label="returned iterate r")
        cost = np.asarray([v if v is not None else np.nan
                           for v in trace.get("cost", [])], dtype=float)
        if cost.size:
            x = np.arange(1, cost.size + 1) if col == 0 else times[:cost.size]
            if x.size == cost.size:
                ax_c.plot(x, cost, ".-", color="k", ms=4)
                if np.all(cost[np.isfinite(cost)] > 0):
                    ax_c.set_yscale("log")
        ax_r.grid(alpha=0.3, which="both")
        ax_c.grid(alpha=0.3, which="both")
        ax_c.set_ylabel("cost")
        ax_r.set_ylabel("residual")
        ax_c.set_xlabel(_iteration_label(summary) if col == 0
                        else "wall time [s]" + (
                            " (estimated per iteration)"
                            if trace.get("time_source") else ""))
    if axes[0, 0].lines:
        axes[0, 0].legend(fontsize=7, loc="best")
    else:
        axes[0, 0].text(0.5, 0.5, "no iteration trace recorded",
                        ha="center", va="center",
                        transform=axes[0, 0].transAxes)
    fig.suptitle(
        f"{summary.get('task', '')} - {summary.get('solver', '')}: "
        f"{summary.get('status', '')} (rule: "
        f"{summary.get('stopping_rule', '-')}), "
        f"{summary.get('iterations', 0)} iterations, "
        f"{summary.get('solve_time_s', float('nan')):.2f} s")
    return _save(fig, path, dpi=120)


def _load_rollout(path: Path) -> dict:
    if not path.is_file():
        raise FileNotFoundError(f"no executed rollout at {path}")
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def validation_figure(task_directories: list[str | Path],
                      path: str | Path) -> Path:
    """The paper's results-figure layout from saved validation runs.

    One column per task directory (each with ``trajectory.npz``,
    ``position_wrench.npz``, ``position_only.npz``); rows: paths seen from
    above (desired, planned, both executed), planned vs simulated normal
    and tangential forces with the feedforward, and the position-only
    forces against the desired normal force.
    """
    dirs = [Path(d) for d in task_directories]
    fig, axes = plt.subplots(3, len(dirs), figsize=(4.2 * len(dirs), 10),
                             squeeze=False)
    for col, d in enumerate(dirs):
        traj = read_trajectory(d)
        wrench = _load_rollout(d / "position_wrench.npz")
        position = _load_rollout(d / "position_only.npz")
        t, x = traj["times"], traj["states"]
        p_ref, F_ref = traj["reference_tip_position"], traj["reference_force"]
        name = d.name
        ax = axes[0, col]
        ax.plot(1e3 * p_ref[:, 0], 1e3 * p_ref[:, 1], "k--", lw=1.5,
                label="desired")
        ax.plot(1e3 * x[:, L.P_E][:, 0], 1e3 * x[:, L.P_E][:, 1], "C0",
                lw=1.0, label="planned")
        for r, color, label in ((wrench, "C1", "position + wrench"),
                                (position, "C2", "position only")):
            m = r["times"] >= 0.0
            ax.plot(1e3 * r["p_WE"][m, 0], 1e3 * r["p_WE"][m, 1], color,
                    lw=0.8, label=label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_title(name)
        # Below the axes: inside, it covered the figure-eight.
        ax.legend(fontsize=7, loc="upper center",
                  bbox_to_anchor=(0.5, -0.18), ncol=2)
        ax = axes[1, col]
        m = wrench["times"] >= 0.0
        n, t_name = (("z", "xy") if "reference_normal" not in traj
                     else ("n", "t"))
        f_ref = _normal_and_tangential(traj, t, F_ref)[0]
        f_plan, F_t_plan = _normal_and_tangential(traj, t, x[:, L.F])
        f_sim, F_t_sim = _normal_and_tangential(traj, wrench["times"][m],
                                                wrench["F_W"][m])
        ax.plot(t, f_ref, "k--", lw=1.2, label=f"desired $F_{n}$")
        ax.plot(t, f_plan, "C0", lw=1.2, label=f"predicted $F_{n}$")
        ax.plot(wrench["times"][m], f_sim, "C1", lw=0.8,
                label=f"simulated $F_{n}$")
        ax.plot(t, F_t_plan, "C0:", lw=1.2,
                label=f"predicted $|F_{{{t_name}}}|$")
        ax.plot(wrench["times"][m], F_t_sim, "C3", lw=0.6, alpha=0.8,
                label=f"simulated $|F_{{{t_name}}}|$")
        ax.set_title("position + wrench")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("force [N]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
        ax = axes[2, col]
        m = position["times"] >= 0.0
        ax.plot(t, f_ref, "k--", lw=1.2, label=f"desired $F_{n}$")
        ax.plot(position["times"][m], _normal_and_tangential(
                    traj, position["times"][m], position["F_W"][m])[0],
                "C2", lw=0.8, label=f"simulated $F_{n}$")
        ax.set_title("position only")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("force [N]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    return _save(fig, path)


def stiffness_sweep_figure(summaries: list[dict], path: str | Path) -> Path:
    """Normal-force RMSE of both modes against the stiffness: one panel
    per task (sharing the y axis), so that tasks whose curves coincide
    are all visible."""
    with_sweep = [s for s in summaries if s.get("stiffness_sweep")]
    n = max(len(with_sweep), 1)
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n + 0.8, 3.8),
                             sharey=True, squeeze=False)
    for ax, s in zip(axes[0], with_sweep, strict=False):
        rows = s["stiffness_sweep"]
        k = [r["translational_stiffness"] for r in rows]
        for mode, style, label in (("position_wrench", "-o",
                                    "position + wrench"),
                                   ("position_only", "--s",
                                    "position only")):
            ax.semilogx(k, [r[mode]["normal_force_rmse_N"] for r in rows],
                        style, label=label)
        ax.set_xticks(k, [f"{v:g}" for v in k])
        ax.minorticks_off()
        ax.set_title(s["task"])
        ax.set_xlabel("translational stiffness K [N/m]")
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("normal-force RMSE [N]")
    axes[0, 0].legend(fontsize=7)
    return _save(fig, path)


#: Display names of the execution modes, in every figure and message.
MODE_NAMES = {"position_wrench": "position + wrench",
              "position_only": "position only", "mpc": "MPC",
              "open_loop": "open loop (plan, position + wrench)",
              "plan_gains": "plan + its gains"}

#: Line style and name of each MPC comparison mode, in drawing order.
_MODE_STYLES = {mode: (style, MODE_NAMES[mode]) for mode, style in (
    ("mpc", "-"), ("open_loop", "--"), ("position_only", ":"),
    ("plan_gains", "-."))}


def mpc_figure(rollouts: dict, trajectory: dict, updates: np.ndarray,
               period: float, path: str | Path, title: str = "",
               settle: float = 0.0) -> Path:
    """Normal force and tip path of the modes against the task, and the
    MPC's update times (``updates`` (n, 2): station time [s], compute
    time [ms]), on one time axis (plan time; the ``settle`` seconds
    before it shaded: the settling, re-planned but not scored), one
    legend below the panels."""
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 4.6),
                             constrained_layout=True)
    knots = np.asarray(trajectory["times"])
    ref_F = np.asarray(trajectory["reference_force"])
    ref_p = np.asarray(trajectory["reference_tip_position"])
    t_end = float(knots[-1])
    ax = axes[0]
    ax.plot(knots, _normal_and_tangential(trajectory, knots, ref_F)[0],
            "k-", lw=2.5, alpha=0.3, label="desired")
    for mode, r in rollouts.items():
        style, label = _MODE_STYLES[mode]
        m = r.during_plan()
        ax.plot(r.times[m],
                _normal_and_tangential(trajectory, r.times[m], r.F_W[m])[0],
                style, lw=1.1, label=label)
    ax.set_xlabel("plan time [s]")
    ax.set_ylabel("normal force [N]")
    ax.set_title("normal force")
    ax.ticklabel_format(useOffset=False)
    ax.grid(alpha=0.3)
    ax = axes[1]
    ax.plot(1e3 * ref_p[:, 0], 1e3 * ref_p[:, 1], "k-", lw=2.5, alpha=0.3)
    for mode, r in rollouts.items():
        style, _ = _MODE_STYLES[mode]
        m = r.during_plan()
        ax.plot(1e3 * r.p_WE[m, 0], 1e3 * r.p_WE[m, 1], style, lw=1.1)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title("tip path, from above")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax = axes[2]
    if updates.size:
        ax.plot(updates[:, 0] - settle, updates[:, 1], ".", ms=4,
                color="C0", label="MPC update")
    ax.axhline(1e3 * period, color="r", lw=1, label="period")
    ax.set_xlabel("plan time [s]")
    ax.set_ylabel("update compute time [ms]")
    ax.set_title("MPC update times")
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    for ax in (axes[0], axes[2]):
        ax.set_xlim(-settle, t_end)
        if settle > 0.0:
            ax.axvspan(-settle, 0.0, color="0.85", zorder=0,
                       label="settling (not scored)"
                       if ax is axes[2] else None)
    handles, labels = [], []
    for ax in (axes[0], axes[2]):
        h, lab = ax.get_legend_handles_labels()
        handles += h
        labels += lab
    fig.legend(handles, labels, loc="outside lower center",
               ncol=min(len(labels), 7), fontsize=8)
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def mpc_sweep_figure(rows: list[dict], path: str | Path,
                     desired_force: float) -> Path:
    """Heat maps of the sweep (one panel per mode): normal-force RMSE in
    % of ``desired_force`` [N] over the world's pad modulus factor (rows)
    and surface offset (columns), each cell annotated."""
    factors = sorted({r["modulus_factor"] for r in rows})
    offsets = sorted({r["height_offset_mm"] for r in rows})
    modes = [m for m in _MODE_STYLES if any(m in r["modes"] for r in rows)]
    grid = np.full((len(modes), len(factors), len(offsets)), np.nan)
    for r in rows:
        i, j = (factors.index(r["modulus_factor"]),
                offsets.index(r["height_offset_mm"]))
        for k, mode in enumerate(modes):
            if mode in r["modes"]:
                grid[k, i, j] = (100.0 * r["modes"][mode][
                    "normal_force_rmse_N"] / desired_force)
    fig, axes = plt.subplots(1, len(modes), figsize=(
        0.55 * len(offsets) * len(modes) + 2.5, 0.5 * len(factors) + 1.8),
        squeeze=False, constrained_layout=True)
    # The colours saturate at 100 % of F_d (a run that diverged would
    # make every other cell one colour); the numbers are the values.
    top = min(float(np.nanmax(grid)), 100.0) if np.any(
        np.isfinite(grid)) else 1.0
    for ax, mode, values in zip(axes[0], modes, grid, strict=True):
        image = ax.imshow(values, origin="lower", cmap="viridis", vmin=0.0,
                          vmax=top, aspect="auto")
        for i in range(len(factors)):
            for j in range(len(offsets)):
                v = values[i, j]
                if np.isfinite(v):
                    ax.text(j, i, f"{v:.1f}" if v < 10 else f"{v:.0f}",
                            ha="center", va="center", fontsize=6,
                            color="w" if v < 0.6 * top else "k")
        ax.set_xticks(range(len(offsets)), [f"{o:+g}" for o in offsets])
        ax.set_yticks(range(len(factors)), [f"{f:g}" for f in factors])
        ax.set_title(_MODE_STYLES[mode][1], fontsize=9)
        ax.set_xlabel("surface offset [mm]")
    axes[0, 0].set_ylabel("pad modulus / planner's")
    fig.colorbar(image, ax=axes[0, -1], extend="max",
                 label="normal-force RMSE [% F_d]")
    return _save(fig, path)


def mpc_estimate_figure(traces: dict, estimate: dict, path: str | Path
                        ) -> Path:
    """The pad's online estimate against station time: the stiffness
    ratio and the surface offset with their 2-sigma bands, beside the
    simulated world's (``estimate``: ``mpc.json``'s ``estimate``)."""
    t = traces["times"]
    fig, axes = plt.subplots(2, 1, figsize=(7.0, 5.0), sharex=True)
    for ax, key, std, world, scale, label in (
            (axes[0], "stiffness_ratio", "stiffness_ratio_std",
             "world_modulus_ratio", 1.0, "stiffness / planner's"),
            (axes[1], "surface_offset_m", "surface_offset_std_m",
             "world_surface_offset_m", 1e3, "surface offset [mm]")):
        v, s = scale * traces[key], scale * traces[std]
        ax.plot(t, v, "C0-", label="estimate")
        ax.fill_between(t, v - 2 * s, v + 2 * s, color="C0", alpha=0.2,
                        label="2 sigma")
        ax.axhline(scale * estimate[world], color="k", ls="--",
                   label="world" + (" (hydroelastic modulus ratio)"
                                    if key == "stiffness_ratio" else ""))
        law = estimate.get("world_law")
        if key == "stiffness_ratio" and law:
            ax.axhline(law["stiffness_ratio"], color="C3", ls=":",
                       label="world (the belief's law fitted, surface "
                             "known)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[1].set_xlabel("station time [s]")
    axes[0].set_title(f"pad estimate ({estimate['mode']})")
    return _save(fig, path)
