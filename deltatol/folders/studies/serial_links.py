"""The serial-links study's folder: the paper's deviation table (CSV, XLSX), rankings, figure, summary."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from deltatol.folders.studies.common import MM, UM
from deltatol.io.files import csv_number
from deltatol.io.output import FIGURE_DPI, atomic_dir, atomic_open, save_figure, write_csv, write_json, write_xlsx
from deltatol.view import plots

if TYPE_CHECKING:
    from deltatol.studies.serial_links import SerialLinksResult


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
    result: SerialLinksResult,
    out_dir: str | Path,
    xlsx: bool = True,
    progress: bool = False,
    dpi: int = FIGURE_DPI,
) -> Path:
    """The serial-links study's files in ``out_dir`` (``xlsx``: also the 720,072-row workbook; the
    figure at ``dpi`` [dots per inch]), written whole (built beside, swapped in); returns the folder."""
    with atomic_dir(out_dir, "summary.json") as out:
        _serial_links_files(result, out, xlsx, progress, dpi)
    return Path(out_dir)


def _serial_links_files(result: SerialLinksResult, out: Path, xlsx: bool, progress: bool, dpi: int) -> None:
    _write_deviations(result, out, xlsx, progress)
    _write_ranking(result, out, dpi)
    _write_all_links(result, out)
    write_json(out / "summary.json", serial_links_summary(result))


def _write_deviations(result: SerialLinksResult, out: Path, xlsx: bool, progress: bool) -> None:
    """``deviations.csv`` (and ``deviations.xlsx``): the paper's Table 3 for every row."""
    from tqdm import tqdm

    header, table = _deviation_table(result)
    _write_table(out / "deviations.csv", header, table, progress)
    n_rows = len(table)
    if xlsx:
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


def _write_ranking(result: SerialLinksResult, out: Path, dpi: int) -> None:
    """The links ranked by the deviation they cause, beside the paper's ranking, and its figure."""
    from deltatol.studies.serial_links import LINKS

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
    save_figure(
        plots.link_deviations(
            points,
            LINKS,
            per_point,
            f"{result.robot.name}: largest deviation per link at each survey point (one link at a time, "
            "others nominal)",
        ),
        out / "link_deviations.png",
        dpi,
    )


def _write_all_links(result: SerialLinksResult, out: Path) -> None:
    """Every link deviating at once (lengths, then lengths and angles), and the compensation."""
    points = result.preset.points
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


def _write_table(path: Path, header: list[str], table: np.ndarray, progress: bool) -> None:
    """The table (its first column the row number) as CSV, every value with round-trip precision
    (``io.files.csv_number``: a program reading the joints back gets the joints of the run)."""
    import csv

    from tqdm import tqdm

    with atomic_open(path, newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(header)
        for lo in tqdm(range(0, len(table), 50000), desc=path.name, unit="chunk", disable=not progress):
            chunk = table[lo : lo + 50000]
            rows: list[list[object]] = chunk.tolist()  # Python floats: csv writes their repr (round trip)
            if not np.isfinite(chunk).all():  # a NaN is an empty cell, as io.files.write_csv writes it
                rows = [[csv_number(v) for v in row] for row in rows]  # type: ignore[arg-type]
            for row in rows:
                row[0] = int(float(row[0]))  # type: ignore[arg-type]
            writer.writerows(rows)
