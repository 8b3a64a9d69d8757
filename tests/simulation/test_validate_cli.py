"""``softcto validate`` end to end on a short line, and the virtual
experiments feeding the identification."""

import json

import numpy as np
import pytest

from drake_softcto.cli.main import main
from drake_softcto.identification.data import IndentationData, SlidingData
from drake_softcto.identification.fits import fit_friction, fit_indentation
from drake_softcto.problem.config import load_config
from drake_softcto.simulation.experiments import (
    IndentationProtocol,
    SlidingProtocol,
    indentation_experiment,
    sliding_experiment,
)

SHORT = ("task: {duration: 1.2, size: 0.03}\n"
         "solver: {horizon: 24, workers: 1}\n"
         "controller: {stiffness_sweep: [500, 2000], settle_time: 0.3}\n")


@pytest.fixture(scope="module")
def validated(tmp_path_factory):
    root = tmp_path_factory.mktemp("validate")
    config = root / "short.yaml"
    config.write_text(SHORT)
    out = root / "line"
    code = main(["validate", "--task", "line", "--config", str(config),
                 "--out", str(out), "--html"])
    return code, out, root


def test_validate_writes_metrics_for_both_modes(validated):
    code, out, _ = validated
    assert code == 0
    summary = json.loads((out / "line" / "validation.json").read_text())
    index = json.loads((out / "validation.json").read_text())
    assert list(index["tasks"]) == ["line"]
    summary.pop("provenance")
    assert index["tasks"]["line"] == summary
    assert index["provenance"]["config"]["task"]["path"] == "line"
    assert summary["task"] == "line"
    w = summary["modes"]["position_wrench"]
    p = summary["modes"]["position_only"]
    for m in (w, p):
        for key in ("normal_force_rmse_N", "path_rmse_m",
                    "max_normal_force_N"):
            assert np.isfinite(m[key]), key
    assert set(w["prediction_rmse_N"]) >= {"normal", "tangential",
                                           "lateral"}
    assert "prediction_rmse_N" not in p
    # The feedforward is what holds the force: position only loses most
    # of it (the pad is stiffer than the 1000 N/m controller spring).
    assert p["normal_force_rmse_N"] > 3.0 * w["normal_force_rmse_N"]
    assert w["normal_force_rmse_N"] < 0.15 * 5.0
    assert w["path_rmse_m"] < 2e-3
    ks = [r["translational_stiffness"] for r in summary["stiffness_sweep"]]
    assert ks == [500.0, 2000.0]
    for png in ("validation.png", "stiffness_sweep.png",
                "line/joints_position_wrench.png",
                "line/joints_position_only.png"):
        assert (out / png).stat().st_size > 20_000


def test_validate_html_recordings_are_self_contained(validated):
    _, out, _ = validated
    for name in ("plan", "position_wrench", "position_only"):
        html = (out / "line" / f"{name}.html").read_text()
        assert html.lstrip().lower().startswith("<!doctype html") or (
            "<html" in html[:200].lower())
        assert "src=\"http" not in html and "src='http" not in html
        assert "animation" in html.lower() and len(html) > 100_000


def test_validate_replays_a_saved_plan_and_refuses_bad_input(validated,
                                                              capsys):
    _, out, root = validated
    plan = out / "line" / "trajectory.npz"
    again = root / "replayed"
    # An earlier run's files in DIR (a stale top-level result, another
    # task's folder) must not survive next to the new one.
    again.mkdir()
    (again / "stiffness_sweep.png").write_bytes(b"old")
    (again / "circle").mkdir()
    (again / "circle" / "validation.json").write_text("{}")
    code = main(["validate", "--plan", str(plan), "--config",
                 str(root / "short.yaml"), "--out", str(again),
                 "--no-sweep", "--html"])
    assert code == 0
    assert not (again / "stiffness_sweep.png").exists()
    assert not (again / "circle" / "validation.json").exists()
    a = json.loads((out / "line" / "validation.json").read_text())
    b = json.loads((again / "line" / "validation.json").read_text())
    assert b["task"] == "line"  # taken from the plan
    assert b["modes"]["position_wrench"]["normal_force_rmse_N"] == (
        pytest.approx(a["modes"]["position_wrench"]["normal_force_rmse_N"],
                      rel=1e-9))
    # A loaded plan has its own plan.html: not written twice.
    assert not (again / "line" / "plan.html").exists()
    assert (again / "line" / "position_only.html").is_file()
    assert "listening for connections" not in capsys.readouterr().err
    # softcto plot redraws a validation made from a loaded plan (no
    # summary.json in its task folder): the folder's figure and the
    # task's own.
    (again / "validation.png").unlink()
    assert main(["plot", str(again)]) == 0
    assert (again / "validation.png").stat().st_size > 10_000
    assert main(["plot", str(again / "line")]) == 0
    assert (again / "line" / "validation.png").is_file()
    assert main(["plot", str(root / "missing")]) == 2
    assert main(["validate", "--plan", str(root / "missing.npz"),
                 "--out", str(again)]) == 2
    assert main(["validate", "--task", "line", "circle", "--plan",
                 str(plan)]) == 2
    capsys.readouterr()
    # A plan of another task is refused, naming both.
    assert main(["validate", "--task", "eight", "--plan", str(plan),
                 "--out", str(root / "mismatch")]) == 2
    err = capsys.readouterr().err
    assert "eight" in err and "'line'" in err
    # A file that is not a plan says so.
    bogus = root / "notaplan.npz"
    bogus.write_bytes(b"this is not an npz file")
    assert main(["validate", "--plan", str(bogus), "--out",
                 str(root / "bogus")]) == 2
    assert "is not a plan" in capsys.readouterr().err


def test_virtual_experiments_are_explained_by_the_identified_models():
    config = load_config()
    ind = indentation_experiment(config, IndentationProtocol(
        cycles=1, speed=0.008, max_depth=0.005))
    assert np.all(ind["depth"] >= 0.0)
    fits = fit_indentation(IndentationData(ind["depth"],
                                           ind["normal_force"]),
                           config.tool.radius, config.material.poisson_ratio)
    assert fits["power_law"].r_squared > 0.95
    sli = sliding_experiment(config, SlidingProtocol(
        speeds=(0.01, 0.08), normal_forces=(2.0, 6.0), steady_time=0.4))
    fit = fit_friction(SlidingData(sli["speed"], sli["normal_force"],
                                   sli["friction_force"], sli["depth"]),
                       config.tool.radius, config.material.poisson_ratio,
                       fits["hertz"].params["reduced_modulus_Pa"])
    assert fit.r_squared > 0.95
    # Drake's Coulomb friction of the pad (pad.friction_coefficient).
    assert fit.params["friction_coefficient"] == pytest.approx(
        config.pad.friction_coefficient, rel=0.05)
