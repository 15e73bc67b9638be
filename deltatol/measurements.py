"""Reading measurement files: joint commands and measured tool positions, units in the header."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .errors import DeltatolError, InvalidParameterError, UnitError
from .units import describe_unit, dimension, unit_dimension, unit_factor

#: the units a column may carry: a revolute joint's (angle), a prismatic joint's (length), the tool point's
JOINT_UNITS = {"angle": ("rad", "deg"), "length": ("m", "mm")}
POINT_UNITS = ("m", "mm", "um")


class MeasurementError(DeltatolError):
    """A measurement file that cannot be used; names the row or column."""


def read_measurements(path: str | Path, joints: Sequence[str], kinds: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Joint commands (M, n) [rad or m] and measured tool points (M, 3) [m] from a CSV file.

    Columns: ``<joint>_<unit>`` for every actuated joint, in a unit of its kind (``kinds``, one
    per joint: ``angle`` for a revolute joint, ``rad``/``deg``; ``length`` for a prismatic one,
    ``m``/``mm``; see ``units.joint_kinds``) and ``x_<unit>``, ``y_<unit>``, ``z_<unit>`` (``m``,
    ``mm``, ``um``). A column in a unit of the wrong dimension (``motor_1_mm`` on a revolute
    joint, ``x_deg``) is a ``UnitError``; two columns for one value a ``MeasurementError``.
    Other columns are ignored. Row numbers in errors count the header as row 1.
    """
    if len(kinds) != len(joints):
        raise InvalidParameterError("kinds", list(kinds), f"give one kind per joint ({len(joints)})")
    file = Path(path)
    try:
        handle = open(file, newline="")  # noqa: SIM115
    except OSError as exc:
        raise MeasurementError(f"cannot read {file}: {exc.strerror or exc}") from None
    with handle:
        reader = csv.DictReader(handle)
        header = reader.fieldnames or []
        wanted = [
            *(
                (name, dimension(kind), JOINT_UNITS[dimension(kind)], _joint_label(kind))
                for name, kind in zip(joints, kinds, strict=True)
            ),
            *((axis, "length", POINT_UNITS, "tool point coordinate") for axis in "xyz"),
        ]
        columns: dict[str, tuple[str, float]] = {}
        for name, dim, accepted, label in wanted:
            found = _columns(file, header, name, dim, accepted, label)
            if not found:
                raise MeasurementError(
                    f"{file}: no column for {name!r}; expected one of "
                    f"{', '.join(f'{name}_{u}' for u in accepted)} (columns found: {', '.join(header) or 'none'})"
                )
            if len(found) > 1:
                raise MeasurementError(
                    f"{file}: columns {' and '.join(repr(c) for c in found)} both give {name!r}; keep one of them"
                )
            columns[name] = (found[0], unit_factor(found[0].rpartition("_")[2], dim, name))
        rows = []
        for number, row in enumerate(reader, start=2):
            values = []
            for name, *_ in wanted:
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


def _joint_label(kind: str) -> str:
    return "revolute joint" if dimension(kind) == "angle" else "prismatic joint"


def _columns(file: Path, header: Sequence[str], name: str, dim: str, accepted: Sequence[str], label: str) -> list[str]:
    """The columns ``<name>_<unit>`` in an accepted unit; ``UnitError`` for one in another unit of
    any dimension (a suffix that is not a unit, ``x_note``, is another column)."""
    found = []
    for column in header:
        stem, _, unit = column.rpartition("_")
        if stem != name:
            continue
        if unit in accepted:
            found.append(column)
            continue
        if unit_dimension(unit) is None:
            continue
        expected = ", ".join(f"{name}_{u}" for u in accepted)
        raise UnitError(
            f"{file}: column {column!r}: {label} {name!r} takes {dim} units, and {unit!r} is "
            f"{'not one of those read here' if unit_dimension(unit) == dim else describe_unit(unit)}; "
            f"accepted columns: {expected}",
            name=column,
            value=column,
            kind=dim,
            unit=unit,
            accepted=[f"{name}_{u}" for u in accepted],
        )
    return found
