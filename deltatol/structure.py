"""What a URDF declares beyond the open tree: loop closures and actuated joints.

Loop closures follow the frame-pair convention of Extended URDF (Gepetto's
example-parallel-robots): each cut of a loop is a pair of frames named
``closedloop<N>_A`` / ``closedloop<N>_B`` on the two sides of the cut. deltatol also
reads an explicit declaration of each pair, a top-level element that URDF parsers ignore::

    <loop_closure name="closedloop1" type="point" frame_a="closedloop1_A" frame_b="closedloop1_B"/>

``type`` is ``point`` (the two frame origins coincide: 3 equations) or ``frame`` (the frames
coincide: 6 equations). Frame pairs named by the convention but not declared are closed as
``point``. Actuated joints are those named in ``<transmission>`` elements; a model without
transmissions actuates every movable joint.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import pinocchio as pin

from .errors import ModelError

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


def parse_actuated(urdf: str) -> list[str]:
    """Joint names named by ``<transmission>`` elements, in document order."""
    names: list[str] = []
    for tr in _parse(urdf).iter("transmission"):
        for joint in tr.iter("joint"):
            name = joint.attrib.get("name")
            if name and name not in names:
                names.append(name)
    return names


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
    try:
        return ET.fromstring(urdf)
    except ET.ParseError as exc:
        raise ModelError(f"not a valid URDF XML document: {exc}") from None
