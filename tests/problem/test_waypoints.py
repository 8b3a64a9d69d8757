"""Custom paths from a waypoints CSV: checked row by row, then planned."""

import numpy as np
import pytest

from drake_softcto.cli.main import main
from drake_softcto.planning import plan
from drake_softcto.problem.config import ConfigError, load_config


def _config(tmp_path, rows, extra=""):
    csv = tmp_path / "waypoints.csv"
    csv.write_text(rows)
    return (f"task: {{path: waypoints, waypoints_file: {csv}{extra}}}\n"
            "solver: {horizon: 30}\n")


@pytest.mark.parametrize("rows, words", [
    ("x,y\n0,0\n0.2,0\n", ["row 2", "off the pad"]),
    ("x,y\n0,0\n0,0\n0.01,0\n", ["row 2", "repeats"]),
    ("x,y,normal_force\n0,0,5\n0.02,0,-1\n", ["row 2", "normal_force"]),
    ("x,y\n0,0\n", ["1 data rows", "at least 2"]),
    ("x\n0\n0.01\n", ["missing column", "y"]),
    ("x,y\n0,0\n0.02,abc\n", ["row 2", "'y'"]),
])
def test_bad_waypoints_are_refused_naming_the_row(tmp_path, rows, words):
    with pytest.raises(ConfigError) as error:
        load_config(text=_config(tmp_path, rows))
    message = str(error.value)
    assert "task.waypoints_file" in message
    for word in words:
        assert word in message, message


def test_waypoints_need_a_file_and_the_cli_exits_2(tmp_path, capsys):
    with pytest.raises(ConfigError, match="task.waypoints_file"):
        load_config(text="task: {path: waypoints}")
    config = tmp_path / "off.yaml"
    config.write_text(_config(tmp_path, "x,y\n0,0\n0.3,0.3\n"))
    assert main(["plan", "--config", str(config), "--out",
                 str(tmp_path / "out")]) == 2
    assert "row 2" in capsys.readouterr().err


def test_a_waypoint_path_is_smoothed_timed_and_tracked(tmp_path):
    rows = ("x,y,normal_force\n-0.02,-0.01,4.5\n0.0,0.01,5.0\n"
            "0.02,-0.01,5.5\n")
    config = load_config(text=_config(tmp_path, rows, ", duration: 2.0"))
    result = plan(config)
    assert result.status == "converged", result.message
    ref = result.reference
    centre = np.array([config.pad.center_x, config.pad.center_y])
    # From the first waypoint to the last, with their forces.
    np.testing.assert_allclose(ref.p_WE[0, :2] - centre, [-0.02, -0.01],
                               atol=1e-12)
    np.testing.assert_allclose(ref.p_WE[-1, :2] - centre, [0.02, -0.01],
                               atol=1e-12)
    assert ref.normal_force[0] == pytest.approx(4.5)
    assert ref.normal_force[-1] == pytest.approx(5.5)
    # Starts and stops at rest, like the built-in paths.
    np.testing.assert_allclose(ref.v_WE[[0, -1], :2], 0.0, atol=1e-12)
    assert result.metrics["path_rmse_m"] < 1e-3
    assert result.metrics["normal_force_rmse_N"] < 0.05


def test_a_relative_waypoints_file_is_found_beside_its_config(tmp_path):
    folder = tmp_path / "job"
    folder.mkdir()
    (folder / "path.csv").write_text("x,y\n0,0\n0.02,0.01\n")
    config = folder / "job.yaml"
    config.write_text("task: {path: waypoints, waypoints_file: path.csv}\n")
    loaded = load_config(config)
    assert loaded.task.waypoints_file == str(folder / "path.csv")
    assert loaded.task.duration == 2.0  # 22 mm at 4 cm/s, at least 2 s
