"""The sensitivity study's folder: index maps, design sweep, the paper's claims by direction and height."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from deltatol.folders.studies.common import MM, UM
from deltatol.io.output import FIGURE_DPI, atomic_dir, save_figure, write_csv, write_json
from deltatol.view import plots

if TYPE_CHECKING:
    from deltatol.studies.sensitivity import SensitivityResult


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
                        float(z) * MM,
                        float(claims.usable[h]),
                        float(claims.values[c, d, h]),
                        bool(claims.holds[c, d, h]),
                    ]
                )
    return rows


def write_sensitivity(result: SensitivityResult, out_dir: str | Path, dpi: int = FIGURE_DPI) -> Path:
    """The sensitivity study's files in ``out_dir`` (figures at ``dpi`` [dots per inch]), written
    whole (built beside, swapped in); returns the folder."""
    with atomic_dir(out_dir, "summary.json") as out:
        _sensitivity_files(result, out, dpi)
    return Path(out_dir)


def _sensitivity_files(result: SensitivityResult, out: Path, dpi: int) -> None:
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
    save_figure(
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
        dpi,
    )
    save_figure(plots.parameter_rate_maps(m.points, grid, m.parameter_rates, name), out / "tolerance_maps.png", dpi)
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
    save_figure(
        plots.design_sweep(
            sweep.factors,
            {f"{link}:{idx}": sweep.curve(link, idx) for link in sweep.links for idx in ss.INDICES},
            f"{name}: link lengths +-{result.preset.design_span * 100:g} %",
        ),
        out / "design_sweep.png",
        dpi,
    )
    write_csv(out / "claims_by_direction_height.csv", CLAIMS_HEADER, claim_rows(result))
    write_json(out / "claims_by_direction_height.json", claim_records(result))
    write_csv(out / "maps_by_direction_height.csv", *_plane_table(result))
    table_claims = result.claims
    save_figure(plots.claims_matrix(table_claims, name, ("forward", result.preset.z)), out / "claims.png", dpi)
    for idx in ss.MAPPED:
        save_figure(
            plots.direction_height_maps(result.planes, table_claims, idx, grid, name, index_units(result, idx)),
            out / f"maps_{idx}.png",
            dpi,
        )
    write_json(out / "summary.json", sensitivity_summary(result))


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
