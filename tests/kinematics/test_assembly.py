"""Closed-loop variants assemble on the nominal model's branch, or are reported failed: never a wrong answer.

Random revolute and prismatic Delta geometries (every length within +-20 % of the bundled
default, some with the two rods of a parallelogram unequal by up to 1 mm) at seeded random
in-limit poses. Every pose Pinocchio reports solved must agree with an independent answer:
the closed form (equal rods) or, for unequal rods, a small least-squares solve of the
platform pose from the six rod lengths written here from the parameters. Every pose the
closed form says is reachable, away from singular poses, must be solved.
"""

from __future__ import annotations

import contextlib
import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

import deltatol
from deltatol.kinematics import closed_form
from deltatol.kinematics.assembly import GeometryPath, interpolate_se3, same_structure

TOL = 1e-9  # [m] agreement required at every solved pose
N_GEOMETRIES = 100  # per kind: 200 geometries x 24 poses (about 55 s of CPU for the file)
N_POSES = 24  # per geometry
UNEQUAL_EVERY = 3  # every third geometry has unequal rods (up to 1 mm per parallelogram)
MAX_ROD_DIFFERENCE = 1e-3  # [m]
MAX_UNEQUAL_FALSE_FAILURES = 0.08  # of the unequal-rod poses (see the test)
MIN_SINGULAR_COS = np.cos(np.radians(15.0))  # rod within 15 deg of its U-joint's gimbal axis: singular
MAX_CONDITION = 50.0  # closed-form loop matrix (unit rows) worse than this: near a singular pose
MAX_ROD_CONDITION = 100.0  # six rod equations worse than this: near a singular pose
MIN_NORMALS_DET = 0.2  # |det| of the parallelograms' unit plane normals below this: near a singular pose

LEG_ANGLES = np.radians([0.0, 120.0, 240.0])
U = np.stack([np.cos(LEG_ANGLES), np.sin(LEG_ANGLES), np.zeros(3)], axis=1)  # radial unit vectors
T = np.stack([-np.sin(LEG_ANGLES), np.cos(LEG_ANGLES), np.zeros(3)], axis=1)  # tangent unit vectors
EZ = np.array([0.0, 0.0, 1.0])


# ----------------------------------------------------------------------------- independent model
def hand_points(kind: str, v: dict[str, float], q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Elbow points (6, 3) of rods 1a, 1b, 2a, ..., platform attachments (6, 3) in the platform frame, lengths (6,).

    From the parameters only (the xacro's geometry written out by hand): leg i at angle
    phi_i, rod a at +spacing/2 along the leg's tangent, rod b at -spacing/2, at both ends.
    """
    radius = "base_radius" if kind == "revolute" else "rail_radius"
    s = v["rod_spacing"]
    elbows, attachments, lengths = [], [], []
    for i in range(3):
        leg = i + 1
        if kind == "revolute":
            arm = v[f"upper_arm_{leg}"]
            centre = v[f"{radius}_{leg}"] * U[i] + arm * (np.cos(q[i]) * U[i] - np.sin(q[i]) * EZ)
        else:
            centre = v[f"{radius}_{leg}"] * U[i] + q[i] * EZ
        for side, sign in (("a", 1.0), ("b", -1.0)):
            elbows.append(centre + sign * s / 2 * T[i])
            attachments.append(v[f"platform_radius_{leg}"] * U[i] + sign * s / 2 * T[i])
            lengths.append(v[f"lower_arm_{leg}{side}"])
    return np.array(elbows), np.array(attachments), np.array(lengths)


def _rod_residual(kind: str, v: dict[str, float], q: np.ndarray):  # type: ignore[no-untyped-def]
    elbows, attachments, lengths = hand_points(kind, v, q)

    def residual(x: np.ndarray) -> np.ndarray:
        rot = Rotation.from_rotvec(x[3:]).as_matrix()
        ends = x[:3] + attachments @ rot.T
        return np.linalg.norm(elbows - ends, axis=1) - lengths

    return residual


class NoAssemblyError(Exception):
    """The six rod equations have no solution near the start: the geometry does not assemble there."""


def _fit(kind: str, v: dict[str, float], q: np.ndarray, x0: np.ndarray) -> np.ndarray:
    fit = least_squares(_rod_residual(kind, v, q), x0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    if np.abs(fit.fun).max() > 1e-12:
        raise NoAssemblyError(f"rod equations left at {np.abs(fit.fun).max():.3g} m")
    return np.asarray(fit.x)


def independent_pose(kind: str, v: dict[str, float], q: np.ndarray, p0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Platform centre (3,) [m] and rotation (3, 3) from the six rod lengths, by least squares from ``p0``.

    Raises NoAssemblyError when the equations have no solution (unequal rods may not assemble
    where their equal-rod mean does).
    """
    x = _fit(kind, v, q, np.concatenate([p0, np.zeros(3)]))
    return x[:3], Rotation.from_rotvec(x[3:]).as_matrix()


def independent_pose_from_home(
    kind: str, v: dict[str, float], q_home: np.ndarray, q: np.ndarray, p_home: np.ndarray, steps: int = 60
) -> tuple[np.ndarray, np.ndarray]:
    """The same solve followed along the straight actuator path from home (the way the robot moves there).

    Near a constraint singularity the six rod equations have several nearby solutions; which
    one the robot is in depends on how it got there.
    """
    x = _fit(kind, v, q_home, np.concatenate([p_home, np.zeros(3)]))
    for k in range(1, steps + 1):
        x = _fit(kind, v, q_home + (q - q_home) * k / steps, x)
    return x[:3], Rotation.from_rotvec(x[3:]).as_matrix()


def rod_conditioning(kind: str, v: dict[str, float], q: np.ndarray, p: np.ndarray) -> float:
    """Condition number of the six rod equations' Jacobian in the platform pose at ``p``, unturned.

    Rotation columns scaled by the platform's size: this sees the real mechanism's singular
    poses (platform free to move or turn), which the 3-DOF closed form does not all see.
    """
    residual = _rod_residual(kind, v, q)
    lever = max(v["platform_radius_1"], v["rod_spacing"])
    x0 = np.concatenate([p, np.zeros(3)])
    scale = np.array([1.0, 1.0, 1.0, 1 / lever, 1 / lever, 1 / lever])
    cols = []
    for k in range(6):
        dx = np.zeros(6)
        dx[k] = 1e-7 * scale[k]
        cols.append((residual(x0 + dx) - residual(x0 - dx)) / (2e-7))
    return float(np.linalg.cond(np.stack(cols, axis=1)))


def equal_rod_geometry(kind: str, v: dict[str, float]) -> closed_form.DeltaGeometry:
    """Closed form of the geometry with each leg's rods at their mean length (the start of the solve)."""
    means = dict(v)
    for leg in (1, 2, 3):
        mean = 0.5 * (v[f"lower_arm_{leg}a"] + v[f"lower_arm_{leg}b"])
        means[f"lower_arm_{leg}a"] = means[f"lower_arm_{leg}b"] = mean
    return closed_form.DeltaGeometry.from_parameters(kind, means)


def away_from_singular(kind: str, geom: closed_form.DeltaGeometry, q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(N,) True where a pose is well conditioned: loop matrix, and no rod near its U-joint's gimbal axis.

    A rod hangs on a universal joint whose first axis is the leg's tangent (the rod spacing
    direction): a rod along that axis is a singular pose of the real parallelogram (gimbal
    lock, and the parallelogram folds flat) that the 3-DOF closed form does not see.
    """
    b, _ = closed_form.elbows(geom, q)
    a = b - (p[:, None, :] + geom.platform_radius[..., None] * geom.directions[None])  # (N, 3, 3) rods
    rods = a / np.linalg.norm(a, axis=2, keepdims=True)
    well_conditioned = np.linalg.cond(rods) < MAX_CONDITION
    gimbal = np.broadcast_to(T[None], rods.shape)
    clear = (np.abs(np.einsum("nij,nij->ni", rods, gimbal)) < MIN_SINGULAR_COS).all(axis=1)
    # each parallelogram stops the platform turning about its plane's normal t_i x rod_i: with
    # the three normals near a common plane the platform is nearly free to turn (constraint
    # singularity), and unequal rods tilt it without bound
    normals = np.cross(T[None], rods)
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    locked = np.abs(np.linalg.det(normals)) > MIN_NORMALS_DET
    return well_conditioned & clear & locked


# ----------------------------------------------------------------------------- random geometries
def random_overrides(kind: str, rng: np.random.Generator, unequal: bool) -> dict[str, float]:
    """Every length within +-20 % of the bundled default, per leg; optionally unequal rods."""
    defaults = deltatol.describe(f"delta_{kind}").defaults
    radius = "base_radius" if kind == "revolute" else "rail_radius"
    per_leg = [radius, "platform_radius", "lower_arm"] + (["upper_arm"] if kind == "revolute" else [])
    out = {"rod_spacing": defaults["rod_spacing"] * rng.uniform(0.8, 1.2)}
    for stem in per_leg:
        for leg in (1, 2, 3):
            out[f"{stem}_{leg}"] = defaults[f"{stem}_{leg}"] * rng.uniform(0.8, 1.2)
    for leg in (1, 2, 3):
        length = out.pop(f"lower_arm_{leg}")
        half = 0.5 * rng.uniform(-MAX_ROD_DIFFERENCE, MAX_ROD_DIFFERENCE) if unequal else 0.0
        # stays within +-20 % of the default after the +-0.5 mm (the draw above is clipped for it)
        length = float(np.clip(length, 0.8 * defaults["lower_arm"] + 5e-4, 1.2 * defaults["lower_arm"] - 5e-4))
        out[f"lower_arm_{leg}a"] = length + half
        out[f"lower_arm_{leg}b"] = length - half
    return out


@dataclass
class Tally:
    geometries: int = 0
    unequal_geometries: int = 0
    poses: int = 0
    solved: int = 0
    failed: Counter[str] = field(default_factory=Counter)
    failed_unreachable: int = 0
    failed_near_singular: int = 0
    false_failures: list[str] = field(default_factory=list)  # equal rods
    false_failures_unequal: list[str] = field(default_factory=list)
    unequal_poses: int = 0
    wrong: list[str] = field(default_factory=list)
    two_assemblies: int = 0  # unequal rods: agrees with the independent solve followed from home only
    max_error_closed_form: float = 0.0
    max_error_independent: float = 0.0
    seconds: float = 0.0

    def summary(self, kind: str) -> str:
        reasons = ", ".join(f"{n} x {r!r}" for r, n in self.failed.most_common(4))
        return (
            f"\n{kind} Delta: {self.geometries} geometries ({self.unequal_geometries} with unequal rods), "
            f"{self.poses} poses, {self.solved} solved, {sum(self.failed.values())} failed "
            f"({self.failed_unreachable} unreachable (closed form, or rod equations for unequal rods), "
            f"{self.failed_near_singular} near a "
            f"singular pose, {len(self.false_failures)} reachable and regular with equal rods, "
            f"{len(self.false_failures_unequal)} with unequal rods), {len(self.wrong)} wrong; "
            f"max error vs closed form {self.max_error_closed_form:.2e} m, vs independent solve "
            f"{self.max_error_independent:.2e} m ({self.two_assemblies} poses with two nearby assemblies, where "
            f"Pinocchio's is the one followed from home); {self.seconds:.1f} s. Failure reasons: {reasons or 'none'}"
        )


def _short(reason: str) -> str:
    """A failure reason without its numbers (to count them by kind)."""
    return " ".join(w for w in reason.split() if not any(c.isdigit() for c in w))[:70]


def run_random_geometries(kind: str, seed: int) -> Tally:
    rng = np.random.default_rng(seed)
    tally = Tally()
    start = time.perf_counter()
    for g in range(N_GEOMETRIES):
        unequal = g % UNEQUAL_EVERY == UNEQUAL_EVERY - 1
        overrides = random_overrides(kind, rng, unequal)
        robot = deltatol.load(f"delta_{kind}", **overrides)
        values = robot.parameters
        geom = equal_rod_geometry(kind, values)
        q = rng.uniform(robot.lower, robot.upper, size=(N_POSES, 3))
        p_cf, reachable = closed_form.forward(geom, q)
        regular = reachable & away_from_singular(kind, geom, q, np.where(reachable[:, None], p_cf, 0.0))
        # unequal rods: the reference pose from the six rod equations (None where they have none)
        refs: list[tuple[np.ndarray, np.ndarray] | None] = [None] * N_POSES
        for i in np.flatnonzero(reachable):
            if unequal:
                try:
                    refs[i] = independent_pose(kind, values, q[i], p_cf[i])
                except NoAssemblyError:
                    reachable[i] = regular[i] = False
                    continue
            if regular[i]:
                x = refs[i][0] if refs[i] is not None else p_cf[i]
                regular[i] = rod_conditioning(kind, values, q[i], x) < MAX_ROD_CONDITION
        sol = robot.solve_fk(q)
        tally.geometries += 1
        tally.unequal_geometries += unequal
        tally.poses += N_POSES
        tally.unequal_poses += N_POSES if unequal else 0
        tally.solved += int(sol.ok.sum())
        for i in range(N_POSES):
            where = f"geometry {g} {overrides}, q = {q[i].tolist()}"
            if not sol.ok[i]:
                tally.failed[_short(sol.reasons[i])] += 1
                if not reachable[i]:
                    tally.failed_unreachable += 1
                elif not regular[i]:
                    tally.failed_near_singular += 1
                elif unequal:
                    tally.false_failures_unequal.append(f"{where}: {sol.reasons[i]}")
                else:
                    tally.false_failures.append(f"{where}: {sol.reasons[i]}")
                continue
            if not reachable[i]:
                tally.wrong.append(f"{where}: solved where the rod equations have no solution")
                continue
            if unequal:
                p_ref, rot_ref = refs[i]  # type: ignore[misc]
                rot = robot.solver.tool_pose(sol.configuration[i]).rotation
                error = float(np.abs(sol.value[i] - p_ref).max())
                rot_error = float(np.abs(rot - rot_ref).max())
                if error > TOL or rot_error > TOL:  # another nearby assembly: the one reached from home?
                    q_home = robot.home[robot.solver.actuated_idx]
                    p_home = closed_form.forward(geom, q_home[None])[0][0]
                    with contextlib.suppress(NoAssemblyError):
                        p_ref, rot_ref = independent_pose_from_home(kind, values, q_home, q[i], p_home)
                    error = float(np.abs(sol.value[i] - p_ref).max())
                    rot_error = float(np.abs(rot - rot_ref).max())
                    tally.two_assemblies += error <= TOL and rot_error <= TOL
                tally.max_error_independent = max(tally.max_error_independent, error)
                if error > TOL or rot_error > TOL:
                    tally.wrong.append(f"{where}: {error:.3g} m, {rot_error:.3g} from the independent solve")
            else:
                error = float(np.abs(sol.value[i] - p_cf[i]).max())
                tally.max_error_closed_form = max(tally.max_error_closed_form, error)
                if error > TOL:
                    tally.wrong.append(f"{where}: {error:.3g} m from the closed form")
    tally.seconds = time.perf_counter() - start
    return tally


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["revolute", "prismatic"])
def test_random_geometries_never_give_a_wrong_answer(kind: str) -> None:
    tally = run_random_geometries(kind, seed=2026 if kind == "revolute" else 2027)
    print(tally.summary(kind))
    assert tally.wrong == [], tally.wrong[:5]
    assert tally.false_failures == [], tally.false_failures[:5]
    # known limitation: with unequal rods the prismatic Delta's platform tilts steeply near its
    # constraint singularities, and a few regular poses beyond them are reported failed (with
    # the reason), neither path (from home, from the nominal model) being trusted there
    assert len(tally.false_failures_unequal) <= MAX_UNEQUAL_FALSE_FAILURES * tally.unequal_poses, (
        tally.false_failures_unequal[:5]
    )
    assert tally.solved > 0.5 * tally.poses


def test_independent_solve_agrees_with_closed_form_on_equal_rods() -> None:
    """The hand-written rod equations are the model: with equal rods they give the closed form's point."""
    robot = deltatol.load("delta_revolute", upper_arm=0.41, platform_radius_2=0.06)
    q = np.radians([10.0, 35.0, -20.0])
    p_cf, _ = closed_form.forward(robot.closed_form(), q[None])
    p, rot = independent_pose("revolute", robot.parameters, q, p_cf[0] + 0.01)
    assert np.abs(p - p_cf[0]).max() < 1e-12 and np.abs(rot - np.eye(3)).max() < 1e-12


# ----------------------------------------------------------------------------- the issue's cases
def _home_matches_closed_form(robot: deltatol.Robot) -> None:
    p_cf, ok = closed_form.forward(robot.closed_form(), np.zeros((1, 3)))
    assert ok.all()
    assert np.abs(robot.fk([0.0, 0.0, 0.0]) - p_cf[0]).max() < TOL
    assert np.abs(robot.solver.tool_pose(robot.home).rotation - np.eye(3)).max() < 1e-12


def test_nominal_models_assemble_on_the_closed_form_branch() -> None:
    for name in ("delta_revolute", "delta_prismatic"):
        robot = deltatol.load(name)
        q0 = np.clip(0.0, robot.lower, robot.upper)
        p_cf, _ = closed_form.forward(robot.closed_form(), q0[None])
        assert np.abs(robot.fk(q0) - p_cf[0]).max() < TOL
        assert np.abs(robot.solver.tool_pose(robot.home).rotation - np.eye(3)).max() < 1e-12


def test_issue_upper_arm_038_at_home() -> None:
    robot = deltatol.load("delta_revolute", upper_arm=0.38)
    assert np.abs(robot.fk([0.0, 0.0, 0.0]) - [0.0, 0.0, -0.844852058]).max() < 1e-9
    _home_matches_closed_form(robot)


@pytest.mark.parametrize("lower_arm", [1.1, 1.2, 1.3, 1.4, 1.5])
def test_issue_lower_arm(lower_arm: float) -> None:
    _home_matches_closed_form(deltatol.load("delta_revolute", lower_arm=lower_arm))


@pytest.mark.parametrize("platform_radius", [0.08, 0.1, 0.12, 0.14])
def test_issue_platform_radius(platform_radius: float) -> None:
    _home_matches_closed_form(deltatol.load("delta_revolute", platform_radius=platform_radius))


@pytest.mark.slow
def test_issue_upper_arm_035_no_false_failures() -> None:
    robot = deltatol.load("delta_revolute", upper_arm=0.35)
    q = np.random.default_rng(0).uniform(robot.lower, robot.upper, size=(1000, 3))
    sol = robot.solve_fk(q)
    p_cf, ok = closed_form.forward(robot.closed_form(), q)
    assert ok.all()
    assert sol.ok.all(), [sol.reasons[i] for i in sol.failed_rows[:3]]
    assert np.abs(sol.value - p_cf).max() < TOL


# ----------------------------------------------------------------------------- the pieces
def test_a_folded_platform_is_reported_not_returned() -> None:
    """Another assembly branch (platform turned over) is a failure with its reason, never a tool point."""
    robot = deltatol.load("delta_revolute")
    folded = pin.exp3(np.array([0.0, np.pi, 0.0]))
    assert "another assembly branch" in robot.branch_error(folded)
    assert robot.branch_error(pin.exp3(np.array([0.0, 0.0, np.radians(10.0)]))) == ""
    # a configuration on that branch, found by Levenberg-Marquardt from a perturbed start
    rng = np.random.default_rng(5)
    for _ in range(200):
        q = robot.home.copy()
        q[robot.solver.passive_idx] = rng.uniform(-np.pi, np.pi, robot.solver.passive_idx.size)
        full, report = robot.solver.assemble_from_scratch(q, iterations=200)
        if report.ok and robot.branch_error(robot.solver.tool_pose(full).rotation):
            break
    else:
        pytest.fail("no other assembly branch found")
    p = robot.fk([0.0, 0.0, 0.0], start=full)  # a start on the wrong branch is not followed
    p_cf, _ = closed_form.forward(robot.closed_form(), np.zeros((1, 3)))
    assert np.abs(p - p_cf[0]).max() < TOL


def test_serial_arms_have_nothing_to_assemble() -> None:
    arm = deltatol.load("abb_irb2600", d1=0.45)
    assert arm.reference_rotation is None and not arm.is_closed_loop


def test_geometry_path_ends_at_both_models() -> None:
    nominal = deltatol.load("delta_revolute")
    variant = deltatol.load("delta_revolute", upper_arm_2=0.43, lower_arm_3=0.9, lower_arm_1b=1.001, base_radius=0.2)
    assert same_structure(nominal.model, variant.model)
    assert not same_structure(nominal.model, deltatol.load("delta_prismatic").model)
    path = GeometryPath(nominal.model, variant.model)
    for t, model in ((0.0, nominal.model), (1.0, variant.model)):
        moved = path.model_at(t)
        for a, b in zip(moved.jointPlacements, model.jointPlacements, strict=True):
            assert a.isApprox(b, 1e-12)
        for fa, fb in zip(moved.frames, model.frames, strict=True):
            assert fa.placement.isApprox(fb.placement, 1e-12)
    a = pin.SE3(pin.exp3(np.array([0.1, 0.2, 0.3])), np.array([1.0, 2.0, 3.0]))
    b = pin.SE3(pin.exp3(np.array([-0.2, 0.1, 0.5])), np.array([0.0, 2.0, 5.0]))
    mid = interpolate_se3(a, b, 0.5)
    assert np.allclose(mid.translation, [0.5, 2.0, 4.0])
    # halfway in rotation: the same angle from both ends
    assert np.isclose(
        np.linalg.norm(pin.log3(a.rotation.T @ mid.rotation)), np.linalg.norm(pin.log3(mid.rotation.T @ b.rotation))
    )


def test_no_state_is_carried_between_calls() -> None:
    """A solve starts from home (or the given start), whatever was solved before: the same poses
    give the same numbers after a call far away, and the rows of one call are a path."""
    robot = deltatol.load("delta_revolute", lower_arm_2=0.801)
    q = np.radians([[10.0, 20.0, 30.0], [12.0, 21.0, 29.0]])
    first = robot.solve_fk(q)
    ik_first = robot.solve_ik(first.value)
    robot.fk(np.radians([70.0, -10.0, 60.0]))
    robot.ik(robot.fk(np.radians([-20.0, 50.0, 5.0])))
    again = robot.solve_fk(q)
    assert np.array_equal(first.configuration, again.configuration)
    assert np.array_equal(ik_first.value, robot.solve_ik(first.value).value)
    # the second row followed from the first is the second row followed from the first's assembly
    alone = robot.solve_fk(q[1:], start=first.configuration[0])
    assert np.array_equal(alone.configuration[0], first.configuration[1])
    with pytest.raises(deltatol.errors.InvalidParameterError):
        robot.solve_fk(q, start=np.zeros(3))


def test_nominal_models_are_cached_within_a_bound() -> None:
    from deltatol.kinematics import nominal

    deltatol.load("delta_revolute", lower_arm=0.81)
    info = nominal._build_nominal.cache_info()
    assert info.maxsize == nominal.CACHE_SIZE and 0 < info.currsize <= nominal.CACHE_SIZE


def test_one_rotation_angle() -> None:
    from deltatol.rotations import angle_between, rotation_angle

    a, b = pin.exp3(np.array([0.1, -0.2, 0.3])), pin.exp3(np.array([0.0, 0.4, -0.1]))
    assert angle_between(a, b) == rotation_angle(a.T @ b)
    assert rotation_angle(pin.exp3(np.array([0.0, 0.0, 0.25]))) == pytest.approx(0.25, abs=1e-15)
