"""Each parameter's part of the error: of the worst case, and of the variance.

Pure math, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Contributions:
    """Per parameter (k,).

    Attributes:
        worst_case: its first-order part of the worst error at the workspace's worst pose,
            along the error's direction [m]: ``n . (g_i (c_i + s_i w_i))``; the parts add up
            to the first-order worst error.
        percent_variance: its share of the error variance summed over the workspace [%].
        rank: 1 for the parameter with the largest worst-case part, 2 for the next, ...
        pose: the index of the worst pose.
    """

    worst_case: np.ndarray
    percent_variance: np.ndarray
    rank: np.ndarray
    pose: int


def contributions(
    g: np.ndarray,
    centre: np.ndarray,
    half_width: np.ndarray,
    signs: np.ndarray,
    error: np.ndarray,
    variance_parts: np.ndarray,
) -> Contributions:
    """Contributions from first-order Jacobians ``g`` (N, 3, k), the worst corners ``signs``
    (N, k), the exact worst errors (N,) [m] and the variance parts (N, k) [m^2]."""
    pose = int(np.nanargmax(error))
    deviation = centre + signs[pose] * half_width
    columns = g[pose, :3] * deviation[None, :]  # (3, k)
    total = columns.sum(axis=1)
    direction = total / max(float(np.linalg.norm(total)), 1e-300)
    worst = direction @ columns
    summed = variance_parts.sum(axis=0)
    percent = 100.0 * summed / max(float(summed.sum()), 1e-300)
    order = np.argsort(-worst, kind="stable")
    rank = np.empty(len(worst), dtype=int)
    rank[order] = np.arange(1, len(worst) + 1)
    return Contributions(worst, percent, rank, pose)
