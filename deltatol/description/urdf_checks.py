"""Checks of a URDF's kinematic data before Pinocchio reads it, so that a malformed file is
refused with the joint and the attribute at fault (Pinocchio only says "not a valid URDF").

Checked: a ``<robot>`` root element; unique link and joint names; every joint's parent and child
links declared, each link the child of at most one joint, no cycle; a ``<limit>`` with effort and
velocity on every revolute and prismatic joint (urdfdom requires them); origins, axes and limits
that are finite numbers in urdfdom's grammar (no ``1_0``: Python's ``float`` would take it);
non-zero axes; ``lower <= upper``; origins within ``MAX_COORDINATE`` [m] (no manipulator
spans a kilometre: a larger number is a unit slip or a corrupted file, and beyond about 1e8 m
doubles cannot resolve the micrometres tolerances are about); locked joint values finite and
within the joint's limits.
"""

from __future__ import annotations

import codecs
import math
import os
import re
import sys
import warnings
import xml.etree.ElementTree as ET
import xml.parsers.expat
from collections.abc import Mapping

from deltatol._arguments import NUMBER
from deltatol.errors import DeltatolWarning, InvalidParameterError, ModelError, TooLargeError
from deltatol.io.user_files import MAX_DESCRIPTION_BYTES, read_bytes
from deltatol.units import parse_quantity

#: [m] largest joint origin coordinate accepted
MAX_COORDINATE = 1.0e3
#: movable joints (revolute, continuous, prismatic) a description may have. Real arms have
#: fewer than 100 (the bundled Deltas 18), and Pinocchio's ``Data`` holds second-order
#: derivative tensors of nv^3 entries (four of 8 nv^3 bytes: 67 MB at 128, 32 GB at 1,000 joints)
MAX_MOVABLE_JOINTS = 128
#: [rad or m] largest joint limit accepted: the placeholder for "unbounded" exporters write
#: (Gazebo's +-1e16, as in example-robot-data's iris rotors); a larger one (1e300) is no range
#: but a corrupted file, and the spans and samples taken from it lose every digit
MAX_LIMIT = 1.0e16
#: elements a description may nest: real ones nest fewer than 20, and xacro and minidom recurse
#: a few Python frames per level (Python's recursion limit is 1,000 frames)
MAX_XML_DEPTH = 100
#: joint types a URDF may declare (the last four are refused by ``structure`` with the reason)
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical", "ball")
#: joints of any type a description may have (fixed ones add frames, not nv): the checks and the
#: six origin parameters per joint grow with them; real descriptions have at most a few hundred
MAX_JOINTS = 4096
_MOVABLE = ("revolute", "continuous", "prismatic")
#: a number as urdfdom reads one (C++ stream extraction of the whole text): deltatol's one
#: grammar, plus nan and inf so that those are refused with their own message
_URDF_NUMBER = re.compile(rf"^(?:{NUMBER}|[-+]?(?:nan|inf|infinity))$", re.IGNORECASE)


#: byte-order marks and the encodings they mean, longest first (UTF-32's starts like UTF-16's)
_BOMS = (
    (codecs.BOM_UTF32_LE, "utf-32-le"),
    (codecs.BOM_UTF32_BE, "utf-32-be"),
    (codecs.BOM_UTF8, "utf-8"),
    (codecs.BOM_UTF16_LE, "utf-16-le"),
    (codecs.BOM_UTF16_BE, "utf-16-be"),
)
#: the first characters of a document without a byte-order mark, as the XML specification's
#: appendix F detects its encoding family (``<?`` in UTF-16 without a mark)
_UNMARKED = ((b"<\x00?\x00", "utf-16-le"), (b"\x00<\x00?", "utf-16-be"))
_DECLARED = re.compile(rb"""^\s*<\?xml\s[^>]*?encoding\s*=\s*["']([A-Za-z][A-Za-z0-9._-]*)["']""")
_DECLARATION = re.compile(r"^\s*<\?xml\s[^>]*\?>")


def decode_xml(data: bytes, where: object) -> str:
    """The text of an XML document's bytes, decoded as an XML parser would: by its byte-order
    mark, else by the encoding its declaration names, else as UTF-8. The XML declaration is
    dropped (the text is Unicode now: a declared ``encoding`` would no longer be true). Raises
    ModelError naming the file and the encoding for an unknown encoding or bytes not in it."""
    encoding, start = "utf-8", 0
    for mark, name in _BOMS:
        if data.startswith(mark):
            encoding, start = name, len(mark)
            break
    else:
        for head, name in _UNMARKED:
            if data.startswith(head):
                encoding = name
                break
        else:
            declared = _DECLARED.match(data[:1024])
            if declared is not None:
                encoding = declared.group(1).decode("ascii")
    try:
        info = codecs.lookup(encoding)
        if not getattr(info, "_is_text_encoding", True):  # rot13, base64: not a text encoding
            raise LookupError(encoding)
    except LookupError:
        raise ModelError(f"{where}: the XML declaration names encoding {encoding!r}, which is unknown") from None
    if info.name.startswith(("utf-16", "utf-32")) and declared_only(data):
        raise ModelError(
            f"{where}: the XML declaration names encoding {encoding!r}, but the file is written in "
            "single bytes (no byte-order mark); declare the encoding it is written in, or save it as UTF-8"
        )
    try:
        text = data[start:].decode(encoding)
    except UnicodeDecodeError as exc:
        raise ModelError(
            f"{where}: not {encoding} text ({exc.reason} at byte {exc.start + start}); "
            "save it as UTF-8 or declare its encoding (<?xml version='1.0' encoding='...'?>)"
        ) from None
    return _DECLARATION.sub("", text, count=1)


def declared_only(data: bytes) -> bool:
    """True if ``data`` starts with an XML declaration in single bytes (so not in UTF-16/32)."""
    return _DECLARED.match(data[:1024]) is not None


def read_description(path: str | os.PathLike[str], what: str = "robot description") -> str:
    """The text of a description file (URDF or xacro, the top-level file or an include): read
    through ``user_files.read_bytes`` (a regular file of at most ``MAX_DESCRIPTION_BYTES``,
    refused before reading otherwise), decoded by :func:`decode_xml`, checked by :func:`check_xml`."""
    text = decode_xml(read_bytes(path, what, MAX_DESCRIPTION_BYTES), path)
    check_xml(text, path)
    return text


class _RefusedError(Exception):
    """Stops the structural scan of :func:`check_xml` with deltatol's message."""


def check_xml(text: str, where: object) -> None:
    """Refuse what no robot description holds and the parsers after deltatol handle badly, with
    ModelError naming the file, the line and the cause: XML entity declarations or references to
    undeclared entities (never expanded: their values would be read from the DTD, and Pinocchio
    only says "not a valid URDF model"), and elements nested deeper than :data:`MAX_XML_DEPTH`.
    A document that is not well-formed is refused with the parser's reason and line."""
    parser = xml.parsers.expat.ParserCreate()
    entities: list[str] = []
    depth = 0

    def start(name: str, attributes: object) -> None:
        nonlocal depth
        depth += 1
        if depth > MAX_XML_DEPTH:
            raise _RefusedError(
                f"{where}: line {parser.CurrentLineNumber}: <{name}> is nested more than {MAX_XML_DEPTH} elements "
                f"deep (deltatol.description.urdf_checks.MAX_XML_DEPTH; real descriptions nest fewer than 20)"
            )

    def end(name: str) -> None:
        nonlocal depth
        depth -= 1

    def entity(name: str, *rest: object) -> None:
        entities.append(name)

    def start_doctype(name: str, system_id: str | None, public_id: str | None, internal: bool) -> None:
        if system_id or public_id:  # its entities would be taken as written, unexpanded
            raise _RefusedError(
                f"{where}: line {parser.CurrentLineNumber}: the DOCTYPE refers to the external DTD "
                f"{system_id or public_id!r}, which deltatol does not read (nor expand its entities); remove it"
            )

    def end_doctype() -> None:
        if entities:
            raise _RefusedError(
                f"{where}: line {parser.CurrentLineNumber}: the DOCTYPE declares XML entities "
                f"{', '.join(repr(e) for e in entities)}; deltatol does not expand entities: write their values "
                "out (or use xacro properties)"
            )

    def skipped(name: str, is_parameter_entity: bool) -> None:
        raise _RefusedError(
            f"{where}: line {parser.CurrentLineNumber}: the entity reference &{name}; is not expanded "
            "(deltatol reads no DTD); write its value out"
        )

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.EntityDeclHandler = entity
    parser.StartDoctypeDeclHandler = start_doctype
    parser.EndDoctypeDeclHandler = end_doctype
    parser.SkippedEntityHandler = skipped
    try:
        parser.Parse(text, True)
    except _RefusedError as exc:
        raise ModelError(str(exc)) from None
    except xml.parsers.expat.ExpatError as exc:
        raise ModelError(f"{where}: not valid XML ({exc})") from None


def check_urdf(urdf: str, where: object, lock: Mapping[str, float | str] | None = None) -> None:
    """Raise ``ModelError`` naming the joint and value for malformed kinematic data in ``urdf``
    (``where`` names the file in messages); ``InvalidParameterError`` for a bad locked value."""
    check_xml(urdf, where)
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError:
        return  # the description layer reports XML errors with their line
    tag = root.tag.rpartition("}")[2]  # a default namespace (xmlns="...") is no other element
    if tag != "robot":
        raise ModelError(f"{where}: the root element is <{tag}>, not <robot>; a URDF's root element is <robot>")
    link_names = [el.attrib.get("name", "") for el in root.findall("link")]
    joint_names = [el.attrib.get("name", "") for el in root.findall("joint")]
    for tag, named in (("link", link_names), ("joint", joint_names)):
        if "" in named:  # urdfdom refuses an unnamed link or joint on its stderr only
            raise ModelError(f"{where}: <{tag}> number {named.index('') + 1} has no name attribute; name every <{tag}>")
    links = set(link_names)
    if len(links) < len(link_names):
        twice = sorted({n for n in link_names if link_names.count(n) > 1})
        raise ModelError(
            f"{where}: {len(twice)} link name(s) defined twice ({', '.join(repr(n) for n in twice[:6])}); "
            "link names must be unique"
        )
    joints = root.findall("joint")
    _check_size(joints, where)
    names: set[str] = set()
    parent_of: dict[str, str] = {}
    for el in joints:
        name = el.attrib.get("name", "")
        label = f"{where}: joint {name!r}"
        if name in names:
            raise ModelError(f"{where}: two joints are named {name!r}; joint names must be unique")
        names.add(name)
        ends = {}
        for tag in ("parent", "child"):
            sub = el.find(tag)
            link = sub.attrib.get("link", "") if sub is not None else ""
            if link not in links:
                shown = ", ".join(sorted(links)[:12]) or "none"
                raise ModelError(f"{label}: {tag} link {link!r} is not a <link> of the model; links: {shown}")
            ends[tag] = link
        if ends["child"] in parent_of:
            raise ModelError(
                f"{label}: link {ends['child']!r} is already the child of joint {parent_of[ends['child']]!r}; "
                "a URDF is a tree (close loops with deltatol's loop-closure elements)"
            )
        parent_of[ends["child"]] = name
        _check_triple(el.find("origin"), "xyz", label, MAX_COORDINATE)
        _check_triple(el.find("origin"), "rpy", label, None)
        kind = el.attrib.get("type")
        if kind not in JOINT_TYPES:
            given = "has no type attribute" if kind is None else f"has type {kind!r}"
            raise ModelError(f"{label} {given}; valid joint types: {', '.join(JOINT_TYPES[:6])}")
        if kind in _MOVABLE:
            axis = _check_triple(el.find("axis"), "xyz", label + " <axis>", None)
            if axis is not None and not any(axis):
                raise ModelError(f"{label}: axis xyz='0 0 0' has no direction; give a non-zero axis")
            if axis is not None:
                _check_normalisable(axis, el.find("axis"), label)
        if kind in ("revolute", "prismatic") and el.find("limit") is None:
            raise ModelError(
                f"{label} is {kind} but has no <limit> (a URDF's revolute and prismatic joints need "
                "<limit lower=... upper=... effort=... velocity=...>; a joint without a range is continuous)"
            )
        _check_limit(el.find("limit"), label, "m" if kind == "prismatic" else "rad")
    _check_mimics(joints, where)
    _warn_gazebo_joints(root, where)
    child_to_parent = {}
    for el in joints:
        parent, child = el.find("parent"), el.find("child")
        if parent is not None and child is not None:
            child_to_parent[child.attrib.get("link", "")] = parent.attrib.get("link", "")
    done: set[str] = set()  # links whose way up to a root is known to end (each walked once)
    for start in child_to_parent:
        seen = {start}
        link = start
        while link in child_to_parent and link not in done:
            link = child_to_parent[link]
            if link in seen:
                raise ModelError(f"{where}: the joints form a cycle through link {link!r}; a URDF is a tree")
            seen.add(link)
        done |= seen
    roots = sorted(link for link in links if link not in child_to_parent)
    if len(roots) > 1:  # urdfdom says so only on its stderr; Pinocchio's message names no cause
        shown = ", ".join(repr(r) for r in roots[:6]) + (f" and {len(roots) - 6} more" if len(roots) > 6 else "")
        raise ModelError(
            f"{where}: {len(roots)} links are no joint's child ({shown}); a URDF is one tree with one root link: "
            "join each to the tree with a joint, or remove it"
        )
    for name, value in (lock or {}).items():
        _check_lock(root, name, value, where)


def _check_size(joints: list[ET.Element], where: object) -> None:
    """Refuse more joints than :data:`MAX_JOINTS` or movable joints than :data:`MAX_MOVABLE_JOINTS`."""
    movable = sum(el.attrib.get("type") in _MOVABLE for el in joints)
    for count, limit, what, constant in (
        (len(joints), MAX_JOINTS, "joints", "MAX_JOINTS"),
        (movable, MAX_MOVABLE_JOINTS, "movable joints", "MAX_MOVABLE_JOINTS"),
    ):
        if count > limit:
            raise TooLargeError(
                f"{where}: {count:,} {what}, more than the {limit:,} deltatol models "
                f"(deltatol.description.urdf_checks.{constant}; real arms have fewer than 100)",
                count,
                limit,
                what,
            )


def _check_triple(el: ET.Element | None, key: str, label: str, largest: float | None) -> list[float] | None:
    if el is None or key not in el.attrib:
        return None
    text = el.attrib[key]
    try:
        values = [_urdf_float(v) for v in text.split()]
    except ValueError:
        values = []
    tag = f"<{el.tag} {key}={text!r}>"
    if len(values) != 3:
        hint = " (URDF values are bare SI numbers, without units)" if any(c.isalpha() for c in text) else ""
        raise ModelError(f"{label}: {tag} needs three numbers{hint}")
    if not all(math.isfinite(v) for v in values):
        raise ModelError(f"{label}: {tag} has a NaN or infinite value")
    if largest is not None and max(abs(v) for v in values) > largest:
        raise ModelError(
            f"{label}: {tag} is more than {largest:g} m from its parent (a unit slip, mm for m?); "
            "URDF lengths are metres"
        )
    return values


def _check_normalisable(axis: list[float], el: ET.Element | None, label: str) -> None:
    """Refuse an axis whose squared length under- or overflows: normalising it (``v / |v|``, as
    Pinocchio and deltatol do) would give NaN, zero or a rounded direction."""
    squared = sum(v * v for v in axis)  # plain float sums: an overflow is inf, not an exception
    if not sys.float_info.min <= squared < math.inf:
        text = el.attrib.get("xyz", "") if el is not None else ""
        way = "overflows" if squared == math.inf else "underflows"
        raise ModelError(
            f"{label}: <axis xyz={text!r}> cannot be normalised (its squared length {way} a double); "
            "give a unit vector, such as '0 0 1'"
        )


def _urdf_float(text: str) -> float:
    """``text`` as urdfdom reads a number (:data:`_URDF_NUMBER`); ``ValueError`` otherwise."""
    if not _URDF_NUMBER.match(text.strip()):
        raise ValueError(text)
    return float(text)


def _check_limit(el: ET.Element | None, label: str, unit: str) -> None:
    """A ``<limit>`` (of any joint type: urdfdom parses every one it finds) has effort and velocity,
    and its attributes are finite numbers with lower <= upper within :data:`MAX_LIMIT`."""
    if el is None:
        return
    for key in ("effort", "velocity"):
        if key not in el.attrib:
            raise ModelError(f"{label}: <limit> has no {key} attribute (urdfdom requires effort and velocity)")
    bounds = {}
    for key in ("lower", "upper", "effort", "velocity"):
        if key in el.attrib:
            try:
                bounds[key] = _urdf_float(el.attrib[key])
            except ValueError:
                raise ModelError(f"{label}: <limit {key}={el.attrib[key]!r}> is not a number") from None
            if not math.isfinite(bounds[key]):
                raise ModelError(f"{label}: <limit {key}={el.attrib[key]!r}> is not finite")
            if key in ("lower", "upper") and abs(bounds[key]) > MAX_LIMIT:
                raise ModelError(
                    f"{label}: <limit {key}={el.attrib[key]!r}> is beyond +-{MAX_LIMIT:g} {unit} "
                    "(deltatol.description.urdf_checks.MAX_LIMIT), no joint's range; give the joint's range, "
                    "or make it continuous if it has none"
                )
    if "lower" in bounds and "upper" in bounds and bounds["lower"] > bounds["upper"]:
        raise ModelError(
            f"{label}: <limit lower={el.attrib['lower']!r} upper={el.attrib['upper']!r}> has lower above upper"
        )


def _check_mimics(joints: list[ET.Element], where: object) -> None:
    """A ``<mimic>`` names a joint, with a finite multiplier and offset (Pinocchio's parser refuses
    the rest with "not a valid URDF model" on its stderr only). Whom it names is judged by
    ``structure.build_model``: a leader Pinocchio cannot order leaves the joint unfollowed."""
    for el in joints:
        mimic = el.find("mimic")
        if mimic is None:
            continue
        label = f"{where}: joint {el.attrib.get('name', '')!r}: <mimic"
        if not mimic.attrib.get("joint"):
            movable = [str(j.attrib.get("name")) for j in joints if j.attrib.get("type") in _MOVABLE and j is not el]
            raise ModelError(f"{label}> names no joint (give joint='...'); movable joints: {', '.join(movable[:12])}")
        for key in ("multiplier", "offset"):
            if key in mimic.attrib:
                text = mimic.attrib[key]
                try:
                    value = _urdf_float(text)
                except ValueError:
                    raise ModelError(f"{label} {key}={text!r}> is not a number") from None
                if not math.isfinite(value):
                    raise ModelError(f"{label} {key}={text!r}> is not a finite number")


def _warn_gazebo_joints(root: ET.Element, where: object) -> None:
    """Warn that joints defined inside ``<gazebo>`` blocks (a simulator's loop closures) are
    ignored: only the ``<joint>`` children of ``<robot>`` and deltatol's loop closures count."""
    ignored = [
        joint.attrib["name"]
        for block in root.iter("gazebo")
        for joint in block.iter("joint")
        if "name" in joint.attrib and (joint.find("parent") is not None or joint.find("child") is not None)
    ]
    if ignored:
        warnings.warn(
            f"{where}: joint(s) {', '.join(repr(n) for n in ignored)} inside <gazebo> blocks are ignored (a "
            "simulator's loop closures): the model is read without them, as an open chain unless it declares "
            "deltatol's <loop_closure> elements or closedloop<N>_A/_B frame pairs",
            DeltatolWarning,
            stacklevel=3,
        )


def _check_lock(root: ET.Element, name: str, value: float | str, where: object) -> None:
    el = next((j for j in root.findall("joint") if j.attrib.get("name") == name), None)
    if el is None or el.attrib.get("type") not in _MOVABLE:
        return  # the model builder names the movable joints
    kind = "length" if el.attrib.get("type") == "prismatic" else "angle"
    number = parse_quantity(value, kind, name=name, what="locked joint")
    if not math.isfinite(number):
        raise InvalidParameterError(name, value, "a locked joint's value must be finite")
    limit = el.find("limit")
    if el.attrib.get("type") == "continuous" or limit is None:
        return
    lower = float(limit.attrib.get("lower", "-inf"))
    upper = float(limit.attrib.get("upper", "inf"))
    if not lower - 1e-9 <= number <= upper + 1e-9:
        unit = "m" if kind == "length" else "rad"
        raise InvalidParameterError(
            name,
            value,
            f"the locked value {number:.6g} {unit} is outside the joint's limits [{lower:.6g}, {upper:.6g}]",
        )
