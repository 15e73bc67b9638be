"""Reading descriptions: joints, transmissions, xacro namespaces, joint types, tool frames."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import TWO_LINK_URDF

import deltatol
from deltatol.cli import main
from deltatol.description.models import XACRO_NAMESPACES
from deltatol.studies import papers


def test_bundled_delta_written_out_keeps_its_motor_origins(tmp_path: Path) -> None:
    """The expanded Delta has <transmission> blocks naming the motors: read back as a plain
    URDF, the motors keep their origins (base radius 0.205 m) and the FK is the bundled one's."""
    delta = deltatol.load("delta_revolute")
    path = tmp_path / "delta.urdf"
    path.write_text(delta.urdf)
    again = deltatol.load(path)
    base_radius = papers.DELTA_GEOMETRY_MM["base_radius"] * 1e-3
    assert again.parameters["motor_1.x"] == pytest.approx(base_radius, abs=1e-12)
    assert again.actuated == ["motor_1", "motor_2", "motor_3"]
    q = np.radians([10.0, 30.0, 50.0])
    assert np.allclose(again.fk(q), delta.fk(q), atol=1e-12)
    # a variant moves motor 1 outwards, as the bundled model's base_radius_1 would
    moved = again.variant(**{"motor_1.x": 0.206})
    assert moved.parameters["motor_1.x"] == 0.206
    assert np.allclose(moved.fk(q), deltatol.load("delta_revolute", base_radius_1=0.206).fk(q), atol=1e-9)


def test_transmission_joints_are_not_joints(tmp_path: Path) -> None:
    """<joint> inside <transmission>, <ros2_control> and <gazebo> only name joints."""
    extra = """<transmission name="t1"><type>x</type><joint name="j2"><hardwareInterface>h</hardwareInterface></joint>
      <actuator name="m"/></transmission>
      <ros2_control name="rc" type="system"><joint name="j2"><command_interface name="position"/></joint></ros2_control>
      <gazebo reference="j2"><joint name="j2"/></gazebo></robot>"""
    path = tmp_path / "arm.urdf"
    path.write_text(TWO_LINK_URDF.replace("</robot>", extra))
    desc = deltatol.describe(path)
    assert desc.defaults["j2.x"] == 0.5
    assert sorted({k.split(".")[0] for k in desc.defaults}) == ["j1", "j2"]
    robot = deltatol.load(path, **{"j2.x": 0.5001})
    assert np.allclose(robot.fk([0.0, 0.0]), [0.5001, 0.0, 0.0], atol=1e-15)


_XACRO = """<?xml version="1.0"?>
<robot name="arm" xmlns:xacro="{ns}">
  <xacro:arg name="length" default="0.4"/>
  <deltatol_parameter name="length" kind="length"/>
  <xacro:property name="l" value="$(arg length)"/>
  <link name="base_link"/><link name="tool0"/>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="tool0"/>
    <origin xyz="${{l}} 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="0" velocity="1"/></joint>
</robot>"""


@pytest.mark.parametrize("ns", XACRO_NAMESPACES)
def test_xacro_arguments_in_every_namespace_spelling(ns: str, tmp_path: Path) -> None:
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(_XACRO.format(ns=ns))
    assert deltatol.describe(path).defaults == {"length": 0.4}
    assert np.allclose(deltatol.load(path, length=0.5).fk([0.0]), [0.5, 0.0, 0.0], atol=1e-15)


def test_xacro_without_arguments_exposes_joint_origins(tmp_path: Path) -> None:
    """ROS-Industrial xacros take no arguments: their parameters are the expanded joint origins."""
    path = tmp_path / "arm.xacro"
    text = _XACRO.format(ns=XACRO_NAMESPACES[1]).replace('<xacro:arg name="length" default="0.4"/>', "")
    path.write_text(text.replace("$(arg length)", "0.3"))
    desc = deltatol.describe(path)
    assert desc.origins and desc.defaults["j1.x"] == 0.3
    assert np.allclose(deltatol.load(path, **{"j1.x": 0.31}).fk([0.0]), [0.31, 0.0, 0.0], atol=1e-15)


def test_continuous_joint_is_an_unbounded_revolute_joint(tmp_path: Path) -> None:
    path = tmp_path / "wheel.urdf"
    path.write_text(TWO_LINK_URDF.replace('type="revolute"', 'type="continuous"', 1))
    robot = deltatol.load(path)
    assert robot.continuous == ("j1",)
    q = np.array([4.0, 0.5])  # beyond +-pi on the continuous joint
    expected = 0.5 * np.array([math.cos(4.0), math.sin(4.0), 0.0])
    assert np.allclose(robot.fk(q), expected, atol=1e-12)
    # plain Pinocchio's continuous joint (cos, sin) agrees
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.array([math.cos(4.0), math.sin(4.0), 0.5]))
    assert np.allclose(robot.fk(q), data.oMf[model.getFrameId("tool0", pin.BODY)].translation, atol=1e-12)


@pytest.mark.parametrize("kind", ["floating", "planar"])
def test_floating_and_planar_joints_are_refused(kind: str, tmp_path: Path) -> None:
    path = tmp_path / "base.urdf"
    path.write_text(TWO_LINK_URDF.replace('type="revolute"', f'type="{kind}"', 1))
    with pytest.raises(deltatol.ModelError, match=f"joint 'j1' is a {kind}"):
        deltatol.load(path)


def test_tool_frame_named_by_a_joint_and_a_link(tmp_path: Path) -> None:
    """A link named like a joint: the tool frame is the link (no raw Pinocchio ValueError)."""
    path = tmp_path / "arm.urdf"
    path.write_text(TWO_LINK_URDF.replace('link name="l1"', 'link name="j1"').replace('link="l1"', 'link="j1"'))
    robot = deltatol.load(path, tool_frame="j1")
    assert robot.actuated == ["j1"] and np.allclose(robot.fk([0.3]), 0.0)
    with pytest.raises(deltatol.ToolFrameError, match=r"unknown tool frame 'tip'; candidates, end links first: tool0"):
        deltatol.load(path, tool_frame="tip")


def test_every_command_takes_tool_and_lock(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "arm.urdf"
    path.write_text(TWO_LINK_URDF)
    assert main(["info", str(path), "--tool", "l1"]) == 0
    out = capsys.readouterr().out
    assert "tool frame: l1" in out and "actuated joints: j1\n" in out
    assert main(["info", str(path), "--lock", "j2=10deg"]) == 0
    out = capsys.readouterr().out
    assert "locked joints: j2" in out and "actuated joints: j1\n" in out
    assert main(["info", str(path), "--tool", "nowhere"]) == 2
    assert "unknown tool frame 'nowhere'" in capsys.readouterr().err
    assert main(["variants", str(path), "--tool", "l1", "--tol", "j1.x=0.1mm", "--out", str(tmp_path / "v")]) == 0
    assert main(["info", str(path), "--lock", "j9=0"]) == 2
    assert "cannot lock 'j9': not a movable joint; movable joints are j1, j2" in capsys.readouterr().err


def test_lock_values_take_the_joints_unit(tmp_path: Path) -> None:
    path = tmp_path / "arm.urdf"
    path.write_text(TWO_LINK_URDF)
    locked = deltatol.load(path, lock={"j2": "90deg"})
    assert np.allclose(locked.fk([0.0]), [0.5, 0.0, 0.0], atol=1e-12)  # the tool sits on j2's axis
    assert np.allclose(deltatol.load(path, tool_frame="tool0", lock={"j1": "90deg"}).fk([0.0]), [0.0, 0.5, 0.0])
    with pytest.raises(deltatol.UnitError, match=r"'j2'.*'10mm'"):
        deltatol.load(path, lock={"j2": "10mm"})


def test_find_pkg_in_a_xacro_without_ros(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``$(find pkg)`` resolves through --package-path and ROS_PACKAGE_PATH; an unknown
    package is a clear error naming it and the folders searched."""
    pkg = tmp_path / "ws" / "my_arm_support"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "package.xml").write_text("<package><name>my_arm_support</name></package>")
    ns = XACRO_NAMESPACES[2]
    (pkg / "urdf" / "macro.xacro").write_text(
        f'<robot xmlns:xacro="{ns}"><xacro:macro name="arm">'
        '<link name="base_link"/><link name="tool0"/>'
        '<joint name="j1" type="revolute"><parent link="base_link"/><child link="tool0"/>'
        '<origin xyz="0.25 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="0" velocity="1"/></joint>'
        "</xacro:macro></robot>"
    )
    top = tmp_path / "arm.xacro"
    top.write_text(
        f'<robot name="arm" xmlns:xacro="{ns}"><xacro:include filename="$(find my_arm_support)/urdf/macro.xacro"/>'
        "<xacro:arm/></robot>"
    )
    robot = deltatol.load(top, package_paths=[tmp_path / "ws"])
    assert robot.parameters["j1.x"] == 0.25 and np.allclose(robot.fk([0.0]), [0.25, 0, 0])
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ws"))
    assert deltatol.describe(top).defaults["j1.x"] == 0.25
    monkeypatch.delenv("ROS_PACKAGE_PATH")
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    with pytest.raises(deltatol.DeltatolError, match="my_arm_support"):
        deltatol.describe(top)
    assert main(["info", str(top), "--package-path", str(tmp_path / "ws")]) == 0
