"""``softcto mpc``: its files, and its refusals."""

import json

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
                      "model: {kind: welded, derivatives: pinocchio}\n")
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
