"""Statistics of the tool error: first-order (RSS) moments and Monte Carlo on the exact model.

Monte Carlo decides each (pose, sample) on the exact model. Where the model gives its second
derivatives (``hessian``) and solves rows (``exact_rows``), a sample's exact error is known
to within ``rho(d) = SAFETY * 1/2 |H~|_2 |d~|^2`` of its first-order one (``d~`` the deviation
over each parameter's standard deviation, ``|H~|_2`` the spectral norms of the scaled
Hessian's components): a sample whose first-order error is farther than that from the
requirement is decided by it (compiled, no solve), the others are solved exactly. Otherwise
every sample is solved. Pure math, no I/O.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from deltatol.analysis.chunks import ChunkMap, InProcess, pose_step
from deltatol.analysis.error_model import REMAINDER_FLOOR, REMAINDER_SAFETY, ErrorModel
from deltatol.tolerance.spec import Tolerance, ToleranceSpec
from deltatol.tolerance.variants import monte_carlo

#: z value of a two-sided 95 % interval, ``scipy.stats.norm.ppf(0.975)`` (a constant: scipy.stats
#: costs 1-3 s to import, and only truncated normal tolerances need it)
Z95 = 1.959963984540054


def variance(tol: Tolerance) -> float:
    """Variance [m^2 or rad^2] of one parameter's deviation under its distribution."""
    if tol.distribution == "uniform":
        return tol.half_width**2 / 3.0
    if tol.distribution == "normal":
        return tol.std**2
    from scipy import stats  # here: its import costs 1-3 s that other distributions do not need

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
    var = np.array([variance(t) for t in spec.tolerances])
    g = np.asarray(g, dtype=float)
    # a job of up to NUMPY_MOMENTS entries takes numpy's path: no compile on a first run (6-13 s
    # on 2 loaded cores) and faster too (the parallel kernel's start is about 0.1 s)
    small = g.shape[0] * g.shape[2] <= NUMPY_MOMENTS
    mean, covariance, parts = (_moments_numpy if small else _moments)(g, np.asarray(spec.centre, dtype=float), var)
    rss = np.sqrt((mean**2).sum(axis=1) + parts.sum(axis=1))
    return Moments(mean, covariance, rss, parts)


#: poses x parameters up to which :func:`moments` runs numpy's path, not the compiled kernel
#: (the kernel is faster beyond: 0.29 s against 0.82 s at 10^5 poses x 50 parameters)
NUMPY_MOMENTS = 1_000_000
#: poses per block of numpy's path: temporaries of ``3 k`` floats a pose stay small
_BLOCK = 1 << 14


def _moments_numpy(g: np.ndarray, centre: np.ndarray, var: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_moments` by numpy, in blocks of :data:`_BLOCK` poses."""
    n, _, k = g.shape
    mean, covariance, parts = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, k))
    for start in range(0, n, _BLOCK):
        rows = slice(start, start + _BLOCK)
        g3 = g[rows, :3]
        weighted = g3 * var
        mean[rows] = g3 @ centre
        covariance[rows] = weighted @ g3.transpose(0, 2, 1)
        parts[rows] = np.einsum("pjk,pjk->pk", weighted, g3)
    return mean, covariance, parts


@numba.njit(parallel=True, cache=True)
def _moments(
    g: np.ndarray, centre: np.ndarray, var: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Per pose of ``g`` (N, >= 3, k), its point rows: ``G c`` (N, 3), ``G diag(var) G^T``
    (N, 3, 3) and ``|G_i|^2 var_i`` (N, k), in one pass (no (N, 3, k) temporaries)."""
    n, _, k = g.shape
    mean = np.zeros((n, 3))
    covariance = np.zeros((n, 3, 3))
    parts = np.zeros((n, k))
    for p in numba.prange(n):
        for i in range(k):
            a, b, c = g[p, 0, i], g[p, 1, i], g[p, 2, i]
            v = var[i]
            mean[p, 0] += a * centre[i]
            mean[p, 1] += b * centre[i]
            mean[p, 2] += c * centre[i]
            covariance[p, 0, 0] += a * a * v
            covariance[p, 0, 1] += a * b * v
            covariance[p, 0, 2] += a * c * v
            covariance[p, 1, 1] += b * b * v
            covariance[p, 1, 2] += b * c * v
            covariance[p, 2, 2] += c * c * v
            parts[p, i] = (a * a + b * b + c * c) * v
        covariance[p, 1, 0] = covariance[p, 0, 1]
        covariance[p, 2, 0] = covariance[p, 0, 2]
        covariance[p, 2, 1] = covariance[p, 1, 2]
    return mean, covariance, parts


@dataclass(frozen=True)
class Probability:
    """Monte Carlo estimate of ``P(|error| <= requirement)`` per pose, with its 95 % interval.

    Attributes:
        p_within: (N,) fraction of samples within the requirement (NaN where none was solved).
        p_low, p_high: (N,) Wilson score interval at 95 % (``p_low <= p_within <= p_high``).
        samples: (N,) samples decided per pose (failed solves are not counted, and reported).
        failed: (N,) samples whose exact solve failed.
        rms: (N,) root mean square error of the samples [m] (a sample decided by the bound
            enters with its first-order error, within its remainder bound of the exact one).
        solved: (N,) samples solved exactly (the others were decided by the bound).
    """

    p_within: np.ndarray
    p_low: np.ndarray
    p_high: np.ndarray
    samples: np.ndarray
    failed: np.ndarray
    rms: np.ndarray
    solved: np.ndarray


def wilson(successes: np.ndarray, n: np.ndarray, z: float = Z95) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of a binomial proportion (arrays): ``0 <= low <= p <= high <= 1``,
    ``high = 1`` where every trial succeeded and ``low = 0`` where none did (as the interval is
    in exact arithmetic: rounding alone gave ``high = 1 - 1e-16`` at ``p = 1``); NaN where ``n = 0``."""
    successes = np.asarray(successes, dtype=float)
    n = np.asarray(n, dtype=float)
    m = np.maximum(n, 1.0)
    p = successes / m
    centre = (p + z**2 / (2 * m)) / (1 + z**2 / m)
    half = z * np.sqrt(p * (1 - p) / m + z**2 / (4 * m**2)) / (1 + z**2 / m)
    low = np.minimum(np.clip(centre - half, 0.0, 1.0), p)
    high = np.maximum(np.clip(centre + half, 0.0, 1.0), p)
    low = np.where(successes <= 0, 0.0, low)
    high = np.where(successes >= n, 1.0, high)
    none = n <= 0
    return np.where(none, np.nan, low), np.where(none, np.nan, high)


def probability(
    model: ErrorModel,
    q: np.ndarray,
    spec: ToleranceSpec,
    requirement: float,
    samples: int,
    seed: int = 0,
    chunk: int = 2_000_000,
    progress: Callable[[int], None] | None = None,
    map_chunks: ChunkMap | None = None,
) -> Probability:
    """``P(|error| <= requirement)`` at each pose from ``samples`` seeded deviations, exact errors.

    The same ``samples`` deviation vectors serve every pose (common random numbers: the map of
    probabilities is smooth and the run reproducible). Work is cut into chunks of poses so that
    at most ``chunk`` (pose, sample) cases are in memory at once. ``map_chunks`` runs the
    chunks of the solve-every-sample path (default: in this process, one after the other);
    each chunk's result depends only on its poses and the deviations, so the result is the
    same whoever runs them.
    """
    deviations = monte_carlo(spec, samples, seed)
    if hasattr(model, "hessian") and hasattr(model, "exact_rows"):
        return _classified(model, q, spec, requirement, deviations, chunk, progress)
    run = InProcess(model) if map_chunks is None else map_chunks
    n = len(q)
    within = np.zeros(n)
    solved = np.zeros(n)
    square = np.zeros(n)
    step = pose_step(n, max(1, chunk // samples), run.parts)
    starts = range(0, n, step)
    fn = functools.partial(_plain_chunk, deviations=deviations, requirement=float(requirement))
    for i, (w, s, sq) in run(fn, [q[start : start + step] for start in starts]):
        rows = slice(starts[i], min(n, starts[i] + step))
        within[rows], solved[rows], square[rows] = w, s, sq
        if progress is not None:
            progress(rows.stop - rows.start)
    return _result(within, solved, square, samples, np.full(n, samples))


def _plain_chunk(
    model: ErrorModel, q: np.ndarray, deviations: np.ndarray, requirement: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per pose of ``q``: samples within the requirement, samples solved, sum of squared errors [m^2]."""
    count, samples = len(q), len(deviations)
    errors, ok = model.exact(q, np.broadcast_to(deviations, (count, samples, deviations.shape[1])))
    norms = np.linalg.norm(errors[:, :, :3], axis=2)
    within = np.where(ok, norms <= requirement, False).sum(axis=1)
    return within.astype(float), ok.sum(axis=1).astype(float), np.where(ok, norms**2, 0.0).sum(axis=1)


def _result(
    within: np.ndarray, decided: np.ndarray, square: np.ndarray, samples: int, solved: np.ndarray
) -> Probability:
    low, high = wilson(within, decided)
    return Probability(
        p_within=np.where(decided > 0, within / np.maximum(decided, 1), np.nan),  # no sample decided: unknown
        p_low=low,
        p_high=high,
        samples=decided.astype(int),
        failed=(samples - decided).astype(int),
        rms=np.sqrt(square / np.maximum(decided, 1)),
        solved=np.asarray(solved).astype(int),
    )


#: poses whose scaled Hessians are held at once
_HESSIAN_POSES = 2048


def _classified(
    model: ErrorModel,
    q: np.ndarray,
    spec: ToleranceSpec,
    requirement: float,
    deviations: np.ndarray,
    chunk: int,
    progress: Callable[[int], None] | None,
) -> Probability:
    """Monte Carlo decided by the remainder bound where it can, solved exactly elsewhere."""
    n, samples = len(q), len(deviations)
    scale = np.array([max(np.sqrt(variance(t)), abs(t.centre), 1e-12) for t in spec.tolerances])
    scaled = deviations / scale
    radius = np.ascontiguousarray((scaled**2).sum(axis=1))  # |d~|^2 per sample
    g = np.ascontiguousarray(model.linear(q)[:, :3])
    curvature = np.empty(n)  # SAFETY * 1/2 * |(|H~_c|_2)_c| per pose
    for lo in range(0, n, _HESSIAN_POSES):
        h = model.hessian(q[lo : lo + _HESSIAN_POSES])[:, :3] * scale[:, None] * scale[None, :]  # type: ignore[attr-defined]
        h = np.nan_to_num(0.5 * (h + np.swapaxes(h, 2, 3)), nan=np.inf)
        finite = np.isfinite(h).all(axis=(1, 2, 3))
        norms = np.full(h.shape[:2], np.inf)
        norms[finite] = np.abs(np.linalg.eigvalsh(h[finite])).max(axis=-1)
        curvature[lo : lo + len(h)] = REMAINDER_SAFETY * 0.5 * np.linalg.norm(norms, axis=1)
    dev = np.ascontiguousarray(deviations)
    within = np.zeros(n)
    decided = np.zeros(n)
    square = np.zeros(n)
    solved = np.zeros(n)
    step = max(1, chunk // samples)
    for start in range(0, n, step):
        rows = np.arange(start, min(n, start + step))
        sure, sq, unsure = _decide(g[rows], dev, radius, curvature[rows], float(requirement), REMAINDER_FLOOR)
        pose, sample = np.nonzero(unsure)
        errors, ok = model.exact_rows(q[rows], pose, dev[sample])  # type: ignore[attr-defined]
        norms = np.linalg.norm(errors[:, :3], axis=1)
        within[rows] = sure + np.bincount(pose[ok], weights=norms[ok] <= requirement, minlength=len(rows))
        decided[rows] = samples - np.bincount(pose[~ok], minlength=len(rows))
        square[rows] = sq + np.bincount(pose[ok], weights=norms[ok] ** 2, minlength=len(rows))
        solved[rows] = np.bincount(pose, minlength=len(rows))
        if progress is not None:
            progress(len(rows))
    return _result(within, decided, square, samples, solved)


@numba.njit(parallel=True, cache=True, fastmath={"contract", "reassoc", "nsz", "arcp"})  # NaN/inf checks stay
def _decide(
    g: np.ndarray,
    dev: np.ndarray,
    radius: np.ndarray,
    curvature: np.ndarray,
    requirement: float,
    floor: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Per pose: samples surely within the requirement, the sum of squared first-order errors
    of the decided samples, and which samples the bound cannot decide (P, S)."""
    p_n, _, k = g.shape
    s_n = dev.shape[0]
    dev_t = np.ascontiguousarray(dev.T)  # (k, S): the sample loop runs along memory
    sure = np.zeros(p_n)
    square = np.zeros(p_n)
    unsure = np.zeros((p_n, s_n), dtype=np.bool_)
    for p in numba.prange(p_n):
        e0 = np.zeros(s_n)
        e1 = np.zeros(s_n)
        e2 = np.zeros(s_n)
        for i in range(k):
            a, b, c = g[p, 0, i], g[p, 1, i], g[p, 2, i]
            row = dev_t[i]
            for s in range(s_n):
                d = row[s]
                e0[s] += a * d
                e1[s] += b * d
                e2[s] += c * d
        count = 0.0
        total = 0.0
        for s in range(s_n):
            sq = e0[s] * e0[s] + e1[s] * e1[s] + e2[s] * e2[s]
            size = np.sqrt(sq)
            rho = curvature[p] * radius[s] + floor
            if abs(size - requirement) <= rho or not (size < np.inf) or not (rho < np.inf):
                unsure[p, s] = True
            else:
                total += sq
                if size < requirement:
                    count += 1.0
        sure[p] = count
        square[p] = total
    return sure, square, unsure
