"""The 6-DOF arms: Table 3 of the serial-robot paper and an independent DH forward kinematics."""

from __future__ import annotations

import numpy as np
import pytest

import deltatol
from deltatol.studies import papers

TABLE3_Q = list(papers.TABLE3_Q_RAD)  # [rad]
TABLE3_P_MM = [*papers.TABLE3_PX_PY_MM, papers.TABLE3_ROWS_MM[0][1]]  # row 1 of Table 3, d1 = 444.75 mm
TABLE3_D1 = papers.TABLE3_ROWS_MM[0][0] * 1e-3  # [m]
ALPHA = np.radians([-90.0, 0.0, -90.0, 90.0, -90.0, 0.0])
LENGTHS = ("d1", "a1", "a2", "a3", "d4", "d6")


def dh_forward(values: dict[str, float], q: np.ndarray) -> np.ndarray:
    """Standard DH product Rz(q) Tz(d) Tx(a) Rx(alpha), written out by hand (independent of Pinocchio)."""
    a = [values["a1"], values["a2"], values["a3"], 0.0, 0.0, 0.0]
    d = [values["d1"], 0.0, 0.0, values["d4"], 0.0, values["d6"]]
    t = np.eye(4)
    for qi, ai, di, al in zip(q, a, d, ALPHA, strict=True):
        ct, st, ca, sa = np.cos(qi), np.sin(qi), np.cos(al), np.sin(al)
        t = t @ np.array(
            [
                [ct, -st * ca, st * sa, ai * ct],
                [st, ct * ca, -ct * sa, ai * st],
                [0.0, sa, ca, di],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return t


def test_table3_position() -> None:
    """d1 = 444.75 mm at Table 3's joints gives Table 3's (Px, Py, Pz) to its printed digits."""
    robot = deltatol.load("abb_irb2600", d1=TABLE3_D1)
    p_mm = robot.fk(TABLE3_Q, check_limits=False) * 1000.0
    assert np.allclose(p_mm, TABLE3_P_MM, atol=10.0**-papers.TABLE3_PZ_DECIMALS)


def test_table3_joints_are_outside_the_irb2600_limits() -> None:
    """Table 3's q2 = 1.34 rad is 76.8 deg: the DH limit of axis 2 is 5 deg (ABB's +95 deg)."""
    robot = deltatol.load("abb_irb2600", d1=TABLE3_D1)
    with pytest.raises(deltatol.JointLimitError) as info:
        robot.fk(TABLE3_Q)
    assert info.value.joint == "joint_2"
    assert info.value.upper == pytest.approx(np.radians(95.0) - np.pi / 2, abs=1e-3)


@pytest.mark.parametrize("name", ["abb_irb2600", "kuka_kr6"])
def test_matches_hand_written_dh(name: str) -> None:
    robot = deltatol.load(name)
    rng = np.random.default_rng(11)
    q = rng.uniform(robot.lower, robot.upper, size=(200, 6))
    p = robot.fk(q)
    ref = np.stack([dh_forward(robot.parameters, qi)[:3, 3] for qi in q])
    assert np.abs(p - ref).max() < 1e-12
    rot = np.stack([robot.solver.tool_pose(robot.home * 0 + qi).rotation for qi in q[:20]])
    ref_rot = np.stack([dh_forward(robot.parameters, qi)[:3, :3] for qi in q[:20]])
    assert np.abs(rot - ref_rot).max() < 1e-12


@pytest.mark.parametrize("name", ["abb_irb2600", "kuka_kr6"])
@pytest.mark.parametrize("length", LENGTHS)
def test_one_length_moves_the_tool_by_exactly_that_much(name: str, length: str) -> None:
    """Each DH length is a translation along a frame axis: the tool moves by exactly delta."""
    nominal = deltatol.load(name)
    delta = 2.5e-4
    built = nominal.variant(**{length: nominal.parameters[length] + delta})
    q = np.random.default_rng(5).uniform(nominal.lower, nominal.upper, size=(12, 6))
    moved = np.linalg.norm(built.fk(q) - nominal.fk(q), axis=1)
    assert np.allclose(moved, delta, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["abb_irb2600", "kuka_kr6"])
def test_jacobian_matches_finite_differences(name: str) -> None:
    robot = deltatol.load(name)
    q = np.random.default_rng(2).uniform(robot.lower * 0.8, robot.upper * 0.8, size=(5, 6))
    h = 1e-6
    for qi in q:
        fd = np.stack(
            [
                (robot.fk(qi + h * e, check_limits=False) - robot.fk(qi - h * e, check_limits=False)) / (2 * h)
                for e in np.eye(6)
            ],
            axis=1,
        )
        assert np.abs(robot.jacobian(qi) - fd).max() < 1e-8


@pytest.mark.parametrize("name", ["abb_irb2600", "kuka_kr6"])
def test_position_ik_reaches_targets(name: str) -> None:
    robot = deltatol.load(name)
    rng = np.random.default_rng(4)
    q = rng.uniform(robot.lower * 0.6, robot.upper * 0.6, size=(20, 6))
    p = robot.fk(q)
    q_ik = robot.ik(p, q0=np.clip(q + 0.1, robot.lower, robot.upper))
    assert np.abs(robot.fk(q_ik) - p).max() < 1e-10
