"""The worst corners of a tolerance box under a linear map, with a proof.

Under first-order propagation a pose's error at the corner ``s`` in ``{-1, 1}^k`` of the box
``c +- w`` is ``e(s) = g0 + Z s`` (``g0 = G c``, ``Z = G diag(w)``). The exact error differs
from it by a remainder ``|r(s)| <= rho`` (a second-order bound). Every corner whose linear
error comes within ``2 rho`` of the largest linear error is a candidate: a corner below that
cannot be the exact worst one (its exact error is below ``L* - rho``, and the linear worst
corner's is above). Re-solving the candidates exactly proves the worst corner.

Up to ``BRUTE_FORCE_MAX_PARAMETERS`` parameters, every corner is visited in Gray-code order
(one generator flips per step: six flops), compiled with numba and parallel over poses;
with ``g0 = 0`` (symmetric bounds) half the corners suffice. Beyond that, every vertex of the
zonotope is a candidate (the largest linear error is at one, so it is exact), but corners
that are not vertices may come within the margin too: the result is then labelled unproven,
its exact worst error within ``2 rho`` of the reported one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from . import worst_case
from .errors import InvalidParameterError

#: largest number of parameters whose 2^k corners are all visited (2^15 steps per pose with
#: symmetric bounds); beyond, the zonotope's vertices (8 C(k, 2) candidates) are enumerated
BRUTE_FORCE_MAX_PARAMETERS = 16
#: corners kept per pose (candidates within the margin of the linear maximum); poses with
#: more are searched again keeping more, up to the last figure
KEEP = (32, 512, 4096)


@dataclass(frozen=True)
class CornerSearch:
    """Candidates for the worst corner at each pose.

    Attributes:
        signs: (N, C, k) candidate corners (+-1), best linear error first; padded with the best
            (C is the largest count over the poses).
        linear: (N, C) their linear error norms [m or rad]; NaN where padded.
        count: (N,) how many candidates are real (within the margin of the linear maximum).
        complete: (N,) True where the candidates are every corner within the margin (the
            worst corner is proven once they are re-solved exactly); False where more corners
            lie within the margin than were kept, or where the corners were not all visited.
        upper_bound: (N,) an upper bound of the largest linear error [m or rad].
    """

    signs: np.ndarray
    linear: np.ndarray
    count: np.ndarray
    complete: np.ndarray
    upper_bound: np.ndarray


def search(z: np.ndarray, g0: np.ndarray, margin: np.ndarray | float) -> CornerSearch:
    """Corners whose linear error ``|g0 + z s|`` is within ``margin`` of the maximum, per pose.

    Args:
        z: (N, d, k) scaled parameter Jacobians ``G diag(w)``.
        g0: (N, d) error at the box centre, ``G c``.
        margin: (N,) or scalar allowance [same unit], typically twice the remainder bound.
    """
    z = np.ascontiguousarray(z, dtype=float)
    n, d, k = z.shape
    g0 = np.ascontiguousarray(np.broadcast_to(g0, (n, d)), dtype=float)
    margins = np.ascontiguousarray(np.broadcast_to(np.asarray(margin, dtype=float), (n,)))
    if k < 1:
        raise InvalidParameterError("parameters", k, "name at least one toleranced parameter")
    if d != 3:
        raise InvalidParameterError("z", z.shape, "3-D errors (a position or a rotation): shape (N, 3, k)")
    if k <= BRUTE_FORCE_MAX_PARAMETERS:
        symmetric = bool(np.all(g0 == 0.0))
        codes, sq, count, complete = _gray_search(z, g0, margins, KEEP[0], symmetric)
        for keep in KEEP[1:]:
            again = np.flatnonzero(~complete)
            if not again.size:
                break
            more = _gray_search(z[again], g0[again], margins[again], keep, symmetric)
            codes = np.pad(codes, ((0, 0), (0, keep - codes.shape[1])), mode="edge")
            sq = np.pad(sq, ((0, 0), (0, keep - sq.shape[1])), mode="edge")
            codes[again], sq[again], count[again], complete[again] = more
        width = int(count.max())
        codes, sq = codes[:, :width], sq[:, :width]
        signs = ((codes[:, :, None] >> np.arange(k)) & 1) * 2.0 - 1.0
        linear = np.sqrt(sq)
        if symmetric:  # each kept corner stands for its mirror too: same linear error, own exact one
            signs = np.stack([signs, -signs], axis=2).reshape(n, 2 * width, k)
            linear = np.repeat(linear, 2, axis=1)
            count = 2 * count
        linear[np.arange(linear.shape[1])[None, :] >= count[:, None]] = np.nan
        return CornerSearch(signs, linear, count, complete, linear[:, 0].copy())
    return _vertex_search(z, g0)


def _vertex_search(z: np.ndarray, g0: np.ndarray) -> CornerSearch:
    """Every zonotope vertex: the largest linear error exactly; unproven beyond it."""
    n, _, k = z.shape
    best = np.empty((n, 1, k))
    linear = np.empty((n, 1))
    for start in range(0, n, 256):  # bounded memory: 8 C(k, 2) candidates per pose
        rows = slice(start, min(n, start + 256))
        cands = worst_case.candidate_signs(z[rows])
        norms = np.linalg.norm(g0[rows, None, :] + np.einsum("ndk,nmk->nmd", z[rows], cands), axis=2)
        top = np.argmax(norms, axis=1)
        best[rows, 0] = np.take_along_axis(cands, top[:, None, None], axis=1)[:, 0]
        linear[rows, 0] = np.take_along_axis(norms, top[:, None], axis=1)[:, 0]
    return CornerSearch(best, linear, np.ones(n, dtype=np.int64), np.zeros(n, dtype=bool), linear[:, 0].copy())


def support_bound(z: np.ndarray, g0: np.ndarray, directions: int = 4000) -> np.ndarray:
    """(N,) an upper bound of ``max_s |g0 + z s|`` from the support function.

    ``max_s |e| = max_n h(n)`` over unit ``n`` with ``h(n) = n.g0 + sum_i |n.z_i|``; ``h`` is
    Lipschitz with constant ``|g0| + sum_i |z_i|``, so its maximum over a Fibonacci sphere of
    directions plus that constant times the sphere's covering radius bounds it (3-D only).
    """
    d = z.shape[1]
    if d != 3:
        return np.linalg.norm(g0, axis=1) + np.linalg.norm(z, axis=1).sum(axis=1)
    i = np.arange(directions) + 0.5
    polar = np.arccos(1 - 2 * i / directions)
    azimuth = np.pi * (1 + 5**0.5) * i
    dirs = np.stack([np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)], axis=1)
    h = np.einsum("md,nd->nm", dirs, g0) + np.abs(np.einsum("md,ndk->nmk", dirs, z)).sum(axis=2)
    covering = 2.0 * np.sqrt(4.0 * np.pi / directions)  # generous: the Fibonacci grid's gaps are smaller
    lipschitz = np.linalg.norm(g0, axis=1) + np.linalg.norm(z, axis=1).sum(axis=1)
    return np.minimum(h.max(axis=1) + lipschitz * covering, lipschitz)


def _flip_order(bits: int) -> np.ndarray:
    """Which generator flips at each step of a Gray-code walk over ``2^bits`` corners."""
    t = np.arange(1, 1 << bits, dtype=np.int64)
    return np.log2(t & -t).astype(np.int64)


#: the lowest generators whose 2^INNER sign combinations are tabulated per pose
INNER = 7


@numba.njit(parallel=True, cache=True, fastmath=True)
def _gray_kernel(
    z: np.ndarray, g0: np.ndarray, flips: np.ndarray, inner: int, keep: int, symmetric: bool
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Per pose, the ``keep`` largest ``|g0 + z s|^2`` over the corners and their codes (bit i
    set: s_i = +1). The lowest ``inner`` generators are tabulated; a Gray-code walk flips the
    others; with ``symmetric`` the last sign stays +1."""
    n, _, k = z.shape
    m_inner = 1 << inner
    codes = np.zeros((n, keep), dtype=np.int64)
    best = np.full((n, keep), -1.0)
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
        low = 0
        floor = -1.0
        for t in range(flips.shape[0] + 1):
            if t > 0:
                i = inner + flips[t - 1]
                sgn = -signs[i]
                signs[i] = sgn
                code ^= 1 << i
                o0 += 2.0 * sgn * z[p, 0, i]
                o1 += 2.0 * sgn * z[p, 1, i]
                o2 += 2.0 * sgn * z[p, 2, i]
            top = -1.0
            for m in range(m_inner):  # branch-free: vectorised
                e0 = o0 + t0[m]
                e1 = o1 + t1[m]
                e2 = o2 + t2[m]
                sq = e0 * e0 + e1 * e1 + e2 * e2
                buf[m] = sq
                top = max(top, sq)
            if top > floor:
                for m in range(m_inner):
                    if buf[m] > floor:
                        kept_sq[low] = buf[m]
                        kept_code[low] = code | m
                        low = 0
                        for r in range(1, keep):
                            if kept_sq[r] < kept_sq[low]:
                                low = r
                        floor = kept_sq[low]
    return codes, best


def _gray_search(
    z: np.ndarray, g0: np.ndarray, margin: np.ndarray, keep: int, symmetric: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every corner in Gray-code order; the ``keep`` largest squared norms and their codes."""
    k = z.shape[2]
    free = k - 1 if symmetric else k  # with g0 = 0, e(-s) = -e(s): the last sign stays +1
    inner = min(INNER, free)
    codes, sq = _gray_kernel(z, g0, _flip_order(free - inner), inner, keep, symmetric)
    order = np.argsort(-sq, axis=1)
    codes, sq = np.take_along_axis(codes, order, axis=1), np.take_along_axis(sq, order, axis=1)
    linear = np.sqrt(np.maximum(sq, 0.0))
    within = (sq >= 0.0) & (linear >= linear[:, :1] - margin[:, None])
    count = within.sum(axis=1)
    complete = (count < keep) | (keep >= (1 << free))
    pad = ~within
    codes[pad] = np.broadcast_to(codes[:, :1], codes.shape)[pad]
    sq[pad] = np.broadcast_to(sq[:, :1], sq.shape)[pad]
    return codes, sq, count, complete
