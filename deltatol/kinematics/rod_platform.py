"""Exact, vectorised kinematics of rod-platform (Delta-type) closed-loop models.

A Delta built of two-rod parallelograms is, kinematically, six distance constraints

    |p + R b_k - X_a(k)(q) e_k| = l_k,   k = 1..6,

between an elbow point ``e_k`` carried by actuator ``a(k)`` (a revolute hip or a prismatic
slider hung from the fixed base) and a point ``b_k`` of the platform, whose pose ``(p, R)``
is the unknown. With equal rods and equal spacings ``R`` stays the nominal rotation (the
closed form of :mod:`deltatol.kinematics.closed_form`); otherwise the platform tilts slightly.

:func:`extract` reads this geometry from a Pinocchio model by its structure (never by the
robot's name) and verifies it against Pinocchio's closed-loop FK; :func:`forward` solves the
six constraints by Newton over a batch of poses and of as-built geometries at once;
:func:`jacobian` and :func:`geometry_jacobian` differentiate the solution implicitly;
:func:`parameter_rates` and :func:`perturbed` map description parameters to geometries.
Pure numpy (Pinocchio only to read the model); SI units; no I/O.
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from deltatol.description.structure import build_model
from deltatol.errors import ClosedFormError, ModelError
from deltatol.kinematics.closed_form import DeltaGeometry

if TYPE_CHECKING:
    from deltatol.kinematics.robot import Robot

N_RODS = 6
COINCIDE_TOL = 1e-12  # [m] joint origins meeting at one point
VERIFY_TOL = 1e-9  # [m] agreement with Pinocchio's closed-loop FK required by extract()
RESIDUAL_TOL = 1e-13  # [m] rod-length residual accepted as converged
MAX_TILT = np.radians(5.0)  # [rad] platform rotation allowed away from the nominal one
MAX_NEWTON = 30
_STEP_TOL = 1e-11  # [m or rad] Newton step under which a row that meets RESIDUAL_TOL stops
_POLISHED = 1e-14  # [m per m of rod] residual at which a row stops at once
_CHUNK_ROWS = 1 << 15  # rows (variant x pose) solved at once: bounded memory, cache-friendly
#: blocks of the geometry vector, in order (base rotations as world rotation increments)
GEOMETRY_BLOCKS = ("elbow", "platform_point", "length", "base_translation", "base_rotation", "tool")


@dataclass(frozen=True)
class RodPlatform:
    """Geometry of a rod-platform mechanism [m, rad]; float arrays may carry leading batch axes.

    Attributes:
        base_rotation: (..., A, 3, 3) rotation of each actuator's joint frame at q = 0 (world).
        base_translation: (..., A, 3) origin of each actuator's joint frame (world) [m].
        axis: (A, 3) actuator axis in its joint frame (unit).
        prismatic: (A,) True for a prismatic actuator (else revolute about ``axis`` through the origin).
        rod_actuator: (6,) actuator index of each rod.
        elbow: (..., 6, 3) each rod's elbow point in its actuator's joint (child) frame [m].
        platform_point: (..., 6, 3) each rod's far end in the platform frame [m].
        length: (..., 6) rod lengths, elbow to far end [m].
        tool: (..., 3) the tool point in the platform frame [m].
        rotation0: (3, 3) nominal platform rotation at home (world).
        branch: +1 or -1: side of the plane of the three actuators' sphere centres the platform
            lies on at home (used for the start guess and to reject the mirror assembly).
        rod_names: which closure (or ``platform``) each rod is.
        actuator_names: the actuated joints, in ``q``'s column order.
    """

    base_rotation: np.ndarray
    base_translation: np.ndarray
    axis: np.ndarray
    prismatic: np.ndarray
    rod_actuator: np.ndarray
    elbow: np.ndarray
    platform_point: np.ndarray
    length: np.ndarray
    tool: np.ndarray
    rotation0: np.ndarray
    branch: float = -1.0
    rod_names: tuple[str, ...] = ()
    actuator_names: tuple[str, ...] = ()

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Leading batch axes of the geometry arrays (``()`` for one geometry)."""
        return tuple(self.length.shape[:-1])

    @property
    def n_actuated(self) -> int:
        return int(self.axis.shape[0])

    @property
    def size(self) -> int:
        """Length of the geometry vector (:func:`geometry_vector`)."""
        return sum(int(np.prod(s)) for s in _block_shapes(self).values())

    def __getitem__(self, index: object) -> RodPlatform:
        """One geometry (or a sub-batch) of a batch."""
        if not self.batch_shape:
            raise IndexError("not a batch of geometries")
        return replace(self, **{f: getattr(self, f)[index] for f in _BATCHED})


_BATCHED = ("base_rotation", "base_translation", "elbow", "platform_point", "length", "tool")


def block_rows(geom: RodPlatform, block: str) -> slice:
    """The rows of :func:`geometry_vector` that hold ``block`` (one of ``GEOMETRY_BLOCKS``)."""
    start = 0
    for name, shape in _block_shapes(geom).items():
        size = int(np.prod(shape))
        if name == block:
            return slice(start, start + size)
        start += size
    raise ModelError(f"unknown geometry block {block!r}; the blocks are {', '.join(GEOMETRY_BLOCKS)}")


def _block_shapes(geom: RodPlatform) -> dict[str, tuple[int, ...]]:
    a = geom.n_actuated
    return {
        "elbow": (N_RODS, 3),
        "platform_point": (N_RODS, 3),
        "length": (N_RODS,),
        "base_translation": (a, 3),
        "base_rotation": (a, 3),
        "tool": (3,),
    }


def geometry_names(geom: RodPlatform) -> list[str]:
    """Names of the geometry vector's entries, e.g. ``elbow[2].x``, ``base_rotation[0].z``."""
    names = []
    for block, shape in _block_shapes(geom).items():
        if len(shape) == 1 and block != "tool":
            names += [f"{block}[{i}]" for i in range(shape[0])]
        elif block == "tool":
            names += [f"tool.{c}" for c in "xyz"]
        else:
            names += [f"{block}[{i}].{c}" for i in range(shape[0]) for c in "xyz"]
    return names


# ----------------------------------------------------------------------------- extraction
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


def _recipe(robot: Robot) -> _Recipe | str:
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


def _cache(robot: Robot) -> dict[str, object]:
    store = robot.__dict__.setdefault("_rod_platform_cache", {})
    assert isinstance(store, dict)
    return store


def extract(robot: Robot, verify: bool = True) -> RodPlatform | None:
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


def why_not(robot: Robot) -> str:
    """Why :func:`extract` gave None for ``robot`` ("" when it gave a geometry)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        extract(robot)
    return str(_cache(robot)["geometry_reason"])


def _extract(robot: Robot, verify: bool) -> tuple[RodPlatform | None, str]:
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


def _platform_rotations(robot: Robot, configs: np.ndarray) -> np.ndarray:
    joint = robot.model.frames[robot.solver.tool_frame].parentJoint
    data = robot.model.createData()
    out = []
    for c in configs:
        pin.forwardKinematics(robot.model, data, c)
        out.append(data.oMi[joint].rotation.copy())
    return np.array(out).reshape(-1, 3, 3)


_UNVERIFIABLE = "cannot verify"


def _verify(robot: Robot, geom: RodPlatform) -> str:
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
    warm = robot._warm.copy()
    try:
        sol = robot.solve_fk(poses, check_limits=False)
    finally:
        robot._warm = warm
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


def geometry_of(robot: Robot, model: pin.Model) -> RodPlatform:
    """The geometry of another model with ``robot``'s rod-platform structure (a variant)."""
    if extract(robot) is None:
        raise ModelError(f"{robot.name}: not a rod-platform model ({why_not(robot)})")
    recipe = _cache(robot)["recipe"]
    assert isinstance(recipe, _Recipe)
    if model.njoints != robot.model.njoints or model.nframes != robot.model.nframes:
        raise ModelError("the model's structure differs from the robot's")
    return _from_recipe(model, recipe, robot.home, like=extract(robot))


# ----------------------------------------------------------------------------- kinematics
def _rodrigues(w: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of rotation vectors ``w`` (..., 3)."""
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    k = _skew(w)
    return np.eye(3) + a * k + b * (k @ k)


def _skew(w: np.ndarray) -> np.ndarray:
    out = np.zeros((*w.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -w[..., 2], w[..., 1]
    out[..., 1, 0], out[..., 1, 2] = w[..., 2], -w[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -w[..., 1], w[..., 0]
    return out


def _rotation_angle(r: np.ndarray) -> np.ndarray:
    return np.arccos(np.clip((np.trace(r, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0))


@dataclass(frozen=True)
class _Arms:
    """Per-variant world vectors (B, 6, 3) of the rods' elbows: ``E = w + c u + s v`` with
    ``c, s = cos q, sin q`` for a revolute actuator, ``c, s = q, 0`` for a prismatic one."""

    w: np.ndarray
    u: np.ndarray
    v: np.ndarray


def _arms(geom: RodPlatform) -> _Arms:
    act = geom.rod_actuator
    rot = geom.base_rotation[:, act]  # (B, 6, 3, 3)
    trans = geom.base_translation[:, act]
    axis = geom.axis[act]  # (6, 3)
    e = geom.elbow
    r_axis = np.einsum("bkij,kj->bki", rot, axis)
    r_e = np.einsum("bkij,bkj->bki", rot, e)
    along = np.einsum("kj,bkj->bk", axis, e)[..., None] * r_axis
    r_ae = np.einsum("bkij,bkj->bki", rot, np.cross(axis[None], e))
    pris = geom.prismatic[act][None, :, None]
    return _Arms(
        np.where(pris, trans + r_e, trans + along),
        np.where(pris, r_axis, r_e - along),
        np.where(pris, 0.0, r_ae),
    )


def _cos_sin(geom: RodPlatform, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-actuator ``c, s`` (N, A) of the elbow formula."""
    if geom.prismatic.all():
        return q, np.zeros_like(q)
    c, s = np.cos(q), np.sin(q)
    if geom.prismatic.any():
        c, s = np.where(geom.prismatic, q, c), np.where(geom.prismatic, 0.0, s)
    return c, s


def _elbows(geom: RodPlatform, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World elbow points (B, N, 6, 3), their d/dq (B, N, 6, 3) and the vectors hip -> elbow (B, N, 6, 3).

    ``geom`` carries one batch axis B (possibly 1); ``q`` is (N, A).
    """
    arms = _arms(geom)
    act = geom.rod_actuator
    c, s = _cos_sin(geom, q)
    ck, sk = c[None, :, act, None], s[None, :, act, None]
    u, v = arms.u[:, None], arms.v[:, None]
    points = arms.w[:, None] + ck * u + sk * v
    pris = geom.prismatic[act][None, None, :, None]
    rev_d = np.cos(q)[None, :, act, None] * v - np.sin(q)[None, :, act, None] * u
    d_points = np.where(pris, np.broadcast_to(u, points.shape), rev_d)
    trans = geom.base_translation[:, act][:, None]
    return points, d_points, points - trans


def _as_batch(geom: RodPlatform) -> tuple[RodPlatform, tuple[int, ...]]:
    shape = geom.batch_shape
    flat = {f: getattr(geom, f).reshape(-1, *getattr(geom, f).shape[len(shape) :]) for f in _BATCHED}
    return replace(geom, **flat), shape


def _groups(geom: RodPlatform) -> list[np.ndarray] | None:
    groups = [np.flatnonzero(geom.rod_actuator == a) for a in range(geom.n_actuated)]
    return groups if len(groups) == 3 and all(g.size for g in groups) else None


def _centres(
    geom: RodPlatform, q: np.ndarray, arms: _Arms | None = None, cs: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[np.ndarray, ...] | None:
    """Sphere centres (B, N, 3, 3) and radii (B, 1, 3) of the equal-rod approximation (each
    actuator's rods averaged; exact for a parallelogram of equal rods), and each rod's offset
    from its actuator's average, (B, 6, 3) three times: ``E_k - R0 b_k = C_a + dw + c du + s dv``."""
    groups = _groups(geom)
    if groups is None:
        return None
    arms = _arms(geom) if arms is None else arms
    rb = np.einsum("ij,bkj->bki", geom.rotation0, geom.platform_point)  # (B, 6, 3)
    act = geom.rod_actuator
    means = []
    for vec in (arms.w - rb, arms.u, arms.v):
        mean = np.stack([vec[:, g].mean(axis=1) for g in groups], axis=1)  # (B, 3, 3)
        means.append((mean, vec - mean[:, act]))
    (w, dw), (u, du), (v, dv) = means
    c, s = _cos_sin(geom, q) if cs is None else cs
    centres = w[:, None] + c[None, :, :, None] * u[:, None] + s[None, :, :, None] * v[:, None]
    radii = np.stack([geom.length[:, g].mean(axis=1) for g in groups], axis=1)[:, None]
    return centres, radii, dw, du, dv


@dataclass(frozen=True)
class Spheres:
    """The three-sphere form of a batch of geometries whose legs are parallelograms of equal
    rods: at a pose the platform keeps ``rotation0`` and its origin is at distance ``radius[a]``
    from ``W[a] + c U[a] + s V[a]`` (``c, s = cos q_a, sin q_a``, or ``q_a, 0`` when prismatic).

    Attributes:
        w, u, v: (B, 3, 3) per actuator [m].
        radius: (B, 3) rod length per actuator [m].
        tool: (B, 3) the tool offset from the platform origin, world [m].
    """

    w: np.ndarray
    u: np.ndarray
    v: np.ndarray
    radius: np.ndarray
    tool: np.ndarray


def spheres(geom: RodPlatform, tol: float = 1e-12) -> Spheres | None:
    """The three-sphere form of a batch (B) of geometries, or None where some leg is not a
    parallelogram of equal rods (each rod's ``E_k - R0 b_k`` and length the same as its
    actuator's other rods, to ``tol`` [m] per metre of the longest rod)."""
    groups = _groups(geom)
    if groups is None or len({g.size for g in groups}) != 1:
        return None
    arms = _arms(geom)
    rb = np.einsum("ij,bkj->bki", geom.rotation0, geom.platform_point)
    scale = tol * max(1.0, float(np.abs(geom.length).max()))
    parts = []
    for vec in (arms.w - rb, arms.u, arms.v, geom.length[..., None]):
        per_leg = np.stack([vec[:, g] for g in groups], axis=1)  # (B, 3, rods, d)
        if np.abs(per_leg - per_leg[:, :, :1]).max() > scale:
            return None
        parts.append(per_leg[:, :, 0])
    w, u, v, radius = parts
    tool = np.einsum("ij,bj->bi", geom.rotation0, geom.tool)
    return Spheres(w, u, v, radius[..., 0], tool)


def _side(geom: RodPlatform, q: np.ndarray, p: np.ndarray) -> np.ndarray | None:
    """Signed height (N,) of platform origins ``p`` over the plane of the sphere centres (one geometry)."""
    batch, _ = _as_batch(geom)
    cr = _centres(batch, q)
    if cr is None:
        return None
    return _height(cr[0][0], p)


def _height(c: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Signed distances (...) of points ``p`` (..., 3) from the planes through centres ``c`` (..., 3, 3)."""
    n = np.cross(c[..., 1, :] - c[..., 0, :], c[..., 2, :] - c[..., 0, :])
    return np.einsum("...i,...i->...", p - c[..., 0, :], n) / np.linalg.norm(n, axis=-1)


def _guess(geom: RodPlatform, cr: tuple[np.ndarray, ...] | None) -> np.ndarray:
    """Platform origins (B, N, 3) from three spheres (the equal-rod closed form), on the home side."""
    if cr is None:
        raise ModelError("the start guess needs three actuators with rods each; pass start=")
    c, rad = cr[0], cr[1]
    c1, c2, c3 = c[..., 0, :], c[..., 1, :], c[..., 2, :]
    r1, r2, r3 = rad[..., 0], rad[..., 1], rad[..., 2]
    ex = c2 - c1
    d = np.sqrt(np.einsum("...j,...j->...", ex, ex))
    ex = ex / d[..., None]
    v = c3 - c1
    i = np.einsum("...j,...j->...", ex, v)
    ey = v - i[..., None] * ex
    j = np.sqrt(np.einsum("...j,...j->...", ey, ey))
    ey = ey / j[..., None]
    ez = np.cross(ex, ey)
    x = (r1**2 - r2**2 + d**2) / (2 * d)
    y = (r1**2 - r3**2 + i**2 + j**2 - 2 * i * x) / (2 * j)
    z = np.sqrt(np.maximum(r1**2 - x**2 - y**2, 0.0))
    z *= geom.branch  # ez is along the normal of the centres' plane: the height's sign is the branch
    return c1 + x[..., None] * ex + y[..., None] * ey + z[..., None] * ez


@dataclass(frozen=True)
class _Solved:
    p: np.ndarray  # (B, N, 3) platform origin
    rot: np.ndarray  # (B, N, 3, 3)
    ok: np.ndarray  # (B, N)
    moved: np.ndarray  # flat rows whose rotation is not rotation0 (Newton or start rows)


def _turn(rot: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """``R b_k`` (n, 6, 3) for rotations (n, 3, 3) and points (n, 6, 3), without einsum's overhead."""
    return (
        pts[..., 0, None] * rot[:, None, :, 0]
        + pts[..., 1, None] * rot[:, None, :, 1]
        + pts[..., 2, None] * rot[:, None, :, 2]
    )


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _newton(
    active: np.ndarray,
    failed: np.ndarray,
    p_f: np.ndarray,
    rot_f: np.ndarray,
    arms: _Arms,
    c: np.ndarray,
    s: np.ndarray,
    geom: RodPlatform,
    n_poses: int,
) -> None:
    """Newton on flat rows ``active``, in place on ``p_f`` (R, 3), ``rot_f`` (R, 3, 3) and ``failed``.

    Unknowns: the platform origin and a world rotation increment (``R <- exp([w]) R``); the
    rows still iterating are kept compact and written back as they finish. A row stops when
    its rod-length residual is near the rounding floor (``_POLISHED`` per metre of the longest
    rod), or under ``RESIDUAL_TOL`` after a step under ``_STEP_TOL`` (one polishing step past
    quadratic convergence).
    """
    act = geom.rod_actuator
    bi, ni = active // n_poses, active % n_poses
    el = arms.w[bi] + c[ni][:, act, None] * arms.u[bi] + s[ni][:, act, None] * arms.v[bi]  # (n, 6, 3)
    pts, lens = geom.platform_point[bi], geom.length[bi]
    rows, p, rot = active, p_f[active], rot_f[active]
    last = np.full(rows.size, np.inf)
    polished = _POLISHED * max(1.0, float(geom.length.max()))  # near the rounding floor of |d| - l
    for _ in range(MAX_NEWTON + 1):
        rb = _turn(rot, pts)
        d = p[:, None, :] + rb - el
        sq = (d * d).sum(axis=-1)
        res = np.abs(np.sqrt(sq) - lens).max(axis=1)
        done = (res < polished) | ((res < RESIDUAL_TOL) & (last < _STEP_TOL))
        bad = ~np.isfinite(res)
        finish = done | bad
        if finish.any():
            p_f[rows[finish]], rot_f[rows[finish]] = p[finish], rot[finish]
            failed[rows[bad]] = True
            keep = ~finish
            rows, p, rot, el, pts, lens = rows[keep], p[keep], rot[keep], el[keep], pts[keep], lens[keep]
            rb, d, sq = rb[keep], d[keep], sq[keep]
        if rows.size == 0:
            return
        f = 0.5 * (sq - lens**2)
        jac = np.concatenate([d, _cross(rb, d)], axis=-1)  # (n, 6, 6)
        try:
            step = np.linalg.solve(jac, -f[..., None])[..., 0]
        except np.linalg.LinAlgError:  # some singular rows: solve the others, fail these
            singular = ~(np.abs(np.linalg.det(jac)) > 1e-300)
            step = np.full((rows.size, 6), np.nan)
            if (~singular).any():
                step[~singular] = np.linalg.solve(jac[~singular], -f[~singular][..., None])[..., 0]
        p = p + step[:, :3]
        rot = _rodrigues(step[:, 3:]) @ rot
        last = np.abs(step).max(axis=1)
        last[~np.isfinite(last)] = np.inf
        p[~np.isfinite(step).all(axis=1)] = np.nan  # a singular row fails at the next check
    p_f[rows], rot_f[rows] = p, rot
    failed[rows] = True


def _solve(
    geom: RodPlatform,
    q: np.ndarray,
    start: tuple[np.ndarray, np.ndarray] | None = None,
    cs: tuple[np.ndarray, np.ndarray] | None = None,
) -> _Solved:
    """Newton on the six rod constraints; ``geom`` has one batch axis B, ``q`` is (N, A); ``cs``
    the poses' :func:`_cos_sin` when already known."""
    arms = _arms(geom)
    act = geom.rod_actuator
    cs = _cos_sin(geom, q) if cs is None else cs
    c, s = cs
    b_n, n_poses = geom.length.shape[0], q.shape[0]
    shape = (b_n, n_poses)
    centres = _centres(geom, q, arms, cs)
    pts, lens = geom.platform_point, geom.length
    # d_k = p + R b_k - E_k, E_k = w_k + c u_k + s v_k
    ck, sk = c[None, :, act, None], s[None, :, act, None]
    if start is None and centres is not None:
        p = _guess(geom, centres)
        rot = np.empty((*shape, 3, 3))
        rot[:] = geom.rotation0
        # rod k of actuator a: d_k = (p - C_a) - (dw_k + c du_k + s dv_k); du = dv = 0 for parallelograms
        _, _, dw, du, dv = centres
        d = (p[:, :, None, :] - centres[0])[:, :, act] - dw[:, None]
        if du.any():
            d -= ck * du[:, None]
        if dv.any():
            d -= sk * dv[:, None]
    else:
        if start is None:
            raise ModelError("the start guess needs three actuators with rods each; pass start=")
        rot = np.array(np.broadcast_to(start[1], (*shape, 3, 3)), dtype=float)
        p = np.broadcast_to(start[0], (*shape, 3)) - np.einsum("bnij,bj->bni", rot, geom.tool)
        d = p[..., None, :] + np.einsum("bnij,bkj->bnki", rot, pts) - arms.w[:, None]
        d -= ck * arms.u[:, None]
        d -= sk * arms.v[:, None]
    sq = np.einsum("bnki,bnki->bnk", d, d)
    # |d| - l = (|d|^2 - l^2) / (|d| + l): compared with the shortest rod's 2 l, a little stricter
    err = (np.abs(sq - lens[:, None] ** 2).max(axis=-1) / (2 * lens.min(axis=-1)[:, None])).reshape(-1)
    active = np.flatnonzero(~(err < RESIDUAL_TOL))  # NaN rows are active too, and fail
    checked = active if start is None else np.arange(b_n * n_poses)
    failed = np.zeros(b_n * n_poses, dtype=bool)
    p_f, rot_f = p.reshape(-1, 3).copy(), rot.reshape(-1, 3, 3)
    if active.size:
        _newton(active, failed, p_f, rot_f, arms, c, s, geom, n_poses)
    if checked.size:  # Newton may have tilted the platform away or crossed to the mirror assembly
        tilt = _rotation_angle(rot_f[checked] @ geom.rotation0.T)
        failed[checked[~(tilt < MAX_TILT)]] = True
        if centres is not None:
            height = _height(centres[0].reshape(-1, 3, 3)[checked], p_f[checked])
            failed[checked[np.sign(height) != geom.branch]] = True
    return _Solved(p_f.reshape(*shape, 3), rot_f.reshape(*shape, 3, 3), ~failed.reshape(shape), checked)


_Pair = tuple[np.ndarray, np.ndarray]
_Chunk = Callable[[RodPlatform, np.ndarray, "_Pair | None", _Pair], list[np.ndarray]]


def _run(
    geom: RodPlatform, q: object, fn: _Chunk, start: tuple[np.ndarray, np.ndarray] | None = None
) -> list[np.ndarray]:
    """Apply ``fn(geometry chunk (B batch), poses, start chunk)`` over chunks of variants x poses.

    Outputs have the geometry's batch shape, then the poses, then ``fn``'s trailing axes.
    """
    qa = np.atleast_2d(np.asarray(q, dtype=float))
    if qa.ndim != 2 or qa.shape[-1] != geom.n_actuated:
        raise ModelError(f"q has shape {qa.shape}; the model has {geom.n_actuated} actuators: (N, {geom.n_actuated})")
    batch, shape = _as_batch(geom)
    if not shape:
        batch = replace(batch, **{f: getattr(batch, f).reshape(1, *getattr(geom, f).shape) for f in _BATCHED})
    b_n, n = batch.length.shape[0], qa.shape[0]
    per = max(1, _CHUNK_ROWS // max(n, 1))
    n_step = n if per > 1 else _CHUNK_ROWS
    st_p = st_r = None
    if start is not None:
        st_p = np.broadcast_to(start[0], (*(shape or (1,)), n, 3)).reshape(b_n, n, 3)
        st_r = np.broadcast_to(start[1], (*(shape or (1,)), n, 3, 3)).reshape(b_n, n, 3, 3)
    out: list[np.ndarray] = []
    trig = {n_lo: _cos_sin(geom, qa[n_lo : n_lo + n_step]) for n_lo in range(0, n, n_step)}  # once per pose chunk
    for lo in range(0, b_n, per):
        chunk = batch[lo : lo + per]
        for n_lo in range(0, n, n_step):
            sub = slice(n_lo, n_lo + n_step)
            st = None if st_p is None or st_r is None else (st_p[lo : lo + per, sub], st_r[lo : lo + per, sub])
            results = fn(chunk, qa[sub], st, trig[n_lo])
            if not out:
                out = [np.empty((b_n, n, *r.shape[2:]), dtype=r.dtype) for r in results]
            for o, r in zip(out, results, strict=True):
                o[lo : lo + per, sub] = r
    return [o.reshape(*shape, *o.shape[1:]) if shape else o[0] for o in out]


def forward(
    geom: RodPlatform, q: object, start: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tool points, platform rotations and ok flags at poses ``q`` (N, A).

    With a batch of geometries (leading shape ``S``), every geometry at every pose: outputs
    (S..., N, 3), (S..., N, 3, 3), (S..., N). ``start`` = (tool points, rotations) broadcastable
    to the outputs starts Newton there instead of the equal-rod closed-form guess. A row is ok
    when the six rod lengths are met to ``RESIDUAL_TOL`` on the home side of the base, with the
    platform within ``MAX_TILT`` of its nominal rotation; other rows are NaN.
    """

    def fn(chunk: RodPlatform, qc: np.ndarray, st: _Pair | None, cs: _Pair) -> list[np.ndarray]:
        s = _solve(chunk, qc, st, cs)
        t = s.p + (chunk.tool @ chunk.rotation0.T)[:, None]
        if s.moved.size:
            rows, tool = s.moved, chunk.tool[s.moved // qc.shape[0]]
            turned = np.einsum("nij,nj->ni", s.rot.reshape(-1, 3, 3)[rows], tool)
            t.reshape(-1, 3)[rows] = s.p.reshape(-1, 3)[rows] + turned
        t[~s.ok] = np.nan
        s.rot[~s.ok] = np.nan
        return [t, s.rot, s.ok]

    points, rotations, ok = _run(geom, q, fn, start)
    return points, rotations, ok


def _rods(s: _Solved, chunk: RodPlatform, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rod vectors d (elbow -> platform point), R b, d elbow / dq and hip -> elbow, all (B, N, 6, 3)."""
    elbows, d_elbow, arm = _elbows(chunk, q)
    rb = np.einsum("bnij,bkj->bnki", s.rot, chunk.platform_point)
    return s.p[..., None, :] + rb - elbows, rb, d_elbow, arm


def _implicit(s: _Solved, d: np.ndarray, rb: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """d(p, theta) = -A^-1 rhs for constraint derivatives ``rhs`` (B, N, 6, m): (B, N, 3, m) twice."""
    jac = np.concatenate([d, np.cross(rb, d)], axis=-1)
    jac = np.where(s.ok[..., None, None], jac, np.eye(6))
    x = -np.linalg.solve(jac, rhs)
    x[~s.ok] = np.nan
    return x[..., :3, :], x[..., 3:, :]


def jacobian(geom: RodPlatform, q: object) -> np.ndarray:
    """d tool point / d actuated joints (S..., N, 3, A) by implicit differentiation of the rod constraints."""

    def fn(chunk: RodPlatform, qc: np.ndarray, st: _Pair | None, cs: _Pair) -> list[np.ndarray]:
        s = _solve(chunk, qc, None, cs)
        d, rb, d_elbow, _ = _rods(s, chunk, qc)
        a_n = chunk.n_actuated
        onehot = (chunk.rod_actuator[:, None] == np.arange(a_n)[None]).astype(float)  # (6, A)
        rhs = -np.einsum("bnki,bnki->bnk", d, d_elbow)[..., None] * onehot  # (B, N, 6, A)
        dp, dth = _implicit(s, d, rb, rhs)
        c = np.einsum("bnij,bj->bni", s.rot, chunk.tool)
        return [dp + np.cross(dth, c[..., None, :], axisa=-2, axisb=-1, axisc=-2)]

    return _run(geom, q, fn)[0]


def geometry_jacobian(geom: RodPlatform, q: object) -> np.ndarray:
    """d(tool point, platform rotation) / d(geometry vector) (S..., N, 6, m), actuators held.

    The geometry vector is :func:`geometry_vector`'s: elbows, platform points, lengths, base
    translations, base rotation increments (world frame, ``R <- exp([w]) R``), tool point.
    Rows 0-2: tool point [m per unit]; rows 3-5: platform rotation increment (world) [rad per unit].
    """

    def fn(chunk: RodPlatform, qc: np.ndarray, st: _Pair | None, cs: _Pair) -> list[np.ndarray]:
        s = _solve(chunk, qc, None, cs)
        d, rb, _, arm = _rods(s, chunk, qc)
        a_n = chunk.n_actuated
        b_n, n = s.ok.shape
        act = chunk.rod_actuator
        eye6 = np.eye(N_RODS)
        # elbow e_k: d elbow_world = R_a Rot(q) de  -> df = -d^T R_a Rot(q) de
        rot_a = chunk.base_rotation[:, act]  # (B, 6, 3, 3)
        axis = chunk.axis[act]
        qk = qc[:, act]  # (N, 6)
        rot_q = _rodrigues(axis[None] * qk[..., None])  # (N, 6, 3, 3)
        rot_q = np.where(chunk.prismatic[act][None, :, None, None], np.eye(3), rot_q)
        full = np.einsum("bkij,nkjl->bnkil", rot_a, rot_q)  # (B, N, 6, 3, 3)
        g_e = -np.einsum("bnki,bnkil->bnkl", d, full)  # (B, N, 6, 3)
        g_b = np.einsum("bnki,bnil->bnkl", d, s.rot)
        g_l = -np.broadcast_to(chunk.length[:, None], (b_n, n, N_RODS))
        g_t = -d
        g_w = -np.cross(arm, d)
        blocks = [
            (g_e[..., :, None, :] * eye6[:, :, None]).reshape(b_n, n, N_RODS, 18),
            (g_b[..., :, None, :] * eye6[:, :, None]).reshape(b_n, n, N_RODS, 18),
            g_l[..., None] * eye6,
        ]
        onehot = (act[:, None] == np.arange(a_n)[None]).astype(float)  # (6, A)
        for g in (g_t, g_w):
            blocks.append((g[..., None, :] * onehot[None, None, :, :, None]).reshape(b_n, n, N_RODS, 3 * a_n))
        blocks.append(np.zeros((b_n, n, N_RODS, 3)))
        rhs = np.concatenate(blocks, axis=-1)
        dp, dth = _implicit(s, d, rb, rhs)
        c = np.einsum("bnij,bj->bni", s.rot, chunk.tool)
        dt = dp + np.cross(dth, c[..., None, :], axisa=-2, axisb=-1, axisc=-2)
        dt[..., -3:] += s.rot
        return [np.concatenate([dt, dth], axis=-2)]

    return _run(geom, q, fn)[0]


@dataclass(frozen=True)
class PoseFrames:
    """One geometry solved at poses: what the compiled error-model kernels start from.

    Attributes:
        elbow: (N, 6, 3) world elbow points [m].
        hip: (6, 3) each rod's actuator-frame origin (world) [m].
        frames: (N, 6, 3, 3) each rod's actuator frame at the pose (world), which carries the
            elbow's joint-frame coordinates.
        platform: (N, 3) platform origins [m]; rotation: (N, 3, 3) platform rotations.
        points: (N, 3) tool points [m] (NaN where not solved); ok: (N,) solved.
    """

    elbow: np.ndarray
    hip: np.ndarray
    frames: np.ndarray
    platform: np.ndarray
    rotation: np.ndarray
    points: np.ndarray
    ok: np.ndarray


def pose_frames(geom: RodPlatform, q: object) -> PoseFrames:
    """The nominal solution of one geometry at poses ``q`` (N, A), with each rod's frames."""
    if geom.batch_shape:
        raise ModelError("pose_frames() takes one geometry, not a batch")
    qa = np.atleast_2d(np.asarray(q, dtype=float))
    if qa.ndim != 2 or qa.shape[-1] != geom.n_actuated:
        raise ModelError(f"q has shape {qa.shape}; the model has {geom.n_actuated} actuators: (N, {geom.n_actuated})")
    from deltatol.analysis.rod_platform_kernels import rod_frames  # numba: imported when first needed

    batch = replace(geom, **{f: getattr(geom, f)[None] for f in _BATCHED})
    p = np.empty((len(qa), 3))
    rot = np.empty((len(qa), 3, 3))
    ok = np.empty(len(qa), dtype=bool)
    for lo in range(0, len(qa), _CHUNK_ROWS):
        sub = slice(lo, lo + _CHUNK_ROWS)
        solved = _solve(batch, qa[sub])
        p[sub], rot[sub], ok[sub] = solved.p[0], solved.rot[0], solved.ok[0]
    act = geom.rod_actuator
    arms = _arms(batch)
    elbow, frames = rod_frames(
        np.ascontiguousarray(qa), act.astype(np.int64), np.ascontiguousarray(geom.base_rotation[act]),
        np.ascontiguousarray(geom.axis[act]), np.ascontiguousarray(geom.prismatic[act]),
        np.ascontiguousarray(arms.w[0]), np.ascontiguousarray(arms.u[0]), np.ascontiguousarray(arms.v[0]),
    )  # fmt: skip
    points = p + np.einsum("nij,j->ni", rot, geom.tool)
    points[~ok] = np.nan
    return PoseFrames(elbow, geom.base_translation[act].copy(), frames, p, rot, points, ok)


# ----------------------------------------------------------------------------- parameters
def geometry_vector(geom: RodPlatform) -> np.ndarray:
    """(S..., m) the geometry's numbers (base rotations as zero increments), :func:`geometry_names` order."""
    shape = geom.batch_shape
    parts = []
    for block in GEOMETRY_BLOCKS:
        if block == "base_rotation":
            parts.append(np.zeros((*shape, 3 * geom.n_actuated)))
        else:
            parts.append(getattr(geom, block).reshape(*shape, -1))
    return np.concatenate(parts, axis=-1)


def displaced(geom: RodPlatform, delta: np.ndarray) -> RodPlatform:
    """Geometries (M batch) with geometry-vector changes ``delta`` (M, m) applied to one geometry."""
    if geom.batch_shape:
        raise ModelError("displaced() takes one geometry, not a batch")
    delta = np.atleast_2d(delta)
    m = delta.shape[0]
    out: dict[str, Any] = {}
    col = 0
    for block, shape in _block_shapes(geom).items():
        size = int(np.prod(shape))
        part = delta[:, col : col + size].reshape(m, *shape)
        col += size
        if block == "base_rotation":
            out[block] = _rodrigues(part) @ geom.base_rotation[None]
        else:
            out[block] = getattr(geom, block)[None] + part
    return replace(geom, **out)


def _difference(a: RodPlatform, b: RodPlatform) -> np.ndarray:
    """Geometry-vector difference a - b (rotations as world increments log(R_a R_b^T)); entries
    at or under ``_ROUNDING`` are rounding of the two expansions and taken as zero (a rotation
    rate of 1e-14 rad/m would otherwise switch on the kernels' base-rotation terms)."""
    d = geometry_vector(a) - geometry_vector(b)
    start = sum(int(np.prod(s)) for k, s in _block_shapes(a).items() if GEOMETRY_BLOCKS.index(k) < 4)
    rot = [pin.log3(ra @ rb.T) for ra, rb in zip(a.base_rotation, b.base_rotation, strict=True)]
    d[start : start + 3 * a.n_actuated] = np.concatenate(rot)
    d[np.abs(d) <= _ROUNDING] = 0.0
    return d


_RATE_STEP = {"length": 1e-3, "offset": 1e-3, "angle": 1e-5}  # [m], [m], [rad]
_AFFINE_TOL = 1e-12  # second difference [m or rad] under which a parameter counts as affine
_ROUNDING = 1e-13  # geometry differences [m or rad] at or under this are the expansions' rounding


@dataclass(frozen=True)
class ParameterRates:
    """d(geometry vector)/d(parameters) of a rod-platform robot.

    Attributes:
        names: the parameters (columns).
        matrix: (m, k) rates [geometry unit per parameter unit].
        affine: (k,) True where the parameter enters the geometry affinely (exact rates).
        curvature: (k,) largest second difference seen [per unit squared].
    """

    names: tuple[str, ...]
    matrix: np.ndarray
    affine: np.ndarray
    curvature: np.ndarray

    @property
    def affine_names(self) -> list[str]:
        return [n for n, a in zip(self.names, self.affine, strict=True) if a]

    @property
    def inert(self) -> list[str]:
        """The parameters that move no entry of the geometry (no actuator, rod, platform point
        or tool offset of the loops): they cannot move the tool at any pose."""
        return [n for n, col in zip(self.names, self.matrix.T, strict=True) if not np.any(col)]


def parameter_rates(robot: Robot, names: list[str] | None = None) -> ParameterRates:
    """Rates of the geometry vector w.r.t. description parameters, from the geometry re-extracted
    from models built at stepped values: where they enter affinely (the rates are then exact;
    the bundled lengths all do), for 10 or more parameters that each move few entries a sparse
    recovery from 5 probes that move them all (``_sparse_rates``), else forward differences,
    each followed by one probe of all parameters at once that must land on the affine
    prediction; else each parameter's central differences and a second difference telling
    which are affine. Computed once per robot and parameter."""
    geom = extract(robot)
    if geom is None:
        raise ModelError(f"{robot.name}: not a rod-platform model ({why_not(robot)})")
    names = list(robot.parameters) if names is None else list(names)
    known = _cache(robot).setdefault("parameter_rates", {})  # per parameter: its column is its own
    assert isinstance(known, dict)
    missing = [name for name in dict.fromkeys(names) if name not in known]
    if missing:
        known.update(
            _sparse_rates(robot, geom, missing)
            or _affine_rates(robot, geom, missing)
            or {n: _parameter_rate(robot, geom, n) for n in missing}
        )
    cols, affine, curv = zip(*(known[name] for name in names), strict=True) if names else ((), (), ())
    matrix = np.array(cols).T.reshape(geom.size, len(names))
    return ParameterRates(tuple(names), matrix, np.array(affine, dtype=bool), np.array(curv, dtype=float))


def _moved(robot: Robot, geom: RodPlatform, changes: dict[str, float]) -> np.ndarray:
    """Geometry-vector change from ``geom`` of the robot's description expanded with ``changes``
    [m or rad] on top of its overrides."""
    urdf = robot.description.urdf({**robot.overrides, **changes})
    return _difference(geometry_of(robot, build_model(urdf, robot.lock).model), geom)


#: the sparse recovery is tried from this many parameters (below, it would save little)
SPARSE_FROM = 10
#: random probes of the sparse recovery: every geometry entry moved by at most
#: ``SPARSE_SUPPORT`` = (probes - 1) // 2 parameters is then determined
SPARSE_PROBES = 5
SPARSE_SUPPORT = (SPARSE_PROBES - 1) // 2


def _sparse_rates(
    robot: Robot, geom: RodPlatform, names: list[str]
) -> dict[str, tuple[np.ndarray, bool, float]] | None:
    """The rates from ``SPARSE_PROBES`` expansions that move every parameter at once (random
    signs and sizes), where each geometry entry depends on at most ``SPARSE_SUPPORT`` of them
    (a Delta's leg lengths move their own leg: at most 2 of 15 per entry), then one more probe
    that must land on the affine prediction (to ``_AFFINE_TOL``), as ``_affine_rates``'s does:
    6 expansions instead of k + 1. None (the caller takes ``_affine_rates``) for fewer than
    ``SPARSE_FROM`` parameters, denser entries, or a probe off the prediction."""
    if len(names) < SPARSE_FROM:
        return None
    steps = np.array([_RATE_STEP[robot.description.kind(n)] for n in names])
    values = np.array([robot.parameters[n] for n in names])
    rng = np.random.default_rng(len(names) + 1)

    def probe() -> np.ndarray:
        return rng.uniform(0.5, 1.0, len(names)) * steps * rng.choice([-1.0, 1.0], len(names))

    def at(delta: np.ndarray) -> np.ndarray:
        return _moved(robot, geom, {n: float(v + d) for n, v, d in zip(names, values, delta, strict=True)})

    deltas = np.array([probe() for _ in range(SPARSE_PROBES)])
    moved = np.array([at(d) for d in deltas]).T  # (m, P)
    rates = sparse_rows(deltas, moved, SPARSE_SUPPORT, _AFFINE_TOL)
    if rates is None:
        return None
    check = probe()
    if np.abs(at(check) - rates @ check).max() > _AFFINE_TOL:
        return None
    return {n: (rates[:, j].copy(), True, 0.0) for j, n in enumerate(names)}


def sparse_rows(deltas: np.ndarray, moved: np.ndarray, support: int, tol: float) -> np.ndarray | None:
    """The (m, k) matrix ``G`` with ``moved = G deltas^T`` whose every row has at most
    ``support`` nonzeros, from P probes ``deltas`` (P, k) and their effects ``moved`` (m, P);
    None where a row has no such fit within ``tol`` or more than one of its smallest size
    (P >= 2 support + 1 random probes make the fit unique). Pure math."""
    m, k = moved.shape[0], deltas.shape[1]
    found = np.zeros((m, k))
    size = np.full(m, -1)  # support size of each row's fit (-1: none yet)
    fits = np.zeros(m, dtype=int)  # fits of that size
    for count in range(support + 1):
        open_rows = size < 0
        if not open_rows.any():
            break
        for cols in itertools.combinations(range(k), count):
            if not cols:  # the rows no parameter moves
                fits[open_rows & (np.abs(moved).max(axis=1) <= tol)] += 1
                continue
            a = deltas[:, cols]  # (P, count)
            x = np.linalg.lstsq(a, moved.T, rcond=None)[0]  # (count, m)
            ok = open_rows & (np.abs(a @ x - moved.T).max(axis=0) <= tol)
            fits[ok] += 1
            first = ok & (fits == 1)
            found[np.ix_(np.flatnonzero(first), np.array(cols))] = x[:, first].T
        size[open_rows & (fits > 0)] = count
    if (size < 0).any() or (fits > 1).any():
        return None
    return found


def _affine_rates(
    robot: Robot, geom: RodPlatform, names: list[str]
) -> dict[str, tuple[np.ndarray, bool, float]] | None:
    """Forward differences of every parameter, then one probe that moves them all at once (random
    signs and sizes): where it lands on the affine prediction (to ``_AFFINE_TOL``), the rates are
    exact (k + 1 expansions); else None (the caller takes each parameter's central differences).
    A sum of second-order terms that cancels at a random probe is the only way to fool it."""
    steps = np.array([_RATE_STEP[robot.description.kind(n)] for n in names])
    values = np.array([robot.parameters[n] for n in names])

    def at(changes: dict[str, float]) -> np.ndarray:
        return _moved(robot, geom, changes)

    cols = [at({n: v + h}) / h for n, v, h in zip(names, values, steps, strict=True)]
    rng = np.random.default_rng(len(names))
    probe = -rng.uniform(0.5, 1.0, len(names)) * steps * rng.choice([-1.0, 1.0], len(names))
    predicted = sum((p * c for p, c in zip(probe, cols, strict=True)), np.zeros(geom.size))
    moved = at({n: float(v + p) for n, v, p in zip(names, values, probe, strict=True)})
    if np.abs(moved - predicted).max() > _AFFINE_TOL:
        return None
    return {n: (c, True, 0.0) for n, c in zip(names, cols, strict=True)}


def _parameter_rate(robot: Robot, geom: RodPlatform, name: str) -> tuple[np.ndarray, bool, float]:
    """One parameter's column of :func:`parameter_rates`, whether it is affine, its curvature."""
    value = robot.parameters[name]
    step = _RATE_STEP[robot.description.kind(name)]

    def at(v: float, name: str = name) -> RodPlatform:
        urdf = robot.description.urdf({**robot.overrides, name: v})
        return geometry_of(robot, build_model(urdf, robot.lock).model)

    plus, minus = _difference(at(value + step), geom), _difference(at(value - step), geom)
    second = float(np.abs(plus + minus).max())
    if second <= _AFFINE_TOL:
        return (plus - minus) / (2 * step), True, second / step**2
    small = step * 1e-2  # not affine: a smaller step for the first-order rate
    col = (_difference(at(value + small), geom) - _difference(at(value - small), geom)) / (2 * small)
    return col, False, second / step**2


def perturbed(geom: RodPlatform, rates: ParameterRates | np.ndarray, deviations: object) -> RodPlatform:
    """As-built geometries (batch of M) for parameter ``deviations`` (M, k), first order in the rates
    (exact for affine parameters)."""
    matrix = rates.matrix if isinstance(rates, ParameterRates) else np.asarray(rates)
    dev = np.atleast_2d(np.asarray(deviations, dtype=float))
    return displaced(geom, dev @ matrix.T)


# ----------------------------------------------------------------------------- closed form
def delta_geometry(geom: RodPlatform, tol: float = 1e-12) -> DeltaGeometry:
    """The equal-rod closed form (:class:`DeltaGeometry`) of a rod-platform geometry.

    Needs three actuators of one kind with two rods each, legs laid out as the closed form
    assumes (revolute: hip at ``R_i u_i`` in the base plane, axis along the leg's tangent,
    elbows at ``L_i`` along the arm, symmetric about it; prismatic: vertical rails at
    ``R_i u_i``), equal rods in each leg whose platform points are the elbows' offsets, and
    platform points in the tool's plane at ``r_i u_i`` from the tool point.

    Raises:
        ClosedFormError: the geometry has none (names why).
    """
    if geom.batch_shape:
        raise ModelError("delta_geometry() takes one geometry, not a batch")
    groups = _groups(geom)
    if groups is None or any(g.size != 2 for g in groups):
        raise ClosedFormError("the closed form needs three actuators with two rods each")
    kinds = set(geom.prismatic.tolist())
    if len(kinds) != 1:
        raise ClosedFormError("the closed form needs actuators of one kind")
    kind = "prismatic" if geom.prismatic[0] else "revolute"
    ez = np.array([0.0, 0.0, 1.0])
    base_r, plat_r, upper, lower, phis = [], [], [], [], []
    world_b = (geom.platform_point - geom.tool) @ geom.rotation0.T  # tool -> platform points, world
    for a, (ka, kb) in enumerate(groups):  # unequal rods first: they also tilt the home platform
        la, lb = geom.length[ka], geom.length[kb]
        if abs(la - lb) > tol:
            raise ClosedFormError(
                f"the closed form needs equal rods; rods {geom.rod_names[ka]} and {geom.rod_names[kb]} of "
                f"{geom.actuator_names[a]} are {la!r} and {lb!r} m"
            )
    for a, (ka, kb) in enumerate(groups):
        la = geom.length[ka]
        rot, hip = geom.base_rotation[a], geom.base_translation[a]
        mid = (geom.elbow[ka] + geom.elbow[kb]) / 2
        half = (geom.elbow[ka] - geom.elbow[kb]) / 2
        if kind == "revolute":
            phi = np.arctan2(hip[1], hip[0])
            u = np.array([np.cos(phi), np.sin(phi), 0.0])
            tangent = np.cross(ez, u)
            checks = {
                "hip off the base plane": abs(hip[2]),
                "hip axis not along the leg's tangent": np.abs(rot @ geom.axis[a] - tangent).max(),
                "arm not along the leg": np.abs(rot @ mid - np.linalg.norm(mid) * u).max(),
                "rods not spaced along the hip axis": np.abs(np.cross(rot @ half, tangent)).max(),
            }
            radius, arm = float(np.linalg.norm(hip[:2])), float(np.linalg.norm(mid))
        else:
            elbow0 = hip + rot @ mid
            phi = np.arctan2(elbow0[1], elbow0[0])
            u = np.array([np.cos(phi), np.sin(phi), 0.0])
            checks = {
                "elbow off the base plane at q = 0": abs(elbow0[2]),
                "rail not vertical": np.abs(rot @ geom.axis[a] - ez).max(),
            }
            radius, arm = float(np.linalg.norm(elbow0[:2])), 0.0
        pmid = (world_b[ka] + world_b[kb]) / 2
        checks["platform points off the tool's plane"] = abs(pmid[2])
        checks["platform point not along the leg"] = np.abs(pmid - np.dot(pmid, u) * u).max()
        checks["platform points not offset as the elbows"] = np.abs((world_b[ka] - world_b[kb]) / 2 - rot @ half).max()
        bad = [what for what, gap in checks.items() if gap > tol]
        if bad:
            raise ClosedFormError(f"leg of {geom.actuator_names[a]}: {', '.join(bad)}")
        base_r.append(radius)
        plat_r.append(float(np.dot(pmid, u)))
        upper.append(arm)
        lower.append(float(la))
        phis.append(phi)
    return DeltaGeometry(
        kind=kind,
        base_radius=np.array(base_r),
        platform_radius=np.array(plat_r),
        upper_arm=np.array(upper),
        lower_arm=np.array(lower),
        leg_angle=np.mod(np.array(phis), 2 * np.pi),
    )


def closed_form_of(robot: Robot) -> DeltaGeometry:
    """The closed-form geometry of a robot whose structure is a three-leg parallelogram Delta.

    The geometry is the verified one of :func:`extract`; when the only reason it has none is
    that Pinocchio's assembly sits on another branch at every check pose (far-from-nominal
    variants), the structural reading is used unverified: the closed form is a solver of its own.

    Raises:
        ClosedFormError: not a rod-platform model, or one without a closed form (names why).
    """
    geom = extract(robot)
    if geom is None and why_not(robot).startswith(_UNVERIFIABLE):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            geom = extract(robot, verify=False)
    if geom is None:
        raise ClosedFormError(f"{robot.name} is not a rod-platform (Delta-type) model: {why_not(robot)}")
    try:
        return delta_geometry(geom)
    except ClosedFormError as exc:
        raise ClosedFormError(f"{robot.name}: {exc.detail}") from None
