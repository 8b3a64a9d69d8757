"""The solver benchmark's reporting: one accuracy criterion, lower
bounds written as such, exponents only over accurate runs."""

from drake_softcto.benchmarks.solvers import _section, markdown


def _case(solver, horizon, time, cost, violation, task="circle"):
    return {"task": task, "horizon": horizon, "solver": solver,
            "status": "converged" if violation < 1e-3 else "time_limit",
            "converged": violation < 1e-3, "message": "",
            "solve_time_s": time, "iterations": 10, "cost": cost,
            "initial_cost": 100.0, "max_constraint_violation": violation,
            "normal_force_rmse_N": 0.0, "path_rmse_m": 0.0}


def test_capped_competitor_gives_a_lower_bound_and_no_exponent():
    cases = [
        _case("admm", 50, 2.0, 3.0000, 1e-8),
        _case("ipopt", 50, 600.0, 3.5, 1e-2),  # capped, infeasible
        _case("snopt", 50, 40.0, 3.0015, 1e-6),  # 0.05 % above: accurate
        _case("admm", 100, 4.0, 3.9, 1e-8),
        _case("ipopt", 100, 600.0, 3.9, 1e-6),
        _case("snopt", 100, 80.0, 3.95, 1e-6),  # 1.3 % above: not accurate
    ]
    section = _section(cases, "hold", 600.0)
    by = {(c["solver"], c["horizon"]): c for c in section["cases"]}
    assert by["admm", 50]["reached_accuracy"]
    assert not by["ipopt", 50]["reached_accuracy"]
    assert by["snopt", 50]["reached_accuracy"]
    assert by["ipopt", 100]["reached_accuracy"]
    assert not by["snopt", 100]["reached_accuracy"]
    assert by["ipopt", 50]["accuracy_time_bound_s"] is None
    r50, r100 = section["ratios"]
    assert r50["ipopt_over_admm_lower_bound"]
    assert not r50["snopt_over_admm_lower_bound"]
    assert r50["snopt_over_admm"] == 20.0
    table = markdown(section)
    assert "> 300.0" in table and "| 20.0 |" in table
    # Only accurate runs enter an exponent: ipopt has one at N = 100
    # alone, snopt one at N = 50 alone; admm both.
    assert set(section["scaling_exponent"]) == {"admm"}
    assert section["scaling_runs"] == {"admm": 2, "ipopt": 1, "snopt": 1}


def test_no_ratio_when_the_admm_is_not_accurate():
    cases = [_case("admm", 50, 2.0, 5.0, 1e-2),
             _case("ipopt", 50, 60.0, 3.0, 1e-6)]
    (row,) = _section(cases, "hold", 600.0)["ratios"]
    assert row["admm_reached_accuracy"] is False
    assert row["ipopt_over_admm"] is None
