"""``softcto plan``, ``plot`` and ``print-config``: files and exit codes."""

import json
import subprocess
import sys

import numpy as np
import pytest

from drake_softcto.cli.main import main
from drake_softcto.paper import layout as L
from drake_softcto.problem.config import Config, config_to_yaml, load_config

SMALL = ("task: {duration: 2.0, size: 0.03}\n"
         "solver: {horizon: 30, workers: 1}\n")


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    root = tmp_path_factory.mktemp("plan")
    config = root / "small.yaml"
    config.write_text(SMALL)
    out = root / "line"
    code = main(["plan", "--task", "line", "--config", str(config),
                 "--out", str(out), "--html", "--quiet"])
    return code, out, root


def test_plan_writes_the_documented_files(planned):
    code, out, _ = planned
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    for key in ("schema_version", "drake_version", "config", "task",
                "solver", "status", "iterations", "ddp_iterations",
                "solve_time_s", "cost", "primal_residual", "dual_residual",
                "max_constraint_violation", "normal_force_rmse_N",
                "path_rmse_m", "horizon", "dt", "trace"):
        assert key in summary, key
    assert summary["status"] == "converged" and summary["solver"] == "admm"
    kkt = summary["kkt"]
    assert kkt["passed"] is True
    assert kkt["stationarity"] <= kkt["tolerances"]["stationarity"]
    assert kkt["feasibility"] <= kkt["tolerances"]["feasibility"]
    assert summary["task"] == "line" and summary["horizon"] == 30
    assert summary["config"]["task"]["path"] == "line"
    assert summary["max_constraint_violation"] <= 1e-3
    assert summary["ddp_iterations"] >= summary["iterations"] >= 1
    assert len(summary["trace"]["primal_residual"]) == summary["iterations"]
    data = np.load(out / "trajectory.npz", allow_pickle=False)
    assert data["states"].shape == (31, 29)
    assert data["inputs"].shape == (30, 13)
    assert data["times"].shape == (31,)
    assert data["reference_tip_position"].shape == (31, 3)
    assert data["reference_force"].shape == (31, 3)
    assert list(data["state_names"]) == list(L.STATE_NAMES)
    assert list(data["input_names"]) == list(L.INPUT_NAMES)
    F_z = data["states"][:, L.F][:, 2]
    rmse = np.sqrt(np.mean((F_z - data["reference_force"][:, 2]) ** 2))
    assert rmse == pytest.approx(summary["normal_force_rmse_N"], rel=1e-6,
                                 abs=1e-12)


def test_plan_html_is_a_self_contained_recording(planned):
    _, out, _ = planned
    html = (out / "plan.html").read_text()
    assert len(html) > 100_000  # meshes and the recording are inlined
    assert "<script src=" not in html  # no external scripts to fetch
    assert "embedded-json" in html and "animation" in html


def test_plot_redraws_the_figures_without_solving(planned):
    _, out, _ = planned
    for png in out.glob("*.png"):
        png.unlink()
    assert main(["plot", str(out)]) == 0
    names = sorted(p.name for p in out.glob("*.png"))
    assert names == ["convergence.png", "forces.png", "joints.png",
                     "path.png"]
    assert main(["plot", str(out / "missing")]) == 2


def test_a_plan_that_does_not_converge_exits_1_and_says_why(planned):
    _, _, root = planned
    config = root / "one_iteration.yaml"
    config.write_text(SMALL.replace("workers: 1",
                                    "workers: 1, max_iterations: 1"))
    out = root / "not_converged"
    # An earlier run's recording and export must not stay beside the plan.
    out.mkdir()
    for stale in ("plan.html", "export.csv", "export.npz"):
        (out / stale).write_text("an earlier plan's")
    code = main(["plan", "--task", "circle", "--config", str(config),
                 "--out", str(out), "--quiet"])
    assert code == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "max_iterations"
    assert summary["iterations"] == 1
    assert not any((out / stale).exists()
                   for stale in ("plan.html", "export.csv", "export.npz"))
    # The judge's report of the unconverged iterate says why.
    assert summary["kkt"]["passed"] is False


def test_print_config_round_trips_the_defaults():
    done = subprocess.run(
        [sys.executable, "-m", "drake_softcto", "print-config"],
        capture_output=True, text=True)
    assert done.returncode == 0
    assert done.stdout == config_to_yaml(load_config())
    assert load_config(text=done.stdout) == load_config()
    assert isinstance(load_config(), Config)


@pytest.mark.parametrize("text, field", [
    ("task: {pth: line}", "task.pth"),
    ("material: {youngs_modulus: -3}", "material.youngs_modulus"),
    ("task: {duration: 2.0}\nsolver: {horizon: 30, dt: 0.1}",
     "solver.dt"),
])
def test_bad_config_exits_2_in_one_line(tmp_path, text, field):
    config = tmp_path / "bad.yaml"
    config.write_text(text)
    done = subprocess.run(
        [sys.executable, "-m", "drake_softcto", "plan", "--config",
         str(config), "--out", str(tmp_path / "out")],
        capture_output=True, text=True)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    error = [line for line in done.stderr.splitlines()
             if line.startswith("error:")]
    assert len(error) == 1 and field in error[0], done.stderr
    assert not (tmp_path / "out").exists()


TINY = ("task: {duration: 0.32, size: 0.005}\n"
        "solver: {horizon: 4, workers: 1, initial_guess: hold}\n")


def test_nlp_solvers_share_the_cli_and_the_summary_schema(planned):
    _, admm_out, root = planned
    config = root / "tiny.yaml"
    config.write_text(TINY)
    out = root / "snopt"
    code = main(["plan", "--task", "line", "--config", str(config),
                 "--solver", "snopt", "--out", str(out), "--quiet"])
    assert code == 0
    snopt = json.loads((out / "summary.json").read_text())
    admm = json.loads((admm_out / "summary.json").read_text())
    assert set(snopt) == set(admm)
    assert snopt["solver"] == "snopt" and snopt["status"] == "converged"
    assert snopt["max_constraint_violation"] < 1e-3
    # The solver's own output is kept, and the trace's time axis spans
    # the whole solve (it ended at the first rows' evaluations).
    assert "SNOPT" in (out / "snopt.log").read_text()
    assert snopt["trace"]["time"][-1] == pytest.approx(
        snopt["solve_time_s"], rel=0.2)
    capped = root / "tiny_capped.yaml"
    capped.write_text(TINY.replace("initial_guess: hold",
                                   "initial_guess: hold, time_limit: 0.5"))
    out = root / "ipopt"
    code = main(["plan", "--task", "line", "--config", str(capped),
                 "--solver", "ipopt", "--out", str(out), "--quiet"])
    assert code == 1
    ipopt = json.loads((out / "summary.json").read_text())
    assert ipopt["status"] == "time_limit" and ipopt["solver"] == "ipopt"
    assert (out / "trajectory.npz").is_file()


def test_summary_says_what_stopped_the_solve_and_what_was_active(planned):
    _, out, _ = planned
    summary = json.loads((out / "summary.json").read_text())
    # Every rule a converged solve can end by (solvers/admm.py).
    assert summary["stopping_rule"] in (
        "residuals", "residuals+polish", "early_polish", "kkt",
        "kkt+polish")
    assert sum(summary["ddp_statuses"].values()) >= summary["iterations"]
    assert set(summary["active_constraints"]) >= {
        "joint_positions", "wrench_force", "min_normal_force",
        "max_normal_force", "centripetal_friction"}
    assert summary["drake_version"][0].isdigit()  # not "unknown"
    trace = summary["trace"]
    for key in ("cost", "primal_residual", "primal_tolerance",
                "dual_residual", "dual_tolerance", "stationarity", "time"):
        assert len(trace[key]) == summary["iterations"], key


def test_warm_start_certifies_a_plan_with_ipopt(planned):
    """IPOPT started at the ADMM's plan (same problem, same judge) does
    not find a lower cost: a KKT cross-check from the command line (at
    N = 6: at N = 4 the line has two local minima 20 % apart, and IPOPT's
    path from the plan went to either with 1e-8 perturbations of it,
    ``tests/welded/test_problem.py``)."""
    _, admm_out, root = planned
    config = root / "tiny6.yaml"
    config.write_text(TINY.replace("horizon: 4", "horizon: 6"))
    admm = root / "tiny_admm"
    assert main(["plan", "--task", "line", "--config", str(config),
                 "--out", str(admm), "--quiet"]) == 0
    out = root / "tiny_certificate"
    assert main(["plan", "--task", "line", "--config", str(config),
                 "--solver", "ipopt", "--warm-start",
                 str(admm / "trajectory.npz"), "--out", str(out),
                 "--quiet"]) == 0
    first = json.loads((admm / "summary.json").read_text())
    second = json.loads((out / "summary.json").read_text())
    assert "Ipopt" in (out / "ipopt.log").read_text()
    trace = second["trace"]
    assert len(trace["time"]) == len(trace["cost"]) == second[
        "iterations"] + 1
    assert trace["time"] == sorted(trace["time"])
    assert trace["time"][-1] == pytest.approx(second["solve_time_s"],
                                              rel=0.2)
    assert second["cost"] >= first["cost"] * (1 - 1e-3)
    assert second["max_constraint_violation"] < 1e-4
    # A plan of another horizon is refused before solving.
    assert main(["plan", "--task", "line", "--config", str(config),
                 "--warm-start", str(admm_out / "trajectory.npz"),
                 "--out", str(root / "mismatch"), "--quiet"]) == 2
    assert not (root / "mismatch").exists()


def test_outputs_and_config_are_checked_before_solving(tmp_path, capsys):
    occupied = tmp_path / "a_file"
    occupied.write_text("not a directory")
    assert main(["plan", "--task", "line", "--out", str(occupied),
                 "--quiet"]) == 2
    assert "--out" in capsys.readouterr().err
    broken = tmp_path / "broken.yaml"
    broken.write_text("task: [1, 2\n")
    assert main(["plan", "--task", "circle", "--config", str(broken),
                 "--out", str(tmp_path / "o1")]) == 2
    assert "YAML" in capsys.readouterr().err
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text("task: {path: hexagon}\n")  # --task must not hide it
    assert main(["plan", "--task", "circle", "--config", str(wrong),
                 "--out", str(tmp_path / "o2")]) == 2
    assert "task.path" in capsys.readouterr().err
    assert not (tmp_path / "o1").exists() and not (tmp_path / "o2").exists()


def test_every_json_carries_its_provenance(planned):
    _, out, _ = planned
    summary = json.loads((out / "summary.json").read_text())
    prov = summary["provenance"]
    assert prov["drake_version"][0].isdigit()
    assert prov["drake_softcto_version"] != "unknown"
    assert prov["config"]["task"]["path"] == "line"
    assert prov["git_commit"] is None or len(prov["git_commit"]) >= 40


def test_export_samples_the_plan_at_the_controller_rate(planned, tmp_path):
    from drake_softcto.export import plan_trajectories
    from drake_softcto.results import read_trajectory

    _, out, _ = planned
    plan = read_trajectory(out)
    trj = plan_trajectories(plan)
    t, x, u = plan["times"], plan["states"], plan["inputs"]
    for i in (0, 7, len(t) - 1):  # through the knots
        np.testing.assert_allclose(trj["q"].value(t[i]).ravel(),
                                   x[i, L.Q], atol=1e-12)
        np.testing.assert_allclose(trj["force"].value(t[i]).ravel(),
                                   x[i, L.F], atol=1e-12)
    mid = 0.5 * (t[3] + t[4])  # the input held over its interval
    np.testing.assert_allclose(trj["W_u"].value(mid).ravel(), u[3, L.W_U])
    # qdot is q's derivative (central differences of the Hermite cubic).
    h = 1e-6
    fd = (trj["q"].value(mid + h) - trj["q"].value(mid - h)).ravel() / (
        2 * h)
    np.testing.assert_allclose(trj["qdot"].value(mid).ravel(), fd,
                               atol=1e-6)
    csv = tmp_path / "plan.csv"
    assert main(["export", str(out), "--rate", "1000", "--out",
                 str(csv)]) == 0
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    header = csv.read_text().splitlines()[0].split(",")
    assert header[0] == "time_s" and len(header) == table.shape[1] == 34
    assert table.shape[0] == int(round((t[-1] - t[0]) * 1000)) + 1
    np.testing.assert_allclose(np.diff(table[:, 0]), 1e-3, atol=1e-12)
    assert main(["export", str(out), "--format", "npz", "--rate", "250",
                 "--out", str(tmp_path / "plan.npz")]) == 0
    with np.load(tmp_path / "plan.npz") as data:
        assert data["q"].shape == (int(round(t[-1] * 250)) + 1, 7)
    assert main(["export", str(out), "--rate", "0"]) == 2


def test_plan_says_before_solving_when_no_sliding_force_remains(tmp_path,
                                                                 capsys):
    """A wrench force limit of 0.5 N: the tool's weight alone (2.9 N)
    needs F_n >= 2.4 N while sliding needs F_n <= (0.5 N - k_d v) / mu <
    0: said before the solve, and in the failed plan's message."""
    config = tmp_path / "tight.yaml"
    config.write_text("task: {duration: 0.32, size: 0.005}\n"
                      "solver: {horizon: 4, max_iterations: 2}\n"
                      "constraints: {wrench_force_limit: 0.5}\n")
    out = tmp_path / "out"
    code = main(["plan", "--task", "line", "--config", str(config),
                 "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert "warning: constraints.wrench_force_limit 0.5 N leaves no " \
           "sliding normal force" in err
    assert code == 1
    summary = json.loads((out / "summary.json").read_text())
    assert "leaves no sliding normal force" in summary["message"]
