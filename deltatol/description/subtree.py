"""Cutting a URDF at a base link: the subtree below it becomes the whole model.

A mobile manipulator's URDF hangs its arm on a base with a planar or floating joint, wheels and
a torso; a humanoid's on a pelvis. ``--base LINK`` keeps LINK and everything below it and drops
the rest, so the model's root is LINK (fixed to the world, as Pinocchio's root link is). The
``<transmission>`` and ``<ros2_control>`` entries of the joints cut away go with them.
"""

from __future__ import annotations

import difflib
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from deltatol.errors import ModelError

#: top-level blocks that name joints (``<joint name=.../>`` children) and go with the joints cut away
_JOINT_BLOCKS = ("transmission", "ros2_control")


@dataclass(frozen=True)
class Cut:
    """A URDF cut at ``base``: its text and the joints and links cut away (document order)."""

    urdf: str
    base: str
    joints: tuple[str, ...]
    links: tuple[str, ...]


def cut_at(urdf: str, base: str, where: object = "the description") -> Cut:
    """``urdf`` without everything outside the subtree below link ``base``.

    Raises ModelError for a link the URDF does not have (naming the close matches and the root).
    """
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as exc:
        raise ModelError(f"{where}: not a valid URDF XML document: {exc}") from None
    links = [el.attrib.get("name", "") for el in root.findall("link")]
    if base not in links:
        close = difflib.get_close_matches(base, links, n=5, cutoff=0.5)
        hint = (
            f"close matches: {', '.join(close)}"
            if close
            else f"its links are {', '.join(links[:20])}" + (f" and {len(links) - 20} more" if len(links) > 20 else "")
        )
        raise ModelError(f"{where}: no link {base!r} to cut the model at (--base); {hint}")
    joints = root.findall("joint")
    children: dict[str, list[ET.Element]] = {}
    for joint in joints:
        parent = joint.find("parent")
        children.setdefault(parent.attrib.get("link", "") if parent is not None else "", []).append(joint)
    kept_links = {base}
    kept_joints: set[str] = set()
    todo = [base]
    while todo:
        link = todo.pop()
        for joint in children.get(link, []):
            child = joint.find("child")
            name = child.attrib.get("link", "") if child is not None else ""
            if name and name not in kept_links:
                kept_links.add(name)
                kept_joints.add(joint.attrib.get("name", ""))
                todo.append(name)
    cut_joints = [j.attrib.get("name", "") for j in joints if j.attrib.get("name", "") not in kept_joints]
    cut_links = [name for name in links if name not in kept_links]
    if not cut_joints and not cut_links:
        return Cut(urdf, base, (), ())
    dropped = set(cut_joints)
    for el in list(root):
        if (el.tag == "link" and el.attrib.get("name", "") not in kept_links) or (
            el.tag == "joint" and el.attrib.get("name", "") in dropped
        ):
            root.remove(el)
        elif el.tag in _JOINT_BLOCKS:
            named = el.findall("joint")
            for joint in named:
                if joint.attrib.get("name", "") in dropped:
                    el.remove(joint)
            if named and not el.findall("joint"):
                root.remove(el)
    return Cut(ET.tostring(root, encoding="unicode"), base, tuple(cut_joints), tuple(cut_links))
