"""``report.html`` of an allocation folder: one self-contained page read from the top (the robot and
every setting, the requirement and the free parameters, the allocated tolerances against the uniform
and proportional rules, the certificate, the figures inlined). Pure function of the allocation and
the PNGs' bytes."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from deltatol.analysis.allocation import STATISTICAL, Allocation
from deltatol.view.report_page import (
    e,
    figure,
    joint_ranges,
    page,
    pair,
    pose_name,
    robot_block,
    table,
    workspace_kind,
)

UM = 1e6
MM = 1e3

CAPTIONS = {
    "tolerances.png": "Each parameter's allocated tolerance beside the uniform and the proportional ones that "
    "meet the same requirement (log scale).",
    "workspace.png": "How close each pose comes to the requirement (red rings: the binding poses).",
}


def _bound(value: float, kind: str) -> str:
    """A tolerance [m or rad] in um or urad."""
    return f"{value * UM:.4g} urad" if kind == "angle" else f"{value * UM:.4g} um"


def requirement_text(allocation: Allocation) -> str:
    """The requirement in words, with its unit."""
    req = allocation.requirement
    limit = f"{req.limit * UM:g} um"
    if req.kind == STATISTICAL:
        return f"P(|error| <= {limit}) >= {req.probability} at every pose ({req.samples:,} Monte Carlo samples a pose)"
    if req.directions is not None:
        return f"u . error <= {limit} along {len(req.directions)} directions u, at every pose (worst case)"
    return f"|error| <= {limit} at every pose (worst case)"


def _worst(allocation: Allocation, rule: str) -> str:
    """What a design's certificate shows, in words."""
    design = allocation.design if rule == "allocated" else allocation.comparison[rule]
    if design is None:
        return "cannot meet the requirement within the ranges"
    cert = design.certificate
    if allocation.requirement.kind == STATISTICAL:
        k = cert.lowest_probability
        return f"lowest P {cert.p_within[k]:.4f} (95 % lower bound {cert.p_low[k]:.4f})"  # type: ignore[index]
    return f"worst case {cert.worst * UM:.2f} um" + (" (proven)" if cert.proven else "")


def _settings(allocation: Allocation) -> list[str]:
    description = allocation.robot.description
    rows = [
        [
            p.name,
            description.kind(p.name),
            _bound(p.tightest, description.kind(p.name)),
            _bound(p.loosest, description.kind(p.name)),
            f"{p.cost.a:g} + {p.cost.b:g} / (t / {_bound(p.cost.unit, description.kind(p.name))})^{p.cost.k:g}",
            p.distribution,
        ]
        for p in allocation.parameters
    ]
    failed = len(allocation.failed_rows)
    return [
        robot_block(allocation.robot),
        f"<h2>Requirement</h2><p>{e(requirement_text(allocation))}.</p>",
        f"<h2>Free parameters ({len(rows)})</h2>",
        table(
            ["parameter", "kind", "tightest", "loosest", "cost of a tolerance t", "distribution"],
            rows,
            [False, False, True, True, False, False],
        ),
        f"<h2>Workspace</h2><p>{len(allocation.q):,} poses"
        + (f" ({failed:,} more given, not solved: left out)" if failed else "")
        + f": {e(workspace_kind(allocation.q, failed))}.</p>",
        joint_ranges(allocation.robot, allocation.q),
    ]


def _allocation_table(allocation: Allocation) -> str:
    design = allocation.design
    description = allocation.robot.description
    others = {rule: d for rule, d in allocation.comparison.items()}
    header = ["parameter", "allocated", "cost", "held by", *(f"{rule}" for rule in others)]
    rows: list[list[object]] = []
    for i, (name, status) in enumerate(zip(allocation.names, allocation.status, strict=True)):
        kind = description.kind(name)
        lo, hi = design.lower[i], design.upper[i]
        shown = (
            f"+-{_bound(hi, kind)}"
            if np.isclose(lo, -hi, rtol=0, atol=1e-15)
            else f"{_bound(lo, kind)} .. {_bound(hi, kind)}"
        )
        rows.append(
            [
                name,
                shown,
                f"{design.cost[i]:.4g}",
                status,
                *("-" if d is None else f"+-{_bound(d.half_width[i], kind)}" for d in others.values()),
            ]
        )
    totals: list[object] = ["total cost", "", f"{design.total_cost:.4g}", ""]
    for rule, d in others.items():
        saving = allocation.saving(rule)
        totals.append("-" if d is None else f"{d.total_cost:.4g} (allocated saves {saving:.1f} %)")
    rows.append(totals)
    certified: list[object] = ["certificate", _worst(allocation, "allocated"), "", ""]
    certified += [_worst(allocation, rule) for rule in others]
    rows.append(certified)
    return table(header, rows, [False, True, True, False, *(True for _ in others)])


def headline(allocation: Allocation) -> list[tuple[str, str, str]]:
    """(label, value, css class) of the figures a person reads first."""
    design = allocation.design
    cert = design.certificate
    meets = cert.meets(allocation.requirement)
    k = cert.lowest_probability if allocation.requirement.kind == STATISTICAL else cert.pose
    out = [
        ("Total cost", f"{design.total_cost:.4g}", ""),
        (
            "Certificate",
            f"{_worst(allocation, 'allocated')} at {pose_name(allocation.robot, allocation.q[k])}: "
            + ("meets the requirement at every pose" if meets else "does NOT meet the requirement"),
            "ok" if meets else "bad",
        ),
        ("Binding poses", f"{len(allocation.binding):,} of {len(allocation.q):,}", ""),
    ]
    for rule in allocation.comparison:
        saving = allocation.saving(rule)
        if saving is not None:
            out.append((f"Saving against {rule}", f"{saving:.1f} % of its total cost", ""))
    return out


def report_html(allocation: Allocation, pngs: Mapping[str, bytes]) -> str:
    """The page: the robot and the settings, the headline, the allocated tolerances beside the
    tolerance figure, the workspace figure. ``pngs``: figure file name -> PNG bytes, inlined."""
    robot = allocation.robot
    parts = [
        f"<h1>Tolerance allocation: {e(robot.name)}</h1>",
        "<p class='note'>The tables of this page are in allocation.csv, comparison.csv, poses.csv and "
        "summary.json.</p>",
    ]
    parts += _settings(allocation)
    head = ["<dl class='head'>"]
    for label, value, css in headline(allocation):
        head.append(f"<dt>{e(label)}</dt><dd class='{css}'>{e(value)}</dd>")
    head.append("</dl>")
    parts.append("<h2>Results</h2>" + "".join(head))

    def fig(name: str) -> str:
        return figure(name, pngs[name], CAPTIONS.get(name, name)) if name in pngs else ""

    parts.append("<h2>Allocated tolerances</h2>" + pair(_allocation_table(allocation), fig("tolerances.png")))
    parts.append(fig("workspace.png"))
    parts += [fig(name) for name in pngs if name not in CAPTIONS]
    if allocation.timings:
        parts.append(
            "<p class='note'>Timings: "
            + e(", ".join(f"{k} {v:.2f} s" for k, v in allocation.timings.items()))
            + ".</p>"
        )
    return page(f"deltatol: tolerance allocation of {robot.name}", parts)
