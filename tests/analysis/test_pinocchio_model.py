"""The Pinocchio error model of serial arms against as-built models expanded from the description."""

from __future__ import annotations

import importlib.metadata
import itertools
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import deltatol
from deltatol.analysis.error_model import REMAINDER_FLOOR
from deltatol.analysis.pinocchio_model import PinocchioErrorModel
from deltatol.analysis.statistics import moments, probability
from deltatol.analysis.worst_case import worst_case
from deltatol.description.structure import build_model
from deltatol.tolerance.spec import Tolerance, ToleranceSpec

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


# ---------------------------------------------------------------------------------------------
# The compiled model against oracles of its own: URDFs edited here and read by plain Pinocchio,
# finite differences, brute force over corners, Monte Carlo.

#: an arm with a joint of every kind the kernels move (revolute about an axis of its frame and
#: about any axis, prismatic along any axis) and a mimic joint (its motion from Pinocchio)
MIXED_URDF = """<robot name="mixed_arm"><link name="base_link"/><link name="l1"/><link name="l2"/>
<link name="l3"/><link name="l4"/><link name="tool0"/>
<joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/><origin xyz="0 0 0.3"/>
  <axis xyz="0 0.6 0.8"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.1 0 0.2" rpy="0.1 0 0"/>
  <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
<joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.4 0 0" rpy="0 0 0.3"/>
  <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="0" velocity="1"/>
  <mimic joint="j2" multiplier="-0.5" offset="0.2"/></joint>
<joint name="j4" type="prismatic"><parent link="l3"/><child link="l4"/><origin xyz="0.3 0 0" rpy="0 0.2 0"/>
  <axis xyz="0.6 0 0.8"/><limit lower="-0.1" upper="0.1" effort="0" velocity="1"/></joint>
<joint name="j5" type="revolute"><parent link="l4"/><child link="tool0"/><origin xyz="0 0.05 0.1"/>
  <axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
</robot>"""

_ORIGIN_AXES = ("x", "y", "z", "roll", "pitch", "yaw")


def _ur5_fifty() -> tuple[deltatol.Robot, list[str], ToleranceSpec]:
    """UR5 with 50 joint-origin parameters: every origin on the tool's chain (the fixed world
    joint Pinocchio merges into the first placement, the six joints, the tool's fixed joint)
    and two that do not move the tool; +-50 um, +-0.01 deg."""
    robot = deltatol.load(UR5)
    joints = ["world_joint", *robot.actuated, "wrist_3_link-tool0_fixed_joint"]
    names = [f"{j}.{a}" for j in joints for a in _ORIGIN_AXES] + ["ee_fixed_joint.x", "ee_fixed_joint.y"]
    return robot, names, _spec(robot, names)


def _spec(robot: deltatol.Robot, names: list[str], scale: float = 1.0) -> ToleranceSpec:
    return ToleranceSpec.symmetric(
        {n: scale * (np.deg2rad(0.01) if robot.description.kind(n) == "angle" else 50e-6) for n in names}
    )


def _abb_origins(tmp_path: Path) -> deltatol.Robot:
    """The bundled ABB IRB 2600 expanded to a plain URDF: its joint origins as parameters."""
    path = tmp_path / "abb_irb2600.urdf"
    path.write_text(deltatol.load("abb_irb2600").description.urdf({}))
    return deltatol.load(path)


def _edited_errors(robot: deltatol.Robot, names: list[str], q: np.ndarray, deviations: np.ndarray) -> np.ndarray:
    """(N, M, 6) tool errors [m, rad] of variants of a plain URDF whose joint origins are edited
    here (xyz and rpy plus the deviations) and read by plain Pinocchio (no deltatol)."""
    source = robot.description.source_urdf()

    def tool_poses(urdf: str) -> list[pin.SE3]:
        model = pin.buildModelFromXML(urdf, mimic=True)
        data = model.createData()
        tool = model.getFrameId(robot.tool_name)
        out = []
        for qa in q:
            full = pin.neutral(model)
            for name, value in zip(robot.actuated, qa, strict=True):
                full[model.joints[model.getJointId(name)].idx_q] = value
            pin.framesForwardKinematics(model, data, full)
            out.append(data.oMf[tool].copy())
        return out

    nominal = tool_poses(source)
    errors = np.empty((len(q), len(deviations), 6))
    for m, deviation in enumerate(deviations):
        root = ET.fromstring(source)
        for joint in root.findall("joint"):
            moved = {
                a: d
                for n, d in zip(names, deviation, strict=True)
                for a in _ORIGIN_AXES
                if n == f"{joint.get('name')}.{a}"
            }
            if not moved:
                continue
            origin = joint.find("origin")
            if origin is None:
                origin = ET.SubElement(joint, "origin")
            values = [float(v) for v in (origin.get("xyz", "0 0 0") + " " + origin.get("rpy", "0 0 0")).split()]
            values = [v + moved.get(a, 0.0) for v, a in zip(values, _ORIGIN_AXES, strict=True)]
            origin.set("xyz", " ".join(repr(float(v)) for v in values[:3]))
            origin.set("rpy", " ".join(repr(float(v)) for v in values[3:]))
        for i, built in enumerate(tool_poses(ET.tostring(root, encoding="unicode"))):
            errors[i, m, :3] = built.translation - nominal[i].translation
            errors[i, m, 3:] = pin.log3(built.rotation @ nominal[i].rotation.T)
    return errors


def _poses(robot: deltatol.Robot, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi), size=(n, robot.n_actuated))


def _mixed(tmp_path: Path) -> deltatol.Robot:
    path = tmp_path / "mixed_arm.urdf"
    path.write_text(MIXED_URDF)
    return deltatol.load(path)


@pytest.mark.parametrize("case", ["ur5", "abb_origins", "mixed"])
def test_exact_errors_equal_plain_pinocchio_on_urdfs_edited_here(case: str, tmp_path: Path) -> None:
    """The as-built tool errors equal those of the URDF with its origins edited by this test,
    at corners and at any deviations, whichever way the deviations are laid out (the same
    variants at every pose, a box's corners, anything else)."""
    if case == "ur5":
        robot, names, _ = _ur5_fifty()
    else:
        robot = _abb_origins(tmp_path) if case == "abb_origins" else _mixed(tmp_path)
        names = list(robot.parameters)
    k = len(names)
    model = PinocchioErrorModel(robot, names)
    big = _spec(robot, names, scale=40.0)  # +-2 mm, +-0.4 deg: the exponentials' nonlinearity shows
    assert model.exactness(big.lower, big.upper) == []
    rng = np.random.default_rng(1)
    q = _poses(robot, 5, seed=2)
    corners = big.centre + rng.choice([-1.0, 1.0], size=(6, k)) * big.half_width
    inside = rng.uniform(big.lower, big.upper, size=(4, k))
    variants = np.concatenate([corners, inside])
    reference = _edited_errors(robot, names, q, variants)
    shared, ok = model.exact(q, np.broadcast_to(variants, (len(q), *variants.shape)))
    assert ok.all() and np.abs(shared - reference).max() < 1e-12
    for deviations in (
        np.repeat(corners[None], len(q), axis=0),  # two values per parameter: tabulated corners
        np.repeat(variants[None], len(q), axis=0),  # any values: each variant in turn
    ):
        errors, ok = model.exact(q, deviations)
        assert ok.all() and np.abs(errors - reference[:, : deviations.shape[1]]).max() < 1e-12
    # nominal tool points: plain Pinocchio's
    assert np.abs(model.tool_points(q) - np.array([robot.pose(qa)[:3, 3] for qa in q])).max() < 1e-12


def test_exact_takes_each_pose_its_own_corners_and_odd_values() -> None:
    """Corners that differ per pose, and one variant with a value off the corners (computed in
    turn), agree with the same variants given one pose at a time."""
    robot, names, spec = _ur5_fifty()
    model = PinocchioErrorModel(robot, names)
    rng = np.random.default_rng(4)
    q = _poses(robot, 40, seed=5)
    deviations = spec.centre + rng.choice([-1.0, 1.0], size=(40, 21, len(names))) * spec.half_width
    deviations[7, 3, 10] = 0.3 * spec.half_width[10]
    errors, _ = model.exact(q, deviations)
    for i in (0, 7, 39):
        alone, _ = model.exact(q[i : i + 1], deviations[i : i + 1])
        assert np.abs(errors[i] - alone[0]).max() < 1e-15


@pytest.mark.parametrize("case", ["ur5", "abb", "mixed"])
def test_linear_is_the_derivative_of_exact(case: str, tmp_path: Path) -> None:
    """Each column of the first-order map equals central differences of the exact errors."""
    if case == "ur5":
        robot, names, _ = _ur5_fifty()
    else:
        robot = deltatol.load("abb_irb2600") if case == "abb" else _mixed(tmp_path)
        names = list(robot.parameters)
    model = PinocchioErrorModel(robot, names)
    q = _poses(robot, 7, seed=3)
    h = 1e-6
    steps = np.concatenate([h * np.eye(len(names)), -h * np.eye(len(names))])
    errors, _ = model.exact(q, np.broadcast_to(steps, (len(q), *steps.shape)))
    differences = (errors[:, : len(names)] - errors[:, len(names) :]) / (2 * h)  # (N, k, 6)
    assert np.abs(model.linear(q) - differences.transpose(0, 2, 1)).max() < 1e-8


def _greedy_worst_remainder(model: PinocchioErrorModel, q: np.ndarray, spec: ToleranceSpec, part: slice) -> float:
    """A corner pushed, one sign flip at a time, to the largest ``|exact - linear|`` (a lower
    bound of the largest over the box)."""
    k = len(spec)
    g = model.linear(q)[0]
    signs = np.random.default_rng(0).choice([-1.0, 1.0], size=k)
    best = -1.0
    while True:
        flips = np.repeat(signs[None], k, axis=0) * np.where(np.eye(k) == 1, -1.0, 1.0)
        deviations = spec.centre + flips * spec.half_width
        exact, _ = model.exact(q, deviations[None])
        r = np.linalg.norm(exact[0, :, part] - (deviations @ g.T)[:, part], axis=1)
        if r.max() <= best:
            return best
        best, signs = float(r.max()), flips[int(np.argmax(r))]


@pytest.mark.parametrize("case", ["ur5", "abb", "abb_origins"])
@pytest.mark.parametrize("scale", [1.0, 100.0])
def test_remainder_bounds_the_exact_minus_linear_error(case: str, scale: float, tmp_path: Path) -> None:
    """Over random corners of boxes centred and off-centre, and corners pushed to the largest
    remainder, ``|exact - linear|`` of the tool point and of its rotation stays below the bound;
    the bound is within a few times the largest remainder found (2.4 to 3.7 times at the
    tolerances when measured; the corner search keeps twice the bound as its margin)."""
    if case == "ur5":
        robot, names, _ = _ur5_fifty()
    else:
        robot = deltatol.load("abb_irb2600") if case == "abb" else _abb_origins(tmp_path)
        names = list(robot.parameters)
    k = len(names)
    model = PinocchioErrorModel(robot, names)
    rng = np.random.default_rng(6)
    q = _poses(robot, 12, seed=7)
    g = model.linear(q)
    for centred in (True, False):
        spec = _spec(robot, names, scale)
        half = spec.half_width
        centre = np.zeros(k) if centred else rng.uniform(-0.5, 0.5, size=k) * half
        deviations = centre + rng.choice([-1.0, 1.0], size=(len(q), 500, k)) * half
        exact, _ = model.exact(q, deviations)
        linear = np.einsum("ndk,nmk->nmd", g, deviations)
        for part, rotation in ((slice(0, 3), False), (slice(3, 6), True)):
            rho = model.remainder(q, centre, half, rotation=rotation)
            found = np.linalg.norm(exact[:, :, part] - linear[:, :, part], axis=2).max(axis=1)
            assert (found <= rho).all()
            if centred:
                pushed = _greedy_worst_remainder(
                    model, q[:1], ToleranceSpec.symmetric(dict(zip(names, half, strict=True))), part
                )
                assert pushed <= rho[0] < (4.0 if scale == 1.0 else 8.0) * pushed


def test_lengths_alone_have_no_remainder() -> None:
    """Joint-origin offsets alone move the tool point affinely: the bound is the rounding floor."""
    robot = deltatol.load(UR5)
    names = [f"{j}.{a}" for j in robot.actuated for a in "xyz"]
    model = PinocchioErrorModel(robot, names)
    q = _poses(robot, 5, seed=8)
    rho = model.remainder(q, np.zeros(len(names)), np.full(len(names), 1e-3))
    assert np.allclose(rho, REMAINDER_FLOOR, rtol=0, atol=1e-15)


def test_first_order_rss_agrees_with_monte_carlo_on_the_exact_model() -> None:
    """The first-order RSS of 50 parameters equals the Monte Carlo RMS of the exact errors (to
    the sampling error), for uniform and normal deviations."""
    robot, names, _ = _ur5_fifty()
    model = PinocchioErrorModel(robot, names)
    q = _poses(robot, 8, seed=9)
    tolerances = [
        Tolerance(n, -b, b, "uniform" if i % 2 else "normal")
        for i, (n, b) in enumerate(zip(names, _spec(robot, names).upper, strict=True))
    ]
    spec = ToleranceSpec(tuple(tolerances))
    first = moments(model.linear(q), spec)
    sampled = probability(model, q, spec, requirement=1e-3, samples=4000, seed=3)
    assert (sampled.failed == 0).all()
    assert np.allclose(sampled.rms, first.rss, rtol=0.03)


def test_exactness_names_a_parameter_that_enters_nonlinearly(tmp_path: Path) -> None:
    """A xacro argument that moves an origin quadratically is not a twist: it is named (found
    among parameters expanded together on disjoint placements); the others are exact."""
    path = tmp_path / "bent_arm.urdf.xacro"
    path.write_text(
        """<robot name="bent_arm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="reach" default="0.4"/><xacro:arg name="hand" default="0.3"/>
  <xacro:arg name="bend" default="0.2"/>
  <deltatol_parameter name="reach" kind="length"/><deltatol_parameter name="hand" kind="length"/>
  <deltatol_parameter name="bend" kind="length"/>
  <link name="base_link"/><link name="l1"/><link name="l2"/><link name="tool0"/>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="$(arg reach) 0 ${$(arg bend) * $(arg bend)}"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
  <joint name="j3" type="fixed"><parent link="l2"/><child link="tool0"/>
    <origin xyz="$(arg hand) 0 0"/></joint>
</robot>"""
    )
    robot = deltatol.load(path)
    names = ["reach", "bend", "hand"]
    model = PinocchioErrorModel(robot, names)
    half = np.full(3, 1e-3)
    assert model.exactness(-half, half) == ["bend", "all parameters at once"]


@pytest.mark.slow
def test_many_parameters_worst_case_proven_or_bounded_against_every_corner(monkeypatch: pytest.MonkeyPatch) -> None:
    """20 parameters (beyond the Gray walk), two of which do not move the tool point and three
    only turn the tool: every one of the 2^20 corners solved exactly at two poses, for wide
    tolerances (1 mm, 0.2 deg) and narrow ones (50 um, 0.01 deg). Listed wherever the search
    can, proven poses give the brute-force maximum; estimates (forced at every pose) are a
    real corner's exact error, under the maximum, which stays under their bound, within three
    remainders of it."""
    from deltatol.analysis import worst_case as worst_case_module

    robot = deltatol.load(UR5)
    names = [f"{j}.{a}" for j in ("shoulder_lift_joint", "elbow_joint", "wrist_1_joint") for a in ("y", "z", "yaw")]
    names += ["wrist_2_joint.x", "wrist_2_joint.roll", "wrist_3_joint.y", "wrist_3_joint.pitch"]
    names += ["world_joint.z", "world_joint.x"]
    names += [f"wrist_3_link-tool0_fixed_joint.{a}" for a in ("roll", "pitch", "yaw")]
    names += ["ee_fixed_joint.x", "ee_fixed_joint.y"]
    assert len(names) == 20
    model = PinocchioErrorModel(robot, names)
    angle = np.array([robot.description.kind(n) == "angle" for n in names])
    q = np.random.default_rng(4).uniform(-3.0, 3.0, size=(2, 6))
    proven_somewhere = False
    for half in (np.where(angle, np.deg2rad(0.2), 1e-3), np.where(angle, np.deg2rad(0.01), 50e-6)):
        brute = np.zeros(len(q))
        argmax = np.zeros((len(q), 20))
        step = 1 << 14
        for start in range(0, 1 << 20, step):
            codes = np.arange(start, start + step)
            corners = (((codes[:, None] >> np.arange(20)) & 1) * 2 - 1) * half
            exact, ok = model.exact(q, np.broadcast_to(corners, (len(q), *corners.shape)))
            assert ok.all()
            norms = np.linalg.norm(exact[:, :, :3], axis=2)
            better = norms.max(axis=1) > brute
            argmax[better] = corners[norms.argmax(axis=1)[better]]
            brute = np.maximum(brute, norms.max(axis=1))
        # the brute-force maximum of the edited model is that of the as-built URDF, expanded
        for i in range(len(q)):
            built = _expanded_errors(robot, names, q[i : i + 1], argmax[i : i + 1])
            assert np.linalg.norm(built[0, 0, :3]) == pytest.approx(brute[i], rel=0, abs=1e-12)
        monkeypatch.setattr(worst_case_module, "LIST_MAX", 4096)  # list wherever the search can
        found = worst_case(model, q, -half, half)
        rows = found.proven
        proven_somewhere |= bool(rows.any())
        assert np.allclose(found.error[rows], brute[rows], rtol=0, atol=1e-12)
        assert np.all(found.error[~rows] <= brute[~rows] + 1e-12) and np.all(brute <= found.upper_bound + 1e-12)
        monkeypatch.setattr(worst_case_module, "LIST_MAX", 0)
        estimate = worst_case(model, q, -half, half)
        assert not estimate.proven.any() and (estimate.candidates == 1).all()
        assert np.all(estimate.error <= brute + 1e-12) and np.all(brute <= estimate.upper_bound + 1e-12)
        assert np.all(estimate.upper_bound - estimate.error <= 3.0 * estimate.remainder * (1 + 1e-9))
        again, _ = model.exact(q, (estimate.signs * half)[:, None, :])
        np.testing.assert_allclose(np.linalg.norm(again[:, 0, :3], axis=1), estimate.error, rtol=0, atol=1e-15)
    assert proven_somewhere  # the narrow tolerances are proven (the null parameters' 32 sign
    # combinations of each candidate solved)
