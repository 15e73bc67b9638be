"""The analyze report's meshcat scene finds a robot's meshes through its package folders
(``--package-path``), as ``view`` does: the mesh is drawn, not the box that stands in for a
mesh that cannot be found."""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.analysis.engine import analyze
from deltatol.folders import analysis as analysis_files
from deltatol.tolerance.spec import Tolerance, ToleranceSpec

pytest.importorskip("meshcat")

#: a tetrahedron, ASCII STL: its vertex 0.0123 0.0456 0.0789 is what a drawn mesh carries
_STL = """solid part
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0.0123 0.0456 0.0789
  vertex 0.05 0 0
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 0.05 0 0
  vertex 0 0 0.05
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 0 0.05
  vertex 0.0123 0.0456 0.0789
 endloop
endfacet
facet normal 1 1 1
 outer loop
  vertex 0.05 0 0
  vertex 0.0123 0.0456 0.0789
  vertex 0 0 0.05
 endloop
endfacet
endsolid part
"""

_URDF = """<robot name="meshy">
  <link name="base"/>
  <link name="arm">
    <visual><geometry><mesh filename="package://meshy_parts/meshes/part.stl"/></geometry></visual>
  </link>
  <link name="tool0"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="arm"/><child link="tool0"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""


def _geometry_types(page: str) -> list[str]:
    """The geometry types of the objects in a report's meshcat scene (its commands, msgpack in
    base64 in the iframe's srcdoc), e.g. ``_meshfile`` for a mesh file, ``BoxGeometry``."""
    import base64
    import html

    import umsgpack

    found: list[str] = []
    for data in re.findall(r"base64,([A-Za-z0-9+/=]+)", html.unescape(page)):
        try:
            command = umsgpack.unpackb(base64.b64decode(data))
        except Exception:  # the report's PNG figures are base64 too
            continue
        if isinstance(command, dict) and command.get("type") == "set_object":
            found += [g["type"] for g in command["object"].get("geometries", [])]
    return found


@pytest.mark.slow
def test_report_scene_draws_a_mesh_found_only_through_a_package_folder(tmp_path: Path) -> None:
    packages = tmp_path / "packages"
    parts = packages / "meshy_parts"
    (parts / "meshes").mkdir(parents=True)
    (parts / "package.xml").write_text("<package format='2'><name>meshy_parts</name></package>")
    (parts / "meshes" / "part.stl").write_text(_STL)
    robot_dir = tmp_path / "robot"  # the mesh is not beside the URDF: only the package folder has it
    robot_dir.mkdir()
    (robot_dir / "meshy.urdf").write_text(_URDF)
    robot = deltatol.load(robot_dir / "meshy.urdf", package_paths=[packages])
    spec = ToleranceSpec((Tolerance("j2.x", -50e-6, 50e-6),))
    q = np.array([[0.1, 0.2], [0.3, -0.4]])
    result = analyze(robot, spec, q)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a mesh not found warns (and draws a box)
        folder = analysis_files.write(result, tmp_path / "out")
    geometries = _geometry_types((folder / "report.html").read_text())
    # a found mesh is sent as its file (meshcat's _meshfile); one not found is a BoxGeometry
    assert "_meshfile" in geometries and "BoxGeometry" not in geometries
    assert json.loads((folder / "summary.json").read_text())["robot"] == "meshy"
    # the control: the same robot without its package folder is drawn with the box
    blind = robot_dir / "blind.urdf"
    blind.write_text(_URDF)
    with pytest.warns(UserWarning, match="not found"):
        page = analysis_files.worst_pose_scene(analyze(deltatol.load(blind), spec, q))
    assert page is not None
    assert "BoxGeometry" in _geometry_types(page) and "_meshfile" not in _geometry_types(page)
