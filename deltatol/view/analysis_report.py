"""``report.html`` of an analysis folder: one self-contained page read from the top (the robot,
the spec, the workspace, the headline figures, the figures inlined as PNG data URIs, the
contributions, the method). Pure function of the result and the PNGs' bytes."""

from __future__ import annotations

import html
from collections.abc import Mapping

import numpy as np

from deltatol._format import length
from deltatol.analysis.engine import Analysis
from deltatol.view.report_page import e as _e
from deltatol.view.report_page import figure, joint_ranges, pair, pose_name, robot_block, workspace_kind
from deltatol.view.report_page import page as html_page
from deltatol.view.report_page import table as _table

UM = 1e6
MM = 1e3

METHOD = (
    "The first-order error of a corner s of the tolerance box is g0 + Z s; the exact error differs "
    "from it by at most a remainder rho (on Deltas the second-order Taylor term bounded over the box, "
    "times 2; on serial chains a bound of every order). Every corner whose first-order error is within "
    "2 rho of the largest is solved exactly (up to 16 parameters a Gray-code walk over every corner, "
    "beyond a branch and bound over directions); the largest exact error among them is the worst "
    "corner, marked proven. A pose the search cannot resolve is marked unproven with its bound. "
    "The RSS is first order: sqrt(|mean|^2 + trace C) from the parameters' variances. With Monte Carlo, "
    "P(|error| <= requirement) is counted on the exact model (a sample the remainder bound cannot decide "
    "is solved), with its 95 % Wilson interval. A "
    "parameter's contribution, which ranks it, is what it alone moves the tool point at its worse bound "
    "at the worst pose, |g_i| (|c_i| + w_i) to first order (the largest over poses tied with the worst): "
    "it does not depend on which of several equally worst corners was found. Beside it: its first-order "
    "part along the worst error of the corner found (these add up to the first-order worst error) and "
    "its percent of the error variance summed over the whole workspace."
)

CAPTIONS = {
    "worst_case.png": "Worst-case position error over the workspace: left the tool points in 3-D, right the "
    "largest error over y in each x-z cell (white x: above the requirement; white star: the worst pose).",
    "contributions.png": "Each parameter's effect alone at the worst pose, ranked, with its percent of "
    "the variance over the whole workspace.",
    "probability.png": "Monte Carlo probability of meeting the requirement at each pose.",
}


def _mm(value: float) -> str:
    """A coordinate [mm] to 0.01 mm, without a negative zero."""
    return f"{value:.2f}".replace("-0.00", "0.00")


def _bound(value: float, kind: str) -> str:
    """A tolerance bound [m or rad] in um or deg."""
    if kind == "angle":
        return f"{np.degrees(value):.6g} deg"
    return f"{value * UM:.6g} um"


def _spec_rows(analysis: Analysis) -> list[list[object]]:
    rows: list[list[object]] = []
    description = analysis.robot.description
    for t in analysis.spec.tolerances:
        kind = description.kind(t.name)
        dist = t.distribution if t.distribution == "uniform" else f"{t.distribution} (sigma {_bound(t.std, kind)})"
        rows.append([t.name, kind, _bound(t.lower, kind), _bound(t.upper, kind), dist])
    return rows


def headline(analysis: Analysis) -> list[tuple[str, str, str]]:
    """(label, value, css class) of the figures a person reads first."""
    w = analysis.worst
    n = len(analysis.q)
    pose = analysis.worst_pose
    proven = int(w.proven.sum())
    if proven == n:
        state = w.claim().replace("proven", "proven (exact worst corner at every pose)", 1)
    else:
        state = (
            f"proven at {proven:,} of {n:,} poses, an estimate with its bound at the others; "
            f"largest bound {np.nanmax(w.upper_bound) * UM:.2f} um"
        )
    out = [
        ("Worst case", f"{w.error[pose] * UM:.2f} um at {pose_name(analysis.robot, analysis.q[pose])}; {state}", ""),
        ("Largest RSS", f"{analysis.largest_rss * UM:.2f} um (first order)", ""),
    ]
    meets = analysis.meets_requirement
    if analysis.requirement is not None and meets is not None:
        m = int(meets.sum())
        out.append(
            (
                "Requirement",
                f"{length(analysis.requirement)}: the worst case meets it at {m:,} of {n:,} poses",
                "ok" if m == n else "bad",
            )
        )
    if len(analysis.failed_rows):
        out.append(("Poses not solved", analysis.failures(), "bad"))
    prob = analysis.probability
    if prob is not None:
        low = int(np.argmin(prob.p_within))
        out.append(
            (
                "Lowest P(|error| <= requirement)",
                f"{prob.p_within[low]:.4f} at {pose_name(analysis.robot, analysis.q[low])} "
                f"(95 % interval {prob.p_low[low]:.4f} - "
                f"{prob.p_high[low]:.4f}, {int(prob.samples[low]):,} samples); mean over the poses "
                f"{prob.p_within.mean():.4f}",
                "",
            )
        )
    return out


def _figure(name: str, pngs: Mapping[str, bytes], robot_actuated: int) -> str:
    """One figure inlined as a data URI (empty when it was not drawn)."""
    if name not in pngs:
        return ""
    caption = CAPTIONS.get(name, name)
    if name == "worst_case.png" and robot_actuated != 3:
        caption = (
            "Worst-case position error: histogram over the poses and the worst poses (red: above the requirement)."
        )
    return figure(name, pngs[name], caption)


def _results(analysis: Analysis, pngs: Mapping[str, bytes]) -> str:
    """The headline results and the worst pose, beside the worst-case figure."""
    robot = analysis.robot
    w = analysis.worst
    pose = analysis.worst_pose
    p = analysis.points * MM
    head = ["<dl class='head'>"]
    for label, value, css in headline(analysis):
        head.append(f"<dt>{_e(label)}</dt><dd class='{css}'>{_e(value)}</dd>")
    head.append("</dl>")
    joints = pose_name(robot, analysis.q[pose])
    corner = ", ".join(f"{n} {'+' if s > 0 else '-'}" for n, s in zip(analysis.spec.names, w.signs[pose], strict=True))
    head.append(
        f"<p class='note'>Worst pose: {_e(joints)}; tool point "
        f"({', '.join(_mm(v) for v in p[pose])}) mm; worst corner (each parameter at its upper + or lower "
        f"- bound): {_e(corner)}.</p>"
    )
    return "<h2>Results</h2>" + pair("".join(head), _figure("worst_case.png", pngs, len(robot.actuated)))


def _contributions(analysis: Analysis, pngs: Mapping[str, bytes]) -> str:
    """Each parameter's part of the worst case [um], ranked, beside its figure."""
    c = analysis.contributions
    order = np.argsort(c.rank)
    contributions = _table(
        [
            "rank",
            "parameter",
            "alone, at the worst pose",
            "part of the worst error (corner found)",
            "percent of variance (whole workspace)",
        ],
        [
            [
                int(c.rank[k]),
                analysis.spec.names[k],
                f"{c.effect[k] * UM:.2f} um",
                f"{c.worst_case[k] * UM:.2f} um",
                f"{c.percent_variance[k]:.1f} %",
            ]
            for k in order
        ],
        [True, False, True, True, True],
    )
    return "<h2>Contributions</h2>" + pair(
        contributions, _figure("contributions.png", pngs, len(analysis.robot.actuated))
    )


def _probability(analysis: Analysis, pngs: Mapping[str, bytes]) -> list[str]:
    """With Monte Carlo and a requirement: the probability of meeting it, beside its figure."""
    prob = analysis.probability
    if prob is None or analysis.requirement is None:
        return []
    low = int(np.argmin(prob.p_within))
    rows = [
        [
            "lowest, at " + pose_name(analysis.robot, analysis.q[low]),
            f"{prob.p_within[low]:.4f}",
            f"{prob.p_low[low]:.4f} - {prob.p_high[low]:.4f}",
        ],
        ["mean over the poses", f"{prob.p_within.mean():.4f}", ""],
        ["samples per pose", f"{int(prob.samples.min()):,}", f"{int(prob.failed.sum()):,} not solved"],
    ]
    table = _table(["", "P(|error| <= requirement)", "95 % interval"], rows, [False, True, True])
    return [
        f"<h2>Probability of meeting {length(analysis.requirement)}</h2>"
        + pair(table, _figure("probability.png", pngs, len(analysis.robot.actuated)))
    ]


def _settings(analysis: Analysis) -> list[str]:
    """What was analysed, at the top: the robot, the tolerances, the workspace [mm], the requirement."""
    p = analysis.points * MM
    parts = [robot_block(analysis.robot)]
    parts.append(f"<h2>Tolerances ({len(analysis.spec)} parameters)</h2>")
    parts.append(
        _table(
            ["parameter", "kind", "lower", "upper", "distribution"],
            _spec_rows(analysis),
            [False, False, True, True, False],
        )
    )
    ok = np.isfinite(p).all(axis=1)
    ext = ", ".join(f"{a} {p[ok, i].min():.1f} .. {p[ok, i].max():.1f} mm" for i, a in enumerate("xyz"))
    left_out = f" ({len(analysis.failed_rows):,} more given, not solved: left out)" if len(analysis.failed_rows) else ""
    requirement = length(analysis.requirement) if analysis.requirement is not None else "none given"
    kind = workspace_kind(analysis.q, len(analysis.failed_rows))
    parts.append(
        f"<h2>Workspace and requirement</h2><p>{len(analysis.q):,} poses{left_out}: {_e(kind)}; "
        f"nominal tool points {_e(ext)}. Requirement on the position error: {_e(requirement)}; error model: "
        f"{_e(analysis.method.get('error_model'))}.</p>"
    )
    parts.append(joint_ranges(analysis.robot, analysis.q))
    inexact = analysis.method.get("inexact_geometry") or []
    if inexact:
        parts.append(
            f"<p class='note'>Geometry edits only first order for: {_e(', '.join(map(str, inexact)))}</p>"  # type: ignore[call-overload]
        )
    return parts


def report_html(analysis: Analysis, pngs: Mapping[str, bytes], scene: str | None = None) -> str:
    """The page, read from the top: what was analysed (the robot and its geometry with the changed
    values marked, the tolerances, the workspace, the requirement), the headline results beside the
    worst-case figure, the contributions beside theirs, the probability, the robot at its worst
    pose, and how. ``pngs``: figure file name -> PNG bytes,
    inlined as data URIs (other names are appended at the end); ``scene``: a self-contained
    meshcat page of the robot at its worst pose, inlined as an iframe's srcdoc."""
    robot = analysis.robot
    parts: list[str] = [f"<h1>Tolerance analysis: {_e(robot.name)}</h1>"]
    parts.append(
        f"<p class='note'>{len(analysis.spec)} toleranced parameters over {len(analysis.q):,} poses; the "
        "tables of this page are in worst_case.csv, statistics.csv, contributions.csv and summary.json.</p>"
    )
    parts += _settings(analysis)
    parts.append(_results(analysis, pngs))
    parts.append(_contributions(analysis, pngs))
    parts += _probability(analysis, pngs)
    if scene is not None:
        parts.append(
            f"<h2>The robot at its worst pose ({_e(pose_name(robot, analysis.q[analysis.worst_pose]))})</h2>"
            "<p class='note'>meshcat scene: drag "
            "to orbit, scroll to zoom; the tool points coloured by the worst-case error [um].</p>"
            f"<iframe title='robot at its worst pose' srcdoc=\"{html.escape(scene, quote=True)}\" "
            "style='width:100%;height:560px;border:1px solid #ccc'></iframe>"
        )
    shown = {"worst_case.png", "contributions.png", "probability.png"}
    parts += [_figure(name, pngs, len(robot.actuated)) for name in pngs if name not in shown]
    parts.append(f"<h2>Method</h2><p class='note'>{_e(METHOD)}</p>")
    if analysis.timings:
        parts.append(
            "<p class='note'>Timings: " + _e(", ".join(f"{k} {v:.2f} s" for k, v in analysis.timings.items())) + ".</p>"
        )
    title = f"deltatol: tolerance analysis of {robot.name}"
    return html_page(title, parts)
