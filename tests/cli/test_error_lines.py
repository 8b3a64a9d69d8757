"""Bad input: one line naming the flag, key or file, exit 2, nothing
written or left behind (the new-user list of issue 28)."""

import pytest

from drake_softcto.cli.main import main


def _refused(capsys, argv, *phrases):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    for phrase in phrases:
        assert phrase in err, err
    return err


def test_an_out_that_is_a_file_is_named(tmp_path, capsys):
    occupied = tmp_path / "a_file"
    occupied.write_text("keep me")
    _refused(capsys, ["identify", "--simulate", "--out", str(occupied)],
             "--out", "not a directory")
    _refused(capsys, ["benchmark", "--only", "derivatives", "--out",
                      str(occupied)], "--out", "not a directory")
    assert occupied.read_text() == "keep me"


@pytest.mark.parametrize("value", ["500", '"12"', "[]", "[1, x]"])
def test_a_list_key_takes_a_non_empty_list_of_numbers(tmp_path, capsys,
                                                      value):
    config = tmp_path / "c.yaml"
    config.write_text(f"controller: {{stiffness_sweep: {value}}}\n")
    _refused(capsys, ["validate", "--config", str(config), "--out",
                      str(tmp_path / "v")],
             "controller.stiffness_sweep", "non-empty list of numbers")
    assert not (tmp_path / "v").exists()


def test_a_yaml_error_names_the_file(tmp_path, capsys):
    broken = tmp_path / "broken.yaml"
    broken.write_text("task: [1, 2\n")
    err = _refused(capsys, ["plan", "--config", str(broken), "--out",
                            str(tmp_path / "p")], str(broken), "YAML")
    assert "unicode string" not in err
    world = tmp_path / "world.yaml"
    world.write_text("pad: {surface_height: [\n")
    _refused(capsys, ["mpc", "--station-config", str(world), "--out",
                      str(tmp_path / "m")], "--station-config", "YAML")
    assert not (tmp_path / "m").exists()


def test_a_file_that_is_no_plan_is_named_with_its_flag(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_text("garbage")
    for argv, flag in ((["plan", "--warm-start", str(bad), "--quiet"],
                        "--warm-start"),
                       (["validate", "--plan", str(bad)], "--plan")):
        err = _refused(capsys, argv + ["--out", str(tmp_path / "o")],
                       flag, "is not a plan", "not a numpy .npz archive")
        assert "allow_pickle" not in err
    assert not (tmp_path / "o").exists()


def test_export_never_overwrites_an_explicit_out(tmp_path, capsys):
    folder = tmp_path / "plan"
    folder.mkdir()
    _refused(capsys, ["export", str(folder), "--out", str(folder)],
             "--out", "is a directory")
    existing = tmp_path / "existing.txt"
    existing.write_text("keep me")
    _refused(capsys, ["export", str(folder), "--out", str(existing)],
             "--out", "exists")
    assert existing.read_text() == "keep me"


def test_a_failed_run_leaves_no_empty_folder(tmp_path, capsys):
    """identify makes its folder, then fails reading its data."""
    missing = str(tmp_path / "no_such.csv")
    out = tmp_path / "new"
    assert main(["identify", "--indentation", missing, "--out",
                 str(out)]) == 2
    assert "no_such.csv" in capsys.readouterr().err
    assert not out.exists()
    kept = tmp_path / "kept"
    kept.mkdir()
    assert main(["identify", "--indentation", missing, "--out",
                 str(kept)]) == 2
    assert kept.is_dir()  # it was there before: not ours to remove


def test_warm_start_gap_is_named_with_its_unit():
    from types import SimpleNamespace

    import numpy as np

    from drake_softcto.planning import check_warm_start

    problem = SimpleNamespace(horizon=2, nx=17, nu=7, x0=np.zeros(17))
    x = np.zeros((3, 17))
    x[0, 15] = 0.018
    with pytest.raises(ValueError, match=r"its F_y differs by 0.018 N"):
        check_warm_start(problem, x, np.zeros((2, 7)))


def test_a_benchmark_with_no_runnable_case_fails_and_says_why(tmp_path,
                                                               capsys):
    assert main(["benchmark", "--only", "solvers", "--cases", "line",
                 "--horizons", "1", "--solvers", "admm",
                 "--reaching-horizons", "--out", str(tmp_path / "b")]) == 2
    # The progress line, then the error in one line.
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith("error: --horizons: no case could run")
    assert "line N = 1" in last
    assert not (tmp_path / "b" / "benchmark.md").exists()


def test_a_warm_start_with_per_knot_peers_is_refused(tmp_path, capsys):
    """The benchmark's warm start runs on the paper model, which has no
    per-knot protocol: refused before any solve, no folder left."""
    out = tmp_path / "bench"
    _refused(capsys, ["benchmark", "--only", "solvers", "--warm-start",
                      "--solvers", "admm", "boxfddp", "csqp",
                      "--reaching-horizons", "--out", str(out)],
             "--warm-start", "boxfddp, csqp", "--solvers")
    assert not out.exists()
