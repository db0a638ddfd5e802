"""Reading a user's CSV file: named columns of numbers, with errors that name the file, row and column."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np


def read_columns(path: str | Path, columns: Sequence[str], units: str) -> dict[str, np.ndarray]:
    """The ``columns`` of the CSV file at ``path`` as float arrays, by name: the first row is a header
    naming them in any order (surrounding spaces ignored; other columns are ignored). ``units``
    describes the columns' units for the error messages. ``ValueError`` naming the file for a file
    that is not text CSV, a missing column, or a value that is not a number (row and column named);
    NaN and inf parse, and are left to the caller's checks."""
    path = Path(path)
    try:
        with path.open(newline="") as f:
            reader = csv.reader(f)
            header = [name.strip() for name in next(reader, [])]
            missing = [c for c in columns if c not in header]
            if missing:
                raise ValueError(
                    f"{path}: missing column(s) {missing}; the header must name {list(columns)} ({units}); "
                    f"got header {header}"
                )
            index = [header.index(c) for c in columns]
            data = []
            for row in reader:
                if not any(cell.strip() for cell in row):
                    continue  # a blank line
                values = []
                for c, i in zip(columns, index, strict=True):
                    cell = row[i] if i < len(row) else ""
                    try:
                        values.append(float(cell))
                    except ValueError:
                        raise ValueError(
                            f"{path}: row {reader.line_num}, column {c!r}: every value must be a number; "
                            f"got {cell!r:.40}"
                        ) from None
                data.append(values)
    except (UnicodeDecodeError, csv.Error) as e:
        raise ValueError(f"{path}: must be a text CSV file with a header row ({e})") from None
    table = np.array(data, dtype=float).reshape(len(data), len(columns))
    return {c: table[:, j] for j, c in enumerate(columns)}
