"""Pose files (``--poses FILE.csv``): which columns give the poses, and their values.

A pose file gives either a column per actuated joint (``<joint>_deg`` or ``_rad`` for a revolute
joint, ``_mm`` or ``_m`` for a prismatic one) or the tool point ``x_mm, y_mm, z_mm`` (or ``_m``,
``_um``). A file with joint columns is read by its joints, every actuated joint needing its
column; its tool-point columns, if any, are ignored (a ``worst_case.csv`` that ``deltatol
analyze`` wrote is a pose file). Other columns are ignored.

Two prefixes say what a column is whatever the robot's joints are called: ``joint:<joint>_<unit>``
always gives a joint and ``point:<axis>_<unit>`` the tool point. They matter for a robot with a
joint named ``x``, ``y`` or ``z``: an unprefixed ``x_mm`` could then be the joint or the tool
point's x. Where only one of the two readings makes a complete pose file, that one is taken;
where both do, the file is refused with both readings and the prefixes to write.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from deltatol.errors import DeltatolError
from deltatol.io.measurements import (
    AXES,
    JOINT_PREFIX,
    POINT_PREFIX,
    POINT_UNITS,
    Found,
    Wanted,
    column_values,
    joint_column,
    joint_columns,
    missing_column,
    point_column,
    point_columns,
    read_table,
)


@dataclass(frozen=True)
class PoseTable:
    """The poses of a pose file, as it gives them.

    Attributes:
        kind: ``joints`` (one column per actuated joint) or ``points`` (the tool point).
        values: (N, n) joints [rad or m] or (N, 3) tool points [m], SI.
        rows: (N,) the row numbers as a spreadsheet shows them (the header is row 1).
        columns: the columns read, in the order of ``values``.
        file: the file.
        unread: the tool-point columns of a file read by its joints (not read).
    """

    kind: str
    values: np.ndarray
    rows: tuple[int, ...]
    columns: tuple[str, ...]
    file: Path
    unread: tuple[str, ...] = ()


def read_pose_table(
    path: str | Path, joints: Sequence[str], kinds: Sequence[str], error: type[DeltatolError]
) -> PoseTable:
    """The poses of the pose file ``path`` for a robot whose actuated ``joints`` have ``kinds``
    (``angle``/``length``); see the module's docstring. ``error`` is raised for an unusable file
    (naming the row and column), a ``UnitError`` for a column in a unit of the wrong dimension."""
    file, header, rows = read_table(path, error)
    for column in header:
        stem = column.rpartition("_")[0]
        if stem.startswith(JOINT_PREFIX) and stem.removeprefix(JOINT_PREFIX) not in joints:
            raise error(
                f"{file}: column {column!r}: {stem.removeprefix(JOINT_PREFIX)!r} is not an actuated joint; "
                f"they are {', '.join(joints)}"
            )
    wanted_joints = joint_columns(joints, kinds)
    wanted_points = point_columns()
    contested = [a for a in AXES if a in joints and _plain(header, a) and not _prefixed(header, a)]
    if not contested:
        joint_found = {w[0]: joint_column(file, header, w, error) for w in wanted_joints}
        point_found = {w[0]: point_column(file, header, w, error, joints) for w in wanted_points}
        kind, columns = _choose(file, header, wanted_joints, wanted_points, joint_found, point_found, error)
    else:
        kind, columns = _resolve(file, header, joints, wanted_joints, wanted_points, contested, error)
    if not rows:
        raise error(f"{file}: no pose rows below the header")
    values = column_values(file, rows, columns, error)
    used = tuple(c for c, _ in columns)
    unread: tuple[str, ...] = ()
    if kind == "joints":
        taken = set(used)
        unread = tuple(
            c
            for c in header
            if c not in taken
            and c.removeprefix(POINT_PREFIX).rpartition("_")[0] in AXES
            and c.rpartition("_")[2] in POINT_UNITS
        )
    return PoseTable(kind, values, tuple(n for n, _ in rows), used, file, unread)


def _plain(header: Sequence[str], name: str) -> list[str]:
    return [c for c in header if c.rpartition("_")[0] == name]


def _prefixed(header: Sequence[str], axis: str) -> bool:
    return bool(_plain(header, JOINT_PREFIX + axis) or _plain(header, POINT_PREFIX + axis))


def _choose(
    file: Path,
    header: Sequence[str],
    wanted_joints: list[Wanted],
    wanted_points: list[Wanted],
    joint_found: dict[str, Found | None],
    point_found: dict[str, Found | None],
    error: type[DeltatolError],
    shown: Sequence[str] | None = None,
) -> tuple[str, list[Found]]:
    """Joints when any joint column is there (then every joint needs one), else the tool point;
    ``shown``: the header the messages list (the file's, where ``header`` is a reading of it)."""
    listed = header if shown is None else shown
    if any(c is not None for c in joint_found.values()):
        for name, _, accepted, _ in wanted_joints:
            if joint_found[name] is None:
                raise missing_column(file, listed, name, accepted, error)
        return "joints", [c for c in joint_found.values() if c is not None]
    if any(c is not None for c in point_found.values()):
        for name, _, accepted, _ in wanted_points:
            if point_found[name] is None:
                raise missing_column(file, listed, name, accepted, error)
        return "points", [c for c in point_found.values() if c is not None]
    joint_text = "; ".join(f"{n}_{'|_'.join(acc)}" for n, _, acc, _ in wanted_joints)
    raise error(
        f"{file}: no pose columns; give one column per actuated joint ({joint_text}) or the tool point "
        f"x_mm, y_mm, z_mm (or _m, _um); columns found: {', '.join(listed) or 'none'}"
    )


def _resolve(
    file: Path,
    header: Sequence[str],
    joints: Sequence[str],
    wanted_joints: list[Wanted],
    wanted_points: list[Wanted],
    contested: list[str],
    error: type[DeltatolError],
) -> tuple[str, list[Found]]:
    """The one complete reading of a file whose unprefixed ``x_``/``y_``/``z_`` columns could be
    joints or the tool point; refused when both readings are complete."""
    readings: dict[str, tuple[str, list[Found]] | DeltatolError] = {}
    for role in ("joints", "points"):
        # the contested columns as joint columns (role "joints") or as the tool point's
        marked = [
            _as_role(c, role, contested)
            for c in header  # a copy of the header with the contested columns prefixed for the role
        ]
        try:
            joint_found = {w[0]: joint_column(file, marked, w, error) for w in wanted_joints}
            point_found = {w[0]: point_column(file, marked, w, error, joints) for w in wanted_points}
            found = _choose(file, marked, wanted_joints, wanted_points, joint_found, point_found, error, header)
        except DeltatolError as exc:
            readings[role] = exc
            continue
        if found[0] != role:
            readings[role] = error(f"{file}: read as {role}, the file gives {found[0]}")
            continue
        readings[role] = (found[0], [(_unmarked(c, contested), f) for c, f in found[1]])
    chosen = [r for r in readings.values() if not isinstance(r, DeltatolError)]
    if len(chosen) == 1:
        return chosen[0]
    columns = [c for c in header if c.rpartition("_")[0] in contested]
    if chosen:
        joint_cols = ", ".join(c for c, _ in chosen[0][1])
        point_cols = ", ".join(c for c, _ in chosen[1][1])
        names = ", ".join(contested)
        raise error(
            f"{file}: ambiguous pose file: the robot has joints named {names}, like the tool point's "
            f"coordinates, so {', '.join(columns)} read two ways: as the joints ({joint_cols}) or as the "
            f"tool point ({point_cols}, solved by IK). Name the columns joint:{columns[0]} for the joint "
            f"or point:{columns[0]} for the tool point"
        )
    first = readings["joints"] if any(_plain(header, j) for j in joints if j not in contested) else readings["points"]
    assert isinstance(first, DeltatolError)
    raise first


def _as_role(column: str, role: str, contested: list[str]) -> str:
    stem = column.rpartition("_")[0]
    if stem not in contested:
        return column
    return (JOINT_PREFIX if role == "joints" else POINT_PREFIX) + column


def _unmarked(column: str, contested: list[str]) -> str:
    for prefix in (JOINT_PREFIX, POINT_PREFIX):
        bare = column.removeprefix(prefix)
        if bare != column and bare.rpartition("_")[0] in contested:
            return bare
    return column
