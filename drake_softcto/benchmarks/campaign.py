"""A randomized campaign: cases a user might draw, each solved and judged
(``softcto benchmark --only campaign``).

Each case draws the material (Young's modulus 50-300 kPa, friction
0.2-0.7), the desired normal force (2-10 N), the task (line, circle or
eight, size 2-9 cm) and the horizon (N = 50 or 100) on the default
model, and one family of binding constraints:

* ``plain``: none beyond the defaults;
* ``wrench_limit``: a wrench force limit ``L`` that forces the normal
  force below its target while a sliding force remains that ``L``
  allows (:mod:`drake_softcto.problem.feasibility`: sliding at speed
  ``v`` needs ``mu F_n + k_d v <= L`` and ``|m g - F_n| <= L``, so
  some ``F_n >= F_min`` exists iff ``L >= L_0 = max((mu m g + k_d v) /
  (1 + mu), mu F_min + k_d v)``); ``L`` is drawn in ``[1.3 L_0, 0.9
  (mu F_d + k_d v)]`` at the IK path's peak speed (the pad's viscous
  friction ``k_d v``, 13 N s/m by default, is most of it on fast paths;
  a window of ``m g mu / (1 + mu)`` alone, without it, drew limits that
  leave no sliding force at all). Where that interval is empty the
  limit is ``1.3 L_0`` (the case's ``parameters`` say so);
* ``capped_profile``: a sine profile whose peaks exceed
  ``task.max_normal_force``, or a ramp down below
  ``task.min_normal_force``;
* ``joint_margin``: a joint-limit margin ``0.02-0.08 rad`` past the
  closest approach of the task's IK path to a joint limit, capped so
  that the fixed start posture keeps :data:`START_ROOM` to it (else the
  case is infeasible by draw; ``parameters.margin_capped_by_start``);
* ``rate_fraction``: joint-rate limits at 70-90 % of the IK path's peak
  rate ratio.

The last two are fixed against the case's own IK reference when it is
solved (its replay config holds the numbers). Every case is solved by
:func:`drake_softcto.planning.plan` and judged by the KKT judge;
``converged`` is the plan's status ``converged`` (which the judge has
passed). Cases run in a process pool (``workers``) or as Ray tasks
(``executor: ray``, :mod:`~drake_softcto.benchmarks.executors`); each
row has the config file that replays it with ``softcto plan
--config``.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml

from drake_softcto.problem.feasibility import GRAVITY

FAMILIES = ("plain", "wrench_limit", "capped_profile", "joint_margin",
            "rate_fraction")
#: Room [rad] the start posture keeps to a drawn joint margin.
START_ROOM = 0.005
#: Share of each family in a draw.
FAMILY_WEIGHTS = (0.4, 0.2, 0.2, 0.1, 0.1)


@dataclass
class CampaignCase:
    """One drawn case: ``config`` is the partial config (a dict merged
    over the defaults); ``fix`` names a constraint fixed against the IK
    reference at solve time (``joint_margin`` / ``rate_fraction``, with
    ``amount``), or is empty."""

    name: str
    family: str
    parameters: dict
    config: dict
    fix: str = ""
    amount: float = 0.0


def _tool_mass() -> float:
    from drake_softcto.problem.config import Config

    return float(Config().tool.mass)


def draw_cases(count: int, seed: int) -> list[CampaignCase]:
    """``count`` cases from ``seed`` (module docstring)."""
    if count < 1:
        raise ValueError(f"--count must be >= 1 (got {count})")
    rng = np.random.default_rng(seed)
    weight = _tool_mass() * GRAVITY
    cases = []
    for i in range(count):
        family = str(rng.choice(FAMILIES, p=FAMILY_WEIGHTS))
        mu = float(rng.uniform(0.2, 0.7))
        modulus = float(rng.uniform(50e3, 300e3))
        task = str(rng.choice(("line", "circle", "eight")))
        size = float(rng.uniform(0.02, 0.09))
        horizon = int(rng.choice((50, 100)))
        low = 2.0
        if family == "wrench_limit":
            # The window [1.3 m g mu/(1+mu), 0.9 mu F_d] is not empty.
            low = max(low, 1.6 * weight / (1.0 + mu))
        force = float(rng.uniform(low, 10.0))
        task_keys = {"path": task, "size": round(size, 4),
                     "desired_normal_force": round(force, 3),
                     "max_normal_force": round(max(6.0, force + 1.0), 3)}
        constraints: dict = {}
        fix, amount = "", 0.0
        if family == "wrench_limit":
            fix, amount = family, float(rng.uniform(0.0, 1.0))
        elif family == "capped_profile":
            if rng.random() < 0.5:
                amplitude = float(rng.uniform(0.5, min(3.0, force - 1.0)))
                task_keys.update(
                    force_profile="sine",
                    force_amplitude=round(amplitude, 3),
                    force_period=round(float(rng.uniform(0.8, 2.0)), 3),
                    max_normal_force=round(force + float(rng.uniform(
                        0.3, 0.8)) * amplitude, 3))
            else:
                drop = float(rng.uniform(0.5, 0.8)) * (force - 1.0)
                floor = force - float(rng.uniform(0.3, 0.7)) * drop
                task_keys.update(
                    force_profile="ramp", force_amplitude=round(-drop, 3),
                    min_normal_force=round(floor, 3))
        elif family == "joint_margin":
            fix, amount = family, float(rng.uniform(0.02, 0.08))
        elif family == "rate_fraction":
            fix, amount = family, float(rng.uniform(0.7, 0.9))
        config = {"material": {"youngs_modulus": round(modulus, 1),
                               "friction_coefficient": round(mu, 4)},
                  "task": task_keys, "solver": {"horizon": horizon}}
        if constraints:
            config["constraints"] = constraints
        parameters = {"youngs_modulus": modulus, "friction": mu,
                      "desired_normal_force": force, "task": task,
                      "size": size, "horizon": horizon}
        cases.append(CampaignCase(f"case_{i:03d}", family, parameters,
                                  config, fix, amount))
    return cases


def _fixed(case: CampaignCase) -> dict:
    """The case's config with its ``fix`` set against its IK path."""
    from drake_softcto.paper import layout as L
    from drake_softcto.planning import make_problem
    from drake_softcto.problem.config import load_config
    from drake_softcto.problem.feasibility import sliding_window

    config = {k: dict(v) for k, v in case.config.items()}
    if not case.fix:
        return config
    resolved = load_config(text=yaml.safe_dump(config))
    problem = make_problem(resolved)
    ref, sets = problem.reference.x, problem.sets
    constraints = config.setdefault("constraints", {})
    if case.fix == "wrench_limit":
        window = sliding_window(resolved, problem.reference)
        m, task = resolved.material, resolved.task
        weight = resolved.tool.mass * GRAVITY
        viscous = m.damping * window.speed
        mu = m.friction_coefficient
        lo = 1.3 * max((mu * weight + viscous) / (1.0 + mu),
                       mu * task.min_normal_force + viscous)
        hi = 0.9 * (mu * task.desired_normal_force + viscous)
        case.parameters["wrench_window_N"] = [lo, hi]
        limit = lo + case.amount * (hi - lo) if hi > lo else lo
        constraints["wrench_force_limit"] = round(float(limit), 4)
    elif case.fix == "joint_margin":
        q = ref[:, L.Q]
        margin0 = float(load_config().constraints.joint_limit_margin)
        room = np.min(np.minimum(q - sets.q_lower, sets.q_upper - q),
                      axis=1)
        closest = float(np.min(room))
        # The start posture is fixed: a margin past it makes the case
        # infeasible by draw (two such draws in the first campaign). The
        # largest margin the start keeps (with START_ROOM to spare) caps
        # the draw, and the case says so.
        cap = float(room[0]) - START_ROOM
        margin = closest + case.amount
        if margin > cap:
            case.parameters["margin_capped_by_start"] = True
            margin = cap
        constraints["joint_limit_margin"] = round(margin0 + margin, 4)
    else:
        peak = float(np.max(np.abs(ref[:, L.V]) / sets.v_limit))
        constraints["velocity_limit_fraction"] = round(
            min(1.0, peak * case.amount), 4)
    return config


def solve_case(case: CampaignCase, replay_dir: str) -> dict:
    """Solve one case and judge it: its row of ``campaign.json`` (an
    exception becomes ``status: error`` with its traceback)."""
    from drake_softcto.planning import plan
    from drake_softcto.problem.config import load_config

    row = {"name": case.name, "family": case.family,
           "parameters": case.parameters}
    start = time.perf_counter()
    try:
        config_dict = _fixed(case)
        text = yaml.safe_dump(config_dict, sort_keys=True)
        replay = Path(replay_dir) / f"{case.name}.yaml"
        replay.write_text(text)
        row["config"] = config_dict
        row["replay"] = str(replay)
        result = plan(load_config(text=text))
        x = np.asarray(result.x_trj, dtype=float)
        row.update(
            status=result.status, converged=result.converged,
            message=result.message, stopping_rule=result.stopping_rule,
            iterations=int(result.iterations),
            ddp_iterations=int(result.ddp_iterations),
            solve_time_s=float(result.solve_time), cost=float(result.cost),
            max_constraint_violation=float(
                result.max_constraint_violation),
            kkt=result.kkt.as_dict() if result.kkt is not None else None,
            active_constraints={k: int(v) for k, v in
                                result.active_constraints.items()},
            nan=bool(not np.all(np.isfinite(x))),
            normal_force_rmse_N=float(result.metrics["normal_force_rmse_N"]),
            path_rmse_m=float(result.metrics["path_rmse_m"]))
    except Exception as error:  # a campaign records every failure
        row.update(status="error", converged=False, message=str(error),
                   traceback=traceback.format_exc(), nan=False)
    row["wall_time_s"] = time.perf_counter() - start
    return row


def run(count: int, seed: int, out: Path, workers: int = 2,
        progress: Callable[[str], None] | None = None,
        on_partial: Callable[[dict], None] | None = None,
        executor: str = "local", address: str | None = None) -> dict:
    """Draw, solve and summarize a campaign (``campaign`` section);
    ``on_partial(section)`` gets the summary of the cases done so far
    after each case (``complete: false``), e.g. to keep a file current.
    ``executor``/``address``: where the cases run
    (:mod:`~drake_softcto.benchmarks.executors`)."""
    from drake_softcto.benchmarks.executors import run_unordered

    cases = draw_cases(count, seed)
    replay_dir = Path(out) / "cases"
    replay_dir.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    start = time.perf_counter()
    for _, row in run_unordered(solve_case, [(case, str(replay_dir))
                                             for case in cases],
                                executor, workers, address):
        rows.append(row)
        if on_partial is not None:
            on_partial(summarize(sorted(rows, key=lambda r: r["name"]),
                                 count, seed, workers,
                                 time.perf_counter() - start, cases,
                                 complete=False, executor=executor))
        if progress is not None:
            progress(f"[{len(rows)}/{count}] {row['name']} "
                     f"{row['family']}: {row['status']}"
                     + (f", {row.get('iterations')} iterations, "
                        f"{row.get('solve_time_s', math.nan):.1f} s"
                        if row["status"] != "error" else ""))
    rows.sort(key=lambda r: r["name"])
    return summarize(rows, count, seed, workers,
                     time.perf_counter() - start, cases, executor=executor)


def summarize(rows: list[dict], count: int, seed: int, workers: int,
              wall_time: float, cases: list[CampaignCase],
              complete: bool = True, executor: str = "local") -> dict:
    """The ``campaign`` section: fractions overall and per family, the
    rows, and the failures with their replay files (``complete``: every
    drawn case is in ``cases``; fractions are of the cases done)."""
    def fraction(selected):
        return (float(np.mean([r["converged"] for r in selected]))
                if selected else None)

    families = {}
    for family in FAMILIES:
        selected = [r for r in rows if r["family"] == family]
        families[family] = {"cases": len(selected),
                            "converged_fraction": fraction(selected)}
    binding = [r for r in rows
               if r["family"] in ("wrench_limit", "capped_profile")]
    false_positives = [r["name"] for r in rows if r["converged"] and not (
        r.get("kkt") or {}).get("passed", False)]
    return {
        "count": count, "done": len(rows), "complete": complete,
        "seed": seed, "workers": workers, "executor": executor,
        "wall_time_s": wall_time,
        "converged_fraction": fraction(rows),
        "wrench_and_capped_converged_fraction": fraction(binding),
        "families": families,
        "errors": sum(r["status"] == "error" for r in rows),
        "nan": sum(bool(r.get("nan")) for r in rows),
        "converged_without_kkt_pass": false_positives,
        "failures": [{"name": r["name"], "family": r["family"],
                      "status": r["status"], "message": r["message"],
                      "replay": r.get("replay")}
                     for r in rows if not r["converged"]],
        "cases": rows,
        "draws": [asdict(c) for c in cases],
    }


def markdown(section: dict) -> str:
    """The campaign as a Markdown table, failures listed with their
    replay commands."""
    done = section.get("done", section["count"])
    lines = [f"# Campaign: {section['count']} cases, seed "
             f"{section['seed']}"
             + ("" if section.get("complete", True) else
                f" ({done} done, incomplete)"), "",
             f"Converged (KKT judge passed): "
             f"{_percent(section['converged_fraction'])}; wrench-limited "
             f"and capped profiles: "
             f"{_percent(section['wrench_and_capped_converged_fraction'])};"
             f" errors {section['errors']}, NaN {section['nan']}; "
             f"{section['workers']} worker(s), "
             f"{section['wall_time_s']:.0f} s wall.", "",
             "| family | cases | converged |", "| --- | ---: | ---: |"]
    for family, entry in section["families"].items():
        lines.append(f"| {family} | {entry['cases']} | "
                     f"{_percent(entry['converged_fraction'])} |")
    lines += ["", "| case | family | task | N | F_d [N] | status | "
              "iterations | solve [s] | stationarity | feasibility | "
              "complementarity |",
              "| --- | --- | --- | ---: | ---: | --- | ---: | ---: | ---: |"
              " ---: | ---: |"]
    for r in section["cases"]:
        p, k = r["parameters"], r.get("kkt") or {}
        lines.append(
            f"| {r['name']} | {r['family']} | {p['task']} | "
            f"{p['horizon']} | {p['desired_normal_force']:.2f} | "
            f"{r['status']} | {r.get('iterations', '')} | "
            f"{_number(r.get('solve_time_s'), '.1f')} | "
            f"{_number(k.get('stationarity'), '.1e')} | "
            f"{_number(k.get('feasibility'), '.1e')} | "
            f"{_number(k.get('complementarity'), '.1e')} |")
    if section["failures"]:
        lines += ["", "## Failures (replay: `softcto plan --config "
                  "FILE`)", ""]
        for f in section["failures"]:
            lines.append(f"- {f['name']} ({f['family']}): {f['status']}: "
                         f"{f['message'][:300]} -- `{f['replay']}`")
    return "\n".join(lines) + "\n"


def _percent(value) -> str:
    return "n/a" if value is None else f"{100.0 * value:.0f} %"


def _number(value, spec: str) -> str:
    return "" if value is None else format(float(value), spec)
