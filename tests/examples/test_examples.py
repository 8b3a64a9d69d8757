"""The example scripts run as users run them (small settings)."""

import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _run(script, *args, cwd):
    done = subprocess.run([sys.executable, str(EXAMPLES / script), *args],
                          capture_output=True, text=True, cwd=cwd,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_plan_execute_playback(tmp_path):
    out = _run("plan_execute_playback.py", "--task", "line", "--horizon",
               "20", "--duration", "1.0", "--out", str(tmp_path), cwd=tmp_path)
    assert "executed (position + wrench)" in out
    for name in ("planned.html", "executed.html"):
        assert (tmp_path / name).stat().st_size > 100_000


def test_compare_with_drake_solvers(tmp_path):
    out = _run("compare_with_drake_solvers.py", "--solvers", "snopt",
               cwd=tmp_path)
    assert "admm" in out and "snopt" in out and "converged" in out


def test_mpc_in_the_loop(tmp_path):
    out = _run("mpc_in_the_loop.py", "--task", "line", "--duration", "1.0",
               cwd=tmp_path)
    assert "MPC updates" in out and "open loop" in out


def test_curved_surface(tmp_path):
    """A short line across the cylinder: planned (KKT judge), executed in
    the station's compliant cylinder, recorded."""
    out = _run("curved_surface.py", "--surface", "cylinder", "--paths",
               "line", "--duration", "1.0", "--size", "0.04", "--out",
               str(tmp_path), cwd=tmp_path)
    assert "cylinder line: converged, KKT passed" in out
    assert "executed: normal-force RMSE" in out
    for name in ("planned.html", "executed.html", "summary.json"):
        assert (tmp_path / "line" / name).stat().st_size > 1000


def test_friction_minima(tmp_path):
    """Two perturbed starts of the line at the default regularization:
    each solved, the minima listed, the JSON written."""
    import json

    out = _run("friction_minima.py", "--task", "line", "--speeds", "1e-3",
               "--starts", "2", "--scale", "0.1", "--out", str(tmp_path),
               cwd=tmp_path)
    assert "eps 0.001: default cost" in out
    run = json.loads((tmp_path / "minima.json").read_text())["runs"][0]
    assert len(run["starts"]) == 2
    assert run["converged_starts"] >= 1  # a 0.1 N m noise is recovered
    assert run["minima_costs"][0] <= run["default_cost"]


def test_every_example_config_loads():
    """The README's configs (planner and world files alike) are valid."""
    from drake_softcto.problem.config import load_config

    configs = sorted(EXAMPLES.glob("*.yaml"))
    assert any(p.name == "mpc_estimate.yaml" for p in configs)
    for path in configs:
        load_config(path)
    assert load_config(EXAMPLES / "mpc_estimate.yaml").mpc.estimate == (
        "stiffness_height")
