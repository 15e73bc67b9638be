"""Statistics of the tool error: first-order (RSS) moments and Monte Carlo on the exact model.

Pure math, no I/O.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import stats

from ..tolerance import Tolerance, ToleranceSpec
from ..variants import monte_carlo
from .error_model import ErrorModel

#: z value of a two-sided 95 % interval
Z95 = float(stats.norm.ppf(0.975))


def variance(tol: Tolerance) -> float:
    """Variance [m^2 or rad^2] of one parameter's deviation under its distribution."""
    if tol.distribution == "uniform":
        return tol.half_width**2 / 3.0
    if tol.distribution == "normal":
        return tol.std**2
    a, b = (tol.lower - tol.centre) / tol.std, (tol.upper - tol.centre) / tol.std
    return float(stats.truncnorm.var(a, b, scale=tol.std))


@dataclass(frozen=True)
class Moments:
    """First-order moments of the tool-point error per pose.

    Attributes:
        mean: (N, 3) mean error [m] (the error of the box centre).
        covariance: (N, 3, 3) covariance [m^2].
        rss: (N,) root of the expected squared error, ``sqrt(|mean|^2 + trace C)`` [m].
        parts: (N, k) each parameter's variance share ``|G_i|^2 var_i`` [m^2].
    """

    mean: np.ndarray
    covariance: np.ndarray
    rss: np.ndarray
    parts: np.ndarray


def moments(g: np.ndarray, spec: ToleranceSpec) -> Moments:
    """Moments of ``e = G d`` with independent deviations ``d`` of the spec (``g``: (N, 3, k))."""
    g = g[:, :3]
    var = np.array([variance(t) for t in spec.tolerances])
    mean = g @ spec.centre
    covariance = np.einsum("ndk,k,nek->nde", g, var, g)
    parts = (g**2).sum(axis=1) * var[None, :]
    rss = np.sqrt((mean**2).sum(axis=1) + parts.sum(axis=1))
    return Moments(mean, covariance, rss, parts)


@dataclass(frozen=True)
class Probability:
    """Monte Carlo estimate of ``P(|error| <= requirement)`` per pose, with its 95 % interval.

    Attributes:
        p_within: (N,) fraction of samples within the requirement.
        p_low, p_high: (N,) Wilson score interval at 95 %.
        samples: (N,) samples solved per pose (failed solves are not counted, and reported).
        failed: (N,) samples that could not be solved.
        rms: (N,) root mean square error of the samples [m].
    """

    p_within: np.ndarray
    p_low: np.ndarray
    p_high: np.ndarray
    samples: np.ndarray
    failed: np.ndarray
    rms: np.ndarray


def wilson(successes: np.ndarray, n: np.ndarray, z: float = Z95) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of a binomial proportion (arrays)."""
    n = np.maximum(n, 1)
    p = successes / n
    centre = (p + z**2 / (2 * n)) / (1 + z**2 / n)
    half = z * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / (1 + z**2 / n)
    return np.clip(centre - half, 0.0, 1.0), np.clip(centre + half, 0.0, 1.0)


def probability(
    model: ErrorModel,
    q: np.ndarray,
    spec: ToleranceSpec,
    requirement: float,
    samples: int,
    seed: int = 0,
    chunk: int = 2_000_000,
    progress: Callable[[int], None] | None = None,
) -> Probability:
    """``P(|error| <= requirement)`` at each pose from ``samples`` seeded deviations, exact errors.

    The same ``samples`` deviation vectors serve every pose (common random numbers: the map of
    probabilities is smooth and the run reproducible). Work is cut into chunks of poses so that
    at most ``chunk`` (pose, sample) cases are in memory at once.
    """
    deviations = monte_carlo(spec, samples, seed)
    n = len(q)
    within = np.zeros(n)
    solved = np.zeros(n)
    square = np.zeros(n)
    step = max(1, chunk // samples)
    for start in range(0, n, step):
        rows = slice(start, min(n, start + step))
        count = rows.stop - rows.start
        errors, ok = model.exact(q[rows], np.broadcast_to(deviations, (count, samples, len(spec))))
        norms = np.linalg.norm(errors[:, :, :3], axis=2)
        within[rows] = np.where(ok, norms <= requirement, False).sum(axis=1)
        solved[rows] = ok.sum(axis=1)
        square[rows] = np.where(ok, norms**2, 0.0).sum(axis=1)
        if progress is not None:
            progress(count)
    low, high = wilson(within, solved)
    return Probability(
        p_within=within / np.maximum(solved, 1),
        p_low=low,
        p_high=high,
        samples=solved.astype(int),
        failed=(samples - solved).astype(int),
        rms=np.sqrt(square / np.maximum(solved, 1)),
    )
