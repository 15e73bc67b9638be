"""Every corner of a tolerance box under a linear map in Gray-code order (compiled, parallel over
poses): the smallest generators' ``2^INNER`` sums tabulated, a whole table skipped where a bound
of its largest error stays under the threshold (see ``search``).
"""

from __future__ import annotations

import numba
import numpy as np

from deltatol.analysis.corners.kept import finish

#: the lowest generators whose 2^INNER sign combinations are tabulated per pose (Gray walk)
INNER = 7


def flip_order(bits: int) -> np.ndarray:
    """Which generator flips at each step of a Gray-code walk over ``2^bits`` corners."""
    t = np.arange(1, 1 << bits, dtype=np.int64)
    return np.asarray(np.log2(t & -t).astype(np.int64))


@numba.njit(parallel=True, cache=True, fastmath=True)
def _gray_kernel(
    z: np.ndarray, g0: np.ndarray, floor_sq: np.ndarray, flips: np.ndarray, inner: int, keep: int, symmetric: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Per pose, every corner with ``|g0 + z s|^2 >= floor_sq`` (up to ``keep``, and how many
    there are), codes with bit i set for s_i = +1. The lowest ``inner`` generators are
    tabulated; a Gray-code walk flips the others, skipping a table whose bound is under the
    floor; with ``symmetric`` the last sign stays +1."""
    n, _, k = z.shape
    m_inner = 1 << inner
    codes = np.zeros((n, keep), dtype=np.int64)
    best = np.full((n, keep), -1.0)
    used = np.zeros(n, dtype=np.int64)
    for p in numba.prange(n):
        t0 = np.zeros(m_inner)
        t1 = np.zeros(m_inner)
        t2 = np.zeros(m_inner)
        buf = np.empty(m_inner)
        for m in range(m_inner):
            for i in range(inner):
                sgn = 1.0 if (m >> i) & 1 else -1.0
                t0[m] += sgn * z[p, 0, i]
                t1[m] += sgn * z[p, 1, i]
                t2[m] += sgn * z[p, 2, i]
        table_max = 0.0
        for m in range(m_inner):
            table_max = max(table_max, t0[m] * t0[m] + t1[m] * t1[m] + t2[m] * t2[m])
        slack = 1e-9 * (table_max + floor_sq[p])  # rounding room of the bound
        signs = -np.ones(k)
        code = 0
        if symmetric:
            signs[k - 1] = 1.0
            code = 1 << (k - 1)
        o0, o1, o2 = g0[p, 0], g0[p, 1], g0[p, 2]
        for i in range(inner, k):
            o0 += signs[i] * z[p, 0, i]
            o1 += signs[i] * z[p, 1, i]
            o2 += signs[i] * z[p, 2, i]
        kept_sq = best[p]
        kept_code = codes[p]
        floor = floor_sq[p]
        count = 0
        for t in range(flips.shape[0] + 1):
            if t > 0:
                i = inner + flips[t - 1]
                sgn = -signs[i]
                signs[i] = sgn
                code ^= 1 << i
                o0 += 2.0 * sgn * z[p, 0, i]
                o1 += 2.0 * sgn * z[p, 1, i]
                o2 += 2.0 * sgn * z[p, 2, i]
            bound = o0 * o0 + o1 * o1 + o2 * o2 + table_max + slack
            for i in range(inner):
                bound += 2.0 * abs(o0 * z[p, 0, i] + o1 * z[p, 1, i] + o2 * z[p, 2, i])
            if bound < floor:
                continue
            top = -1.0
            for m in range(m_inner):  # branch-free: vectorised
                e0 = o0 + t0[m]
                e1 = o1 + t1[m]
                e2 = o2 + t2[m]
                sq = e0 * e0 + e1 * e1 + e2 * e2
                buf[m] = sq
                top = max(top, sq)
            if top >= floor:
                for m in range(m_inner):
                    if buf[m] >= floor:
                        if count < keep:
                            kept_sq[count] = buf[m]
                            kept_code[count] = code | m
                        else:  # full: the largest stay
                            low = 0
                            for r in range(1, keep):
                                if kept_sq[r] < kept_sq[low]:
                                    low = r
                            if buf[m] > kept_sq[low]:
                                kept_sq[low] = buf[m]
                                kept_code[low] = code | m
                        count += 1
        used[p] = count
    return codes, best, used


def gray_search(
    z: np.ndarray, g0: np.ndarray, threshold: np.ndarray, margin: np.ndarray, keep: int, symmetric: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every corner in Gray-code order: those over ``threshold``, best first, and which are within
    ``margin`` of the best; (codes, squared norms, count, complete, upper bound, unresolved)."""
    k = z.shape[2]
    free = k - 1 if symmetric else k  # with g0 = 0, e(-s) = -e(s): the last sign stays +1
    inner = min(INNER, free)
    codes, sq, seen = _gray_kernel(z, g0, threshold**2, flip_order(free - inner), inner, keep, symmetric)
    return finish(codes, sq, seen, margin, np.zeros(len(z), dtype=bool), np.zeros(len(z)))
