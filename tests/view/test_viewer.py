"""meshcat scenes: exported HTML drawn in a real (headless) browser, study folders, the report;
the live server's sockets (127.0.0.1 only) and its end with a killed parent."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import deltatol
from deltatol.cli import main
from deltatol.folders import scenes
from deltatol.folders import studies as study_files
from deltatol.folders.scenes import StudyFolderError

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
needs_browser = pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium on this machine (.ci/run installs Debian's chromium package)"
)


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("delta_study")
    from dataclasses import replace

    from deltatol.studies import delta_tolerance as dt

    study_files.write_delta_tolerance(
        dt.run(replace(dt.PRESET, grid=9, all_parameters_grid=3, reliability_samples=100)), out
    )
    return out


def screenshot(page: Path, out: Path, size: tuple[int, int] = (900, 700)) -> np.ndarray:
    assert CHROMIUM is not None
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",
        "--use-angle=swiftshader",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={out.parent / 'chromium-profile'}",
        f"--window-size={size[0]},{size[1]}",
        "--virtual-time-budget=8000",
        f"--screenshot={out}",
        page.resolve().as_uri(),
    ]
    subprocess.run(cmd, check=True, timeout=120, capture_output=True)
    return np.asarray(Image.open(out).convert("RGB")).astype(int)


@pytest.mark.slow
@needs_browser
def test_exported_scene_draws_robot_and_cloud(tmp_path: Path, study_dir: Path) -> None:
    robot = deltatol.load("delta_revolute")
    # exported without a server (what view --html, the analysis report and reproduce write)
    scene = scenes.workspace_scene(robot, scenes.load_workspace_study(study_dir), animate=False, serve=False)
    page = scene.save_html(tmp_path / "scene.html")
    scene.close()
    text = page.read_text()
    assert "deltatol-legends" in text and "worst-case position error" in text
    img = screenshot(page, tmp_path / "shot.png")
    h, w, _ = img.shape
    background = np.array([238, 240, 245])
    differs = np.abs(img - img[5, 5]).sum(axis=2) > 60
    # something is drawn in the middle of the view (robot and clouds), not just the background
    centre = differs[h // 4 : 3 * h // 4, w // 4 : 3 * w // 4]
    assert centre.mean() > 0.02, f"only {centre.mean():.3%} of the centre differs from the background"
    # the robot's orange links and the error cloud's plasma colours are both on screen
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    orange = (r > 200) & (g > 90) & (g < 190) & (b < 90)
    purple = (r > 60) & (r < 200) & (g < 60) & (b > 100)
    assert orange.sum() > 20 and purple.sum() > 50
    assert np.abs(img[h // 2, 5] - background).max() < 40  # the page background is the scene's near white


def test_cli_view_writes_html(tmp_path: Path, study_dir: Path) -> None:
    out = tmp_path / "abb.html"
    assert main(["view", "abb_irb2600", "--q", "10deg,-50deg,20deg,0,30deg,0", "--html", str(out)]) == 0
    assert out.read_text().startswith("<!DOCTYPE html>") or "<html" in out.read_text()[:200].lower()
    assert (
        main(
            [
                "view",
                "delta_revolute",
                "--study",
                str(study_dir),
                "--no-animation",
                "--html",
                str(tmp_path / "delta.html"),
            ]
        )
        == 0
    )


def test_study_folder_errors(tmp_path: Path, study_dir: Path) -> None:
    with pytest.raises(StudyFolderError, match=r"no summary\.json"):
        scenes.load_workspace_study(tmp_path / "nowhere")
    old = tmp_path / "old"
    shutil.copytree(study_dir, old)
    meta = json.loads((old / "summary.json").read_text())
    meta["format_version"] = 0
    (old / "summary.json").write_text(json.dumps(meta))
    with pytest.raises(StudyFolderError, match="another deltatol version"):
        scenes.load_workspace_study(old)
    assert main(["view", "delta_revolute", "--study", str(old), "--html", str(tmp_path / "x.html")]) == 2


@pytest.mark.slow
def test_reproduce_quick_writes_the_report(tmp_path: Path) -> None:
    from deltatol.folders import reproduce as report

    index = report.reproduce(tmp_path, xlsx=False, progress=False, quick=True)
    page = index.read_text()
    for title in (
        "Table 1, position under tolerance",
        "Table 2 tolerances",
        "Table 3, first ten rows",
        "kinematic sensitivity claims",
        "Settings and timings",
    ):
        assert title in page
    assert (tmp_path / "report.md").read_text().startswith("# deltatol")
    assert "quick (small grids" in page  # the report says it is a smoke run
    # every study was run small, not only some
    summaries = [json.loads(p.read_text()) for p in tmp_path.glob("*/summary.json")]
    assert {s["study"] for s in summaries} >= {"delta-tolerance", "serial-links", "sensitivity"}
    for s in summaries:
        if s["study"] == "delta-tolerance":
            assert s["poses"] <= 7**3
        elif s["study"] == "serial-links":
            assert s["rows"] <= 6 * 4 * 101
        elif s["study"] == "sensitivity":
            assert s["grid"] <= 10 and s["design_sweep"]["steps"] <= 3 and s["redesign"]["max_evaluations"] <= 20
    assert (tmp_path / "scene_delta_workspace.html").is_file()
    # the report's Table 3 rows: our Pz against the paper's, to its printed four decimals
    rows = report.table3_rows()
    assert all(abs(r[-1]) < 6e-5 for r in rows)


def test_a_taken_port_moves_the_server_to_the_next_one() -> None:
    from deltatol.view.visualization import Scene

    robot = deltatol.load("kuka_kr6")
    first = Scene(robot)
    try:
        second = Scene(robot)  # the first holds meshcat's default ports
        try:
            assert first.url != second.url and "127.0.0.1" in second.url
        finally:
            second.close()
    finally:
        first.close()


# --------------------------------------------------------------------------- the live server


def _listening() -> dict[int, tuple[str, int]]:
    """Listening TCP sockets of the machine, from /proc/net/tcp and tcp6: inode -> (address, port)."""
    found: dict[int, tuple[str, int]] = {}
    for table, size in (("/proc/net/tcp", 4), ("/proc/net/tcp6", 16)):
        with open(table) as handle:
            next(handle)
            for line in handle:
                fields = line.split()
                if fields[3] != "0A":  # TCP_LISTEN
                    continue
                hex_ip, hex_port = fields[1].split(":")
                raw = bytes.fromhex(hex_ip)
                # the kernel prints each 32-bit word of the address in host (little-endian) order
                ip = b"".join(raw[i : i + 4][::-1] for i in range(0, size, 4))
                family = socket.AF_INET if size == 4 else socket.AF_INET6
                found[int(fields[9])] = (socket.inet_ntop(family, ip), int(hex_port, 16))
    return found


def _children(pid: int) -> set[int]:
    """Every descendant of ``pid``, from the parent pids in /proc/<pid>/stat."""
    parents: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as handle:
                    parents[int(entry)] = int(handle.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    found, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def _sockets_of(pids: set[int]) -> list[tuple[int, str, int]]:
    """The listening TCP sockets (pid, address, port) that ``pids`` hold open."""
    listening = _listening()
    held: list[tuple[int, str, int]] = []
    for pid in pids:
        try:
            fds = os.listdir(f"/proc/{pid}/fd")
        except OSError:
            continue
        for fd in fds:
            try:
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if target.startswith("socket:[") and int(target[8:-1]) in listening:
                held.append((pid, *listening[int(target[8:-1])]))
    return held


def _alive(pid: int) -> bool:
    """True for a running process (a zombie, dead but not yet reaped, is not)."""
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except OSError:
        return False


def _start_view(*extra: str) -> tuple[subprocess.Popen[str], str, str]:
    """``python -m deltatol view`` serving a scene; returns it, its URL line and its stderr so far."""
    proc = subprocess.Popen(
        [sys.executable, "-P", "-m", "deltatol", "view", "kuka_kr6", "--q", "0,-60deg,30deg,0,0,0", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "BROWSER": "true"},  # no browser is opened
    )
    assert proc.stdout is not None
    for line in proc.stdout:
        if line.startswith("meshcat scene at"):
            return proc, line, ""
    proc.wait(timeout=60)
    assert proc.stderr is not None
    raise AssertionError(f"deltatol view ended with {proc.returncode}: {proc.stderr.read()[-2000:]}")


def _kill_and_check(proc: subprocess.Popen[str], children: set[int], ports: set[int]) -> None:
    """SIGKILL the viewer: within 5 s no child survives and no port listens any more."""
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and (any(_alive(c) for c in children) or _sockets_of(children)):
        time.sleep(0.05)
    assert not [c for c in children if _alive(c)], "a child of the killed viewer survived"
    for port in ports:
        with socket.socket() as probe, pytest.raises(ConnectionRefusedError):
            probe.connect(("127.0.0.1", port))


@pytest.mark.slow
def test_the_live_server_listens_on_loopback_only_and_dies_with_a_killed_viewer() -> None:
    proc, line, _ = _start_view()
    try:
        children = _children(proc.pid)
        held = _sockets_of({proc.pid} | children)
        assert children, "the viewer started no server process"
        assert len(held) >= 2, held  # meshcat's zmq socket and its web server, at least
        assert {address for _, address, _ in held} == {"127.0.0.1"}, held  # nothing on 0.0.0.0 or ::
        ports = {port for _, _, port in held}
        assert f"127.0.0.1:{min(p for p in ports if p >= 7000)}" in line  # the URL printed is the one served
    except BaseException:
        proc.kill()
        raise
    _kill_and_check(proc, children, ports)


@pytest.mark.slow
def test_another_host_is_warned_about_and_only_the_page_listens_there() -> None:
    proc, _, _ = _start_view("--host", "0.0.0.0")
    try:
        children = _children(proc.pid)
        held = _sockets_of(children)
        addresses = sorted({address for _, address, _ in held})
        assert addresses == ["0.0.0.0", "127.0.0.1"], held  # the page on the host given, zmq on loopback
    except BaseException:
        proc.kill()
        raise
    _kill_and_check(proc, children, {port for _, _, port in held})
    assert proc.stderr is not None
    assert "warning: the meshcat page listens on 0.0.0.0, not a loopback address" in proc.stderr.read()


def test_html_export_starts_no_server(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from deltatol.view import visualization

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("view --html started a meshcat server")

    monkeypatch.setattr(visualization, "start_server", refuse)
    monkeypatch.setattr(subprocess, "Popen", refuse)
    out = tmp_path / "kuka.html"
    assert main(["view", "kuka_kr6", "--q", "0,-60deg,30deg,0,0,0", "--html", str(out)]) == 0
    assert "MeshCat.Viewer" in out.read_text()


def test_the_exported_page_replays_what_meshcats_server_would() -> None:
    """The same scene drawn live (meshcat's own static page, from its server) and without a
    server: the same scene commands in the same order (object ids renumbered by first use)."""
    import base64
    import re

    import umsgpack

    def commands(page: str) -> list[object]:
        found = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", page)
        ids: dict[str, str] = {}
        uuid = re.compile(r"^[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}$")

        def renumber(value: object) -> object:
            if isinstance(value, dict):
                return {k: renumber(v) for k, v in value.items()}
            if isinstance(value, list):
                return [renumber(v) for v in value]
            if isinstance(value, str) and uuid.match(value):
                return ids.setdefault(value, f"id{len(ids)}")
            return value

        return [renumber(umsgpack.unpackb(base64.b64decode(b))) for b in found]

    robot = deltatol.load("kuka_kr6")
    pages = []
    for serve in (True, False):
        scene = scenes.robot_scene(robot, np.radians([10.0, -60.0, 30.0, 0.0, 20.0, 0.0]), serve=serve)
        scene.point_cloud("cloud", np.random.default_rng(0).uniform(-1, 1, (50, 3)), np.arange(50.0))
        try:
            pages.append(str(scene.viewer.static_html()))
        finally:
            scene.close()
    live, offline = (commands(p) for p in pages)
    assert len(live) > 10 and live == offline
