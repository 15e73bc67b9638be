"""Figures of a tolerance allocation: pure functions of an
:class:`~deltatol.analysis.allocation.Allocation` to matplotlib figures (the object API).

- :func:`tolerances_figure`: per parameter, the allocated tolerance beside the uniform and the
  proportional (eq. 4) ones that meet the same requirement [um or urad], with the totals.
- :func:`workspace_figure`: the workspace's nominal tool points coloured by how close each pose
  comes to the requirement (certified worst case over the requirement, or the Monte Carlo
  lower bound of the probability); the binding poses marked.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine

from deltatol.analysis.allocation import STATISTICAL, Allocation

UM = 1e6
MM = 1e3
#: at most this many points in the scatter (evenly strided; the binding poses are always kept)
SCATTER_LIMIT = 8000


def tolerances_figure(allocation: Allocation) -> Figure:
    """Grouped bars: allocated, uniform and proportional half-widths per parameter (log scale)."""
    designs = {"allocated": allocation.design, **allocation.comparison}
    names = allocation.names
    fig = Figure(figsize=(max(6.0, 0.55 * len(names) + 2.5), 4.2), layout=ConstrainedLayoutEngine())
    ax = fig.add_subplot()
    x = np.arange(len(names))
    width = 0.8 / len(designs)
    for j, (rule, design) in enumerate(designs.items()):
        if design is None:
            continue
        label = f"{rule} (cost {design.total_cost:.4g})"
        lower, upper = design.lower * UM, design.upper * UM
        if np.allclose(lower, -upper):
            ax.bar(x + (j - (len(designs) - 1) / 2) * width, upper, width, label=label)
        else:  # asymmetric: the zone from lower to upper around the nominal
            ax.bar(x + (j - (len(designs) - 1) / 2) * width, upper - lower, width, bottom=lower, label=label)
    ax.axhline(0.0, color="0.3", linewidth=0.6)
    ax.set_xticks(x, names, rotation=60, ha="right", fontsize=8)
    ax.set_ylabel("tolerance [um or urad]\n(half-width; zone if asymmetric)")
    req = allocation.requirement
    what = (
        f"P(|e| <= {req.limit * 1e3:g} mm) >= {req.probability}"
        if req.kind == STATISTICAL
        else f"worst case <= {req.limit * 1e3:g} mm"
    )
    ax.set_title(f"{allocation.robot.name}: tolerances meeting {what} over {len(allocation.q)} poses", fontsize=10)
    ax.legend(fontsize=8)
    return fig


def workspace_figure(allocation: Allocation) -> Figure:
    """3-D scatter of the nominal tool points [mm] coloured by closeness to the requirement."""
    cert = allocation.design.certificate
    req = allocation.requirement
    if req.kind == STATISTICAL:
        values = np.asarray(cert.p_low, dtype=float)
        label = "Monte Carlo P lower bound (95 %)"
        cmap = "viridis_r"
    else:
        values = np.where(cert.exact, cert.error, cert.bound) / req.limit
        label = "certified worst case / requirement (bound where ruled out)"
        cmap = "viridis"
    n = len(values)
    keep = np.union1d(np.arange(0, n, max(1, n // SCATTER_LIMIT)), allocation.binding)
    p = allocation.points[keep] * MM
    fig = Figure(figsize=(7.0, 5.6), layout=ConstrainedLayoutEngine())
    ax = fig.add_subplot(projection="3d")
    sc = ax.scatter(p[:, 0], p[:, 1], p[:, 2], c=values[keep], cmap=cmap, s=6)
    b = allocation.points[allocation.binding] * MM
    if len(b):
        ax.scatter(b[:, 0], b[:, 1], b[:, 2], facecolors="none", edgecolors="red", s=40, label="binding poses")
        ax.legend(fontsize=8, loc="upper left")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    fig.colorbar(sc, ax=ax, shrink=0.7, label=label)
    ax.set_title(f"{allocation.robot.name}: how close each pose comes to the requirement", fontsize=10)
    return fig


def figures(allocation: Allocation) -> dict[str, Figure]:
    """The allocation's figures by file name."""
    return {"tolerances.png": tolerances_figure(allocation), "workspace.png": workspace_figure(allocation)}
