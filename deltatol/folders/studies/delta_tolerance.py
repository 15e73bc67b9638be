"""The Delta-tolerance study's folder: its tables (CSV), figures (PNG), arrays (NPZ) and summary."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from deltatol.folders.studies.common import MM, STUDY_FORMAT_VERSION, UM
from deltatol.io.output import FIGURE_DPI, atomic_dir, atomic_open, save_figure, write_csv, write_json
from deltatol.view import plots

if TYPE_CHECKING:
    from deltatol.studies.delta_tolerance import DeltaToleranceResult


TABLE1_HEADER = [
    "tolerance_um",
    "worst_error_mm",
    "x_tol_mm",
    "y_tol_mm",
    "z_tol_mm",
    "paper_x_mm",
    "paper_y_mm",
    "paper_z_mm",
    "max_abs_difference_mm",
    "tied_corners",
]


COMPENSATION_TABLE_HEADER = [
    "tolerance_um",
    "theta1_deg",
    "theta2_deg",
    "theta3_deg",
    "x_mm",
    "y_mm",
    "z_mm",
    "x_tol_mm",
    "y_tol_mm",
    "z_tol_mm",
    "theta1_comp_deg",
    "theta2_comp_deg",
    "theta3_comp_deg",
    "dtheta1_deg",
    "dtheta2_deg",
    "dtheta3_deg",
    "residual_um",
    "paper_dtheta1_deg",
    "paper_dtheta2_deg",
    "paper_dtheta3_deg",
    "closed_form_vs_pinocchio_deg",
    "theta1_equiv_deg",
    "theta2_equiv_deg",
    "theta3_equiv_deg",
    "paper_theta1_tol_deg",
    "paper_theta2_tol_deg",
    "paper_theta3_tol_deg",
]


def delta_tolerance_summary(result: DeltaToleranceResult) -> dict[str, object]:
    """The study's ``summary.json`` (SI names carry their unit)."""
    study, q = result.study, result.study.q
    contrib, rel, checks = result.all_parameters, result.reliability, result.verification
    preset = result.preset
    return {
        "study": "delta-tolerance",
        "format_version": STUDY_FORMAT_VERSION,
        "compensation": _compensation_summary(result),
        "robot": result.robot.name,
        "poses": len(q),
        "grid_per_motor": preset.grid,
        "tolerances_um": result.tolerances_um,
        "parameters": list(study.names),
        "max_error_um": [lv.max_error * UM for lv in study.levels],
        "worst_pose_deg": [np.degrees(q[lv.worst_pose]).tolist() for lv in study.levels],
        "proven": all(bool(lv.proven.all()) for lv in study.levels),
        "poses_not_assembling": {
            str(round(lv.tolerance * UM)): {
                "count": len(lv.failed),
                "motor_angles_deg": np.degrees(q[lv.failed]).tolist(),
            }
            for lv in study.levels
        },
        "worst_case_seconds": study.seconds,
        "verification": {
            "missed_worst_m": checks.missed_worst,
            "linear_vs_exact_m": checks.linear_vs_exact,
            "poses_checked": float(checks.poses_checked),
            "closed_form_vs_pinocchio_m": checks.closed_form_vs_pinocchio,
            "pinocchio_poses_checked": checks.pinocchio_poses,
        },
        "table1_max_difference_mm": max(r.difference_mm for r in result.table1),
        "all_parameters": {
            "tolerance_um": preset.all_parameters_tolerance * UM,
            "grid_per_motor": preset.all_parameters_grid,
            "worst_pose_deg": np.degrees(contrib.pose).tolist(),
            "linear_error_um": contrib.linear_error * UM,
            "exact_error_um": contrib.exact_error * UM,
            "pinocchio_error_um": contrib.pinocchio_error * UM,
            "proven": contrib.proven,
            "platform_tilt_urad": contrib.tilt * UM,
        },
        "reliability": {
            "tolerance_um": rel.tolerance * UM,
            "epsilon_mm": rel.epsilon * MM,
            "samples_per_pose": rel.samples,
            "distribution": "uniform",
            "min": float(rel.probability.min()),
            "mean": float(rel.probability.mean()),
            "worst_pose_ci95": [float(rel.low.min()), float(rel.high[np.argmin(rel.probability)])],
            "first_order_gap_m": rel.linear_vs_exact,
        },
        "total_seconds": result.seconds,
    }


def _compensation_summary(result: DeltaToleranceResult) -> dict[str, object]:
    comp = result.compensation
    return {
        "table1_residual_um_max": max(r.residual for r in comp.table1) * UM,
        "table1_closed_form_vs_pinocchio_deg": max(
            float(np.degrees(np.abs(r.q_compensated - r.q_closed_form).max())) for r in comp.table1
        ),
        "workspace_after_max_m": comp.worst_after,
        "workspace_impossible_per_level": [len(c.impossible) for c in comp.levels],
        "largest_correction_deg_per_level": [float(np.degrees(c.largest_correction)) for c in comp.levels],
        "workspace_seconds_per_level": max(c.seconds for c in comp.levels),
        "workspace_pinocchio_vs_closed_form_rad": comp.pinocchio_gap,
        "workspace_pinocchio_poses_checked": comp.pinocchio_poses,
    }


def write_delta_tolerance(result: DeltaToleranceResult, out_dir: str | Path, dpi: int = FIGURE_DPI) -> Path:
    """The Delta-tolerance study's files in ``out_dir`` (figures at ``dpi`` [dots per inch]), written
    whole (built beside, swapped in); returns the folder."""
    with atomic_dir(out_dir, "summary.json") as out:
        _delta_tolerance_files(result, out, dpi)
    return Path(out_dir)


def _delta_tolerance_files(result: DeltaToleranceResult, out: Path, dpi: int) -> None:
    study, q = result.study, result.study.q
    write_csv(
        out / "max_error_vs_tolerance.csv",
        ["tolerance_um", "max_error_um", "theta1_deg", "theta2_deg", "theta3_deg"],
        [[round(lv.tolerance * UM), lv.max_error * UM, *np.degrees(q[lv.worst_pose])] for lv in study.levels],
    )
    write_csv(
        out / "table1_check.csv",
        [*TABLE1_HEADER, *(f"sign_{n}" for n in study.names)],
        [
            [
                r.tolerance_um,
                r.worst_error * MM,
                *(r.position * MM),
                *r.paper_mm,
                r.difference_mm,
                r.ties,
                *r.signs.astype(int),
            ]
            for r in result.table1
        ],
    )
    tols_um = result.tolerances_um
    save_figure(
        plots.workspace(study.nominal, f"Delta workspace, {result.preset.grid}^3 motor grid"),
        out / "workspace.png",
        dpi,
    )
    last = study.levels[-1]
    save_figure(
        plots.desired_vs_deviated(study.nominal, last.deviated, last.error, tols_um[-1], 200.0),
        out / "desired_vs_deviated.png",
        dpi,
    )
    save_figure(
        plots.tolerance_position_error(
            tols_um, study.nominal[:, 2] * MM, np.array([lv.error * UM for lv in study.levels])
        ),
        out / "tolerance_position_error_3d.png",
        dpi,
    )
    save_figure(
        plots.max_error_vs_tolerance(
            tols_um,
            [lv.max_error * UM for lv in study.levels],
            [float(lv.linear[lv.worst_pose]) * UM for lv in study.levels],
        ),
        out / "max_error_vs_tolerance.png",
        dpi,
    )
    contrib = result.all_parameters
    write_csv(
        out / "all_parameters.csv",
        ["parameter", "corner_sign", "contribution_um"],
        [[n, int(s), c * UM] for n, s, c in zip(contrib.names, contrib.signs, contrib.contribution, strict=True)],
    )
    tolerance = result.preset.all_parameters_tolerance
    pose = ", ".join(f"{v:.1f}" for v in np.degrees(contrib.pose))
    save_figure(
        plots.contributions(
            contrib.names,
            contrib.contribution * UM,
            f"All {len(contrib.names)} parameters +-{tolerance * UM:g} um at ({pose}) deg: "
            f"{contrib.exact_error * UM:.1f} um",
        ),
        out / "all_parameters.png",
        dpi,
    )
    rel = result.reliability
    write_csv(
        out / "reliability.csv",
        ["x_mm", "y_mm", "z_mm", "reliability", "ci95_low", "ci95_high"],
        np.column_stack([study.nominal * MM, rel.probability, rel.low, rel.high]).tolist(),
    )
    save_figure(
        plots.reliability_map(
            study.nominal,
            rel.probability,
            f"P(|error| <= {rel.epsilon * MM:g} mm), arm lengths uniform in "
            f"+-{rel.tolerance * UM:g} um, {rel.samples} samples per pose",
        ),
        out / "reliability.png",
        dpi,
    )
    _write_delta_compensation(result, out, dpi)
    with atomic_open(out / "workspace.npz", "wb") as handle:
        np.savez_compressed(
            handle,
            q=q,
            nominal=study.nominal,
            tolerances=np.array([lv.tolerance for lv in study.levels]),
            errors=np.array([lv.error for lv in study.levels]),
            deviated=study.levels[-1].deviated,
        )
    write_json(out / "summary.json", delta_tolerance_summary(result))


def compensation_rows(result: DeltaToleranceResult) -> list[list[object]]:
    """The rows of ``compensation_workspace.csv``: per level, before and after over the workspace."""
    q = result.study.q
    rows: list[list[object]] = []
    for comp in result.compensation.levels:
        i_before = int(np.nanargmax(comp.before))
        i_after = int(np.nanargmax(comp.after))
        rows.append(
            [
                round(comp.tolerance * UM),
                float(np.nanmax(comp.before)) * UM,
                float(np.nanmean(comp.before)) * UM,
                *np.degrees(q[i_before]),
                float(np.nanmax(comp.after)) * UM,
                float(np.nanmean(comp.after)) * UM,
                *np.degrees(q[i_after]),
                len(comp.impossible),
            ]
        )
    return rows


def _write_delta_compensation(result: DeltaToleranceResult, out: Path, dpi: int) -> None:
    from deltatol.studies import papers

    comp = result.compensation
    write_csv(
        out / "compensation_table.csv",
        COMPENSATION_TABLE_HEADER,
        [
            [
                r.tolerance_um,
                *np.degrees(r.q),
                *(r.desired * MM),
                *(r.under_tolerance * MM),
                *np.degrees(r.q_compensated),
                *np.degrees(r.compensation),
                r.residual * UM,
                *papers.TABLE1_COMPENSATION_DEG[r.tolerance_um],
                float(np.degrees(np.abs(r.q_compensated - r.q_closed_form).max())),
                *np.degrees(r.q_equivalent),
                *papers.TABLE1_ANGLES_UNDER_TOLERANCE_DEG[r.tolerance_um],
            ]
            for r in comp.table1
        ],
    )
    summary_rows = compensation_rows(result)
    write_csv(
        out / "compensation_workspace.csv",
        [
            "tolerance_um",
            "max_before_um",
            "mean_before_um",
            "theta1_max_before_deg",
            "theta2_max_before_deg",
            "theta3_max_before_deg",
            "max_after_um",
            "mean_after_um",
            "theta1_max_after_deg",
            "theta2_max_after_deg",
            "theta3_max_after_deg",
            "impossible_poses",
        ],
        summary_rows,
    )
    q = result.study.q
    write_csv(
        out / "compensation_impossible.csv",
        ["tolerance_um", "theta1_deg", "theta2_deg", "theta3_deg", "reason"],
        [[round(c.tolerance * UM), *np.degrees(q[i]), c.reasons[i]] for c in comp.levels for i in c.impossible],
    )
    save_figure(
        plots.compensation(
            [row[0] for row in summary_rows],  # type: ignore[misc]
            [row[1] for row in summary_rows],  # type: ignore[misc]
            [row[5] for row in summary_rows],  # type: ignore[misc]
        ),
        out / "compensation.png",
        dpi,
    )
