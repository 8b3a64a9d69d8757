"""``softcto mpc``: its files, and its refusals."""

import json

import numpy as np
import pytest

from drake_softcto.cli.main import main


def test_mpc_refuses_the_paper_model(tmp_path, capsys):
    paper = tmp_path / "paper.yaml"
    paper.write_text("model: {kind: paper}\n")
    assert main(["mpc", "--task", "line", "--config", str(paper), "--out",
                 str(tmp_path)]) == 2
    assert "model.kind: welded" in capsys.readouterr().err
    world = tmp_path / "world.yaml"
    world.write_text("pad: {surface_heigth: 0.1}\n")
    config = tmp_path / "planner.yaml"
    config.write_text("model: {kind: welded}\n")
    assert main(["mpc", "--task", "line", "--config", str(config),
                 "--station-config", str(world), "--out",
                 str(tmp_path)]) == 2
    assert "pad.surface_heigth" in capsys.readouterr().err


def test_mpc_writes_the_comparison(tmp_path):
    config = tmp_path / "planner.yaml"
    config.write_text("task: {path: line, duration: 1.0}\n"
                      "model: {kind: welded, derivatives: pinocchio}\n"
                      "mpc: {estimate: stiffness_height}\n")
    world = tmp_path / "world.yaml"
    world.write_text("pad: {surface_height: 0.1015}\n")
    out = tmp_path / "out"
    assert main(["mpc", "--config", str(config), "--station-config",
                 str(world), "--out", str(out)]) == 0
    summary = json.loads((out / "mpc.json").read_text())
    assert set(summary["modes"]) == {"mpc", "open_loop", "position_only",
                                     "plan_gains"}
    for key in ("median", "p95", "max"):
        assert summary["update_time_ms"][key] > 0.0
    assert summary["horizon"] == 25 and summary["period_s"] == 0.02
    assert summary["backend"] == {"model": "welded",
                                  "derivatives": "pinocchio"}
    assert "surface_height" in summary["world"]
    assert "provenance" in summary
    assert (out / "mpc.png").stat().st_size > 10_000
    e = summary["estimate"]
    assert e["mode"] == "stiffness_height" and e["samples"] > 10
    assert e["world_surface_offset_m"] == pytest.approx(0.0015)
    assert e["world_modulus_ratio"] == 1.0
    assert abs(e["surface_offset_m"] - 0.0015) < 1e-3
    traces = np.load(out / "mpc_estimate.npz")
    assert traces["times"].shape == traces["stiffness_ratio"].shape
    assert traces["samples"][-1] == e["samples"]
    assert (out / "mpc_estimate.png").stat().st_size > 10_000


def test_mpc_sweep_flags_need_the_sweep(tmp_path, capsys):
    for flags, text in ((["--workers", "2"], "apply to --sweep"),
                        (["--sweep", "--workers", "0"], "--workers must"),
                        (["--sweep", "--address", "auto"],
                         "--address needs --executor ray")):
        assert main(["mpc", "--task", "line", "--out", str(tmp_path / "o")]
                    + flags) == 2
        assert text in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
