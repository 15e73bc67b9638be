"""Robots for the robot-selection tests (base link, SRDF group, xacro arguments, packages), and the
reference they are checked against: the subtree cut with ElementTree here and read by plain
Pinocchio (``pin.buildModelFromXML``), independently of deltatol's cutting and locking."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

_LIMIT = '<limit lower="-2" upper="2" effort="1" velocity="1"/>'


def _joint(name: str, kind: str, parent: str, child: str, xyz: str, rpy: str = "0 0 0", axis: str = "0 0 1") -> str:
    limit = _LIMIT if kind in ("revolute", "prismatic") else ""
    moving = f'<axis xyz="{axis}"/>{limit}' if kind not in ("fixed", "floating", "planar") else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/>{moving}</joint>'
    )


def mobile_manipulator() -> str:
    """A planar mobile base with two wheels, a prismatic torso, two 3R arms with a gripper jaw each,
    and a head; transmissions for every moving joint. The arms hang from ``torso_link``."""
    links = ["odom", "base_link", "wheel_l", "wheel_r", "torso_link", "head_link"]
    joints = [
        _joint("base_planar", "planar", "odom", "base_link", "0 0 0"),
        _joint("wheel_l_joint", "continuous", "base_link", "wheel_l", "0 0.2 0.05", axis="0 1 0"),
        _joint("wheel_r_joint", "continuous", "base_link", "wheel_r", "0 -0.2 0.05", axis="0 1 0"),
        _joint("torso_joint", "prismatic", "base_link", "torso_link", "0.05 0 0.4"),
        _joint("head_joint", "revolute", "torso_link", "head_link", "0 0 0.3"),
    ]
    for side, y in (("left", 0.15), ("right", -0.15)):
        chain = [f"{side}_l{i}" for i in range(1, 4)]
        links += [*chain, f"{side}_tool", f"{side}_jaw"]
        parents = ["torso_link", *chain[:2]]
        origins = [f"0.02 {y} 0.25", "0.1 0.01 0.03", "0.3 -0.02 0.01"]
        rpys = ["0.1 0 0.2", "-1.5707963 0 0", "0 0.3 0"]
        axes = ["0 0 1", "0 0 1", "0 1 0"]
        for i, (parent, child, xyz, rpy, axis) in enumerate(zip(parents, chain, origins, rpys, axes, strict=True)):
            joints.append(_joint(f"{side}_j{i + 1}", "revolute", parent, child, xyz, rpy, axis))
        joints.append(_joint(f"{side}_tool_joint", "fixed", chain[-1], f"{side}_tool", "0.25 0 0.005", "0 0.2 0"))
        joints.append(_joint(f"{side}_jaw_joint", "prismatic", f"{side}_tool", f"{side}_jaw", "0.02 0 0", axis="0 1 0"))
    moving = [j for j in ("torso_joint", "head_joint", "left_j1", "left_j2", "left_j3", "right_j1")]
    transmissions = "".join(
        f'<transmission name="t_{j}"><joint name="{j}"/><actuator name="m_{j}"/></transmission>' for j in moving
    )
    body = "".join(f'<link name="{n}"/>' for n in links) + "".join(joints) + transmissions
    return f'<?xml version="1.0"?>\n<robot name="mobile">{body}</robot>\n'


def cut_subtree(urdf: str, base: str) -> str:
    """``urdf`` reduced to the links below ``base`` and the joints between them (written here, not
    deltatol's cut)."""
    root = ET.fromstring(urdf)
    keep = {base}
    grew = True
    while grew:
        grew = False
        for joint in root.findall("joint"):
            parent = joint.find("parent").attrib["link"]  # type: ignore[union-attr]
            child = joint.find("child").attrib["link"]  # type: ignore[union-attr]
            if parent in keep and child not in keep:
                keep.add(child)
                grew = True
    for el in list(root):
        if (
            (el.tag == "link" and el.attrib["name"] not in keep)
            or (el.tag == "joint" and el.find("parent").attrib["link"] not in keep)
            or el.tag == "transmission"
        ):
            root.remove(el)
    return ET.tostring(root, encoding="unicode")


def plain_fk(urdf: str, tool: str, values: dict[str, float]) -> np.ndarray:
    """Plain Pinocchio: the origin of frame ``tool`` [m] with the named joints at ``values`` (the
    others at 0); revolute and prismatic joints only."""
    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    q = pin.neutral(model)
    for name, value in values.items():
        joint = model.joints[model.getJointId(name)]
        if joint.nq != 1:
            raise ValueError(f"{name}: the reference takes one-angle joints only")
        q[joint.idx_q] = value
    pin.framesForwardKinematics(model, data, q)
    out: np.ndarray = data.oMf[model.getFrameId(tool)].translation.copy()
    return out
