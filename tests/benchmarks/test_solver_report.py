"""The solver benchmark's reporting: one accuracy criterion on traces,
lower bounds written as such, exponents only over accurate runs; its
warm-start case."""

import numpy as np
import pytest

from drake_softcto.benchmarks.cases import case_config
from drake_softcto.benchmarks.solvers import (
    ACCURACY_VIOLATION,
    IterateRecorder,
    _section,
    _shifted,
    admm_config,
    markdown,
    perturbed_start,
    rejudge,
)
from drake_softcto.paper import layout as L
from drake_softcto.paper.problem import SoftContactProblem
from drake_softcto.planning import plan
from drake_softcto.problem.config import load_config


def _case(solver, horizon, time, cost, violation, task="circle",
          trace=None):
    """A solve whose trace reaches ``(cost, violation)`` at its end, or
    the given ``trace`` of (time, cost, violation) rows."""
    rows = trace or [(0.0, 100.0, 1.0), (time, cost, violation)]
    t, j, v = (list(c) for c in zip(*rows, strict=True))
    return {"task": task, "horizon": horizon, "solver": solver,
            "status": "converged" if violation < 1e-3 else "time_limit",
            "converged": violation < 1e-3, "message": "",
            "solve_time_s": time, "iterations": 10, "cost": cost,
            "initial_cost": 100.0, "max_constraint_violation": violation,
            "normal_force_rmse_N": 0.0, "path_rmse_m": 0.0,
            "trace": {"time": t, "cost": j, "max_violation": v}}


def test_capped_competitor_gives_a_lower_bound_and_no_exponent():
    cases = [
        _case("admm", 50, 2.0, 3.0000, 1e-8),
        _case("ipopt", 50, 600.0, 3.5, 1e-2),  # capped, infeasible
        # accurate at 40 s (0.05 % above), then 0.3 % above at 80 s.
        _case("snopt", 50, 80.0, 3.009, 1e-6, trace=[
            (0.0, 100.0, 1.0), (40.0, 3.0015, 1e-6), (80.0, 3.009, 1e-6)]),
        _case("admm", 100, 4.0, 3.9, 1e-8),
        _case("ipopt", 100, 600.0, 3.9, 1e-6),
        _case("snopt", 100, 80.0, 3.95, 1e-6),  # 1.3 % above: not accurate
    ]
    section = _section(cases, "hold", 600.0)
    by = {(c["solver"], c["horizon"]): c for c in section["cases"]}
    assert by["admm", 50]["reached_accuracy"]
    assert not by["ipopt", 50]["reached_accuracy"]
    assert by["ipopt", 50]["time_to_accuracy_s"] is None
    # Reached on its trace, left it at the end.
    assert by["snopt", 50]["time_to_accuracy_s"] == 40.0
    assert not by["snopt", 50]["final_accurate"]
    assert by["ipopt", 100]["reached_accuracy"]
    assert not by["snopt", 100]["reached_accuracy"]
    r50, r100 = section["ratios"]
    assert r50["ipopt_over_admm_lower_bound"]
    assert r50["ipopt_over_admm"] == 300.0  # its whole solve
    assert not r50["snopt_over_admm_lower_bound"]
    assert r50["snopt_over_admm"] == 20.0  # times to accuracy
    table = markdown(section)
    assert "> 300.0" in table and "| 20.0 |" in table
    # Only accurate runs enter an exponent: ipopt has one at N = 100
    # alone, snopt one at N = 50 alone; admm both.
    assert set(section["scaling_exponent"]) == {"admm"}
    assert section["scaling_runs"] == {"admm": 2, "ipopt": 1, "snopt": 1}


def test_an_infeasible_low_cost_is_not_the_best():
    cases = [_case("admm", 50, 2.0, 3.0, 1e-8),
             _case("ipopt", 50, 60.0, 2.0, 1e-3)]  # lower but infeasible
    (row,) = _section(cases, "hold", 600.0)["ratios"]
    assert row["admm_reached_accuracy"]
    assert row["ipopt_over_admm_lower_bound"]


def test_a_transient_below_the_optimum_is_neither_best_nor_accurate():
    # 1 % below the optimum at a violation within the bound, on the way.
    cases = [_case("admm", 50, 3.0, 5.44, 1e-8, trace=[
        (0.0, 100.0, 1.0), (0.9, 5.385, 7.5e-5), (3.0, 5.44, 1e-8)])]
    (row,) = _section(cases, "hold", 600.0)["cases"]
    assert row["best_cost"] == 5.44
    assert row["time_to_accuracy_s"] == 3.0


def test_a_saved_section_is_judged_again_from_its_traces():
    cases = [_case("admm", 50, 2.0, 3.0, 1e-8),
             _case("snopt", 50, 80.0, 3.0015, 1e-6, trace=[
                 (0.0, 100.0, None), (40.0, 3.0015, 1e-6)])]
    section = _section(cases, "hold", 600.0)
    for c in section["cases"]:  # as a reader of the JSON would find it
        c["time_to_accuracy_s"] = c["reached_accuracy"] = None
    again = rejudge(section)
    assert again["ratios"][0]["snopt_over_admm"] == 20.0
    assert again["cases"][1]["time_to_accuracy_s"] == 40.0


def test_admm_promise_is_no_looser_than_the_accuracy():
    """The ADMM's path-constraint tolerance is lowered to the accuracy's
    violation bound, never raised; nothing else changes."""
    config = load_config(text=case_config("centripetal_friction", 50))
    assert config.solver.coupling_tolerance > ACCURACY_VIOLATION
    tight = admm_config(config)
    assert tight.solver.coupling_tolerance == ACCURACY_VIOLATION
    assert config.solver.violation_tolerance is None
    assert tight.solver.violation_tolerance == ACCURACY_VIOLATION
    assert tight.solver.horizon == config.solver.horizon
    assert tight.constraints == config.constraints
    tighter = admm_config(load_config(text=(
        "solver: {coupling_tolerance: 1e-6, violation_tolerance: 1e-7}\n")))
    assert tighter.solver.coupling_tolerance == 1e-6
    assert tighter.solver.violation_tolerance == 1e-7


def test_no_ratio_when_the_admm_is_not_accurate():
    cases = [_case("admm", 50, 2.0, 5.0, 1e-2),
             _case("ipopt", 50, 60.0, 3.0, 1e-6)]
    (row,) = _section(cases, "hold", 600.0)["ratios"]
    assert row["admm_reached_accuracy"] is False
    assert row["ipopt_over_admm"] is None


def test_recorder_thins_by_time_and_keeps_the_last_iterate():
    recorder = IterateRecorder(interval=1.0, relative=0.0)
    x, u = np.zeros((2, 3)), np.zeros((1, 2))
    for t in (0.0, 0.2, 0.5, 1.1, 1.3):
        x[0, 0] = t
        recorder(t, x, u)
    times = [p[0] for p in recorder.points]
    assert times == [0.0, 1.1]
    assert recorder.points[1][1][0, 0] == 1.1  # a copy, not the array
    assert recorder._last[0] == 1.3


@pytest.fixture(scope="module")
def converged():
    config = load_config(text=case_config("max_normal_force", 30))
    problem = SoftContactProblem(config)
    result = plan(config, problem=problem)
    yield config, problem, result
    problem.close()


def test_warm_start_problem_and_guess(converged):
    config, problem, result = converged
    x, u = result.model_x, result.model_u
    x0 = perturbed_start(problem, x[1])
    # 0.5 mm of tip, 0.1 N of normal force, the tool on the arm.
    assert np.linalg.norm(x0[L.P_E] - x[1][L.P_E]) == pytest.approx(5e-4,
                                                                     rel=1e-6)
    assert x0[L.F][2] - x[1][L.F][2] == pytest.approx(0.1, abs=1e-12)
    assert problem.violations(np.tile(x0, (2, 1)), u[:1])["coupling"] < 1e-12
    guess = _shifted(problem, x, u, x0)
    force_before = problem.reference.normal_force.copy()
    problem.shift(1, x0)
    np.testing.assert_array_equal(problem.reference.normal_force[:-1],
                                  force_before[1:])
    assert np.array_equal(problem.x0, x0)
    # The shifted plan with its splitting re-solves to the accuracy in a
    # few iterations.
    again = plan(config, problem=problem, warm_start=guess,
                 duals=result.duals.shifted(1))
    assert again.status == "converged", again.message
    assert again.max_constraint_violation <= 1e-4
    assert again.iterations < result.iterations / 2


def test_duals_of_another_problem_are_refused(converged):
    config, problem, result = converged
    duals = result.duals.shifted(0)
    duals.w_x = duals.w_x[:-1]
    with pytest.raises(ValueError, match="duals.w_x"):
        plan(config, problem=problem, duals=duals)


def test_warm_start_table_keeps_times_and_ratios_apart(tmp_path):
    """Times in one table, speed-ups in another, and a cold solve of the
    shifted problem that failed is said (not hidden in a ratio); the
    figure is titled by the task that ran."""
    from drake_softcto.benchmarks.solvers import _judge_warm, plot

    cases = [_case("admm", 50, 2.0, 1.0, 1e-6, task="line")]
    cold = _case("admm", 50, 9.0, 1.0, 0.05, task="cold")
    cold["status"] = "max_iterations"
    warm = {"cold_admm": cold,
            "solvers": {"admm": _case("admm", 50, 0.5, 1.0, 1e-6,
                                      task="warm")}}
    _judge_warm(warm, 2.0)
    section = _section(cases, "hold", 600.0, "tasks",
                       [dict(task="line", horizon=50, **warm)])
    text = markdown(section)
    times = text[text.index("| case | N | solver | warm [s]"):
                 text.index("Speed-up")]
    assert "cold /" not in times  # no ratio in the time column
    assert "| line | 50 | admm, cold | - | max_iterations |" in text
    assert "did not converge (max_iterations" in text
    assert "| line | 50 | admm | - | 4.0 |" in text  # 2.0 / 0.5
    figure = plot(section, tmp_path / "t.png")
    assert figure.stat().st_size > 5_000
    with pytest.raises(ValueError, match="no case ran"):
        plot(_section([], "hold", 600.0, "tasks"), tmp_path / "e.png")
