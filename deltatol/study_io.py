"""Running the studies and writing their files: CSV tables, PNG figures, a JSON summary."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from . import plots
from .output import prepare_dir, save_figure, write_csv, write_text
from .robot import load
from .studies import delta_tolerance as dt

MM, UM = 1e3, 1e6
ALL_DELTA_PARAMETERS = [
    *(f"base_radius_{i}" for i in (1, 2, 3)),
    *(f"platform_radius_{i}" for i in (1, 2, 3)),
    *(f"upper_arm_{i}" for i in (1, 2, 3)),
    *(f"lower_arm_{i}{s}" for i in (1, 2, 3) for s in "ab"),
]


def _figure(fig: object, path: Path) -> None:
    save_figure(fig, path)
    plots.close(fig)  # type: ignore[arg-type]


def delta_tolerance(
    out_dir: str | Path,
    grid: int = 31,
    all_parameters_grid: int = 9,
    all_parameters_tolerance: float = 50e-6,
    reliability_tolerance: float = 50e-6,
    reliability_epsilon: float = 0.2e-3,
    reliability_samples: int = 2000,
    progress: bool = True,
) -> dict[str, object]:
    """Study 1 of the Delta-tolerance paper; writes its files to ``out_dir``, returns the summary."""
    out = prepare_dir(out_dir)
    started = time.perf_counter()
    robot = load("delta_revolute")
    geom = robot.closed_form()
    q = dt.motor_grid(robot, grid)
    with tqdm(total=len(q), desc="worst case over the workspace", unit="pose", disable=not progress) as bar:
        study = dt.worst_over_workspace(geom, q, progress=bar.update)
    gaps = dt.verify(study, geom)
    # cross-check of the closed form against the Pinocchio closed-loop solver on a subset
    sub = np.arange(0, len(q), max(1, len(q) // 300))
    pin_points = robot.fk(q[sub])
    pin_gap = float(np.abs(pin_points - study.nominal[sub]).max())

    rows = []
    for level in study.levels:
        i = level.worst_pose
        rows.append([round(level.tolerance * UM), level.max_error * UM, *np.degrees(q[i])])
    write_csv(
        out / "max_error_vs_tolerance.csv",
        ["tolerance_um", "max_error_um", "theta1_deg", "theta2_deg", "theta3_deg"],
        rows,
    )

    table = dt.table1(geom)
    write_csv(
        out / "table1_check.csv",
        [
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
            *(f"sign_{n}" for n in dt.ARM_LENGTHS),
        ],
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
            for r in table
        ],
    )

    tols_um = [round(lv.tolerance * UM, 6) for lv in study.levels]
    _figure(plots.workspace(study.nominal, "Delta workspace, 31^3 motor grid"), out / "workspace.png")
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

    # beyond the paper: every geometric parameter at once, rods one by one (platform tilt)
    q_coarse = dt.motor_grid(robot, all_parameters_grid)
    with tqdm(total=len(q_coarse), desc="all parameters (Pinocchio)", unit="pose", disable=not progress) as bar:
        contrib, _ = dt.all_parameters(
            robot, q_coarse, ALL_DELTA_PARAMETERS, all_parameters_tolerance, progress=bar.update
        )
    write_csv(
        out / "all_parameters.csv",
        ["parameter", "corner_sign", "contribution_um"],
        [[n, int(s), c * UM] for n, s, c in zip(contrib.names, contrib.signs, contrib.contribution, strict=True)],
    )
    _figure(
        plots.contributions(
            contrib.names,
            contrib.contribution * UM,
            f"All 15 parameters +-{all_parameters_tolerance * UM:g} um at "
            f"{np.round(np.degrees(contrib.pose), 1)} deg: "
            f"{contrib.exact_error * UM:.1f} um",
        ),
        out / "all_parameters.png",
    )

    rel = dt.reliability(geom, q, dt.ARM_LENGTHS, reliability_tolerance, reliability_epsilon, reliability_samples)
    write_csv(
        out / "reliability.csv",
        ["x_mm", "y_mm", "z_mm", "reliability", "ci95_low", "ci95_high"],
        np.column_stack([study.nominal * MM, rel.probability, rel.low, rel.high]).tolist(),
    )
    _figure(
        plots.reliability_map(
            study.nominal,
            rel.probability,
            f"P(|error| <= {reliability_epsilon * MM:g} mm), arm lengths uniform in "
            f"+-{reliability_tolerance * UM:g} um, {reliability_samples} samples per pose",
        ),
        out / "reliability.png",
    )

    summary: dict[str, object] = {
        "study": "delta-tolerance",
        "robot": "delta_revolute",
        "poses": len(q),
        "grid_per_motor": grid,
        "tolerances_um": tols_um,
        "parameters": dt.ARM_LENGTHS,
        "max_error_um": [lv.max_error * UM for lv in study.levels],
        "worst_pose_deg": [np.degrees(q[lv.worst_pose]).tolist() for lv in study.levels],
        "poses_not_assembling": {
            str(round(lv.tolerance * UM)): {
                "count": len(lv.failed),
                "motor_angles_deg": np.degrees(q[lv.failed]).tolist(),
            }
            for lv in study.levels
        },
        "worst_case_seconds": study.seconds,
        "verification": {**gaps, "closed_form_vs_pinocchio_m": pin_gap, "pinocchio_poses_checked": len(sub)},
        "table1_max_difference_mm": max(r.difference_mm for r in table),
        "all_parameters": {
            "tolerance_um": all_parameters_tolerance * UM,
            "grid_per_motor": all_parameters_grid,
            "worst_pose_deg": np.degrees(contrib.pose).tolist(),
            "linear_error_um": contrib.linear_error * UM,
            "exact_error_um": contrib.exact_error * UM,
            "platform_tilt_urad": contrib.tilt * UM,
        },
        "reliability": {
            "tolerance_um": reliability_tolerance * UM,
            "epsilon_mm": reliability_epsilon * MM,
            "samples_per_pose": reliability_samples,
            "distribution": "uniform",
            "min": float(rel.probability.min()),
            "mean": float(rel.probability.mean()),
            "worst_pose_ci95": [float(rel.low.min()), float(rel.high[np.argmin(rel.probability)])],
            "first_order_gap_m": rel.linear_vs_exact,
        },
        "total_seconds": time.perf_counter() - started,
    }
    write_text(out / "summary.json", json.dumps(summary, indent=2))
    return summary


def serial_links(
    out_dir: str | Path,
    robot_name: str,
    points: int = 12,
    samples: int = 10001,
    seed: int = 0,
    angle_tolerance: float = np.radians(0.01),
    xlsx: bool = True,
    progress: bool = True,
) -> dict[str, object]:
    """Study 2 of the serial-robot paper for one arm; writes its files to ``out_dir``."""
    from .studies import serial_links as sl
    from .tolerance import ToleranceSpec

    out = prepare_dir(out_dir)
    started = time.perf_counter()
    robot = load(robot_name)
    if robot_name not in sl.REFERENCE_TOLERANCE:
        raise ValueError(robot_name)
    spec = ToleranceSpec.proportional(robot.parameters, "d1", sl.REFERENCE_TOLERANCE[robot_name], sl.LINKS)
    q = sl.survey_points(robot, points, seed)
    result = sl.sweep(robot, q, spec, samples)
    rows_started = time.perf_counter()
    positions = result.positions()
    norms = result.deviation_norms()
    rows_seconds = time.perf_counter() - rows_started + result.seconds
    gap = sl.verify_sweep(robot, result)

    # the table: (point, link, sample) rows with the paper's Table 3 columns
    n_rows = result.n_rows
    nominal = np.array([robot.parameters[n] for n in sl.LINKS])
    dev = result.deviations()
    values = np.broadcast_to(nominal, (*dev.shape, 6)).copy()
    for k in range(6):
        values[:, k, :, k] += dev[:, k, :]
    table = np.column_stack(
        [
            np.arange(1, n_rows + 1),
            values.reshape(-1, 6) * MM,
            np.repeat(q, 6 * samples, axis=0),
            positions.reshape(-1, 3) * MM,
            norms.reshape(-1) * MM,
        ]
    )
    header = [
        "No.",
        *(f"{n}_mm" for n in sl.LINKS),
        *(f"q{i}_rad" for i in range(1, 7)),
        "Px_mm",
        "Py_mm",
        "Pz_mm",
        "Deviation_mm",
    ]
    _write_table(out / "deviations.csv", header, table, progress)
    if xlsx:
        from .output import write_xlsx

        bar = tqdm(total=n_rows, desc="deviations.xlsx", unit="row", disable=not progress, mininterval=1.0)

        def rows_iter():  # type: ignore[no-untyped-def]
            for lo in range(0, n_rows, 20000):
                chunk = table[lo : lo + 20000]
                for row in chunk.tolist():
                    row[0] = int(row[0])
                    yield row
                bar.update(len(chunk))

        write_xlsx(out / "deviations.xlsx", "deviations", header, rows_iter())
        bar.close()

    ranked = sl.ranking(result)
    write_csv(
        out / "link_ranking.csv",
        ["link", "tolerance_mm", "max_deviation_mm", "rank"],
        [[n, t * MM, d * MM, r] for n, t, d, r in ranked],
    )
    paper_rank = sl.PAPER_RANKING[robot_name]
    table2 = sl.PAPER_TABLE2_MM[robot_name]
    ours = {n: (r, t) for n, t, _, r in ranked}
    write_csv(
        out / "ranking_comparison.csv",
        ["link", "tolerance_mm", "paper_table2_mm", "rank", "paper_rank", "agrees"],
        [
            [n, ours[n][1] * MM, table2[n], ours[n][0], paper_rank.index(n) + 1, ours[n][0] == paper_rank.index(n) + 1]
            for n in sl.LINKS
        ],
    )
    per_point = norms.max(axis=2) * MM  # (P, 6)
    _figure(
        plots.link_deviations(
            points,
            sl.LINKS,
            per_point,
            f"{robot_name}: largest deviation per link at each survey point (one link at a time, others nominal)",
        ),
        out / "link_deviations.png",
    )

    # beyond the paper: everything at once, with twist and joint-offset errors and orientation
    angles = ToleranceSpec.symmetric({n: angle_tolerance for n in sl.TWISTS + sl.OFFSETS})
    lengths_only = sl.all_at_once(robot, q, spec)
    with_angles = sl.all_at_once(robot, q, ToleranceSpec(spec.tolerances + angles.tolerances))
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
                lengths_only.linear_position[j] * MM,
                lengths_only.exact_position[j] * MM,
                with_angles.linear_position[j] * MM,
                with_angles.exact_position[j] * MM,
                np.degrees(with_angles.linear_orientation[j]),
                np.degrees(with_angles.exact_orientation[j]),
            ]
            for j in range(points)
        ],
    )
    summary: dict[str, object] = {
        "study": "serial-links",
        "robot": robot_name,
        "points": points,
        "samples_per_link": samples,
        "rows": n_rows,
        "seed": seed,
        "tolerances_mm": {t.name: t.half_width * MM for t in spec.tolerances},
        "ranking": [n for n, *_ in ranked],
        "paper_ranking": paper_rank,
        "rows_seconds": rows_seconds,
        "rows_vs_pinocchio_fk_gap_m": gap,
        "all_lengths_worst_mm": float(lengths_only.exact_position.max() * MM),
        "all_lengths_linear_vs_exact_m": float(
            np.abs(lengths_only.linear_position - lengths_only.exact_position).max()
        ),
        "angle_tolerance_deg": float(np.degrees(angle_tolerance)),
        "all18_worst_mm": float(with_angles.exact_position.max() * MM),
        "all18_orientation_worst_deg": float(np.degrees(with_angles.exact_orientation.max())),
        "all18_linear_vs_exact_position_m": float(
            np.abs(with_angles.linear_position - with_angles.exact_position).max()
        ),
        "all18_candidates_per_point": with_angles.candidates,
        "all18_corners": 2 ** len(with_angles.names),
        "total_seconds": time.perf_counter() - started,
    }
    write_text(out / "summary.json", json.dumps(summary, indent=2))
    return summary


def _largest_gap(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max())


def _write_table(path: Path, header: list[str], table: np.ndarray, progress: bool) -> None:
    from .output import atomic_open

    fmt = ["%d", *["%.6f"] * 6, *["%.4f"] * 6, *["%.6f"] * 3, "%.6f"]
    with atomic_open(path, newline="") as handle:
        handle.write(",".join(header) + "\n")
        for lo in tqdm(range(0, len(table), 50000), desc=path.name, unit="chunk", disable=not progress):
            np.savetxt(handle, table[lo : lo + 50000], fmt=fmt, delimiter=",")
