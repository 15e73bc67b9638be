"""Reading measurement files: joint commands and measured tool positions, units in the header."""

from __future__ import annotations

import csv
import io
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from deltatol.errors import DeltatolError, DeltatolWarning, InvalidParameterError, UnitError
from deltatol.io.user_files import MAX_TABLE_BYTES, InputFileError, read_text
from deltatol.units import describe_unit, dimension, parse_number, reason, unit_dimension, unit_factor

#: the units a column may carry: a revolute joint's (angle), a prismatic joint's (length), the tool point's
JOINT_UNITS = {"angle": ("rad", "deg"), "length": ("m", "mm")}
POINT_UNITS = ("m", "mm", "um")
#: the tool point's coordinates, the stems of its columns (``x_mm``)
AXES = ("x", "y", "z")
#: a column ``joint:<joint>_<unit>`` always gives a joint (one named x, y or z, like a tool-point
#: coordinate, too); ``point:<axis>_<unit>`` always the tool point
JOINT_PREFIX = "joint:"
POINT_PREFIX = "point:"


class MeasurementError(DeltatolError):
    """A measurement file that cannot be used; names the row or column."""


def read_measurements(path: str | Path, joints: Sequence[str], kinds: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Joint commands (M, n) [rad or m] and measured tool points (M, 3) [m] from a CSV file.

    Columns: ``<joint>_<unit>`` for every actuated joint, in a unit of its kind (``kinds``, one
    per joint: ``angle`` for a revolute joint, ``rad``/``deg``; ``length`` for a prismatic one,
    ``m``/``mm``; see ``units.joint_kinds``) and ``x_<unit>``, ``y_<unit>``, ``z_<unit>`` (``m``,
    ``mm``, ``um``); ``joint:<joint>_<unit>`` and ``point:<axis>_<unit>`` say which is which
    (a joint named x, y or z needs its ``joint:`` column). A column in a unit of the wrong
    dimension (``motor_1_mm`` on a revolute joint, ``x_deg``) is a ``UnitError``; two columns for
    one value a ``MeasurementError``.
    Other columns are ignored. Row numbers in errors count the header as row 1.
    """
    if len(kinds) != len(joints):
        raise InvalidParameterError("kinds", list(kinds), f"give one kind per joint ({len(joints)})")
    file, header, rows = read_table(path)
    columns = []
    for wanted in joint_columns(joints, kinds):
        found = joint_column(file, header, wanted, MeasurementError)
        name, _, accepted, _ = wanted
        if found is None and name in AXES and _stems(header, name):
            raise MeasurementError(
                f"{file}: joint {name!r} is named like the tool point's {name}: the column "
                f"{_stems(header, name)[0]!r} is the tool point's; name the joint's column {JOINT_PREFIX}{name}_"
                f"{accepted[-1]} (or the point's {POINT_PREFIX}{name}_mm)"
            )
        if found is None:
            raise missing_column(file, header, name, accepted)
        columns.append(found)
    for wanted in point_columns():
        found = point_column(file, header, wanted, MeasurementError, joints)
        if found is None:
            raise missing_column(file, header, wanted[0], wanted[2])
        columns.append(found)
    if not rows:
        raise MeasurementError(f"{file}: no measurement rows")
    data = column_values(file, rows, columns)
    twice = duplicate_rows(data, [number for number, _ in rows])
    if twice:
        warnings.warn(
            f"{file}: rows {', '.join(f'{a} and {b}' for a, b in twice[:5])}{' ...' if len(twice) > 5 else ''} are "
            "the same measurement (every column equal); each counts once per row in the fit: delete copies",
            DeltatolWarning,
            stacklevel=2,
        )
    return data[:, : len(joints)], data[:, len(joints) :]


def duplicate_rows(values: np.ndarray, numbers: Sequence[int]) -> list[tuple[int, int]]:
    """Pairs (first row, repeated row), as row numbers, of rows of ``values`` that are equal."""
    first: dict[bytes, int] = {}
    pairs = []
    for number, row in zip(numbers, np.ascontiguousarray(values), strict=True):
        key = row.tobytes()
        if key in first:
            pairs.append((first[key], number))
        else:
            first[key] = number
    return pairs


# ----------------------------------------------------------------------------- shared column rules
# (measurement files here, workspace pose files in deltatol.tolerance.workspace)

#: a wanted column: (value name, dimension, accepted units, label for messages)
Wanted = tuple[str, str, Sequence[str], str]
#: a column found: its name and its unit's SI factor
Found = tuple[str, float]


def joint_columns(joints: Sequence[str], kinds: Sequence[str]) -> list[Wanted]:
    """The columns of the actuated joints: ``<joint>_rad|_deg`` (revolute) or ``<joint>_m|_mm`` (prismatic)."""
    return [
        (name, dimension(kind), JOINT_UNITS[dimension(kind)], _joint_label(kind))
        for name, kind in zip(joints, kinds, strict=True)
    ]


def point_columns() -> list[Wanted]:
    """The tool point's columns ``x_<unit>``, ``y_<unit>``, ``z_<unit>`` (``m``, ``mm``, ``um``)."""
    return [(axis, "length", POINT_UNITS, "tool point coordinate") for axis in AXES]


def joint_column(file: Path, header: Sequence[str], wanted: Wanted, error: type[DeltatolError]) -> Found | None:
    """A joint's column: ``joint:<joint>_<unit>``, else ``<joint>_<unit>`` (for a joint named like
    an axis, only when the axis has its ``point:`` column: otherwise that column is the point's)."""
    name, dim, accepted, label = wanted
    prefixed = find_column(file, header, JOINT_PREFIX + name, dim, accepted, label, error)
    if name in AXES and not _stems(header, POINT_PREFIX + name):
        return prefixed  # x_mm is the tool point's here
    plain = find_column(file, header, name, dim, accepted, label, error)
    if prefixed is not None and plain is not None:
        raise error(f"{file}: columns {prefixed[0]!r} and {plain[0]!r} both give joint {name!r}; keep one of them")
    return prefixed or plain


def point_column(
    file: Path, header: Sequence[str], wanted: Wanted, error: type[DeltatolError], joints: Sequence[str]
) -> Found | None:
    """An axis' column: ``point:<axis>_<unit>``, else ``<axis>_<unit>`` unless a joint of that name
    takes it (it has no ``joint:`` column)."""
    name, dim, accepted, label = wanted
    prefixed = find_column(file, header, POINT_PREFIX + name, dim, accepted, label, error)
    if name in joints and not _stems(header, JOINT_PREFIX + name):
        return prefixed
    plain = find_column(file, header, name, dim, accepted, label, error)
    if prefixed is not None and plain is not None:
        raise error(f"{file}: columns {prefixed[0]!r} and {plain[0]!r} both give the tool point's {name}; keep one")
    return prefixed or plain


def _stems(header: Sequence[str], name: str) -> list[str]:
    """The columns ``<name>_<anything>``."""
    return [c for c in header if c.rpartition("_")[0] == name]


def read_table(
    path: str | Path, error: type[DeltatolError] = MeasurementError
) -> tuple[Path, list[str], list[tuple[int, dict[str, str]]]]:
    """A CSV file's header and its rows, each with its row number as a spreadsheet shows it (the
    header is row 1; blank lines count). A UTF-8 byte-order mark (Excel) is dropped. Read through
    ``user_files.read_text``: a folder, FIFO, device or a file over ``MAX_TABLE_BYTES`` is refused
    before a byte is read."""
    file = Path(path)
    try:
        text = read_text(file, str(file), MAX_TABLE_BYTES)
    except InputFileError as exc:
        why = reason(exc)
        if "text" in why:  # read_text's refusals of the content (NUL bytes, not UTF-8), not of the file
            raise error(f"{file}: not a CSV text file ({why})") from None
        raise error(f"cannot read {file}: {why}") from None
    try:
        reader = csv.DictReader(io.StringIO(text, newline=""))
        header = [h.strip() for h in (reader.fieldnames or [])]
        reader.fieldnames = header
        rows = [(reader.line_num, row) for row in reader]
    except csv.Error as exc:
        raise error(f"{file}: not a CSV text file ({exc})") from None
    if any("\x00" in h for h in header):
        raise error(f"{file}: not a CSV text file (binary data)")
    for number, row in rows:
        if None in row:  # csv puts the cells beyond the header under the key None
            extra = len(row[None])
            raise error(
                f"{file}: row {number} has {len(header) + extra} cells, the header {len(header)}: the values would "
                "shift columns (a decimal comma, 10,5, or a stray separator?)"
            )
    return file, header, rows


def find_column(
    file: Path,
    header: Sequence[str],
    name: str,
    dim: str,
    accepted: Sequence[str],
    label: str,
    error: type[DeltatolError] = MeasurementError,
) -> tuple[str, float] | None:
    """The column ``<name>_<unit>`` and its unit's SI factor, or None if there is none.
    ``UnitError`` for a unit of the wrong dimension; two columns for one value are an ``error``."""
    found = _columns(file, header, name, dim, accepted, label)
    if len(found) > 1:
        raise error(f"{file}: columns {' and '.join(repr(c) for c in found)} both give {name!r}; keep one of them")
    if not found:
        return None
    return found[0], unit_factor(found[0].rpartition("_")[2], dim, name)


def missing_column(
    file: Path, header: Sequence[str], name: str, accepted: Sequence[str], error: type[DeltatolError] = MeasurementError
) -> DeltatolError:
    """The error for a value without a column: lists the accepted columns and those found."""
    return error(
        f"{file}: no column for {name!r}; expected one of "
        f"{', '.join(f'{name}_{u}' for u in accepted)} (columns found: {', '.join(header) or 'none'})"
    )


def column_values(
    file: Path,
    rows: Sequence[tuple[int, dict[str, str]]],
    columns: Sequence[tuple[str, float]],
    error: type[DeltatolError] = MeasurementError,
) -> np.ndarray:
    """(M, k) values [SI] of ``columns`` (name, SI factor); an empty cell, anything but a number in
    the one grammar (``units.NUMBER``: no ``1_0``, ``inf``, ``nan``, ``0x10``) or a value that
    overflows is an ``error`` naming its row (header = row 1) and column."""
    data = np.empty((len(rows), len(columns)))
    for i, (number, row) in enumerate(rows):
        for j, (col, scale) in enumerate(columns):
            cell = row.get(col)
            if cell is None:
                raise error(f"{file}: row {number} is shorter than the header: no cell for column {col!r}")
            text = cell.strip()
            try:
                value = parse_number(text, f"row {number}, column {col!r}")
            except InvalidParameterError as exc:
                raise error(f"{file}: row {number}, column {col!r}: {text!r} is {reason(exc)}") from None
            data[i, j] = value * scale
    return data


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
