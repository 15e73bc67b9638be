"""What a URDF declares beyond the open tree: loop closures and actuated joints.

Loop closures follow the frame-pair convention of Extended URDF (Gepetto's
example-parallel-robots): each cut of a loop is a pair of frames named
``closedloop<N>_A`` / ``closedloop<N>_B`` on the two sides of the cut. deltatol also
reads an explicit declaration of each pair, a top-level element that URDF parsers ignore::

    <loop_closure name="closedloop1" type="point" frame_a="closedloop1_A" frame_b="closedloop1_B"/>

``type`` is ``point`` (the two frame origins coincide: 3 equations) or ``frame`` (the frames
coincide: 6 equations). Frame pairs named by the convention but not declared are closed as
``point``.

Only the ``<joint>`` children of ``<robot>`` are joints: the ``<joint name=...>`` elements
inside ``<transmission>``, ``<ros2_control>`` or ``<gazebo>`` blocks only name them.
Declared actuators are the joints named by ``<transmission>`` and ``<ros2_control>`` blocks.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from deltatol.arrays import three_numbers
from deltatol.errors import ModelError, ToolFrameError
from deltatol.units import parse_quantity

CLOSURE_TYPES = ("point", "frame")
_PAIR = re.compile(r"^(closedloop\d+)_([AB])$")


@dataclass(frozen=True)
class LoopClosure:
    """One cut loop: the two frames that must coincide (origins, or whole frames)."""

    name: str
    kind: str
    frame_a: str
    frame_b: str


def parse_closures(urdf: str) -> list[LoopClosure]:
    """Loop closures declared in a URDF text (explicit elements, then convention pairs)."""
    root = _parse(urdf)
    closures: dict[str, LoopClosure] = {}
    for el in root.iter("loop_closure"):
        name = el.attrib.get("name", "")
        kind = el.attrib.get("type", "point")
        if kind not in CLOSURE_TYPES:
            raise ModelError(f"loop closure {name!r} has type {kind!r}; valid types are {', '.join(CLOSURE_TYPES)}")
        try:
            closures[name] = LoopClosure(name, kind, el.attrib["frame_a"], el.attrib["frame_b"])
        except KeyError as exc:
            raise ModelError(f"loop closure {name!r} lacks attribute {exc.args[0]}") from None
    halves: dict[str, set[str]] = {}
    for link in root.iter("link"):
        match = _PAIR.match(link.attrib.get("name", ""))
        if match:
            halves.setdefault(match.group(1), set()).add(match.group(2))
    for name, sides in sorted(halves.items()):
        if name in closures:
            continue
        if sides != {"A", "B"}:
            raise ModelError(f"loop closure {name!r} has only frame {name}_{sides.pop()}")
        closures[name] = LoopClosure(name, "point", f"{name}_A", f"{name}_B")
    return list(closures.values())


@dataclass(frozen=True)
class JointDecl:
    """One ``<joint>`` of a URDF: its name, type and, for a mimic joint, its leader."""

    name: str
    type: str
    parent: str
    child: str
    mimic: str | None = None
    multiplier: float = 1.0
    offset: float = 0.0


def parse_joints(urdf: str | ET.Element) -> list[JointDecl]:
    """The joints of a URDF (``<joint>`` children of ``<robot>`` only), in document order."""
    root = _parse(urdf) if isinstance(urdf, str) else urdf
    joints = []
    for el in root.findall("joint"):
        parent, child, mimic = el.find("parent"), el.find("child"), el.find("mimic")
        joints.append(
            JointDecl(
                el.attrib.get("name", ""),
                el.attrib.get("type", ""),
                parent.attrib.get("link", "") if parent is not None else "",
                child.attrib.get("link", "") if child is not None else "",
                mimic.attrib.get("joint") if mimic is not None else None,
                _number(mimic, "multiplier", 1.0),
                _number(mimic, "offset", 0.0),
            )
        )
    return joints


def _number(el: ET.Element | None, key: str, default: float) -> float:
    if el is None or key not in el.attrib:
        return default
    try:
        return float(el.attrib[key])
    except ValueError:
        raise ModelError(f"<mimic {key}={el.attrib[key]!r}> is not a number") from None


def parse_actuated(urdf: str) -> list[str]:
    """Joints named by ``<transmission>`` and ``<ros2_control>`` blocks, in document order."""
    root = _parse(urdf)
    names: list[str] = []
    for block in [*root.findall("transmission"), *root.findall("ros2_control")]:
        for joint in block.findall("joint"):
            name = joint.attrib.get("name")
            if name and name not in names:
                names.append(name)
    return names


#: joint types deltatol cannot analyse, and why
UNSUPPORTED_JOINTS = {
    "floating": "a floating base: deltatol analyses fixed-base robots (fix the base, or cut the model at the arm)",
    "planar": "a planar joint (3 DOF): split it into two prismatic and one revolute joint",
    "spherical": "a spherical joint: write it as three revolute joints with dummy links",
    "ball": "a ball joint: write it as three revolute joints with dummy links",
}
#: a continuous joint becomes a revolute joint with these limits [rad]: unbounded in practice
CONTINUOUS_LIMIT = 1.0e6


def kinematic_urdf(urdf: str, lock: Mapping[str, float | str] | None = None) -> tuple[str, list[str]]:
    """The URDF Pinocchio is given, and the names of its continuous joints.

    Continuous joints become revolute joints with limits of +-``CONTINUOUS_LIMIT`` rad (one
    angle per joint instead of Pinocchio's (cos, sin) pair; same kinematics). A locked joint
    becomes a fixed joint whose origin includes its motion to the locked value [rad or m]
    (its mimic joints too). Floating, planar and ball joints are refused with the reason.
    """
    root = _parse(urdf)
    elements = {el.attrib.get("name", ""): el for el in root.findall("joint")}
    decls = {j.name: j for j in parse_joints(root)}
    held = _held_values(decls, dict(lock or {}))
    continuous = []
    for name, el in elements.items():
        kind = el.attrib.get("type", "")
        if kind in UNSUPPORTED_JOINTS:
            raise ModelError(f"joint {name!r} is {UNSUPPORTED_JOINTS[kind]}")
        if name in held:
            _fix_at(el, held[name])
        elif kind == "continuous":
            continuous.append(name)
            el.attrib["type"] = "revolute"
            limit = el.find("limit")
            if limit is None:
                limit = ET.SubElement(el, "limit", {"effort": "0", "velocity": "0"})
            limit.attrib["lower"] = repr(-CONTINUOUS_LIMIT)
            limit.attrib["upper"] = repr(CONTINUOUS_LIMIT)
    if not continuous and not held:
        return urdf, []
    return ET.tostring(root, encoding="unicode"), continuous


def _held_values(decls: dict[str, JointDecl], lock: dict[str, float | str]) -> dict[str, float]:
    """Locked joints and their mimic joints -> value [rad or m]."""
    movable = [n for n, d in decls.items() if d.type in ("revolute", "continuous", "prismatic")]
    held = {}
    for name, value in lock.items():
        decl = decls.get(name)
        if decl is not None and decl.mimic is not None:
            raise ModelError(
                f"cannot lock {name!r}: it is a mimic joint of {decl.mimic!r}; lock {decl.mimic!r} instead"
            )
        if name not in movable:
            raise ModelError(f"cannot lock {name!r}: not a movable joint; movable joints are {', '.join(movable)}")
        kind = "length" if decl is not None and decl.type == "prismatic" else "angle"
        number = parse_quantity(value, kind, name=name, what="locked joint")
        held[name] = number
        for follower in decls.values():
            if follower.mimic == name:
                held[follower.name] = follower.multiplier * number + follower.offset
    return held


def _fix_at(el: ET.Element, value: float) -> None:
    """Turn a revolute or prismatic joint element into a fixed one at ``value`` [rad or m]."""
    origin = el.find("origin")
    xyz = np.array(_triple(origin, "xyz"))
    rot = pin.rpy.rpyToMatrix(*_triple(origin, "rpy"))
    axis_el = el.find("axis")
    axis = np.array(_triple(axis_el, "xyz", "1 0 0"))
    axis = axis / np.linalg.norm(axis)
    if el.attrib.get("type") == "prismatic":
        xyz = xyz + rot @ (axis * value)
    else:
        rot = rot @ pin.exp3(axis * value)
    if origin is None:
        origin = ET.SubElement(el, "origin")
    origin.attrib["xyz"] = " ".join(repr(float(v)) for v in xyz)
    origin.attrib["rpy"] = " ".join(repr(float(v)) for v in pin.rpy.matrixToRpy(rot))
    el.attrib["type"] = "fixed"
    for child in [c for c in el if c.tag in ("axis", "limit", "mimic", "dynamics", "safety_controller", "calibration")]:
        el.remove(child)


def _triple(el: ET.Element | None, key: str, default: str = "0 0 0") -> list[float]:
    return three_numbers(el.attrib.get(key, default) if el is not None else default, f"<{key}>")


def constraint_models(model: pin.Model, closures: list[LoopClosure]) -> list[object]:
    """Pinocchio anchor-constraint models of the closures, on the frames' parent joints."""
    out: list[object] = []
    for closure in closures:
        frames = []
        for frame_name in (closure.frame_a, closure.frame_b):
            if not model.existFrame(frame_name):
                raise ModelError(f"loop closure {closure.name!r} names missing frame {frame_name!r}")
            frames.append(model.frames[model.getFrameId(frame_name)])
        fa, fb = frames
        cls = pin.PointAnchorConstraintModel if closure.kind == "point" else pin.FrameAnchorConstraintModel
        out.append(cls(model, fa.parentJoint, fa.placement, fb.parentJoint, fb.placement))
    return out


def _parse(urdf: str) -> ET.Element:
    """The root element of a URDF text."""
    try:
        return ET.fromstring(urdf)
    except ET.ParseError as exc:
        raise ModelError(f"not a valid URDF XML document: {exc}") from None


@dataclass(frozen=True)
class BuiltModel:
    """A URDF's Pinocchio model and what was done to read it.

    Attributes:
        model: the Pinocchio model (``nq == nv``).
        continuous: names of continuous joints (revolute with +-``CONTINUOUS_LIMIT`` limits).
        unfollowed_mimics: mimic joints Pinocchio could not tie to their leaders (a leader
            on another branch, missing, itself, or a mimic joint); they are plain joints here,
            and must not carry the tool.
        unfollowed_reasons: mimic joint -> why it is not followed (its ``<mimic>`` named).
    """

    model: pin.Model
    continuous: tuple[str, ...]
    unfollowed_mimics: tuple[str, ...]
    unfollowed_reasons: Mapping[str, str] = field(default_factory=dict)


def build_model(urdf: str, lock: Mapping[str, float | str] | None = None) -> BuiltModel:
    """The Pinocchio model of a URDF text.

    Mimic joints follow their leaders (Pinocchio's ``mimic=True``: they take no
    configuration entry of their own); where Pinocchio 4.1 cannot order a mimic joint after
    its leader, the model is read without mimic joints and they are listed. ``lock`` holds
    joints at fixed values [rad or m]; a locked leader locks its mimic joints too.
    """
    text, continuous = kinematic_urdf(urdf, lock)
    mimics = tuple(j.name for j in parse_joints(text) if j.mimic is not None)
    unfollowed: tuple[str, ...] = ()
    try:
        try:
            model = pin.buildModelFromXML(text, mimic=True)
        except ValueError as exc:
            if "mimic" not in str(exc):
                raise
            model, unfollowed = pin.buildModelFromXML(text), mimics
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"Pinocchio could not read the URDF: {exc}") from None
    if not any(model.joints[j].nv > 0 for j in range(1, model.njoints)):
        raise ModelError(f"model {model.name!r} has no movable joint")
    return BuiltModel(model, tuple(continuous), unfollowed, _unfollowed_reasons(parse_joints(text), unfollowed))


def _unfollowed_reasons(joints: list[JointDecl], unfollowed: tuple[str, ...]) -> dict[str, str]:
    """Why each of the ``unfollowed`` mimic joints cannot follow its leader, by what its
    ``<mimic joint=...>`` names (Pinocchio only says it cannot order them)."""
    decls = {j.name: j for j in joints}
    reasons = {}
    for name in unfollowed:
        leader = decls[name].mimic if name in decls else None
        shown = f"joint {name!r} <mimic joint={leader!r}>"
        if leader == name:
            reasons[name] = f"{shown} mimics itself"
        elif leader not in decls:
            reasons[name] = f"{shown} names a joint the model does not have"
        elif decls[leader].mimic is not None:
            reasons[name] = f"{shown} names a mimic joint (of {decls[leader].mimic!r}), not one that moves on its own"
        elif decls[leader].type not in ("revolute", "continuous", "prismatic"):
            reasons[name] = f"{shown} names a {decls[leader].type or 'typeless'} joint, which does not move"
    defective = ", ".join(repr(n) for n in reasons)
    for name in unfollowed:
        if name not in reasons:
            leader = decls[name].mimic if name in decls else None
            shown = f"joint {name!r} <mimic joint={leader!r}>"
            reasons[name] = (
                f"{shown} is unfollowed because of {defective} (Pinocchio reads all mimic joints or none)"
                if defective
                else f"{shown} names a leader on another branch"
            )
    return {name: reasons[name] for name in unfollowed}


#: frame types searched for a tool frame, most wanted first
_FRAME_PREFERENCE = ("BODY", "OP_FRAME", "FIXED_JOINT", "JOINT", "SENSOR")


def leaf_links(urdf: str) -> list[str]:
    """Links no joint hangs from (the ends of the tree), in document order."""
    joints = parse_joints(urdf)
    parents = {j.parent for j in joints}
    return [el.attrib.get("name", "") for el in _parse(urdf).findall("link") if el.attrib.get("name") not in parents]


def tool_frame_id(model: pin.Model, urdf: str, name: str | None) -> int:
    """Frame index of the tool: ``name``, else ``tool0``, else the one leaf link of a chain.

    A name shared by several frames (a joint and a link) means the link.

    Raises:
        ToolFrameError: no such frame, or no default; lists the candidates, leaf links first.
    """
    leaves = [n for n in leaf_links(urdf) if not _PAIR.match(n) and model.existFrame(n)]
    if name is None:
        if model.existFrame("tool0"):
            name = "tool0"
        elif len(leaves) == 1:
            name = leaves[0]
        else:
            raise ToolFrameError(None, _candidates(model, leaves))
    matches = {str(f.type).split(".")[-1]: i for i, f in enumerate(model.frames) if f.name == name}
    for kind in _FRAME_PREFERENCE:
        if kind in matches:
            return matches[kind]
    raise ToolFrameError(name, _candidates(model, leaves))


def _candidates(model: pin.Model, leaves: list[str]) -> list[str]:
    bodies = [f.name for f in model.frames if str(f.type).endswith("BODY") and not _PAIR.match(f.name)]
    return leaves + [b for b in bodies if b not in leaves]


def actuated_joints(built: BuiltModel, urdf: str, tool_frame: int, closed_loop: bool) -> list[str]:
    """The joints a study moves, in model order.

    A closed-loop model: the joints named by transmissions (else every movable joint). A
    serial model: the movable joints that carry the tool frame (with the leaders of mimic
    joints among them); joints on other branches (a second arm, a gripper jaw) are held.
    Mimic joints are never actuated: they follow their leaders.
    """
    model = built.model
    movable = [n for n in list(model.names)[1:] if model.joints[model.getJointId(n)].nv > 0]
    if closed_loop:
        declared = [n for n in parse_actuated(urdf) if n in movable]
        return declared or movable
    decls = {j.name: j for j in parse_joints(urdf)}
    support = [str(model.names[j]) for j in model.supports[model.frames[tool_frame].parentJoint]]
    carrying = set(support)
    for name in support:
        leader = decls[name].mimic if name in decls else None
        if leader is not None:
            carrying.add(leader)
    chain = [n for n in movable if n in carrying]
    stray = [n for n in built.unfollowed_mimics if n in carrying]
    if stray:
        reasons = "; ".join(built.unfollowed_reasons.get(n, n) for n in stray)
        raise ModelError(
            f"the tool frame {model.frames[tool_frame].name!r} hangs from mimic joint(s) {', '.join(stray)} that "
            f"Pinocchio 4.1 cannot order after their leaders: {reasons}; fix their <mimic> elements, choose "
            "another tool frame or --lock their leaders"
        )
    if not chain:
        raise ModelError(
            f"no movable joint carries the tool frame {model.frames[tool_frame].name!r}; "
            f"movable joints are {', '.join(movable) or '(none)'}"
        )
    return chain
