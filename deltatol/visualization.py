"""meshcat scenes in the browser: the robot from its URDF visuals, workspace clouds, animations.

The only module that talks to meshcat. A scene starts meshcat's server on 127.0.0.1 (a port
already taken makes it try the next ones) and can be exported as one self-contained HTML
file that opens without a server.
"""

from __future__ import annotations

import html as html_lib
import warnings
import webbrowser
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np
import pinocchio as pin

from . import packages
from .errors import DeltatolError
from .output import write_text
from .robot import Robot

#: edge of the box drawn in place of a mesh that cannot be found and has no collision shape [m]
MISSING_MESH_BOX = 0.05


class ViewerError(DeltatolError):
    """meshcat could not start, or a scene could not be shown."""


class Scene:
    """A meshcat scene of one robot.

    Args:
        robot: the model to draw (closed loops are assembled before drawing).
        zmq_url: an existing meshcat server to use, else one is started on 127.0.0.1.
        package_paths: folders to look for the ROS packages of ``package://`` meshes in, before
            ROS_PACKAGE_PATH and AMENT_PREFIX_PATH (see ``deltatol.packages.search_paths``).
    """

    def __init__(self, robot: Robot, zmq_url: str | None = None, package_paths: Sequence[str | Path] = ()) -> None:
        import meshcat
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot
        urdf = resolve_meshes(robot.urdf, robot.description.path.parent, packages.search_paths(package_paths))
        try:
            visual = pin.buildGeomFromUrdfString(robot.model, urdf, pin.GeometryType.VISUAL)
        except (RuntimeError, ValueError) as exc:  # e.g. a mesh file that assimp cannot read
            raise ViewerError(f"could not load the visual geometry of {robot.description.path}: {exc}") from None
        try:
            self.viewer = meshcat.Visualizer(zmq_url=zmq_url) if zmq_url else meshcat.Visualizer()
        except Exception as exc:  # meshcat raises plain exceptions (ports, zmq)
            raise ViewerError(f"could not start or reach the meshcat server: {exc}") from None
        self._visual = visual
        self._visual_data = visual.createData()
        self._viz = MeshcatVisualizer(robot.model, visual, visual)
        self._viz.initViewer(viewer=self.viewer)
        self._viz.loadViewerModel(rootNodeName="robot")
        self.viewer["/Grid"].set_property("visible", False)
        self.viewer["/Axes"].set_property("visible", False)
        self.viewer["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
        self.viewer["/Background"].set_property("bottom_color", [0.93, 0.94, 0.96])
        self._legends: list[str] = []

    @property
    def url(self) -> str:
        return str(self.viewer.url())

    def show(self, q: object) -> None:
        """Draw the robot at actuated joints ``q`` (n,) [rad or m], loops closed."""
        self._viz.display(self.robot.configurations(q)[0])

    def point_cloud(
        self,
        name: str,
        points: np.ndarray,
        values: np.ndarray | None = None,
        color: tuple[float, float, float] = (0.4, 0.4, 0.4),
        size: float = 0.01,
        label: str = "",
        cmap: str = "plasma",
    ) -> None:
        """A cloud of points [m], coloured by ``values`` (with a colour-scale legend) or plainly."""
        import meshcat.geometry as g

        pts = np.asarray(points, dtype=float)
        ok = np.isfinite(pts).all(axis=1)
        if values is not None:
            v = np.asarray(values, dtype=float)
            ok &= np.isfinite(v)
            lo, hi = float(np.min(v[ok])), float(np.max(v[ok]))
            rgb = matplotlib.colormaps[cmap]((v[ok] - lo) / (hi - lo if hi > lo else 1.0))[:, :3]
            self._legends.append(_legend_html(label or name, lo, hi, cmap))
        else:
            rgb = np.tile(color, (int(ok.sum()), 1))
        self.viewer["clouds"][name].set_object(
            g.PointCloud(position=pts[ok].T.astype(np.float32), color=rgb.T.astype(np.float32), size=size)
        )

    def animate(self, q_path: np.ndarray, fps: float = 20.0) -> None:
        """An animation of the robot through actuated poses ``q_path`` (N, n)."""
        from meshcat.animation import Animation

        configs = self.robot.configurations(q_path)
        anim = Animation(default_framerate=fps)
        for k, q in enumerate(configs):
            pin.forwardKinematics(self.robot.model, self.robot.data, q)
            pin.updateGeometryPlacements(self.robot.model, self.robot.data, self._visual, self._visual_data)
            with anim.at_frame(self.viewer, k) as frame:
                for i, obj in enumerate(self._visual.geometryObjects):
                    path = self._viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)
                    frame[path].set_transform(self._visual_data.oMg[i].homogeneous)
        self.viewer.set_animation(anim, play=True, repetitions=0)

    def set_camera(self, position: tuple[float, float, float], target: tuple[float, float, float]) -> None:
        """Camera at ``position`` looking at ``target`` (world, [m]); orbiting turns about the target."""
        import meshcat.transformations as tf

        self.viewer["/Cameras/default"].set_transform(tf.translation_matrix(target))
        d = np.asarray(position, dtype=float) - np.asarray(target, dtype=float)
        # the camera's "rotated" node is y-up: world (x, y, z) is local (x, z, -y)
        self.viewer["/Cameras/default/rotated/<object>"].set_property("position", [d[0], d[2], -d[1]])

    def html(self, title: str = "deltatol scene") -> str:
        """The scene as one self-contained HTML page (three.js inlined), with the colour scales."""
        page = str(self.viewer.static_html())
        overlay = "".join(self._legends)
        head = f"<title>{html_lib.escape(title)}</title>"
        page = page.replace("<head>", f"<head>{head}", 1)
        return page.replace(
            "</body>",
            f'<div id="deltatol-legends" style="position:fixed;left:12px;'
            f'bottom:12px;font:13px sans-serif">{overlay}</div></body>',
            1,
        )

    def save_html(self, path: str | Path, title: str = "deltatol scene") -> Path:
        return write_text(path, self.html(title))

    def close(self) -> None:
        """Stop this scene's meshcat server (if it started one); meshcat 0.3's own close() fails."""
        window = self.viewer.window
        window.zmq_socket.close(linger=0)
        proc = getattr(window, "server_proc", None)
        if proc is not None:
            proc.kill()
            proc.wait(timeout=10)

    def open(self) -> bool:
        """Open the live scene in the default browser; False (with the URL printed) if none."""
        try:
            opened = webbrowser.open(self.url)
        except webbrowser.Error:
            opened = False
        if not opened:
            print(f"no browser could be opened here; visit {self.url}")
        return opened


def resolve_meshes(urdf: str, base_dir: Path, paths: Sequence[Path]) -> str:
    """``urdf`` with every mesh file name made an absolute path, ready for Pinocchio.

    A visual mesh that cannot be found is replaced by the link's collision geometry (when that
    is a primitive or a mesh that can be found) or else by a box, with one warning per mesh
    naming its URI and the folders searched. Collision meshes are resolved the same way.
    """
    if "<mesh" not in urdf:
        return urdf
    root = ET.fromstring(urdf)

    def resolved(geometry: ET.Element | None) -> bool:
        """Make the geometry's mesh path absolute; False if it is a mesh that cannot be found."""
        mesh = geometry.find("mesh") if geometry is not None else None
        if mesh is None:
            return geometry is not None and len(geometry) > 0
        path = packages.resolve_uri(mesh.get("filename", ""), base_dir, paths)
        if path is None:
            return False
        mesh.set("filename", str(path.resolve()))
        return True

    for link in root.iter("link"):
        fallback: ET.Element | None = None
        for collision in link.findall("collision"):
            geometry = collision.find("geometry")
            if resolved(geometry) and fallback is None:
                fallback = geometry
        for visual in link.findall("visual"):
            geometry = visual.find("geometry")
            if geometry is None or resolved(geometry):
                continue
            mesh = geometry.find("mesh")
            uri = mesh.get("filename", "") if mesh is not None else ""
            for child in list(geometry):
                geometry.remove(child)
            if fallback is not None:
                for child in fallback:
                    geometry.append(ET.fromstring(ET.tostring(child)))
                shown = "its collision geometry"
            else:
                ET.SubElement(geometry, "box", size=" ".join([str(MISSING_MESH_BOX)] * 3))
                shown = f"a {MISSING_MESH_BOX * 1000:g} mm box"
            searched = ", ".join(str(p) for p in paths) or "none (give --package-path DIR or set ROS_PACKAGE_PATH)"
            warnings.warn(
                f"mesh {uri!r} of link {link.get('name')!r} not found (base folder {base_dir}; package "
                f"folders searched: {searched}); drawn as {shown}",
                stacklevel=3,
            )
    return ET.tostring(root, encoding="unicode")


def _legend_html(label: str, lo: float, hi: float, cmap: str) -> str:
    stops = ", ".join(matplotlib.colors.to_hex(matplotlib.colormaps[cmap](t)) for t in np.linspace(0, 1, 8))
    return (
        f'<div style="background:rgba(255,255,255,0.85);padding:6px 8px;margin-top:6px;border-radius:4px">'
        f'{html_lib.escape(label)}<div style="width:220px;height:12px;background:linear-gradient(to right, '
        f'{stops})"></div><div style="display:flex;justify-content:space-between;width:220px">'
        f"<span>{lo:.4g}</span><span>{hi:.4g}</span></div></div>"
    )
