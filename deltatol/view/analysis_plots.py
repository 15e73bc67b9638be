"""Figures of an analysis: pure functions of an :class:`~deltatol.analysis.engine.Analysis` to a
matplotlib :class:`~matplotlib.figure.Figure` (the object API, no pyplot state; Agg canvas).

- :func:`worst_case_figure`: the workspace's worst-case error (3 actuators: a 3-D scatter of the
  nominal tool points and an x-z map of the largest error over y, coloured by error; others: a histogram over the
  poses and the worst poses), poses that exceed the requirement marked.
- :func:`contributions_figure`: each parameter's part of the worst case [um], ranked, with its
  percent of the variance.
- :func:`probability_figure`: with Monte Carlo, ``P(|error| <= requirement)`` over the workspace
  (same layout as the worst case) or its histogram.
"""

from __future__ import annotations

import numpy as np
from matplotlib import patheffects
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine
from matplotlib.ticker import MaxNLocator

from deltatol.analysis.engine import Analysis
from deltatol.view.report_page import pose_name

UM = 1e6
MM = 1e3
#: worst poses listed beside the histogram (robots with other than three actuators)
WORST_LISTED = 10
#: at most this many points in a 3-D scatter (a coarser subset beyond; the worst are always kept)
SCATTER_LIMIT = 8000
#: at most this many cells along x and z in the map over the hidden axis
MAP_CELLS = 30


def _spec_text(analysis: Analysis) -> str:
    """A short tolerance summary for a title: ``8 parameters, +-30 um``-style."""
    names = analysis.spec.names
    return f"{len(names)} toleranced parameter{'s' if len(names) != 1 else ''}"


def _joint_text(analysis: Analysis, i: int) -> str:
    """Pose ``i`` by its joint values: ``motor_1 = 40.0 deg, ...`` up to three joints, beyond the
    values in the order of :func:`_joint_order` (``(10.0, -20.0, ...) deg``)."""
    robot = analysis.robot
    if len(robot.actuated) <= 3:
        return pose_name(robot, analysis.q[i])
    parts = []
    for v, prismatic in zip(analysis.q[i], robot.solver.prismatic, strict=True):
        parts.append(f"{v * MM:.1f}" if prismatic else f"{np.degrees(v):.1f}")
    unit = "mm" if all(robot.solver.prismatic) else ("deg" if not any(robot.solver.prismatic) else "deg/mm")
    return f"({', '.join(parts)}) {unit}"


def _joint_order(analysis: Analysis) -> str:
    """The joints in the order :func:`_joint_text` lists their values."""
    return "(" + ", ".join(analysis.robot.actuated) + ")"


def _failed_text(analysis: Analysis) -> str:
    """`` (3 poses not solved, left out)`` where some poses given were not solved, else ""."""
    failed = len(analysis.failed_rows)
    return f" ({failed:,} pose{'s' if failed != 1 else ''} not solved, left out)" if failed else ""


def _three_actuators(analysis: Analysis) -> bool:
    return len(analysis.robot.actuated) == 3


def _subset(n: int, keep: np.ndarray) -> np.ndarray:
    """Indices of at most ``SCATTER_LIMIT`` poses, evenly strided, plus ``keep``."""
    step = max(1, n // SCATTER_LIMIT)
    return np.union1d(np.arange(0, n, step), keep)


def map_cells(n: int) -> int:
    """Cells along x and z of the map of ``n`` tool points: about the points per axis of a grid of
    them (``n^(1/3)``, a little finer), so that a cell seldom falls between the points."""
    return int(np.clip(round(1.3 * n ** (1 / 3)), 8, MAP_CELLS))


def _hidden_axis_map(
    ax: Axes, p: np.ndarray, values: np.ndarray, worse: str, cmap: str, vmin: float, vmax: float
) -> None:
    """The tool points [mm] on an x-z grid, each cell coloured by the largest (``worse="max"``) or
    lowest (``"min"``) value over y among the points in it: every pose counts, none hides another."""
    cells = map_cells(len(p))
    x_edges = np.linspace(p[:, 0].min(), p[:, 0].max(), cells + 1)
    z_edges = np.linspace(p[:, 2].min(), p[:, 2].max(), cells + 1)
    ix = np.clip(np.searchsorted(x_edges, p[:, 0], side="right") - 1, 0, cells - 1)
    iz = np.clip(np.searchsorted(z_edges, p[:, 2], side="right") - 1, 0, cells - 1)
    grid = np.full((cells, cells), -np.inf if worse == "max" else np.inf)
    flat = iz * cells + ix
    if worse == "max":
        np.maximum.at(grid.reshape(-1), flat, values)
    else:
        np.minimum.at(grid.reshape(-1), flat, values)
    shown = np.ma.masked_invalid(np.where(np.isfinite(grid), grid, np.nan))
    ax.pcolormesh(x_edges, z_edges, shown, cmap=cmap, vmin=vmin, vmax=vmax, rasterized=True)


def _workspace_panels(
    fig: Figure,
    analysis: Analysis,
    values: np.ndarray,
    cmap: str,
    label: str,
    vmin: float,
    vmax: float,
    marked: np.ndarray,
    marked_label: str,
    star: int,
    star_label: str,
) -> None:
    """3-D scatter of the nominal tool points [mm] coloured by ``values``, and beside it the x-z
    map of the worst value over y (:func:`_hidden_axis_map`); the worst pose a white star, labelled."""
    p = analysis.points * MM
    ok = np.isfinite(p).all(axis=1) & np.isfinite(values)
    marked = marked & ok
    idx = _subset(len(p), np.flatnonzero(marked | (np.arange(len(p)) == star)))
    idx = idx[ok[idx]]
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    order = idx[np.argsort(values[idx])] if cmap != "RdYlGn" else idx[np.argsort(-values[idx])]
    size = 14 if len(order) < 3000 else 4
    sc = ax3.scatter(
        p[order, 0],
        p[order, 1],
        p[order, 2],
        c=values[order],
        cmap=cmap,
        vmin=vmin,
        vmax=vmax,
        s=size,
        depthshade=False,
    )
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.set_major_locator(MaxNLocator(5))
    ax3.tick_params(labelsize=8)
    ax3.set_xlabel("x [mm]", labelpad=6)
    ax3.set_ylabel("y [mm]", labelpad=6)
    ax3.set_zlabel("z [mm]", labelpad=10)
    ax3.set_box_aspect(None, zoom=0.85)
    ax3.set_title("nominal tool points (3-D)")
    ax3.view_init(elev=22, azim=-60)
    ax2: Axes = fig.add_subplot(1, 2, 2)
    worse = "min" if cmap == "RdYlGn" else "max"
    _hidden_axis_map(ax2, p[ok], values[ok], worse, cmap, vmin, vmax)
    m = np.flatnonzero(marked)
    # white with a black edge: legible on the dark and the light ends of the colour map alike
    halo = [patheffects.withStroke(linewidth=2.2, foreground="k")]
    cross = {"marker": "x", "c": "w", "s": 22, "linewidths": 1.0, "label": marked_label}
    star_style = {"marker": "*", "s": 320, "c": "w", "edgecolors": "k", "linewidths": 1.3, "label": star_label}
    if m.size:
        ax3.scatter(p[m, 0], p[m, 1], p[m, 2], path_effects=halo, **cross)  # type: ignore[arg-type]
        ax2.scatter(p[m, 0], p[m, 2], path_effects=halo, zorder=3, **cross)  # type: ignore[arg-type]
    ax3.scatter(p[star, 0:1], p[star, 1:2], p[star, 2:3], **star_style)  # type: ignore[arg-type]
    ax2.scatter(p[star, 0:1], p[star, 2:3], zorder=4, **star_style)  # type: ignore[arg-type]
    ax2.annotate(
        star_label,
        (p[star, 0], p[star, 2]),
        xytext=(12, 12),
        textcoords="offset points",
        fontsize=9,
        bbox={"boxstyle": "round", "fc": "w", "ec": "k", "alpha": 0.9},
        arrowprops={"arrowstyle": "-", "color": "k"},
        zorder=5,
    )
    ax2.set_xlabel("x [mm]")
    ax2.set_ylabel("z [mm]")
    ax2.set_title(f"{'largest' if worse == 'max' else 'lowest'} over y in each x-z cell (no overlap)")
    ax2.set_aspect("equal", adjustable="datalim")
    ax2.grid(alpha=0.3)
    if m.size or star_label:
        ax2.legend(loc="lower left", fontsize=8, framealpha=0.9)
    fig.colorbar(sc, ax=[ax3, ax2], shrink=0.8, pad=0.02, label=label)


def worst_case_figure(analysis: Analysis) -> Figure:
    """The workspace's worst-case position error [um], requirement breaches marked."""
    robot = analysis.robot
    err = analysis.worst.error * UM
    n = len(err)
    pose = analysis.worst_pose
    req = analysis.requirement
    meets = analysis.meets_requirement
    exceed = ~meets if meets is not None else np.zeros(n, dtype=bool)
    state = analysis.worst.claim()
    headline = f"worst case {err[pose]:.2f} um ({state})"
    if req is not None:
        headline += f"; requirement {req * UM:.0f} um met at {n - int(exceed.sum()):,} of {n:,} poses"
    title = (
        f"{robot.name}: worst-case position error over {n:,} poses{_failed_text(analysis)}, "
        f"{_spec_text(analysis)}\n{headline}"
    )
    if _three_actuators(analysis):
        fig = Figure(figsize=(14, 6), layout=ConstrainedLayoutEngine(wspace=0.08))
        finite = err[np.isfinite(err)]
        _workspace_panels(
            fig,
            analysis,
            err,
            "inferno",
            "worst-case position error [um]",
            float(finite.min()),
            float(finite.max()),
            exceed,
            f"worst case above {req * UM:.0f} um ({int(exceed.sum()):,} poses)" if req is not None else "",
            pose,
            f"worst pose: {err[pose]:.2f} um",
        )
        fig.suptitle(title)
        return fig
    fig = Figure(figsize=(14, 5.4), layout="constrained")
    ax, ax2 = fig.subplots(1, 2, width_ratios=[1.1, 1])
    finite = err[np.isfinite(err)]
    bins = int(np.clip(np.sqrt(len(finite)) * 2, 10, 60))
    ax.hist(finite, bins=bins, color="tab:blue", edgecolor="white", linewidth=0.5)
    if req is not None:
        ax.axvline(req * UM, color="tab:red", ls="--", lw=1.5, label=f"requirement {req * UM:.0f} um")
    ax.axvline(err[pose], color="k", ls=":", lw=1.5, label=f"worst pose {err[pose]:.2f} um")
    ax.set_xlabel("worst-case position error at a pose [um]")
    ax.set_ylabel("poses")
    ax.set_title("distribution over the poses")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=9)
    worst = np.argsort(-np.nan_to_num(err, nan=-np.inf))[:WORST_LISTED]
    colors = ["tab:red" if exceed[i] else "tab:blue" for i in worst]
    ax2.barh(range(len(worst))[::-1], err[worst], color=colors)
    ax2.set_yticks(list(range(len(worst))[::-1]), [f"q = {_joint_text(analysis, i)}" for i in worst], fontsize=8)
    for k, i in enumerate(worst):
        ax2.text(0.01 * err[worst[0]], len(worst) - 1 - k, f"{err[i]:.2f} um", va="center", fontsize=8, color="white")
    if req is not None:
        ax2.axvline(req * UM, color="k", ls="--", lw=1.2, label=f"requirement {req * UM:.0f} um")
        ax2.legend(loc="lower right", fontsize=8, framealpha=0.9)
    top = max(float(np.nanmax(err[worst])), req * UM if req is not None else 0.0)
    ax2.set_xlim(0, top * 1.05 if top > 0 else 1.0)  # every error 0 (zero tolerances): a 1 um axis
    ax2.set_xlabel("worst-case position error [um]" + (" (red: above the requirement)" if exceed.any() else ""))
    ax2.set_title(f"the {len(worst)} worst poses, q = {_joint_order(analysis)}", fontsize=9)
    ax2.grid(axis="x", alpha=0.3)
    fig.suptitle(title)
    return fig


def contributions_figure(analysis: Analysis) -> Figure:
    """Each parameter's effect alone at the worst pose [um] (``Contributions.effect``), ranked,
    with its percent of the variance over the whole workspace beside the bar."""
    c = analysis.contributions
    names = analysis.spec.names
    order = np.argsort(c.rank)  # rank 1 first
    values = c.effect[order] * UM
    k = len(names)
    fig = Figure(figsize=(9, 0.38 * k + 2.0), layout="constrained")
    ax = fig.add_subplot()
    y = np.arange(k)[::-1]
    ax.barh(y, values, color=["tab:blue" if v >= 0 else "tab:orange" for v in values])
    ax.set_yticks(list(y), [names[i] for i in order], fontsize=9)
    span = float(max(np.abs(values).max(), 1e-12))
    lo, hi = min(0.0, float(values.min())), max(0.0, float(values.max()))
    ax.set_xlim(lo - (0.45 * span if lo < 0 else 0.0), hi + 0.45 * span)
    for yy, v, i in zip(y, values, order, strict=True):
        ax.text(
            v + (0.01 * span if v >= 0 else -0.01 * span),
            yy,
            f"{v:.2f} um | {c.percent_variance[i]:.1f} % of variance",
            va="center",
            ha="left" if v >= 0 else "right",
            fontsize=8,
        )
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("tool point's move by the parameter alone at its worse bound, at the worst pose [um]")
    ax.set_title(
        f"{analysis.robot.name}: contributions at the worst pose, {_joint_text(analysis, c.pose)} ("
        f"{analysis.worst.error[c.pose] * UM:.2f} um)\nranked; beside each bar: its percent of the "
        "error variance over the whole workspace"
    )
    ax.grid(axis="x", alpha=0.3)
    return fig


def probability_figure(analysis: Analysis) -> Figure | None:
    """``P(|error| <= requirement)`` per pose (Monte Carlo); None without Monte Carlo."""
    prob = analysis.probability
    if prob is None or analysis.requirement is None:
        return None
    p = prob.p_within
    low = int(np.argmin(p))
    req_um = analysis.requirement * UM
    n = len(p)
    title = (
        f"{analysis.robot.name}: P(|error| <= {req_um:.0f} um) over {n:,} poses{_failed_text(analysis)}, "
        f"{int(np.median(prob.samples))} Monte Carlo samples per pose\n"
        f"lowest: {p[low]:.3f} at {_joint_text(analysis, low)}\n"
        f"(95 % interval {prob.p_low[low]:.3f} - {prob.p_high[low]:.3f}); "
        f"mean {p.mean():.3f}" + ("; every sample within the requirement" if p.min() == 1.0 else "")
    )
    if _three_actuators(analysis):
        fig = Figure(figsize=(14, 6), layout=ConstrainedLayoutEngine(wspace=0.08))
        below = p < 1.0
        _workspace_panels(
            fig,
            analysis,
            p,
            "RdYlGn",
            f"P(|error| <= {req_um:.0f} um)",
            min(float(p.min()), 0.99),
            1.0,
            np.zeros(n, dtype=bool),
            "",
            low,
            f"lowest: {p[low]:.3f} [{prob.p_low[low]:.3f}, {prob.p_high[low]:.3f}]",
        )
        fig.axes[1].set_title(f"lowest over y in each x-z cell; {int(below.sum()):,} poses below 1")
        fig.suptitle(title)
        return fig
    fig = Figure(figsize=(9, 5), layout="constrained")
    ax = fig.add_subplot()
    step = 1.0 / max(int(np.median(prob.samples)), 1)  # the estimates' resolution
    lo = min(float(p.min()), 1.0 - 5 * step)
    edges = np.arange(1.0 + step / 2, lo - step, -step)[::-1]
    ax.hist(p, bins=edges.tolist(), color="tab:green", edgecolor="white", linewidth=0.5)
    ax.set_yscale("log")
    ax.set_ylim(bottom=0.7)
    ax.axvline(p[low], color="tab:red", ls="--", lw=1.2)
    top = ax.get_ylim()[1]
    ax.errorbar(
        [p[low]],
        [top * 0.5],
        xerr=[[max(0.0, p[low] - prob.p_low[low])], [max(0.0, prob.p_high[low] - p[low])]],
        fmt="o",
        color="tab:red",
        capsize=5,
        label=f"lowest pose {p[low]:.3f} with its 95 % interval",
    )
    ax.set_xlabel(f"P(|error| <= {req_um:.0f} um) at a pose")
    ax.set_ylabel("poses (log scale)")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=9)
    fig.suptitle(title)
    return fig


def figures(analysis: Analysis) -> dict[str, Figure]:
    """The analysis' figures by file name (``probability.png`` only with Monte Carlo)."""
    out = {"worst_case.png": worst_case_figure(analysis), "contributions.png": contributions_figure(analysis)}
    prob = probability_figure(analysis)
    if prob is not None:
        out["probability.png"] = prob
    return out
