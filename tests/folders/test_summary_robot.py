"""summary.json says how the robot was chosen from its description (xacro arguments, base link,
locked joints, package folders), so that a result folder names the robot it is of."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import deltatol
from deltatol.folders.analysis import summary

_ARM = """<?xml version="1.0"?>
<robot name="cart_arm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="prefix" default=""/>
  <link name="world"/><link name="$(arg prefix)cart"/><link name="$(arg prefix)l1"/><link name="$(arg prefix)tool0"/>
  <joint name="$(arg prefix)rail" type="prismatic"><parent link="world"/><child link="$(arg prefix)cart"/>
    <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="$(arg prefix)j1" type="revolute"><parent link="$(arg prefix)cart"/><child link="$(arg prefix)l1"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="$(arg prefix)j2" type="revolute"><parent link="$(arg prefix)l1"/><child link="$(arg prefix)tool0"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>
"""


def test_summary_names_the_arguments_and_the_base(tmp_path: Path) -> None:
    path = tmp_path / "cart_arm.urdf.xacro"
    path.write_text(_ARM)
    robot = deltatol.load(path, xacro_args={"prefix": "left_"}, base="left_cart", package_paths=[tmp_path])
    assert robot.actuated == ["left_j1", "left_j2"]  # the rail is cut away with the world
    spec = deltatol.ToleranceSpec.parse(["left_j2.x=30um"], robot.description, typed=True)
    result = deltatol.analyze(robot, spec, np.array([[0.1, 0.2], [0.5, -0.3]]))
    data = json.loads(json.dumps(summary(result)))
    assert data["xacro_args"] == {"prefix": "left_"}
    assert data["base_link"] == "left_cart"
    assert data["package_paths"] == [str(tmp_path.resolve())]
    assert data["locked_joints"] == {}
    assert abs(data["worst_error_um"] - 30.0) < 1e-6  # a radial 30 um on the last link moves the tool 30 um
