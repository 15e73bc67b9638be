"""Reading measurement files: joint commands and measured tool positions, units in the header."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from .errors import DeltatolError

_SCALE = {"rad": 1.0, "deg": math.pi / 180.0, "m": 1.0, "mm": 1e-3, "um": 1e-6}


class MeasurementError(DeltatolError):
    """A measurement file that cannot be used; names the row or column."""


def read_measurements(path: str | Path, joints: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Joint commands (M, n) [rad or m] and measured tool points (M, 3) [m] from a CSV file.

    Columns: ``<joint>_<unit>`` for every actuated joint (unit ``rad``/``deg``, or ``m``/``mm``
    for prismatic joints) and ``x_<unit>``, ``y_<unit>``, ``z_<unit>`` (``m``, ``mm``, ``um``).
    Other columns are ignored. Row numbers in errors count the header as row 1.
    """
    file = Path(path)
    try:
        handle = open(file, newline="")  # noqa: SIM115
    except OSError as exc:
        raise MeasurementError(f"cannot read {file}: {exc.strerror or exc}") from None
    with handle:
        reader = csv.DictReader(handle)
        header = reader.fieldnames or []
        wanted = [*joints, "x", "y", "z"]
        columns: dict[str, tuple[str, float]] = {}
        for name in wanted:
            found = [h for h in header if h.rpartition("_")[0] == name and h.rpartition("_")[2] in _SCALE]
            if not found:
                raise MeasurementError(
                    f"{file}: no column for {name!r}; expected one of "
                    f"{', '.join(f'{name}_{u}' for u in _SCALE)} (columns found: {', '.join(header) or 'none'})"
                )
            columns[name] = (found[0], _SCALE[found[0].rpartition("_")[2]])
        rows = []
        for number, row in enumerate(reader, start=2):
            values = []
            for name in wanted:
                col, scale = columns[name]
                text = (row.get(col) or "").strip()
                try:
                    value = float(text)
                except ValueError:
                    raise MeasurementError(f"{file}: row {number}, column {col!r}: {text!r} is not a number") from None
                if not math.isfinite(value):
                    raise MeasurementError(f"{file}: row {number}, column {col!r} is {text!r}")
                values.append(value * scale)
            rows.append(values)
    if not rows:
        raise MeasurementError(f"{file}: no measurement rows")
    data = np.array(rows)
    return data[:, : len(joints)], data[:, len(joints) :]
