"""The wheel built from the repository holds every module and model file.

An editable install hides a package that the build leaves out (the wheel
once had no ``drake_softcto.control``); this builds the real wheel and
compares its file list with the source tree. ``.ci/run`` also installs it
in a fresh environment and runs the CLI from it.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def wheel_names(tmp_path_factory) -> set[str]:
    # From a copy of the tracked files: a build/ folder left in the
    # checkout would hand setuptools an earlier build's modules.
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"],
                            cwd=ROOT, capture_output=True, text=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout")
    source = tmp_path_factory.mktemp("source")
    for name in listed.stdout.split():
        if (ROOT / name).is_file():
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, source / name)
    out = tmp_path_factory.mktemp("wheel")
    done = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
         str(out), str(source)], capture_output=True, text=True)
    if done.returncode != 0:
        pytest.fail(f"pip wheel failed:\n{done.stderr[-2000:]}")
    wheels = list(out.glob("drake_softcto-*.whl"))
    assert len(wheels) == 1, wheels
    with zipfile.ZipFile(wheels[0]) as archive:
        return set(archive.namelist())


def test_wheel_holds_every_module(wheel_names):
    sources = sorted(
        p.relative_to(ROOT).as_posix()
        for p in (ROOT / "drake_softcto").rglob("*.py")
        if "__pycache__" not in p.parts)
    assert "drake_softcto/control/mpc.py" in sources
    missing = [s for s in sources if s not in wheel_names]
    assert not missing, f"modules missing from the wheel: {missing}"


def test_wheel_holds_the_model_files(wheel_names):
    files = sorted(p.name for p in (ROOT / "models").iterdir()
                   if p.suffix in (".sdf", ".yaml", ".xml", ".py"))
    missing = [f for f in files
               if f"drake_softcto/models/{f}" not in wheel_names]
    assert not missing, f"model files missing from the wheel: {missing}"
