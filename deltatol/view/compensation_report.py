"""``report.html`` of a compensation folder and its figure: the nominal robot and every setting, the
as-built values against the nominal ones, the error before and the residual after compensation over
the poses, and the worst poses by their joint values. Pure functions of the compensation."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

from deltatol.analysis.compensation import Compensation
from deltatol.kinematics.robot import Robot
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
#: the poses listed in the table, those with the largest error before compensation
LISTED = 10
CAPTION = "Tool-point error at each pose before (nominal commands on the as-built robot) and after compensation."


def compensation_figure(result: Compensation, robot: Robot) -> Figure:
    """Error before and residual after per pose [um], sorted by the error before (log scale)."""
    before = result.error_before * UM
    after = result.residual * UM
    order = np.argsort(np.nan_to_num(before, nan=-1.0))
    fig = Figure(figsize=(9, 4.6), layout="constrained")
    ax = fig.add_subplot()
    x = np.arange(len(order))
    ax.plot(x, before[order], ".", ms=4, color="tab:red", label="before: nominal commands on the as-built robot")
    floor = 1e-9  # a residual of exactly 0 drawn at 1 fm (1e-9 um) on the log axis
    ax.plot(x, np.maximum(after[order], floor), ".", ms=4, color="tab:blue", label="after: compensated commands")
    ax.set_yscale("log")
    ax.set_xlabel("poses, sorted by the error before compensation")
    ax.set_ylabel("tool-point error [um]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=9)
    n_ok = int(result.ok.sum())
    largest, residual = result.largest_error_before, result.largest_residual
    ax.set_title(
        f"{robot.name}: {n_ok:,} of {len(result.q):,} poses compensated; largest error before "
        + ("-" if largest is None else f"{largest * UM:.2f} um")
        + ", largest residual "
        + ("-" if residual is None else f"{residual * UM:.3g} um"),
        fontsize=10,
    )
    return fig


def _as_built_rows(robot: Robot, as_built: Mapping[str, float]) -> list[list[object]]:
    description = robot.description
    rows: list[list[object]] = []
    for name, value in as_built.items():
        nominal = robot.parameters.get(name)
        if nominal is not None and value == nominal:
            continue  # the nominal's own --set value, not a deviation
        kind = description.kind(name) if name in description.defaults else "length"
        if kind == "angle":
            shown = f"{np.degrees(value):.6g} deg"
            dev = "" if nominal is None else f"{np.degrees(value - nominal) * 3600:+.4g} arcsec"
            nom = "" if nominal is None else f"{np.degrees(nominal):.6g} deg"
        else:
            shown = f"{value * MM:.6f} mm"
            dev = "" if nominal is None else f"{(value - nominal) * UM:+.4g} um"
            nom = "" if nominal is None else f"{nominal * MM:.6f} mm"
        rows.append([name, nom, shown, dev])
    return rows


def _worst_rows(result: Compensation, robot: Robot) -> list[list[object]]:
    before = result.error_before
    worst = np.argsort(-np.nan_to_num(before, nan=-1.0))[:LISTED]
    rows: list[list[object]] = []
    for i in worst:
        change = ", ".join(
            f"{n} {d * UM:+.4g} um" if p else f"{n} {np.degrees(d):+.4g} deg"
            for n, d, p in zip(robot.actuated, result.commands[i] - result.q[i], robot.solver.prismatic, strict=True)
        )
        rows.append(
            [
                pose_name(robot, result.q[i]),
                f"{before[i] * UM:.2f} um",
                f"{result.residual[i] * UM:.3g} um" if result.ok[i] else "-",
                change if result.ok[i] else result.reasons[i],
            ]
        )
    return rows


def report_html(result: Compensation, robot: Robot, as_built: Mapping[str, float], png: bytes | None) -> str:
    """The page: the nominal robot and the settings, the as-built values, the headline, the figure
    and the poses with the largest error before compensation. ``as_built``: parameter -> as-built
    value [m or rad]; ``png``: the figure's bytes (``compensation.png``), inlined."""
    n_ok = int(result.ok.sum())
    before, after = result.largest_error_before, result.largest_residual
    head = [
        ("Poses compensated", f"{n_ok:,} of {len(result.q):,}", "ok" if n_ok == len(result.q) else "bad"),
        ("Largest error before", "-" if before is None else f"{before * UM:.2f} um", ""),
        ("Largest residual after", "-" if after is None else f"{after * UM:.3g} um", ""),
    ]
    parts = [
        f"<h1>Compensation: {e(robot.name)}</h1>",
        "<p class='note'>Every pose's commands and errors are in compensation.csv, the headline numbers in "
        "summary.json.</p>",
        robot_block(robot),
        "<h2>As built (the values that differ from the nominal robot)</h2>",
        table(
            ["parameter", "nominal", "as built", "deviation"],
            _as_built_rows(robot, as_built),
            [False, True, True, True],
        ),
        f"<h2>Workspace</h2><p>{len(result.q):,} poses: {e(workspace_kind(result.q))}.</p>",
        joint_ranges(robot, result.q),
    ]
    results = "<dl class='head'>" + "".join(f"<dt>{e(k)}</dt><dd class='{c}'>{e(v)}</dd>" for k, v, c in head)
    shown = figure("compensation.png", png, CAPTION) if png is not None else ""
    parts.append("<h2>Results</h2>" + pair(results + "</dl>", shown))
    parts.append(f"<h2>The {min(LISTED, len(result.q))} poses with the largest error before</h2>")
    parts.append(
        table(
            ["pose (nominal commands)", "error before", "residual after", "command change (or why not)"],
            _worst_rows(result, robot),
            [False, True, True, False],
        )
    )
    return page(f"deltatol: compensation of {robot.name}", parts)
