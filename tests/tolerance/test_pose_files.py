"""Pose files: continuous joints at any angle, joints named like the tool point's columns
(``joint:``/``point:``), and the files deltatol writes read back as poses."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import deltatol
from deltatol.errors import DeltatolWarning
from deltatol.folders import analysis as analysis_files
from deltatol.tolerance.spec import Tolerance, ToleranceSpec
from deltatol.tolerance.workspace import WorkspaceError, from_csv, joint_grid, parse_workspace

#: a serial arm whose joint 2 is continuous (no limits), joint 1 revolute
ARM = """<robot name="wrist">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.3"/>
    <axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="roll" type="continuous"><parent link="l1"/><child link="l2"/><origin xyz="0.4 0 0" rpy="0 0.3 0"/>
    <axis xyz="1 0 0"/></joint>
  <joint name="t" type="fixed"><parent link="l2"/><child link="tool"/><origin xyz="0.1 0.05 0.02"/></joint>
</robot>
"""

#: a gantry whose prismatic joints are named x, y, z, and a revolute wrist
GANTRY = """<robot name="gantry">
  <link name="base"/><link name="lx"/><link name="ly"/><link name="lz"/><link name="tool"/>
  <joint name="x" type="prismatic"><parent link="base"/><child link="lx"/><origin xyz="0.1 0 0"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
  <joint name="y" type="prismatic"><parent link="lx"/><child link="ly"/><origin xyz="0 0.2 0"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
  <joint name="z" type="prismatic"><parent link="ly"/><child link="lz"/><origin xyz="0 0 0.5"/>
    <axis xyz="0 0 -1"/><limit lower="0" upper="0.4" effort="1" velocity="1"/></joint>
  <joint name="t" type="fixed"><parent link="lz"/><child link="tool"/><origin xyz="0.01 0.02 -0.05"/></joint>
</robot>
"""


def _load(tmp_path: Path, text: str, name: str) -> tuple[deltatol.Robot, Path]:
    path = tmp_path / f"{name}.urdf"
    path.write_text(text)
    return deltatol.load(path, tool_frame="tool"), path


def _csv(tmp_path: Path, text: str, name: str = "poses.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_continuous_joint_takes_any_angle_in_a_pose_file(tmp_path: Path) -> None:
    robot, urdf = _load(tmp_path, ARM, "wrist")
    assert robot.continuous == ("roll",)
    poses = _csv(tmp_path, "j1_deg,roll_rad\n10,7\n-20,-6.9813170079773183\n30,100\n")
    ws = from_csv(poses, robot)
    assert ws.ok.all(), ws.reasons  # 7 rad and -400 deg are poses (they were refused beyond +-pi)
    deg = _csv(tmp_path, "j1_deg,roll_deg\n10,-400\n", "deg.csv")
    assert from_csv(deg, robot).ok.all()
    # plain Pinocchio on the original URDF: the continuous joint is (cos, sin)
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    frame = model.getFrameId("tool")
    for qa in ws.q:
        full = np.array([qa[0], math.cos(qa[1]), math.sin(qa[1])])
        pin.framesForwardKinematics(model, data, full)
        expected = data.oMf[frame].translation
        assert np.abs(robot.fk(qa) - expected).max() <= 1e-12
        wrapped = math.remainder(qa[1], 2 * math.pi)
        assert np.abs(robot.fk([qa[0], wrapped]) - expected).max() <= 1e-12


def test_continuous_joint_ranges_and_default_grid(tmp_path: Path) -> None:
    robot, _ = _load(tmp_path, ARM, "wrist")
    ws = joint_grid(robot, counts=5)
    assert ws.q[:, 1].min() == -math.pi and ws.q[:, 1].max() == math.pi  # the default: one turn
    wide = parse_workspace(robot, joint_range=["roll=0deg:720deg:5"])
    assert np.allclose(sorted(set(wide.q[:, 1])), np.radians([0, 180, 360, 540, 720]), rtol=0, atol=1e-12)
    bounded = {"roll": {"has_position_limits": True, "min_position": 0.0, "max_position": 1.0}}
    limited = from_csv(_csv(tmp_path, "j1_rad,roll_rad\n0,0.5\n0,7\n"), robot, bounded)
    assert limited.ok.tolist() == [True, False]


@pytest.fixture(scope="module")
def gantry(tmp_path_factory: pytest.TempPathFactory) -> deltatol.Robot:
    return _load(tmp_path_factory.mktemp("gantry"), GANTRY, "gantry")[0]


def test_prefixed_joint_columns(gantry: deltatol.Robot, tmp_path: Path) -> None:
    ws = from_csv(_csv(tmp_path, "joint:x_mm,joint:y_mm,joint:z_mm\n100,200,50\n"), gantry)
    assert ws.points is None and np.allclose(ws.q, [[0.1, 0.2, 0.05]], rtol=0, atol=1e-15)
    # a worst_case.csv of this robot: its joints prefixed, its tool point not
    with pytest.warns(DeltatolWarning, match=r"tool-point columns \(x_mm, y_mm, z_mm\) are not read"):
        both = from_csv(_csv(tmp_path, "joint:x_mm,joint:y_mm,joint:z_mm,x_mm,y_mm,z_mm\n100,200,50,1,2,3\n"), gantry)
    assert both.points is None and np.allclose(both.q, ws.q, rtol=0, atol=0)
    point = gantry.fk([0.3, 0.4, 0.1])
    text = "point:x_mm,point:y_mm,point:z_mm\n" + ",".join(repr(float(v) * 1e3) for v in point) + "\n"
    solved = from_csv(_csv(tmp_path, text), gantry)
    assert solved.points is not None and solved.ok.all()
    assert np.allclose(solved.q, [[0.3, 0.4, 0.1]], rtol=0, atol=1e-9)
    mixed = from_csv(_csv(tmp_path, "joint:x_mm,y_mm,z_mm\n100,200,50\n"), gantry)  # the prefix settles x alone
    assert mixed.points is None and np.allclose(mixed.q, ws.q, rtol=0, atol=0)


def test_unprefixed_columns_of_joints_named_x_y_z_are_refused_as_ambiguous(
    gantry: deltatol.Robot, tmp_path: Path
) -> None:
    with pytest.raises(WorkspaceError) as caught:
        from_csv(_csv(tmp_path, "x_mm,y_mm,z_mm\n100,200,50\n"), gantry)
    message = str(caught.value)
    assert "ambiguous" in message and "as the joints (x_mm, y_mm, z_mm)" in message
    assert "as the tool point (x_mm, y_mm, z_mm, solved by IK)" in message
    assert "joint:x_mm" in message and "point:x_mm" in message


def test_one_complete_reading_is_taken(tmp_path: Path) -> None:
    # joints x, y and a revolute a: x_mm, y_mm, z_mm can only be the tool point (a has no column) ...
    two = GANTRY.replace('name="z" type="prismatic"', 'name="a" type="revolute"').replace(
        '<axis xyz="0 0 -1"/>', '<axis xyz="0 0 1"/>'
    )
    robot, _ = _load(tmp_path, two, "xya")
    target = robot.fk([0.2, 0.3, 0.1])
    text = "x_mm,y_mm,z_mm\n" + ",".join(repr(float(v) * 1e3) for v in target) + "\n"
    points = from_csv(_csv(tmp_path, text), robot)
    assert points.points is not None and np.allclose(points.points, [target], rtol=0, atol=1e-15)
    # ... and x_mm, y_mm, a_deg only the joints
    joints = from_csv(_csv(tmp_path, "x_mm,y_mm,a_deg\n100,200,10\n", "j.csv"), robot)
    assert joints.points is None and np.allclose(joints.q, [[0.1, 0.2, math.radians(10)]], rtol=0, atol=1e-15)
    with pytest.raises(WorkspaceError, match=r"no column for .*\(columns found: x_mm, y_mm\)"):
        from_csv(_csv(tmp_path, "x_mm,y_mm\n100,200\n", "k.csv"), robot)


def test_analysis_files_of_a_robot_with_joints_named_x_y_z_read_back(gantry: deltatol.Robot, tmp_path: Path) -> None:
    spec = ToleranceSpec(tuple(Tolerance(n, -20e-6, 20e-6) for n in list(gantry.parameters)[:2]))
    q = np.array([[0.1, 0.2, 0.05], [0.7, 0.3, 0.3]])
    result = deltatol.analyze(gantry, spec, q)
    out = analysis_files.write(result, tmp_path / "run", figures=False)
    header = (out / "worst_case.csv").read_text().splitlines()[0].split(",")
    assert header[:6] == ["joint:x_mm", "joint:y_mm", "joint:z_mm", "x_mm", "y_mm", "z_mm"]
    with pytest.warns(DeltatolWarning, match="are not read"):
        back = from_csv(out / "worst_case.csv", gantry)
    assert back.ok.all() and np.abs(back.q - q).max() <= 1e-15


def test_measurement_files_of_joints_named_x_y_z(gantry: deltatol.Robot, tmp_path: Path) -> None:
    from deltatol.io.measurements import MeasurementError, read_measurements

    kinds = ["length"] * 3
    path = _csv(tmp_path, "joint:x_mm,joint:y_mm,joint:z_mm,x_mm,y_mm,z_mm\n100,200,50,1,2,3\n", "m.csv")
    q, points = read_measurements(path, gantry.actuated, kinds)
    assert np.allclose(q, [[0.1, 0.2, 0.05]], rtol=0, atol=0) and np.allclose(
        points, [[1e-3, 2e-3, 3e-3]], rtol=0, atol=0
    )
    swapped = _csv(tmp_path, "x_mm,y_mm,z_mm,point:x_mm,point:y_mm,point:z_mm\n100,200,50,1,2,3\n", "n.csv")
    q2, points2 = read_measurements(swapped, gantry.actuated, kinds)
    assert np.array_equal(q2, q) and np.array_equal(points2, points)
    with pytest.raises(MeasurementError, match=r"joint 'x' is named like the tool point's x.*joint:x_mm"):
        read_measurements(_csv(tmp_path, "x_mm,y_mm,z_mm\n1,2,3\n", "o.csv"), gantry.actuated, kinds)


def test_pr2_joint_states_with_turned_roll_joints(tmp_path: Path) -> None:
    """A real description's continuous joints (the PR2's forearm and wrist roll, from
    example-robot-data): rows of a joint_states log with turned roll joints are poses, and their
    FK is plain Pinocchio's on the same URDF."""
    import importlib.metadata

    dist = importlib.metadata.distribution("example-robot-data")
    urdf = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots/pr2_description/urdf/pr2.urdf")))
    robot = deltatol.load(urdf, tool_frame="r_gripper_tool_frame")
    rolls = [robot.actuated.index(n) for n in ("r_forearm_roll_joint", "r_wrist_roll_joint")]
    rng = np.random.default_rng(4)
    q = rng.uniform(robot.lower, robot.upper, size=(40, robot.n_actuated))
    q[:, rolls] = rng.uniform(-4 * math.pi, 4 * math.pi, size=(40, 2))  # turned several times
    assert (np.abs(q[:, rolls]) > math.pi).any(axis=1).sum() >= 30
    header = ",".join(f"{n}_{'m' if p else 'rad'}" for n, p in zip(robot.actuated, robot.solver.prismatic, strict=True))
    poses = _csv(tmp_path, header + "\n" + "\n".join(",".join(map(repr, row)) for row in q.tolist()) + "\n")
    ws = from_csv(poses, robot)
    assert ws.ok.all(), ws.reasons[:3]
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    frame = model.getFrameId("r_gripper_tool_frame")
    joints = {model.names[i]: model.joints[i] for i in range(1, model.njoints)}
    for qa, point in zip(ws.q, robot.fk(ws.q), strict=True):
        full = pin.neutral(model)
        for name, value in zip(robot.actuated, qa, strict=True):
            joint = joints[name]
            if joint.nq == 2:  # a continuous joint: (cos, sin)
                full[joint.idx_q : joint.idx_q + 2] = [math.cos(value), math.sin(value)]
            else:
                full[joint.idx_q] = value
        pin.framesForwardKinematics(model, data, full)
        assert np.abs(data.oMf[frame].translation - point).max() <= 1e-12
