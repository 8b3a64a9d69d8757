"""Where a result came from: written into every JSON file the CLI writes.

``provenance(config)`` gives the drake and drake_softcto versions, the
Python version, the git commit of the source tree when it is a git
checkout (``null`` otherwise, e.g. an installed wheel), the time, and
the full resolved config, so a result can be reproduced from its file.
"""

from __future__ import annotations

import datetime
import platform
import subprocess
from functools import lru_cache
from importlib import metadata
from pathlib import Path

PACKAGE = "drake-softcto"


def package_version(name: str) -> str:
    """An installed distribution's version, or ``unknown``."""
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "unknown"


@lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the source tree (with ``+dirty`` when it has local
    changes), or ``None`` when the package is not in a git checkout."""
    root = Path(__file__).resolve().parent.parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root,
                              capture_output=True, text=True, timeout=5)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain",
                                "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    commit = head.stdout.strip()
    return commit + ("+dirty" if dirty.stdout.strip() else "")


def provenance(config=None) -> dict:
    """The provenance block (module docstring); ``config`` a
    :class:`~drake_softcto.problem.config.Config` or ``None``."""
    out = {
        "drake_version": package_version("drake"),
        "drake_softcto_version": package_version(PACKAGE),
        "python_version": platform.python_version(),
        "git_commit": git_commit(),
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(
            timespec="seconds"),
    }
    if config is not None:
        from drake_softcto.problem.config import config_to_dict

        out["config"] = config_to_dict(config)
    return out
