"""CSV tables with a header row, SI units: reading and writing.

Extra columns are allowed and ignored unless asked for. Malformed files
raise :class:`DataError` naming the file, the data row (numbered from 1,
header excluded) and the column.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np


class DataError(ValueError):
    """A malformed data file (row and column named)."""


def read_columns(path: str | Path, required: tuple[str, ...],
                 optional: tuple[str, ...] = (),
                 nonnegative: tuple[str, ...] = (), min_rows: int = 1,
                 purpose: str = "") -> dict[str, np.ndarray]:
    """The named columns of a CSV file with a header row (module
    docstring); at least ``min_rows`` data rows."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no such file")
    with path.open(newline="") as stream:
        reader = csv.reader(stream)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise DataError(f"{path}: empty file (a header row "
                            f"{','.join(required)} is needed)") from None
        missing = [c for c in required if c not in header]
        if missing:
            raise DataError(f"{path}: missing column(s) {', '.join(missing)}"
                            f" (header: {','.join(header)}; required: "
                            f"{','.join(required)})")
        wanted = [c for c in required + optional if c in header]
        index = {c: header.index(c) for c in wanted}
        columns: dict[str, list[float]] = {c: [] for c in wanted}
        for row_number, row in enumerate(reader, start=1):
            if not row or all(not cell.strip() for cell in row):
                continue
            for name in wanted:
                j = index[name]
                cell = row[j].strip() if j < len(row) else ""
                try:
                    value = float(cell)
                except ValueError:
                    raise DataError(
                        f"{path}: row {row_number}, column '{name}': not a "
                        f"number ({cell!r})") from None
                if math.isnan(value) or math.isinf(value):
                    raise DataError(f"{path}: row {row_number}, column "
                                    f"'{name}': {cell} is not finite")
                if name in nonnegative and value < 0.0:
                    raise DataError(
                        f"{path}: row {row_number}, column '{name}': "
                        f"negative value {value:g} (valid range [0, inf))")
                columns[name].append(value)
    n = len(columns[required[0]])
    if n < min_rows:
        raise DataError(f"{path}: {n} data rows; at least {min_rows} are "
                        f"needed {purpose}".rstrip())
    return {k: np.asarray(v) for k, v in columns.items()}


def write_csv(path: str | Path, columns: dict[str, np.ndarray]) -> Path:
    """Write equal-length columns with a header row."""
    path = Path(path)
    names = list(columns)
    data = np.column_stack([np.asarray(columns[k], dtype=float)
                            for k in names])
    np.savetxt(path, data, delimiter=",", header=",".join(names),
               comments="", fmt="%.9g")
    return path
