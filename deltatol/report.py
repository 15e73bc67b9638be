"""``deltatol reproduce``: the three papers' studies, their meshcat scenes, and one report."""

from __future__ import annotations

import csv
import html
import json
import time
from pathlib import Path

import numpy as np

from . import study_io
from .output import FIGURE_DPI, figure_dpi, prepare_dir, write_text
from .robot import load

TABLE3_MM = [  # the serial-robot paper's Table 3: d1, Pz, Deviation (Px = -11.504, Py = 159.7782)
    (444.75, 635.3439, 0.25),
    (444.7501, 635.344, 0.24995),
    (444.7501, 635.344, 0.2499),
    (444.7502, 635.3441, 0.24985),
    (444.7502, 635.3441, 0.2498),
    (444.7503, 635.3442, 0.24975),
    (444.7503, 635.3442, 0.2497),
    (444.7504, 635.3443, 0.24965),
    (444.7504, 635.3443, 0.2496),
    (444.7505, 635.3444, 0.24955),
]


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path) as handle:
        return list(csv.DictReader(handle))


def _table(header: list[str], rows: list[list[object]]) -> tuple[str, str]:
    """The same table as HTML and as markdown."""

    def fmt(v: object) -> str:
        return f"{v:.10g}" if isinstance(v, float) else str(v)

    h = "<table><tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in header) + "</tr>"
    h += "".join("<tr>" + "".join(f"<td>{html.escape(fmt(v))}</td>" for v in r) + "</tr>" for r in rows) + "</table>"
    m = "| " + " | ".join(header) + " |\n|" + "---|" * len(header) + "\n"
    m += "".join("| " + " | ".join(fmt(v) for v in r) + " |\n" for r in rows)
    return h, m


def table3_rows() -> list[list[object]]:
    robot = load("abb_irb2600")
    q = [1.57, 1.34, 1.75, 0.87, 0.18, 2.15]
    rows: list[list[object]] = []
    for k, (d1_paper, pz_paper, dev_paper) in enumerate(TABLE3_MM):
        d1 = 0.44475 + k * 0.5e-3 / 10000  # the sweep's step: 0.5 mm in 10,000 segments
        p = robot.variant(d1=d1).fk(q, check_limits=False) * 1e3
        dev = abs(d1 - 0.445) * 1e3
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
QUICK: dict[str, dict[str, object]] = {
    "delta": {"grid": 5, "all_parameters_grid": 2, "reliability_samples": 100, "pinocchio_checks": 2},
    "serial": {"points": 2, "samples": 11, "checks_per_link": 1},
    "sensitivity": {
        "grid": 8,
        "design_steps": 2,
        "design_grid": 6,
        "redesign_grid": 6,
        "redesign_evaluations": 10,
    },
    "calibration": {"counts": (10,), "noise_um": (5.0,), "repeats": 1, "test_poses": 50},
}
QUICK_DPI = 60  # the figures of a quick report [dots per inch]


def reproduce(out_dir: str | Path = "results", xlsx: bool = True, progress: bool = True, quick: bool = False) -> Path:
    """Run every study into ``out_dir`` and write ``index.html`` and ``report.md``; returns the index path.

    ``quick`` shrinks every grid (a smoke run of the whole pipeline, not the papers' numbers) and
    saves the figures at a coarser resolution.
    """
    with figure_dpi(QUICK_DPI if quick else FIGURE_DPI):
        return _reproduce(out_dir, xlsx, progress, quick)


def _reproduce(out_dir: str | Path, xlsx: bool, progress: bool, quick: bool) -> Path:
    out = prepare_dir(out_dir)
    small: dict[str, dict[str, object]] = QUICK if quick else {k: {} for k in QUICK}
    timings: dict[str, float] = {}

    def run(name: str, fn, *args, **kwargs):  # type: ignore[no-untyped-def]
        start = time.perf_counter()
        if progress:
            print(f"[deltatol reproduce] {name} ...", flush=True)
        result = fn(*args, **kwargs)
        timings[name] = time.perf_counter() - start
        return result

    delta = run(
        "delta-tolerance", study_io.delta_tolerance, out / "delta_tolerance", progress=progress, **small["delta"]
    )
    serial = {
        r: run(
            f"serial-links {r}",
            study_io.serial_links,
            out / f"serial_{r}",
            r,
            xlsx=xlsx,
            progress=progress,
            **small["serial"],
        )
        for r in ("abb_irb2600", "kuka_kr6")
    }
    sens = {
        r: run(
            f"sensitivity {r}",
            study_io.sensitivity,
            out / f"sensitivity_{r}",
            r,
            progress=progress,
            **small["sensitivity"],
        )
        for r in ("delta_revolute", "delta_prismatic")
    }
    run("calibration", study_io.calibration_study, out / "calibration", progress=progress, **small["calibration"])
    scenes_ok = True
    try:
        from . import scenes

        data = scenes.load_workspace_study(out / "delta_tolerance")
        run(
            "scene delta",
            lambda: scenes.workspace_scene(load("delta_revolute"), data).save_html(
                out / "scene_delta_workspace.html", "deltatol: Delta workspace under tolerance"
            ),
        )
        run(
            "scene abb",
            lambda: scenes.robot_scene("abb_irb2600", np.array([0.3, -1.0, 0.4, 0.5, 0.6, 0.7])).save_html(
                out / "scene_abb_irb2600.html", "deltatol: ABB IRB 2600"
            ),
        )
    except Exception as exc:  # a scene needs meshcat's server; the report goes on without it
        scenes_ok = False
        timings["scenes failed"] = 0.0
        print(f"[deltatol reproduce] scenes skipped: {exc}")

    sections: list[tuple[str, str, str]] = []  # (title, html, markdown)

    t1 = _csv(out / "delta_tolerance" / "table1_check.csv")
    h, m = _table(
        ["t [um]", "paper x, y, z [mm]", "deltatol x, y, z [mm]", "max |difference| [mm]", "tied corners"],
        [
            [
                r["tolerance_um"],
                f"{r['paper_x_mm']}, {r['paper_y_mm']}, {r['paper_z_mm']}",
                ", ".join(f"{float(r[k]):.4f}" for k in ("x_tol_mm", "y_tol_mm", "z_tol_mm")),
                float(r["max_abs_difference_mm"]),
                r["tied_corners"],
            ]
            for r in t1
        ],
    )
    sections.append(("Delta robot: Table 1, position under tolerance at 80, 80, 80 deg", h, m))
    comp = _csv(out / "delta_tolerance" / "compensation_table.csv")
    h, m = _table(
        [
            "t [um]",
            "paper compensation [deg]",
            "deltatol theta_equiv - theta [deg]",
            "deltatol correction theta_comp - theta [deg]",
            "residual [um]",
        ],
        [
            [
                r["tolerance_um"],
                ", ".join(r[f"paper_dtheta{i}_deg"] for i in (1, 2, 3)),
                ", ".join(f"{float(r[f'theta{i}_equiv_deg']) - 80:.4f}" for i in (1, 2, 3)),
                ", ".join(f"{float(r[f'dtheta{i}_deg']):.4f}" for i in (1, 2, 3)),
                float(r["residual_um"]),
            ]
            for r in comp
        ],
    )
    sections.append(("Delta robot: Table 1, compensation (the paper's column is theta_equiv - theta)", h, m))
    mx = _csv(out / "delta_tolerance" / "max_error_vs_tolerance.csv")
    h, m = _table(
        ["t [um]", "max error [um]", "at theta [deg]"],
        [
            [
                r["tolerance_um"],
                float(r["max_error_um"]),
                ", ".join(f"{float(r[f'theta{i}_deg']):.1f}" for i in (1, 2, 3)),
            ]
            for r in mx
        ],
    )
    sections.append((f"Delta robot: maximum error over the {delta['poses']:,}-pose workspace", h, m))
    rows = []
    for robot, summ in serial.items():
        from .studies.serial_links import PAPER_TABLE2_MM

        for link, tol in summ["tolerances_mm"].items():  # type: ignore[attr-defined]
            rows.append(
                [robot, link, PAPER_TABLE2_MM[robot][link], round(tol, 5), round(tol - PAPER_TABLE2_MM[robot][link], 5)]
            )
    h, m = _table(["robot", "link", "paper Table 2 [mm]", "eq. (4) [mm]", "difference [mm]"], rows)
    sections.append(("Serial arms: Table 2 tolerances", h, m))
    h, m = _table(
        ["robot", "paper ranking", "deltatol ranking", "agrees"],
        [
            [
                r,
                ", ".join(s["paper_ranking"]),
                ", ".join(s["ranking"]),  # type: ignore[arg-type]
                s["paper_ranking"] == s["ranking"],
            ]
            for r, s in serial.items()
        ],
    )
    sections.append(("Serial arms: ranking of links (d6 above a1 on the KUKA: its tolerance is larger)", h, m))
    h, m = _table(
        [
            "No.",
            "paper d1 [mm]",
            "d1 [mm]",
            "paper Pz [mm]",
            "Pz [mm]",
            "paper deviation [mm]",
            "deviation [mm]",
            "Pz difference [mm]",
        ],
        table3_rows(),
    )
    sections.append(("ABB IRB 2600: Table 3, first ten rows", h, m))
    claims = []
    for robot in sens:
        for r in _csv(out / f"sensitivity_{robot}" / "paper_claims.csv"):
            if r["paper_claim"] != "-":
                claims.append(
                    [robot, r["index"], r["paper_claim"], float(r["centre_to_edge_trend_spearman"]), r["agrees"]]
                )
        for link, d in sens[robot]["design_claims"].items():  # type: ignore[attr-defined]
            claims.append(
                [
                    robot,
                    f"design: {link} longer",
                    "sensitivity " + ("grows" if d["paper"] > 0 else "falls"),
                    float(d["mean_sensitivity_slope_sign"]),
                    d["agrees"],
                ]
            )
    h, m = _table(["robot", "index", "paper's claim", "deltatol (trend / slope sign)", "agrees"], claims)
    sections.append(("Deltas: kinematic sensitivity claims", h, m))
    cal = _csv(out / "calibration" / "calibration.csv")
    h, m = _table(
        ["measured poses", "noise [um]", "max error before [um]", "max error after [um]"],
        [
            [r["measured_poses"], r["noise_um"], float(r["max_error_before_um"]), float(r["max_error_after_um"])]
            for r in cal
        ],
    )
    sections.append(("Identify, then compensate (simulated laser tracker)", h, m))

    figures = [
        ("delta_tolerance/workspace.png", "Nominal Delta workspace"),
        ("delta_tolerance/desired_vs_deviated.png", "Desired vs deviated workspace"),
        ("delta_tolerance/tolerance_position_error_3d.png", "Tolerance vs position vs maximum error"),
        ("delta_tolerance/max_error_vs_tolerance.png", "Maximum error vs tolerance"),
        ("delta_tolerance/compensation.png", "Compensation over the workspace"),
        ("delta_tolerance/all_parameters.png", "All 15 parameters at once"),
        ("delta_tolerance/reliability.png", "Kinematic reliability"),
        ("serial_abb_irb2600/link_deviations.png", "ABB: deviation per link"),
        ("serial_kuka_kr6/link_deviations.png", "KUKA: deviation per link"),
        ("sensitivity_delta_prismatic/index_maps.png", "Prismatic Delta: indices"),
        ("sensitivity_delta_revolute/index_maps.png", "Revolute Delta: indices"),
        ("sensitivity_delta_prismatic/design_sweep.png", "Prismatic Delta: design"),
        ("sensitivity_delta_revolute/design_sweep.png", "Revolute Delta: design"),
        ("sensitivity_delta_revolute/tolerance_maps.png", "Where each tolerance matters"),
        ("calibration/calibration.png", "Calibration"),
    ]
    n_delta = int(delta["grid_per_motor"])  # type: ignore[call-overload]
    first = next(iter(serial.values()))
    n_plane = int(next(iter(sens.values()))["grid"])  # type: ignore[call-overload]
    settings = {
        "mode": "quick (small grids: a smoke run, not the papers' numbers)" if quick else "full",
        "delta grid": f"{n_delta}^3 motor angles, -40..80 deg",
        "tolerances": "10..100 um on the six arm lengths",
        "serial survey": f"{first['points']} seeded points (seed 0), {first['samples_per_link']:,} samples per link",
        "xlsx": xlsx,
        "sensitivity grid": f"{n_plane} x {n_plane}",
        "scenes": scenes_ok,
    }
    body = "".join(f"<h2>{html.escape(t)}</h2>{h}" for t, h, _ in sections)
    body += "<h2>Figures</h2>" + "".join(
        f'<figure><img src="{p}" alt="{html.escape(c)}" style="max-width:100%">'
        f"<figcaption>{html.escape(c)}</figcaption></figure>"
        for p, c in figures
        if (out / p).exists()
    )
    if scenes_ok:
        body += (
            '<h2>meshcat scenes</h2><p><a href="scene_delta_workspace.html">Delta workspace under tolerance</a> '
            '(error colours, desired vs deviated, animation) - <a href="scene_abb_irb2600.html">ABB IRB 2600</a></p>'
            '<iframe src="scene_delta_workspace.html" style="width:100%;height:600px;border:0"></iframe>'
        )
    body += "<h2>Settings and timings</h2>" + _table(["setting", "value"], [[k, v] for k, v in settings.items()])[0]
    body += _table(["step", "seconds"], [[k, round(v, 2)] for k, v in timings.items()])[0]
    page = (
        "<!doctype html><html><head><meta charset='utf-8'><title>deltatol: the three papers reproduced</title>"
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}table{border-collapse:collapse;"
        "margin:0.5em 0}td,th{border:1px solid #ccc;padding:3px 8px;font-size:13px}</style></head><body>"
        "<h1>deltatol: the three papers reproduced</h1>" + body + "</body></html>"
    )
    write_text(out / "index.html", page)
    md = "# deltatol: the three papers reproduced\n\n" + "".join(f"## {t}\n\n{m}\n" for t, _, m in sections)
    md += "## Figures\n\n" + "".join(f"![{c}]({p})\n\n" for p, c in figures if (out / p).exists())
    md += "## Timings [s]\n\n" + "".join(f"- {k}: {v:.1f}\n" for k, v in timings.items())
    write_text(out / "report.md", md)
    write_text(
        out / "timings.json",
        json.dumps(
            {"timings_s": timings, "settings": settings, "delta_max_error_um": delta["max_error_um"]},
            indent=2,
            default=str,
        ),
    )
    return out / "index.html"
