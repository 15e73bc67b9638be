"""ROS package lookup without ROS (deltatol.description.packages) and the viewer's meshes."""

from __future__ import annotations

import warnings
from pathlib import Path

import pinocchio as pin
import pytest

import deltatol
from deltatol.description import packages
from deltatol.errors import DeltatolError, PackageNotFoundError
from deltatol.view.visualization import resolve_meshes

#: a 10 mm tetrahedron, ASCII STL written by hand
STL = """solid part
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0.01 0 0
  vertex 0 0.01 0
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 0 0 0.01
  vertex 0.01 0 0
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 0.01 0
  vertex 0 0 0.01
 endloop
endfacet
facet normal 0.577 0.577 0.577
 outer loop
  vertex 0.01 0 0
  vertex 0 0 0.01
  vertex 0 0.01 0
 endloop
endfacet
endsolid part
"""

PACKAGE_XML = """<?xml version="1.0"?>
<package format="3"><name>{name}</name><version>0.0.1</version><description>test</description>
<maintainer email="a@b.c">a</maintainer><license>MIT</license></package>
"""


def _urdf(mesh_uri: str, collision: str = "") -> str:
    return f"""<robot name="meshy"><link name="base_link">
  <visual><geometry><mesh filename="{mesh_uri}"/></geometry></visual>{collision}</link>
<link name="tool0"/>
<joint name="j1" type="revolute"><parent link="base_link"/><child link="tool0"/>
  <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
</robot>"""


@pytest.fixture
def workspace(tmp_path: Path) -> Path:
    """tmp/ws/src/my_pkg (package.xml, meshes/part.stl) and tmp/ws/src/other/renamed (declares pkg2)."""
    pkg = tmp_path / "ws" / "src" / "my_pkg"
    (pkg / "meshes").mkdir(parents=True)
    (pkg / "package.xml").write_text(PACKAGE_XML.format(name="my_pkg"))
    (pkg / "meshes" / "part.stl").write_text(STL)
    renamed = tmp_path / "ws" / "src" / "other" / "renamed"
    renamed.mkdir(parents=True)
    (renamed / "package.xml").write_text(PACKAGE_XML.format(name="pkg2"))
    return tmp_path / "ws"


def test_search_paths_order(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROS_PACKAGE_PATH", f"{tmp_path / 'a'}:{tmp_path / 'b'}")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "install"))
    got = packages.search_paths([tmp_path / "x", str(tmp_path / "y")])
    assert got == [tmp_path / "x", tmp_path / "y", tmp_path / "a", tmp_path / "b", tmp_path / "install" / "share"]
    monkeypatch.delenv("ROS_PACKAGE_PATH")
    monkeypatch.delenv("AMENT_PREFIX_PATH")
    assert packages.search_paths() == []


def test_find_package(workspace: Path) -> None:
    assert packages.find_package("my_pkg", [workspace / "src"]) == workspace / "src" / "my_pkg"  # directly in
    assert packages.find_package("my_pkg", [workspace]) == workspace / "src" / "my_pkg"  # one level below
    # declared by package.xml, in a folder of another name, two levels below
    assert packages.find_package("pkg2", [workspace]) == workspace / "src" / "other" / "renamed"
    with pytest.raises(PackageNotFoundError, match=r"'nope'.*src") as info:
        packages.find_package("nope", [workspace / "src", workspace / "missing"])
    assert isinstance(info.value, DeltatolError)
    assert str(workspace / "missing") in str(info.value)


def test_resolve_uri(workspace: Path, tmp_path: Path) -> None:
    part = workspace / "src" / "my_pkg" / "meshes" / "part.stl"
    paths = [workspace]
    assert packages.resolve_uri("package://my_pkg/meshes/part.stl", tmp_path, paths) == part
    assert packages.resolve_uri(f"file://{part}", tmp_path, paths) == part
    assert (
        packages.resolve_uri("ws/src/my_pkg/meshes/part.stl", tmp_path, paths)
        == tmp_path / "ws/src/my_pkg/meshes/part.stl"
    )
    assert packages.resolve_uri(str(part), Path("/nowhere"), paths) == part
    assert packages.resolve_uri("package://my_pkg/meshes/gone.stl", tmp_path, paths) is None
    assert packages.resolve_uri("package://nope/part.stl", tmp_path, paths) is None
    assert packages.resolve_uri("missing.stl", tmp_path, paths) is None


def test_package_mesh_is_found_and_loaded(workspace: Path, tmp_path: Path) -> None:
    (tmp_path / "meshy.urdf").write_text(_urdf("package://my_pkg/meshes/part.stl"))
    robot = deltatol.load(str(tmp_path / "meshy.urdf"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        urdf = resolve_meshes(robot.urdf, tmp_path, packages.search_paths([workspace]))
    geom = pin.buildGeomFromUrdfString(robot.model, urdf, pin.GeometryType.VISUAL)
    [obj] = geom.geometryObjects
    assert Path(obj.meshPath) == (workspace / "src" / "my_pkg" / "meshes" / "part.stl").resolve()


def test_missing_mesh_is_a_box_with_a_warning(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    (tmp_path / "meshy.urdf").write_text(_urdf("package://my_pkg/meshes/part.stl"))
    robot = deltatol.load(str(tmp_path / "meshy.urdf"))
    with pytest.warns(UserWarning, match=r"package://my_pkg/meshes/part.stl.*searched.*box") as record:
        urdf = resolve_meshes(robot.urdf, tmp_path, packages.search_paths([tmp_path / "empty"]))
    assert len(record) == 1 and "\n" not in str(record[0].message)
    assert str(tmp_path / "empty") in str(record[0].message)
    [obj] = pin.buildGeomFromUrdfString(robot.model, urdf, pin.GeometryType.VISUAL).geometryObjects
    assert type(obj.geometry).__name__ == "Box"


def test_missing_mesh_falls_back_to_the_collision_geometry(tmp_path: Path) -> None:
    collision = '<collision><geometry><cylinder radius="0.02" length="0.1"/></geometry></collision>'
    (tmp_path / "meshy.urdf").write_text(_urdf("meshes/gone.stl", collision))
    robot = deltatol.load(str(tmp_path / "meshy.urdf"))
    with pytest.warns(UserWarning, match=r"meshes/gone.stl.*collision geometry"):
        urdf = resolve_meshes(robot.urdf, tmp_path, [])
    [obj] = pin.buildGeomFromUrdfString(robot.model, urdf, pin.GeometryType.VISUAL).geometryObjects
    assert type(obj.geometry).__name__ == "Cylinder"


def test_view_draws_meshes_and_missing_ones(workspace: Path, tmp_path: Path) -> None:
    """``deltatol view --package-path``: the mesh found, the scene written; a missing mesh is no traceback."""
    from deltatol.cli import main

    (tmp_path / "meshy.urdf").write_text(_urdf("package://my_pkg/meshes/part.stl"))
    page = tmp_path / "scene.html"
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        code = main(["view", str(tmp_path / "meshy.urdf"), "--package-path", str(workspace), "--html", str(page)])
    assert code == 0 and "<html>" in page.read_text()
    with pytest.warns(UserWarning, match="not found"):
        code = main(["view", str(tmp_path / "meshy.urdf"), "--package-path", str(tmp_path / "x"), "--html", str(page)])
    assert code == 0


def test_an_unreadable_mesh_is_an_error_not_a_traceback(tmp_path: Path) -> None:
    from deltatol.cli import main

    (tmp_path / "bad.stl").write_bytes(b"not a mesh at all")
    (tmp_path / "meshy.urdf").write_text(_urdf("bad.stl"))
    assert main(["view", str(tmp_path / "meshy.urdf"), "--html", str(tmp_path / "x.html")]) == 2
