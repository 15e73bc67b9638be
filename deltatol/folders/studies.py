"""The studies' files: each study's result (a frozen dataclass of :mod:`deltatol.studies`) turned
into CSV tables, PNG figures and a JSON summary in a folder, each file written atomically.

This is the I/O edge of the studies (the study modules compute and return results; nothing
here computes beyond unit conversion and the tables' layout). Also: progress bars for the
command line, and ``calibrate``, which reads a measurement file, identifies and writes.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from deltatol.io.output import atomic_dir, atomic_open, save_figure, write_csv, write_json
from deltatol.view import plots

if TYPE_CHECKING:
    from deltatol.analysis.calibration import Identification
    from deltatol.kinematics.robot import Robot
    from deltatol.studies._progress import Bar, Update
    from deltatol.studies.calibration import CalibrationResult
    from deltatol.studies.delta_tolerance import DeltaToleranceResult
    from deltatol.studies.sensitivity import SensitivityResult
    from deltatol.studies.serial_links import SerialLinksResult

MM, UM = 1e3, 1e6
STUDY_FORMAT_VERSION = 1  # bumped when a study's files change; ``deltatol view --study`` checks it


def progress_bar(enabled: bool = True) -> Bar:
    """A study's ``bar``: tqdm bars on stderr when ``enabled``, nothing otherwise."""

    @contextlib.contextmanager
    def bar(description: str, total: int, unit: str) -> Iterator[Update]:
        from tqdm import tqdm

        with tqdm(total=total, desc=description, unit=unit, disable=not enabled) as shown:
            yield shown.update

    return bar


def _figure(fig: object, path: Path) -> None:
    save_figure(fig, path)
    plots.close(fig)  # type: ignore[arg-type]


def _dump(path: Path, data: object) -> None:
    write_json(path, data)


# --------------------------------------------------------------------------- delta tolerance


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


def write_delta_tolerance(result: DeltaToleranceResult, out_dir: str | Path) -> Path:
    """The Delta-tolerance study's files in ``out_dir``, written whole (built beside, swapped in);
    returns the folder."""
    with atomic_dir(out_dir, "summary.json") as out:
        _delta_tolerance_files(result, out)
    return Path(out_dir)


def _delta_tolerance_files(result: DeltaToleranceResult, out: Path) -> None:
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
    _figure(
        plots.workspace(study.nominal, f"Delta workspace, {result.preset.grid}^3 motor grid"), out / "workspace.png"
    )
    last = study.levels[-1]
    _figure(
        plots.desired_vs_deviated(study.nominal, last.deviated, last.error, tols_um[-1], 200.0),
        out / "desired_vs_deviated.png",
    )
    _figure(
        plots.tolerance_position_error(
            tols_um, study.nominal[:, 2] * MM, np.array([lv.error * UM for lv in study.levels])
        ),
        out / "tolerance_position_error_3d.png",
    )
    _figure(
        plots.max_error_vs_tolerance(
            tols_um,
            [lv.max_error * UM for lv in study.levels],
            [float(lv.linear[lv.worst_pose]) * UM for lv in study.levels],
        ),
        out / "max_error_vs_tolerance.png",
    )
    contrib = result.all_parameters
    write_csv(
        out / "all_parameters.csv",
        ["parameter", "corner_sign", "contribution_um"],
        [[n, int(s), c * UM] for n, s, c in zip(contrib.names, contrib.signs, contrib.contribution, strict=True)],
    )
    tolerance = result.preset.all_parameters_tolerance
    pose = ", ".join(f"{v:.1f}" for v in np.degrees(contrib.pose))
    _figure(
        plots.contributions(
            contrib.names,
            contrib.contribution * UM,
            f"All {len(contrib.names)} parameters +-{tolerance * UM:g} um at ({pose}) deg: "
            f"{contrib.exact_error * UM:.1f} um",
        ),
        out / "all_parameters.png",
    )
    rel = result.reliability
    write_csv(
        out / "reliability.csv",
        ["x_mm", "y_mm", "z_mm", "reliability", "ci95_low", "ci95_high"],
        np.column_stack([study.nominal * MM, rel.probability, rel.low, rel.high]).tolist(),
    )
    _figure(
        plots.reliability_map(
            study.nominal,
            rel.probability,
            f"P(|error| <= {rel.epsilon * MM:g} mm), arm lengths uniform in "
            f"+-{rel.tolerance * UM:g} um, {rel.samples} samples per pose",
        ),
        out / "reliability.png",
    )
    _write_delta_compensation(result, out)
    with atomic_open(out / "workspace.npz", "wb") as handle:
        np.savez_compressed(
            handle,
            q=q,
            nominal=study.nominal,
            tolerances=np.array([lv.tolerance for lv in study.levels]),
            errors=np.array([lv.error for lv in study.levels]),
            deviated=study.levels[-1].deviated,
        )
    _dump(out / "summary.json", delta_tolerance_summary(result))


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


def _write_delta_compensation(result: DeltaToleranceResult, out: Path) -> None:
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
    _figure(
        plots.compensation(
            [row[0] for row in summary_rows],  # type: ignore[misc]
            [row[1] for row in summary_rows],  # type: ignore[misc]
            [row[5] for row in summary_rows],  # type: ignore[misc]
        ),
        out / "compensation.png",
    )


# --------------------------------------------------------------------------- serial links


def serial_links_summary(result: SerialLinksResult) -> dict[str, object]:
    comp, lengths, angles = result.compensation, result.lengths, result.with_angles
    preset = result.preset
    return {
        "study": "serial-links",
        "compensation": {
            "before_max_mm": float(np.nanmax(comp.before_position) * MM),
            "after_6d_position_max_m": float(np.nanmax(comp.after_position)),
            "after_6d_orientation_max_rad": float(np.nanmax(comp.after_orientation)),
            "after_position_only_max_m": float(np.nanmax(comp.after_position_only)),
            "failed_points": [j + 1 for j, r in enumerate(comp.reasons) if r],
        },
        "robot": result.robot.name,
        "points": preset.points,
        "samples_per_link": preset.samples,
        "rows": result.sweep.n_rows,
        "seed": preset.seed,
        "tolerances_mm": {t.name: t.half_width * MM for t in result.spec.tolerances},
        "ranking": [n for n, *_ in result.ranking],
        "paper_ranking": preset.paper_ranking,
        "rows_seconds": result.rows_seconds,
        "rows_vs_pinocchio_fk_gap_m": result.sweep_gap,
        "all_lengths_worst_mm": float(lengths.exact_position.max() * MM),
        "all_lengths_linear_vs_exact_m": float(np.abs(lengths.linear_position - lengths.exact_position).max()),
        "angle_tolerance_deg": float(np.degrees(preset.angle_tolerance)),
        "all18_worst_mm": float(angles.exact_position.max() * MM),
        "all18_orientation_worst_deg": float(np.degrees(angles.exact_orientation.max())),
        "all18_linear_vs_exact_position_m": float(np.abs(angles.linear_position - angles.exact_position).max()),
        "all18_candidates_per_point": angles.candidates,
        "all18_corners": 2 ** len(angles.names),
        "total_seconds": result.seconds,
    }


def _deviation_table(result: SerialLinksResult) -> tuple[list[str], np.ndarray]:
    """The paper's Table 3 columns for every (point, link, sample) row."""
    from deltatol.studies.serial_links import LINKS

    sweep, robot = result.sweep, result.robot
    samples, q = sweep.samples, sweep.q
    nominal = np.array([robot.parameters[n] for n in LINKS])
    dev = sweep.deviations()
    values = np.broadcast_to(nominal, (*dev.shape, 6)).copy()
    for k in range(6):
        values[:, k, :, k] += dev[:, k, :]
    table = np.column_stack(
        [
            np.arange(1, sweep.n_rows + 1),
            values.reshape(-1, 6) * MM,
            np.repeat(q, 6 * samples, axis=0),
            sweep.positions().reshape(-1, 3) * MM,
            sweep.deviation_norms().reshape(-1) * MM,
        ]
    )
    header = [
        "No.",
        *(f"{n}_mm" for n in LINKS),
        *(f"q{i}_rad" for i in range(1, 7)),
        "Px_mm",
        "Py_mm",
        "Pz_mm",
        "Deviation_mm",
    ]
    return header, table


def write_serial_links(
    result: SerialLinksResult, out_dir: str | Path, xlsx: bool = True, progress: bool = False
) -> Path:
    """The serial-links study's files in ``out_dir`` (``xlsx``: also the 720,072-row workbook),
    written whole (built beside, swapped in); returns the folder."""
    with atomic_dir(out_dir, "summary.json") as out:
        _serial_links_files(result, out, xlsx, progress)
    return Path(out_dir)


def _serial_links_files(result: SerialLinksResult, out: Path, xlsx: bool, progress: bool) -> None:
    from tqdm import tqdm

    from deltatol.studies.serial_links import LINKS

    header, table = _deviation_table(result)
    _write_table(out / "deviations.csv", header, table, progress)
    n_rows = len(table)
    if xlsx:
        from deltatol.io.output import write_xlsx

        bar = tqdm(total=n_rows, desc="deviations.xlsx", unit="row", disable=not progress, mininterval=1.0)

        def rows_iter() -> Iterator[list[object]]:
            for lo in range(0, n_rows, 20000):
                chunk = table[lo : lo + 20000]
                for row in chunk.tolist():
                    row[0] = int(row[0])
                    yield row
                bar.update(len(chunk))

        write_xlsx(out / "deviations.xlsx", "deviations", header, rows_iter())
        bar.close()
    ranked = result.ranking
    write_csv(
        out / "link_ranking.csv",
        ["link", "tolerance_mm", "max_deviation_mm", "rank"],
        [[n, t * MM, d * MM, r] for n, t, d, r in ranked],
    )
    paper_rank = result.preset.paper_ranking
    table2 = result.preset.paper_table2_mm
    ours = {n: (r, t) for n, t, _, r in ranked}
    write_csv(
        out / "ranking_comparison.csv",
        ["link", "tolerance_mm", "paper_table2_mm", "rank", "paper_rank", "agrees"],
        [
            [n, ours[n][1] * MM, table2[n], ours[n][0], paper_rank.index(n) + 1, ours[n][0] == paper_rank.index(n) + 1]
            for n in LINKS
        ],
    )
    points = result.preset.points
    per_point = result.sweep.deviation_norms().max(axis=2) * MM  # (P, 6)
    _figure(
        plots.link_deviations(
            points,
            LINKS,
            per_point,
            f"{result.robot.name}: largest deviation per link at each survey point (one link at a time, "
            "others nominal)",
        ),
        out / "link_deviations.png",
    )
    q = result.sweep.q
    lengths, angles, comp = result.lengths, result.with_angles, result.compensation
    write_csv(
        out / "all_links.csv",
        [
            "point",
            *(f"q{i}_rad" for i in range(1, 7)),
            "lengths_worst_mm",
            "lengths_worst_exact_mm",
            "all18_worst_mm",
            "all18_worst_exact_mm",
            "all18_orientation_deg",
            "all18_orientation_exact_deg",
        ],
        [
            [
                j + 1,
                *q[j],
                lengths.linear_position[j] * MM,
                lengths.exact_position[j] * MM,
                angles.linear_position[j] * MM,
                angles.exact_position[j] * MM,
                np.degrees(angles.linear_orientation[j]),
                np.degrees(angles.exact_orientation[j]),
            ]
            for j in range(points)
        ],
    )
    write_csv(
        out / "compensation.csv",
        [
            "point",
            "before_mm",
            "after_6d_position_nm",
            "after_6d_orientation_urad",
            "after_position_only_nm",
            *(f"dq{i}_comp_deg" for i in range(1, 7)),
            "reason",
        ],
        [
            [
                j + 1,
                comp.before_position[j] * MM,
                comp.after_position[j] * 1e9,
                comp.after_orientation[j] * UM,
                comp.after_position_only[j] * 1e9,
                *np.degrees(comp.q_compensated[j] - q[j]),
                comp.reasons[j],
            ]
            for j in range(points)
        ],
    )
    _dump(out / "summary.json", serial_links_summary(result))


def _write_table(path: Path, header: list[str], table: np.ndarray, progress: bool) -> None:
    from tqdm import tqdm

    fmt = ["%d", *["%.6f"] * 6, *["%.4f"] * 6, *["%.6f"] * 3, "%.6f"]
    with atomic_open(path, newline="") as handle:
        handle.write(",".join(header) + "\n")
        for lo in tqdm(range(0, len(table), 50000), desc=path.name, unit="chunk", disable=not progress):
            np.savetxt(handle, table[lo : lo + 50000], fmt=fmt, delimiter=",")


# --------------------------------------------------------------------------- sensitivity


def sensitivity_summary(result: SensitivityResult) -> dict[str, object]:
    """The study's ``summary.json``: a figure the study could not compute (a slope or a gap over
    too few usable points of a small grid: NaN) is written as ``null`` (:func:`output.write_json`)."""
    from deltatol.studies import papers

    m, preset, red, claims = result.map, result.preset, result.redesign, result.claims
    return {
        "study": "sensitivity",
        "robot": result.robot.name,
        "grid": preset.grid,
        "design_sweep": {"steps": preset.design_steps, "grid": preset.design_grid},
        "plane": {"z_mm": preset.z * MM, "half_extent_mm": preset.half * MM},
        "usable_points": int(m.ok.sum()),
        "unusable": {r: m.reasons.count(r) for r in set(m.reasons) if r},
        "map_seconds": m.seconds,
        "pinocchio_vs_closed_form_jacobian": result.pinocchio_gap,
        "paper_forms_vs_closed_form_jacobian": result.paper_gap,
        "paper_inverse_forms_vs_closed_form_inverse_jacobian": result.paper_inverse_gap,
        "trends": result.trends,
        "design_claims": {
            link: {"mean_sensitivity_slope_sign": found, "paper": sign, "agrees": agrees}
            for link, (found, sign, agrees) in result.design_claims().items()
        },
        "uncertainty_model": "forward: each actuator uniform and independent in +-0.01 deg (revolute) or +-10 um "
        "(prismatic); inverse: each platform coordinate uniform and independent in "
        f"+-{preset.platform_uncertainty * UM:g} um; Sobol total-effect indices of |J dx|, normalised by their "
        "maximum",
        "directions_and_heights": {
            "directions": {
                "forward": "joint rates -> platform velocity, dp/dq",
                "inverse": "platform velocity -> joint rates, dq/dp (the paper's revolute J = J_q^-1 K)",
            },
            "paper_direction": claims.paper_direction,
            "paper_direction_source": "002, p. 227 after eq. (10) (prismatic) and p. 228 after eq. (17) (revolute)",
            "heights_mm": [z * MM for z in claims.heights],
            "usable_fraction": claims.usable.tolist(),
            "claims": claim_records(result),
            "all_claims_hold_for": [
                {"direction": d, "z_mm": z * MM}
                for d in claims.directions
                for z in claims.heights
                if claims.all_hold(d, float(z))
            ],
        },
        "design_span": preset.design_span,
        "paper_design_span": papers.DESIGN_SPAN,
        "redesign": {
            "objective": "mean kinematic sensitivity over the plane, every point usable",
            "grid": preset.redesign_grid,
            "max_evaluations": preset.redesign_evaluations,
            "before": red.before,
            "after": red.after,
            "objective_before": red.objective_before,
            "objective_after": red.objective_after,
            "indices_before": red.indices_before,
            "indices_after": red.indices_after,
            "usable_after": red.reachable_after,
        },
        "total_seconds": result.seconds,
    }


def claim_records(result: SensitivityResult) -> list[dict[str, object]]:
    """One record per claim: the value and whether it holds for every direction and height."""
    claims = result.claims
    out: list[dict[str, object]] = []
    for c, claim in enumerate(claims.claims):
        cells = []
        for d, direction in enumerate(claims.directions):
            for h, z in enumerate(claims.heights):
                cells.append(
                    {
                        "direction": direction,
                        "z_mm": float(z * MM),
                        "value": float(claims.values[c, d, h]),
                        "holds": bool(claims.holds[c, d, h]),
                    }
                )
        out.append(
            {
                "claim": claim,
                "kind": claims.kinds[c],
                "subject": claims.subjects[c],
                "value": "Spearman correlation with the distance from the centre"
                if claims.kinds[c] == "trend"
                else "relative change of the mean kinematic sensitivity over the +-10 % sweep",
                "cells": cells,
            }
        )
    return out


CLAIMS_HEADER = [
    "claim",
    "kind",
    "subject",
    "paper_sign",
    "direction",
    "paper_direction",
    "z_mm",
    "usable_fraction",
    "value",
    "holds",
]


def claim_rows(result: SensitivityResult) -> list[list[object]]:
    """The rows of ``claims_by_direction_height.csv``."""
    claims = result.claims
    rows: list[list[object]] = []
    for c, claim in enumerate(claims.claims):
        for d, direction in enumerate(claims.directions):
            for h, z in enumerate(claims.heights):
                rows.append(
                    [
                        claim,
                        claims.kinds[c],
                        claims.subjects[c],
                        int(claims.expected[c]),
                        direction,
                        direction == claims.paper_direction,
                        round(float(z) * MM, 6),
                        float(claims.usable[h]),
                        float(claims.values[c, d, h]),
                        bool(claims.holds[c, d, h]),
                    ]
                )
    return rows


def write_sensitivity(result: SensitivityResult, out_dir: str | Path) -> Path:
    """The sensitivity study's files in ``out_dir``, written whole (built beside, swapped in);
    returns the folder."""
    with atomic_dir(out_dir, "summary.json") as out:
        _sensitivity_files(result, out)
    return Path(out_dir)


def _sensitivity_files(result: SensitivityResult, out: Path) -> None:
    from deltatol.studies import papers
    from deltatol.studies import sensitivity as ss

    m, name, grid = result.map, result.robot.name, result.preset.grid
    header = ["x_mm", "y_mm", "z_mm"]
    cols = [m.points * MM]
    for idx in ss.INDICES:
        header += [idx, f"{idx}_normalised"]
        cols += [m.values[idx][:, None], m.normalised(idx)[:, None]]
    header += [f"weight_{i + 1}" for i in range(3)] + [f"rate_{k}" for k in m.parameter_rates]
    cols += [m.weights, np.column_stack(list(m.parameter_rates.values()))]
    table = np.column_stack(cols).tolist()
    write_csv(
        out / "sensitivity_map.csv",
        [*header, "status"],
        [[*row, reason or "ok"] for row, reason in zip(table, m.reasons, strict=True)],
    )
    _figure(
        plots.index_maps(
            m.points,
            grid,
            {
                "manipulability sqrt(det(J J^T))": m.normalised("manipulability"),
                "kinematic sensitivity": m.normalised("kinematic_sensitivity"),
                "weighted kinematic sensitivity": m.normalised("weighted_sensitivity"),
            },
            name,
        ),
        out / "index_maps.png",
    )
    _figure(plots.parameter_rate_maps(m.points, grid, m.parameter_rates, name), out / "tolerance_maps.png")
    trends, claims = result.trends, papers.TRENDS[result.kind]
    write_csv(
        out / "paper_claims.csv",
        ["index", "centre_to_edge_trend_spearman", "paper_claim", "agrees"],
        [
            [
                idx,
                trends[idx],
                {1: "grows to the edges", -1: "falls to the edges"}.get(claims.get(idx, 0), "-"),
                (np.sign(trends[idx]) == claims[idx]) if idx in claims else "-",
            ]
            for idx in ss.INDICES
        ],
    )
    sweep = result.sweep
    names, curves = [], []
    for link in sweep.links:
        for idx in ss.INDICES:
            names += [f"{link}:{idx}", f"{link}:{idx}:mean"]
            curves += [sweep.curve(link, idx, "std"), sweep.curve(link, idx, "mean")]
    write_csv(
        out / "design_sweep.csv",
        ["length_factor", *names],
        np.column_stack([sweep.factors, *curves]).tolist(),
    )
    _figure(
        plots.design_sweep(
            sweep.factors,
            {f"{link}:{idx}": sweep.curve(link, idx) for link in sweep.links for idx in ss.INDICES},
            f"{name}: link lengths +-{result.preset.design_span * 100:g} %",
        ),
        out / "design_sweep.png",
    )
    write_csv(out / "claims_by_direction_height.csv", CLAIMS_HEADER, claim_rows(result))
    _dump(out / "claims_by_direction_height.json", claim_records(result))
    write_csv(out / "maps_by_direction_height.csv", *_plane_table(result))
    table_claims = result.claims
    _figure(plots.claims_matrix(table_claims, name, ("forward", result.preset.z)), out / "claims.png")
    for idx in ss.MAPPED:
        _figure(
            plots.direction_height_maps(result.planes, table_claims, idx, grid, name, index_units(result, idx)),
            out / f"maps_{idx}.png",
        )
    _dump(out / "summary.json", sensitivity_summary(result))


def index_units(result: SensitivityResult, index: str) -> dict[str, str]:
    """direction -> the unit of ``index`` (forward: tool motion per actuator unit, inverse: its inverse)."""
    if index == "dexterity":
        return {"forward": "", "inverse": ""}
    joint = "m" if all(result.robot.solver.prismatic) else "rad"
    power = "^3" if index.startswith("manipulability") else ""
    if index == "manipulability_det":
        power = "^6"
    if joint == "m":
        return {"forward": "(m/m)" + power, "inverse": "(m/m)" + power}
    return {"forward": f"(m/rad){power}", "inverse": f"(rad/m){power}"}


def _plane_table(result: SensitivityResult) -> tuple[list[str], list[list[object]]]:
    from deltatol.studies import sensitivity as ss

    header = ["direction", "x_mm", "y_mm", "z_mm", *ss.INDICES, "status"]
    rows: list[list[object]] = []
    for (direction, _), m in result.planes.items():
        values = np.column_stack([m.points * MM, *(m.values[i] for i in ss.INDICES)]).tolist()
        rows += [[direction, *v, r or "ok"] for v, r in zip(values, m.reasons, strict=True)]
    return header, rows


# --------------------------------------------------------------------------- calibration


def write_calibration(result: CalibrationResult, out_dir: str | Path) -> Path:
    """The calibration experiment's files in ``out_dir``, written whole; returns the folder."""
    with atomic_dir(out_dir, "calibration_summary.json") as out:
        _calibration_files(result, out)
    return Path(out_dir)


def _calibration_files(result: CalibrationResult, out: Path) -> None:
    preset = result.preset
    before_um = float(result.before.max() * UM)
    rows = [
        [
            m,
            sigma,
            preset.repeats,
            before_um,
            float(result.max_after[a, b] * UM),
            float(result.mean_after[a, b] * UM),
            int(result.rank[a, b]),
            float(result.fit_rms[a, b] * UM),
        ]
        for a, m in enumerate(preset.counts)
        for b, sigma in enumerate(preset.noise_um)
    ]
    write_csv(
        out / "calibration.csv",
        [
            "measured_poses",
            "noise_um",
            "repeats",
            "max_error_before_um",
            "max_error_after_um",
            "mean_error_after_um",
            "rank",
            "fit_rms_um",
        ],
        rows,
    )
    _figure(
        plots.calibration(list(preset.counts), list(preset.noise_um), result.max_after * UM, before_um),
        out / "calibration.png",
    )
    _dump(out / "calibration_summary.json", calibration_summary(result))


def calibration_summary(result: CalibrationResult) -> dict[str, object]:
    preset = result.preset
    return {
        "true_deviation_um": dict(zip(preset.names, (result.true_deviation * UM).tolist(), strict=True)),
        "tolerance_um": preset.tolerance * UM,
        "test_poses": preset.test_poses,
        "max_error_before_um": float(result.before.max() * UM),
        "rank": int(result.rank[-1, -1]),
        "noise": "Gaussian, independent per coordinate, standard deviation noise_um",
        "max_error_after_um": "mean over the repeats of the largest error on the test poses",
        "unidentifiable": "each hip radius with the platform radius of its leg (only R_i - r_i enters)",
    }


def calibrate(
    robot: Robot, measurements: str | Path, out_dir: str | Path, names: Sequence[str] | None = None
) -> tuple[Identification, int]:
    """Identify a robot's as-built parameters from a measurement file; write them with uncertainty
    (``identified_parameters.csv``, ``identification.json``) in ``out_dir``. Returns the
    identification and the number of measured poses."""
    from deltatol.analysis.calibration import default_parameters, identify
    from deltatol.io.measurements import read_measurements
    from deltatol.units import joint_kinds

    q, measured = read_measurements(measurements, robot.actuated, joint_kinds(robot.solver.prismatic))
    chosen = list(names) if names else default_parameters(robot)
    ident = identify(robot, q, measured, chosen)
    write_identification(ident, robot, len(q), out_dir)
    return ident, len(q)


def write_identification(ident: Identification, robot: Robot, poses: int, out_dir: str | Path) -> Path:
    """``identified_parameters.csv`` and ``identification.json`` of an identification, in
    ``out_dir`` written whole; returns the folder."""
    with atomic_dir(out_dir, "identification.json") as out:
        _identification_files(ident, robot, poses, out)
    return Path(out_dir)


def _identification_files(ident: Identification, robot: Robot, poses: int, out: Path) -> None:
    names = ident.names
    write_csv(
        out / "identified_parameters.csv",
        ["parameter", "nominal_m", "identified_m", "deviation_um", "std_um", "identifiable"],
        [
            [
                n,
                ident.nominal[i],
                ident.identified[i],
                (ident.identified[i] - ident.nominal[i]) * UM,
                ident.std[i] * UM,
                bool(ident.identifiable[i]),
            ]
            for i, n in enumerate(names)
        ],
    )
    _dump(
        out / "identification.json",
        {
            "robot": robot.name,
            "poses": poses,
            "parameters": names,
            "rank": ident.rank,
            "rms_before_um": ident.rms_before * UM,
            "rms_after_um": ident.rms_after * UM,
            "singular_values": ident.singular_values.tolist(),
            "unobservable_combinations": [
                dict(zip(names, v.round(6).tolist(), strict=True)) for v in ident.null_space.T
            ],
        },
    )
