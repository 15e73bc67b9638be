"""meshcat scenes in the browser: the robot from its URDF visuals, workspace clouds, animations.

The only module that talks to meshcat. A live scene starts its own meshcat server
(:mod:`deltatol.view.meshcat_server`): every socket on 127.0.0.1 unless a host is given (a port
already taken makes it try the next ones), and the server ends with the process that started
it, even a killed one. A scene made with ``serve=False`` starts no server and opens no socket:
it keeps the scene as meshcat's server would and exports it as one self-contained HTML file.
"""

from __future__ import annotations

import atexit
import base64
import html as html_lib
import ipaddress
import os
import select
import subprocess
import sys
import threading
import time
import warnings
import webbrowser
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pinocchio as pin

from deltatol._addresses import check_host
from deltatol._environment import import_quietly
from deltatol.description import packages
from deltatol.errors import DeltatolError
from deltatol.io.output import GENERATOR_META, write_text
from deltatol.kinematics.robot import Robot

#: what pinocchio.visualize imports for the viewers deltatol does not use (see ``import_quietly``)
TRIMESH = ("trimesh", "viser")

#: edge of the box drawn in place of a mesh that cannot be found and has no collision shape [m]
MISSING_MESH_BOX = 0.05


#: where a live scene's server listens unless told otherwise
LOCAL_HOST = "127.0.0.1"
#: how long a meshcat server may take to start and print its URLs [s]
SERVER_START_TIMEOUT = 60.0


class ViewerError(DeltatolError):
    """meshcat could not start, or a scene could not be shown."""


def is_loopback(host: str) -> bool:
    """True if ``host`` is a loopback address (127.0.0.0/8, ::1) or ``localhost``."""
    if host.strip().lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def start_server(host: str = LOCAL_HOST) -> tuple[subprocess.Popen[bytes], str, str]:
    """Start a meshcat server (:mod:`deltatol.view.meshcat_server`) whose web server listens on
    ``host`` (its zmq socket on 127.0.0.1) and that ends with this process; returns the process,
    its zmq URL and its web URL."""
    import socket

    check_host(host, "host")  # a person's address, checked here: not deep inside the server
    try:
        socket.getaddrinfo(host[1:-1] if host.startswith("[") else host, None)
    except (socket.gaierror, UnicodeError) as exc:
        raise ViewerError(f"the meshcat page's host {host!r} does not resolve to an address ({exc})") from None
    cmd = [sys.executable, "-u", "-m", "deltatol.view.meshcat_server", "--host", host, "--parent", str(os.getpid())]
    if threading.current_thread() is threading.main_thread():
        # PR_SET_PDEATHSIG fires when the thread that started the child ends: only from the main thread
        cmd.append("--die-with-parent")
    env = dict(os.environ)
    source = str(Path(__file__).resolve().parents[2])  # the folder that holds deltatol/
    env["PYTHONPATH"] = os.pathsep.join([source, *filter(None, [env.get("PYTHONPATH")])])
    try:
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    except OSError as exc:
        raise ViewerError(f"could not start the meshcat server ({' '.join(cmd)}): {exc}") from None
    assert proc.stdout is not None and proc.stderr is not None
    urls: dict[str, str] = {}
    deadline = time.monotonic() + SERVER_START_TIMEOUT
    pending = b""
    fd = proc.stdout.fileno()  # read unbuffered: select() sees only what the pipe holds
    while len(urls) < 2:
        if not select.select([fd], [], [], max(0.0, deadline - time.monotonic()))[0]:
            _stop(proc)
            raise ViewerError(f"the meshcat server on host {host!r} did not start in {SERVER_START_TIMEOUT:g} s")
        chunk = os.read(fd, 4096)
        if not chunk:
            proc.wait(timeout=10)
            detail = proc.stderr.read().decode("utf-8", "replace").strip().splitlines()[-3:]
            raise ViewerError(
                f"the meshcat server on host {host!r} exited with code {proc.returncode}: " + " | ".join(detail)
            )
        *lines, pending = (pending + chunk).split(b"\n")
        for line in lines:
            key, sep, value = line.decode("utf-8", "replace").strip().partition("=")
            if sep and key in ("zmq_url", "web_url"):
                urls[key] = value
    proc.stdout.close()
    proc.stderr.close()
    atexit.register(_stop, proc)
    return proc, urls["zmq_url"], urls["web_url"]


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait(timeout=10)


class SceneRecorder:
    """Stands in for meshcat's ``ViewerWindow`` without a server: keeps the scene tree as
    meshcat's server does (meshcat 0.3.2, ``ZMQWebSocketBridge.handle_zmq``) and writes the
    same static page (``get_scene``). No process, no socket."""

    web_url = ""
    server_proc = None

    def __init__(self) -> None:
        import_quietly("meshcat")  # its import-time DeprecationWarning is no error of the user's
        from meshcat.servers.tree import SceneTree

        self.tree: Any = SceneTree()

    def send(self, command: Any) -> None:
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        lowered = command.lower()
        kind, data = lowered["type"], umsgpack.packb(lowered)
        path = [p for p in lowered.get("path", "").split("/") if p]
        node = find_node(self.tree, path)
        if kind == "set_transform":
            node.transform = data
        elif kind == "set_object":
            node.object = data
            node.properties = []
        elif kind == "set_property":
            node.properties.append(data)
        elif kind == "set_animation":
            node.animation = data
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:
            raise ViewerError(
                f"a scene without a server cannot {kind!r} (valid here: set_object, "
                "set_transform, set_property, set_animation, delete)"
            )

    def get_scene(self) -> str:
        """The scene as meshcat's static page: its viewer script inlined and every command replayed."""
        import meshcat
        from meshcat.servers.tree import walk

        def command(data: bytes) -> str:
            return (
                f'\nfetch("data:application/octet-binary;base64,{base64.b64encode(data).decode("utf-8")}")\n'
                "    .then(res => res.arrayBuffer())\n"
                "    .then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));\n"
            )

        parts: list[str] = []
        for node in walk(self.tree):
            if node.object is not None:
                parts.append(command(node.object))
            parts.extend(command(p) for p in node.properties)
            if node.transform is not None:
                parts.append(command(node.transform))
            if node.animation is not None:
                parts.append(command(node.animation))
        # meshcat's zmqserver.VIEWER_ROOT, without importing the server (and its deprecated zmq ioloop)
        script = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text()
        return (
            "<!DOCTYPE html>\n<html>\n<head> <meta charset=utf-8> <title>MeshCat</title> </head>\n<body>\n"
            '<div id="meshcat-pane"></div>\n'
            f"<script>\n{script}\n</script>\n"
            '<script>\nvar viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
            f"{''.join(parts)}</script>\n"
            "<style>\nbody {margin: 0; }\n#meshcat-pane {width: 100vw; height: 100vh; overflow: hidden;}\n</style>\n"
            '<script id="embedded-json"></script>\n</body>\n</html>\n'
        )


class Scene:
    """A meshcat scene of one robot.

    Args:
        robot: the model to draw (closed loops are assembled before drawing).
        zmq_url: an existing meshcat server to use, else one is started (see ``host``).
        package_paths: folders to look for the ROS packages of ``package://`` meshes in, before
            the robot's own (``robot.description.package_paths``), ROS_PACKAGE_PATH and
            AMENT_PREFIX_PATH (see ``deltatol.description.packages.search_paths``).
        host: the address the started server's web page listens on (its zmq socket is always on
            127.0.0.1); another than a loopback address makes the scene reachable from the network.
        serve: False for a scene that is only exported (:meth:`html`): no server, no socket.
    """

    def __init__(
        self,
        robot: Robot,
        zmq_url: str | None = None,
        package_paths: Sequence[str | Path] = (),
        host: str = LOCAL_HOST,
        serve: bool = True,
    ) -> None:
        meshcat = import_quietly("meshcat")  # its import-time DeprecationWarning is no error of the user's
        from meshcat.visualizer import ViewerWindow

        # pinocchio.visualize imports trimesh (and with it networkx, scipy.ndimage) for its viser viewer
        MeshcatVisualizer = import_quietly("pinocchio.visualize", without=TRIMESH).MeshcatVisualizer

        self.robot = robot
        # the robot's own package folders too (``--package-path`` at load): every scene (view, the
        # analyze report, reproduce) finds the meshes the description's expansion found
        folders = (*package_paths, *robot.description.package_paths)
        urdf = resolve_meshes(robot.urdf, robot.description.path.parent, packages.search_paths(folders))
        try:
            visual = pin.buildGeomFromUrdfString(robot.model, urdf, pin.GeometryType.VISUAL)
        except (RuntimeError, ValueError) as exc:  # e.g. a mesh file that assimp cannot read
            raise ViewerError(f"could not load the visual geometry of {robot.description.path}: {exc}") from None
        window: Any
        if not serve:
            window = SceneRecorder()
        else:
            proc = None
            if zmq_url is None:
                proc, zmq_url, _ = start_server(host)
            try:
                window = ViewerWindow(zmq_url=zmq_url, start_server=False, server_args=[])
            except Exception as exc:  # meshcat raises plain exceptions (ports, zmq)
                if proc is not None:
                    _stop(proc)
                raise ViewerError(f"could not reach the meshcat server at {zmq_url}: {exc}") from None
            window.server_proc = proc
        self.viewer = meshcat.Visualizer(window=window)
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
    def serving(self) -> bool:
        """True for a live scene (a meshcat server), False for one made only to be exported."""
        return not isinstance(self.viewer.window, SceneRecorder)

    @property
    def url(self) -> str:
        if not self.serving:
            raise ViewerError("this scene has no server (made with serve=False, for its HTML); make it with serve=True")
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
        head = f"{GENERATOR_META}<title>{html_lib.escape(title)}</title>"  # the generator: deltatol's page
        page = page.replace("<head>", f"<head>{head}", 1)
        return page.replace(
            "</body>",
            f'<div id="deltatol-legends" style="position:fixed;left:12px;'
            f'bottom:12px;font:13px sans-serif">{overlay}</div></body>',
            1,
        )

    def save_html(self, path: str | Path, title: str = "deltatol scene") -> Path:
        """Write :meth:`html` to ``path`` whole; an existing ``path`` must be a page deltatol wrote
        (:func:`deltatol.io.output.check_file`: never a user's file, a link, a device or a FIFO)."""
        return write_text(path, self.html(title))

    def close(self) -> None:
        """Stop this scene's meshcat server (if it started one); meshcat 0.3's own close() fails."""
        window = self.viewer.window
        if not self.serving:
            return
        window.zmq_socket.close(linger=0)
        proc = getattr(window, "server_proc", None)
        if proc is not None:
            _stop(proc)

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
