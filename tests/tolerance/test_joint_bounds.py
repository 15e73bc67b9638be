"""``--joint-limits``: a MoveIt joint-limits file bounds every workspace (grid, sample, --joint-range,
pose files, the IK of Cartesian grids); clipped, refused and warned as documented."""

from __future__ import annotations

import importlib.metadata
import json
import math
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.cli import main
from deltatol.errors import DeltatolWarning, InvalidParameterError
from deltatol.io.joint_limits import JointLimitsError
from deltatol.tolerance.joint_bounds import joint_bounds
from deltatol.tolerance.workspace import cartesian_grid, from_csv, joint_grid, parse_workspace


def _panda() -> deltatol.Robot:
    dist = importlib.metadata.distribution("example-robot-data")
    share = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    return deltatol.load(share / "panda_description/urdf/panda.urdf", tool_frame="panda_hand_tcp")


@pytest.fixture(scope="module")
def panda() -> deltatol.Robot:
    return _panda()


#: moveit_resources' panda style, narrowing joint 4 and joint 6 (its URDF: -3.0718..-0.0698, -0.0175..3.7525)
PANDA = """joint_limits:
  panda_joint1:
    has_position_limits: true
    min_position: -2.8973
    max_position: 2.8973
    has_velocity_limits: true
    max_velocity: 2.175
  panda_joint4:
    has_position_limits: true
    min_position: "-120deg"
    max_position: -0.5
  panda_joint6:
    has_position_limits: true
    max_position: 2.0
  panda_finger_joint1:
    has_velocity_limits: true
    max_velocity: 0.1
"""


def _yaml(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "joint_limits.yaml"
    path.write_text(text)
    return path


def test_file_narrows_the_default_sample(panda: deltatol.Robot, tmp_path: Path) -> None:
    path = _yaml(tmp_path, PANDA)
    bounds = joint_bounds(panda, path)
    expected_lo = panda.lower.copy()
    expected_hi = panda.upper.copy()
    expected_lo[3], expected_hi[3] = math.radians(-120), -0.5
    expected_hi[5] = 2.0
    assert np.allclose(bounds.lower, expected_lo, rtol=0, atol=1e-15)  # -120deg: pint's exact factor
    assert np.array_equal(bounds.upper, expected_hi)
    assert bounds.narrowed == ("panda_joint1", "panda_joint4", "panda_joint6")
    ws = joint_grid(panda, seed=1, joint_limits=path)
    assert ws.q.shape == (10_000, 7)
    assert ws.q.min(axis=0).min() >= -2.8973 and (ws.q >= expected_lo).all() and (ws.q <= expected_hi).all()
    assert ws.q[:, 3].max() > -0.6 and ws.q[:, 5].max() > 1.9  # the whole narrowed range is sampled
    unbounded = joint_grid(panda, seed=1)
    assert unbounded.q[:, 3].max() > -0.5  # without the file the URDF's range


def test_wider_ranges_are_clipped_with_one_warning(panda: deltatol.Robot) -> None:
    wide = {
        "panda_joint2": {"has_position_limits": True, "min_position": -2.5, "max_position": 2.5},
        "panda_joint3": {"has_position_limits": True, "min_position": -3.5, "max_position": 0.0},
    }
    with pytest.warns(DeltatolWarning, match=r"the ranges of panda_joint2, panda_joint3 are wider .* clipped") as seen:
        bounds = joint_bounds(panda, {"joint_limits": wide})
    assert len([w for w in seen if "wider" in str(w.message)]) == 1
    assert bounds.lower[1] == panda.lower[1] and bounds.upper[1] == panda.upper[1]
    assert bounds.lower[2] == panda.lower[2] and bounds.upper[2] == 0.0


def test_joints_of_another_robot_are_refused_and_idle_joints_warned(panda: deltatol.Robot) -> None:
    other = {"shoulder_pan_joint": {"has_position_limits": True, "min_position": -1.0, "max_position": 1.0}}
    with pytest.raises(JointLimitsError, match=r"no joint 'shoulder_pan_joint'.*panda_joint1, panda_joint2"):
        joint_bounds(panda, other)
    finger = {"panda_finger_joint1": {"has_position_limits": True, "min_position": 0.0, "max_position": 0.02}}
    with pytest.warns(DeltatolWarning, match="panda_finger_joint1 is not actuated in this analysis"):
        bounds = joint_bounds(panda, finger)
    assert np.array_equal(bounds.lower, panda.lower)


@pytest.mark.parametrize(
    ("entry", "match"),
    [
        ({"min_position": "10deg", "max_position": "5deg"}, "min_position 0.174533 > max_position 0.0872665"),
        ({"min_position": "10mm"}, "panda_joint1.min_position: .*length unit"),
        ({"min_position": 2.95, "max_position": 3.0}, "leaves the description's limits"),
        ({"max_position": "lots"}, "panda_joint1.max_position"),
    ],
)
def test_unusable_ranges_are_refused(panda: deltatol.Robot, entry: dict[str, object], match: str) -> None:
    with pytest.raises(JointLimitsError, match=match):
        joint_bounds(panda, {"panda_joint1": {"has_position_limits": True, **entry}})


def test_file_bounds_joint_ranges_and_pose_files(delta_revolute: deltatol.Robot, tmp_path: Path) -> None:
    limits = {"motor_1": {"has_position_limits": True, "min_position": "-10deg", "max_position": "30deg"}}
    ws = joint_grid(delta_revolute, counts=3, joint_limits=limits)
    assert sorted(set(np.degrees(ws.q[:, 0]).round(9))) == [-10.0, 10.0, 30.0]
    assert np.allclose(sorted(set(ws.q[:, 1])), [-0.6981317, 0.3490658, 1.3962634])  # the others: the URDF's
    with pytest.raises(InvalidParameterError, match=r"leaves the joint's limits .*from joint_limits"):
        parse_workspace(delta_revolute, joint_range=["motor_1=0deg:40deg:3"], joint_limits=limits)
    poses = tmp_path / "poses.csv"
    poses.write_text("motor_1_deg,motor_2_deg,motor_3_deg\n20,0,0\n35,0,0\n-40,0,0\n")
    got = from_csv(poses, delta_revolute, joint_limits=limits)
    assert got.ok.tolist() == [True, False, False]
    assert got.reasons[1].startswith("row 3: joint limit: motor_1 = 0.610865 (column 'motor_1_deg') not in")
    assert got.reasons[1].endswith("from joint_limits")
    assert from_csv(poses, delta_revolute).ok.all()  # -40 deg is within the URDF's -40..80 deg


def test_ik_solutions_outside_the_file_are_failed_rows(delta_revolute: deltatol.Robot) -> None:
    limits = {f"motor_{i}": {"has_position_limits": True, "max_position": "45deg"} for i in (1, 2, 3)}
    box = (["-300mm", "-300mm", "-1.1m"], ["300mm", "300mm", "-1.1m"])
    free = cartesian_grid(delta_revolute, box=box, counts=(7, 7, 1))
    bounded = cartesian_grid(delta_revolute, box=box, counts=(7, 7, 1), joint_limits=limits)
    over = free.ok & (free.q > math.radians(45) + 1e-9).any(axis=1)
    assert over.any() and (free.ok & ~over).any()
    assert np.array_equal(bounded.ok, free.ok & ~over)
    assert all(
        "joint limit" in bounded.reasons[i] and "from joint_limits" in bounded.reasons[i] for i in np.flatnonzero(over)
    )


@pytest.mark.slow
def test_cli_joint_limits_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _yaml(
        tmp_path,
        "joint_limits:\n  motor_2:\n    has_position_limits: true\n    min_position: 0\n    max_position: 0.5\n",
    )
    out = tmp_path / "run"
    args = ["analyze", "delta_revolute", "--tol", "upper_arm_?=30um", "--grid", "3", "--joint-limits", str(path)]
    assert main([*args, "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["poses"] == 27
    rows = (out / "worst_case.csv").read_text().splitlines()[1:]
    assert sorted({float(r.split(",")[1]) for r in rows}) == [0.0, math.degrees(0.25), math.degrees(0.5)]
    again = tmp_path / "again"  # the file it wrote is a pose file: the same poses, the same figures
    assert main(["analyze", "delta_revolute", "--tol", "upper_arm_?=30um", "--poses", str(out / "worst_case.csv"),
                 "--out", str(again), "--quiet"]) == 0  # fmt: skip
    repeated = json.loads((again / "summary.json").read_text())
    assert repeated["poses"] == 27 and repeated["worst_error_um"] == summary["worst_error_um"]
    assert (
        main(
            [
                "analyze",
                "delta_revolute",
                "--tol",
                "upper_arm_?=30um",
                "--joint-limits",
                str(tmp_path),
                "--out",
                str(out),
            ]
        )
        != 0
    )
    assert "--joint-limits" in capsys.readouterr().err


#: Universal Robots' ur_description config/ur5e/joint_limits.yaml, its position entries (the
#: unit tags as there), with wrist 3 narrowed to +-90 deg here
UR = """joint_limits:
""" + "".join(
    f"""  {name}:
    has_position_limits: true
    min_position: !degrees -{span}
    max_position: !degrees  {span}
    has_velocity_limits: true
    max_velocity: !degrees  180.0
    has_effort_limits: true
    max_effort: 150.0
"""
    for name, span in [
        ("shoulder_pan_joint", "360.0"),
        ("shoulder_lift_joint", "360.0"),
        ("elbow_joint", "180.0"),
        ("wrist_1_joint", "360.0"),
        ("wrist_2_joint", "360.0"),
        ("wrist_3_joint", "90.0"),
    ]
)


def test_universal_robots_file_with_unit_tags(tmp_path: Path) -> None:
    dist = importlib.metadata.distribution("example-robot-data")
    ur5 = deltatol.load(
        Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")))
    )
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # 360deg against the URDF's printed 2 pi: the same limit, no warning
        bounds = joint_bounds(ur5, _yaml(tmp_path, UR))
    assert np.allclose(bounds.lower[:5], ur5.lower[:5], rtol=0, atol=1e-8)
    assert (bounds.lower >= ur5.lower).all() and (bounds.upper <= ur5.upper).all()
    assert bounds.lower[5] == pytest.approx(-math.pi / 2, abs=1e-15) and bounds.upper[5] == pytest.approx(
        math.pi / 2, abs=1e-15
    )
