"""Every bundled model loads, expands from xacro with overrides, and round-trips through yourdfpy."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from helpers import TWO_LINK_URDF

import deltatol
from deltatol.description.models import describe
from deltatol.studies import papers

BUNDLED = ["abb_irb2600", "delta_prismatic", "delta_revolute", "kuka_kr6"]


def test_bundled_list() -> None:
    assert deltatol.bundled_robots() == BUNDLED


@pytest.mark.parametrize("name", BUNDLED)
def test_loads_with_parameters_and_limits(name: str) -> None:
    robot = deltatol.load(name)
    assert robot.parameters, "every bundled model has geometric parameters"
    lengths = [v for k, v in robot.parameters.items() if robot.description.kind(k) == "length"]
    assert lengths and all(v > 0 for v in lengths)
    assert len(robot.actuated) in (3, 6)
    assert np.all(robot.lower < robot.upper)
    # the home pose is assembled and inside the limits
    q = robot.home[robot.solver.actuated_idx]
    assert np.all(q >= robot.lower) and np.all(q <= robot.upper)
    residual, _ = robot.solver.closure(robot.home)
    assert np.linalg.norm(residual) < 1e-12


@pytest.mark.parametrize(
    ("name", "param", "value"),
    [
        ("delta_revolute", "upper_arm_2", 0.41),
        ("delta_prismatic", "lower_arm_3", 0.22),
        ("abb_irb2600", "a2", 0.7004),
        ("kuka_kr6", "d4", 0.2951),
    ],
)
def test_override_reaches_the_urdf(name: str, param: str, value: float) -> None:
    nominal = deltatol.load(name)
    built = deltatol.load(name, **{param: value})
    assert built.parameters[param] == value
    assert nominal.parameters[param] != value
    # the expanded URDF carries the value, and the geometry differs
    assert repr(value) in built.urdf or f"{value}" in built.urdf
    q = np.clip(0.2, nominal.lower, nominal.upper)
    assert np.linalg.norm(built.fk(q) - nominal.fk(q)) > 1e-6


def test_per_leg_parameters_follow_shared_ones() -> None:
    robot = deltatol.load("delta_revolute", lower_arm=1.01)
    values = robot.parameters
    assert values["lower_arm_2"] == values["lower_arm_3b"] == 1.01
    single = deltatol.load("delta_revolute", lower_arm_2b=1.01).parameters
    assert single["lower_arm_2b"] == 1.01 and single["lower_arm_2a"] == 1.0


@pytest.mark.parametrize("name", BUNDLED)
def test_round_trip_through_yourdfpy(name: str, tmp_path: Path) -> None:
    robot = deltatol.load(name)
    path = tmp_path / f"{name}.urdf"
    path.write_text(robot.urdf)
    urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False)
    assert urdf.validate()
    # same joints as Pinocchio sees (fixed joints are frames there)
    movable = [j.name for j in urdf.robot.joints if j.type != "fixed"]
    assert sorted(movable) == sorted(list(robot.model.names)[1:])
    # written back out and re-read by Pinocchio, the tree gives the same tool point
    again = tmp_path / f"{name}_again.urdf"
    again.write_bytes(urdf.write_xml_string())
    # yourdfpy drops the <loop_closure> elements; the frame-pair names still carry the loops
    from deltatol.description.structure import parse_closures

    assert [c.name for c in parse_closures(again.read_text())] == [c.name for c in robot.closures]
    model = pin.buildModelFromUrdf(str(again))
    data = model.createData()
    q = robot.home
    pin.framesForwardKinematics(model, data, q)
    ref = robot.solver.tool(q)
    assert np.allclose(data.oMf[model.getFrameId("tool0")].translation, ref, atol=1e-12)
    # and yourdfpy's own forward kinematics of the tree agrees
    cfg = {n: float(q[robot.model.joints[robot.model.getJointId(n)].idx_q]) for n in movable}
    urdf.update_cfg(cfg)
    assert np.allclose(urdf.get_transform("tool0")[:3, 3], ref, atol=1e-9)


def test_declared_closures_are_the_frame_pairs() -> None:
    robot = deltatol.load("delta_revolute")
    names = [c.name for c in robot.closures]
    assert names == [f"closedloop{i}" for i in range(1, 6)]
    assert all(c.frame_a == f"{c.name}_A" and c.frame_b == f"{c.name}_B" for c in robot.closures)
    assert robot.actuated == ["motor_1", "motor_2", "motor_3"]


def test_description_defaults_are_the_papers() -> None:
    rev = describe("delta_revolute").defaults
    for name, mm in papers.DELTA_GEOMETRY_MM.items():
        assert rev[name] == pytest.approx(mm * 1e-3, abs=1e-15)
    assert np.degrees([rev["motor_lower"], rev["motor_upper"]]) == pytest.approx(papers.DELTA_MOTOR_RANGE_DEG)
    for arm in ("abb_irb2600", "kuka_kr6"):
        defaults = describe(arm).defaults
        assert [defaults[k] for k in papers.SERIAL_LINKS] == pytest.approx(
            [papers.SERIAL_TABLE1_MM[arm][k] * 1e-3 for k in papers.SERIAL_LINKS], abs=1e-15
        )


def test_user_urdf_file(tmp_path: Path) -> None:
    """A plain URDF from a user's file loads too (all movable joints actuated), and its joint
    origins are parameters."""
    path = tmp_path / "two_link.urdf"
    path.write_text(TWO_LINK_URDF)
    robot = deltatol.load(path)
    assert robot.actuated == ["j1", "j2"]
    assert np.allclose(robot.fk([np.pi / 2, 0.0]), [0.0, 0.5, 0.0], atol=1e-12)
    assert robot.parameters["j2.x"] == 0.5 and robot.description.kind("j2.yaw") == "angle"
    # a longer first link and a yawed first joint: closed form of a planar 2-link arm
    built = deltatol.load(path, **{"j2.x": 0.6, "j1.yaw": 0.1})
    q = np.array([0.3, 0.0])
    assert np.allclose(built.fk(q), [0.6 * np.cos(0.4), 0.6 * np.sin(0.4), 0.0], atol=1e-12)
    with pytest.raises(deltatol.UnknownParameterError, match=r"j2\.x"):
        deltatol.load(path, **{"j3.x": 0.1})
