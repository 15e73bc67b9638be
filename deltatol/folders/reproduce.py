"""``deltatol reproduce``: the three papers' studies, their meshcat scenes, and one report.

Every study runs from its preset (:mod:`deltatol.studies`) and is written by
:mod:`deltatol.folders.studies`; the report reads the results (not the CSVs just written) and puts
each table beside its figure, numbers with their units, in ``index.html`` and ``report.md``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from deltatol._format import fixed, length
from deltatol.folders import runner
from deltatol.folders import studies as study_files
from deltatol.folders.report_pages import Section, html_page, markdown_page
from deltatol.io.output import (
    FIGURE_DPI,
    check_file,
    clean_leftovers,
    lock_dir,
    open_dir,
    remove_file,
    write_json,
    write_text,
)
from deltatol.kinematics.robot import load
from deltatol.studies import calibration, papers
from deltatol.studies import delta_tolerance as dt
from deltatol.studies import sensitivity as ss
from deltatol.studies import serial_links as sl

UM, MM = 1e6, 1e3


def table3_rows() -> list[list[object]]:
    """The serial-robot paper's Table 3, first ten rows, recomputed: No., paper d1, d1, paper Pz,
    Pz, paper deviation, deviation [mm] and the Pz difference [mm]."""
    robot = load("abb_irb2600")
    d1_nominal = papers.SERIAL_TABLE1_MM["abb_irb2600"]["d1"] * 1e-3
    first = papers.TABLE3_ROWS_MM[0][0] * 1e-3
    tolerance = d1_nominal - first  # the sweep starts at the lower end, in 10,000 steps of its range
    step = 2 * tolerance / (papers.SERIAL_SAMPLES - 1)
    rows: list[list[object]] = []
    for k, (d1_paper, pz_paper, dev_paper) in enumerate(papers.TABLE3_ROWS_MM):
        d1 = first + k * step
        p = robot.variant(d1=d1).fk(list(papers.TABLE3_Q_RAD), check_limits=False) * 1e3
        dev = abs(d1 - d1_nominal) * 1e3
        rows.append(
            [
                k + 1,
                d1_paper,
                round(d1 * 1e3, 6),
                pz_paper,
                round(float(p[2]), 6),
                dev_paper,
                round(dev, 6),
                round(float(p[2]) - pz_paper, 6),
            ]
        )
    return rows


#: ``reproduce --quick``: every study small (a smoke run of the whole pipeline, not the papers' numbers)
QUICK: dict[str, dict[str, Any]] = {
    "delta": {"grid": 5, "all_parameters_grid": 2, "reliability_samples": 100, "pinocchio_checks": 2},
    "serial": {"points": 2, "samples": 11, "checks_per_link": 1},
    "sensitivity": {
        "grid": 8,
        "base_samples": 256,
        "design_steps": 2,
        "design_grid": 6,
        "redesign_grid": 6,
        "redesign_evaluations": 10,
    },
    "calibration": {"counts": (10,), "noise_um": (5.0,), "repeats": 1, "test_poses": 50},
}
QUICK_DPI = 60  # the figures of a quick report [dots per inch]
SERIAL = ("abb_irb2600", "kuka_kr6")
DELTAS = ("delta_revolute", "delta_prismatic")


def reproduce(out_dir: str | Path = "results", xlsx: bool = True, progress: bool = True, quick: bool = False) -> Path:
    """Run every study into ``out_dir`` and write ``index.html`` and ``report.md``; returns the index path.

    ``quick`` shrinks every grid (a smoke run of the whole pipeline, not the papers' numbers) and
    saves the figures at a coarser resolution. ``out_dir`` must be new, empty or a folder deltatol
    made (:func:`deltatol.io.output.open_dir`); the report's files in it must be deltatol's.
    """
    with lock_dir(out_dir) as out:
        open_dir(out)
        clean_leftovers(out)  # what killed runs left inside: half-built study folders, temporary files
        for name in REPORT_FILES:  # refused before the studies run, not after
            check_file(out / name)
        return _reproduce(out, xlsx, progress, quick)


#: the report's own files; ``index.html`` is written last and marks a complete report
REPORT_FILES = ("scene_delta_workspace.html", "scene_abb_irb2600.html", "report.md", "timings.json", "index.html")


def _reproduce(out: Path, xlsx: bool, progress: bool, quick: bool) -> Path:
    """Each study folder is written whole (or left as it was); the report's files come last. The
    previous report goes when the first study folder is replaced, so that an index never
    describes study folders from another run."""
    small: dict[str, dict[str, Any]] = QUICK if quick else {k: {} for k in QUICK}
    dpi = QUICK_DPI if quick else FIGURE_DPI
    timings: dict[str, float] = {}

    def run(name: str, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        if progress:
            print(f"[deltatol reproduce] {name} ...", flush=True)
        result = fn(*args, **kwargs)
        timings[name] = time.perf_counter() - start
        return result

    def retire_report() -> None:
        for name in reversed(REPORT_FILES):  # the index first
            remove_file(out / name)

    def study(name: str, robot: str | None, folder: str) -> Any:
        key = {"delta-tolerance": "delta", "serial-links": "serial"}.get(name, name)
        chosen = runner.preset(name, robot, **small[key])
        return runner.run_study(name, chosen, out / folder, progress, xlsx, before_write=retire_report, dpi=dpi)

    delta: dt.DeltaToleranceResult = run("delta-tolerance", study, "delta-tolerance", None, "delta_tolerance")
    serial: dict[str, sl.SerialLinksResult] = {
        r: run(f"serial-links {r}", study, "serial-links", r, f"serial_{r}") for r in SERIAL
    }
    sens: dict[str, ss.SensitivityResult] = {
        r: run(f"sensitivity {r}", study, "sensitivity", r, f"sensitivity_{r}") for r in DELTAS
    }
    cal: calibration.CalibrationResult = run("calibration", study, "calibration", None, "calibration")
    scenes_ok = True
    try:
        from deltatol.folders import scenes

        data = scenes.load_workspace_study(out / "delta_tolerance")
        run(
            "scene delta",
            lambda: scenes.workspace_scene(load("delta_revolute"), data, serve=False).save_html(
                out / "scene_delta_workspace.html", "deltatol: Delta workspace under tolerance"
            ),
        )
        run(
            "scene abb",
            lambda: scenes.robot_scene("abb_irb2600", np.array([0.3, -1.0, 0.4, 0.5, 0.6, 0.7]), serve=False).save_html(
                out / "scene_abb_irb2600.html", "deltatol: ABB IRB 2600"
            ),
        )
    except Exception as exc:  # a scene that cannot be drawn; the report goes on without it
        scenes_ok = False
        timings["scenes failed"] = 0.0
        print(f"[deltatol reproduce] scenes skipped: {exc}")

    sections = [
        *delta_sections(delta),
        *serial_sections(serial),
        *sensitivity_sections(sens),
        calibration_section(cal),
    ]
    n_delta = delta.preset.grid
    first = next(iter(serial.values())).preset
    n_plane = next(iter(sens.values())).preset.grid
    settings = {
        "mode": "quick (small grids: a smoke run, not the papers' numbers)" if quick else "full",
        "delta grid": f"{n_delta}^3 motor angles over the motors' range",
        "tolerances": f"{delta.tolerances_um[0]:g}..{delta.tolerances_um[-1]:g} um on the six arm lengths",
        "serial survey": f"{first.points} seeded points (seed {first.seed}), {first.samples:,} samples per link",
        "xlsx": "yes" if xlsx else "no",
        "sensitivity grid": f"{n_plane} x {n_plane}",
        "scenes": "yes" if scenes_ok else "no (a scene could not be drawn)",
    }
    page = html_page(sections, settings, timings, scenes_ok, out)
    write_text(out / "report.md", markdown_page(sections, settings, timings, out))
    write_json(
        out / "timings.json",
        {
            "timings_s": timings,
            "settings": settings,
            "delta_max_error_um": [lv.max_error * UM for lv in delta.study.levels],
        },
    )
    write_text(out / "index.html", page)  # last: a folder with an index holds a whole report
    return out / "index.html"


# --------------------------------------------------------------------------- sections


def _xyz_mm(p: Sequence[float] | np.ndarray, decimals: int = 2) -> str:
    return ", ".join(fixed(float(v), decimals) for v in p)


def _deg3(values: Sequence[float] | np.ndarray, decimals: int = 4) -> str:
    return ", ".join(fixed(float(v), decimals) for v in values)


def delta_sections(result: dt.DeltaToleranceResult) -> list[Section]:
    study, q = result.study, result.study.q
    table1 = result.table1
    worst_difference = max(r.difference_mm for r in table1) * 1e-3
    s1 = Section(
        "Delta robot (paper 000): Table 1, position under tolerance at 80, 80, 80 deg",
        f"The worst of the 64 corners of +-t on the six arm lengths, solved exactly, against the paper's "
        f"printed position: within {length(worst_difference)} in every row. The paper prints the worst corner cut "
        "to two decimals; three mirror-image corners tie at each level.",
        ["t", "paper x, y, z [mm]", "deltatol x, y, z [mm]", "max |difference|", "tied corners"],
        [
            [
                f"{r.tolerance_um} um",
                _xyz_mm(r.paper_mm),
                _xyz_mm(r.position * MM, 4),
                length(r.difference_mm * 1e-3),
                r.ties,
            ]
            for r in table1
        ],
    )
    comp = result.compensation
    s2 = Section(
        "Delta robot: Table 1, compensation (the paper's column is theta_equiv - theta)",
        "The command that puts the as-built tool back (constrained IK on the as-built Pinocchio model), and "
        "the nominal model's IK of the point under tolerance, which is what the paper's column prints.",
        [
            "t",
            "paper compensation [deg]",
            "theta_equiv - theta [deg]",
            "correction theta_comp - theta [deg]",
            "residual",
        ],
        [
            [
                f"{r.tolerance_um} um",
                _deg3(papers.TABLE1_COMPENSATION_DEG[r.tolerance_um], 2),
                _deg3(np.degrees(r.q_equivalent - r.q)),
                _deg3(np.degrees(r.compensation)),
                length(r.residual),
            ]
            for r in comp.table1
        ],
    )
    lvls = study.levels
    proven = all(bool(lv.proven.all()) for lv in lvls)
    s3 = Section(
        f"Delta robot: maximum error over the {len(q):,}-pose workspace",
        f"The exact worst corner at every pose ({'proven at every pose' if proven else 'not proven everywhere'}), "
        f"checked against the brute force over all corners on {result.verification.poses_checked:,} poses "
        f"(largest miss {length(result.verification.missed_worst)}).",
        ["t", "max error", "first-order estimate", "at theta [deg]"],
        [
            [
                f"{round(lv.tolerance * UM)} um",
                fixed(lv.max_error * UM, 2, "um"),
                fixed(float(lv.linear[lv.worst_pose]) * UM, 2, "um"),
                _deg3(np.degrees(q[lv.worst_pose]), 1),
            ]
            for lv in lvls
        ],
        [
            ("delta_tolerance/max_error_vs_tolerance.png", "Maximum error vs tolerance"),
            ("delta_tolerance/tolerance_position_error_3d.png", "Tolerance vs platform height vs maximum error"),
            ("delta_tolerance/workspace.png", "Nominal Delta workspace"),
            ("delta_tolerance/desired_vs_deviated.png", "Desired vs deviated workspace"),
        ],
    )
    rows = study_files.compensation_rows(result)
    s4 = Section(
        "Delta robot: compensation over the workspace",
        f"Closed-form compensation of every pose's worst corner; impossible where the command would leave the "
        f"motor range (largest correction {fixed(np.degrees(comp.levels[-1].largest_correction), 4, 'deg')} at "
        f"{round(comp.levels[-1].tolerance * UM)} um).",
        ["t", "max error before", "max error after", "impossible poses"],
        [[f"{r[0]} um", fixed(float(r[1]), 2, "um"), length(float(r[6]) * 1e-6), f"{r[-1]:,}"] for r in rows],  # type: ignore[arg-type]
        [("delta_tolerance/compensation.png", "Compensation over the workspace")],
    )
    c = result.all_parameters
    order = np.argsort(-np.abs(c.contribution))
    s5 = Section(
        f"Delta robot: all {len(c.names)} geometric parameters at once, "
        f"+-{result.preset.all_parameters_tolerance * UM:g} um",
        f"Worst case {fixed(c.exact_error * UM, 1, 'um')} at ({_deg3(np.degrees(c.pose), 1)}) deg "
        f"(Pinocchio's closed loop: {fixed(c.pinocchio_error * UM, 1, 'um')}; first order "
        f"{fixed(c.linear_error * UM, 1, 'um')}); platform tilt {fixed(c.tilt * 1e3, 2, 'mrad')}.",
        ["parameter", "corner", "part of the worst case"],
        [[c.names[i], "+" if c.signs[i] > 0 else "-", fixed(c.contribution[i] * UM, 1, "um")] for i in order[:8]],
        [("delta_tolerance/all_parameters.png", "All parameters at once")],
    )
    rel = result.reliability
    worst = int(np.argmin(rel.probability))
    s6 = Section(
        "Delta robot: kinematic reliability",
        f"P(|error| <= {length(rel.epsilon)}) with the six arm lengths uniform in +-{length(rel.tolerance)}, "
        f"{rel.samples:,} samples per pose (first order; its largest gap to the exact error "
        f"{length(rel.linear_vs_exact)}).",
        ["", "P(|error| <= epsilon)", "95 % interval"],
        [
            ["mean over the workspace", fixed(float(rel.probability.mean()), 3), ""],
            [
                "worst pose",
                fixed(float(rel.probability[worst]), 3),
                f"{fixed(float(rel.low[worst]), 3)} - {fixed(float(rel.high[worst]), 3)}",
            ],
        ],
        [("delta_tolerance/reliability.png", "Kinematic reliability")],
    )
    return [s1, s2, s3, s4, s5, s6]


def serial_sections(serial: dict[str, sl.SerialLinksResult]) -> list[Section]:
    rows: list[list[object]] = []
    for robot, res in serial.items():
        table2 = res.preset.paper_table2_mm
        for t in res.spec.tolerances:
            ours = t.half_width * MM
            rows.append(
                [
                    robot,
                    t.name,
                    fixed(table2[t.name], 3, "mm"),
                    fixed(ours, 4, "mm"),
                    fixed(ours - table2[t.name], 4, "mm"),
                ]
            )
    s1 = Section(
        "Serial arms (paper 001): Table 2 tolerances",
        "Eq. (4) from the paper's delta d1; the paper prints three decimals.",
        ["robot", "link", "paper Table 2", "eq. (4)", "difference"],
        rows,
    )
    s2 = Section(
        "Serial arms: ranking of links (d6 above a1 on the KUKA: its tolerance is larger)",
        "A single link's error moves the tool by exactly its size at every pose, so the ranking is that of the "
        "tolerances.",
        ["robot", "paper ranking", "deltatol ranking", "agrees", "largest deviation"],
        [
            [
                r,
                ", ".join(res.preset.paper_ranking),
                ", ".join(n for n, *_ in res.ranking),
                "yes" if res.preset.paper_ranking == [n for n, *_ in res.ranking] else "no",
                fixed(res.ranking[0][2] * MM, 3, "mm"),
            ]
            for r, res in serial.items()
        ],
        [(f"serial_{r}/link_deviations.png", f"{r}: deviation per link") for r in serial],
    )
    s3 = Section(
        "ABB IRB 2600: Table 3, first ten rows",
        f"d1 swept from {papers.TABLE3_ROWS_MM[0][0]} mm in {papers.SERIAL_SAMPLES - 1:,} steps of its "
        f"+-{papers.SERIAL_TABLE2_MM['abb_irb2600']['d1']} mm range, at the table's joint values.",
        ["No.", "paper d1", "d1", "paper Pz", "Pz", "paper deviation", "deviation", "Pz difference"],
        [
            [
                r[0],
                fixed(r[1], 4, "mm"),  # type: ignore[arg-type]
                fixed(r[2], 5, "mm"),  # type: ignore[arg-type]
                fixed(r[3], 4, "mm"),  # type: ignore[arg-type]
                fixed(r[4], 4, "mm"),  # type: ignore[arg-type]
                fixed(r[5], 5, "mm"),  # type: ignore[arg-type]
                fixed(r[6], 5, "mm"),  # type: ignore[arg-type]
                length(float(r[7]) * 1e-3),  # type: ignore[arg-type]
            ]
            for r in table3_rows()
        ],
    )
    beyond = Section(
        "Serial arms: every link at once, and compensation",
        "The worst corner of the six lengths at once (the general engine, exact), with twist and joint-offset "
        "errors of +-0.01 deg added (18 parameters), and the 6-D compensation of each point's worst length corner.",
        ["robot", "six lengths", "with angles", "orientation with angles", "after 6-D compensation"],
        [
            [
                r,
                fixed(float(res.lengths.exact_position.max()) * MM, 3, "mm"),
                fixed(float(res.with_angles.exact_position.max()) * MM, 3, "mm"),
                fixed(float(np.degrees(res.with_angles.exact_orientation.max())), 3, "deg"),
                length(float(np.nanmax(res.compensation.after_position))),
            ]
            for r, res in serial.items()
        ],
    )
    return [s1, s2, s3, beyond]


def _holds_text(claims: ss.ClaimTable, c: int) -> str:
    """Where claim ``c`` holds: ``forward z -800..-1000 mm; inverse none``."""
    parts = []
    for d, direction in enumerate(claims.directions):
        zs = [float(z) * MM for h, z in enumerate(claims.heights) if claims.holds[c, d, h]]
        if not zs:
            parts.append(f"{direction}: none")
        elif len(zs) == len(claims.heights):
            parts.append(f"{direction}: every height")
        else:
            parts.append(f"{direction}: z = {', '.join(f'{z:g}' for z in zs)} mm")
    return "; ".join(parts)


def claim_cell(claims: ss.ClaimTable, c: int, d: int, h: int) -> str:
    """``+0.91 holds``, ``+6.7 % holds`` (a design claim's relative change) or ``n/a`` (no usable point)."""
    value = float(claims.values[c, d, h])
    if not np.isfinite(value):
        return "n/a"
    shown = f"{value * 100:+.1f} %" if claims.kinds[c] == "design" else f"{value:+.2f}"
    return f"{shown} {'holds' if claims.holds[c, d, h] else 'fails'}"


def sensitivity_sections(sens: dict[str, ss.SensitivityResult]) -> list[Section]:
    rows: list[list[object]] = []
    for robot, res in sens.items():
        trends = papers.TRENDS[res.kind]
        for index, sign in trends.items():
            rho = res.trends[index]
            rows.append(
                [
                    robot,
                    index,
                    f"{'grows' if sign > 0 else 'falls'} to the edges",
                    f"rho {rho:+.2f}",
                    "yes" if np.sign(rho) == sign else "no",
                ]
            )
        for link, (found, sign, agrees) in res.design_claims().items():
            rows.append(
                [
                    robot,
                    f"design: {link} longer",
                    "sensitivity " + ("grows" if sign > 0 else "falls"),
                    "grows" if found > 0 else "falls",
                    "yes" if agrees else "no",
                ]
            )
    out = [
        Section(
            "Deltas (paper 002): kinematic sensitivity claims on the main planes",
            "The forward Jacobian (joint rates to platform velocity) on each preset's main plane "
            + "; ".join(f"{r}: z = {res.preset.z * MM:g} mm, +-{res.preset.half * MM:g} mm" for r, res in sens.items())
            + ". Trend: Spearman correlation of the index with the distance from the centre.",
            ["robot", "index", "paper's claim", "deltatol", "agrees"],
            rows,
            [(f"sensitivity_{r}/index_maps.png", f"{r}: indices") for r in sens]
            + [(f"sensitivity_{r}/design_sweep.png", f"{r}: design") for r in sens]
            + [("sensitivity_delta_revolute/tolerance_maps.png", "Where each tolerance matters")],
        )
    ]
    for robot, res in sens.items():
        claims = res.claims
        header = ["direction", "plane z", "usable points", *claims.claims]
        table: list[list[object]] = []
        for d, direction in enumerate(claims.directions):
            own = " (the paper's)" if direction == claims.paper_direction else ""
            for h, z in enumerate(claims.heights):
                main = " (main)" if direction == "forward" and abs(float(z) - res.preset.z) < 1e-12 else ""
                table.append(
                    [
                        direction + own,
                        f"{float(z) * MM:g} mm{main}",
                        f"{claims.usable[h]:.0%}",
                        *(claim_cell(claims, c, d, h) for c in range(len(claims.claims))),
                    ]
                )
        every = [
            f"{d} z = {float(z) * MM:g} mm"
            for d in claims.directions
            for z in claims.heights
            if claims.all_hold(d, float(z))
        ]
        where = "; ".join(f"{claim}: {_holds_text(claims, c)}" for c, claim in enumerate(claims.claims))
        out.append(
            Section(
                f"{robot}: the claims by Jacobian direction and plane height",
                f"forward: dp/dq (deltatol's Jacobian), inverse: dq/dp. The paper's own Jacobian for this robot is "
                f"the {claims.paper_direction} one, and it does not give the plane's height. Every claim holds "
                f"together for: {', '.join(every) or 'no direction and height'}. By claim: {where}. "
                "Values: Spearman rho (trends) or the relative change of the plane's mean kinematic sensitivity "
                "from -10 % to +10 % of the link (design); n/a: no usable point on that plane.",
                header,
                table,
                [
                    (f"sensitivity_{robot}/claims.png", f"{robot}: claims by direction and height"),
                    *(
                        (f"sensitivity_{robot}/maps_{idx}.png", f"{robot}: {idx.replace('_', ' ')}")
                        for idx in ss.MAPPED
                    ),
                ],
                wide=True,
            )
        )
    return out


def calibration_section(result: calibration.CalibrationResult) -> Section:
    p = result.preset
    return Section(
        "Identify, then compensate (simulated laser tracker)",
        f"A revolute Delta built within +-{length(p.tolerance)} on its {len(p.names)} per-leg lengths; error of the "
        f"nominal commands up to {fixed(float(result.before.max()) * UM, 1, 'um')}; after identification from the "
        "measured poses, mean over the repeats of the largest error on the test poses.",
        ["measured poses", "noise (1 sigma)", "max error after", "rank"],
        [
            [m, fixed(sigma, 0, "um"), length(float(result.max_after[a, b])), int(result.rank[a, b])]
            for a, m in enumerate(p.counts)
            for b, sigma in enumerate(p.noise_um)
        ],
        [("calibration/calibration.png", "Calibration")],
    )
