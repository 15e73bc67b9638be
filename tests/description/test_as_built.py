"""As-built values and as-built URDF / Universal Robots yaml files mapped onto a description's
parameters (``deltatol.description.as_built``, ``deltatol.description.ur_kinematics``)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.description.as_built import as_built_value, read_as_built_urdf
from deltatol.description.ur_kinematics import read_as_built_yaml
from deltatol.errors import DeltatolError, InvalidParameterError, UnitError


@pytest.mark.parametrize(
    ("text", "kind", "nominal", "expected"),
    [
        ("+40um", "length", 0.4, 0.40004),  # a sign: a deviation from the nominal
        ("-30um", "length", 0.4, 0.39997),
        ("+0.01deg", "angle", 0.0, math.radians(0.01)),
        ("-1mm", "offset", -0.425, -0.426),
        ("0.40004m", "length", 0.4, 0.40004),  # no sign: absolute
        ("400.04mm", "length", 0.4, 0.40004),
        ("abs:-0.4251m", "offset", -0.425, -0.4251),  # a signed absolute value
        ("0", "offset", 0.3, 0.0),
        (0.5, "length", 0.4, 0.5),  # a number (a program's file, a ROS yaml): absolute, SI
    ],
)
def test_one_rule_for_an_as_built_value(text: object, kind: str, nominal: float, expected: float) -> None:
    assert as_built_value(text, kind, nominal, "test", "p") == pytest.approx(expected, abs=1e-15)


def test_an_as_built_value_without_a_unit_is_refused() -> None:
    with pytest.raises(UnitError, match="no unit"):
        as_built_value("+40", "length", 0.4, "--as-built-set p=+40", "p")
    with pytest.raises(UnitError):
        as_built_value("+1deg", "length", 0.4, "--as-built-set p=+1deg", "p")


# ---------------------------------------------------------------- as-built URDFs of a xacro
def test_a_varied_delta_urdf_gives_back_its_parameters(tmp_path: Path) -> None:
    nominal = deltatol.load("delta_revolute")
    truth = {"upper_arm_1": 0.40004, "lower_arm_2b": 1.00003, "base_radius_3": 0.20001, "platform_radius_1": 0.0501}
    path = tmp_path / "built.urdf"
    path.write_text(nominal.description.urdf(truth))  # the expansion with these arguments
    got = read_as_built_urdf(path, nominal.description, nominal.overrides)
    values, want = nominal.description.values(got), nominal.description.values(truth)
    assert max(abs(values[k] - want[k]) for k in want) < 1e-9


def _edit(text: str, pattern: str, replacement: str) -> str:
    edited, count = re.subn(pattern, replacement, text, count=1)
    assert count == 1, pattern
    return edited


def test_an_as_built_urdf_of_another_structure_is_refused_with_every_difference(tmp_path: Path) -> None:
    nominal = deltatol.load("abb_irb2600")
    text = nominal.urdf
    text = _edit(text, r'(<joint name="joint_2" type=")revolute', r"\1prismatic")
    text = _edit(text, r'(<joint name="joint_3"[^>]*>(?:(?!</joint>).)*?<axis xyz=")[^"]*', r"\g<1>1 0 0")
    text = _edit(text, r'(<joint name="joint_5"[^>]*>(?:(?!</joint>).)*?<limit[^>]*lower=")[^"]*', r"\g<1>-0.5")
    text = _edit(text, r'<joint name="joint_6".*?</joint>', "")
    path = tmp_path / "other.urdf"
    path.write_text(text)
    with pytest.raises(InvalidParameterError) as caught:
        read_as_built_urdf(path, nominal.description, nominal.overrides)
    message = str(caught.value)
    for part in ("joint 'joint_2': type 'prismatic'", "joint 'joint_3': axis", "joint 'joint_5': limit lower",
                 "joint 'joint_6' missing"):  # fmt: skip
        assert part in message, part


def test_an_as_built_urdf_no_parameter_values_explain_is_refused_with_its_joints(tmp_path: Path) -> None:
    nominal = deltatol.load("abb_irb2600")
    text = nominal.urdf
    # joint_1's origin moved sideways: d1 sets its height only; no argument moves it along y
    text = _edit(
        text, r'(<joint name="joint_1"[^>]*>(?:(?!</joint>).)*?<origin[^>]*xyz=")([^ "]+) ([^ "]+)', r"\1\2 0.00002"
    )
    path = tmp_path / "sideways.urdf"
    path.write_text(text)
    with pytest.raises(InvalidParameterError, match=r"no values of abb_irb2600's parameters.*joint_1 \(2e\+04 nm"):
        read_as_built_urdf(path, nominal.description, nominal.overrides)


# ---------------------------------------------------------------- plain URDFs (origins as parameters)
def _ur5() -> Path:
    import importlib.metadata

    robots = importlib.metadata.distribution("example-robot-data").locate_file(
        "cmeel.prefix/share/example-robot-data/robots"
    )
    return Path(str(robots)) / "ur_description" / "urdf" / "ur5_robot.urdf"


def test_a_calibrated_plain_urdf_is_read_as_its_joint_origins(tmp_path: Path) -> None:
    nominal = deltatol.load(_ur5())  # a description nobody here wrote
    text = _ur5().read_text()
    text = text.replace('xyz="0.0 -0.1197 0.425"', 'xyz="0.0 -0.11975 0.42512"')  # elbow_joint, edited by hand
    text = text.replace(
        'rpy="0.0 1.57079632679 0.0" xyz="0.0 0.0 0.39225"', 'rpy="0.0001 1.57079632679 0.0" xyz="0.0 0.0 0.39225"'
    )
    path = tmp_path / "ur5_calibrated.urdf"
    path.write_text(text)
    got = read_as_built_urdf(path, nominal.description, nominal.overrides)
    assert got == {"elbow_joint.y": -0.11975, "elbow_joint.z": 0.42512, "wrist_1_joint.roll": 0.0001}


# ---------------------------------------------------------------- Universal Robots kinematics yaml
#: ur5e's default_kinematics.yaml (ROS 2 ur_description), the entries of the issue
UR5E = {
    "shoulder": (0, 0, 0.1625, 0, 0, 0),
    "upper_arm": (0, 0, 0, 1.570796327, 0, 0),
    "forearm": (-0.425, 0, 0, 0, 0, 0),
    "wrist_1": (-0.3922, 0, 0.1333, 0, 0, 0),
    "wrist_2": (0, -0.0997, -2.044881182297852e-11, 1.570796327, 0, 0),
    "wrist_3": (0, 0.0996, -2.042830148012698e-11, 1.570796326589793, 3.141592653589793, 3.141592653589793),
}
_JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]
_LINKS = ["base_link_inertia", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link",
          "wrist_3_link"]  # fmt: skip


def ur_urdf(prefix: str = "", origins: dict[str, tuple[float, ...]] = UR5E) -> str:
    """A hand-made URDF with ur_macro.xacro's six joints, their origins the yaml's entries."""
    links = "".join(f'<link name="{prefix}{n}"/>' for n in ["base_link", *_LINKS, "flange", "tool0"])
    joints = [
        f'<joint name="{prefix}base_link-base_link_inertia" type="fixed"><parent link="{prefix}base_link"/>'
        f'<child link="{prefix}base_link_inertia"/><origin xyz="0 0 0" rpy="0 0 3.141592653589793"/></joint>'
    ]
    for i, (entry, joint) in enumerate(zip(UR5E, _JOINTS, strict=True)):
        x, y, z, r, p, w = origins[entry]
        joints.append(
            f'<joint name="{prefix}{joint}" type="revolute"><parent link="{prefix}{_LINKS[i]}"/>'
            f'<child link="{prefix}{_LINKS[i + 1]}"/><origin xyz="{x!r} {y!r} {z!r}" rpy="{r!r} {p!r} {w!r}"/>'
            '<axis xyz="0 0 1"/><limit lower="-6.28" upper="6.28" effort="150" velocity="3.14"/></joint>'
        )
    joints.append(
        f'<joint name="{prefix}wrist_3-flange" type="fixed"><parent link="{prefix}wrist_3_link"/>'
        f'<child link="{prefix}flange"/><origin xyz="0 0 0" rpy="0 -1.5707963267948966 -1.5707963267948966"/></joint>'
        f'<joint name="{prefix}flange-tool0" type="fixed"><parent link="{prefix}flange"/>'
        f'<child link="{prefix}tool0"/><origin xyz="0 0 0" rpy="1.5707963267948966 0 1.5707963267948966"/></joint>'
    )
    return f'<robot name="ur5e">{links}{"".join(joints)}</robot>'


def yaml_text(origins: dict[str, tuple[object, ...]], extra: str = "") -> str:
    keys = ("x", "y", "z", "roll", "pitch", "yaw")
    lines = ["kinematics:"]
    for entry, values in origins.items():
        lines.append(f"  {entry}: {{" + ", ".join(f"{k}: {v}" for k, v in zip(keys, values, strict=True)) + "}")
    return "\n".join(lines) + "\n  hash: calib_12345\n" + extra


@pytest.mark.parametrize("prefix", ["", "left_"])
def test_a_ur_calibration_yaml_gives_the_joint_origins(tmp_path: Path, prefix: str) -> None:
    (tmp_path / "ur5e.urdf").write_text(ur_urdf(prefix))
    nominal = deltatol.load(tmp_path / "ur5e.urdf")
    calibrated = {k: tuple(v) for k, v in UR5E.items()}
    calibrated["forearm"] = (-0.42512, 0.0001, 0.00003, 0.0, 0.0, 0.0002)
    calibrated["wrist_2"] = (0, "abs:-0.0998m", "-10um", "+0.001deg", 0, 0)  # the as-built rule
    path = tmp_path / "calibration.yaml"
    path.write_text(yaml_text(calibrated))
    got = read_as_built_yaml(path, nominal.description, nominal.overrides)
    p = prefix
    assert got == {
        f"{p}elbow_joint.x": -0.42512,
        f"{p}elbow_joint.y": 0.0001,
        f"{p}elbow_joint.z": 0.00003,
        f"{p}elbow_joint.yaw": 0.0002,
        f"{p}wrist_2_joint.y": -0.0998,
        f"{p}wrist_2_joint.z": pytest.approx(-2.044881182297852e-11 - 10e-6, abs=1e-18),
        f"{p}wrist_2_joint.roll": pytest.approx(1.570796327 + math.radians(0.001), abs=1e-15),
    }


def test_a_ur_yaml_for_a_robot_without_the_ur_joints_names_them(tmp_path: Path) -> None:
    path = tmp_path / "calibration.yaml"
    path.write_text(yaml_text(dict(UR5E)))
    nominal = deltatol.load("abb_irb2600")
    with pytest.raises(InvalidParameterError, match="lacks the joints shoulder_pan_joint, shoulder_lift_joint"):
        read_as_built_yaml(path, nominal.description, nominal.overrides)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("kinematics: [1, 2]\n", "mapping 'kinematics:'"),
        ("just text\n", "mapping 'kinematics:'"),
        ("kinematics: {shoulder: {x: 0}\n", "not valid YAML"),
        ("!!python/object/apply:os.system ['echo hi']\n", "not valid YAML"),
        (yaml_text({k: v for k, v in UR5E.items() if k != "wrist_3"}), "missing entries wrist_3"),
        (yaml_text({**UR5E, "elbow": UR5E["forearm"]}), "unknown entries elbow"),
        (yaml_text({**UR5E, "forearm": (-0.425, 0, 0, 0, 0, ".nan")}), "finite"),
        (yaml_text({**UR5E, "forearm": (-425, 0, 0, 0, 0, 0)}), "at most"),
        (yaml_text({**UR5E, "forearm": (-0.425, 0, 0, 0, 0, "true")}), "a number"),
        (yaml_text({**UR5E, "forearm": (-0.425, 0, 0, 0, 0, "+5 apples")}), "apples"),
    ],
)
def test_a_junk_yaml_is_a_deltatol_error(tmp_path: Path, text: str, match: str) -> None:
    (tmp_path / "ur5e.urdf").write_text(ur_urdf())
    nominal = deltatol.load(tmp_path / "ur5e.urdf")
    path = tmp_path / "junk.yaml"
    path.write_text(text)
    with pytest.raises(DeltatolError, match=match):
        read_as_built_yaml(path, nominal.description, nominal.overrides)


def test_a_yaml_that_is_no_regular_file_or_too_big_is_refused(tmp_path: Path) -> None:
    (tmp_path / "ur5e.urdf").write_text(ur_urdf())
    nominal = deltatol.load(tmp_path / "ur5e.urdf")
    (tmp_path / "folder.yaml").mkdir()
    with pytest.raises(DeltatolError, match=r"folder\.yaml"):
        read_as_built_yaml(tmp_path / "folder.yaml", nominal.description, nominal.overrides)
    big = tmp_path / "big.yaml"
    big.write_text(yaml_text(dict(UR5E)) + "#" * 2**21 + "\n")
    with pytest.raises(DeltatolError, match=r"big\.yaml"):
        read_as_built_yaml(big, nominal.description, nominal.overrides)


def test_the_hand_made_ur_urdf_has_the_yaml_origins() -> None:
    """The oracle above: Pinocchio's joint placements of the hand-made URDF are the yaml's entries."""
    import pinocchio as pin

    model = pin.buildModelFromXML(ur_urdf())
    placement = model.jointPlacements[model.getJointId("elbow_joint")]
    assert np.allclose(placement.translation, [-0.425, 0, 0]) and np.allclose(placement.rotation, np.eye(3))


def test_the_written_kinematics_yaml_holds_floats_pyyaml_reads_as_floats() -> None:
    """``1e-05`` is text to YAML 1.1 (PyYAML, xacro's load_yaml): written as ``1.0e-05``."""
    import yaml

    from deltatol.description.as_built import joint_origins
    from deltatol.description.ur_kinematics import kinematics_text

    origins = {k: tuple(v) for k, v in UR5E.items()}
    origins["forearm"] = (-0.425, 1e-05, 3e-21, 0.0, 0.0, -2e-7)
    data = yaml.safe_load(kinematics_text(joint_origins(ur_urdf(origins=origins))))["kinematics"]
    assert data["forearm"] == {"x": -0.425, "y": 1e-05, "z": 3e-21, "roll": 0.0, "pitch": 0.0, "yaw": -2e-7}
    assert all(isinstance(v, float) for e in UR5E for v in data[e].values())
    assert data["wrist_3"]["pitch"] == 3.141592653589793 and data["hash"].startswith("calib_")


def _ur_xacro(tmp_path: Path) -> Path:
    """The hand-made UR URDF as a deltatol-authored xacro (it declares its parameters) whose arguments
    set the forearm and the upper arm."""
    text = ur_urdf().replace('<robot name="ur5e">', '<robot name="ur_args" xmlns:xacro="http://www.ros.org/wiki/xacro">'
        '<xacro:arg name="forearm" default="0.425"/><xacro:arg name="shoulder_height" default="0.1625"/>'
        '<deltatol_parameter name="forearm" kind="length"/>'
        '<deltatol_parameter name="shoulder_height" kind="length"/>')  # fmt: skip
    text = text.replace('xyz="-0.425 0 0"', 'xyz="${-$(arg forearm)} 0 0"', 1)
    text = text.replace('xyz="0 0 0.1625"', 'xyz="0 0 $(arg shoulder_height)"', 1)
    path = tmp_path / "ur_args.urdf.xacro"
    path.write_text(text)
    return path


def test_a_ur_yaml_on_a_xacro_fits_its_arguments(tmp_path: Path) -> None:
    nominal = deltatol.load(_ur_xacro(tmp_path))
    assert set(nominal.description.defaults) == {"forearm", "shoulder_height"}
    calibrated = {**UR5E, "forearm": (-0.42512, 0, 0, 0, 0, 0), "shoulder": (0, 0, 0.16247, 0, 0, 0)}
    path = tmp_path / "calibration.yaml"
    path.write_text(yaml_text(calibrated))
    got = read_as_built_yaml(path, nominal.description, nominal.overrides)
    assert set(got) == {"forearm", "shoulder_height"}
    assert abs(got["forearm"] - 0.42512) < 1e-12 and abs(got["shoulder_height"] - 0.16247) < 1e-12
    sideways = {**UR5E, "forearm": (-0.425, 0.0001, 0, 0, 0, 0)}  # no argument moves the elbow along y
    path.write_text(yaml_text(sideways))
    with pytest.raises(InvalidParameterError, match=r"no values of ur_args's parameters.*elbow_joint \(1e\+05 nm"):
        read_as_built_yaml(path, nominal.description, nominal.overrides)


def test_structural_differences_name_parents_links_mimics_and_closures() -> None:
    from deltatol.description.as_built import structural_differences

    def robot(parent: str = "a", extra: str = "", mimic: str = "", closure: str = "c1") -> str:
        return (
            f'<robot name="r"><link name="a"/><link name="b"/><link name="c"/>{extra}'
            '<joint name="j1" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.1"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="2"/></joint>'
            f'<joint name="j2" type="revolute"><parent link="{parent}"/><child link="c"/><axis xyz="0 0 2"/>'
            f'<limit lower="-1" upper="1" effort="10" velocity="2"/>{mimic}</joint>'
            f'<loop_closure name="{closure}" type="point" frame_a="b" frame_b="c"/></robot>'
        )

    assert structural_differences(robot(), robot()) == []
    # an axis is a direction: 0 0 2 is 0 0 1; an origin is no structure
    assert structural_differences(robot(), robot().replace('xyz="0 0 2"', 'xyz="0 0 1"')) == []
    assert structural_differences(robot(), robot().replace('xyz="0 0 0.1"', 'xyz="0 0 0.2"')) == []
    found = structural_differences(
        robot(),
        robot(parent="b", extra='<link name="d"/>', mimic='<mimic joint="j1" multiplier="2"/>', closure="c2"),
    )
    assert found == [
        "link 'd' extra (not in the nominal)",
        "joint 'j2': parent 'b', nominal 'a'",
        "joint 'j2': mimic 'j1', nominal None",
        "loop closure name='c1' type='point' frame_a='b' frame_b='c' missing",
        "loop closure name='c2' type='point' frame_a='b' frame_b='c' extra (not in the nominal)",
    ]
    with_mimic = robot(mimic='<mimic joint="j1" multiplier="2"/>')
    assert structural_differences(with_mimic, with_mimic.replace('multiplier="2"', 'multiplier="2.001"')) == [
        "joint 'j2': mimic multiplier '2.001', nominal '2'"
    ]
    assert structural_differences(robot(), robot().replace('effort="10"', 'effort="10.0000000001"')) == []
