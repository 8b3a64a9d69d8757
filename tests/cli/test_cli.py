"""The command line: exit codes and one-line errors."""

import json
import subprocess
import sys

import yaml

from drake_softcto.cli.main import main


def test_contact_command_prints_json(capsys):
    assert main(["contact", "--normal-force", "5"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["within_small_strain_bound"] is True
    assert 0.002 < out["depth_m"] < 0.005


def test_bad_input_exits_2_without_traceback():
    done = subprocess.run(
        [sys.executable, "-m", "drake_softcto", "contact", "--radius", "0"],
        capture_output=True, text=True)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    assert "radius" in done.stderr and len(done.stderr.splitlines()) == 1
    done = subprocess.run(
        [sys.executable, "-m", "drake_softcto", "nonsense"],
        capture_output=True, text=True)
    assert done.returncode == 2 and "Traceback" not in done.stderr


def test_print_config_shows_every_key_with_its_value():
    from drake_softcto.problem.config import load_config

    text = subprocess.run(
        [sys.executable, "-m", "drake_softcto", "print-config"],
        capture_output=True, text=True).stdout
    task = yaml.safe_load(text)["task"]
    assert task["size"] == 0.05 and task["duration"] == 4.0
    for path, size in (("line", 0.12), ("eight", 0.06)):
        assert load_config(text=f"task: {{path: {path}}}").task.size == size


def test_help_shows_the_defaults():
    done = subprocess.run(
        [sys.executable, "-m", "drake_softcto", "contact", "--help"],
        capture_output=True, text=True)
    assert "(default: 80000.0)" in done.stdout  # --youngs-modulus
    assert "(default: 0.04)" in done.stdout  # --radius
