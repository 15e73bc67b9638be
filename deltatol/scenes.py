"""The meshcat scenes of the studies: a study folder's workspace drawn with its robot."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .errors import DeltatolError
from .robot import Robot, load
from .visualization import Scene


class StudyFolderError(DeltatolError):
    """A study folder that is missing, incomplete or written by another version."""


def load_workspace_study(folder: str | Path) -> dict[str, np.ndarray]:
    """Arrays of a ``deltatol study delta-tolerance`` folder (checked for its format version)."""
    from .study_io import STUDY_FORMAT_VERSION

    path = Path(folder)
    summary = path / "summary.json"
    if not summary.is_file():
        raise StudyFolderError(
            f"{path} is not a study folder: no summary.json (run deltatol study delta-tolerance --out {path})"
        )
    meta = json.loads(summary.read_text())
    if meta.get("study") != "delta-tolerance":
        raise StudyFolderError(f"{path} holds a {meta.get('study')!r} study; --study needs a delta-tolerance one")
    if meta.get("format_version") != STUDY_FORMAT_VERSION:
        raise StudyFolderError(
            f"{path} was written by another deltatol version (format "
            f"{meta.get('format_version')!r}, this one reads {STUDY_FORMAT_VERSION}); run the study again"
        )
    if not (path / "workspace.npz").is_file():
        raise StudyFolderError(f"{path} lacks workspace.npz; run the study again")
    with np.load(path / "workspace.npz") as data:
        return {k: data[k] for k in data.files}


def workspace_scene(
    robot: Robot,
    study: dict[str, np.ndarray],
    q: np.ndarray | None = None,
    magnify: float = 200.0,
    animate: bool = True,
    package_paths: Sequence[str | Path] = (),
) -> Scene:
    """The robot, the workspace coloured by the largest level's worst-case error, and desired vs
    deviated points (error magnified), with an animation through a path of the grid.
    ``package_paths``: folders with the ROS packages of the robot's ``package://`` meshes."""
    scene = Scene(robot, package_paths=package_paths)
    qs = study["q"]
    scene.show(q if q is not None else qs[len(qs) // 2])
    tol_um = float(study["tolerances"][-1] * 1e6)
    scene.point_cloud(
        "error",
        study["nominal"],
        study["errors"][-1] * 1e6,
        size=0.012,
        label=f"worst-case position error at t = {tol_um:g} um [um]",
    )
    sub = slice(None, None, 7)
    shown = study["nominal"] + magnify * (study["deviated"] - study["nominal"])
    scene.point_cloud(
        "desired", study["nominal"][sub] + np.array([1.9, 0.0, 0.0]), color=(0.55, 0.55, 0.55), size=0.012
    )
    scene.point_cloud("deviated", shown[sub] + np.array([1.9, 0.0, 0.0]), color=(0.85, 0.1, 0.1), size=0.012)
    if animate:
        t = np.linspace(0, 2 * np.pi, 60)
        lo, hi = robot.lower, robot.upper
        mid, amp = (lo + hi) / 2, (hi - lo) / 2 * 0.8
        path = np.stack([mid[i] + amp[i] * np.sin(t + 2 * np.pi * i / 3) for i in range(3)], axis=1)
        scene.animate(path)
    scene.set_camera((2.6, -3.4, 0.4), (0.9, 0.0, -0.95))
    return scene


def robot_scene(robot: Robot | str, q: np.ndarray | None = None, package_paths: Sequence[str | Path] = ()) -> Scene:
    """A scene of one robot (a model, or a bundled name / description file) at ``q`` (default: home)."""
    if isinstance(robot, str):
        robot = load(robot, package_paths=package_paths)
    scene = Scene(robot, package_paths=package_paths)
    scene.show(q if q is not None else robot.home[robot.solver.actuated_idx])
    return scene
