"""``softcto benchmark --only solvers`` writes the documented files."""

import json

from drake_softcto.cli.main import main


def test_solver_benchmark_files_and_schema(tmp_path):
    out = tmp_path / "bench"
    code = main(["benchmark", "--only", "solvers", "--cases", "circle",
                 "--horizons", "50", "60", "--solvers", "admm",
                 "--reaching-horizons", "20", "--time-limit", "120",
                 "--out", str(out)])
    assert code == 0
    section = json.loads((out / "benchmark.json").read_text())["solvers"]
    assert [c["horizon"] for c in section["cases"]] == [50, 60]
    for case in section["cases"]:
        for key in ("task", "horizon", "solver", "status", "solve_time_s",
                    "iterations", "cost", "max_constraint_violation",
                    "normal_force_rmse_N", "time_to_accuracy_s",
                    "reached_accuracy", "final_accurate", "kkt",
                    "kkt_passed", "own_test_passed",
                    "time_to_kkt_accuracy_s", "time_per_iteration_s",
                    "input_distance_to_best",
                    "cost_gap_to_certified_best_pct"):
            assert key in case, key
        assert case["status"] == "converged"
        assert case["reached_accuracy"]
        trace = case["trace"]
        assert case["kkt_passed"]
        # At most one row per ADMM iteration (thinned to 1 % of the time
        # elapsed, or 0.05 s) and the returned iterate, in time.
        assert min(3, case["iterations"]) <= len(trace["time"]) <= (
            case["iterations"] + 1)
        assert trace["time"] == sorted(trace["time"])
        assert trace["time"][-1] == case["solve_time_s"]
    assert set(section["scaling_exponent"]) == {"admm"}
    assert [r["horizon"] for r in section["ratios"]] == [50, 60]
    reach = section["reaching"]["cases"]
    assert reach[0]["horizon"] == 20 and reach[0]["ours_iterations"] >= 1
    if section["reaching"]["crocoddyl"]:
        # Crocoddyl at its best (C++ actuation) first, the Python
        # callback as a labelled extra.
        assert [r["crocoddyl_actuation"] for r in reach] == ["cpp",
                                                             "python"]
        assert all(r["ours_over_crocoddyl_time"] > 0 for r in reach)
    assert (out / "benchmark.md").read_text().startswith("# Solver")
    assert (out / "solve_time_vs_horizon.png").stat().st_size > 10_000
    assert (out / "convergence_circle_n50.png").stat().st_size > 10_000


def test_benchmark_refuses_bad_options(tmp_path):
    assert main(["benchmark", "--only", "solvers", "--time-limit", "0",
                 "--out", str(tmp_path)]) == 2
    assert main(["benchmark", "--only", "solvers", "--horizons", "0",
                 "--out", str(tmp_path)]) == 2
    assert main(["benchmark", "--only", "solvers", "--suite",
                 "constrained", "--cases", "circle", "--out",
                 str(tmp_path)]) == 2
