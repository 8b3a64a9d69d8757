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
    summary = json.loads((out / "validation.json").read_text())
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
    for png in ("validation.png", "stiffness_sweep.png"):
        assert (out / png).stat().st_size > 20_000


def test_validate_html_recordings_are_self_contained(validated):
    _, out, _ = validated
    for name in ("planned", "position_wrench", "position_only"):
        html = (out / f"{name}.html").read_text()
        assert html.lstrip().lower().startswith("<!doctype html") or (
            "<html" in html[:200].lower())
        assert "src=\"http" not in html and "src='http" not in html
        assert "animation" in html.lower() and len(html) > 100_000


def test_validate_replays_a_saved_plan_and_refuses_bad_input(validated):
    _, out, root = validated
    again = root / "replayed"
    code = main(["validate", "--plan", str(out / "trajectory.npz"),
                 "--config", str(root / "short.yaml"), "--out", str(again),
                 "--no-sweep"])
    assert code == 0
    a = json.loads((out / "validation.json").read_text())
    b = json.loads((again / "validation.json").read_text())
    assert b["modes"]["position_wrench"]["normal_force_rmse_N"] == (
        pytest.approx(a["modes"]["position_wrench"]["normal_force_rmse_N"],
                      rel=1e-9))
    assert main(["validate", "--plan", str(root / "missing.npz"),
                 "--out", str(again)]) == 2
    assert main(["validate", "--task", "line", "circle", "--plan",
                 str(out / "trajectory.npz")]) == 2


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
