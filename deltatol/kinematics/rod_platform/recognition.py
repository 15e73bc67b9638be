"""Recognising a rod-platform model: its geometry read from a Pinocchio model by structure.

:func:`extract` reads the geometry from a robot's model by its structure (never by the robot's
name) and verifies it against Pinocchio's closed-loop FK. It takes any :class:`Mechanism` (a
``deltatol.kinematics.robot.Robot`` is one) and caches on the mechanism's own
``rod_platform_cache``. SI units.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np
import pinocchio as pin

from deltatol.description.models import Description
from deltatol.description.structure import LoopClosure
from deltatol.errors import ModelError
from deltatol.kinematics.loop_solver import LoopSolver
from deltatol.kinematics.rod_platform.geometry import N_RODS, RodPlatform, _as_batch, _rotation_angle
from deltatol.kinematics.rod_platform.solve import MAX_TILT, _side, _solve, forward

COINCIDE_TOL = 1e-12  # [m] joint origins meeting at one point
VERIFY_TOL = 1e-9  # [m] agreement with Pinocchio's closed-loop FK required by extract()


class Solved(Protocol):
    """A batched closed-loop FK's outcome (``deltatol.kinematics.robot.Solution`` is one)."""

    @property
    def value(self) -> np.ndarray: ...  # (N, 3) tool points [m]
    @property
    def configuration(self) -> np.ndarray: ...  # (N, nq)
    @property
    def ok(self) -> np.ndarray: ...  # (N,)


class Mechanism(Protocol):
    """What the rod-platform reading takes of a robot (``deltatol.kinematics.robot.Robot`` is one)."""

    @property
    def name(self) -> str: ...
    @property
    def description(self) -> Description: ...
    @property
    def overrides(self) -> Mapping[str, float]: ...  # [m or rad]
    @property
    def lock(self) -> Mapping[str, float | str]: ...
    @property
    def parameters(self) -> dict[str, float]: ...  # [m or rad]
    @property
    def model(self) -> pin.Model: ...
    @property
    def closures(self) -> list[LoopClosure]: ...
    @property
    def solver(self) -> LoopSolver: ...
    @property
    def home(self) -> np.ndarray: ...  # (nq,) assembled home configuration
    @property
    def lower(self) -> np.ndarray: ...  # actuated joints' limits [rad or m]
    @property
    def upper(self) -> np.ndarray: ...
    @property
    def rod_platform_cache(self) -> dict[str, object]: ...  # filled by this package only

    def solve_fk(self, q: object, check_limits: bool = True) -> Solved: ...


@dataclass(frozen=True)
class _Recipe:
    """Where each number of the geometry sits in a Pinocchio model (joint and frame indices)."""

    actuated: tuple[int, ...]  # joint ids
    elbow_joint: tuple[int, ...]  # per rod: first passive joint below the actuator (at the elbow)
    end_joint: tuple[int, ...]  # per rod: joint carrying the rod's far end
    end_frame: tuple[int, ...]  # per rod: frame id of the far end (-1: the platform's ball centre)
    ball_joint: int  # first joint of the ball group (its origin is the ball centre)
    platform_joint: int
    platform_frames: tuple[int, ...]  # per rod: frame id of the platform point (-1: ball centre)
    tool_frame: int
    names: tuple[str, ...]


def _origin(data: pin.Data, j: int) -> np.ndarray:
    return np.asarray(data.oMi[j].translation)


def _recipe(robot: Mechanism) -> _Recipe | str:
    """The rod-platform structure of a robot, or why it has none."""
    model, data = robot.model, robot.model.createData()
    if not robot.closures:
        return "no loop closures (a serial model)"
    if any(c.kind != "point" for c in robot.closures):
        return "a closure that is not a point closure"
    pin.forwardKinematics(model, data, robot.home)
    pin.updateFramePlacements(model, data)
    tool = int(robot.solver.tool_frame)
    platform = int(model.frames[tool].parentJoint)
    idx_v = {int(model.joints[j].idx_v): j for j in range(1, model.njoints)}
    actuated = tuple(idx_v[int(i)] for i in robot.solver.actuated_idx)
    for j in actuated:
        if model.parents[j] != 0:
            return f"actuated joint {model.names[j]!r} does not hang from the fixed base"
        if model.joints[j].nv != 1:
            return f"actuated joint {model.names[j]!r} is not a 1-DOF joint"
    for j in range(1, model.njoints):
        if j not in actuated and "JointModelR" not in model.joints[j].shortname():
            return f"passive joint {model.names[j]!r} is not revolute"

    def coincide(joints: list[int]) -> bool:
        o = _origin(data, joints[0])
        return all(np.linalg.norm(_origin(data, j) - o) <= COINCIDE_TOL for j in joints)

    def axes_rank(joints: list[int]) -> int:
        axes = [data.oMi[j].rotation @ _joint_axis(model, j)[0] for j in joints]
        return int(np.linalg.matrix_rank(np.array(axes), tol=1e-9))

    def universal_below(j: int, what: str) -> tuple[list[int], str]:
        """Joints from ``j`` up to (not including) the actuated one: two revolutes meeting at the elbow."""
        chain = []
        while j != 0 and j not in actuated:
            chain.append(j)
            j = int(model.parents[j])
        if j == 0:
            return [], f"{what} does not hang from an actuated joint"
        chain.reverse()
        if len(chain) != 2 or not coincide(chain) or axes_rank(chain) != 2:
            names = ", ".join(str(model.names[c]) for c in chain)
            return [], f"{what}: joints {names} below {model.names[j]!r} are not a universal joint at one point"
        return chain, ""

    elbow_joint, end_joint, end_frame, platform_frames, names = [], [], [], [], []
    used = set(actuated)
    for closure in robot.closures:
        fa, fb = model.getFrameId(closure.frame_a), model.getFrameId(closure.frame_b)
        if model.frames[fb].parentJoint != platform:
            return f"closure {closure.name!r}: frame B is not on the platform (the tool's joint)"
        chain, why = universal_below(int(model.frames[fa].parentJoint), f"closure {closure.name!r}")
        if not chain:
            return why
        if platform in chain:
            return f"closure {closure.name!r}: its rod carries the platform"
        elbow_joint.append(chain[0])
        end_joint.append(chain[-1])
        end_frame.append(fa)
        platform_frames.append(fb)
        names.append(closure.name)
        used.update(chain)
    # the platform's own chain: ball joints at the rod end, then a universal joint at an elbow
    ball = [platform]
    j = int(model.parents[platform])
    while j != 0 and j not in actuated and coincide([platform, j]):
        ball.insert(0, j)
        j = int(model.parents[j])
    if len(ball) != 3 or axes_rank(ball) != 3:
        return "the platform does not hang on a three-revolute ball joint"
    chain, why = universal_below(j, "the platform's rod")
    if not chain:
        return why
    elbow_joint.insert(0, chain[0])
    end_joint.insert(0, chain[-1])
    end_frame.insert(0, -1)
    platform_frames.insert(0, -1)
    names.insert(0, "platform")
    used.update(chain)
    used.update(ball)
    if len(elbow_joint) != N_RODS:
        return f"{len(elbow_joint)} rods, not {N_RODS}"
    stray = [str(model.names[j]) for j in range(1, model.njoints) if j not in used]
    if stray:
        return f"joints {', '.join(stray)} are neither actuators, rods nor the platform's ball joint"
    return _Recipe(
        actuated,
        tuple(elbow_joint),
        tuple(end_joint),
        tuple(end_frame),
        ball[0],
        platform,
        tuple(platform_frames),
        tool,
        tuple(names),
    )


def _joint_axis(model: pin.Model, j: int) -> tuple[np.ndarray, bool]:
    """Unit axis of 1-DOF joint ``j`` in its own frame and whether it is prismatic."""
    data = model.createData()
    q = pin.neutral(model)
    pin.computeJointJacobians(model, data, q)
    col = pin.getJointJacobian(model, data, j, pin.LOCAL)[:, model.joints[j].idx_v]
    lin, ang = col[:3], col[3:]
    if np.linalg.norm(ang) > 1e-12:
        if np.linalg.norm(lin) > 1e-12:
            raise ModelError(f"joint {model.names[j]!r} is neither revolute about its origin nor prismatic")
        return ang / np.linalg.norm(ang), False
    return lin / np.linalg.norm(lin), True


def _relative(model: pin.Model, data: pin.Data, ancestor: int, joint: int) -> pin.SE3:
    """Placement of ``joint``'s frame in ``ancestor``'s, from the local placements (no world rounding)."""
    out = pin.SE3.Identity()
    while joint != ancestor:
        out = data.liMi[joint] * out
        joint = int(model.parents[joint])
    return out


def _numbers(model: pin.Model, recipe: _Recipe, q: np.ndarray) -> dict[str, np.ndarray]:
    """The geometry numbers of a model with the recipe's structure (FK at any configuration ``q``:
    every number is an invariant of the rigid bodies it lives on)."""
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    rod_act = [recipe.actuated.index(int(model.parents[e])) for e in recipe.elbow_joint]
    zero = np.zeros(3)
    elbow, point, length = [], [], []
    for k in range(N_RODS):
        ej, nj = recipe.elbow_joint[k], recipe.end_joint[k]
        elbow.append(np.array(model.jointPlacements[ej].translation))
        e_in_end = _relative(model, data, ej, nj).actInv(zero)
        if recipe.end_frame[k] < 0:
            end = _relative(model, data, nj, recipe.ball_joint).translation
            point.append(_relative(model, data, recipe.ball_joint, recipe.platform_joint).actInv(zero))
        else:
            end = model.frames[recipe.end_frame[k]].placement.translation
            point.append(np.array(model.frames[recipe.platform_frames[k]].placement.translation))
        length.append(np.linalg.norm(end - e_in_end))
    return {
        "base_rotation": np.array([model.jointPlacements[j].rotation for j in recipe.actuated]),
        "base_translation": np.array([model.jointPlacements[j].translation for j in recipe.actuated]),
        "elbow": np.array(elbow),
        "platform_point": np.array(point),
        "length": np.array(length),
        "tool": np.array(model.frames[recipe.tool_frame].placement.translation),
        "rotation0": data.oMi[recipe.platform_joint].rotation.copy(),
        "rod_actuator": np.array(rod_act),
    }


def _cache(robot: Mechanism) -> dict[str, object]:
    """The mechanism's own store of what this package computed for it (geometry, recipe, rates)."""
    return robot.rod_platform_cache


def extract(robot: Mechanism, verify: bool = True) -> RodPlatform | None:
    """The rod-platform geometry of a robot, read from its Pinocchio model by structure.

    None (with a warning naming the reason, unless the model is simply not closed-loop) when
    the model is not a rod-platform mechanism or (``verify``) the geometry does not reproduce
    Pinocchio's closed-loop FK to ``VERIFY_TOL`` at home and at 8 in-limit poses. Computed
    once per robot (and per ``verify``).
    """
    store = _cache(robot)
    key = "geometry" if verify else "unverified"
    if key not in store:
        geom, reason = _extract(robot, verify)
        store[key], store[f"{key}_reason"] = geom, reason
        if geom is None and robot.closures:
            warnings.warn(f"{robot.name}: no rod-platform fast path: {reason}", stacklevel=2)
    result = store[key]
    assert result is None or isinstance(result, RodPlatform)
    return result


def why_not(robot: Mechanism) -> str:
    """Why :func:`extract` gave None for ``robot`` ("" when it gave a geometry)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        extract(robot)
    return str(_cache(robot)["geometry_reason"])


def _extract(robot: Mechanism, verify: bool) -> tuple[RodPlatform | None, str]:
    recipe = _recipe(robot)
    if isinstance(recipe, str):
        return None, recipe
    try:
        geom = _from_recipe(robot.model, recipe, robot.home)
    except ModelError as exc:
        return None, str(exc)
    _cache(robot)["recipe"] = recipe
    if verify:
        reason = _verify(robot, geom)
        if reason:
            return None, reason
    return geom, ""


def _from_recipe(model: pin.Model, recipe: _Recipe, q: np.ndarray, like: RodPlatform | None = None) -> RodPlatform:
    """The geometry of ``model``; with ``like`` its reference rotation and branch, else its own:
    the branch and the start rotation from the design pose (every joint at zero, as the URDF
    draws it), then the nominal rotation from the rod-platform solve at the home pose ``q``
    (independent of the branch Pinocchio's assembly found)."""
    nums = _numbers(model, recipe, q)
    axes = [_joint_axis(model, j) for j in recipe.actuated]
    geom = RodPlatform(
        base_rotation=nums["base_rotation"],
        base_translation=nums["base_translation"],
        axis=np.array([a for a, _ in axes]),
        prismatic=np.array([p for _, p in axes]),
        rod_actuator=nums["rod_actuator"],
        elbow=nums["elbow"],
        platform_point=nums["platform_point"],
        length=nums["length"],
        tool=nums["tool"],
        rotation0=np.eye(3) if like is None else like.rotation0,
        branch=-1.0 if like is None else like.branch,
        rod_names=recipe.names,
        actuator_names=tuple(str(model.names[j]) for j in recipe.actuated),
    )
    if like is not None:
        return geom
    idx = [model.joints[j].idx_q for j in recipe.actuated]
    data = model.createData()
    design = pin.neutral(model)
    pin.forwardKinematics(model, data, design)
    geom = replace(geom, rotation0=data.oMi[recipe.platform_joint].rotation.copy())
    side = _side(geom, design[idx][None], np.asarray(data.oMi[recipe.platform_joint].translation)[None])
    if side is not None and np.isfinite(side[0]) and side[0] != 0.0:
        geom = replace(geom, branch=float(np.sign(side[0])))
    batch, _ = _as_batch(geom)
    solved = _solve(batch, q[idx][None])
    if not solved.ok[0, 0]:
        raise ModelError("the rod-platform solve fails at the home pose (from the design pose's rotation)")
    return replace(geom, rotation0=solved.rot[0, 0].copy())


def _platform_rotations(robot: Mechanism, configs: np.ndarray) -> np.ndarray:
    joint = robot.model.frames[robot.solver.tool_frame].parentJoint
    data = robot.model.createData()
    out = []
    for c in configs:
        pin.forwardKinematics(robot.model, data, c)
        out.append(data.oMi[joint].rotation.copy())
    return np.array(out).reshape(-1, 3, 3)


_UNVERIFIABLE = "cannot verify"


def _verify(robot: Mechanism, geom: RodPlatform) -> str:
    """ "" when the geometry's FK matches Pinocchio's at home and at 8 in-limit poses, else why.

    Poses where Pinocchio's assembly has the platform more than ``MAX_TILT`` away from the
    rod-platform solution's rotation (another assembly branch) are not compared; at least
    one pose must be.
    """
    lo, hi = robot.lower, robot.upper
    span = np.minimum(hi - lo, np.where(robot.solver.prismatic, 1.0, 2.0))
    mid = np.clip(robot.home[robot.solver.actuated_idx], lo, hi)
    rng = np.random.default_rng(20261214)
    poses = mid + (rng.uniform(-0.25, 0.25, (8, len(lo))) * span)
    poses = np.vstack([robot.home[robot.solver.actuated_idx], np.clip(poses, lo, hi)])
    sol = robot.solve_fk(poses, check_limits=False)
    points, _, ok = forward(geom, poses)
    if not ok[0]:
        return "the rod-platform solve fails at home"
    usable = sol.ok.copy()
    rot_pin = _platform_rotations(robot, sol.configuration[usable])
    same = np.array([_rotation_angle(r @ geom.rotation0.T) < MAX_TILT for r in rot_pin], dtype=bool)
    usable[np.flatnonzero(usable)[~same]] = False
    if not usable.any():
        return f"{_UNVERIFIABLE}: Pinocchio's closed-loop FK assembles no check pose on the home branch"
    if (usable & ~ok).any():
        return f"the rod-platform solve fails at pose {poses[np.flatnonzero(usable & ~ok)[0]]} that Pinocchio assembles"
    gap = np.abs(points[usable] - sol.value[usable]).max()
    if gap > VERIFY_TOL:
        return f"rod-platform FK differs from Pinocchio's closed-loop FK by {gap:.3g} m"
    return ""


def geometry_of(robot: Mechanism, model: pin.Model) -> RodPlatform:
    """The geometry of another model with ``robot``'s rod-platform structure (a variant)."""
    if extract(robot) is None:
        raise ModelError(f"{robot.name}: not a rod-platform model ({why_not(robot)})")
    recipe = _cache(robot)["recipe"]
    assert isinstance(recipe, _Recipe)
    if model.njoints != robot.model.njoints or model.nframes != robot.model.nframes:
        raise ModelError("the model's structure differs from the robot's")
    return _from_recipe(model, recipe, robot.home, like=extract(robot))
