"""The candidate corners kept per pose by the corner searches (``gray``, ``branch``): codes (bit
i: generator i at +1) and squared linear errors [unit of z, squared], the largest kept.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def keep(code: int, sq: float, kept_code: np.ndarray, kept_sq: np.ndarray, used: int) -> int:
    """Add a corner to a pose's list (no duplicates; beyond its size only counted); the new count."""
    size = kept_sq.shape[0]
    for r in range(min(used, size)):
        if kept_code[r] == code:
            return used
    if used < size:
        kept_code[used] = code
        kept_sq[used] = sq
    else:  # full: the largest stay
        low = 0
        for r in range(1, size):
            if kept_sq[r] < kept_sq[low]:
                low = r
        if sq > kept_sq[low]:
            kept_code[low] = code
            kept_sq[low] = sq
    return used + 1


def finish(
    codes: np.ndarray, sq: np.ndarray, seen: np.ndarray, margin: np.ndarray, unresolved: np.ndarray, bound: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sort each pose's corners, keep those within the margin of the best, pad with the best;
    (codes, squared norms, count, complete, upper bound, unresolved)."""
    count, upper = _finish_kernel(codes, sq, margin, unresolved, bound)  # in place: the kernels' own arrays
    keep = codes.shape[1]
    # the list keeps the largest corners: with one of them outside the margin, it holds every
    # corner within it, however many were seen
    complete = ((seen <= keep) | (count < keep)) & ~unresolved
    return codes, sq, count, complete, upper, unresolved


@numba.njit(parallel=True, cache=True)
def _finish_kernel(
    codes: np.ndarray, sq: np.ndarray, margin: np.ndarray, unresolved: np.ndarray, bound: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """In place per pose: corners sorted by squared norm (largest first), those outside the
    margin of the best (or empty, ``sq < 0``) replaced by the best; returns (count, upper)."""
    n, keep = sq.shape
    count = np.zeros(n, dtype=np.int64)
    upper = np.zeros(n)
    for p in numba.prange(n):
        for a in range(1, keep):  # insertion sort: the lists are short and mostly sorted
            key_sq, key_code = sq[p, a], codes[p, a]
            b = a - 1
            while b >= 0 and sq[p, b] < key_sq:
                sq[p, b + 1], codes[p, b + 1] = sq[p, b], codes[p, b]
                b -= 1
            sq[p, b + 1], codes[p, b + 1] = key_sq, key_code
        best = np.sqrt(max(sq[p, 0], 0.0))
        m = 0
        for a in range(keep):
            if sq[p, a] >= 0.0 and np.sqrt(max(sq[p, a], 0.0)) >= best - margin[p]:
                m += 1
            else:
                sq[p, a], codes[p, a] = sq[p, 0], codes[p, 0]
        count[p] = m
        upper[p] = max(bound[p], best) if unresolved[p] else best
    return count, upper
