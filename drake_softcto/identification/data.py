"""Experiment data as CSV files with a header row, SI units.

* indentation: ``depth,normal_force`` [m, N] (the INSTRON test);
* sliding: ``speed,normal_force,friction_force`` [m/s, N, N] with an
  optional ``depth`` [m] (the ATI sensor during sliding passes).

Extra columns (``time``, ``cycle``, ...) are allowed; ``time`` [s], when
present in an indentation file, is used for the Hunt–Crossley depth rate.
Malformed files raise :class:`DataError` naming the file, the data row
(numbered from 1, header excluded) and the column.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_softcto.tables import DataError, read_columns, write_csv

__all__ = ["DataError", "IndentationData", "SlidingData",
           "read_indentation", "read_sliding", "write_csv"]

INDENTATION_COLUMNS = ("depth", "normal_force")
SLIDING_COLUMNS = ("speed", "normal_force", "friction_force")
MIN_ROWS = 10


def _read(path, required, optional, nonnegative):
    return read_columns(path, required, optional, nonnegative, MIN_ROWS,
                        "for a fit")


@dataclass
class IndentationData:
    depth: np.ndarray
    normal_force: np.ndarray
    time: np.ndarray | None = None


@dataclass
class SlidingData:
    speed: np.ndarray
    normal_force: np.ndarray
    friction_force: np.ndarray
    depth: np.ndarray | None = None


def read_indentation(path: str | Path) -> IndentationData:
    """An indentation CSV (module docstring)."""
    c = _read(path, INDENTATION_COLUMNS, ("time",),
              ("depth", "normal_force"))
    return IndentationData(c["depth"], c["normal_force"], c.get("time"))


def read_sliding(path: str | Path) -> SlidingData:
    """A sliding CSV (module docstring)."""
    c = _read(path, SLIDING_COLUMNS, ("depth",),
              ("speed", "normal_force", "friction_force", "depth"))
    return SlidingData(c["speed"], c["normal_force"], c["friction_force"],
                       c.get("depth"))
