"""MoveIt joint-limits files read safely: what bounds, what is ignored, what is refused."""

from __future__ import annotations

from pathlib import Path

import pytest

from deltatol.errors import DeltatolError, DeltatolWarning
from deltatol.io.joint_limits import (
    MAX_JOINT_LIMITS_BYTES,
    JointLimitsError,
    PositionLimits,
    joint_limits,
    read_joint_limits,
)
from deltatol.io.user_files import InputFileError

#: in the style of moveit_resources' panda_moveit_config (ROS 2 nests it under robot_description_planning)
PANDA = """# joint_limits.yaml allows the dynamics properties specified in the URDF to be overwritten
robot_description_planning:
  joint_limits:
    panda_joint1:
      has_position_limits: true
      min_position: -2.8973
      max_position: 2.8973
      has_velocity_limits: true
      max_velocity: 2.1750
      has_acceleration_limits: true
      max_acceleration: 3.75
      has_jerk_limits: true
      max_jerk: 500.0
    panda_joint4:
      has_position_limits: true
      min_position: "-150deg"
      max_position: -0.0698
    panda_finger_joint1:
      has_velocity_limits: true
      max_velocity: 0.1
"""

#: as Universal Robots' ur_description config/ur5e/joint_limits.yaml writes its angles: xacro's unit tags
UR = """joint_limits:
  shoulder_pan_joint:
    has_position_limits: true
    min_position: !degrees -360.0
    max_position: !degrees  360.0
    has_velocity_limits: true
    max_velocity: !degrees  180.0
    has_effort_limits: true
    max_effort: 150.0
  elbow_joint:
    has_position_limits: true
    min_position: !degrees -180.0
    max_position: !radians 3.14159
"""


def _write(tmp_path: Path, text: str, name: str = "joint_limits.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_moveit_panda_file(tmp_path: Path) -> None:
    limits = read_joint_limits(_write(tmp_path, PANDA))
    assert limits.listed == ("panda_joint1", "panda_joint4", "panda_finger_joint1")
    assert dict(limits.bounded) == {
        "panda_joint1": PositionLimits(-2.8973, 2.8973),
        "panda_joint4": PositionLimits("-150deg", -0.0698),
    }


def test_unit_tags_are_read_as_units_not_evaluated(tmp_path: Path) -> None:
    limits = read_joint_limits(_write(tmp_path, UR))
    assert limits.bounded["shoulder_pan_joint"] == PositionLimits("-360.0deg", "360.0deg")
    assert limits.bounded["elbow_joint"] == PositionLimits("-180.0deg", "3.14159rad")
    # an expression behind a tag is text, never run: it fails later as a quantity, not here
    odd = read_joint_limits(
        _write(tmp_path, "joint_limits: {j: {has_position_limits: true, max_position: !degrees __import__}}")
    )
    assert odd.bounded["j"].upper == "__import__deg"


def test_a_mapping_as_yaml_reads_it() -> None:
    table = {"j1": {"has_position_limits": True, "min_position": -1, "max_position": 1.5}}
    assert joint_limits({"joint_limits": table}).bounded["j1"] == PositionLimits(-1.0, 1.5)
    assert joint_limits(table).bounded["j1"] == PositionLimits(-1.0, 1.5)


def test_only_has_position_limits_true_bounds(tmp_path: Path) -> None:
    text = (
        "joint_limits:\n"
        "  a: {has_position_limits: false, min_position: -1, max_position: 1}\n"
        "  b: {min_position: -1}\n"
        "  c: {has_position_limits: true}\n"
        "  d: {has_position_limits: true, max_position: 0.5, max_velocity: 3, has_velocity_limits: true}\n"
    )
    with pytest.warns(DeltatolWarning, match=r"a, b: min_position/max_position without has_position_limits"):
        limits = read_joint_limits(_write(tmp_path, text))
    assert dict(limits.bounded) == {"d": PositionLimits(None, 0.5)}
    with pytest.warns(DeltatolWarning, match=r"keys MoveIt does not know, ignored: e.min_positon"):
        read_joint_limits(_write(tmp_path, "joint_limits: {e: {has_position_limits: true, min_positon: 1}}"))


BOMB = "\n".join(
    [
        'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]',
        *(f"{x}: &{x} [{', '.join([f'*{p}'] * 9)}]" for p, x in zip("abcdefg", "bcdefgh", strict=False)),
        "joint_limits: {j: {has_position_limits: true, min_position: *h}}",
    ]
)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (BOMB, "aliases expand to more than 100,000 YAML nodes"),
        ("joint_limits: &a {j: *a}\n", "recursive alias"),
        ("", "empty"),
        ("- 1\n- 2\n", "a mapping joint_limits"),
        ("other: 1\n", "no joint_limits table"),
        ("joint_limits: [1, 2]\n", "joint_limits: a mapping JOINT"),
        ("joint_limits: {j: 3}\n", "joint_limits.j: a mapping of limits"),
        ("joint_limits: {j: {has_position_limits: 'yes', min_position: 0}}\n", "true or false"),
        ("joint_limits: {j: {has_position_limits: true, min_position: [1]}}\n", "min_position: a number"),
        ("joint_limits: {j: {has_position_limits: true, min_position: true}}\n", "min_position: a number"),
        ("joint_limits: {j: {has_position_limits: true, max_position: .nan}}\n", "not a finite number"),
        (
            "joint_limits: {j: {has_position_limits: true, min_position: 2, max_position: 1}}\n",
            "2.0 > max_position 1.0",
        ),
        ("joint_limits:\n  j: {}\n  j: {}\n", "'j' is given twice"),
        ("joint_limits: !!python/object/apply:os.system ['echo no']\n", "not a YAML file MoveIt reads"),
        ("joint_limits: {j: [\n", "not a YAML file MoveIt reads"),
    ],
)
def test_unusable_files_are_refused(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(JointLimitsError, match=match):
        read_joint_limits(_write(tmp_path, text))


def test_files_that_are_not_regular_or_too_big_are_refused_before_reading(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="a folder"):
        read_joint_limits(tmp_path)
    big = tmp_path / "big.yaml"
    with big.open("wb") as handle:
        handle.truncate(MAX_JOINT_LIMITS_BYTES + 1)  # sparse: refused from its size
    with pytest.raises(InputFileError, match=r"more than the 1\.0 MiB"):
        read_joint_limits(big)
    with pytest.raises(InputFileError, match="cannot open"):
        read_joint_limits(tmp_path / "missing.yaml")
    assert issubclass(JointLimitsError, DeltatolError)
