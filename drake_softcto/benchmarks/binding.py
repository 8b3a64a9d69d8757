"""Every binding set on the circle, solved from the default guess and
judged (``softcto benchmark --only binding``): the cases of
:data:`~drake_softcto.benchmarks.cases.BINDING_CASES` (one set each)
, :data:`~drake_softcto.benchmarks.cases.COMBINED_CASES` (the wrench
and force sets together) and :data:`~drake_softcto.benchmarks.cases.
PROFILE_CASES` (the force sets under constant and ramp or sine profiles,
the torque limit) at each horizon, with ADMM and DDP iteration
counts, the solve time, the KKT judge's report and the sets found
active."""

from __future__ import annotations

import time
from collections.abc import Callable

from drake_softcto.benchmarks.cases import (
    BINDING_CASES,
    COMBINED_CASES,
    PROFILE_CASES,
    binding_case_config,
)


def binding_sets(name: str) -> tuple[str, ...]:
    """The sets case ``name`` makes bind."""
    for cases in (COMBINED_CASES, PROFILE_CASES):
        if name in cases:
            return cases[name][2]
    return (name,)


def run(horizons: list[int], progress: Callable[[str], None] | None = None
        ) -> dict:
    """One row per case and horizon (module docstring)."""
    from drake_softcto.planning import plan
    from drake_softcto.problem.config import load_config

    rows = []
    for horizon in horizons:
        for name in (*sorted(BINDING_CASES), *sorted(COMBINED_CASES),
                     *sorted(PROFILE_CASES)):
            config = load_config(text=binding_case_config(name, horizon))
            start = time.perf_counter()
            result = plan(config)
            wall = time.perf_counter() - start
            sets = binding_sets(name)
            row = {
                "case": name, "horizon": horizon, "status": result.status,
                "stopping_rule": result.stopping_rule,
                "iterations": int(result.iterations),
                "ddp_iterations": int(result.ddp_iterations),
                "solve_time_s": float(result.solve_time),
                "wall_time_s": wall, "cost": float(result.cost),
                "max_constraint_violation": float(
                    result.max_constraint_violation),
                "binding_sets": list(sets),
                "active": {s: int(result.active_constraints[s])
                           for s in sets},
                "kkt": result.kkt.as_dict() if result.kkt else None}
            rows.append(row)
            if progress is not None:
                progress(f"{name} N={horizon}: {row['status']}, "
                         f"{row['iterations']} / {row['ddp_iterations']} "
                         f"iterations, {row['solve_time_s']:.1f} s")
    return {"horizons": list(horizons), "cases": rows}


def markdown(section: dict) -> str:
    lines = ["# Binding sets on the circle (default model, from hold)", "",
             "| case | N | status | ADMM it. | DDP it. | solve [s] | "
             "active | stationarity | feasibility | complementarity |",
             "| --- | ---: | --- | ---: | ---: | ---: | --- | ---: | ---: |"
             " ---: |"]
    for r in section["cases"]:
        k = r["kkt"] or {}

        def num(key, k=k):
            value = k.get(key)
            return "" if value is None else f"{value:.1e}"

        active = ", ".join(f"{s} {n}" for s, n in r["active"].items())
        lines.append(
            f"| {r['case']} | {r['horizon']} | {r['status']} | "
            f"{r['iterations']} | {r['ddp_iterations']} | "
            f"{r['solve_time_s']:.1f} | {active} | {num('stationarity')} | "
            f"{num('feasibility')} | {num('complementarity')} |")
    return "\n".join(lines) + "\n"
