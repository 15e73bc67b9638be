"""MoveIt's SRDF: a planning group names the arm of a larger robot.

An SRDF (``<robot>`` with ``<group name=...>`` elements) is untrusted input like a URDF: it is
read through the same checks (``urdf_checks.read_description``: a regular file of bounded size,
no entity declarations, bounded depth). A group is one of, or a mix through ``<group name=.../>``
references to other groups:

- ``<chain base_link="B" tip_link="T"/>``: the model is cut at B, the tool frame is T and the
  moving joints are the movable joints from B to T;
- ``<joint name=.../>`` elements: the moving joints; they must lie on one chain, whose base is the
  parent link of the first and whose tip is the child link of the last;
- ``<link name=.../>`` elements: the joints that carry these links, as above.
"""

from __future__ import annotations

import difflib
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from deltatol._arguments import file_path
from deltatol.description.structure import JointDecl
from deltatol.description.urdf_checks import read_description
from deltatol.errors import ModelError

_MOVABLE = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class Group:
    """One ``<group>`` as the SRDF writes it (references to subgroups not yet followed)."""

    name: str
    chains: tuple[tuple[str, str], ...]
    joints: tuple[str, ...]
    links: tuple[str, ...]
    subgroups: tuple[str, ...]


@dataclass(frozen=True)
class GroupChain:
    """What a group gives the model: the base link to cut at, the tip link (the default tool
    frame), the links from base to tip and the group's moving joints on that chain."""

    group: str
    base: str
    tip: str
    links: tuple[str, ...]
    joints: tuple[str, ...]


def read_srdf(path: str | os.PathLike[str]) -> dict[str, Group]:
    """The groups of the SRDF file at ``path``, by name (ModelError for a file that is no SRDF)."""
    where = file_path(path, "srdf")
    text = read_description(where, "SRDF file")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"{where}: not valid XML ({exc})") from None
    if root.tag != "robot":
        raise ModelError(f"{where}: not an SRDF file (its root element is <{root.tag}>, not <robot>)")
    groups: dict[str, Group] = {}
    for el in root.findall("group"):
        name = el.attrib.get("name", "")
        chains = []
        for chain in el.findall("chain"):
            if "base_link" not in chain.attrib or "tip_link" not in chain.attrib:
                raise ModelError(f"{where}: group {name!r} has a <chain> without base_link and tip_link")
            chains.append((chain.attrib["base_link"], chain.attrib["tip_link"]))
        groups[name] = Group(
            name,
            tuple(chains),
            tuple(j.attrib.get("name", "") for j in el.findall("joint")),
            tuple(k.attrib.get("name", "") for k in el.findall("link")),
            tuple(g.attrib.get("name", "") for g in el.findall("group")),
        )
    return groups


def group_chain(groups: dict[str, Group], name: str, joints: list[JointDecl], where: object) -> GroupChain:
    """The chain group ``name`` gives on a URDF with ``joints`` (``structure.parse_joints``).

    Raises ModelError for a group the SRDF lacks (naming its groups), a group that names links or
    joints the URDF lacks, or whose joints do not lie on one chain.
    """
    if name not in groups:
        close = difflib.get_close_matches(name, list(groups), n=3, cutoff=0.5)
        hint = f" (close: {', '.join(close)})" if close else ""
        raise ModelError(f"{where}: no group {name!r}{hint}; its groups are {', '.join(sorted(groups)) or '(none)'}")
    chains: list[tuple[str, str]] = []
    members: list[str] = []
    links: list[str] = []
    seen: list[str] = []
    todo = [name]
    while todo:
        current = todo.pop(0)
        if current in seen:
            continue
        seen.append(current)
        if current not in groups:
            raise ModelError(f"{where}: group {seen[0]!r} refers to group {current!r}, which the file does not have")
        group = groups[current]
        chains += [c for c in group.chains if c not in chains]
        members += [j for j in group.joints if j not in members]
        links += [k for k in group.links if k not in links]
        todo += list(group.subgroups)
    by_child = {j.child: j for j in joints}
    by_name = {j.name: j for j in joints}
    known_links = {j.child for j in joints} | {j.parent for j in joints}
    if len(chains) > 1:
        raise ModelError(f"{where}: group {name!r} holds {len(chains)} chains; deltatol takes one chain (one arm)")
    if chains:
        base, tip = chains[0]
        for link in (base, tip):
            if link not in known_links:
                raise ModelError(
                    f"{where}: the chain of group {name!r} names link {link!r}, which the URDF does not have"
                )
        path = _path(by_child, base, tip)
        if path is None:
            raise ModelError(f"{where}: the chain of group {name!r}: link {tip!r} does not hang below {base!r}")
        moving = [j.name for j in path if j.type in _MOVABLE]
        return GroupChain(name, base, tip, (base, *(j.child for j in path)), tuple(moving))
    for link in links:
        if link not in known_links:
            raise ModelError(f"{where}: group {name!r} names link {link!r}, which the URDF does not have")
        if link in by_child and by_child[link].name not in members:
            members.append(by_child[link].name)
    if not members:
        raise ModelError(f"{where}: group {name!r} names no chain, joint or link")
    for joint in members:
        if joint not in by_name:
            close = difflib.get_close_matches(joint, list(by_name), n=3, cutoff=0.5)
            raise ModelError(
                f"{where}: group {name!r} names joint {joint!r}, which the URDF does not have"
                + (f" (close: {', '.join(close)})" if close else "")
            )
    ordered = sorted(members, key=lambda j: _depth(by_child, by_name[j].child))
    first, last = by_name[ordered[0]], by_name[ordered[-1]]
    path = _path(by_child, first.parent, last.child)
    on_path = {j.name for j in path} if path is not None else set()
    off = [j for j in ordered if j not in on_path]
    if off:
        raise ModelError(
            f"{where}: the joints of group {name!r} do not form one chain: {', '.join(off)} not on the chain from "
            f"{first.parent!r} to {last.child!r}"
        )
    moving = [j for j in ordered if by_name[j].type in _MOVABLE]
    chain = (first.parent, *(j.child for j in path or []))  # path is not None: every member is on it
    return GroupChain(name, first.parent, last.child, chain, tuple(moving))


def _path(by_child: dict[str, JointDecl], base: str, tip: str) -> list[JointDecl] | None:
    """The joints from link ``base`` down to link ``tip`` (base first), or None if ``tip`` does
    not hang below ``base``."""
    path: list[JointDecl] = []
    link = tip
    seen: set[str] = set()
    while link != base:
        joint = by_child.get(link)
        if joint is None or link in seen:
            return None
        seen.add(link)
        path.append(joint)
        link = joint.parent
    return path[::-1]


def _depth(by_child: dict[str, JointDecl], link: str) -> int:
    depth, seen = 0, set()
    while link in by_child and link not in seen:
        seen.add(link)
        link = by_child[link].parent
        depth += 1
    return depth
