"""An analysis written to a folder: CSV tables, summary.json, figures (all or nothing).

Files: ``worst_case.csv`` (a row per pose: joint columns ``<joint>_deg`` or ``<joint>_mm``,
``x_mm, y_mm, z_mm``, ``error_um``, ``proven``, ``bound_um``, ``within_um`` (what "proven" is to within:
the model's bound on its own inexactness), the worst corner's signs),
``statistics.csv`` (per pose: ``rss_um`` and, with Monte Carlo, ``p_within, p_low, p_high``),
``contributions.csv`` (per parameter: ``parameter, effect_um`` (alone, at the worst pose: the ranking),
``worst_case_um`` (its part of the worst error, along the corner found), ``percent_variance`` (over the
whole workspace), ``rank``),
``summary.json`` (the robot, its parameters, the spec, the figures that matter) and, unless
skipped, the figures (``deltatol.view.analysis_plots``) and ``report.html`` (``deltatol.view.analysis_report``).

The tables hold every number at full precision (``io.files.write_csv``): FK of a row's joints
gives its tool point to the nanometre, and ``--poses worst_case.csv`` runs the same poses again.
A joint named like a tool-point column (x, y, z) is written ``joint:<joint>_mm`` (or ``_deg``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from deltatol.analysis.compensation import Compensation
from deltatol.analysis.engine import Analysis
from deltatol.io.measurements import AXES, JOINT_PREFIX
from deltatol.io.output import FIGURE_DPI, atomic_dir, save_figure, write_csv, write_csv_columns, write_json, write_text
from deltatol.kinematics.robot import Robot

UM = 1e6
MM = 1e3


def joint_columns(analysis: Analysis) -> tuple[list[str], np.ndarray]:
    """Joint column names with their unit, and the values in those units."""
    return robot_joint_columns(analysis.robot, analysis.q)


def robot_joint_columns(robot: Robot, q: np.ndarray) -> tuple[list[str], np.ndarray]:
    """The columns of the actuated joints of poses ``q`` (N, n) [rad or m]: their names with their
    unit (``<joint>_deg``, ``<joint>_mm``; ``joint:<joint>_mm`` for a joint named like a tool-point
    column, x, y or z, which a pose file reads back as the joint) and the values in those units."""
    names = [
        f"{JOINT_PREFIX if n in AXES else ''}{n}_{'mm' if p else 'deg'}"
        for n, p in zip(robot.actuated, robot.solver.prismatic, strict=True)
    ]
    scale = np.where(robot.solver.prismatic, MM, np.degrees(1.0))
    return names, q * scale


def summary(analysis: Analysis) -> dict[str, object]:
    """The figures of an analysis that a person reads first, JSON-ready (units in the keys)."""
    worst = analysis.worst
    pose = analysis.worst_pose
    robot = analysis.robot
    out: dict[str, object] = {
        "robot": robot.name,
        "description": str(robot.description.path),
        # how the robot was chosen from its description, so that the folder says which robot it is
        "xacro_args": dict(robot.description.xacro_args),
        "base_link": robot.description.base,
        "locked_joints": {name: str(value) for name, value in robot.lock.items()},
        "package_paths": [str(folder) for folder in robot.description.package_paths],
        "tool_frame": robot.tool_name,
        "parameters": robot.parameters,
        "tolerances": [
            {"parameter": t.name, "lower": t.lower, "upper": t.upper, "distribution": t.distribution, "sigma": t.std}
            for t in analysis.spec.tolerances
        ],
        "poses": len(analysis.q),
        "poses_not_solved": len(analysis.failed_rows),  # left out of every figure here
        "not_solved": [
            {"pose": int(i), "joints": dict(zip(robot.actuated, qa.tolist(), strict=True)), "reason": reason}
            for i, qa, reason in zip(
                analysis.failed_rows[:50], analysis.failed_q[:50], analysis.failed_reasons[:50], strict=True
            )
        ],
        "error_model": analysis.method,
        "worst_error_um": float(worst.error[pose] * UM),
        "worst_pose_joints": dict(zip(robot.actuated, analysis.q[pose].tolist(), strict=True)),
        "worst_corner": dict(zip(analysis.spec.names, worst.signs[pose].tolist(), strict=True)),
        "proven_poses": int(worst.proven.sum()),
        "proven": worst.claim(),
        "proven_within_um": float(np.nanmax(worst.within) * UM) if np.isfinite(worst.within).any() else None,
        "largest_upper_bound_um": float(np.nanmax(worst.upper_bound) * UM),
        "largest_rss_um": float(analysis.moments.rss.max() * UM),
        "worst_rotation_deg": (
            float(np.degrees(np.nanmax(analysis.worst_rotation.error))) if analysis.worst_rotation is not None else None
        ),
        "ranking": [analysis.spec.names[i] for i in np.argsort(analysis.contributions.rank)],
        "timings_s": analysis.timings,
    }
    if analysis.requirement is not None:
        meets = analysis.meets_requirement
        out["requirement_um"] = analysis.requirement * UM
        out["poses_meeting_requirement_worst_case"] = int(meets.sum())  # type: ignore[union-attr]
    if analysis.probability is not None:
        prob = analysis.probability
        low = int(np.argmin(prob.p_within))
        out["lowest_probability"] = {
            "p_within": float(prob.p_within[low]),
            "p_low": float(prob.p_low[low]),
            "p_high": float(prob.p_high[low]),
            "pose": low,
            "samples": int(prob.samples[low]),
        }
        out["mean_probability"] = float(prob.p_within.mean())
        out["failed_samples"] = int(prob.failed.sum())
    return out


def write(
    analysis: Analysis, out_dir: str | Path, figures: bool = True, scene: bool = True, dpi: int = FIGURE_DPI
) -> Path:
    """Write the analysis folder whole (built beside, swapped in at the end); with ``figures``
    also ``worst_case.png``, ``contributions.png``, ``probability.png`` (with Monte Carlo) and
    ``report.html`` (one self-contained page, the figures inlined; with ``scene`` also the meshcat
    scene of the robot at its worst pose, when meshcat can start here); the figures at ``dpi``
    [dots per inch]."""
    joints, values = joint_columns(analysis)
    worst = analysis.worst
    turn = analysis.worst_rotation
    names = analysis.spec.names
    rotation_header = (
        ["rotation_deg", "rotation_proven", "rotation_bound_deg", "rotation_within_deg"] if turn is not None else []
    )
    with atomic_dir(out_dir, "summary.json") as folder:
        n = len(analysis.q)
        write_csv_columns(
            folder / "worst_case.csv",
            [*joints, "x_mm", "y_mm", "z_mm", "error_um", "proven", "bound_um", "within_um", *rotation_header]
            + [f"sign_{n}" for n in names],
            [
                *values.T,
                *(analysis.points * MM).T,
                worst.error * UM,
                np.asarray(worst.proven, dtype=bool),
                worst.upper_bound * UM,
                worst.within * UM,
                *(
                    [
                        np.degrees(turn.error),
                        np.asarray(turn.proven, dtype=bool),
                        np.degrees(turn.upper_bound),
                        np.degrees(turn.within),
                    ]
                    if turn is not None
                    else []
                ),
                *np.asarray(worst.signs).reshape(n, len(names)).astype(int).T,
            ],
        )
        prob = analysis.probability
        header = [*joints, "rss_um"] + (["p_within", "p_low", "p_high", "samples"] if prob is not None else [])
        write_csv_columns(
            folder / "statistics.csv",
            header,
            [*values.T, analysis.moments.rss * UM]
            + (
                [prob.p_within, prob.p_low, prob.p_high, np.asarray(prob.samples).astype(int)]
                if prob is not None
                else []
            ),
        )
        c = analysis.contributions
        write_csv(
            folder / "contributions.csv",
            ["parameter", "effect_um", "worst_case_um", "percent_variance", "rank"],
            (
                [n, c.effect[k] * UM, c.worst_case[k] * UM, c.percent_variance[k], int(c.rank[k])]
                for k, n in sorted(enumerate(names), key=lambda kn: c.rank[kn[0]])
            ),
        )
        write_json(folder / "summary.json", summary(analysis))
        if figures:
            write_figures(analysis, folder, scene, dpi)
    return Path(out_dir)


def write_figures(analysis: Analysis, folder: Path, scene: bool = True, dpi: int = FIGURE_DPI) -> list[Path]:
    """The figures as PNGs at ``dpi`` [dots per inch] and ``report.html`` (the PNGs inlined) in ``folder``."""
    from deltatol.view import analysis_plots, analysis_report

    written: list[Path] = []
    for name, fig in analysis_plots.figures(analysis).items():
        written.append(save_figure(fig, folder / name, dpi))
    pngs = {p.name: p.read_bytes() for p in written}
    page = worst_pose_scene(analysis) if scene else None
    written.append(write_text(folder / "report.html", analysis_report.report_html(analysis, pngs, page)))
    return written


def worst_pose_scene(analysis: Analysis) -> str | None:
    """The meshcat scene (self-contained HTML) of the robot at its worst pose with the tool points
    coloured by the worst case; None (with a warning) where meshcat cannot draw the robot. It
    starts no meshcat server."""
    import contextlib
    import io
    import warnings

    from deltatol.errors import DeltatolError
    from deltatol.folders import scenes

    pose = analysis.worst_pose
    found: dict[str, object] = {
        "summary": {
            "worst_pose_joints": dict(zip(analysis.robot.actuated, analysis.q[pose].tolist(), strict=True)),
            "requirement_um": analysis.requirement * UM if analysis.requirement is not None else None,
        },
        "points": analysis.points,
        "error_um": analysis.worst.error * UM,
        "bound_um": analysis.worst.upper_bound * UM,
    }
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its server's URL
            view = scenes.analysis_scene(analysis.robot, found, serve=False)
    except DeltatolError as exc:
        warnings.warn(f"report.html without the meshcat scene: {exc}", stacklevel=3)
        return None
    try:
        return view.html(f"deltatol: {analysis.robot.name} at its worst pose")
    finally:
        view.close()


def _um(value: float | None) -> float | None:
    """A length [m] in micrometres, None kept (nothing to report)."""
    return None if value is None else value * UM


def write_compensation(
    result: Compensation, robot: Robot, out_dir: str | Path, as_built: dict[str, float], figures: bool = True
) -> Path:
    """``compensation.csv`` (per pose: nominal and compensated commands, errors before and after,
    reason) and ``summary.json``, with ``figures`` also ``compensation.png`` and ``report.html``
    (``deltatol.folders.report_pages.write_compensation_report``), written whole."""
    names, values = robot_joint_columns(robot, result.q)
    scale = np.where(robot.solver.prismatic, MM, np.degrees(1.0))
    after = result.residual
    with atomic_dir(out_dir, "summary.json") as folder:
        write_csv_columns(
            folder / "compensation.csv",
            [
                *names,
                "x_mm",
                "y_mm",
                "z_mm",
                "error_before_um",
                *(f"command_{n}" for n in names),
                "residual_um",
                "ok",
                "reason",
            ],
            [
                *values.T,
                *(result.desired * MM).T,
                result.error_before * UM,
                *(result.commands * scale).T,
                after * UM,
                np.asarray(result.ok, dtype=bool),
                list(result.reasons),
            ],
        )
        summary = {
            "robot": robot.name,
            "as_built": as_built,
            "poses": len(result.q),
            "compensated": int(result.ok.sum()),
            "largest_error_before_um": _um(result.largest_error_before),
            "largest_residual_um": _um(result.largest_residual),
            "failed": {str(i): result.reasons[i] for i in np.flatnonzero(~result.ok)[:50]},
        }
        write_json(folder / "summary.json", summary)
        if figures:
            from deltatol.folders.report_pages import write_compensation_report

            write_compensation_report(folder, result, robot, as_built)
    return Path(out_dir)
