"""The meshcat scenes of the studies: a study folder's workspace drawn with its robot."""

from __future__ import annotations

import json
import math
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from deltatol.errors import DeltatolError
from deltatol.kinematics.robot import Robot, load
from deltatol.view.visualization import LOCAL_HOST, Scene


class StudyFolderError(DeltatolError):
    """A study folder that is missing, incomplete or written by another version."""


def load_workspace_study(folder: str | Path) -> dict[str, np.ndarray]:
    """Arrays of a ``deltatol study delta-tolerance`` folder (checked for its format version)."""
    from deltatol.folders.studies import STUDY_FORMAT_VERSION

    path = Path(folder)
    summary = path / "summary.json"
    if not summary.is_file():
        raise StudyFolderError(
            f"{path} is not a study folder: no summary.json (run deltatol study delta-tolerance --out {path})"
        )
    meta = _read_summary(summary)
    study = _entry(meta, "study", summary)
    if study != "delta-tolerance":
        raise StudyFolderError(f"{path} holds a {study!r} study; --study needs a delta-tolerance one")
    if _entry(meta, "format_version", summary) != STUDY_FORMAT_VERSION:
        raise StudyFolderError(
            f"{path} was written by another deltatol version (format "
            f"{meta.get('format_version')!r}, this one reads {STUDY_FORMAT_VERSION}); run the study again"
        )
    if not (path / "workspace.npz").is_file():
        raise StudyFolderError(f"{path} lacks workspace.npz; run the study again")
    try:
        with np.load(path / "workspace.npz") as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise StudyFolderError(f"{path / 'workspace.npz'} cannot be read ({exc}); run the study again") from None
    missing = sorted({"q", "nominal", "tolerances", "errors", "deviated"} - set(arrays))
    if missing:
        raise StudyFolderError(f"{path / 'workspace.npz'} lacks {', '.join(missing)}; run the study again")
    # a 0-d array has no len(): its shape is refused below
    n = arrays["q"].shape[0] if arrays["q"].ndim else 0
    if arrays["q"].ndim and _entry(meta, "poses", summary) != n:  # files of two runs side by side
        raise StudyFolderError(
            f"{path} mixes two runs: summary.json is for {meta.get('poses')} poses, workspace.npz holds "
            f"{n}; run the study again"
        )
    levels = len(np.atleast_1d(arrays["tolerances"]))
    shapes = {"q": (n, 3), "nominal": (n, 3), "tolerances": (levels,), "errors": (levels, n), "deviated": (n, 3)}
    for key, shape in shapes.items():
        if arrays[key].shape != shape or arrays[key].dtype.kind not in "fi":
            raise StudyFolderError(
                f"{path / 'workspace.npz'}: {key} is {arrays[key].dtype} of shape {arrays[key].shape}, not numbers "
                f"of shape {shape}; run the study again"
            )
    if not (np.isfinite(arrays["q"]).all() and np.isfinite(arrays["tolerances"]).all()):
        raise StudyFolderError(f"{path / 'workspace.npz'}: q or tolerances hold NaN or infinity; run the study again")
    return arrays


def _read_summary(summary: Path) -> dict[str, object]:
    """A folder's summary.json as a table; :class:`StudyFolderError` naming it if it cannot be
    read (read as a user's file: a FIFO or a huge file refused, not read) or is not standard JSON
    (deltatol writes no NaN or Infinity)."""
    from deltatol.io.user_files import MAX_TEXT_BYTES, InputFileError, read_text
    from deltatol.units import reason

    def refuse(constant: str) -> None:
        raise ValueError(f"{constant} is not a JSON number")

    if not summary.exists() and not summary.is_symlink():
        raise StudyFolderError(f"{summary.parent} lacks summary.json; run it again")
    try:
        meta = json.loads(read_text(summary, "summary.json", MAX_TEXT_BYTES), parse_constant=refuse)
    except InputFileError as exc:
        raise StudyFolderError(f"{summary} cannot be read ({reason(exc)}); run it again") from None
    except ValueError as exc:
        raise StudyFolderError(f"{summary} is not standard JSON ({exc}); run it again") from None
    if not isinstance(meta, dict):
        raise StudyFolderError(f"{summary} is not a summary (not a JSON table); run it again")
    return meta


#: what each summary.json entry the readers use must be: (types, what to say)
_ENTRIES: dict[str, tuple[tuple[type, ...], str]] = {
    "study": ((str,), "a study's name"),
    "format_version": ((int,), "a whole number"),
    "poses": ((int,), "a whole number of poses"),
    "robot": ((str,), "a robot's name"),
    "tool_frame": ((str,), "a frame name"),
    "description": ((str,), "a description's path"),
    "parameters": ((dict,), "a table of parameter -> value [m or rad]"),
    "worst_pose_joints": ((dict,), "a table of joint -> value [rad or m]"),
}


def _entry(meta: dict[str, object], key: str, summary: Path, required: bool = True) -> object:
    """``meta[key]`` checked against :data:`_ENTRIES` (a bool is no number; a table's values are
    finite numbers); :class:`StudyFolderError` naming the file, the entry and what was expected."""
    types, expected = _ENTRIES[key]
    if key not in meta:
        if required:
            raise StudyFolderError(f"{summary} has no entry {key!r} ({expected}); run it again")
        return None
    value = meta[key]
    bad = isinstance(value, bool) or not isinstance(value, types)
    if not bad and isinstance(value, dict):
        bad = not all(isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v) for v in value.values())
    if not bad and key == "poses":
        bad = value < 0  # type: ignore[operator]
    if bad:
        raise StudyFolderError(f"{summary}: entry {key!r} is {value!r:.80}, not {expected}; run it again")
    return value


class StudyRobotMismatchError(StudyFolderError):
    """An analysis folder made for another robot, tool frame or geometry than the one loaded."""


def is_analysis_folder(folder: str | Path) -> bool:
    """True for a ``deltatol analyze`` folder (its summary.json names an ``error_model``)."""
    summary = Path(folder) / "summary.json"
    if not summary.is_file():
        return False
    try:
        meta = _read_summary(summary)
    except StudyFolderError:
        return False  # the delta-tolerance reader names what is wrong with it
    return "error_model" in meta


#: parameter values that differ by more than this [m or rad] are another geometry
PARAMETER_MATCH = 1e-12
#: differences named in the error at most
MISMATCHES_SHOWN = 12


def check_analysis_robot(meta: dict[str, object], robot: Robot, folder: str | Path) -> None:
    """Refuse (:class:`StudyRobotMismatchError`) an analysis made for another robot: its name, tool
    frame and every parameter value in ``summary.json`` must match the loaded robot's (to 1e-12)."""
    summary = Path(folder) / "summary.json"
    if _entry(meta, "robot", summary) != robot.name:
        raise StudyRobotMismatchError(
            f"{folder} was analysed on robot {meta.get('robot')!r}, not on the loaded {robot.name!r}; "
            f"load the robot it was made for ({meta.get('description')})"
        )
    differences: list[str] = []
    tool = _entry(meta, "tool_frame", summary, required=False)
    if tool is not None and tool != robot.tool_name:
        differences.append(f"tool frame {tool!r} in the analysis, {robot.tool_name!r} loaded")
    saved: dict[str, float] = _entry(meta, "parameters", summary)  # type: ignore[assignment]
    loaded = robot.parameters
    for name in sorted(set(saved) | set(loaded)):
        unit = "rad" if robot.description.kind(name) == "angle" else "m"
        if name not in loaded:
            differences.append(f"{name} = {saved[name]!r} in the analysis, not a parameter of the loaded robot")
        elif name not in saved:
            differences.append(f"{name} = {loaded[name]!r} {unit} loaded, absent from the analysis")
        elif not abs(float(saved[name]) - float(loaded[name])) <= PARAMETER_MATCH:
            differences.append(f"{name} = {saved[name]!r} {unit} in the analysis, {loaded[name]!r} {unit} loaded")
    shown = MISMATCHES_SHOWN
    if len(differences) > shown:
        differences = [*differences[:shown], f"and {len(differences) - shown} more"]
    if differences:
        raise StudyRobotMismatchError(
            f"{folder} was analysed on another robot or geometry: " + "; ".join(differences) + " (load the robot with "
            "the analysis' --set values, or run the analysis again for this one)"
        )


def load_analysis(folder: str | Path, robot: Robot) -> dict[str, object]:
    """An analysis folder checked against ``robot`` (:func:`check_analysis_robot`): its summary,
    the nominal tool points [m] and worst-case errors [um] per pose (from worst_case.csv)."""
    path = Path(folder)
    meta = _read_summary(path / "summary.json")
    check_analysis_robot(meta, robot, path)
    poses: int = _entry(meta, "poses", path / "summary.json")  # type: ignore[assignment]
    joints = _entry(meta, "worst_pose_joints", path / "summary.json", required=False)
    if isinstance(joints, dict) and joints and set(joints) != set(robot.actuated):
        raise StudyFolderError(
            f"{path / 'summary.json'}: entry 'worst_pose_joints' names {', '.join(sorted(joints))}, not the "
            f"robot's actuated joints {', '.join(robot.actuated)}; run the analysis again"
        )
    table = path / "worst_case.csv"
    points, error, bound = _read_worst_case(table, poses)
    return {"summary": meta, "points": points.reshape(-1, 3), "error_um": error, "bound_um": bound}


def _read_worst_case(table: Path, poses: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tool points (N, 3) [m], worst-case errors and bounds (N,) [um] of an analysis'
    worst_case.csv, every row whole and every cell a number (:func:`units.parse_number`; a bound
    may be ``inf`` or empty, where none is finite: an empty one is the error), ``poses`` rows (summary.json's count): a
    :class:`StudyFolderError` naming the file, the row and the column otherwise."""
    import csv
    import io

    from deltatol.errors import InvalidParameterError
    from deltatol.io.user_files import MAX_TABLE_BYTES, InputFileError, read_text
    from deltatol.units import parse_number, reason

    if not table.exists() and not table.is_symlink():
        raise StudyFolderError(f"{table.parent} lacks worst_case.csv; run the analysis again")
    try:
        reader = csv.reader(io.StringIO(read_text(table, "worst_case.csv", MAX_TABLE_BYTES), newline=""))
        header, *rows = list(reader) or [[]]
    except InputFileError as exc:
        raise StudyFolderError(f"{table} cannot be read ({reason(exc)}); run the analysis again") from None
    except csv.Error as exc:
        raise StudyFolderError(f"{table} is not a CSV table ({exc}); run the analysis again") from None
    columns = ("x_mm", "y_mm", "z_mm", "error_um", "bound_um")
    missing = [c for c in columns if c not in header]
    if missing:
        raise StudyFolderError(
            f"{table} is not an analysis table: no column {', '.join(missing)} in its header; run the analysis again"
        )
    if len(rows) != poses:  # cut short, or files of two runs side by side
        raise StudyFolderError(
            f"{table} has {len(rows)} pose rows, summary.json says {poses} poses (a file cut short, or files of two "
            "runs); run the analysis again"
        )
    at = [header.index(c) for c in columns]
    values = np.empty((len(rows), len(columns)))
    for i, row in enumerate(rows):
        where = f"{table} row {i + 2}"  # the header is row 1
        if len(row) != len(header):
            raise StudyFolderError(
                f"{where} has {len(row)} cells, the header {len(header)} (a file cut short?); run the analysis again"
            )
        for j, (column, k) in enumerate(zip(columns, at, strict=True)):
            cell = row[k]
            if column == "bound_um" and cell.strip() in ("", "inf"):
                # no finite bound (an empty cell is how the CSV writer gives one): the error stands for it
                values[i, j] = values[i, 3] if not cell.strip() else math.inf
                continue
            try:
                values[i, j] = parse_number(cell, where)
            except InvalidParameterError:
                raise StudyFolderError(
                    f"{where}, column {column!r}: {cell!r} is not a finite number; run the analysis again"
                ) from None
    return values[:, :3] * 1e-3, values[:, 3], values[:, 4]


#: at most this many tool points in a scene (the robot stays readable among them)
SCENE_POINTS = 3000


def _cloud_subset(points: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Indices of at most ``SCENE_POINTS`` points, evenly strided, plus the 100 with the largest values."""
    n = len(points)
    if n <= SCENE_POINTS:
        return np.arange(n)
    worst = np.argsort(-np.nan_to_num(values, nan=-np.inf))[:100]
    return np.union1d(np.arange(0, n, int(np.ceil(n / (SCENE_POINTS - 100)))), worst)


def _point_size(points: np.ndarray) -> float:
    """A point's size [m]: a fraction of the spacing of ``points`` spread over their box, so that a
    cloud of thousands of points leaves the robot in it visible (3 to 12 mm)."""
    finite = points[np.isfinite(points).all(axis=1)]
    if not len(finite):
        return 0.01
    spacing = float(np.ptp(finite, axis=0).max()) / len(finite) ** (1 / 3)
    return float(np.clip(0.3 * spacing, 0.003, 0.012))


def analysis_scene(
    robot: Robot,
    analysis: dict[str, object],
    q: np.ndarray | None = None,
    package_paths: Sequence[str | Path] = (),
    host: str = LOCAL_HOST,
    serve: bool = True,
) -> Scene:
    """The robot (at ``q``, default its worst pose) and the analysis' tool points coloured by the
    worst-case error [um]. ``host``, ``serve``: as :class:`deltatol.view.visualization.Scene` takes them."""
    meta: dict[str, object] = analysis["summary"]  # type: ignore[assignment]
    points: np.ndarray = analysis["points"]  # type: ignore[assignment]
    error: np.ndarray = analysis["error_um"]  # type: ignore[assignment]
    scene = Scene(robot, package_paths=package_paths, host=host, serve=serve)
    if q is None:
        joints = meta.get("worst_pose_joints") or {}
        q = np.array([float(joints[n]) for n in robot.actuated]) if isinstance(joints, dict) and joints else None  # type: ignore[arg-type]
    scene.show(q if q is not None else robot.home[robot.solver.actuated_idx])
    shown = _cloud_subset(points, error)
    scene.point_cloud(
        "error", points[shown], error[shown], size=_point_size(points[shown]), label="worst-case position error [um]"
    )
    finite = points[np.isfinite(points).all(axis=1)]
    if len(finite):  # look at the workspace and the robot's base from the front, a little above
        box = np.vstack([finite, np.zeros((1, 3))])
        target = 0.5 * (box.min(axis=0) + box.max(axis=0))
        span = float(max(np.ptp(box, axis=0).max(), 0.2))
        scene.set_camera(tuple(target + span * np.array([0.65, -0.95, 0.35])), tuple(target))  # type: ignore[arg-type]
    return scene


def workspace_scene(
    robot: Robot,
    study: dict[str, np.ndarray],
    q: np.ndarray | None = None,
    magnify: float = 200.0,
    animate: bool = True,
    package_paths: Sequence[str | Path] = (),
    host: str = LOCAL_HOST,
    serve: bool = True,
) -> Scene:
    """The robot, the workspace coloured by the largest level's worst-case error, and desired vs
    deviated points (error magnified), with an animation through a path of the grid.
    ``package_paths``: folders with the ROS packages of the robot's ``package://`` meshes;
    ``host``, ``serve``: as :class:`deltatol.view.visualization.Scene` takes them."""
    scene = Scene(robot, package_paths=package_paths, host=host, serve=serve)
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


def robot_scene(
    robot: Robot | str,
    q: np.ndarray | None = None,
    package_paths: Sequence[str | Path] = (),
    host: str = LOCAL_HOST,
    serve: bool = True,
) -> Scene:
    """A scene of one robot (a model, or a bundled name / description file) at ``q`` (default:
    home). ``host``, ``serve``: as :class:`deltatol.view.visualization.Scene` takes them."""
    if isinstance(robot, str):
        robot = load(robot, package_paths=package_paths)
    scene = Scene(robot, package_paths=package_paths, host=host, serve=serve)
    scene.show(q if q is not None else robot.home[robot.solver.actuated_idx])
    return scene
