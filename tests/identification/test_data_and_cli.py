"""CSV readers' errors, ``softcto identify`` files and the partial config."""

import json
import subprocess
import sys

import numpy as np
import pytest

from drake_softcto.cli.main import main
from drake_softcto.identification.data import (
    DataError,
    read_indentation,
    read_sliding,
    write_csv,
)
from drake_softcto.problem.config import load_config
from tests.identification.test_fits import _indentation, _sliding


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def _rows(n=12, bad_row=None, cell="x"):
    lines = ["time,depth,normal_force,cycle"]
    for i in range(1, n + 1):
        depth = cell if i == bad_row else f"{1e-4 * i:g}"
        lines.append(f"{0.1 * i:g},{depth},{0.2 * i:g},0")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("text, message", [
    ("depth,force\n" + "0.001,1\n" * 12, "missing column(s) normal_force"),
    (_rows(bad_row=4), "row 4, column 'depth': not a number ('x')"),
    (_rows(bad_row=7, cell="nan"), "row 7, column 'depth': nan is not"),
    (_rows(bad_row=2, cell="-0.001"), "row 2, column 'depth': negative"),
    (_rows(n=5), "5 data rows; at least 10"),
    ("", "empty file"),
])
def test_malformed_indentation_files_name_row_and_column(tmp_path, text,
                                                         message):
    path = _write(tmp_path, "bad.csv", text)
    with pytest.raises(DataError, match=None) as error:
        read_indentation(path)
    assert message in str(error.value)
    assert str(path) in str(error.value)


def test_extra_columns_are_ignored_and_time_is_kept(tmp_path):
    data = read_indentation(_write(tmp_path, "ok.csv", _rows()))
    assert data.depth.shape == (12,) and data.time is not None
    assert data.normal_force[2] == pytest.approx(0.6)


def test_sliding_depth_column_is_optional(tmp_path):
    path = _write(tmp_path, "s.csv", "speed,normal_force,friction_force\n"
                  + "0.01,2,1\n" * 10)
    assert read_sliding(path).depth is None


def test_identify_cli_writes_estimates_and_a_loadable_partial_config(
        tmp_path, capsys):
    ind, sli = _indentation(0), _sliding(0)
    write_csv(tmp_path / "ind.csv", {"depth": ind.depth,
                                     "normal_force": ind.normal_force})
    write_csv(tmp_path / "sli.csv", {
        "speed": sli.speed, "normal_force": sli.normal_force,
        "friction_force": sli.friction_force})
    out = tmp_path / "out"
    code = main(["identify", "--indentation", str(tmp_path / "ind.csv"),
                 "--sliding", str(tmp_path / "sli.csv"), "--out", str(out)])
    assert code == 0
    s = json.loads((out / "identification.json").read_text())
    for key in ("youngs_modulus_Pa", "reduced_modulus_Pa",
                "friction_coefficient", "damping_Ns_per_m"):
        assert key in s and f"{key}_std" in s
    assert "r_squared_indentation" in s and "r_squared_friction" in s
    assert s["youngs_modulus_Pa"] == pytest.approx(80e3, rel=0.02)
    assert s["friction_coefficient"] == pytest.approx(0.4512, rel=0.02)
    config = load_config(out / "identified.yaml")
    assert config.material.youngs_modulus == pytest.approx(
        s["youngs_modulus_Pa"])
    assert config.material.friction_coefficient == pytest.approx(
        s["friction_coefficient"])
    assert config.material.contact_model == "hertz"
    # One name for the chosen law, printed and written alike.
    assert s["contact_model"] == config.material.contact_model
    assert "contact_model: hertz" in capsys.readouterr().out
    for png in ("indentation_fit.png", "friction_fit.png"):
        assert (out / png).stat().st_size > 10_000


def test_identify_cli_bad_file_exits_2_without_traceback(tmp_path):
    bad = _write(tmp_path, "bad.csv", _rows(bad_row=3))
    done = subprocess.run(
        [sys.executable, "-m", "drake_softcto", "identify", "--indentation",
         str(bad), "--out", str(tmp_path / "o")],
        capture_output=True, text=True)
    assert done.returncode == 2
    assert "row 3, column 'depth'" in done.stderr
    assert "Traceback" not in done.stderr
    assert main(["identify", "--out", str(tmp_path / "o")]) == 2


def test_write_csv_round_trips(tmp_path):
    path = write_csv(tmp_path / "a.csv", {"depth": np.linspace(0, 1, 10),
                                          "normal_force": np.ones(10)})
    assert read_indentation(path).depth[-1] == pytest.approx(1.0)
