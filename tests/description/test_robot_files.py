"""Which file a robot is: ``.xml`` and ``.urdf.xml`` read as URDF, ``.xml.xacro`` as xacro, and a
robot by package (``package://PKG/PATH``, ``PKG/PATH``) found through the package folders."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import TWO_LINK_URDF

import deltatol
from deltatol.description.models import description_format

NS = "http://www.ros.org/wiki/xacro"


@pytest.mark.parametrize(
    ("name", "kind"),
    [
        ("robot.urdf", "urdf"),
        ("robot.xml", "urdf"),
        ("arm.urdf.xml", "urdf"),
        ("arm.URDF", "urdf"),
        ("arm.xacro", "xacro"),
        ("arm.urdf.xacro", "xacro"),
        ("arm.xml.xacro", "xacro"),
        ("arm.srdf", None),
        ("arm.yaml", None),
        ("arm", None),
    ],
)
def test_description_format_by_name(name: str, kind: str | None) -> None:
    assert description_format(name) == kind


@pytest.mark.parametrize("name", ["robot.xml", "arm.urdf.xml"])
def test_xml_files_load_as_urdf(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    path.write_text(TWO_LINK_URDF)
    robot = deltatol.load(path)
    assert robot.description.origins and np.allclose(robot.fk([0.0, 0.0]), [0.5, 0.0, 0.0], atol=1e-15)


def test_an_xml_xacro_loads_as_xacro(tmp_path: Path) -> None:
    path = tmp_path / "arm.xml.xacro"
    path.write_text(
        TWO_LINK_URDF.replace("<robot ", f'<robot xmlns:xacro="{NS}" ').replace(
            'xyz="0.5 0 0"', 'xyz="${0.25 * 2} 0 0"'
        )
    )
    assert deltatol.describe(path).defaults["j2.x"] == 0.5


def test_a_file_of_another_kind_is_refused_by_name(tmp_path: Path) -> None:
    path = tmp_path / "arm.yaml"
    path.write_text("a: 1")
    with pytest.raises(deltatol.UnknownRobotError, match="is not a description file by its name"):
        deltatol.load(path)
    with pytest.raises(deltatol.UnknownRobotError, match=r"no such file .*nothing.urdf"):
        deltatol.load(tmp_path / "nothing.urdf")


@pytest.fixture
def packages(tmp_path: Path) -> Path:
    """A package folder holding package ``arm_description`` (one level down, in a workspace layout)."""
    root = tmp_path / "ws" / "src"
    package = root / "arm_description"
    (package / "urdf").mkdir(parents=True)
    (package / "package.xml").write_text("<package><name>arm_description</name></package>")
    (package / "urdf" / "arm.urdf").write_text(TWO_LINK_URDF)
    include = '<xacro:include filename="$(find arm_description)/urdf/body.xacro"/>'
    (package / "urdf" / "arm.urdf.xacro").write_text(f'<robot name="arm" xmlns:xacro="{NS}">{include}</robot>')
    (package / "urdf" / "body.xacro").write_text(
        f'<robot xmlns:xacro="{NS}">' + TWO_LINK_URDF.split(">", 1)[1].replace("</robot>", "") + "</robot>"
    )
    (tmp_path / "ws" / "outside.urdf").write_text(TWO_LINK_URDF)
    return tmp_path / "ws"


@pytest.mark.parametrize("name", ["package://arm_description/urdf/arm.urdf", "arm_description/urdf/arm.urdf.xacro"])
def test_a_robot_by_package(packages: Path, name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(packages.parent)
    robot = deltatol.load(name, package_paths=[packages])
    assert robot.description.path.parent == (packages / "src" / "arm_description" / "urdf").resolve()
    assert np.allclose(robot.fk([0.0, 0.0]), [0.5, 0.0, 0.0], atol=1e-15)


def test_a_robot_by_package_through_ros_package_path(packages: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(packages))
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    assert deltatol.describe("package://arm_description/urdf/arm.urdf").defaults["j2.x"] == 0.5


def test_a_relative_file_wins_over_a_package(packages: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    local = packages.parent / "arm_description" / "urdf"
    local.mkdir(parents=True)
    (local / "arm.urdf").write_text(TWO_LINK_URDF.replace('xyz="0.5 0 0"', 'xyz="0.7 0 0"'))
    monkeypatch.chdir(packages.parent)
    assert deltatol.describe("arm_description/urdf/arm.urdf", [packages]).defaults["j2.x"] == 0.7


@pytest.mark.parametrize(
    ("name", "error", "message"),
    [
        ("package://arm_description/../outside.urdf", deltatol.ModelError, "leads out of package folder"),
        ("package://arm_description/urdf/../../../outside.urdf", deltatol.ModelError, "leads out of package folder"),
        (
            "package://arm_description/urdf/none.urdf",
            deltatol.UnknownRobotError,
            "package arm_description .* has no file urdf/none.urdf",
        ),
        (
            "package://arm_description/package.xml",
            deltatol.ModelError,
            r"package.xml: not a robot description \(its root element is <package>",
        ),
        ("package://arm_description", deltatol.UnknownRobotError, "nothing"),
        ("package://../etc/passwd.urdf", deltatol.ModelError, "not a ROS package name"),
        (
            "package://no_package/urdf/arm.urdf",
            deltatol.DeltatolError,
            r"ROS package 'no_package' not found; searched .*ws",
        ),
        (
            "no_package/urdf/arm.urdf",
            deltatol.UnknownRobotError,
            r"no such file, and ROS package 'no_package' not found; searched .*ws",
        ),
    ],
)
def test_a_robot_by_package_is_refused_naming_what_was_tried(
    packages: Path, name: str, error: type[Exception], message: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(packages.parent)
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    with pytest.raises(error, match=message):
        deltatol.load(name, package_paths=[packages])
