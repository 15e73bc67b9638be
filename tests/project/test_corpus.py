"""Every URDF of example-robot-data (descriptions nobody here wrote): right numbers or a clear refusal.

For each file: the parameters deltatol exposes equal the joint origins yourdfpy reads (a
second URDF library); a perturbed joint origin moves the tool exactly as Pinocchio does on a
copy of the file edited here; ``deltatol variants`` writes files that differ from the source
only where its index says.
"""

from __future__ import annotations

import csv
import importlib.metadata
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

import deltatol
from deltatol.cli import main


def _corpus() -> list[Path]:
    """The URDFs of PyPI's example-robot-data (a test dependency; its wheel ships files only)."""
    dist = importlib.metadata.distribution("example-robot-data")
    assert dist.version == "6.0.0", f"the corpus counts below are for 6.0.0, not {dist.version}"
    share = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    return sorted(share.rglob("*.urdf"))


CORPUS = _corpus()

#: the files deltatol refuses, and the reason its error must give (every other file loads)
REFUSED = {
    "quadrotor_base": "no joints",  # a rigid body alone
    "ur3": "no joints",  # an empty <robot> element (the file is a stub)
    "iris_simple": "no movable joint",  # rotors on fixed joints
}


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _deepest_leaf(urdf: yourdfpy.URDF) -> tuple[str, list[str]]:
    """The end link reached through the most movable joints (none a mimic joint), and those joints."""
    by_child = {j.child: j for j in urdf.robot.joints}
    parents = {j.parent for j in urdf.robot.joints}
    best: tuple[str, list[str]] = ("", [])
    for link in (lk.name for lk in urdf.robot.links if lk.name not in parents):
        chain, node, mimic = [], link, False
        while node in by_child:
            joint = by_child[node]
            mimic |= joint.mimic is not None
            if joint.type != "fixed":
                chain.append(joint.name)
            node = joint.parent
        if not mimic and len(chain) > len(best[1]):
            best = (link, chain[::-1])
    return best


def _edited_copy(source: Path, target: Path, joint: str, axis: int, value: float) -> None:
    """``source`` with one number of one joint's origin replaced (axes: x y z roll pitch yaw)."""
    tree = ET.parse(source)
    for el in tree.getroot().findall("joint"):
        if el.attrib["name"] == joint:
            origin = el.find("origin")
            if origin is None:
                origin = ET.SubElement(el, "origin")
            xyz = [float(v) for v in origin.attrib.get("xyz", "0 0 0").split()]
            rpy = [float(v) for v in origin.attrib.get("rpy", "0 0 0").split()]
            numbers = xyz + rpy
            numbers[axis] = value
            origin.attrib["xyz"] = " ".join(repr(v) for v in numbers[:3])
            origin.attrib["rpy"] = " ".join(repr(v) for v in numbers[3:])
    tree.write(target)


def _reference_tool(path: Path, tool: str, joints: dict[str, float]) -> np.ndarray:
    """Tool point [m] by plain Pinocchio on a file: named joints set, every other joint neutral."""
    try:
        model = pin.buildModelFromUrdf(str(path), mimic=True)
    except ValueError:  # a mimic joint on another branch than its leader: read them as plain joints
        model = pin.buildModelFromUrdf(str(path))
    q = pin.neutral(model)
    for name, value in joints.items():
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:  # Pinocchio's continuous joint: (cos, sin)
            q[joint.idx_q : joint.idx_q + 2] = (math.cos(value), math.sin(value))
        else:
            q[joint.idx_q] = value
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(tool, pin.BODY)].translation.copy()


def _elements(root: ET.Element) -> list[tuple[str, dict[str, str]]]:
    return [(el.tag, dict(el.attrib)) for el in root.iter()]


@pytest.mark.slow
@pytest.mark.parametrize("path", CORPUS, ids=[p.stem for p in CORPUS])
def test_corpus_file(path: Path, tmp_path: Path) -> None:
    tool = ""
    try:
        description = deltatol.describe(path)
        reference = yourdfpy.URDF.load(
            str(path), load_meshes=False, build_scene_graph=False, build_collision_scene_graph=False
        )
        tool, chain = _deepest_leaf(reference)
        robot = deltatol.Robot(description, tool_frame=tool)
    except deltatol.DeltatolError as exc:
        assert path.stem in REFUSED, f"refused: {exc}"
        assert REFUSED[path.stem] in str(exc)
        return
    assert path.stem not in REFUSED, "loads, but is listed as refused"
    # every exposed parameter equals the file's joint origin, read by a second library
    assert {k.rsplit(".", 1)[0] for k in description.defaults} == {j.name for j in reference.robot.joints}
    for joint in reference.robot.joints:
        origin = joint.origin if joint.origin is not None else np.eye(4)
        v = [description.defaults[f"{joint.name}.{a}"] for a in ("x", "y", "z", "roll", "pitch", "yaw")]
        assert np.allclose(v[:3], origin[:3, 3], atol=1e-12), joint.name
        assert np.allclose(_rpy_matrix(*v[3:]), origin[:3, :3], atol=1e-12), joint.name

    # the moving joints are the chain to the tool, nothing else
    assert robot.actuated == [n for n in list(robot.model.names)[1:] if n in chain]
    rng = np.random.default_rng(abs(hash(path.stem)) % 2**32)
    lower = np.maximum(robot.lower, -np.pi)
    upper = np.minimum(robot.upper, np.pi)
    q = rng.uniform(lower, upper)
    joints = dict(zip(robot.actuated, q, strict=True))
    nominal = robot.fk(q)
    assert np.allclose(nominal, _reference_tool(path, tool, joints), atol=1e-12)
    # a perturbed origin of the second joint of the chain (an offset and an angle)
    moved = chain[min(1, len(chain) - 1)]
    for axis, step in ((0, 1e-4), (3, 1e-3)):
        key = f"{moved}.{('x', 'y', 'z', 'roll', 'pitch', 'yaw')[axis]}"
        value = description.defaults[key] + step
        built = robot.variant(**{key: value})
        _edited_copy(path, tmp_path / "edited.urdf", moved, axis, value)
        assert np.allclose(built.fk(q), _reference_tool(tmp_path / "edited.urdf", tool, joints), atol=1e-12), key

    # variants differ from the source only where index.csv says
    key = f"{moved}.z"
    out = tmp_path / "variants"
    assert (
        main(["variants", str(path), "--tool", tool, "--tol", f"{key}=0.1mm", "--mode", "corners", "--out", str(out)])
        == 0
    )
    with (out / "index.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2
    source = _elements(ET.parse(path).getroot())
    for row in rows:
        written = _elements(ET.parse(out / row["file"]).getroot())
        assert len(written) == len(source)
        changed = [(a, b) for a, b in zip(source, written, strict=True) if a != b]
        assert len(changed) == 1, changed
        (tag, before), (tag2, after) = changed[0]
        assert tag == tag2 == "origin"
        xyz_before = [float(v) for v in before.get("xyz", "0 0 0").split()]
        xyz_after = [float(v) for v in after["xyz"].split()]
        assert xyz_after[:2] == xyz_before[:2] and xyz_after[2] == float(row[f"{key}_m"])
        rpy_before = [float(v) for v in before.get("rpy", "0 0 0").split()]
        assert [float(v) for v in after.get("rpy", "0 0 0").split()] == rpy_before
        assert abs(float(row[f"{key}_deviation_m"])) == pytest.approx(1e-4, abs=1e-15)
        assert float(row[f"{key}_m"]) == pytest.approx(description.defaults[key] + float(row[f"{key}_deviation_m"]))


def _file(stem: str) -> Path:
    return next(p for p in CORPUS if p.stem == stem)


def test_tool_on_an_unfollowed_mimic_joint_is_refused() -> None:
    """Romeo's finger joints mimic a leader on another branch, which Pinocchio 4.1 cannot tie:
    a tool on such a finger is refused with the reason; the other fingers' mimics do not matter."""
    with pytest.raises(deltatol.ModelError, match=r"LFinger12, LFinger13.*cannot order"):
        deltatol.load(_file("romeo"), tool_frame="LFinger13Link")
    assert "LFinger13" not in deltatol.load(_file("romeo"), tool_frame="LWristRollLink").actuated


def test_panda_gripper_mimic_and_lock() -> None:
    """The Panda has no tool0 and two fingers: the error lists the end links; on a finger, the
    mimic finger follows its leader (8 joints, not 9); locked, the finger is held."""
    panda = _file("panda")
    with pytest.raises(deltatol.ToolFrameError, match="panda_hand_tcp, panda_leftfinger, panda_rightfinger"):
        deltatol.load(panda)
    finger = deltatol.load(panda, tool_frame="panda_rightfinger")
    assert finger.actuated == [f"panda_joint{i}" for i in range(1, 8)] + ["panda_finger_joint1"]
    q = np.r_[0.1, 0.2, 0.1, -1.0, 0.1, 1.0, 0.1, 0.03]
    # the right finger mimics the left one: plain Pinocchio with both fingers at 0.03 m
    model = pin.buildModelFromUrdf(str(panda))
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.r_[q, 0.03])
    assert np.allclose(finger.fk(q), data.oMf[model.getFrameId("panda_rightfinger", pin.BODY)].translation, atol=1e-12)
    locked = deltatol.load(panda, tool_frame="panda_rightfinger", lock={"panda_finger_joint1": 0.03})
    assert locked.actuated == [f"panda_joint{i}" for i in range(1, 8)]
    assert np.allclose(locked.fk(q[:7]), finger.fk(q), atol=1e-12)
    with pytest.raises(deltatol.ModelError, match="mimic joint of 'panda_finger_joint1'"):
        deltatol.load(panda, tool_frame="panda_hand_tcp", lock={"panda_finger_joint2": 0.0})


def test_so100_jaw_is_not_an_axis_of_the_arm() -> None:
    """The SO-100's one end link is its moving jaw, so by default the jaw joint (``gripper``)
    carries the tool; with the tool on the gripper body, or the jaw locked, the arm has its
    five axes and the tool point is the same as plain Pinocchio's."""
    so100 = _file("so100")
    arm = ["shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll"]
    assert deltatol.load(so100).tool_name == "jaw"
    assert deltatol.load(so100).actuated == [*arm, "gripper"]
    on_body = deltatol.load(so100, tool_frame="gripper")
    assert on_body.actuated == arm
    locked = deltatol.load(so100, lock={"gripper": 0.2})
    assert locked.actuated == arm
    q = np.array([0.1, 0.5, -0.3, 0.2, -0.1])
    model = pin.buildModelFromUrdf(str(so100))
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.r_[q, 0.2])
    assert np.allclose(locked.fk(q), data.oMf[model.getFrameId("jaw", pin.BODY)].translation, atol=1e-12)
