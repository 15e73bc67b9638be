"""Running the studies and writing their files: CSV tables, PNG figures, a JSON summary."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from . import closed_form, plots
from .output import prepare_dir, save_figure, write_csv, write_text
from .robot import Robot, load
from .studies import delta_tolerance as dt

MM, UM = 1e3, 1e6
STUDY_FORMAT_VERSION = 1  # bumped when a study's files change; ``deltatol view --study`` checks it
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
    pinocchio_checks: int = 12,
    progress: bool = True,
) -> dict[str, object]:
    """Study 1 of the Delta-tolerance paper; writes its files to ``out_dir``, returns the summary.

    ``pinocchio_checks``: poses whose compensation is cross-checked by constrained IK on the
    as-built Pinocchio model (one model per pose).
    """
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

    compensation = compensation_files(out, robot, study, pinocchio_checks)
    from .output import atomic_open

    with atomic_open(out / "workspace.npz", "wb") as handle:
        np.savez_compressed(
            handle,
            q=q,
            nominal=study.nominal,
            tolerances=np.array([lv.tolerance for lv in study.levels]),
            errors=np.array([lv.error for lv in study.levels]),
            deviated=study.levels[-1].deviated,
        )
    summary: dict[str, object] = {
        "study": "delta-tolerance",
        "format_version": STUDY_FORMAT_VERSION,
        "compensation": compensation,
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
    checks_per_link: int = 3,
    progress: bool = True,
) -> dict[str, object]:
    """Study 2 of the serial-robot paper for one arm; writes its files to ``out_dir``.

    ``checks_per_link``: as-built Pinocchio models per link that verify the swept rows (3: both
    ends and the middle of the range; 1: the lower end).
    """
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
    gap = sl.verify_sweep(robot, result, checks_per_link)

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

    # beyond the paper: everything at once, with twist and joint-offset errors and orientation;
    # compensation of each point's worst length corner
    from .studies import compensation as cp

    lengths_only = sl.all_at_once(robot, q, spec)
    comp = cp.compensate_arm(robot, q, spec.centre + lengths_only.signs * spec.half_width, spec.names)
    angles = ToleranceSpec.symmetric({n: angle_tolerance for n in sl.TWISTS + sl.OFFSETS})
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
    summary: dict[str, object] = {
        "study": "serial-links",
        "compensation": {
            "before_max_mm": float(np.nanmax(comp.before_position) * MM),
            "after_6d_position_max_m": float(np.nanmax(comp.after_position)),
            "after_6d_orientation_max_rad": float(np.nanmax(comp.after_orientation)),
            "after_position_only_max_m": float(np.nanmax(comp.after_position_only)),
            "failed_points": [j + 1 for j, r in enumerate(comp.reasons) if r],
        },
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


def compensation_files(
    out: Path, robot: Robot, study: dt.WorkspaceStudy, pinocchio_checks: int = 12
) -> dict[str, object]:
    """Table 1's compensation and the whole-workspace compensation of every level of ``study``."""
    from .studies import compensation as cp

    geom = robot.closed_form()
    rows = cp.table1_compensation(robot)
    write_csv(
        out / "compensation_table.csv",
        [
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
        ],
        [
            [
                r.tolerance_um,
                *np.degrees(r.q),
                *(r.desired * MM),
                *(r.under_tolerance * MM),
                *np.degrees(r.q_compensated),
                *np.degrees(r.compensation),
                r.residual * UM,
                *cp.PAPER_TABLE1_COMPENSATION_DEG[r.tolerance_um],
                float(np.degrees(np.abs(r.q_compensated - r.q_closed_form).max())),
                *np.degrees(r.q_equivalent),
                *cp.PAPER_TABLE1_ANGLES_DEG[r.tolerance_um],
            ]
            for r in rows
        ],
    )
    q = study.q
    summary_rows, impossible_rows, worst_after = [], [], 0.0
    seconds: list[float] = []
    largest_correction: list[float] = []
    for level in study.levels:
        comp = cp.compensate_workspace(geom, q, level, robot.lower, robot.upper)
        seconds.append(comp.seconds)
        i_before = int(np.nanargmax(comp.before))
        i_after = int(np.nanargmax(comp.after))
        worst_after = max(worst_after, float(np.nanmax(comp.after)))
        largest_correction.append(float(np.degrees(np.nanmax(np.abs(comp.q_compensated - q)))))
        summary_rows.append(
            [
                round(level.tolerance * UM),
                float(np.nanmax(comp.before)) * UM,
                float(np.nanmean(comp.before)) * UM,
                *np.degrees(q[i_before]),
                float(np.nanmax(comp.after)) * UM,
                float(np.nanmean(comp.after)) * UM,
                *np.degrees(q[i_after]),
                len(comp.impossible),
            ]
        )
        impossible_rows += [[round(level.tolerance * UM), *np.degrees(q[i]), comp.reasons[i]] for i in comp.impossible]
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
    write_csv(
        out / "compensation_impossible.csv",
        ["tolerance_um", "theta1_deg", "theta2_deg", "theta3_deg", "reason"],
        impossible_rows,
    )
    # Pinocchio cross-check: constrained IK on the as-built model at a few poses of the last
    # level (``level`` and ``comp`` are the loop's last)
    picks = [i for i in np.linspace(0, len(q) - 1, pinocchio_checks).astype(int) if not np.isnan(comp.after[i])]
    gap = 0.0
    for i in picks:
        dev = level.tolerance * level.signs[i]
        built = robot.variant(**{n: robot.parameters[n] + d for n, d in zip(dt.ARM_LENGTHS, dev, strict=True)})
        sol = built.solve_ik(study.nominal[i], q0=q[i])
        if sol.ok[0]:
            gap = max(gap, float(np.abs(sol.value[0] - comp.q_compensated[i]).max()))
    _figure(
        plots.compensation(
            [row[0] for row in summary_rows], [row[1] for row in summary_rows], [row[5] for row in summary_rows]
        ),
        out / "compensation.png",
    )
    return {
        "table1_residual_um_max": max(r.residual for r in rows) * UM,
        "table1_closed_form_vs_pinocchio_deg": max(
            float(np.degrees(np.abs(r.q_compensated - r.q_closed_form).max())) for r in rows
        ),
        "workspace_after_max_m": worst_after,
        "workspace_impossible_per_level": [row[-1] for row in summary_rows],
        "largest_correction_deg_per_level": largest_correction,
        "workspace_seconds_per_level": max(seconds),
        "workspace_pinocchio_vs_closed_form_rad": gap,
        "workspace_pinocchio_poses_checked": len(picks),
    }


def calibration_study(
    out_dir: str | Path,
    counts: tuple[int, ...] = (5, 10, 20, 50),
    noise_um: tuple[float, ...] = (0.0, 5.0, 20.0),
    tolerance: float = 50e-6,
    test_poses: int = 500,
    repeats: int = 3,
    seed: int = 0,
    progress: bool = True,
) -> dict[str, object]:
    """Simulated laser-tracker calibration of the revolute Delta: identify, then compensate."""
    from .calibration import identify
    from .studies.delta_tolerance import motor_grid

    out = prepare_dir(out_dir)
    robot = load("delta_revolute")
    names = [f"{p}_{i}" for p in ("base_radius", "platform_radius", "upper_arm", "lower_arm") for i in (1, 2, 3)]
    rng = np.random.default_rng(seed)
    true_dev = rng.uniform(-tolerance, tolerance, len(names))
    true_geom = robot.variant(
        **{n: robot.parameters[n] + d for n, d in zip(names, true_dev, strict=True)}
    ).closed_form()
    # test: desired points of random interior poses; before: nominal commands on the true robot
    grid = motor_grid(robot, 11)
    test_q = grid[rng.choice(len(grid), test_poses, replace=False)]
    desired, _ = closed_form.forward(robot.closed_form(), test_q)
    before_err = np.linalg.norm(closed_form.forward(true_geom, test_q)[0] - desired, axis=1)
    results = np.zeros((len(counts), len(noise_um)))
    rows = []
    pool = grid[rng.permutation(len(grid))]
    bar = tqdm(total=len(counts) * len(noise_um) * repeats, desc="calibration", disable=not progress)
    for a, m in enumerate(counts):
        for b, sigma in enumerate(noise_um):
            worst, mean, fit = [], [], []
            for r in range(repeats):
                q_meas = pool[r * m : (r + 1) * m] if (r + 1) * m <= len(pool) else pool[:m]
                exact, _ = closed_form.forward(true_geom, q_meas)
                measured = exact + rng.normal(0.0, sigma * 1e-6, exact.shape)
                ident = identify(robot, q_meas, measured, names)
                model = robot.variant(**ident.overrides()).closed_form()
                q_cmd, ok = closed_form.inverse(model, desired)
                after = np.linalg.norm(closed_form.forward(true_geom, q_cmd)[0] - desired, axis=1)
                worst.append(float(np.nanmax(after[ok])) * UM)
                mean.append(float(np.nanmean(after[ok])) * UM)
                fit.append(ident.rms_after * UM)
                bar.update()
            results[a, b] = float(np.mean(worst))
            rows.append(
                [
                    m,
                    sigma,
                    repeats,
                    before_err.max() * UM,
                    results[a, b],
                    float(np.mean(mean)),
                    ident.rank,
                    float(np.mean(fit)),
                ]
            )
    bar.close()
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
        plots.calibration(list(counts), list(noise_um), results, float(before_err.max() * UM)), out / "calibration.png"
    )
    summary = {
        "true_deviation_um": dict(zip(names, (true_dev * UM).tolist(), strict=True)),
        "tolerance_um": tolerance * UM,
        "test_poses": test_poses,
        "max_error_before_um": float(before_err.max() * UM),
        "rank": int(rows[-1][6]),
        "noise": "Gaussian, independent per coordinate, standard deviation noise_um",
        "max_error_after_um": "mean over the repeats of the largest error on the test poses",
        "unidentifiable": "each hip radius with the platform radius of its leg (only R_i - r_i enters)",
    }
    write_text(out / "calibration_summary.json", json.dumps(summary, indent=2))
    return summary


def default_calibration_parameters(robot: Robot) -> list[str]:
    """What ``calibrate`` identifies unless told: a Delta's (by structure) per-leg lengths, else every length
    and offset parameter that does not just follow another (angles and joint-range limits are left out)."""
    if robot.rod_platform is not None:  # a Delta-type model, by its structure
        return [n for n in robot.parameters if n[-2:] in ("_1", "_2", "_3")]
    desc = robot.description
    return [
        n for n in robot.parameters if n not in desc.derived and desc.kind(n) != "angle" and desc.role(n) != "limit"
    ]


def calibrate(
    robot: Robot | str, measurements: str | Path, out_dir: str | Path, names: list[str] | None = None
) -> dict[str, object]:
    """Identify a robot's as-built parameters from a measurement file; write them with uncertainty."""
    from .calibration import identify
    from .measurements import read_measurements
    from .units import joint_kinds

    if isinstance(robot, str):
        robot = load(robot)
    q, measured = read_measurements(measurements, robot.actuated, joint_kinds(robot.solver.prismatic))
    names = names or default_calibration_parameters(robot)
    out = prepare_dir(out_dir)
    ident = identify(robot, q, measured, names)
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
    summary = {
        "robot": robot.name,
        "poses": len(q),
        "parameters": names,
        "rank": ident.rank,
        "rms_before_um": ident.rms_before * UM,
        "rms_after_um": ident.rms_after * UM,
        "singular_values": ident.singular_values.tolist(),
        "unobservable_combinations": [dict(zip(names, v.round(6).tolist(), strict=True)) for v in ident.null_space.T],
    }
    write_text(out / "identification.json", json.dumps(summary, indent=2))
    return summary


#: the sensitivity paper's claims on the maps: the sign of each index's change from centre to edge
PAPER_TRENDS = {
    "delta_prismatic": {"manipulability": -1, "kinematic_sensitivity": -1, "weighted_sensitivity": -1},
    "delta_revolute": {"manipulability": +1, "kinematic_sensitivity": +1},
}
#: and on the design study: the sign of the kinematic sensitivity's change as each link grows
PAPER_DESIGN = {
    "delta_revolute": {"upper_arm": +1, "lower_arm": -1},
    "delta_prismatic": {"lower_arm": +1, "platform_radius": -1},
}


def sensitivity(
    out_dir: str | Path,
    robot_name: str,
    grid: int = 40,
    design_steps: int = 11,
    design_grid: int = 20,
    redesign_grid: int = 16,
    redesign_evaluations: int = 200,
    progress: bool = True,
) -> dict[str, object]:
    """Study 3 of the sensitivity paper for one Delta; writes its files to ``out_dir``.

    ``grid``: points per side of the plane's maps; ``design_steps`` lengths per link in the +-10 %
    design sweep, each on a ``design_grid`` plane grid; the redesign optimises on a
    ``redesign_grid`` plane grid with at most ``redesign_evaluations`` maps.
    """
    from .studies import sensitivity as ss

    out = prepare_dir(out_dir)
    started = time.perf_counter()
    robot = load(robot_name)
    ss.sensitivity_map(robot, n=2)  # the first call imports SALib: keep that out of the timed map
    m = ss.sensitivity_map(robot, n=grid)
    sub = np.flatnonzero(m.ok)[:: max(1, int(m.ok.sum()) // 25)]
    geom = robot.closed_form()
    pin_gap = float(np.abs(robot.jacobian(m.q[sub]) - closed_form.jacobian(geom, m.q[sub])).max()) if sub.size else 0.0
    cf_jac = closed_form.jacobian(geom, m.q[m.ok])
    paper_gap = float(np.abs(ss.paper_jacobian(geom, m.q[m.ok], m.points[m.ok]) - cf_jac).max()) if m.ok.any() else 0.0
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
            robot_name,
        ),
        out / "index_maps.png",
    )
    _figure(plots.parameter_rate_maps(m.points, grid, m.parameter_rates, robot_name), out / "tolerance_maps.png")
    trends = {idx: ss.radial_trend(m.points, m.values[idx]) for idx in ss.INDICES}
    claims = PAPER_TRENDS[robot_name]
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
    sweep = ss.design_sweep(robot, steps=design_steps, n=design_grid)
    names = [k for k in sweep if k != "factor"]
    write_csv(
        out / "design_sweep.csv",
        ["length_factor", *names],
        np.column_stack([sweep["factor"], *(sweep[k] for k in names)]).tolist(),
    )
    _figure(
        plots.design_sweep(
            sweep["factor"],
            {k: v for k, v in sweep.items() if k != "factor" and ":mean" not in k},
            f"{robot_name}: link lengths +-10 %",
        ),
        out / "design_sweep.png",
    )
    design_claims = {}
    for link, sign in PAPER_DESIGN[robot_name].items():
        curve = sweep[f"{link}:kinematic_sensitivity:mean"]
        design_claims[link] = {
            "mean_sensitivity_slope_sign": int(np.sign(curve[-1] - curve[0])),
            "paper": sign,
            "agrees": bool(np.sign(curve[-1] - curve[0]) == sign),
        }
    red = ss.redesign(robot, n=redesign_grid, max_evaluations=redesign_evaluations)
    summary: dict[str, object] = {
        "study": "sensitivity",
        "robot": robot_name,
        "grid": grid,
        "design_sweep": {"steps": design_steps, "grid": design_grid},
        "plane": {"z_mm": ss.PLANES[robot_name][0] * MM, "half_extent_mm": ss.PLANES[robot_name][1] * MM},
        "usable_points": int(m.ok.sum()),
        "unusable": {r: m.reasons.count(r) for r in set(m.reasons) if r},
        "map_seconds": m.seconds,
        "pinocchio_vs_closed_form_jacobian": pin_gap,
        "paper_forms_vs_closed_form_jacobian": paper_gap,
        "trends": trends,
        "design_claims": design_claims,
        "uncertainty_model": "each actuator uniform and independent in +-0.01 deg (revolute) or +-10 um "
        "(prismatic); Sobol total-effect indices of |J dq|, normalised by their maximum",
        "redesign": {
            "objective": "mean kinematic sensitivity over the plane, every point usable",
            "grid": redesign_grid,
            "max_evaluations": redesign_evaluations,
            "before": red.before,
            "after": red.after,
            "objective_before": red.objective_before,
            "objective_after": red.objective_after,
            "indices_before": red.indices_before,
            "indices_after": red.indices_after,
            "usable_after": red.reachable_after,
        },
        "total_seconds": time.perf_counter() - started,
    }
    write_text(out / "summary.json", json.dumps(summary, indent=2))
    return summary
