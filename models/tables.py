"""Reading point tables (positioner centres, target fields) from CSV files."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

__all__ = ["read_xy_csv"]


def read_xy_csv(path: str | Path, extra: tuple[str, ...] = ()) -> tuple[np.ndarray, dict]:
    """Read ``x_mm, y_mm`` (or ``x, y``) columns and optional ``extra`` columns from a CSV file.

    Returns the (m, 2) float array and a dict of the extra columns present (lists of strings).
    Raises ValueError naming the file and row of a missing or malformed value.
    """
    path = Path(path)
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        header = [name.strip() for name in (reader.fieldnames or [])]
        reader.fieldnames = header
        columns = next(((x, y) for x, y in (("x_mm", "y_mm"), ("x", "y"))
                        if x in header and y in header), None)
        if columns is None:
            raise ValueError(f"{path}: missing columns: need x_mm and y_mm (or x and y), "
                             f"found {header}")
        xy: list = []
        found: dict[str, list[str]] = {name: [] for name in extra if name in header}
        for row_number, row in enumerate(reader, start=2):  # row 1 is the header
            try:
                xy.append((float(row[columns[0]]), float(row[columns[1]])))
            except (TypeError, ValueError):
                raise ValueError(f"{path}:{row_number}: bad coordinates "
                                 f"{row[columns[0]]!r}, {row[columns[1]]!r}") from None
            for name, values in found.items():
                if row[name] is None or row[name].strip() == "":
                    raise ValueError(f"{path}:{row_number}: missing value in column {name!r}")
                values.append(row[name].strip())
    return np.array(xy, dtype=float).reshape(-1, 2), found
