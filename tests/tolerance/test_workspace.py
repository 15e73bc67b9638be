"""Workspaces: joint grids, Cartesian grids solved by IK, pose files; failed poses kept with reasons."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.tolerance import workspace
from deltatol.tolerance.workspace import (
    WorkspaceError,
    cartesian_grid,
    from_csv,
    joint_grid,
    parse_workspace,
    serpentine,
)


def test_joint_grid_default_size_order_and_limits(delta_revolute: deltatol.Robot) -> None:
    ws = joint_grid(delta_revolute)
    assert len(ws) == 31**3 and ws.shape == (31, 31, 31) and ws.points is None and ws.ok.all()
    assert ws.joints == ("motor_1", "motor_2", "motor_3")
    assert ws.q.min(axis=0).tolist() == delta_revolute.lower.tolist()
    assert ws.q.max(axis=0).tolist() == delta_revolute.upper.tolist()
    # C order: the last joint varies fastest
    step = math.radians(120) / 30
    assert np.allclose(ws.q[1] - ws.q[0], [0.0, 0.0, step], rtol=0, atol=1e-15)
    assert np.allclose(ws.q[31] - ws.q[0], [0.0, step, 0.0], rtol=0, atol=1e-15)
    assert np.array_equal(ws.q.reshape(31, 31, 31, 3)[4, 7, 9], ws.q[4 * 961 + 7 * 31 + 9])
    with pytest.raises(ValueError):
        ws.q[0, 0] = 1.0  # read-only


def test_joint_grid_ranges_counts_and_units(delta_prismatic: deltatol.Robot) -> None:
    ws = joint_grid(delta_prismatic, ranges={"slider_2": ("100mm", "200mm")}, counts={"slider_1": 3, "slider_2": 5})
    assert ws.shape == (3, 5, 31) and len(ws) == 465
    assert ws.q[:, 1].min() == 0.1 and ws.q[:, 1].max() == 0.2
    assert ws.q[:, 0].tolist()[:: 5 * 31] == [0.0, 0.2, 0.4]
    with pytest.raises(deltatol.InvalidParameterError, match="leaves the joint's limits"):
        joint_grid(delta_prismatic, ranges={"slider_1": ("-10mm", "100mm")})
    with pytest.raises(deltatol.UnitError):
        joint_grid(delta_prismatic, ranges={"slider_1": ("0deg", "10deg")})
    with pytest.raises(deltatol.UnknownParameterError):
        joint_grid(delta_prismatic, ranges={"motor_1": (0.0, 0.1)})


def test_joint_grid_refuses_huge_grids_before_allocating(delta_revolute: deltatol.Robot) -> None:
    with pytest.raises(WorkspaceError, match="1,000,000,000 poses is over the limit of 5,000,000"):
        joint_grid(delta_revolute, counts=1000)


def test_joint_grid_samples_many_joints_and_continuous_joints(tmp_path: Path) -> None:
    joints = "".join(
        f'<joint name="j{i}" type="{"continuous" if i == 4 else "revolute"}"><parent link="l{i - 1}"/>'
        f'<child link="l{i}"/><origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>'
        + ("" if i == 4 else '<limit lower="-1" upper="2" effort="0" velocity="1"/>')
        + "</joint>"
        for i in range(1, 5)
    )
    links = "".join(f'<link name="l{i}"/>' for i in range(5))
    urdf = tmp_path / "four.urdf"
    urdf.write_text(f'<robot name="four">{links}{joints}</robot>')
    robot = deltatol.load(urdf, tool_frame="l4")
    assert robot.continuous == ("j4",)
    ws = joint_grid(robot, seed=3)
    assert ws.q.shape == (10_000, 4) and ws.shape is None
    assert ws.q[:, :3].min() >= -1 and ws.q[:, :3].max() <= 2
    assert -math.pi <= ws.q[:, 3].min() < -3.0 and 3.0 < ws.q[:, 3].max() <= math.pi
    assert np.array_equal(ws.q, joint_grid(robot, seed=3).q)
    assert not np.array_equal(ws.q, joint_grid(robot, seed=4).q)
    assert len(joint_grid(robot, counts=3)) == 81


def test_cartesian_box_points_agree_with_fk(delta_revolute: deltatol.Robot) -> None:
    ws = cartesian_grid(
        delta_revolute, box=(["-200mm", "-200mm", "-1.2"], ["200mm", "200mm", "-1.0"]), counts=(5, 4, 3)
    )
    assert ws.shape == (5, 4, 3) and len(ws) == 60 and ws.ok.all()
    assert ws.points[0].tolist() == [-0.2, -0.2, -1.2] and ws.points[-1].tolist() == [0.2, 0.2, -1.0]
    assert ws.points[1].tolist() == [-0.2, -0.2, -1.1]  # C order: z fastest
    assert np.abs(delta_revolute.fk(ws.q) - ws.points).max() < 1e-9


def test_cartesian_plane_keeps_unreachable_points_with_reasons(delta_revolute: deltatol.Robot) -> None:
    ws = cartesian_grid(delta_revolute, plane=(-1.0, (-0.3, -0.3), (0.3, 0.3)), counts=(4, 3))
    assert len(ws) == 12 and ws.shape == (4, 3) and ws.ok.all()
    assert np.all(ws.points[:, 2] == -1.0)
    assert np.abs(delta_revolute.fk(ws.q) - ws.points).max() < 1e-9
    # z = -0.59 m on the axis needs the motors at -60 deg (limit -40); x = 2 m is out of reach
    reach_only_outside = float(delta_revolute.fk(np.radians([-60.0] * 3), check_limits=False)[2])
    far = cartesian_grid(delta_revolute, box=([0.0, 0.0, -1.0], [2.0, 0.0, reach_only_outside]), counts=(2, 1, 2))
    assert far.points.tolist() == [[0, 0, -1.0], [0, 0, reach_only_outside], [2, 0, -1.0], [2, 0, reach_only_outside]]
    assert far.ok.tolist() == [True, False, False, False]
    assert far.reasons[1].startswith("joint limit: ") and "motor_1" in far.reasons[1]
    assert far.reasons[2].startswith("unreachable: ") and far.reasons[3].startswith("unreachable: ")
    assert np.isnan(far.q[[1, 2, 3]]).all() and far.failed_rows == [1, 2, 3]
    assert np.abs(delta_revolute.fk(far.q[0]) - far.points[0]).max() < 1e-9
    with pytest.raises(deltatol.InvalidParameterError, match="exactly one"):
        cartesian_grid(delta_revolute)
    with pytest.raises(WorkspaceError, match="over the limit"):
        cartesian_grid(delta_revolute, box=([0, 0, -1], [1, 1, 0]), counts=1000)


def test_serpentine_visits_neighbours() -> None:
    for shape in [(3,), (2, 3), (3, 4, 5)]:
        order = serpentine(shape)
        assert sorted(order.tolist()) == list(range(math.prod(shape)))
        steps = np.abs(np.diff(np.array(np.unravel_index(order, shape)).T, axis=0)).sum(axis=1)
        assert steps.max() == 1


def test_from_csv_joint_columns(delta_revolute: deltatol.Robot, tmp_path: Path) -> None:
    file = tmp_path / "poses.csv"
    file.write_text("motor_1_deg,motor_2_rad,motor_3_deg,note\n10,0.5,20,a\n\n90,0,0,b\n-40,-0.1,80,c\n")
    ws = from_csv(file, delta_revolute)
    assert ws.q.shape == (3, 3) and ws.points is None
    assert ws.q[0].tolist() == [math.radians(10), 0.5, math.radians(20)]
    assert ws.ok.tolist() == [True, False, True]
    # spreadsheet numbering: header row 1, a blank row 3, so the 90 deg row is row 4
    assert ws.reasons[1].startswith("row 4: joint limit: motor_1") and "'motor_1_deg'" in ws.reasons[1]


def test_from_csv_tool_points_solved_by_ik(delta_prismatic: deltatol.Robot, tmp_path: Path) -> None:
    q = np.array([[0.1, 0.12, 0.14], [0.2, 0.2, 0.2]])
    p = delta_prismatic.fk(q)
    file = tmp_path / "points.csv"
    file.write_text(
        "x_mm,y_mm,z_m\n" + "".join(f"{a * 1e3!r},{b * 1e3!r},{c!r}\n" for a, b, c in p.tolist()) + "500,0,0\n"
    )
    ws = from_csv(file, delta_prismatic)
    assert ws.ok.tolist() == [True, True, False] and ws.reasons[2].startswith("row 4: unreachable: ")
    assert np.abs(ws.q[:2] - q).max() < 1e-9
    assert np.abs(delta_prismatic.fk(ws.q[:2]) - ws.points[:2]).max() < 1e-9
    joints = tmp_path / "joints.csv"
    joints.write_text("slider_1_mm,slider_2_mm,slider_3_m\n100,120,0.14\n")
    assert np.allclose(from_csv(joints, delta_prismatic).q, q[:1], rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    ("text", "error", "match"),
    [
        ("motor_1_mm,motor_2_deg,motor_3_deg\n1,2,3\n", deltatol.UnitError, "'motor_1_mm'.*angle"),
        ("motor_1_deg,motor_2_deg\n1,2\n", WorkspaceError, "no column for 'motor_3'; expected one of motor_3_rad"),
        ("x_mm,y_mm,z_deg\n1,2,3\n", deltatol.UnitError, "'z_deg'"),
        ("x_mm,y_mm\n1,2\n", WorkspaceError, "no column for 'z'"),
        # joint columns make a joint file (its tool point ignored): every joint needs its column
        ("motor_1_deg,motor_2_deg,x_mm,y_mm,z_mm\n1,2,4,5,6\n", WorkspaceError, "no column for 'motor_3'"),
        ("joint:motor_1_deg,motor_1_deg,motor_2_deg,motor_3_deg\n1,1,2,3\n", WorkspaceError, "both give"),
        ("joint:motor_9_deg,motor_2_deg\n1,2\n", WorkspaceError, "'motor_9' is not an actuated joint"),
        ("motor_1_deg,motor_1_rad,motor_2_deg,motor_3_deg\n1,2,3,4\n", WorkspaceError, "both give 'motor_1'"),
        ("motor_1_deg,motor_2_deg,motor_3_deg\n1,2,3\n4,five,6\n", WorkspaceError, "row 3, column 'motor_2_deg'"),
        ("motor_1_deg,motor_2_deg,motor_3_deg\n1,2,3\n4,,6\n", WorkspaceError, "row 3, column 'motor_2_deg'"),
        ("motor_1_deg,motor_2_deg,motor_3_deg\n1,nan,3\n", WorkspaceError, "row 2"),
        ("a,b,c\n1,2,3\n", WorkspaceError, "no pose columns.*motor_1_rad|_deg"),
        ("motor_1_deg,motor_2_deg,motor_3_deg\n", WorkspaceError, "no pose rows"),
    ],
)
def test_from_csv_bad_files(
    delta_revolute: deltatol.Robot, tmp_path: Path, text: str, error: type[Exception], match: str
) -> None:
    file = tmp_path / "bad.csv"
    file.write_text(text)
    with pytest.raises(error, match=match):
        from_csv(file, delta_revolute)


def test_from_csv_unreadable_files(delta_revolute: deltatol.Robot, tmp_path: Path) -> None:
    with pytest.raises(WorkspaceError, match="cannot read"):
        from_csv(tmp_path / "missing.csv", delta_revolute)
    binary = tmp_path / "binary.csv"
    binary.write_bytes(bytes(range(256)))
    with pytest.raises(WorkspaceError, match="not a CSV text file"):
        from_csv(binary, delta_revolute)


def test_parse_workspace_flags(delta_revolute: deltatol.Robot, tmp_path: Path) -> None:
    ws = parse_workspace(delta_revolute, grid=5, joint_range=["motor_2=0deg:60deg:7"])
    assert ws.shape == (5, 7, 5) and ws.q[:, 1].max() == pytest.approx(math.radians(60), abs=1e-15)
    assert len(parse_workspace(delta_revolute)) == 31**3
    box = parse_workspace(delta_revolute, box="-100mm:100mm,-100mm:100mm,-1.1m:-1.0m", counts="2,2,2")
    assert box.shape == (2, 2, 2) and box.ok.all()
    plane = parse_workspace(delta_revolute, plane="-1.05m", xy="-0.1m:0.1m,-0.1m:0.1m", counts="3")
    assert plane.shape == (3, 3) and plane.ok.all()
    with pytest.raises(deltatol.InvalidParameterError, match="give one workspace"):
        parse_workspace(delta_revolute, grid=5, poses=tmp_path / "p.csv")
    with pytest.raises(deltatol.InvalidParameterError, match="JOINT=LO:HI"):
        parse_workspace(delta_revolute, joint_range=["motor_2=0deg"])
    with pytest.raises(deltatol.InvalidParameterError, match="X0:X1,Y0:Y1,Z0:Z1"):
        parse_workspace(delta_revolute, box="0:1,0:1")
    assert workspace.DEFAULT_COUNT == 31 and workspace.MAX_POSES == 5_000_000
