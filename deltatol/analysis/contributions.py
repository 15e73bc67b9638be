"""Each parameter's part of the error: of the worst case, and of the variance.

The ranking is on each parameter's first-order effect alone at its worse bound, ``|g_i| (|c_i| +
w_i)``, at the worst pose (the largest over the poses tied with it, within ``TIE``): it does not
depend on which of several equally worst corners (or poses) the search reported, and it bounds
what the parameter can add to the worst error (first order: ``max|a + b| - max|a| <= max|b|``).
Pure math, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: poses whose worst error is within this fraction of the largest are tied with the worst pose
#: (symmetric copies agree to rounding, ~1e-15; a person cannot tell 1 ppm apart)
TIE = 1e-6


@dataclass(frozen=True)
class Contributions:
    """Per parameter (k,).

    Attributes:
        worst_case: its first-order part of the worst error at the worst pose ``pose``, along
            the error's direction, at the corner the search reported [m]: ``n . (g_i (c_i +
            s_i w_i))``; the parts add up to the first-order worst error. Where several corners
            are equally worst (a symmetric pose) it follows the one reported: rank on ``effect``.
        percent_variance: its share of the error variance summed over the whole workspace [%].
        rank: 1 for the parameter with the largest ``effect``, 2 for the next, ... (effects
            equal to 1 ppb of the largest in the order of the parameters).
        pose: the index of the worst pose (the first of the tied ones).
        effect: its first-order effect alone at the worst pose [m]: the length of the tool
            point's move by the parameter at its worse bound, ``|g_i| (|c_i| + w_i)``, the
            largest over the poses tied with ``pose`` (``tied``); whichever corner is worst.
        tied: the indices of the poses whose worst error is within ``TIE`` of the largest.
    """

    worst_case: np.ndarray
    percent_variance: np.ndarray
    rank: np.ndarray
    pose: int
    effect: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tied: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


def contributions(
    g: np.ndarray,
    centre: np.ndarray,
    half_width: np.ndarray,
    signs: np.ndarray,
    error: np.ndarray,
    variance_parts: np.ndarray,
) -> Contributions:
    """Contributions from first-order Jacobians ``g`` (N, 3, k), the box ``centre +- half_width``
    (k,) [m or rad], the worst corners ``signs`` (N, k), the exact worst errors (N,) [m] and the
    variance parts (N, k) [m^2]."""
    pose = int(np.nanargmax(error))
    largest = float(error[pose])
    tied = np.flatnonzero(error >= largest - TIE * abs(largest))
    reach = np.abs(centre) + half_width
    effect = (np.linalg.norm(g[tied, :3], axis=1) * reach[None, :]).max(axis=0)
    deviation = centre + signs[pose] * half_width
    columns = g[pose, :3] * deviation[None, :]  # (3, k)
    total = columns.sum(axis=1)
    direction = total / max(float(np.linalg.norm(total)), 1e-300)
    worst = direction @ columns
    summed = variance_parts.sum(axis=0)
    percent = 100.0 * summed / max(float(summed.sum()), 1e-300)
    # effects equal to 1 ppb (symmetric parameters, equal but for rounding) rank in the parameters' order
    scale = max(float(effect.max(initial=0.0)), 1e-300)
    order = np.argsort(-np.round(effect / scale, 9), kind="stable")
    rank = np.empty(len(worst), dtype=int)
    rank[order] = np.arange(1, len(worst) + 1)
    return Contributions(worst, percent, rank, pose, effect, tied)
