"""The branch and bound over directions ``u`` on the sphere for the corners of a tolerance box
under a linear map within a margin of the largest linear error (see ``search``).
"""

from __future__ import annotations

import numba
import numpy as np

from deltatol.analysis.corners.kept import finish, keep
from deltatol.analysis.corners.largest import CHILDREN, triangle_bound, unit_sum
from deltatol.analysis.corners.support import support

#: branch and bound: free generators listed at a leaf, and the deepest subdivision
ENUMERATE_MAX = 4
MAX_DEPTH = 18  # triangles of about 4e-6 rad
#: most triangles visited per pose before the search gives up (labelled unproven)
MAX_TRIANGLES = 3_000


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
        count = keep(code, size * size, kept_code, kept_sq, count)
        if size > best:
            best = size
            t = max(t, size - margin)
    return count, best, t


@numba.njit(cache=True)
def _crude_bound(z: np.ndarray, g0: np.ndarray, p: int, norms: np.ndarray) -> float:
    """The crude bound ``|g0| + sum |z_i|`` of pose ``p``'s largest linear error."""
    return float(np.sqrt(g0[p, 0] ** 2 + g0[p, 1] ** 2 + g0[p, 2] ** 2) + norms.sum())


@numba.njit(cache=True)
def _octants(
    zx: np.ndarray,
    zy: np.ndarray,
    zz: np.ndarray,
    g: np.ndarray,
    stack: np.ndarray,
    values: np.ndarray,
    depth: np.ndarray,
) -> int:  # pragma: no cover - compiled
    """The octahedron's eight triangles on the stack with the support function at their
    vertices; the stack's height (8)."""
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
    return top


@numba.njit(cache=True)
def _cap(
    z: np.ndarray,
    g0: np.ndarray,
    p: int,
    norms: np.ndarray,
    tri: np.ndarray,
    c: np.ndarray,
    sign: np.ndarray,
    fixed: np.ndarray,
    cost: np.ndarray,
) -> tuple[float, float, float, float, float, float]:  # pragma: no cover - compiled
    """The cap circumscribing the triangle ``tri``: its centre ``c``, the generators whose sign
    is fixed over it (``fixed``, ``sign``, the least ``cost`` of a flip there); returns the
    cap's (cos, sin) of its angle, ``g0`` plus the fixed generators (w0, w1, w2) and the bound
    of the free generators' sum over it."""
    k = z.shape[2]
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
    return cos_a, sin_a, w0, w1, w2, free_bound


@numba.njit(cache=True)
def _centre_corner(
    z: np.ndarray, p: int, w0: float, w1: float, w2: float, sign: np.ndarray, fixed: np.ndarray, e: np.ndarray
) -> int:  # pragma: no cover - compiled
    """``e`` = the error of the corner ``sign`` (the cap centre's), from the fixed generators'
    sum (w0, w1, w2); returns its code."""
    e[0], e[1], e[2] = w0, w1, w2
    code = 0
    for i in range(z.shape[2]):
        if sign[i] > 0:
            code |= 1 << i
        if not fixed[i]:
            e[0] += sign[i] * z[p, 0, i]
            e[1] += sign[i] * z[p, 1, i]
            e[2] += sign[i] * z[p, 2, i]
    return code


@numba.njit(cache=True)
def _cap_upper(
    w0: float, w1: float, w2: float, c: np.ndarray, cos_a: float, sin_a: float, free_bound: float
) -> float:  # pragma: no cover - compiled
    """Bound of the largest linear error over the cap (centre ``c``, angle (cos_a, sin_a)): the
    fixed generators' sum (w0, w1, w2) at its best direction in the cap, plus the free ones'."""
    wn = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    if wn > 0.0:
        cw = (w0 * c[0] + w1 * c[1] + w2 * c[2]) / wn
        sw = np.sqrt(max(0.0, 1.0 - cw * cw))
        upper = wn * (1.0 if cw >= cos_a else cw * cos_a + sw * sin_a)
    else:
        upper = 0.0
    upper += free_bound
    upper += 1e-12 * (wn + free_bound)  # rounding room
    return float(upper)


@numba.njit(cache=True)
def _subdivide(
    zx: np.ndarray,
    zy: np.ndarray,
    zz: np.ndarray,
    g: np.ndarray,
    tri: np.ndarray,
    tri_h: np.ndarray,
    dep: int,
    stack: np.ndarray,
    values: np.ndarray,
    depth: np.ndarray,
    top: int,
    mids: np.ndarray,
    mid_h: np.ndarray,
) -> int:  # pragma: no cover - compiled
    """Push the four children of the triangle ``tri`` (support ``tri_h`` at its vertices, depth
    ``dep``) on the stack, with ``mids`` (3, 3) and ``mid_h`` (3,) as scratch; its new height."""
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
    return top


@numba.njit(cache=True)
def _list_leaf(
    z: np.ndarray,
    p: int,
    listed: np.ndarray,
    m: int,
    sign: np.ndarray,
    e: np.ndarray,
    code: int,
    t: float,
    best: float,
    margin: float,
    kept_code: np.ndarray,
    kept_sq: np.ndarray,
    count: int,
) -> tuple[int, float, float]:  # pragma: no cover - compiled
    """Offer every combination of the ``m`` free generators ``listed`` (Gray order from the
    corner ``sign``, error ``e``, code ``code``, itself offered already); the new count, best
    and threshold."""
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
        count, best, t = _offer(code, size, t, best, margin, kept_code, kept_sq, count)
    return count, best, t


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
        top = _octants(zx, zy, zz, g, stack, values, depth)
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
            cos_a, sin_a, w0, w1, w2, free_bound = _cap(z, g0, p, norms, tri, c, sign, fixed, cost)
            # the corner of the cap's centre direction: a lower bound that raises the threshold
            code = _centre_corner(z, p, w0, w1, w2, sign, fixed, e)
            size = np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
            count, found_best, t = _offer(code, size, t, found_best, margin[p], kept_code, kept_sq, count)
            upper = min(_cap_upper(w0, w1, w2, c, cos_a, sin_a, free_bound), interpolated)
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
                top = _subdivide(zx, zy, zz, g, tri, tri_h, dep, stack, values, depth, top, mids, mid_h)
                continue
            # list the free generators' combinations (Gray order), the others at their signs; the
            # first combination is the centre's corner (``e``, ``code``), offered above
            count, found_best, t = _list_leaf(
                z, p, listed, m, sign, e, code, t, found_best, margin[p], kept_code, kept_sq, count
            )
        used[p] = count
        visits[p] = visited
    return codes, best, used, unresolved, open_bound, visits


def branch_search(
    z: np.ndarray, g0: np.ndarray, threshold: np.ndarray, margin: np.ndarray, keep: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The branch and bound over directions: (codes, squared norms, count, complete, upper bound,
    unresolved)."""
    codes, sq, seen, unresolved, bound, _ = _branch_kernel(
        z, g0, threshold, margin, keep, ENUMERATE_MAX, MAX_DEPTH, MAX_TRIANGLES
    )
    return finish(codes, sq, seen, margin, unresolved, bound)
