"""The Pinocchio error model of serial arms against as-built models expanded from the description."""

from __future__ import annotations

import importlib.metadata
import itertools
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import deltatol
from deltatol.analysis.pinocchio_model import PinocchioErrorModel
from deltatol.analysis.worst_case import worst_case
from deltatol.structure import build_model

UR5 = Path(
    str(
        importlib.metadata.distribution("example-robot-data").locate_file(
            "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
        )
    )
)


def _expanded_errors(robot: deltatol.Robot, names: list[str], q: np.ndarray, deviations: np.ndarray) -> np.ndarray:
    """Tool-point errors [m] and rotation errors [rad] of as-built models expanded from the
    description (independent of the edits)."""
    nominal = robot.parameters
    out = np.empty((len(q), len(deviations), 6))
    for j, d in enumerate(deviations):
        values = {**{n: nominal[n] + float(v) for n, v in zip(names, d, strict=True)}}
        model = build_model(robot.description.urdf(values)).model
        data = model.createData()
        for i, qa in enumerate(q):
            full = robot.home.copy()
            full[robot.solver.actuated_idx] = qa
            pin.framesForwardKinematics(model, data, full)
            built = data.oMf[robot.solver.tool_frame]
            nominal_pose = robot.pose(qa)
            out[i, j, :3] = built.translation - nominal_pose[:3, 3]
            out[i, j, 3:] = pin.log3(built.rotation @ nominal_pose[:3, :3].T)
    return out


@pytest.mark.parametrize(
    ("source", "names", "half"),
    [
        (
            UR5,
            ["shoulder_lift_joint.z", "elbow_joint.y", "elbow_joint.roll", "elbow_joint.yaw", "wrist_1_joint.pitch"],
            2e-3,
        ),
        ("abb_irb2600", ["a2", "d4", "twist_2", "offset_3"], 1e-3),
    ],
)
def test_edits_are_exact_and_the_worst_case_is_the_brute_force_one(
    source: object, names: list[str], half: float
) -> None:
    robot = deltatol.load(source)
    model = PinocchioErrorModel(robot, names)
    k = len(names)
    lower, upper = -np.full(k, half), np.full(k, half)
    assert model.exactness(lower, upper) == []
    rng = np.random.default_rng(0)
    q = rng.uniform(np.maximum(robot.lower, -3), np.minimum(robot.upper, 3), size=(6, robot.n_actuated))
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=k))) * half
    reference = _expanded_errors(robot, names, q, corners)
    exact, ok = model.exact(q, np.broadcast_to(corners, (len(q), *corners.shape)))
    assert ok.all() and np.abs(exact - reference).max() < 1e-12
    result = worst_case(model, q, lower, upper)
    assert result.proven.all()
    assert np.allclose(result.error, np.linalg.norm(reference[:, :, :3], axis=2).max(axis=1), rtol=0, atol=1e-12)
    # the remainder bound holds at every corner
    linear = np.einsum("ndk,mk->nmd", model.linear(q), corners)
    rho = model.remainder(q, np.zeros(k), upper)
    assert (np.linalg.norm(reference[:, :, :3] - linear[:, :, :3], axis=2).max(axis=1) <= rho).all()
    # the bounded search (what more parameters use) proves the same worst corners
    bounded = worst_case(model, q, lower, upper, exact_corners=0)
    assert bounded.proven.all() and np.allclose(bounded.error, result.error, rtol=0, atol=1e-12)
    # the worst rotation, proven, equals the brute force over the expanded models; its bound holds
    turn = worst_case(model, q, lower, upper, exact_corners=0, rotation=True)
    assert turn.proven.all()
    assert np.allclose(turn.error, np.linalg.norm(reference[:, :, 3:], axis=2).max(axis=1), rtol=0, atol=1e-12)
    rho_turn = model.remainder(q, np.zeros(k), upper, rotation=True)
    assert (np.linalg.norm(reference[:, :, 3:] - linear[:, :, 3:], axis=2).max(axis=1) <= rho_turn).all()
    # the first-order rotation agrees with the exact one to second order
    assert np.abs(reference[:, :, 3:] - linear[:, :, 3:]).max() < 10 * half**2
