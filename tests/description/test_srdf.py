"""``--srdf FILE --group NAME`` (``load(..., srdf=, group=)``): a MoveIt planning group chooses the
arm. Hand-written SRDFs on ``robot_fixtures.mobile_manipulator``, and the SRDFs example-robot-data
ships for descriptions nobody here wrote (Panda, Talos); FK against plain Pinocchio on a subtree
cut with ElementTree in the test, locked joints set by hand."""

from __future__ import annotations

import importlib.metadata
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
from robot_fixtures import cut_subtree, mobile_manipulator, plain_fk

import deltatol

SRDF = """<?xml version="1.0"?>
<robot name="mobile">
  <group name="left_arm"><chain base_link="torso_link" tip_link="left_tool"/></group>
  <group name="right_joints"><joint name="right_j1"/><joint name="right_j3"/><joint name="right_j2"/></group>
  <group name="right_links"><link name="right_l1"/><link name="right_l2"/><link name="right_l3"/></group>
  <group name="left_upper"><joint name="left_j1"/><joint name="left_j2"/></group>
  <group name="left_wrist"><joint name="left_j3"/><joint name="left_tool_joint"/></group>
  <group name="left_by_parts"><group name="left_upper"/><group name="left_wrist"/></group>
  <group name="loop_a"><group name="loop_b"/></group><group name="loop_b"><group name="loop_a"/></group>
  <group name="two_arms"><chain base_link="torso_link" tip_link="left_tool"/>
    <chain base_link="torso_link" tip_link="right_tool"/></group>
  <group name="branches"><joint name="left_j1"/><joint name="right_j1"/></group>
  <group name="ghost"><joint name="no_such_joint"/></group>
  <group name="dangling"><group name="missing"/></group>
  <group name="empty"/>
  <group name="body_chain"><chain base_link="base_link" tip_link="left_tool"/></group>
  <group_state name="home" group="left_arm"><joint name="left_j1" value="0"/></group_state>
</robot>
"""


@pytest.fixture
def files(tmp_path: Path) -> tuple[Path, Path]:
    urdf, srdf = tmp_path / "mobile.urdf", tmp_path / "mobile.srdf"
    urdf.write_text(mobile_manipulator())
    srdf.write_text(SRDF)
    return urdf, srdf


def _check_fk(robot: deltatol.Robot, base: str, tool: str, held: dict[str, float], seed: int = 3) -> None:
    reference = cut_subtree(mobile_manipulator(), base)
    rng = np.random.default_rng(seed)
    for q in rng.uniform(-1.5, 1.5, (10, robot.n_actuated)):
        expected = plain_fk(reference, tool, {**held, **dict(zip(robot.actuated, q, strict=True))})
        assert np.abs(robot.fk(q) - expected).max() < 1e-12


def test_a_chain_group_gives_base_tool_and_joints(files: tuple[Path, Path]) -> None:
    urdf, srdf = files
    robot = deltatol.load(urdf, srdf=srdf, group="left_arm")
    assert robot.tool_name == "left_tool" and robot.description.base == "torso_link"
    assert robot.actuated == ["left_j1", "left_j2", "left_j3"] and robot.lock == {}
    _check_fk(robot, "torso_link", "left_tool", {})


@pytest.mark.parametrize("group", ["right_joints", "right_links"])
def test_a_group_of_joints_or_links_is_its_chain(files: tuple[Path, Path], group: str) -> None:
    """Joints listed out of order, or the links they carry: the base is the first joint's parent
    link, the tool the last joint's child link."""
    urdf, srdf = files
    robot = deltatol.load(urdf, srdf=srdf, group=group)
    assert robot.description.base == "torso_link" and robot.tool_name == "right_l3"
    assert robot.actuated == ["right_j1", "right_j2", "right_j3"]
    _check_fk(robot, "torso_link", "right_l3", {})


def test_subgroups_are_followed(files: tuple[Path, Path]) -> None:
    urdf, srdf = files
    robot = deltatol.load(urdf, srdf=srdf, group="left_by_parts")
    assert robot.tool_name == "left_tool" and robot.actuated == ["left_j1", "left_j2", "left_j3"]


def test_joints_on_the_chain_outside_the_group_are_locked_with_a_warning(files: tuple[Path, Path]) -> None:
    """The group ``body_chain`` runs from the mobile base: the torso's prismatic joint is in the
    chain. A joint group leaving out left_j2: it is locked at 0 (inside its limits) and named."""
    urdf, srdf = files
    text = SRDF.replace(
        '<group name="empty"/>', '<group name="gapped"><joint name="left_j1"/><joint name="left_j3"/></group>'
    )
    srdf.write_text(text)
    with pytest.warns(deltatol.DeltatolWarning, match=r"group 'gapped'.*locked at 0.*: left_j2; give --lock"):
        robot = deltatol.load(urdf, srdf=srdf, group="gapped")
    assert robot.lock == {"left_j2": 0.0} and robot.actuated == ["left_j1", "left_j3"]
    _check_fk(robot, "torso_link", "left_l3", {"left_j2": 0.0})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a joint --lock gives is not warned about
        held = deltatol.load(urdf, srdf=srdf, group="gapped", lock={"left_j2": "20deg"})
    assert held.lock == {"left_j2": "20deg"}
    _check_fk(held, "torso_link", "left_l3", {"left_j2": np.radians(20.0)})


def test_a_locked_joint_is_clipped_into_its_limits(files: tuple[Path, Path]) -> None:
    urdf, srdf = files
    urdf.write_text(
        mobile_manipulator()
        .replace('<joint name="left_j2" type="revolute">', '<joint name="left_j2" type="revolute" >', 1)
        .replace(
            'rpy="-1.5707963 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2"',
            'rpy="-1.5707963 0 0"/><axis xyz="0 0 1"/><limit lower="0.5" upper="2"',
            1,
        )
    )
    srdf.write_text(
        SRDF.replace(
            '<group name="empty"/>', '<group name="gapped"><joint name="left_j1"/><joint name="left_j3"/></group>'
        )
    )
    with pytest.warns(deltatol.DeltatolWarning, match="left_j2"):
        robot = deltatol.load(urdf, srdf=srdf, group="gapped")
    assert robot.lock == {"left_j2": 0.5}


def test_an_explicit_tool_must_be_on_the_chain(files: tuple[Path, Path]) -> None:
    urdf, srdf = files
    robot = deltatol.load(urdf, srdf=srdf, group="left_arm", tool_frame="left_l3")
    assert robot.tool_name == "left_l3" and robot.actuated == ["left_j1", "left_j2", "left_j3"]
    with pytest.raises(
        deltatol.InvalidParameterError,
        match=r"'right_tool'.*not a link on the chain of group 'left_arm' from 'torso_link' to 'left_tool'",
    ):
        deltatol.load(urdf, srdf=srdf, group="left_arm", tool_frame="right_tool")


@pytest.mark.parametrize(
    ("group", "message"),
    [
        ("left_armm", r"no group 'left_armm' \(close: left_arm, .*\); its groups are body_chain, branches, dangling"),
        ("two_arms", "holds 2 chains; deltatol takes one chain"),
        ("branches", "joints of group 'branches' do not form one chain: (left|right)_j1 not on the chain"),
        ("ghost", "names joint 'no_such_joint', which the URDF does not have"),
        ("dangling", "refers to group 'missing', which the file does not have"),
        ("empty", "names no chain, joint or link"),
        ("loop_a", "names no chain, joint or link"),
    ],
)
def test_groups_deltatol_cannot_use_are_refused(files: tuple[Path, Path], group: str, message: str) -> None:
    urdf, srdf = files
    with pytest.raises(deltatol.ModelError, match=message):
        deltatol.load(urdf, srdf=srdf, group=group)


def test_srdf_and_group_go_together_and_base_must_agree(files: tuple[Path, Path]) -> None:
    urdf, srdf = files
    with pytest.raises(deltatol.InvalidParameterError, match="give group too"):
        deltatol.load(urdf, srdf=srdf)
    with pytest.raises(deltatol.InvalidParameterError, match="give srdf too"):
        deltatol.load(urdf, group="left_arm")
    with pytest.raises(deltatol.InvalidParameterError, match="has its base at link 'torso_link'"):
        deltatol.load(urdf, srdf=srdf, group="left_arm", base="base_link")
    assert deltatol.load(urdf, srdf=srdf, group="left_arm", base="torso_link").tool_name == "left_tool"


def test_an_srdf_is_read_as_untrusted_input(files: tuple[Path, Path], tmp_path: Path) -> None:
    urdf, srdf = files
    srdf.write_text('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY e "x">]><robot name="m">&e;</robot>')
    with pytest.raises(deltatol.ModelError, match="entit"):
        deltatol.load(urdf, srdf=srdf, group="left_arm")
    fifo = tmp_path / "pipe.srdf"
    os.mkfifo(fifo)
    with pytest.raises(deltatol.DeltatolError, match=r"pipe\.srdf"):
        deltatol.load(urdf, srdf=fifo, group="left_arm")
    srdf.write_bytes(b"\xff\xfe\x00junk" * 10)
    with pytest.raises(deltatol.DeltatolError, match=r"mobile\.srdf"):
        deltatol.load(urdf, srdf=srdf, group="left_arm")
    srdf.write_text("<launch/>")
    with pytest.raises(deltatol.ModelError, match=r"not an SRDF file \(its root element is <launch>"):
        deltatol.load(urdf, srdf=srdf, group="left_arm")
    with pytest.raises(deltatol.DeltatolError, match=r"no_such\.srdf"):
        deltatol.load(urdf, srdf=tmp_path / "no_such.srdf", group="left_arm")
    for bad in ("", 3, b"x.srdf"):
        with pytest.raises(deltatol.InvalidParameterError, match="srdf"):
            deltatol.load(urdf, srdf=bad, group="left_arm")  # type: ignore[arg-type]


# --------------------------------------------------------------- descriptions nobody here wrote
def _erd() -> Path:
    dist = importlib.metadata.distribution("example-robot-data")
    return Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))


def test_the_panda_arm_group_of_its_own_srdf() -> None:
    share = _erd()
    urdf = share / "panda_description/urdf/panda.urdf"
    robot = deltatol.load(urdf, srdf=share / "panda_description/srdf/panda.srdf", group="arm")
    names = [f"panda_joint{i}" for i in range(1, 8)]
    assert robot.actuated == names and robot.description.base == "panda_link0" and robot.tool_name == "panda_link7"
    text = cut_subtree(urdf.read_text(), "panda_link0")
    rng = np.random.default_rng(11)
    for q in rng.uniform(robot.lower, robot.upper, (10, 7)):
        assert np.abs(robot.fk(q) - plain_fk(text, "panda_link7", dict(zip(names, q, strict=True)))).max() < 1e-12


def test_the_talos_right_arm_group_of_its_own_srdf() -> None:
    """A humanoid: the right arm's chain starts at the torso; legs, the other arm and the head go."""
    share = _erd()
    urdf = share / "talos_data/robots/talos_reduced.urdf"
    robot = deltatol.load(urdf, srdf=share / "talos_data/srdf/talos.srdf", group="r_arm")
    assert robot.description.base == "torso_2_link" and robot.tool_name == "wrist_right_ft_tool_link"
    assert robot.actuated == [f"arm_right_{i}_joint" for i in range(1, 8)]
    cut = robot.description.cut()
    assert cut is not None and "leg_left_1_joint" in cut.joints and "torso_1_joint" in cut.joints
    text = cut_subtree(urdf.read_text(), "torso_2_link")
    rng = np.random.default_rng(5)
    for q in rng.uniform(robot.lower, robot.upper, (10, 7)):
        expected = plain_fk(text, "wrist_right_ft_tool_link", dict(zip(robot.actuated, q, strict=True)))
        assert np.abs(robot.fk(q) - expected).max() < 1e-12


def test_xacro_arguments_and_a_group_together(tmp_path: Path) -> None:
    """A third-party xacro of the mobile manipulator (its one numeric argument a setting), expanded
    with an argument, cut by a group: FK is plain Pinocchio on the hand-cut URDF written with that
    value; the parameters are the kept joints' origins."""
    text = mobile_manipulator().replace(
        '<robot name="mobile">',
        '<robot name="mobile" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:arg name="upper" default="0.3"/>',
    )
    path = tmp_path / "mobile.urdf.xacro"
    path.write_text(text.replace('xyz="0.3 -0.02 0.01"', 'xyz="$(arg upper) -0.02 0.01"'))
    srdf = tmp_path / "mobile.srdf"
    srdf.write_text(SRDF)
    robot = deltatol.load(path, xacro_args={"upper": "0.35"}, srdf=srdf, group="left_arm")
    assert robot.description.origins and robot.description.defaults["left_j3.x"] == 0.35
    assert "torso_joint.x" not in robot.description.defaults and robot.description.settings == ("upper",)
    reference = cut_subtree(mobile_manipulator().replace('xyz="0.3 -0.02 0.01"', 'xyz="0.35 -0.02 0.01"'), "torso_link")
    rng = np.random.default_rng(9)
    for q in rng.uniform(-1.5, 1.5, (10, 3)):
        expected = plain_fk(reference, "left_tool", dict(zip(robot.actuated, q, strict=True)))
        assert np.abs(robot.fk(q) - expected).max() < 1e-12
    with pytest.raises(deltatol.InvalidParameterError, match="'upper' is an argument of the xacro"):
        robot.variant(upper="0.4m")
