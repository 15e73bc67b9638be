"""Figures (matplotlib's object API, no pyplot state; Agg canvas): PNGs with labelled axes and units."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

if TYPE_CHECKING:
    from deltatol.studies.sensitivity import ClaimTable, SensitivityMap

MM = 1e3
UM = 1e6


def workspace(points: np.ndarray, title: str) -> Figure:
    """Nominal workspace: 3-D cloud, XZ and YZ planes [mm]."""
    p = points[np.isfinite(points).all(axis=1)] * MM
    fig = Figure(figsize=(15, 4.8))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    sub = p[:: max(1, len(p) // 6000)]
    ax.scatter(sub[:, 0], sub[:, 1], sub[:, 2], c=sub[:, 2], cmap="viridis", s=2)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.set_title(f"{title}: {len(p):,} poses")
    for i, (a, b, name) in enumerate([(0, 2, "XZ"), (1, 2, "YZ")]):
        ax2 = fig.add_subplot(1, 3, i + 2)
        ax2.scatter(p[:, a], p[:, b], s=0.5, c="tab:blue", alpha=0.3, rasterized=True)
        ax2.set_xlabel(f"{'xy'[a]} [mm]")
        ax2.set_ylabel("z [mm]")
        ax2.set_title(f"{name} plane")
        ax2.set_aspect("equal")
        ax2.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def desired_vs_deviated(
    nominal: np.ndarray, deviated: np.ndarray, error: np.ndarray, tol_um: float, magnify: float
) -> Figure:
    """Desired vs as-built (worst-corner) workspace in the XZ plane, error magnified, and error colours."""
    ok = np.isfinite(error)
    p, d, e = nominal[ok] * MM, deviated[ok] * MM, error[ok] * UM
    shown = p + magnify * (d - p)
    fig = Figure(figsize=(13, 5.2))
    axes = fig.subplots(1, 2)
    sel = np.abs(p[:, 1]) < 0.05 * (np.ptp(p[:, 1]) + 1e-9)
    axes[0].scatter(p[sel, 0], p[sel, 2], s=4, c="0.6", label="desired")
    axes[0].scatter(shown[sel, 0], shown[sel, 2], s=4, c="tab:red", label=f"deviated (error x{magnify:g})")
    axes[0].set_title(f"Desired vs deviated (slice near y = 0), t = {tol_um:g} um")
    axes[0].set_xlabel("x [mm]")
    axes[0].set_ylabel("z [mm]")
    axes[0].legend(loc="upper right", markerscale=3)
    axes[0].set_aspect("equal")
    sc = axes[1].scatter(p[:, 0], p[:, 2], c=e, s=1.5, cmap="inferno", rasterized=True)
    fig.colorbar(sc, ax=axes[1], label="worst-case position error [um]", shrink=0.75)
    axes[1].set_title(f"Worst-case error over all corners, t = {tol_um:g} um")
    axes[1].set_xlabel("x [mm]")
    axes[1].set_ylabel("z [mm]")
    axes[1].set_aspect("equal")
    fig.tight_layout()
    return fig


def tolerance_position_error(tols_um: Sequence[float], z_mm: np.ndarray, errors_um: np.ndarray) -> Figure:
    """3-D: tolerance x platform height x largest error among poses at that height [um]."""
    edges = np.linspace(np.nanmin(z_mm), np.nanmax(z_mm), 25)
    centres = 0.5 * (edges[1:] + edges[:-1])
    which = np.clip(np.digitize(z_mm, edges) - 1, 0, len(centres) - 1)
    surface = np.full((len(tols_um), len(centres)), np.nan)
    for i in range(len(tols_um)):
        for b in range(len(centres)):
            vals = errors_um[i][which == b]
            if vals.size and np.isfinite(vals).any():
                surface[i, b] = np.nanmax(vals)
    fig = Figure(figsize=(8.5, 6.5))
    ax = fig.add_subplot(projection="3d")
    tt, zz = np.meshgrid(tols_um, centres, indexing="ij")
    ax.plot_surface(tt, zz, surface, cmap="plasma", edgecolor="k", linewidth=0.2)
    ax.set_xlabel("tolerance [um]")
    ax.set_ylabel("platform height z [mm]")
    ax.set_zlabel("max position error [um]")
    ax.set_title("Tolerance vs position vs maximum positional error")
    ax.view_init(elev=24, azim=-128)
    return fig


def max_error_vs_tolerance(tols_um: Sequence[float], max_um: Sequence[float], linear_um: Sequence[float]) -> Figure:
    fig = Figure(figsize=(7, 4.8))
    ax = fig.subplots()
    ax.plot(tols_um, max_um, "o-", color="tab:red", label="exact worst case (all corners)")
    ax.plot(tols_um, linear_um, "k--", lw=1, label="first-order estimate of the same corner")
    ax.set_xlabel("link tolerance t [um]")
    ax.set_ylabel("maximum position error over the workspace [um]")
    ax.set_title("Maximum positional error vs tolerance")
    ax.grid(alpha=0.3)
    ax.legend()
    return fig


def contributions(names: Sequence[str], values_um: np.ndarray, title: str) -> Figure:
    order = np.argsort(-np.abs(values_um))
    fig = Figure(figsize=(8, 0.35 * len(names) + 1.6))
    ax = fig.subplots()
    ax.barh([names[i] for i in order][::-1], values_um[order][::-1], color="tab:blue")
    ax.set_xlabel("contribution to the worst-case error [um]")
    ax.set_title(title)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    return fig


def reliability_map(points: np.ndarray, probability: np.ndarray, title: str) -> Figure:
    """Reliability over the workspace, XZ and YZ projections; the least reliable poses drawn on top."""
    order = np.argsort(-probability)
    p, prob = points[order] * MM, probability[order]
    fig = Figure(figsize=(13, 5), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, (a, name) in zip(axes, [(0, "x"), (1, "y")], strict=True):
        sc = ax.scatter(p[:, a], p[:, 2], c=prob, s=2, cmap="RdYlGn", vmin=float(prob.min()), vmax=1.0, rasterized=True)
        ax.set_xlabel(f"{name} [mm]")
        ax.set_ylabel("z [mm]")
        ax.set_aspect("equal")
    fig.colorbar(sc, ax=axes, shrink=0.8, label="kinematic reliability P(|error| <= epsilon)")
    fig.suptitle(title)
    return fig


def link_deviations(points: int, names: Sequence[str], deviations_mm: np.ndarray, title: str) -> Figure:
    """Like the serial-robot paper's Figs. 3-4: deviation range per link at every survey point."""
    fig = Figure(figsize=(10, 5))
    ax = fig.subplots()
    x = np.arange(1, points + 1)
    width = 0.8 / len(names)
    for i, name in enumerate(names):
        ax.bar(x - 0.4 + width * (i + 0.5), deviations_mm[:, i], width, label=name)
    ax.set_xlabel("survey point")
    ax.set_ylabel("largest positional deviation [mm]")
    ax.set_xticks(x)
    ax.set_title(title)
    ax.legend(ncol=len(names), fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    return fig


def compensation(tols_um: Sequence[float], before_um: Sequence[float], after_um: Sequence[float]) -> Figure:
    fig = Figure(figsize=(7, 4.8))
    ax = fig.subplots()
    ax.plot(tols_um, before_um, "o-", color="tab:red", label="before: nominal commands")
    ax.plot(tols_um, np.maximum(after_um, 1e-10), "s-", color="tab:green", label="after: compensated commands")
    ax.set_yscale("log")
    ax.set_xlabel("link tolerance t [um]")
    ax.set_ylabel("maximum position error over the workspace [um]")
    ax.set_title("Compensation of the worst-case error by the input angles")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    return fig


def calibration(counts: Sequence[int], noise_um: Sequence[float], after_um: np.ndarray, before_um: float) -> Figure:
    fig = Figure(figsize=(7, 4.8))
    ax = fig.subplots()
    for j, sigma in enumerate(noise_um):
        ax.plot(counts, after_um[:, j], "o-", label=f"measurement noise {sigma:g} um")
    ax.axhline(before_um, color="tab:red", ls="--", label="before identification (nominal model)")
    ax.set_xscale("log")
    ax.set_xticks(list(counts), [str(c) for c in counts])
    ax.minorticks_off()
    ax.set_yscale("log")
    ax.set_xlabel("measured poses")
    ax.set_ylabel("max position error after compensation [um]")
    ax.set_title("Identify, then compensate: error on the true robot")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    return fig


def index_maps(points: np.ndarray, n: int, maps: dict[str, np.ndarray], robot: str) -> Figure:
    """Six panels like the sensitivity paper's Fig. 4: contour and surface of three indices."""
    x = points[:, 0].reshape(n, n) * MM
    y = points[:, 1].reshape(n, n) * MM
    fig = Figure(figsize=(15, 9.5))
    for col, (title, values) in enumerate(maps.items()):
        v = values.reshape(n, n)
        ax = fig.add_subplot(2, 3, col + 1)
        cs = ax.contourf(x, y, v, levels=20, cmap="viridis")
        fig.colorbar(cs, ax=ax, shrink=0.85, label="normalised by its maximum")
        ax.set_title(title, fontsize=11)
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_aspect("equal")
        ax3 = fig.add_subplot(2, 3, col + 4, projection="3d")
        ax3.plot_surface(x, y, v, cmap="viridis", linewidth=0)
        ax3.set_xlabel("x [mm]")
        ax3.set_ylabel("y [mm]")
        ax3.set_zlabel("normalised index")
    fig.suptitle(f"{robot}: indices over the plane, each normalised by its maximum")
    fig.tight_layout()
    return fig


def design_sweep(factors: np.ndarray, curves: dict[str, np.ndarray], title: str) -> Figure:
    """Like the sensitivity paper's Figs. 5-6: spread of each index over the plane vs link length,
    one panel per link (curves named ``link:index``)."""
    links = sorted({k.split(":")[0] for k in curves})
    fig = Figure(figsize=(6.2 * len(links), 4.6))
    axes = fig.subplots(1, len(links), sharey=True)
    for ax, link in zip(np.atleast_1d(axes), links, strict=True):
        for label, values in curves.items():
            name, index = label.split(":")[:2]
            if name != link or index == "manipulability_det":
                continue
            ax.plot((factors - 1) * 100, values / values[len(values) // 2], "o-", ms=3, label=index)
        ax.set_xlabel(f"{link} length change [%]")
        ax.set_title(link)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    np.atleast_1d(axes)[0].set_ylabel("standard deviation over the plane / nominal design's")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def parameter_rate_maps(points: np.ndarray, n: int, rates: dict[str, np.ndarray], robot: str) -> Figure:
    """Where each tolerance matters: |d tool point / d parameter| over the plane, one panel per parameter."""
    names = [k for k in rates if k.endswith("_1")]
    x = points[:, 0].reshape(n, n) * MM
    y = points[:, 1].reshape(n, n) * MM
    fig = Figure(figsize=(4.6 * len(names), 4.2))
    axes = fig.subplots(1, len(names))
    for ax, name in zip(np.atleast_1d(axes), names, strict=True):
        cs = ax.contourf(x, y, rates[name].reshape(n, n), levels=20, cmap="magma")
        fig.colorbar(cs, ax=ax, shrink=0.85, label="tool displacement per unit length error [m/m]")
        ax.set_title(f"{name} ({robot})")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_aspect("equal")
    fig.tight_layout()
    return fig


def claims_matrix(claims: ClaimTable, robot: str, main: tuple[str, float] | None = None) -> Figure:
    """Each paper claim (rows) for each Jacobian direction and plane height (columns): green where it
    holds, red where it fails, grey where it cannot be evaluated, with its value (the Spearman
    correlation of a trend, the relative change of a design claim); ``main`` (direction, z [m])
    framed."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Rectangle

    n_claims, n_dir, n_h = claims.values.shape
    fig = Figure(figsize=(1.05 * n_dir * n_h + 4.2, 0.62 * n_claims + 2.4), layout="constrained")
    ax = fig.add_subplot()
    state = np.where(np.isfinite(claims.values), claims.holds.astype(float), 0.5).reshape(n_claims, n_dir * n_h)
    ax.imshow(state, cmap=ListedColormap(["#f4b6b6", "#e5e7eb", "#b7e4c0"]), vmin=0, vmax=1, aspect="auto")
    for c in range(n_claims):
        for d in range(n_dir):
            for h in range(n_h):
                value = claims.values[c, d, h]
                if not np.isfinite(value):
                    text = "n/a"
                elif claims.kinds[c] == "design":
                    text = f"{value * 100:+.1f} %"
                else:
                    text = f"{value:+.2f}"
                ax.text(d * n_h + h, c, text, ha="center", va="center", fontsize=9)
    ax.set_yticks(range(n_claims), [f"{t} ({k})" for t, k in zip(claims.claims, claims.kinds, strict=True)], fontsize=9)
    labels = [f"{z * MM:g} mm\n{u:.0%} usable" for z, u in zip(claims.heights, claims.usable, strict=True)]
    ax.set_xticks(range(n_dir * n_h), labels * n_dir, fontsize=8)
    for d in range(1, n_dir):
        ax.axvline(d * n_h - 0.5, color="k", lw=2)
    top = ax.secondary_xaxis("top")
    top.set_xticks(
        [(d + 0.5) * n_h - 0.5 for d in range(n_dir)],
        [f"{d}{' (the paper' + chr(39) + 's J)' if d == claims.paper_direction else ''}" for d in claims.directions],
        fontsize=10,
        weight="bold",
    )
    top.tick_params(length=0)
    if main is not None:
        d, h = claims.directions.index(main[0]), int(np.argmin(np.abs(claims.heights - main[1])))
        ax.add_patch(Rectangle((d * n_h + h - 0.5, -0.5), 1, n_claims, fill=False, lw=2.5, ec="#1d4ed8"))
    ax.set_xlabel(
        "plane height z. Green: the claim holds; red: it fails; grey: no usable point. Trend: Spearman rho of "
        "the index with the distance from the centre; design: change of the plane's mean kinematic sensitivity "
        "from -10 % to +10 % of the link" + ("; framed: the study's main plane" if main is not None else ""),
        fontsize=8,
    )
    ax.set_title(f"{robot}: the paper's claims by Jacobian direction (forward: dp/dq, inverse: dq/dp) and plane height")
    return fig


def direction_height_maps(
    planes: Mapping[tuple[str, float], SensitivityMap],
    claims: ClaimTable,
    index: str,
    n: int,
    robot: str,
    units: Mapping[str, str] | None = None,
) -> Figure:
    """One index over every plane: a row per Jacobian direction, a column per height. Each panel's
    colours span its own range (given in its title, in ``units[direction]``), as the paper
    normalises each map; the title says whether the paper's trend claim holds there."""
    from scipy.stats import spearmanr

    directions = list(claims.directions)
    heights = list(claims.heights)
    fig = Figure(figsize=(3.0 * len(heights), 3.25 * len(directions) + 0.9), layout="constrained")
    axes = fig.subplots(len(directions), len(heights), squeeze=False)
    row_claim = [c for c, s in enumerate(claims.subjects) if s == index and claims.kinds[c] == "trend"]
    for d, direction in enumerate(directions):
        unit = (units or {}).get(direction, "")
        for h, z in enumerate(heights):
            m = planes[direction, float(z)]
            ax = axes[d, h]
            x = m.points[:, 0].reshape(n, n) * MM
            y = m.points[:, 1].reshape(n, n) * MM
            v = m.values[index].reshape(n, n)
            finite = np.isfinite(v)
            title = f"z = {z * MM:g} mm"
            held = True
            if finite.sum() > 2:
                lo, hi = float(np.nanmin(v)), float(np.nanmax(v))
                if hi > lo:
                    ax.contourf(x, y, v, levels=np.linspace(lo, hi, 21), cmap="viridis")
                else:
                    ax.contourf(x, y, np.where(finite, 0.0, np.nan), levels=[-1, 1], cmap="viridis")
                title += f": {lo:.3g} .. {hi:.3g} {unit}".rstrip()
                if row_claim:
                    c = row_claim[0]
                    held = bool(claims.holds[c, d, h])
                    title += f"\nrho {claims.values[c, d, h]:+.2f}, the claim {'holds' if held else 'fails'}"
                else:
                    r = np.hypot(m.points[:, 0], m.points[:, 1])
                    ok = np.isfinite(m.values[index])
                    title += f"\nrho {float(spearmanr(r[ok], m.values[index][ok]).statistic):+.2f} (no claim)"
            else:
                title += "\nno usable point"
            ax.set_title(title, fontsize=8.5, color="k" if held else "#b91c1c")
            ax.set_xlim(float(x.min()), float(x.max()))
            ax.set_ylim(float(y.min()), float(y.max()))
            ax.set_aspect("equal")
            ax.tick_params(labelsize=7)
            if h == 0:
                ax.set_ylabel(f"{direction}\ny [mm]", fontsize=9, weight="bold")
            if d == len(directions) - 1:
                ax.set_xlabel("x [mm]", fontsize=8)
    claim = f"; the paper: {claims.claims[row_claim[0]]}" if row_claim else ""
    fig.suptitle(
        f"{robot}: {index.replace('_', ' ')} by Jacobian direction (forward: dp/dq, inverse: dq/dp) and plane "
        f"height{claim}\neach panel coloured over its own range (dark: low, yellow: high); blank: not usable",
        fontsize=11,
    )
    return fig
