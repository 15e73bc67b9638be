"""Closed-loop Delta kinematics on Pinocchio against the independent closed form and finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import standard_mode_poses

import deltatol
from deltatol.kinematics import closed_form
from deltatol.studies import papers

TABLE1_Q = np.radians(papers.TABLE1_INPUT_DEG)

N_POSES = 200


def test_paper_pose_80_80_80(delta_revolute: deltatol.Robot) -> None:
    """Table 1 of the Delta-tolerance paper: all motors at 80 deg put the platform at z = -1368.4066 mm
    (the paper prints -1368.40: cut, not rounded, to its two decimals)."""
    p = delta_revolute.fk(TABLE1_Q)
    assert np.allclose(p, [0.0, 0.0, -1.3684066], atol=5e-8)
    assert np.trunc(p * 1e3 * 100) / 100 == pytest.approx(papers.TABLE1_DESIRED_MM)


def test_closed_form_paper_pose() -> None:
    geom = deltatol.load("delta_revolute").closed_form()
    p, ok = closed_form.forward(geom, TABLE1_Q[None])
    assert ok.all() and np.allclose(p, [[0.0, 0.0, -1.3684066]], atol=5e-8)


VARIANTS = [
    ("delta_revolute", {}),
    ("delta_prismatic", {}),
    (
        "delta_revolute",
        {
            "upper_arm_1": 0.402,
            "lower_arm_2": 0.995,
            "lower_arm_3": 1.004,
            "base_radius_2": 0.207,
            "platform_radius_3": 0.048,
        },
    ),
    ("delta_prismatic", {"lower_arm_1": 0.217, "rail_radius_3": 0.124, "platform_radius_2": 0.021}),
]


@pytest.fixture(scope="module", params=range(len(VARIANTS)), ids=lambda i: f"{VARIANTS[i][0]}-{i}")
def variant(request: pytest.FixtureRequest) -> tuple[deltatol.Robot, np.ndarray]:
    name, overrides = VARIANTS[request.param]
    robot = deltatol.load(name, **overrides)
    return robot, standard_mode_poses(robot, N_POSES, seed=request.param)


def test_fk_matches_closed_form(variant: tuple[deltatol.Robot, np.ndarray]) -> None:
    robot, q = variant
    p_ref, ok = closed_form.forward(robot.closed_form(), q)
    assert ok.all()
    assert np.abs(robot.fk(q) - p_ref).max() < 1e-9


def test_jacobian_matches_closed_form(variant: tuple[deltatol.Robot, np.ndarray]) -> None:
    robot, q = variant
    ref = closed_form.jacobian(robot.closed_form(), q)
    jac = robot.jacobian(q)
    scale = np.abs(ref).max(axis=(1, 2), keepdims=True)
    assert (np.abs(jac - ref) / scale).max() < 1e-9


@pytest.mark.slow
def test_ik_matches_closed_form_and_inverts_fk(variant: tuple[deltatol.Robot, np.ndarray]) -> None:
    robot, q = variant
    p = robot.fk(q)
    q_ik = robot.ik(p)
    q_cf, ok = closed_form.inverse(robot.closed_form(), p)
    assert ok.all()
    assert np.abs(q_ik - q).max() < 1e-9
    assert np.abs(q_cf - q).max() < 1e-9
    # the IK answer puts the tool on the target
    assert np.abs(robot.fk(q_ik) - p).max() < 1e-9


def _central_difference(f, x: np.ndarray, h: float) -> np.ndarray:  # type: ignore[no-untyped-def]
    cols = []
    for k in range(x.size):
        dx = np.zeros_like(x)
        dx[k] = h
        cols.append((np.asarray(f(x + dx)) - np.asarray(f(x - dx))) / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("name", ["delta_revolute", "delta_prismatic"])
def test_closed_loop_jacobian_matches_finite_differences(name: str) -> None:
    robot = deltatol.load(name)
    for q in standard_mode_poses(robot, 10, seed=7):
        fd = _central_difference(lambda x: robot.fk(x, check_limits=False), q, 1e-5)
        jac = robot.jacobian(q)
        assert np.abs(jac - fd).max() < 1e-7 * max(1.0, np.abs(fd).max())


@pytest.mark.parametrize("name", ["delta_revolute", "delta_prismatic"])
def test_frame_and_closure_jacobians_match_finite_differences(name: str) -> None:
    """The tree-level Jacobians (tool frame, closures) over all 18 joints, at unassembled q too."""
    robot = deltatol.load(name)
    rng = np.random.default_rng(3)
    solver = robot.solver
    for _ in range(5):
        q = robot.home + rng.normal(scale=0.2, size=robot.model.nq)
        _, jc = solver.closure(q)
        fd_c = _central_difference(lambda x: solver.closure(x)[0], q, 1e-6)
        assert np.abs(jc - fd_c).max() < 1e-7
        pin.computeJointJacobians(robot.model, robot.data, q)
        _, jf = solver._tool_after_fk()
        fd_f = _central_difference(solver.tool, q, 1e-6)
        assert np.abs(jf[:3] - fd_f).max() < 1e-7


def test_unequal_rods_tilt_the_platform() -> None:
    """A parallelogram with unequal rods is no parallelogram: the platform rotates, loops stay closed."""
    nominal = deltatol.load("delta_revolute")
    built = deltatol.load("delta_revolute", lower_arm_2a=1.0005)
    q = np.radians([20.0, 30.0, 40.0])
    rot_nominal = nominal.solver.tool_pose(nominal.configurations(q)[0]).rotation
    full = built.configurations(q)[0]
    rot_built = built.solver.tool_pose(full).rotation
    assert np.allclose(rot_nominal, np.eye(3), atol=1e-12)
    tilt = np.arccos(np.clip((np.trace(rot_built) - 1) / 2, -1, 1))
    # small-angle estimate: 0.5 mm over the 100 mm rod spacing -> ~5 mrad of tilt
    assert 1e-3 < tilt < 2e-2
    residual, _ = built.solver.closure(full)
    assert np.linalg.norm(residual) < 1e-12
    with pytest.raises(deltatol.InvalidParameterError, match="equal rods"):
        built.closed_form()


def test_batched_calls_report_failed_rows() -> None:
    """A pose that cannot assemble is reported by row; the others are solved."""
    robot = deltatol.load("delta_prismatic")
    q = np.array([[0.2, 0.2, 0.2], [0.0, 0.4, 0.4], [0.25, 0.2, 0.22]])
    sol = robot.solve_fk(q)
    assert sol.ok.tolist() == [True, False, True]
    assert sol.failed_rows == [1] and sol.reasons[1]
    assert np.isnan(sol.value[1]).all() and np.isfinite(sol.value[[0, 2]]).all()
    with pytest.raises(deltatol.AssemblyError) as info:
        robot.fk(q)
    assert info.value.rows == [1]
    # the closed form agrees that row 1 does not assemble
    _, ok = closed_form.forward(robot.closed_form(), q)
    assert ok.tolist() == [True, False, True]
