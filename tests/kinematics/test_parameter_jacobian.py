"""Parameter Jacobians on Pinocchio against finite differences of as-built models and the closed form."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import TWO_LINK_URDF

import deltatol
from deltatol.kinematics import closed_form
from deltatol.kinematics.parameter_jacobian import ParameterJacobian


def fd_of_variants(robot: deltatol.Robot, names: list[str], q: np.ndarray, h: float) -> np.ndarray:
    cols = []
    for n in names:
        plus = robot.variant(**{n: robot.parameters[n] + h}).fk(q, check_limits=False)
        minus = robot.variant(**{n: robot.parameters[n] - h}).fk(q, check_limits=False)
        cols.append((plus - minus) / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "names", "q"),
    [
        (
            "delta_revolute",
            ["base_radius_2", "platform_radius_1", "upper_arm_3", "lower_arm_1a", "lower_arm_2b"],
            np.radians([15.0, 40.0, 60.0]),
        ),
        (
            "delta_prismatic",
            ["rail_radius_1", "platform_radius_3", "lower_arm_2", "lower_arm_3a"],
            np.array([0.2, 0.23, 0.18]),
        ),
        ("abb_irb2600", ["d1", "a2", "d6", "twist_2", "offset_3"], np.array([0.3, -1.0, 0.4, 0.5, 0.6, 0.7])),
    ],
)
def test_matches_finite_differences_of_as_built_models(name: str, names: list[str], q: np.ndarray) -> None:
    robot = deltatol.load(name)
    jac = ParameterJacobian(robot, names).at(robot.configurations(q)[0])[:3]
    fd = fd_of_variants(robot, names, q, 1e-6)
    assert np.abs(jac - fd).max() < 1e-7 * max(1.0, np.abs(fd).max())


@pytest.mark.parametrize("name", ["delta_revolute", "delta_prismatic"])
def test_matches_the_closed_form(name: str) -> None:
    robot = deltatol.load(name)
    geom = robot.closed_form()
    radius = "base_radius" if name == "delta_revolute" else "rail_radius"
    stems = (
        [radius, "platform_radius", "upper_arm", "lower_arm"]
        if name == "delta_revolute"
        else [radius, "platform_radius", "lower_arm"]
    )
    names = [f"{s}_{i}" for s in stems for i in (1, 2, 3)]
    pj = ParameterJacobian(robot, names)
    from helpers import standard_mode_poses

    q = standard_mode_poses(robot, 5, seed=2)
    ref = closed_form.parameter_columns(geom, names, closed_form.parameter_jacobian(geom, q))
    for qi, r in zip(robot.configurations(q), ref, strict=True):
        assert np.abs(pj.at(qi)[:3] - r).max() < 1e-8


def test_lengths_do_not_rotate_an_arm_and_enter_affinely() -> None:
    robot = deltatol.load("kuka_kr6")
    names = ["d1", "a1", "a2", "a3", "d4", "d6"]
    q = np.array([0.2, -0.5, 0.3, 1.0, -0.7, 2.0])
    jac = ParameterJacobian(robot, names).at(robot.configurations(q)[0])
    assert np.abs(jac[3:]).max() < 1e-9  # orientation untouched by lengths
    assert np.allclose(np.linalg.norm(jac[:3], axis=0), 1.0, atol=1e-9)  # unit translation axes
    big = robot.variant(d4=robot.parameters["d4"] + 1e-3)
    assert np.allclose(big.fk(q) - robot.fk(q), 1e-3 * jac[:3, 4], atol=1e-12)


def test_a_users_urdf_joint_origins_are_tolerance_parameters(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A plain URDF (a planar 2-link arm): joint-origin parameters, their Jacobian and worst corner."""
    from deltatol.analysis.corners.zonotope import worst_corner
    from deltatol.tolerance.spec import ToleranceSpec

    path = tmp_path / "arm.urdf"
    path.write_text(TWO_LINK_URDF)
    robot = deltatol.load(path)
    names = ["j2.x", "j2.y", "j1.yaw"]
    q = np.array([0.3, 0.2])
    jac = ParameterJacobian(robot, names).at(robot.configurations(q)[0])[:3]
    # closed form: p = R(q1 + yaw) (x, y): dp/dx = (cos, sin), dp/dy = (-sin, cos), dp/dyaw = (-y', x')
    c, s = np.cos(0.3), np.sin(0.3)
    assert np.allclose(jac[:2, 0], [c, s], atol=1e-9) and np.allclose(jac[:2, 1], [-s, c], atol=1e-9)
    assert np.allclose(jac[:2, 2], [-0.5 * s, 0.5 * c], atol=1e-8)
    spec = ToleranceSpec.symmetric({"j2.x": 1e-4, "j2.y": 1e-4, "j1.yaw": 1e-4}).check(
        robot.description, robot.parameters
    )
    _, worst = worst_corner(jac[None], spec.centre, spec.half_width)
    # x and y errors are orthogonal; yaw moves the tip 0.5 * 1e-4 along y': |(1e-4, 1.5e-4)|
    assert worst[0, 0] == pytest.approx(np.hypot(1e-4, 1.5e-4), rel=1e-6)


_OBLIQUE_HAND = """<robot name="oblique_hand">
  <link name="base_link"/><link name="arm"/><link name="hand"/><link name="tcp"/>
  <link name="left"/><link name="right"/>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="arm"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="flange" type="fixed"><parent link="arm"/><child link="hand"/>
    <origin xyz="0.4 0 0.1" rpy="0.3 0 -0.7853981633974483"/></joint>
  <joint name="hand_tcp" type="fixed"><parent link="hand"/><child link="tcp"/>
    <origin xyz="0 0 0.1034" rpy="0 0 -0.7853981633974483"/></joint>
  <joint name="finger_left" type="prismatic"><parent link="hand"/><child link="left"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
  <joint name="finger_right" type="prismatic"><parent link="hand"/><child link="right"/>
    <origin xyz="0 0 0.0584" rpy="0 0 3.141592653589793"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
</robot>
"""


def test_fingers_of_an_oblique_hand_cannot_move_the_tool(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Frames at -45 deg (Franka's hand): rounding in log3(R R^T) of an unmoved placement is no rate,
    so every finger origin is off the tool's chain (by construction: the fingers are leaves) and
    the chain's origins are not."""
    path = tmp_path / "oblique_hand.urdf"
    path.write_text(_OBLIQUE_HAND)
    robot = deltatol.load(path, tool_frame="tcp", lock={"finger_left": 0.0, "finger_right": 0.0})
    off = set(ParameterJacobian(robot).off_chain())
    axes = ("x", "y", "z", "roll", "pitch", "yaw")
    fingers = {f"{j}.{a}" for j in ("finger_left", "finger_right") for a in axes}
    chain = {f"{j}.{a}" for j in ("j1", "flange", "hand_tcp") for a in axes}
    assert fingers <= off
    assert not (chain & off)
