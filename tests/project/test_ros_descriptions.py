"""ROS descriptions nobody here wrote (vendored in tests/data; example-robot-data's PR2 and TIAGo): the
restricted expansion is xacro's, and the tool frame's FK is plain Pinocchio's.

The reference is independent of deltatol: plain xacro in a child process (``$(find pkg)`` is
``tests/data/pkg``, xacro's own evaluator, no deltatol hook), then ``pin.buildModelFromXML`` on
its text, and the tool frame's placement (relative to the base frame) at 20 seeded joint
configurations inside the limits; deltatol's placement must agree to 1e-12 m and 1e-12 in the
rotation matrix.

The tests of ``deltatol.load(..., xacro_args=..., base=..., srdf=..., group=...)`` (issue 22:
string xacro arguments, a base link cutting a mobile base or torso away, an SRDF group's chain)
need that API; they fail until it is merged.
"""

from __future__ import annotations

import functools
import importlib.metadata
import json
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import xacro
import yaml

import deltatol
from deltatol.description import models
from deltatol.description.packages import find_package
from deltatol.description.xacro_sandbox import Sandbox
from deltatol.errors import UnsafeDescriptionError

DATA = Path(__file__).parents[1] / "data"
#: the vendored ROS packages (a folder with a package.xml under tests/data)
PACKAGES = ("ur_description", "franka_description", "fanuc_m10ia_support", "fanuc_resources")
UR = DATA / "ur_description" / "urdf" / "ur.urdf.xacro"
UR_MOCKED = DATA / "ur_description" / "urdf" / "ur_mocked.urdf.xacro"
FR3 = DATA / "franka_description" / "robots" / "fr3" / "fr3.urdf.xacro"
M10IA = DATA / "fanuc_m10ia_support" / "urdf" / "m10ia.xacro"
M10IA7L = DATA / "fanuc_m10ia_support" / "urdf" / "m10ia7l.xacro"
UR_TYPES = ("ur3", "ur3e", "ur5", "ur5e", "ur10", "ur10e", "ur16e", "ur20", "ur30")
#: configurations per robot, tolerance of the tool frame's position [m] and rotation matrix
POSES, TOLERANCE = 20, 1e-12


def _pr2() -> Path:
    dist = importlib.metadata.distribution("example-robot-data")
    return Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))) / "pr2_description"


PR2 = _pr2() / "urdf" / "pr2.urdf"
PR2_SRDF = _pr2() / "srdf" / "pr2.srdf"
TIAGO = _pr2().parent / "tiago_description" / "robots" / "tiago.urdf"
#: a planar joint from a world link to the PR2's footprint (a mobile base as odometry gives it)
PLANAR = (
    '<link name="odom"/><joint name="base_planar_joint" type="planar"><parent link="odom"/>'
    '<child link="base_footprint"/><axis xyz="0 0 1"/></joint>'
)
#: the PR2's right arm, from torso_lift_link to its wrist (the SRDF group right_arm's chain)
PR2_RIGHT_ARM = [
    "r_shoulder_pan_joint",
    "r_shoulder_lift_joint",
    "r_upper_arm_roll_joint",
    "r_elbow_flex_joint",
    "r_forearm_roll_joint",
    "r_wrist_flex_joint",
    "r_wrist_roll_joint",
]

_PLAIN = """
import json, sys
import xacro
from xacro import substitution_args
data, path, mappings = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
substitution_args._eval_find = lambda package: data + "/" + package
sys.stdout.write(xacro.process_file(path, mappings=mappings).toxml())
"""


@functools.cache
def _plain_xacro(path: Path, mappings: tuple[tuple[str, str], ...] = ()) -> str:
    """xacro alone, in a child process (xacro keeps module globals): the reference expansion."""
    done = subprocess.run(
        [sys.executable, "-P", "-c", _PLAIN, str(DATA), str(path), json.dumps(dict(mappings))],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def _restricted(path: Path, mappings: Mapping[str, str]) -> str:
    """deltatol's default (restricted) expansion with string arguments: ``models.expand`` with
    its mappings given as xacro takes them (``expand`` itself passes numbers only)."""
    paths = [DATA.resolve()]
    with (
        models._XACRO_LOCK,
        Sandbox(path, [models.robots_dir()], lambda p: str(find_package(p, paths)), package_folders=paths) as box,
    ):
        try:
            text = box.serialize(xacro.process_file(str(path), mappings=dict(mappings)))
        except Exception:  # xacro wraps the sandbox's refusal: raise the refusal itself
            if box.failure is not None:
                raise box.failure from None
            raise
        assert box.failure is None, box.failure
        return text


def _joints(urdf: str) -> dict[str, tuple[str, str, str, list[float]]]:
    """Joint name -> (type, parent, child, origin xyz + rpy) of a URDF's ``<joint>`` elements."""
    out = {}
    for joint in ET.fromstring(urdf).findall("joint"):
        origin = joint.find("origin")
        numbers = [0.0] * 6
        if origin is not None:
            numbers = [float(v) for v in origin.get("xyz", "0 0 0").split() + origin.get("rpy", "0 0 0").split()]
        parent, child = joint.find("parent"), joint.find("child")
        assert parent is not None and child is not None
        out[joint.attrib["name"]] = (joint.attrib["type"], parent.attrib["link"], child.attrib["link"], numbers)
    return out


# --- the vendored files ------------------------------------------------------------------------


def test_the_vendored_packages_say_where_they_come_from() -> None:
    """Each vendored package: a package.xml naming it, its licence, a README with the source
    repository and the 40-digit commit; no meshes; the whole of tests/data under 1 MB."""
    for name in PACKAGES:
        folder = DATA / name
        manifest = (folder / "package.xml").read_text()
        assert re.search(rf"<name>\s*{name}\s*</name>", manifest), name
        assert (folder / "LICENSE").stat().st_size > 1000, name
        readme = (folder / "README.md").read_text()
        assert "https://github.com/" in readme and re.search(r"\b[0-9a-f]{40}\b", readme), name
        assert "Licence:" in readme and "Left out:" in readme, name
    files = [p for p in DATA.rglob("*") if p.is_file()]
    assert not [p for p in files if p.suffix.lower() in (".stl", ".dae", ".obj", ".glb", ".ply")]
    assert sum(p.stat().st_size for p in files) < 1_000_000


# --- the restricted expansion is xacro's (on this branch) --------------------------------------


EXPANSIONS = [
    *[(UR, {"ur_type": t, "name": "ur"}) for t in UR_TYPES],
    (UR, {"ur_type": "ur5e", "name": "ur", "tf_prefix": "left_", "safety_limits": "true"}),
    (UR_MOCKED, {"ur_type": "ur10e", "name": "ur"}),
    (FR3, {}),
    (FR3, {"hand": "false"}),
    (FR3, {"arm_prefix": "left", "ee_id": "franka_hand"}),
    (M10IA, {}),
    (M10IA7L, {}),
]


@pytest.mark.parametrize(
    ("path", "mappings"),
    EXPANSIONS,
    ids=[f"{p.name}-{'-'.join(m.values()) or 'defaults'}" for p, m in EXPANSIONS],
)
def test_the_restricted_expansion_is_xacros(path: Path, mappings: dict[str, str]) -> None:
    """The same text as plain xacro, so the same joints, links and origins; and the joints that
    are there are the robot's (six or seven revolute joints, a UR3's wrist 3 continuous; their
    origins numbers)."""
    plain = _plain_xacro(path, tuple(sorted(mappings.items())))
    assert _restricted(path, mappings) == plain
    joints = _joints(plain)
    revolute = [name for name, (kind, *_) in joints.items() if kind in ("revolute", "continuous")]
    assert len(revolute) == (7 if path == FR3 else 6), revolute
    assert all(len(origin) == 6 for *_, origin in joints.values())


def test_a_ur_parameter_file_outside_the_packages_is_refused(tmp_path: Path) -> None:
    """The UR top file takes its yaml files as arguments: one outside the package folders is
    not read (the description's own defaults are; plain xacro reads either)."""
    outside = tmp_path / "kinematics.yaml"
    outside.write_text((DATA / "ur_description" / "config" / "ur5e" / "default_kinematics.yaml").read_text())
    mappings = {"ur_type": "ur5e", "name": "ur", "kinematics_params": str(outside)}
    assert "shoulder_pan_joint" in _plain_xacro(UR, tuple(sorted(mappings.items())))
    with pytest.raises(UnsafeDescriptionError, match=r"xacro\.load_yaml.*outside the description's folder"):
        _restricted(UR, mappings)


@pytest.mark.parametrize("path", [FR3, M10IA, M10IA7L], ids=lambda p: p.name)
def test_expand_with_the_default_arguments_is_xacros(path: Path) -> None:
    """``models.expand`` itself (no string argument needed): xacro's text, joint for joint."""
    text = models.expand(path, {}, [DATA])
    assert text == _plain_xacro(path)
    assert _joints(text) == _joints(_plain_xacro(path))


def test_the_ur_expansion_carries_its_yaml_kinematics() -> None:
    """Independent of xacro: each UR joint's origin is the numbers of default_kinematics.yaml."""
    names = {
        "shoulder_pan_joint": "shoulder",
        "shoulder_lift_joint": "upper_arm",
        "elbow_joint": "forearm",
        "wrist_1_joint": "wrist_1",
        "wrist_2_joint": "wrist_2",
        "wrist_3_joint": "wrist_3",
    }
    for ur_type in ("ur3e", "ur5e", "ur10e"):
        kinematics = yaml.safe_load(
            (DATA / "ur_description" / "config" / ur_type / "default_kinematics.yaml").read_text()
        )
        joints = _joints(_restricted(UR, {"ur_type": ur_type, "name": "ur"}))
        for joint, key in names.items():
            expected = [float(kinematics["kinematics"][key][a]) for a in ("x", "y", "z", "roll", "pitch", "yaw")]
            assert np.allclose(joints[joint][3], expected, rtol=0, atol=1e-15), (ur_type, joint)


# --- FK against plain Pinocchio ------------------------------------------------------------------


def _plain_placements(urdf: str, base: str | None, tool: str, qs: dict[str, np.ndarray]) -> np.ndarray:
    """Plain Pinocchio: the tool frame in the base frame (the model's root if None), (N, 4, 4),
    at the configurations ``qs`` (joint name -> N values; every other joint at 0, or for
    continuous joints the angle 0)."""
    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    n = len(next(iter(qs.values())))
    out = np.empty((n, 4, 4))
    for i in range(n):
        q = pin.neutral(model)
        for name, values in qs.items():
            joint = model.joints[model.getJointId(name)]
            if joint.nq == 2:  # a continuous joint: (cos, sin)
                q[joint.idx_q : joint.idx_q + 2] = np.cos(values[i]), np.sin(values[i])
            else:
                q[joint.idx_q] = values[i]
        pin.framesForwardKinematics(model, data, q)
        placement = data.oMf[model.getFrameId(tool)]
        if base is not None:
            placement = data.oMf[model.getFrameId(base)].actInv(placement)
        out[i] = placement.homogeneous
    return out


def _configurations(robot: deltatol.Robot, seed: int) -> np.ndarray:
    """POSES joint vectors inside the limits; a continuous joint (no limits) within +-2 pi."""
    continuous = np.array([name in robot.continuous for name in robot.actuated])
    lower = np.where(continuous, -2 * np.pi, robot.lower)
    upper = np.where(continuous, 2 * np.pi, robot.upper)
    return np.random.default_rng(seed).uniform(lower, upper, size=(POSES, robot.n_actuated))


def _check_fk(robot: deltatol.Robot, urdf: str, base: str | None, tool: str, seed: int) -> None:
    q = _configurations(robot, seed)
    got = robot.pose(q)
    expected = _plain_placements(urdf, base, tool, {name: q[:, k] for k, name in enumerate(robot.actuated)})
    assert np.abs(got[:, :3, 3] - expected[:, :3, 3]).max() <= TOLERANCE
    assert np.abs(got[:, :3, :3] - expected[:, :3, :3]).max() <= TOLERANCE
    assert np.ptp(expected[:, :3, 3], axis=0).max() > 0.05  # the configurations move the tool


def test_fanuc_fk_is_plain_pinocchios() -> None:
    """A ROS-Industrial arm (two packages: the macro includes fanuc_resources' materials)."""
    robot = deltatol.load(M10IA, package_paths=[DATA])
    assert robot.tool_name == "tool0" and robot.actuated == [f"joint_{k}" for k in range(1, 7)]
    _check_fk(robot, _plain_xacro(M10IA), None, "tool0", seed=1)


def test_franka_with_its_hand_fk_is_plain_pinocchios() -> None:
    """FR3 with its hand (the default ``hand:=true``): the hand's TCP, the seven arm joints."""
    robot = deltatol.load(FR3, package_paths=[DATA], tool_frame="fr3_hand_tcp")
    assert robot.actuated == [f"fr3_joint{k}" for k in range(1, 8)]
    _check_fk(robot, _plain_xacro(FR3), None, "fr3_hand_tcp", seed=2)


# --- needs deltatol.load(..., xacro_args=..., base=..., srdf=..., group=...) (issue 22) -----------


@pytest.mark.parametrize("ur_type", ["ur3e", "ur5e", "ur10e"])
def test_ur_fk_is_plain_pinocchios(ur_type: str) -> None:
    """The official UR ROS 2 description, ``ur_type:=... name:=ur``: string arguments are never
    parameters; the joint origins are (the two numeric safety arguments are no geometry)."""
    args = {"ur_type": ur_type, "name": "ur"}
    robot = deltatol.load(UR, xacro_args=args, package_paths=[DATA], tool_frame="tool0")
    assert robot.actuated == [
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    ]
    plain = _plain_xacro(UR, tuple(sorted(args.items())))
    _check_fk(robot, plain, None, "tool0", seed=3)
    assert "ur_type" not in robot.parameters and "safety_k_position" not in robot.parameters
    for joint, (_, _, _, origin) in _joints(plain).items():
        assert [robot.parameters[f"{joint}.{a}"] for a in ("x", "y", "z", "roll", "pitch", "yaw")] == origin


def test_franka_hand_as_a_string_argument_fk_is_plain_pinocchios() -> None:
    """``hand:=true`` given (a string argument), a prefix too: the same robot, renamed."""
    args = {"hand": "true", "arm_prefix": "left"}
    robot = deltatol.load(FR3, xacro_args=args, package_paths=[DATA], tool_frame="left_fr3_hand_tcp")
    assert robot.actuated == [f"left_fr3_joint{k}" for k in range(1, 8)]
    _check_fk(robot, _plain_xacro(FR3, tuple(sorted(args.items()))), None, "left_fr3_hand_tcp", seed=4)


def test_pr2_right_arm_cut_at_the_torso_fk_is_plain_pinocchios() -> None:
    """A mobile base and a torso cut away by ``base=``: the right arm's seven joints move, the
    tool frame in torso_lift_link's frame is plain Pinocchio's with everything else at 0."""
    robot = deltatol.load(PR2, base="torso_lift_link", tool_frame="r_gripper_tool_frame")
    assert robot.actuated == PR2_RIGHT_ARM
    _check_fk(robot, PR2.read_text(), "torso_lift_link", "r_gripper_tool_frame", seed=5)


def test_pr2_srdf_group_fk_is_plain_pinocchios() -> None:
    """The SRDF group right_arm (chain torso_lift_link -> r_wrist_roll_link): its base and tip
    are the base and tool frames, its joints the moving ones."""
    robot = deltatol.load(PR2, srdf=PR2_SRDF, group="right_arm")
    assert robot.tool_name == "r_wrist_roll_link" and robot.actuated == PR2_RIGHT_ARM
    _check_fk(robot, PR2.read_text(), "torso_lift_link", "r_wrist_roll_link", seed=6)


def test_pr2_on_a_planar_base_cut_at_the_torso_fk_is_plain_pinocchios(tmp_path: Path) -> None:
    """The PR2 edited here onto a planar joint (odom -> base_footprint), which deltatol refuses
    as a robot's base; cut at the torso it is the right arm alone, as without the planar joint."""
    text = re.sub(r"(<robot[^>]*>)", lambda m: m.group(1) + PLANAR, PR2.read_text(), count=1)
    assert pin.buildModelFromXML(text).joints[1].shortname() == "JointModelPlanar"
    path = tmp_path / "pr2_planar.urdf"
    path.write_text(text)
    robot = deltatol.load(path, base="torso_lift_link", tool_frame="r_gripper_tool_frame")
    assert robot.actuated == PR2_RIGHT_ARM
    _check_fk(robot, text, "torso_lift_link", "r_gripper_tool_frame", seed=7)


def test_tiago_arm_cut_at_the_torso_fk_is_plain_pinocchios() -> None:
    """TIAGo: two continuous wheels and a prismatic torso below the arm; ``base=`` keeps the arm's
    seven joints (without it, the torso lift is one of the moving joints)."""
    assert "torso_lift_joint" in deltatol.load(TIAGO, tool_frame="arm_tool_link").actuated
    robot = deltatol.load(TIAGO, base="torso_lift_link", tool_frame="arm_tool_link")
    assert robot.actuated == [f"arm_{k}_joint" for k in range(1, 8)]
    _check_fk(robot, TIAGO.read_text(), "torso_lift_link", "arm_tool_link", seed=8)
