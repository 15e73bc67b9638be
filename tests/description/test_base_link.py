"""``--base LINK`` (``load(..., base=)``): the model is the subtree below LINK; the mobile base,
its planar joint, wheels and other branches are cut away. FK against plain Pinocchio on a subtree
cut with ElementTree in the test (``robot_fixtures.cut_subtree``)."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import numpy as np
import pytest
from robot_fixtures import cut_subtree, mobile_manipulator, plain_fk

import deltatol


@pytest.fixture
def mobile(tmp_path: Path) -> Path:
    path = tmp_path / "mobile.urdf"
    path.write_text(mobile_manipulator())
    return path


def test_a_planar_base_is_refused_uncut_and_loads_cut(mobile: Path) -> None:
    with pytest.raises(deltatol.ModelError, match="joint 'base_planar' is a planar joint"):
        deltatol.load(mobile, tool_frame="left_tool")
    robot = deltatol.load(mobile, base="base_link", tool_frame="left_tool")
    assert robot.actuated == ["torso_joint", "left_j1", "left_j2", "left_j3"]
    assert str(robot.model.frames[1].name) != "odom" and not robot.model.existFrame("odom")


@pytest.mark.parametrize(
    ("base", "tool"), [("torso_link", "left_tool"), ("base_link", "right_tool"), ("left_l1", "left_tool")]
)
def test_fk_of_a_cut_robot_is_plain_pinocchio_on_the_hand_cut_subtree(mobile: Path, base: str, tool: str) -> None:
    robot = deltatol.load(mobile, base=base, tool_frame=tool)
    reference = cut_subtree(mobile_manipulator(), base)
    rng = np.random.default_rng(7)
    for q in rng.uniform(-1.5, 1.5, (20, robot.n_actuated)):
        q = np.clip(q, robot.lower, robot.upper)
        expected = plain_fk(reference, tool, dict(zip(robot.actuated, q, strict=True)))
        assert np.abs(robot.fk(q) - expected).max() < 1e-12


def test_joint_origin_parameters_are_those_of_the_kept_joints(mobile: Path) -> None:
    description = deltatol.describe(mobile, base="torso_link")
    joints = {name.rpartition(".")[0] for name in description.defaults}
    assert joints == {
        "head_joint",
        *(f"{s}_{j}" for s in ("left", "right") for j in ("j1", "j2", "j3", "tool_joint", "jaw_joint")),
    }
    assert description.base == "torso_link"
    cut = description.cut()
    assert cut is not None and set(cut.joints) == {"base_planar", "wheel_l_joint", "wheel_r_joint", "torso_joint"}
    assert '<transmission name="t_torso_joint"' not in description.source_urdf()
    assert "t_left_j1" in description.source_urdf()


def test_an_as_built_origin_of_a_cut_robot_moves_its_tool(mobile: Path) -> None:
    robot = deltatol.load(mobile, base="torso_link", tool_frame="left_tool", **{"left_j2.x": "0.1001m"})
    reference = cut_subtree(
        mobile_manipulator().replace('xyz="0.1 0.01 0.03"', 'xyz="0.1001 0.01 0.03"', 1), "torso_link"
    )
    q = np.array([0.3, -0.4, 0.5])
    assert (
        np.abs(robot.fk(q) - plain_fk(reference, "left_tool", dict(zip(robot.actuated, q, strict=True)))).max() < 1e-12
    )
    with pytest.raises(deltatol.UnknownParameterError, match=r"unknown parameter 'torso_joint\.x'"):
        deltatol.load(mobile, base="torso_link", tool_frame="left_tool", **{"torso_joint.x": "0.05m"})


def test_an_unknown_base_link_is_refused_with_close_matches(mobile: Path) -> None:
    with pytest.raises(
        deltatol.ModelError, match=r"no link 'torso_lnk' to cut the model at \(--base\); close matches: torso_link"
    ):
        deltatol.load(mobile, base="torso_lnk")
    with pytest.raises(deltatol.ModelError, match=r"no link 'zzz'.*its links are odom, base_link"):
        deltatol.describe(mobile, base="zzz")


@pytest.mark.parametrize("bad", ["", "   ", 3, b"torso_link", "x" * 5000, "a\x00b", "\udcff"])
def test_a_base_that_is_no_name_is_refused_before_reading(mobile: Path, bad: object) -> None:
    with pytest.raises(deltatol.InvalidParameterError, match="'base'"):
        deltatol.load(mobile, base=bad)  # type: ignore[arg-type]


def test_a_cut_xacro_with_arguments_expands_then_cuts(tmp_path: Path) -> None:
    """A deltatol-authored xacro cut at a link: its parameters stay the arguments, and FK is plain
    Pinocchio on the hand-cut expansion with the argument changed."""
    text = mobile_manipulator().replace(
        '<robot name="mobile">',
        '<robot name="mobile" xmlns:xacro="http://www.ros.org/wiki/xacro">'
        '<xacro:arg name="upper" default="0.3"/><deltatol_parameter name="upper" kind="length"/>',
    )
    path = tmp_path / "mobile.urdf.xacro"
    path.write_text(text.replace('xyz="0.3 -0.02 0.01"', 'xyz="$(arg upper) -0.02 0.01"'))
    robot = deltatol.load(path, base="torso_link", tool_frame="right_tool", upper="0.32m")
    assert list(robot.description.defaults) == ["upper"]
    reference = cut_subtree(mobile_manipulator().replace('xyz="0.3 -0.02 0.01"', 'xyz="0.32 -0.02 0.01"'), "torso_link")
    q = np.array([0.2, 0.7, -0.9])
    assert (
        np.abs(robot.fk(q) - plain_fk(reference, "right_tool", dict(zip(robot.actuated, q, strict=True)))).max() < 1e-12
    )
    assert np.abs(robot.variant(upper="0.3m").fk(q) - robot.fk(q)).max() > 1e-3


def test_tiago_cut_at_its_torso_lift_link() -> None:
    """PAL's TIAGo from example-robot-data (nobody here wrote it): wheels, casters and the torso
    lift cut away below ``torso_lift_link``; FK is plain Pinocchio on the hand-cut subtree."""
    dist = importlib.metadata.distribution("example-robot-data")
    urdf = Path(
        str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots/tiago_description/robots/tiago.urdf"))
    )
    robot = deltatol.load(urdf, base="torso_lift_link", tool_frame="arm_tool_link")
    assert robot.actuated == [f"arm_{i}_joint" for i in range(1, 8)]
    cut = robot.description.cut()
    assert cut is not None and {"wheel_left_joint", "torso_lift_joint", "base_footprint_joint"} <= set(cut.joints)
    assert not any(name.startswith(("wheel_", "torso_lift_joint.")) for name in robot.description.defaults)
    reference = cut_subtree(urdf.read_text(), "torso_lift_link")
    rng = np.random.default_rng(2)
    for q in rng.uniform(robot.lower, robot.upper, (10, 7)):
        expected = plain_fk(reference, "arm_tool_link", dict(zip(robot.actuated, q, strict=True)))
        assert np.abs(robot.fk(q) - expected).max() < 1e-12
