"""Workspaces: the poses an analysis runs over (joint grids, Cartesian grids solved by IK, pose files).

Every constructor returns a ``Workspace``: actuated joint values ``q`` (N, n) [rad or m], the
tool points (N, 3) [m] when they are known (Cartesian grids, tool-point files), and per-row
``ok`` / ``reasons``. A pose that cannot be used (a point the robot cannot reach, or only
outside its joint limits; a row of a pose file outside the limits) is kept with ``ok=False``
and the reason, never dropped: row ``i`` of a workspace is always row ``i`` of its grid or file.

Intended CLI flags (for ``deltatol analyze``; ``parse_workspace`` reads them):

- ``--grid N``: a joint grid of N values per actuated joint over the joint limits (default 31 for
  up to 3 joints; for more joints a seeded uniform sample of 10,000 poses, ``--samples``, ``--seed``);
- ``--joint-range JOINT=LO:HI[:COUNT]`` (repeatable; units of the joint's kind: ``motor_1=0deg:60deg:13``):
  the range (and count) of one joint of the joint grid, the others keep the limits;
- ``--box X0:X1,Y0:Y1,Z0:Z1 [--counts NX,NY,NZ]``: a Cartesian box of tool points (lengths with units,
  ``-100mm:100mm,-100mm:100mm,-1.2m:-1.0m``), solved by IK;
- ``--plane Z --xy X0:X1,Y0:Y1 [--counts NX,NY]``: a grid of tool points in the plane z = Z;
- ``--poses FILE.csv``: a pose file, joint columns ``<joint>_deg|_rad`` (``_mm|_m`` for prismatic
  joints) for every actuated joint, or tool point columns ``x_mm,y_mm,z_mm`` (or ``_m``, ``_um``);
  ``joint:<joint>_<unit>`` always names a joint (``deltatol.tolerance.pose_files``);
- ``--joint-limits FILE.yaml``: a MoveIt joint-limits file narrowing the joints' limits for every
  workspace above (``deltatol.tolerance.joint_bounds``). Continuous joints take any angle; their
  default grid is one turn.

A person types these: every length and angle of ``--joint-range``, ``--box``, ``--plane`` and
``--xy`` needs its unit (``units.typed_quantity``; only 0 may be bare). The Python constructors
(``joint_grid``, ``cartesian_grid``) take SI numbers or strings with units.
"""

from __future__ import annotations

import math
import warnings
from argparse import ArgumentTypeError
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from deltatol._arguments import file_path, instance, whole
from deltatol.arrays import check_count, check_seed
from deltatol.errors import (
    DeltatolError,
    DeltatolWarning,
    InvalidParameterError,
    ShapeError,
    TooLargeError,
    UnknownParameterError,
)
from deltatol.io.measurements import duplicate_rows
from deltatol.kinematics.robot import Robot
from deltatol.limits import FLOAT, amount, check_memory
from deltatol.tolerance.joint_bounds import JointBounds, JointLimitsSource, joint_bounds
from deltatol.tolerance.pose_files import read_pose_table
from deltatol.units import joint_kinds, parse_quantity, typed_quantity

#: a grid with more poses than this is refused before anything is allocated
MAX_POSES = 5_000_000
#: values per joint of the default joint grid (up to ``GRID_JOINTS`` actuated joints)
DEFAULT_COUNT = 31
GRID_JOINTS = 3
#: poses of the default seeded sample for robots with more than ``GRID_JOINTS`` joints
DEFAULT_SAMPLES = 10_000
#: default points per axis of a Cartesian box and per side of a plane
DEFAULT_BOX_COUNT = 11
DEFAULT_PLANE_COUNT = 21

Quantity = float | str


class WorkspaceError(DeltatolError):
    """A workspace that cannot be built: too many poses, a bad range, an unusable pose file."""


class WorkspaceTooLargeError(TooLargeError, WorkspaceError):
    """A grid with more poses than the limit (``MAX_POSES``), refused before anything is allocated;
    carries the estimate and the limit in poses. Also a ``WorkspaceError``."""


@dataclass(frozen=True)
class Workspace:
    """Poses to analyse, one row each.

    Attributes:
        q: (N, n) actuated joint values [rad or m], in the robot's ``actuated`` order; NaN where
            a tool point could not be solved.
        points: (N, 3) tool points [m] when known (Cartesian grids, tool-point files), else None.
        ok: (N,) True where the pose is usable.
        reasons: (N,) why a row is not usable ("" where ok).
        description: what the workspace is, for reports ("joint grid 31 x 31 x 31 over ...").
        shape: the grid's shape (rows in C order: the last axis varies fastest), None for samples and files.
        joints: the actuated joints, the columns of ``q``.
    """

    q: np.ndarray
    points: np.ndarray | None
    ok: np.ndarray
    reasons: list[str]
    description: str
    shape: tuple[int, ...] | None = None
    joints: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        # own read-only copies: a workspace is a value
        object.__setattr__(self, "q", np.array(self.q, dtype=float))
        object.__setattr__(self, "ok", np.array(self.ok, dtype=bool))
        object.__setattr__(self, "reasons", list(self.reasons))
        if self.points is not None:
            object.__setattr__(self, "points", np.array(self.points, dtype=float))
        if self.q.ndim != 2:
            raise ShapeError("q (workspace joints)", self.q.shape, "(N, n)")
        n = self.q.shape[0]
        if self.points is not None and self.points.shape != (n, 3):
            raise ShapeError("points (workspace tool points)", self.points.shape, f"({n}, 3)")
        if self.ok.shape != (n,) or len(self.reasons) != n:
            raise ShapeError("ok (workspace rows)", self.ok.shape, f"({n},) and {n} reasons")
        for array in (self.q, self.points, self.ok):
            if array is not None:
                array.setflags(write=False)

    def __len__(self) -> int:
        return int(self.q.shape[0])

    @property
    def failed_rows(self) -> list[int]:
        return np.flatnonzero(~self.ok).tolist()

    @property
    def usable(self) -> np.ndarray:
        """(M, n) joint values of the usable rows."""
        usable: np.ndarray = self.q[self.ok]
        return usable


# ----------------------------------------------------------------------------- joint grids


def joint_grid(
    robot: Robot,
    ranges: Mapping[str, tuple[Quantity, Quantity]] | Sequence[tuple[Quantity, Quantity]] | None = None,
    counts: int | Mapping[str, int] | Sequence[int] | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    max_poses: int = MAX_POSES,
    joint_limits: JointLimitsSource | None = None,
) -> Workspace:
    """A grid of actuated joint values (rows in C order: the last joint varies fastest).

    Args:
        robot: the model; its joint limits are the default ranges (continuous joints: -pi..pi).
        ranges: per joint ``(lo, hi)`` [rad or m, or strings with units of the joint's kind], as a
            mapping joint -> range (the other joints keep their limits) or one pair per joint;
            a range must lie within the joint's limits (a continuous joint's: any angle).
        counts: values per joint (one int for all, a mapping or one per joint; 1 gives ``lo``).
            Default: ``DEFAULT_COUNT`` per joint for up to 3 joints; for more joints, ``samples``
            poses drawn uniformly within the ranges with ``seed`` (no grid).
        max_poses: a grid larger than this is refused before any allocation.
        joint_limits: a MoveIt ``joint_limits.yaml`` (path, or the mapping its YAML reads) whose
            position limits narrow the joints' (``deltatol.tolerance.joint_bounds``).
    """
    instance(robot, Robot, "robot", "deltatol.load gives one")
    max_poses = check_count(max_poses, "max_poses")
    names = list(robot.actuated)
    bounds = joint_bounds(robot, joint_limits)
    lo, hi = _joint_ranges(robot, ranges, bounds)
    source = f" (limits of {', '.join(bounds.narrowed)} from {bounds.source})" if bounds.narrowed else ""
    if counts is None and len(names) > GRID_JOINTS:
        if isinstance(samples, bool) or not (isinstance(samples, int) and 0 < samples <= max_poses):
            raise WorkspaceError(f"samples = {samples!r}: give a whole number of poses from 1 to {max_poses:,}")
        check_seed(seed)
        q = np.random.default_rng(seed).uniform(lo, hi, size=(samples, len(names)))
        text = f"{samples:,} poses sampled uniformly (seed {seed}) within {_describe_ranges(robot, lo, hi)}{source}"
        return _joint_workspace(robot, q, text, None)
    per_joint = _counts(names, DEFAULT_COUNT if counts is None else counts, "counts")
    q = _grid(
        lo,
        hi,
        per_joint,
        max_poses,
        "a joint grid",
        "use a smaller --grid (fewer values per joint), a sample or a pose CSV",
    )
    text = f"joint grid {' x '.join(map(str, per_joint))} over {_describe_ranges(robot, lo, hi)}{source}"
    return _joint_workspace(robot, q, text, tuple(per_joint))


def _joint_workspace(robot: Robot, q: np.ndarray, text: str, shape: tuple[int, ...] | None) -> Workspace:
    n = q.shape[0]
    return Workspace(q, None, np.ones(n, dtype=bool), [""] * n, text, shape, tuple(robot.actuated))


def _joint_ranges(
    robot: Robot,
    ranges: Mapping[str, tuple[Quantity, Quantity]] | Sequence[tuple[Quantity, Quantity]] | None,
    bounds: JointBounds,
) -> tuple[np.ndarray, np.ndarray]:
    """The grid's range per joint: ``ranges`` where given (checked against the bounds), else the
    bounds' default (a continuous joint's: one turn)."""
    names = list(robot.actuated)
    lo, hi = bounds.grid_lower.copy(), bounds.grid_upper.copy()
    if ranges is None:
        return lo, hi
    if isinstance(ranges, Mapping):
        items = list(ranges.items())
        for name, _ in items:
            if name not in names:
                raise UnknownParameterError(name, names, robot.name)
    else:
        if len(ranges) != len(names):
            raise InvalidParameterError(
                "ranges", ranges, f"give one (lo, hi) per actuated joint ({', '.join(names)}) or a mapping"
            )
        items = list(zip(names, ranges, strict=True))
    kinds = dict(zip(names, joint_kinds(robot.solver.prismatic), strict=True))
    for name, pair in items:
        if not isinstance(pair, Sequence) or isinstance(pair, (str, bytes)) or len(pair) != 2:
            raise InvalidParameterError(name, pair, "a joint range is a pair (lo, hi)")
        j = names.index(name)
        a, b = (parse_quantity(v, kinds[name], name, what="joint") for v in pair)
        if not (math.isfinite(a) and math.isfinite(b)) or a > b:
            raise InvalidParameterError(name, pair, "a joint range needs finite lo <= hi")
        low, high = bounds.lower[j], bounds.upper[j]
        slack = 1e-9
        if a < low - slack or b > high + slack:
            origin = f", from {bounds.source}" if name in bounds.narrowed else ""
            raise InvalidParameterError(
                name,
                pair,
                f"the range leaves the joint's limits [{low:.6g}, {high:.6g}] "
                f"({'m' if kinds[name] == 'length' else 'rad'}{origin})",
            )
        lo[j], hi[j] = max(a, low), min(b, high)
    return lo, hi


def _counts(names: Sequence[str], counts: int | Mapping[str, int] | Sequence[int], label: str) -> list[int]:
    if isinstance(counts, Mapping):
        for name in counts:
            if name not in names:
                raise UnknownParameterError(name, list(names))
        values = [counts.get(name, DEFAULT_COUNT) for name in names]
    elif isinstance(counts, (int, np.integer)) and not isinstance(counts, bool):
        values = [int(counts)] * len(names)
    elif isinstance(counts, Sequence) and not isinstance(counts, (str, bytes)):
        values = list(counts)
        if len(values) != len(names):
            raise InvalidParameterError(label, counts, f"give one count per axis ({len(names)}) or one for all")
    else:
        raise InvalidParameterError(label, counts, f"a whole number >= 1, or one per axis ({', '.join(names)})")
    for name, value in zip(names, values, strict=True):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise InvalidParameterError(label, value, f"the count of {name!r} must be a whole number >= 1")
    return [int(v) for v in values]


def _describe_ranges(robot: Robot, lo: np.ndarray, hi: np.ndarray) -> str:
    parts = []
    for name, a, b, prismatic in zip(robot.actuated, lo, hi, robot.solver.prismatic, strict=True):
        parts.append(
            f"{name} {a * 1e3:g}..{b * 1e3:g} mm"
            if prismatic
            else f"{name} {math.degrees(a):g}..{math.degrees(b):g} deg"
        )
    return ", ".join(parts)


# ----------------------------------------------------------------------------- Cartesian grids


def cartesian_grid(
    robot: Robot,
    box: tuple[Sequence[Quantity], Sequence[Quantity]] | None = None,
    plane: tuple[Quantity, Sequence[Quantity], Sequence[Quantity]] | None = None,
    counts: int | Sequence[int] | None = None,
    max_poses: int = MAX_POSES,
    joint_limits: JointLimitsSource | None = None,
) -> Workspace:
    """Tool points on a grid, solved by the robot's IK (``robot.solve_ik``).

    Args:
        box: ``(lo, hi)`` corners (3,) [m, or strings with length units] of a box of points;
        plane: ``(z, lo_xy, hi_xy)``: points in the plane z = Z within the xy rectangle;
            give exactly one of ``box`` and ``plane``.
        counts: points per axis (one int or one per axis; default 11 per axis for a box, 21 per
            side for a plane). Rows in C order (x slowest, then y, then z).
        joint_limits: a MoveIt joint-limits file (or its mapping): a solution outside its
            position limits is a failed row (``joint limit: ...``), as one outside the model's.

    The IK runs in one batch, warm-started along a serpentine path through the grid (each
    point next to the last solved one); a point that cannot be reached, or only outside the
    joint limits, is kept with ``ok=False``, NaN joints and the IK's reason.
    """
    instance(robot, Robot, "robot", "deltatol.load gives one")
    max_poses = check_count(max_poses, "max_poses")
    bounds = joint_bounds(robot, joint_limits)
    if (box is None) == (plane is None):
        raise InvalidParameterError(
            "box/plane", (box, plane), "give exactly one of box=(lo, hi) and plane=(z, lo_xy, hi_xy)"
        )
    if box is not None:
        if not isinstance(box, Sequence) or isinstance(box, str) or len(box) != 2:
            raise InvalidParameterError("box", box, "write box=(lo, hi) with lo, hi three lengths each")
        lo = _lengths(box[0], 3, "box lo")
        hi = _lengths(box[1], 3, "box hi")
        per_axis = _counts(["x", "y", "z"], DEFAULT_BOX_COUNT if counts is None else counts, "counts")
        kind = "box"
    else:
        assert plane is not None
        if not isinstance(plane, Sequence) or isinstance(plane, str) or len(plane) != 3:
            raise InvalidParameterError("plane", plane, "write plane=(z, lo_xy, hi_xy)")
        z = _lengths([plane[0]], 1, "plane z")
        lo = np.concatenate([_lengths(plane[1], 2, "plane lo_xy"), z])
        hi = np.concatenate([_lengths(plane[2], 2, "plane hi_xy"), z])
        per_axis = [*_counts(["x", "y"], DEFAULT_PLANE_COUNT if counts is None else counts, "counts"), 1]
        kind = "plane"
    for axis, a, b in zip("xyz", lo, hi, strict=True):
        if a > b:
            raise InvalidParameterError(kind, (a, b), f"the {axis} range needs lo <= hi [m]")
    points = _grid(lo, hi, per_axis, max_poses, "a Cartesian grid", "use fewer points per axis (counts)")
    shape = tuple(per_axis) if kind == "box" else tuple(per_axis[:2])
    order = serpentine(shape)
    ranges = ", ".join(f"{ax} {a * 1e3:g}..{b * 1e3:g} mm" for ax, a, b in zip("xyz", lo, hi, strict=True))
    text = f"Cartesian {kind} {' x '.join(map(str, shape))} points, {ranges}, solved by IK"
    return _solved(robot, points, order, text, shape, bounds)


def serpentine(shape: Sequence[int]) -> np.ndarray:
    """A visiting order of a C-order grid of ``shape`` in which consecutive points are neighbours
    (boustrophedon: every other sub-path runs backwards, recursively): a permutation of its rows."""
    if isinstance(shape, str) or not isinstance(shape, Sequence):
        raise InvalidParameterError("shape", shape, "a grid's shape is a sequence of whole numbers >= 1")
    shape = [check_count(n, "shape") for n in shape]
    return _snake(np.arange(math.prod(shape)).reshape(shape))


def _snake(block: np.ndarray) -> np.ndarray:
    if block.ndim == 1:
        return block
    paths = [_snake(sub) for sub in block]
    # every other sub-path backwards, so each starts next to where the previous one ended
    return np.concatenate([p if i % 2 == 0 else p[::-1] for i, p in enumerate(paths)])


def _solved(
    robot: Robot,
    points: np.ndarray,
    order: np.ndarray,
    text: str,
    shape: tuple[int, ...] | None,
    bounds: JointBounds,
) -> Workspace:
    """IK of ``points`` (visited in ``order``), kept in the points' own order; a solution outside
    ``bounds`` (a joint-limits file's) is a failed row."""
    sol = robot.solve_ik(points[order])
    n = points.shape[0]
    q = np.full((n, robot.n_actuated), np.nan)
    ok = np.zeros(n, dtype=bool)
    reasons = [""] * n
    q[order] = sol.value
    ok[order] = sol.ok
    for k, i in enumerate(order):
        reasons[int(i)] = _classify(sol.reasons[k])
    if bounds.narrowed:
        outside = bounds.outside(q)
        for i in np.flatnonzero(ok & outside.any(axis=1)):
            j = int(np.flatnonzero(outside[i])[0])
            ok[i] = False
            reasons[i] = f"{bounds.reason(robot, j, float(q[i, j]))} (the IK's solution)"
    return Workspace(q, points, ok, reasons, text, shape, tuple(robot.actuated))


def _classify(reason: str) -> str:
    """The IK's reason with its category first: ``joint limit``, ``other working mode`` or ``unreachable``."""
    if not reason:
        return ""
    if reason.startswith("solution leaves the joint limits"):
        return f"joint limit: {reason}"
    if "working mode" in reason:
        return f"other working mode: {reason}"
    return f"unreachable: {reason}"


def _lengths(values: Sequence[Quantity], n: int, label: str) -> np.ndarray:
    if not isinstance(values, Sequence | np.ndarray) or isinstance(values, (str, bytes)) or len(values) != n:
        raise InvalidParameterError(label, values, f"give {n} lengths [m, or with units: '100mm']")
    out = np.array([parse_quantity(v, "offset", label) for v in values])
    if not np.isfinite(out).all():
        raise InvalidParameterError(label, values, "lengths must be finite")
    return out


# ----------------------------------------------------------------------------- pose files


def from_csv(path: str | Path, robot: Robot, joint_limits: JointLimitsSource | None = None) -> Workspace:
    """Poses from a CSV file: either a column per actuated joint (``<joint>_deg`` or ``_rad`` for a
    revolute joint, ``_mm`` or ``_m`` for a prismatic one; ``joint:<joint>_<unit>`` always names a
    joint) or tool point columns ``x_mm, y_mm, z_mm`` (or ``_m``, ``_um``), solved by IK in file
    order. A file with joint columns is read by them (its tool-point columns ignored: a
    ``worst_case.csv`` is a pose file). Other columns are ignored (``deltatol.tolerance.pose_files``).

    The column rules are those of measurement files (``deltatol.io.measurements``): a unit of the
    wrong dimension is a ``UnitError``; a missing column, two columns for one value, an empty
    cell or a non-number a ``WorkspaceError`` naming its row (the header is row 1) and column.
    Rows outside the joint limits (the model's, narrowed by ``joint_limits``, a MoveIt
    joint-limits file; a continuous joint takes any angle) or points the IK cannot reach are kept
    with ``ok=False`` and a reason that starts with the row's number (``row 4: joint limit: ...``).
    """
    instance(robot, Robot, "robot", "deltatol.load gives one")
    path = file_path(path, "path")
    bounds = joint_bounds(robot, joint_limits)
    table = read_pose_table(path, robot.actuated, joint_kinds(robot.solver.prismatic), WorkspaceError)
    file, values, numbers = table.file, table.values, table.rows
    twice = duplicate_rows(values, numbers)
    if twice:
        warnings.warn(
            f"{file}: rows {', '.join(f'{a} and {b}' for a, b in twice[:5])}{' ...' if len(twice) > 5 else ''} "
            "give the same pose; each is analysed (and reported) once per row",
            DeltatolWarning,
            stacklevel=2,
        )
    if table.unread:  # not silently: a tool point that is not the joints' FK would go unnoticed
        warnings.warn(
            f"{file}: the poses are its joint columns; its tool-point columns ({', '.join(table.unread)}) are not read",
            DeltatolWarning,
            stacklevel=2,
        )
    used = ", ".join(table.columns)
    n = len(numbers)
    if table.kind == "points":
        ws = _solved(robot, values, np.arange(n), f"{n:,} tool points from {file} ({used})", None, bounds)
        reasons = [
            f"row {number}: {reason}" if reason else "" for number, reason in zip(numbers, ws.reasons, strict=True)
        ]
        return Workspace(ws.q, ws.points, ws.ok, reasons, ws.description, None, ws.joints)
    outside = bounds.outside(values)
    ok = np.asarray(~outside.any(axis=1), dtype=bool)
    reasons = [""] * n
    for i in np.flatnonzero(~ok):
        j = int(np.flatnonzero(outside[i])[0])
        reasons[i] = f"row {numbers[i]}: {bounds.reason(robot, j, float(values[i, j]), table.columns[j])}"
    return Workspace(values, None, ok, reasons, f"{n:,} joint poses from {file} ({used})", None, tuple(robot.actuated))


# ----------------------------------------------------------------------------- CLI-facing parser


def _grid(lo: np.ndarray, hi: np.ndarray, counts: Sequence[int], max_poses: int, what: str, advice: str) -> np.ndarray:
    """(prod(counts), len(counts)) grid over ``[lo, hi]`` per axis (first axis slowest), refused
    with its size before allocating when over ``max_poses``."""
    total = math.prod(counts)
    nbytes = float(total) * len(counts) * FLOAT
    if total > max_poses:
        raise WorkspaceTooLargeError(
            f"{what} of {' x '.join(map(str, counts))} = {total:,} poses is over the limit of {max_poses:,} "
            f"(its values alone: about {amount(nbytes)}); {advice}",
            total,
            max_poses,
            "poses",
        )
    check_memory(nbytes, f"{what} of {total:,} poses", advice)
    axes = [np.linspace(a, b, c) for a, b, c in zip(lo, hi, counts, strict=True)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(counts))


def parse_workspace(
    robot: Robot,
    grid: int | None = None,
    joint_range: Sequence[str] = (),
    box: str | None = None,
    plane: str | None = None,
    xy: str | None = None,
    counts: str | None = None,
    poses: str | Path | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    joint_limits: JointLimitsSource | None = None,
) -> Workspace:
    """The workspace the CLI flags ask for (see the module's docstring); the default is the joint
    grid; ``joint_limits`` (``--joint-limits``) bounds every kind of workspace."""
    instance(robot, Robot, "robot", "deltatol.load gives one")
    if xy is not None and plane is None:
        raise InvalidParameterError("--xy", xy, "--xy is the rectangle of a --plane: give --plane Z too")
    if counts is not None and box is None and plane is None:
        raise InvalidParameterError(
            "--counts", counts, "--counts is for --box or --plane; a joint grid takes --grid or --joint-range ...:COUNT"
        )
    chosen = [f for f, v in (("--box", box), ("--plane", plane), ("--poses", poses)) if v is not None]
    if grid is not None or joint_range:
        chosen.insert(0, "--grid/--joint-range")
    if len(chosen) > 1:
        raise InvalidParameterError("workspace", chosen, "give one workspace: a joint grid, --box, --plane or --poses")
    if poses is not None:
        return from_csv(poses, robot, joint_limits)
    if box is not None:
        ranges = _typed_ranges(_split_ranges(box, 3, "--box", "X0:X1,Y0:Y1,Z0:Z1"), f"--box {box}")
        return cartesian_grid(
            robot,
            box=([r[0] for r in ranges], [r[1] for r in ranges]),
            counts=_parse_counts(counts, "--counts"),
            joint_limits=joint_limits,
        )
    if plane is not None:
        if xy is None:
            raise InvalidParameterError("--plane", plane, "give the rectangle too: --xy X0:X1,Y0:Y1")
        ranges = _typed_ranges(_split_ranges(xy, 2, "--xy", "X0:X1,Y0:Y1"), f"--xy {xy}")
        return cartesian_grid(
            robot,
            plane=(
                _typed_ranges([(plane, plane)], f"--plane {plane}")[0][0],
                [r[0] for r in ranges],
                [r[1] for r in ranges],
            ),
            counts=_parse_counts(counts, "--counts"),
            joint_limits=joint_limits,
        )
    names = list(robot.actuated)
    ranges_by_joint: dict[str, tuple[Quantity, Quantity]] = {}
    counts_by_joint: dict[str, int] = {}
    for item in joint_range:
        name, sep, rest = item.partition("=")
        name = name.strip()
        parts = [p.strip() for p in rest.split(":")]
        if not sep or len(parts) not in (2, 3) or not all(parts):
            raise InvalidParameterError("--joint-range", item, "write JOINT=LO:HI[:COUNT], e.g. motor_1=0deg:60deg:13")
        if name not in names:
            raise UnknownParameterError(name, names, robot.name)
        if name in ranges_by_joint:
            raise InvalidParameterError("--joint-range", item, f"{name!r} is given twice")
        kind = joint_kinds([robot.solver.prismatic[names.index(name)]])[0]
        for part in parts[:2]:  # checked here, converted by joint_grid (its messages show the text)
            typed_quantity(part, kind, f"--joint-range {item}", name, "joint")
        ranges_by_joint[name] = (parts[0], parts[1])
        if len(parts) == 3:
            counts_by_joint[name] = _parse_counts(parts[2], "--joint-range COUNT")  # type: ignore[assignment]
    if grid is None and not counts_by_joint and not ranges_by_joint:
        return joint_grid(robot, samples=samples, seed=seed, joint_limits=joint_limits)
    base = grid if grid is not None else DEFAULT_COUNT
    if grid is None and len(names) > GRID_JOINTS and not counts_by_joint:
        return joint_grid(robot, ranges=ranges_by_joint, samples=samples, seed=seed, joint_limits=joint_limits)
    per_joint = {n: counts_by_joint.get(n, base) for n in names}
    return joint_grid(robot, ranges=ranges_by_joint or None, counts=per_joint, joint_limits=joint_limits)


def _split_ranges(text: str, n: int, flag: str, syntax: str) -> list[tuple[str, str]]:
    parts = [p.strip() for p in text.split(",")]
    out: list[tuple[str, str]] = []
    for part in parts:
        low, sep, high = part.partition(":")
        if not sep or not low.strip() or not high.strip():
            out = []
            break
        out.append((low.strip(), high.strip()))
    if len(out) != n:
        raise InvalidParameterError(flag, text, f"write {syntax} (lengths with units, e.g. -100mm:100mm)")
    return out


def _typed_ranges(ranges: list[tuple[str, str]], where: str) -> list[tuple[str, str]]:
    """``--box``/``--xy`` ranges checked to carry their units (``units.typed_quantity``); passed on as
    typed, ``cartesian_grid`` converts them the same way."""
    for pair in ranges:
        for text in pair:
            typed_quantity(text, "offset", where)
    return ranges


def _parse_counts(text: str | None, flag: str) -> int | list[int] | None:
    if text is None:
        return None
    try:  # the typed grammar (no '1_0', no other scripts' digits, which int() would take)
        values = [whole(v) for v in text.split(",")]
    except ArgumentTypeError:
        raise InvalidParameterError(flag, text, "write whole numbers in ASCII digits, e.g. 21 or 11,11,5") from None
    return values[0] if len(values) == 1 else values
