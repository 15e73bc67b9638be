"""MoveIt joint-limits files (``joint_limits.yaml``): the position limits they give, read safely.

The format is MoveIt's (ROS 1 and 2)::

    joint_limits:                       # at the top, or under robot_description_planning:
      panda_joint1:
        has_position_limits: true
        min_position: -2.8973           # bare numbers are SI: rad (revolute), m (prismatic)
        max_position: 2.8973            # or a string with a unit, "166deg"; or !degrees 166
        has_velocity_limits: true
        max_velocity: 2.175             # velocity, acceleration, jerk, effort: ignored here

Only an entry with ``has_position_limits: true`` bounds its joint, on the sides it gives
(``min_position``, ``max_position``); xacro's unit tags (``!degrees``, ``!radians``, ``!meters``,
``!millimeters``, ``!foot``, ``!inches``, as Universal Robots' files use) are read as the
number with that unit, never evaluated. The file is read as every user file is
(``user_files.read_text``: a regular file of at most ``MAX_JOINT_LIMITS_BYTES``), parsed by
``yaml.SafeLoader`` (no Python objects), and refused when its aliases would expand to more than
``MAX_NODES`` nodes (a "billion laughs" file), when it is not a mapping, lists a joint twice, or
gives a value that is not a number: a ``JointLimitsError`` naming the file and the entry.
Which joints the limits apply to, and their units, is the robot's business
(``deltatol.tolerance.joint_bounds``).
"""

from __future__ import annotations

import functools
import math
import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from deltatol.errors import DeltatolError, DeltatolWarning
from deltatol.io.user_files import read_text

#: [bytes] the largest joint-limits file read (MoveIt's are a few kB)
MAX_JOINT_LIMITS_BYTES = 1 * 2**20
#: the most YAML nodes a joint-limits file may hold with its aliases expanded
MAX_NODES = 100_000
#: xacro's unit tags -> the unit written after the number
UNIT_TAGS = {
    "!radians": "rad",
    "!degrees": "deg",
    "!meters": "m",
    "!millimeters": "mm",
    "!foot": "ft",
    "!inches": "in",
}
#: the keys of a joint's entry MoveIt knows (those but the position limits are ignored here)
KNOWN_KEYS = (
    "has_position_limits",
    "min_position",
    "max_position",
    "has_velocity_limits",
    "max_velocity",
    "has_acceleration_limits",
    "max_acceleration",
    "has_deceleration_limits",
    "max_deceleration",
    "has_jerk_limits",
    "max_jerk",
    "has_effort_limits",
    "max_effort",
    "angle_wraparound",
    "has_soft_limits",
    "k_position",
    "k_velocity",
    "soft_lower_limit",
    "soft_upper_limit",
)

#: a bound as the file gives it: an SI number [rad or m] or a string with a unit ("-120deg")
Bound = float | str


class JointLimitsError(DeltatolError):
    """A joint-limits file (or mapping) that cannot be used: names the file, the entry and why."""

    def __init__(self, source: object, entry: str, reason: str) -> None:
        self.source = source
        self.entry = entry
        super().__init__(f"{source}: {entry + ': ' if entry else ''}{reason}")


@dataclass(frozen=True)
class PositionLimits:
    """The position limits a joint-limits file gives one joint.

    Attributes:
        lower, upper: the bounds it gives [rad or m, or strings with units]; None for a side it
            leaves to the robot description.
    """

    lower: Bound | None
    upper: Bound | None


@dataclass(frozen=True)
class JointLimits:
    """What a joint-limits file says, by joint.

    Attributes:
        source: where it came from (the file, or ``"joint_limits"`` for a mapping), for messages.
        bounded: joint -> its position limits, for the entries with ``has_position_limits: true``
            and at least one of ``min_position``/``max_position``.
        listed: every joint the file names, bounded or not.
    """

    source: str
    bounded: Mapping[str, PositionLimits]
    listed: tuple[str, ...]


def read_joint_limits(path: str | os.PathLike[str]) -> JointLimits:
    """The joint limits of a MoveIt ``joint_limits.yaml`` file (see the module's docstring)."""
    import yaml

    text = read_text(path, "--joint-limits", MAX_JOINT_LIMITS_BYTES)
    source = str(path)
    loader = _loader_class()(text)
    try:
        try:
            node = loader.get_single_node()
            if node is None:
                raise JointLimitsError(source, "", "the file is empty; MoveIt's format is joint_limits: {JOINT: {...}}")
            _check_size(node, source)
            doc = loader.construct_document(node)
        finally:
            loader.dispose()
    except yaml.YAMLError as exc:
        raise JointLimitsError(source, "", f"not a YAML file MoveIt reads ({_first_line(exc)})") from None
    except RecursionError:
        raise JointLimitsError(source, "", "it nests too deeply to be a joint-limits file") from None
    return joint_limits(doc, source)


def joint_limits(doc: object, source: str = "joint_limits") -> JointLimits:
    """The joint limits of a joint-limits document already read (a mapping as ``yaml.safe_load``
    gives it: ``{"joint_limits": {joint: {...}}}``, or the ``joint_limits`` table itself)."""
    if not isinstance(doc, Mapping):
        raise JointLimitsError(source, "", f"a mapping joint_limits: {{JOINT: {{...}}}} was expected, not {_kind(doc)}")
    table: object = doc
    entry = "joint_limits"
    if "joint_limits" in doc:
        table = doc["joint_limits"]
    elif (
        isinstance(doc.get("robot_description_planning"), Mapping)
        and "joint_limits" in doc["robot_description_planning"]
    ):
        table = doc["robot_description_planning"]["joint_limits"]
        entry = "robot_description_planning.joint_limits"
    elif source != "joint_limits" or not all(isinstance(v, Mapping) for v in doc.values()):
        raise JointLimitsError(
            source, "", f"no joint_limits table (keys found: {', '.join(map(str, list(doc)[:10])) or 'none'})"
        )
    if not isinstance(table, Mapping):
        raise JointLimitsError(
            source, entry, f"a mapping JOINT: {{has_position_limits: true, ...}}, not {_kind(table)}"
        )
    bounded: dict[str, PositionLimits] = {}
    unread: list[str] = []
    unknown: list[str] = []
    for name, value in table.items():
        where = f"{entry}.{name}"
        if not isinstance(name, str) or not name:
            raise JointLimitsError(source, entry, f"{name!r} is not a joint name")
        if not isinstance(value, Mapping):
            raise JointLimitsError(source, where, f"a mapping of limits was expected, not {_kind(value)}")
        unknown += [f"{name}.{key}" for key in value if key not in KNOWN_KEYS]
        has = value.get("has_position_limits", False)
        if not isinstance(has, bool):
            raise JointLimitsError(source, f"{where}.has_position_limits", f"true or false, not {_kind(has)}")
        sides = [_bound(value.get(key), source, f"{where}.{key}") for key in ("min_position", "max_position")]
        if not has:
            if any(s is not None for s in sides):
                unread.append(name)
            continue
        if all(s is None for s in sides):
            continue
        lower, upper = sides
        if isinstance(lower, float) and isinstance(upper, float) and lower > upper:
            raise JointLimitsError(source, where, f"min_position {lower!r} > max_position {upper!r}")
        bounded[name] = PositionLimits(lower, upper)
    if unread:
        _warn(
            f"{source}: {', '.join(unread)}: min_position/max_position without has_position_limits: true bound nothing"
        )
    if unknown:
        more = " ..." if len(unknown) > 10 else ""
        _warn(f"{source}: keys MoveIt does not know, ignored: {', '.join(unknown[:10])}{more}")
    return JointLimits(source, bounded, tuple(str(n) for n in table))


def _bound(value: object, source: str, where: str) -> Bound | None:
    """A position bound as given: None (absent), an SI float, or a string with a unit."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise JointLimitsError(source, where, f"a number [rad or m] or one with a unit ('-120deg'), not {_kind(value)}")
    if isinstance(value, str):
        return value
    number = float(value)
    if not math.isfinite(number):
        raise JointLimitsError(source, where, f"{value!r} is not a finite number")
    return number


def _warn(message: str) -> None:
    warnings.warn(message, DeltatolWarning, stacklevel=4)


def _kind(value: object) -> str:
    if isinstance(value, bool):
        return f"the bool {value}"
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return "a list"
    if value is None:
        return "nothing (null)"
    return f"{type(value).__name__} {str(value)[:40]!r}"


def _first_line(exc: Exception) -> str:
    return " ".join(str(exc).split())[:300]


def _check_size(root: Any, source: str) -> None:
    """Refuse a node graph whose aliases expand to more than ``MAX_NODES`` nodes, or that holds
    itself (a recursive alias); linear in the graph's size (each shared node counted once)."""
    sizes: dict[int, int] = {}
    stack: list[tuple[Any, bool]] = [(root, False)]
    open_nodes: set[int] = set()
    while stack:
        node, done = stack.pop()
        key = id(node)
        children = _children(node)
        if done:
            open_nodes.discard(key)
            sizes[key] = 1 + sum(sizes[id(c)] for c in children)
            if sizes[key] > MAX_NODES:
                raise JointLimitsError(
                    source,
                    "",
                    f"its aliases expand to more than {MAX_NODES:,} YAML nodes; no joint-limits file is that big",
                )
            continue
        if key in sizes:
            continue
        if key in open_nodes:
            raise JointLimitsError(source, "", "it holds a recursive alias (a node inside itself)")
        open_nodes.add(key)
        stack.append((node, True))
        stack.extend((c, False) for c in children if id(c) not in sizes)


def _children(node: Any) -> list[Any]:
    import yaml

    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


@functools.cache
def _loader_class() -> Any:
    import yaml

    class Loader(yaml.SafeLoader):  # type: ignore[misc]
        """``yaml.SafeLoader`` with xacro's unit tags read as strings with units, and a key given
        twice in one mapping refused (YAML would keep the last one silently)."""

        def construct_mapping(self, node: Any, deep: bool = False) -> dict[Any, Any]:
            seen: set[object] = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                if not isinstance(key, (str, int, float, bool)):
                    continue  # not a hashable scalar: the table's checks name it
                if key in seen:
                    raise yaml.constructor.ConstructorError(None, None, f"{key!r} is given twice", key_node.start_mark)
                seen.add(key)
            return dict(super().construct_mapping(node, deep=deep))

    def tagged(unit: str) -> Any:
        def construct(loader: Any, node: Any) -> str:
            text = str(loader.construct_scalar(node)).strip()
            return f"{text}{unit}"

        return construct

    for tag, unit in UNIT_TAGS.items():
        Loader.add_constructor(tag, tagged(unit))
    return Loader
