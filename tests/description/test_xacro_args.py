"""xacro arguments (``--arg NAME:=VALUE``, ``load(..., xacro_args=)``), and which numeric arguments
are parameters: a deltatol-authored xacro's (one declaring a ``<deltatol_parameter>``), never a
third-party xacro's (its parameters are the expansion's joint origins). FK against plain xacro +
plain Pinocchio on the same expansion."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import xacro

import deltatol
from deltatol.description import models

NS = "http://www.ros.org/wiki/xacro"
#: a third-party-style arm: a string argument picks the model (as UR's ur_type), a count (as
#: Kinova's dof) adds a joint, a numeric setting scales nothing geometric
THIRD_PARTY = f"""<?xml version="1.0"?>
<robot name="arm" xmlns:xacro="{NS}">
  <xacro:arg name="model" default="small"/>
  <xacro:arg name="dof" default="2"/>
  <xacro:arg name="safety_k" default="20"/>
  <xacro:arg name="prefix" default=""/>
  <xacro:include filename="more_args.xacro"/>
  <xacro:property name="reach" value="0.3"/>
  <xacro:if value="${{'$(arg model)' == 'big'}}"><xacro:property name="reach" value="0.5"/></xacro:if>
  <link name="$(arg prefix)base_link"/><link name="$(arg prefix)l1"/><link name="$(arg prefix)l2"/>
  <link name="$(arg prefix)tool0"/>
  <joint name="$(arg prefix)j1" type="revolute"><parent link="$(arg prefix)base_link"/><child link="$(arg prefix)l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
  <joint name="$(arg prefix)j2" type="revolute"><parent link="$(arg prefix)l1"/><child link="$(arg prefix)l2"/>
    <origin xyz="${{reach}} 0 0.02" rpy="0.1 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
  <xacro:if value="${{$(arg dof) == 3}}">
  <joint name="$(arg prefix)j3" type="revolute"><parent link="$(arg prefix)l2"/><child link="$(arg prefix)tool0"/>
    <origin xyz="$(arg wrist) 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
  </xacro:if>
  <xacro:unless value="${{$(arg dof) == 3}}">
  <joint name="$(arg prefix)tool_joint" type="fixed"><parent link="$(arg prefix)l2"/><child link="$(arg prefix)tool0"/>
    <origin xyz="$(arg wrist) 0 0"/></joint>
  </xacro:unless>
</robot>
"""
INCLUDED = f'<robot xmlns:xacro="{NS}"><xacro:arg name="wrist" default="0.2"/></robot>'


@pytest.fixture
def third_party(tmp_path: Path) -> Path:
    (tmp_path / "more_args.xacro").write_text(INCLUDED)
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(THIRD_PARTY)
    return path


def _plain(path: Path, mappings: dict[str, str], tool: str, q: dict[str, float]) -> np.ndarray:
    """Plain xacro (its own evaluator) and plain Pinocchio."""
    with models._XACRO_LOCK:
        urdf = xacro.process_file(str(path), mappings=dict(mappings)).toxml()
    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    config = pin.neutral(model)
    for name, value in q.items():
        config[model.joints[model.getJointId(name)].idx_q] = value
    pin.framesForwardKinematics(model, data, config)
    out: np.ndarray = data.oMf[model.getFrameId(tool)].translation.copy()
    return out


@pytest.mark.parametrize(
    "args",
    [{}, {"model": "big"}, {"model": "big", "dof": "3"}, {"prefix": "ur_", "wrist": "0.25"}, {"safety_k": "7"}],
)
def test_xacro_arguments_reach_the_expansion(third_party: Path, args: dict[str, str]) -> None:
    robot = deltatol.load(third_party, xacro_args=args)
    prefix = args.get("prefix", "")
    assert robot.tool_name == f"{prefix}tool0"
    assert robot.description.xacro_args == tuple(sorted(args.items()))
    rng = np.random.default_rng(1)
    for q in rng.uniform(-2, 2, (5, robot.n_actuated)):
        expected = _plain(third_party, args, f"{prefix}tool0", dict(zip(robot.actuated, q, strict=True)))
        assert np.abs(robot.fk(q) - expected).max() < 1e-12


def test_a_third_party_xacro_has_joint_origins_as_parameters_whatever_its_numeric_arguments(third_party: Path) -> None:
    """``dof`` (a count), ``safety_k`` and ``wrist`` never hide the joint origins."""
    description = deltatol.describe(third_party, xacro_args={"dof": "3"})
    assert description.origins and "dof" not in description.defaults
    assert description.settings == ("dof", "safety_k")
    assert description.defaults["j2.x"] == 0.3 and description.defaults["j3.x"] == 0.2
    assert math.isclose(description.defaults["j2.roll"], 0.1)
    big = deltatol.describe(third_party, xacro_args={"model": "big"})
    assert big.defaults["j2.x"] == 0.5 and "tool_joint.x" in big.defaults  # the expansion with the arguments
    robot = deltatol.load(third_party, xacro_args={"model": "big"}, **{"j2.x": "0.5001m"})
    assert (
        np.abs(
            robot.fk([0.0, 0.0]) - deltatol.load(third_party, xacro_args={"model": "big"}).fk([0.0, 0.0]) - [1e-4, 0, 0]
        ).max()
        < 1e-12
    )


def test_a_setting_named_as_a_parameter_says_it_is_a_xacro_argument(third_party: Path) -> None:
    with pytest.raises(
        deltatol.InvalidParameterError,
        match=r"'dof' is an argument of the xacro arm\.urdf\.xacro, not a parameter: give it with --arg "
        r"dof:=VALUE.*<deltatol_parameter name=\"dof\"",
    ):
        deltatol.load(third_party, dof="3m")
    robot = deltatol.load(third_party)
    with pytest.raises(deltatol.InvalidParameterError, match="'safety_k' is an argument of the xacro"):
        deltatol.ToleranceSpec.parse(["safety_k=10um"], robot.description)


def test_a_deltatol_authored_xacro_keeps_its_arguments_as_parameters(tmp_path: Path) -> None:
    text = THIRD_PARTY.replace(
        '<xacro:arg name="safety_k" default="20"/>',
        '<xacro:arg name="safety_k" default="20"/><deltatol_parameter name="wrist" kind="length"/>',
    )
    (tmp_path / "more_args.xacro").write_text(INCLUDED)
    path = tmp_path / "mine.urdf.xacro"
    path.write_text(text)
    description = deltatol.describe(path, xacro_args={"model": "big"})
    assert not description.origins and list(description.defaults) == ["dof", "safety_k"]  # the top file's numeric ones
    with pytest.raises(
        deltatol.InvalidParameterError,
        match=r"'dof' is a parameter of mine.urdf.xacro: use --set dof=VALUE with a unit",
    ):
        deltatol.describe(path, xacro_args={"dof": "3"})


def test_undeclared_names_are_refused_with_the_declared_ones(third_party: Path) -> None:
    with pytest.raises(
        deltatol.InvalidParameterError,
        match=r"arm.urdf.xacro declares no argument 'modle'; its arguments are dof, model, prefix, safety_k, wrist",
    ):
        deltatol.describe(third_party, xacro_args={"modle": "big"})
    assert (
        deltatol.describe(third_party, xacro_args={"wrist": "0.3"}).defaults["tool_joint.x"] == 0.3
    )  # declared in the include


def test_an_argument_without_default_is_named(tmp_path: Path) -> None:
    """An argument used but not declared (UR's ``name``): xacro needs it given."""
    path = tmp_path / "needs.urdf.xacro"
    path.write_text(
        THIRD_PARTY.replace('<xacro:arg name="model" default="small"/>', "").replace(
            '<xacro:include filename="more_args.xacro"/>', '<xacro:arg name="wrist" default="0.2"/>'
        )
    )
    with pytest.raises(deltatol.ModelError, match=r"give it with --arg model:=VALUE"):
        deltatol.load(path)
    assert deltatol.load(path, xacro_args={"model": "small"}).n_actuated == 2


def test_arguments_are_part_of_the_cache_key(third_party: Path) -> None:
    small = deltatol.load(third_party, xacro_args={"model": "small"}).fk([0.0, 0.0])
    big = deltatol.load(third_party, xacro_args={"model": "big"}).fk([0.0, 0.0])
    assert abs(big[0] - small[0] - 0.2) < 1e-12


def test_a_plain_urdf_takes_no_xacro_arguments(tmp_path: Path) -> None:
    path = tmp_path / "arm.urdf"
    with models._XACRO_LOCK:
        (tmp_path / "more_args.xacro").write_text(INCLUDED)
        (tmp_path / "arm.urdf.xacro").write_text(THIRD_PARTY)
        path.write_text(xacro.process_file(str(tmp_path / "arm.urdf.xacro")).toxml())
    with pytest.raises(deltatol.InvalidParameterError, match=r"arm\.urdf is a plain URDF: it takes no xacro arguments"):
        deltatol.load(path, xacro_args={"model": "big"})


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        ("model:=big", "a mapping of xacro argument name -> text is expected"),
        (["model", "big"], "a mapping of xacro argument name -> text"),
        ({"dof": 3}, "a xacro argument's value is text"),
        ({"dof": 3.0}, "a xacro argument's value is text"),
        ({"model": None}, "a xacro argument's value is text"),
        ({3: "x"}, "an argument name must be a str"),
        ({"": "x"}, "is empty"),
        ({" model": "x"}, "spaces around it"),
        ({"model": "x" * 5000}, "longer than 4096 characters"),
        ({"model": "\udcff"}, "not valid UTF-8"),
        ({"model": "a\x00b"}, "NUL"),
    ],
)
def test_xacro_args_of_the_wrong_type_are_refused_before_reading(third_party: Path, bad: object, message: str) -> None:
    with pytest.raises(deltatol.InvalidParameterError, match=message):
        deltatol.load(third_party, xacro_args=bad)  # type: ignore[arg-type]
    with pytest.raises(deltatol.InvalidParameterError, match=message):
        deltatol.describe(third_party, xacro_args=bad)  # type: ignore[arg-type]


def test_bundled_models_keep_their_parameters() -> None:
    for name in deltatol.bundled_robots():
        description = deltatol.describe(name)
        assert not description.origins and description.defaults and description.settings == ()
