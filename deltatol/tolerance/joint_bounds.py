"""The joint bounds of a workspace: the robot description's limits, narrowed by a MoveIt
joint-limits file (``--joint-limits FILE.yaml``, ``joint_limits=`` in the API).

One rule for every workspace: the bounds check ``--joint-range`` ranges, pose-file rows and the
IK's solutions of Cartesian grids, and give the default joint grid and the seeded sample.

- A continuous joint takes any angle (FK of 7 rad is FK of 7 - 2 pi): its default grid is one
  turn, -pi..pi, unless a joint-limits file bounds it.
- A file's range narrower than the description's narrows it; a side wider than the
  description's is clipped to it, with one ``DeltatolWarning`` naming the joints.
- A joint of the file that the description does not have is refused, naming the actuated
  joints (a file for another robot). A joint the description has but the analysis does not move
  (a gripper's finger, a locked or passive joint, a mimic joint) gets one warning: its limits
  bound nothing here.
- Bare numbers are SI (rad for a revolute joint, m for a prismatic one, as in ROS); strings
  carry a unit of the joint's kind (``"-120deg"``, ``"350mm"``).
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from deltatol.description.structure import parse_joints
from deltatol.errors import DeltatolError, DeltatolWarning
from deltatol.io.joint_limits import JointLimits, JointLimitsError, joint_limits, read_joint_limits
from deltatol.kinematics.robot import Robot
from deltatol.units import joint_kinds, parse_quantity

#: what ``joint_limits=`` takes: a file path, a mapping as MoveIt's YAML reads, or one read already
JointLimitsSource = str | os.PathLike[str] | Mapping[str, object] | JointLimits
#: [rad or m] rounding allowed at a bound (as ``Robot.check_limits``)
SLACK = 1e-9
#: [rad or m] a file's side wider than the description's by less than this is the same limit
#: printed with other digits (360deg against a URDF's 6.28318530718): clipped without a warning
ROUNDING = 1e-6


@dataclass(frozen=True)
class JointBounds:
    """Bounds of the actuated joints [rad or m], in the robot's ``actuated`` order.

    Attributes:
        lower, upper: (n,) what a pose may take (a continuous joint: the model's +-1e6 rad,
            unless a joint-limits file bounds it).
        grid_lower, grid_upper: (n,) the default grid's and sample's ranges (the same but a
            continuous joint's: one turn, -pi..pi).
        narrowed: the joints a joint-limits file bounds.
        source: the joint-limits file, "" without one.
    """

    lower: np.ndarray
    upper: np.ndarray
    grid_lower: np.ndarray
    grid_upper: np.ndarray
    narrowed: tuple[str, ...] = ()
    source: str = ""

    def outside(self, q: np.ndarray) -> np.ndarray:
        """(N, n) True where a joint of poses ``q`` (N, n) leaves the bounds (NaN: not outside)."""
        with np.errstate(invalid="ignore"):
            out: np.ndarray = (q < self.lower - SLACK) | (q > self.upper + SLACK)
        return out

    def reason(self, robot: Robot, j: int, value: float, column: str = "") -> str:
        """Why joint ``j`` at ``value`` is outside: the value, the bounds and where they come from."""
        name = robot.actuated[j]
        unit = "m" if robot.solver.prismatic[j] else "rad"
        where = f" (column {column!r})" if column else ""
        origin = f", from {self.source}" if name in self.narrowed else ""
        return (
            f"joint limit: {name} = {value:.6g}{where} not in [{self.lower[j]:.6g}, {self.upper[j]:.6g}] {unit}{origin}"
        )


def joint_bounds(robot: Robot, limits: JointLimitsSource | None = None) -> JointBounds:
    """The bounds of ``robot``'s actuated joints, narrowed by ``limits`` (a MoveIt joint-limits
    file, a mapping as its YAML reads, or :class:`JointLimits`); see the module's docstring."""
    lower, upper = robot.lower, robot.upper
    grid_lower, grid_upper = lower.copy(), upper.copy()
    for j, name in enumerate(robot.actuated):
        if name in robot.continuous:
            grid_lower[j], grid_upper[j] = -math.pi, math.pi
    if limits is None:
        return JointBounds(lower, upper, grid_lower, grid_upper)
    table = _table(limits)
    _check_names(robot, table)
    kinds = dict(zip(robot.actuated, joint_kinds(robot.solver.prismatic), strict=True))
    clipped: list[str] = []
    narrowed: list[str] = []
    for name, given in table.bounded.items():
        if name not in kinds:
            continue
        j = robot.actuated.index(name)
        low, high = (
            None if value is None else _value(value, kinds[name], table.source, f"{name}.{key}")
            for value, key in ((given.lower, "min_position"), (given.upper, "max_position"))
        )
        if low is not None and high is not None and low > high:
            raise JointLimitsError(table.source, name, f"min_position {low:.6g} > max_position {high:.6g}")
        if (low is not None and low < lower[j] - ROUNDING) or (high is not None and high > upper[j] + ROUNDING):
            clipped.append(name)
        new_low = lower[j] if low is None else max(low, lower[j])
        new_high = upper[j] if high is None else min(high, upper[j])
        if new_low > new_high:
            unit = "m" if kinds[name] == "length" else "rad"
            raise JointLimitsError(
                table.source,
                name,
                f"its range [{_text(low)}, {_text(high)}] {unit} leaves the description's limits "
                f"[{lower[j]:.6g}, {upper[j]:.6g}] {unit}: nothing of it is left",
            )
        lower[j], upper[j] = new_low, new_high
        if low is not None:
            grid_lower[j] = new_low
        if high is not None:
            grid_upper[j] = new_high
        if name in robot.continuous and (low is None) != (high is None):
            # one side bounded: the grid goes one turn from it
            grid_lower[j], grid_upper[j] = (
                (new_low, new_low + 2 * math.pi) if low is not None else (new_high - 2 * math.pi, new_high)
            )
        narrowed.append(name)
    if clipped:
        warnings.warn(
            f"{table.source}: the ranges of {', '.join(clipped)} are wider than the description's limits; "
            "clipped to them",
            DeltatolWarning,
            stacklevel=3,
        )
    if not table.bounded:
        warnings.warn(
            f"{table.source}: no actuated joint has has_position_limits: true with min_position or "
            "max_position; the workspace keeps the description's limits",
            DeltatolWarning,
            stacklevel=3,
        )
    return JointBounds(lower, upper, grid_lower, grid_upper, tuple(narrowed), table.source)


def _table(limits: JointLimitsSource) -> JointLimits:
    if isinstance(limits, JointLimits):
        return limits
    if isinstance(limits, Mapping):
        return joint_limits(limits)
    if isinstance(limits, (str, os.PathLike)) and not isinstance(limits, bytes):
        return read_joint_limits(limits)
    raise JointLimitsError(
        "joint_limits", "", f"a joint_limits.yaml path or a mapping was expected, not {type(limits).__name__}"
    )


def _check_names(robot: Robot, table: JointLimits) -> None:
    """Refuse joints the description lacks; warn once about joints the analysis does not move."""
    described = {j.name for j in parse_joints(robot.urdf)}
    unknown = [n for n in table.listed if n not in described]
    if unknown:
        raise JointLimitsError(
            table.source,
            "",
            f"{robot.name} has no joint {', '.join(map(repr, unknown))} (a file for another robot?); "
            f"its actuated joints are {', '.join(robot.actuated)}",
        )
    idle = [n for n in table.bounded if n not in robot.actuated]
    if idle:
        warnings.warn(
            f"{table.source}: {', '.join(idle)} {'is' if len(idle) == 1 else 'are'} not actuated in this analysis "
            "(a gripper's, a locked, passive or mimic joint); their limits bound nothing here",
            DeltatolWarning,
            stacklevel=4,
        )


def _value(value: float | str, kind: str, source: str, entry: str) -> float:
    try:
        number = parse_quantity(value, kind, entry.partition(".")[0], what="joint")
    except DeltatolError as exc:
        raise JointLimitsError(source, entry, str(exc)) from None
    if not math.isfinite(number):
        raise JointLimitsError(source, entry, f"{value!r} is not a finite number")
    return number


def _text(value: float | None) -> str:
    return "-" if value is None else f"{value:.6g}"
