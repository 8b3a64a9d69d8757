"""Drake's model library offline: ``SOFTCTO_DRAKE_MODELS`` and exit 3."""

import os
import subprocess
import sys

from pydrake.multibody.parsing import PackageMap

LOAD = ("from drake_softcto.robot.models import make_arm_plant;"
        "print(make_arm_plant().plant.num_positions())")


def _run(tmp_path, args, **env):
    clean = {k: v for k, v in os.environ.items()
             if k != "SOFTCTO_DRAKE_MODELS"}
    cache = tmp_path / "empty_cache"  # must exist, or Drake uses ~/.cache
    cache.mkdir(exist_ok=True)
    clean.update(XDG_CACHE_HOME=str(cache),
                 DRAKE_ALLOW_NETWORK="none", **env)
    return subprocess.run([sys.executable, *args], env=clean,
                          capture_output=True, text=True, timeout=300)


def test_without_the_library_the_cli_says_so_in_one_line(tmp_path):
    done = _run(tmp_path, ["-m", "drake_softcto", "plan", "--task", "line",
                           "--out", str(tmp_path / "out")])
    assert done.returncode == 3, done.stderr
    assert "Traceback" not in done.stderr
    assert "SOFTCTO_DRAKE_MODELS" in done.stderr


def test_a_local_copy_is_used_with_the_network_disabled(tmp_path):
    local = os.environ.get("SOFTCTO_DRAKE_MODELS") or PackageMap().GetPath(
        "drake_models")  # this machine's copy
    done = _run(tmp_path, ["-c", LOAD], SOFTCTO_DRAKE_MODELS=local)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "7"
    wrong = _run(tmp_path, ["-m", "drake_softcto", "plan", "--task",
                            "line", "--out", str(tmp_path / "o")],
                 SOFTCTO_DRAKE_MODELS=str(tmp_path))
    assert wrong.returncode == 3 and "package.xml" in wrong.stderr
