"""Edges the hostile catalogue's ROS cases found (tests/hostile/cases/c_ros.py): each refused with
the value as the user gave it."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers import TWO_LINK_URDF

import deltatol
from deltatol.cli import main
from deltatol.errors import DeltatolError, InvalidParameterError, ModelError

_PREFIXED = """<?xml version="1.0"?>
<robot name="prefixed" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="prefix" default=""/>
  <link name="$(arg prefix)base_link"/><link name="$(arg prefix)tool0"/>
  <joint name="$(arg prefix)j1" type="revolute"><parent link="$(arg prefix)base_link"/>
    <child link="$(arg prefix)tool0"/><origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>
"""


def test_an_argument_that_makes_no_xml_is_a_model_error(tmp_path: Path) -> None:
    path = tmp_path / "prefixed.urdf.xacro"
    path.write_text(_PREFIXED)
    assert deltatol.load(path, xacro_args={"prefix": "left_"}).actuated == ["left_j1"]
    with pytest.raises(ModelError, match="not well-formed XML") as caught:
        deltatol.load(path, xacro_args={"prefix": "a\x01b"})
    assert "prefix" in str(caught.value)


def test_a_tool_frame_above_the_base_is_named(tmp_path: Path) -> None:
    path = tmp_path / "two_link.urdf"
    path.write_text(TWO_LINK_URDF)
    with pytest.raises(InvalidParameterError, match=r"'base_link'.*not below the base link 'l1'"):
        deltatol.load(path, base="l1", tool_frame="base_link")
    assert deltatol.load(path, base="l1", tool_frame="tool0").actuated == ["j2"]


def test_a_package_robot_with_no_package_name_names_what_was_given() -> None:
    with pytest.raises(DeltatolError, match=r"package:///etc/passwd.*not a ROS package name"):
        deltatol.load("package:///etc/passwd")


@pytest.mark.parametrize("option", ["--base", "--tool", "--group", "--srdf"])
def test_an_empty_name_on_the_command_line_names_the_option(
    tmp_path: Path, option: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "two_link.urdf"
    path.write_text(TWO_LINK_URDF)
    pair = {"--group": ["--srdf", "x.srdf"], "--srdf": ["--group", "arm"]}.get(option, [])
    assert main(["info", str(path), option, "", *pair]) == 2
    assert f"'{option}'" in capsys.readouterr().err
