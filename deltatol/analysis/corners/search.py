"""The worst corners of a tolerance box under a linear map, with a proof.

Under first-order propagation a pose's error at the corner ``s`` in ``{-1, 1}^k`` of the box
``c +- w`` is ``e(s) = g0 + Z s`` (``g0 = G c``, ``Z = G diag(w)``). The exact error differs
from it by a remainder ``|r(s)| <= rho`` (a second-order bound). Every corner whose linear
error comes within ``2 rho`` of the largest linear error is a candidate: a corner below that
cannot be the exact worst one (its exact error is below ``L* - rho``, and the linear worst
corner's is above). Re-solving the candidates exactly proves the worst corner.

A fixed-point ascent (``s <- sign(Z^T u)``, ``u <- e(s) / |e(s)|``) first finds a corner near
the maximum; its error less the margin is the threshold ``T`` every candidate must reach.

- Up to ``BRUTE_FORCE_MAX_PARAMETERS`` parameters, every corner is visited in Gray-code order
  (compiled with numba, parallel over poses): the smallest generators' ``2^INNER`` sums are
  tabulated, and a walk over the others skips a whole table when a bound of its largest
  error, ``|o|^2 + 2 sum |o . z_i| + max |t|^2``, stays under ``T^2``. With ``g0 = 0``
  (symmetric bounds) half the corners suffice.
- Beyond, a branch and bound over directions ``u`` on the sphere: the largest linear error is
  ``max_u (u . g0 + sum_i |u . z_i|)``. Each spherical triangle of a subdivided octahedron
  is bounded from above over its circumscribed cap (generators whose sign is fixed over the
  cap summed first, the others bounded one by one) and by the support function's
  interpolation from the triangle's vertices (``largest_corner``, the tighter where few
  corners' cells meet the triangle); triangles under ``T`` are dropped; a
  generator whose flip would cost more than the triangle's slack keeps its sign, and once
  at most ``ENUMERATE_MAX`` remain free their combinations are listed. Every corner within
  the margin lies in some triangle that is not dropped, so the list is complete unless a
  triangle reaches ``MAX_DEPTH`` unresolved (then the result is labelled unproven, with the
  triangle's bound as the upper bound).
- Parameters with no first-order effect at any pose (``NEGLIGIBLE``) are left out of the
  search and every sign combination of theirs is listed with each candidate (their exact
  effect may not be nil).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from deltatol.analysis.corners import zonotope as worst_case
from deltatol.analysis.corners.largest import CHILDREN, triangle_bound, unit_sum
from deltatol.analysis.corners.support import ascend, support
from deltatol.errors import InvalidParameterError

#: largest number of parameters whose 2^k corners are all visited (2^15 steps per pose with
#: symmetric bounds); beyond, the branch and bound over directions
BRUTE_FORCE_MAX_PARAMETERS = 16
#: most parameters the branch and bound takes (corners are 64-bit codes)
BRANCH_MAX_PARAMETERS = 62
#: corners kept per pose (candidates within the margin of the linear maximum); poses with
#: more are searched again keeping more, up to the last figure
KEEP = (32, 512, 4096)
#: the lowest generators whose 2^INNER sign combinations are tabulated per pose (Gray walk)
INNER = 7
#: branch and bound: free generators listed at a leaf, and the deepest subdivision
ENUMERATE_MAX = 4
MAX_DEPTH = 18  # triangles of about 4e-6 rad
#: most triangles visited per pose before the search gives up (labelled unproven)
MAX_TRIANGLES = 3_000
#: a generator under this fraction of a pose's total at every pose is null (no first-order
#: effect): its signs are listed, not searched
NEGLIGIBLE = 1e-12


@dataclass(frozen=True)
class CornerSearch:
    """Candidates for the worst corner at each pose.

    Attributes:
        signs: (N, C, k) candidate corners (+-1, int8), best linear error first; padded with
            the best (C is the largest count over the poses).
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


def search(z: np.ndarray, g0: np.ndarray, margin: np.ndarray | float, method: str = "auto") -> CornerSearch:
    """Corners whose linear error ``|g0 + z s|`` is within ``margin`` of the maximum, per pose.

    Args:
        z: (N, d, k) scaled parameter Jacobians ``G diag(w)``.
        g0: (N, d) error at the box centre, ``G c``.
        margin: (N,) or scalar allowance [same unit], typically twice the remainder bound.
        method: ``"gray"`` (every corner), ``"branch"`` (branch and bound over directions) or
            ``"auto"``: the Gray walk up to ``BRUTE_FORCE_MAX_PARAMETERS`` parameters.
    """
    if method not in ("auto", "gray", "branch"):
        raise InvalidParameterError("method", method, "auto, gray or branch")
    z = np.ascontiguousarray(z, dtype=float)
    n, d, k = z.shape
    g0 = np.ascontiguousarray(np.broadcast_to(g0, (n, d)), dtype=float)
    margins = np.ascontiguousarray(np.broadcast_to(np.asarray(margin, dtype=float), (n,)))
    if k < 1:
        raise InvalidParameterError("parameters", k, "name at least one toleranced parameter")
    if d != 3:
        raise InvalidParameterError("z", z.shape, "3-D errors (a position or a rotation): shape (N, 3, k)")
    if not np.isfinite(z).all() or not np.isfinite(g0).all():
        raise InvalidParameterError("z", "non-finite entries", "finite Jacobians (solve the poses first)")
    # parameters with no first-order effect at any pose (rounding aside): searched as one
    # corner each, their sign combinations listed, the margin wider by what they could move
    norms = np.linalg.norm(z, axis=1)
    null = np.all(norms <= NEGLIGIBLE * norms.sum(axis=1, keepdims=True), axis=0)
    if null.any() and not null.all():
        moved = norms[:, null].sum(axis=1)
        return _with_null(search(z[:, :, ~null], g0, margins + 2.0 * moved, method), null, moved)
    if k > BRANCH_MAX_PARAMETERS:
        return _vertex_search(z, g0)
    # the smallest generators first: they are the Gray walk's table and the bound's tail
    order = np.argsort(norms, axis=1, kind="stable")
    zs = np.ascontiguousarray(np.take_along_axis(z, order[:, None, :], axis=2))
    lower = ascent(zs, g0)
    threshold = np.maximum(lower * (1.0 - 1e-12) - margins, 0.0)  # rounding: the ascent's corner stays in
    gray = method == "gray" or (method == "auto" and k <= BRUTE_FORCE_MAX_PARAMETERS)
    symmetric = bool(np.all(g0 == 0.0)) and gray
    codes = np.zeros((n, 1), dtype=np.int64)
    sq = np.full((n, 1), -1.0)
    count = np.zeros(n, dtype=np.int64)
    complete = np.zeros(n, dtype=bool)
    upper = np.zeros(n)
    rows = np.arange(n)
    for keep in KEEP:  # poses with more candidates than kept are searched again, keeping more
        if gray:
            part = _gray_search(zs[rows], g0[rows], threshold[rows], margins[rows], keep, symmetric)
        else:
            part = _branch_search(zs[rows], g0[rows], threshold[rows], margins[rows], keep)
        width = max(1, int(part[2].max()))  # only the candidates within the margin are kept
        if width > codes.shape[1]:
            codes = np.pad(codes, ((0, 0), (0, width - codes.shape[1])), mode="edge")
            sq = np.pad(sq, ((0, 0), (0, width - sq.shape[1])), mode="edge")
        part_codes, part_sq = part[0][:, : codes.shape[1]], part[1][:, : codes.shape[1]]
        if part_codes.shape[1] < codes.shape[1]:
            fill = codes.shape[1] - part_codes.shape[1]
            part_codes = np.pad(part_codes, ((0, 0), (0, fill)), mode="edge")
            part_sq = np.pad(part_sq, ((0, 0), (0, fill)), mode="edge")
        codes[rows], sq[rows], count[rows], complete[rows], upper[rows] = part_codes, part_sq, *part[2:5]
        rows = rows[~part[3] & ~part[5]]  # keeping more helps where the list overflowed, not where unresolved
        if not rows.size:
            break
    width = max(1, int(count.max()))
    codes, sq = codes[:, :width], sq[:, :width]
    # with symmetric bounds each kept corner stands for its mirror too (same linear error, an
    # exact one of its own)
    signs, linear = _decode(codes, sq, order, count, symmetric)
    if symmetric:
        count = 2 * count
    return CornerSearch(signs, linear, count, complete, np.maximum(upper, linear[:, 0]))


@numba.njit(parallel=True, cache=True)
def _decode(
    codes: np.ndarray, sq: np.ndarray, order: np.ndarray, count: np.ndarray, symmetric: bool
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Corner codes (bit i: generator ``order[:, i]`` at +1) as signs (N, C, k) int8, each
    followed by its mirror where ``symmetric``, and their linear errors (N, C), NaN beyond
    the real ones."""
    n, width = codes.shape
    k = order.shape[1]
    copies = 2 if symmetric else 1
    signs = np.empty((n, copies * width, k), dtype=np.int8)
    linear = np.empty((n, copies * width))
    for p in numba.prange(n):
        real = copies * count[p]
        for c in range(width):
            size = np.sqrt(max(sq[p, c], 0.0))
            for m in range(copies):
                slot = copies * c + m
                flip = 1 - 2 * m
                for i in range(k):
                    signs[p, slot, order[p, i]] = flip * (2 * ((codes[p, c] >> i) & 1) - 1)
                linear[p, slot] = size if slot < real else np.nan
    return signs, linear


def _with_null(found: CornerSearch, null: np.ndarray, moved: np.ndarray) -> CornerSearch:
    """The candidates of the other parameters, each with every sign combination of the
    ``null`` ones (no first-order effect: the same linear error, an exact error of their own),
    up to ``KEEP[-1]`` per pose (beyond, the first combinations only, and incomplete); the
    upper bound raised by ``moved`` (N,), the most the null ones' rounding-level first-order
    effect could add."""
    n, width, _ = found.signs.shape
    m = int(null.sum())
    combos = 1 << min(m, max(0, (KEEP[-1] // width).bit_length() - 1))
    signs = np.empty((n, width, combos, len(null)), dtype=np.int8)
    signs[:, :, :, ~null] = found.signs[:, :, None, :]
    bits = (np.arange(combos)[:, None] >> np.arange(m)[None, :]) & 1
    signs[:, :, :, null] = (2 * bits - 1).astype(np.int8)[None, None]
    # slot c * combos + j: candidate c with combination j, so the real ones come first
    signs = signs.reshape(n, width * combos, len(null))
    linear = np.repeat(found.linear, combos, axis=1)
    count = found.count * combos
    complete = found.complete & (combos == 1 << m)
    return CornerSearch(signs, linear, count, complete, found.upper_bound + moved)


def ascent(z: np.ndarray, g0: np.ndarray) -> np.ndarray:
    """(N,) the linear error of a corner reached by fixed-point ascent (``s <- sign(z^T u)``,
    ``u <- e(s) / |e(s)|``) from the largest generator and from ``g0 + sum z_i``: a lower bound
    of the largest ``|g0 + z s|`` (usually equal to it)."""
    return _ascent_kernel(np.ascontiguousarray(z, dtype=float), np.ascontiguousarray(g0, dtype=float))


@numba.njit(parallel=True, cache=True)
def _ascent_kernel(z: np.ndarray, g0: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    n = z.shape[0]
    best = np.zeros(n)
    for p in numba.prange(n):
        best[p] = max(0.0, ascend(z[p, 0], z[p, 1], z[p, 2], g0[p], np.zeros(3)))
    return best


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
    signs = best.astype(np.int8)
    return CornerSearch(signs, linear, np.ones(n, dtype=np.int64), np.zeros(n, dtype=bool), linear[:, 0].copy())


def _flip_order(bits: int) -> np.ndarray:
    """Which generator flips at each step of a Gray-code walk over ``2^bits`` corners."""
    t = np.arange(1, 1 << bits, dtype=np.int64)
    return np.log2(t & -t).astype(np.int64)


@numba.njit(cache=True)
def _keep(code: int, sq: float, kept_code: np.ndarray, kept_sq: np.ndarray, used: int) -> int:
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


def _gray_search(
    z: np.ndarray, g0: np.ndarray, threshold: np.ndarray, margin: np.ndarray, keep: int, symmetric: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every corner in Gray-code order: those over ``threshold``, best first, and which are within
    ``margin`` of the best; (codes, squared norms, count, complete, upper bound, unresolved)."""
    k = z.shape[2]
    free = k - 1 if symmetric else k  # with g0 = 0, e(-s) = -e(s): the last sign stays +1
    inner = min(INNER, free)
    codes, sq, seen = _gray_kernel(z, g0, threshold**2, _flip_order(free - inner), inner, keep, symmetric)
    return _finish(codes, sq, seen, margin, np.zeros(len(z), dtype=bool), np.zeros(len(z)))


def _finish(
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


@numba.njit(cache=True)
def _normalise(v: np.ndarray) -> None:
    size = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    v[0] /= size
    v[1] /= size
    v[2] /= size


@numba.njit(cache=True)
def _offer(
    code: int, size: float, t: float, best: float, margin: float, kept_code: np.ndarray, kept_sq: np.ndarray, count: int
) -> tuple[int, float, float]:  # pragma: no cover - compiled
    """Keep a corner of linear error ``size`` if it reaches the threshold ``t``; a new best raises
    the threshold to ``best - margin``. Returns the new count, best and threshold."""
    if size >= t:
        count = _keep(code, size * size, kept_code, kept_sq, count)
        if size > best:
            best = size
            t = max(t, size - margin)
    return count, best, t


@numba.njit(cache=True)
def _crude_bound(z: np.ndarray, g0: np.ndarray, p: int, norms: np.ndarray) -> float:
    """The crude bound ``|g0| + sum |z_i|`` of pose ``p``'s largest linear error."""
    return np.sqrt(g0[p, 0] ** 2 + g0[p, 1] ** 2 + g0[p, 2] ** 2) + norms.sum()


@numba.njit(parallel=True, cache=True)
def _branch_kernel(
    z: np.ndarray,
    g0: np.ndarray,
    threshold: np.ndarray,
    margin: np.ndarray,
    keep: int,
    enumerate_max: int,
    max_depth: int,
    max_triangles: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
    """Branch and bound over directions (see the module docstring), per pose: every corner with
    ``|g0 + z s| >= T`` (up to ``keep``; T rises as better corners appear), how many, whether a
    triangle stayed unresolved, the largest bound of those, and the triangles visited."""
    n, _, k = z.shape
    codes = np.zeros((n, keep), dtype=np.int64)
    best = np.full((n, keep), -1.0)
    used = np.zeros(n, dtype=np.int64)
    unresolved = np.zeros(n, dtype=np.bool_)
    open_bound = np.zeros(n)
    visits = np.zeros(n, dtype=np.int64)
    stack_size = 8 + 3 * (max_depth + 1)
    for p in numba.prange(n):
        norms = np.empty(k)
        for i in range(k):
            norms[i] = np.sqrt(z[p, 0, i] ** 2 + z[p, 1, i] ** 2 + z[p, 2, i] ** 2)
        zx, zy, zz, g = z[p, 0], z[p, 1], z[p, 2], g0[p]
        stack = np.empty((stack_size, 3, 3))
        values = np.empty((stack_size, 3))  # the support function at the vertices
        depth = np.empty(stack_size, dtype=np.int64)
        top = 0
        for sx in (-1.0, 1.0):
            for sy in (-1.0, 1.0):
                for sz in (-1.0, 1.0):
                    stack[top, 0] = (sx, 0.0, 0.0)
                    stack[top, 1] = (0.0, sy, 0.0)
                    stack[top, 2] = (0.0, 0.0, sz)
                    values[top, 0] = support(zx, zy, zz, g, sx, 0.0, 0.0)
                    values[top, 1] = support(zx, zy, zz, g, 0.0, sy, 0.0)
                    values[top, 2] = support(zx, zy, zz, g, 0.0, 0.0, sz)
                    depth[top] = 0
                    top += 1
        t = threshold[p]
        found_best = -1.0
        count = 0
        kept_code = codes[p]
        kept_sq = best[p]
        sign = np.empty(k)
        fixed = np.empty(k, dtype=np.bool_)
        cost = np.empty(k)
        listed = np.empty(k, dtype=np.int64)
        c = np.empty(3)
        e = np.empty(3)
        tri = np.empty((3, 3))
        tri_h = np.empty(3)
        mids = np.empty((3, 3))
        mid_h = np.empty(3)
        visited = 0
        while top > 0:
            top -= 1
            visited += 1
            if visited > max_triangles:
                unresolved[p] = True
                open_bound[p] = max(open_bound[p], _crude_bound(z, g0, p, norms))
                break
            tri[:, :] = stack[top]
            tri_h[:] = values[top]
            dep = depth[top]
            # the support function's interpolation bound over the triangle (largest_corner):
            # cheap, and tighter than the cap's where the triangle is in few corners' cells
            interpolated = triangle_bound(tri, tri_h)
            if interpolated < t:
                continue
            for r in range(3):
                c[r] = tri[0, r] + tri[1, r] + tri[2, r]
            _normalise(c)
            cos_a = 1.0
            for j in range(3):
                cos_a = min(cos_a, c[0] * tri[j, 0] + c[1] * tri[j, 1] + c[2] * tri[j, 2])
            cos_a = min(cos_a - 1e-15, 1.0)  # a hair wider: rounding never drops a direction
            sin_a = np.sqrt(max(0.0, 1.0 - cos_a * cos_a))
            w0, w1, w2 = g0[p, 0], g0[p, 1], g0[p, 2]
            free_bound = 0.0
            for i in range(k):
                if norms[i] == 0.0:
                    sign[i] = 1.0
                    fixed[i] = False
                    cost[i] = 0.0
                    continue
                cb = (z[p, 0, i] * c[0] + z[p, 1, i] * c[1] + z[p, 2, i] * c[2]) / norms[i]
                acb = abs(cb)
                sb = np.sqrt(max(0.0, 1.0 - cb * cb))
                low = acb * cos_a - sb * sin_a  # cos(angle + a): > 0 when the sign holds over the cap
                sign[i] = 1.0 if cb >= 0.0 else -1.0
                if low > 0.0:
                    fixed[i] = True
                    cost[i] = 2.0 * norms[i] * low  # a flip costs at least this anywhere in the cap
                    w0 += sign[i] * z[p, 0, i]
                    w1 += sign[i] * z[p, 1, i]
                    w2 += sign[i] * z[p, 2, i]
                else:
                    fixed[i] = False
                    cost[i] = 0.0
                    free_bound += norms[i] * (1.0 if acb >= cos_a else acb * cos_a + sb * sin_a)
            # the corner of the cap's centre direction: a lower bound that raises the threshold
            e[0], e[1], e[2] = w0, w1, w2
            code = 0
            for i in range(k):
                if sign[i] > 0:
                    code |= 1 << i
                if not fixed[i]:
                    e[0] += sign[i] * z[p, 0, i]
                    e[1] += sign[i] * z[p, 1, i]
                    e[2] += sign[i] * z[p, 2, i]
            size = np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
            count, found_best, t = _offer(code, size, t, found_best, margin[p], kept_code, kept_sq, count)
            wn = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
            if wn > 0.0:
                cw = (w0 * c[0] + w1 * c[1] + w2 * c[2]) / wn
                sw = np.sqrt(max(0.0, 1.0 - cw * cw))
                upper = wn * (1.0 if cw >= cos_a else cw * cos_a + sw * sin_a)
            else:
                upper = 0.0
            upper += free_bound
            upper += 1e-12 * (wn + free_bound)  # rounding room
            upper = min(upper, interpolated)
            if upper < t:
                continue
            slack = upper - t
            m = 0
            for i in range(k):
                if not fixed[i] or cost[i] <= slack:
                    listed[m] = i
                    m += 1
            if m > enumerate_max:
                if dep >= max_depth:
                    unresolved[p] = True
                    open_bound[p] = max(open_bound[p], upper)
                    continue
                for j in range(3):
                    unit_sum(tri[j], tri[(j + 1) % 3], mids[j])
                    mid_h[j] = support(zx, zy, zz, g, mids[j, 0], mids[j, 1], mids[j, 2])
                for child in range(4):  # (a, m01, m20), (m01, b, m12), (m20, m12, c), (m01, m12, m20)
                    for j in range(3):
                        v = CHILDREN[child, j]
                        if v < 3:
                            stack[top, j] = tri[v]
                            values[top, j] = tri_h[v]
                        else:
                            stack[top, j] = mids[v - 3]
                            values[top, j] = mid_h[v - 3]
                    depth[top] = dep + 1
                    top += 1
                continue
            # list the free generators' combinations (Gray order), the others at their signs; the
            # first combination is the centre's corner (``e``, ``code``), offered above
            for step in range(1, 1 << m):
                b = 0
                while not (step >> b) & 1:
                    b += 1
                i = listed[b]
                sign[i] = -sign[i]
                code ^= 1 << i
                e[0] += 2.0 * sign[i] * z[p, 0, i]
                e[1] += 2.0 * sign[i] * z[p, 1, i]
                e[2] += 2.0 * sign[i] * z[p, 2, i]
                size = np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
                count, found_best, t = _offer(code, size, t, found_best, margin[p], kept_code, kept_sq, count)
        used[p] = count
        visits[p] = visited
    return codes, best, used, unresolved, open_bound, visits


def _branch_search(
    z: np.ndarray, g0: np.ndarray, threshold: np.ndarray, margin: np.ndarray, keep: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The branch and bound over directions: (codes, squared norms, count, complete, upper bound,
    unresolved)."""
    codes, sq, seen, unresolved, bound, _ = _branch_kernel(
        z, g0, threshold, margin, keep, ENUMERATE_MAX, MAX_DEPTH, MAX_TRIANGLES
    )
    return _finish(codes, sq, seen, margin, unresolved, bound)
