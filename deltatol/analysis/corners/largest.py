"""The largest linear error over a tolerance box's corners, to a tolerance, with a bound.

The corners' linear errors ``e(s) = g0 + Z s`` (``s`` in ``{-1, 1}^k``) are the vertices of a
zonotope; the largest ``|e(s)|`` is the largest of its support function
``h(u) = u . g0 + sum_i |u . z_i|`` over unit directions ``u``, and the corner
``sign(Z^T u)`` has ``|e| >= h(u)``. A branch and bound over the spherical triangles of a
subdivided octahedron bounds ``h`` on each triangle from its values at the three vertices:
``h`` is convex and positively homogeneous, so on the triangle's cone it stays under the
linear function ``a . x`` that equals it at the vertices, and ``max a . u`` over the
spherical triangle (``|a|`` where ``a`` points into it, else on an edge) bounds ``h`` there.
Where ``h`` is linear over a triangle (one corner's cell) the bound is that corner's
``|e|``, attained. A triangle is dropped once its bound is within ``tolerance`` of the best
corner seen; every direction lies in a dropped triangle, so the largest dropped bound bounds
the maximum. Unlike ``corner_search`` it lists no other corners: it cannot prove which corner
of the exact kinematics is the worst, only bound it, at ~100 triangles per pose for 50
parameters (~10 us per pose on two cores).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from deltatol.analysis.corners.support import ascend, corner, support
from deltatol.errors import InvalidParameterError

#: deepest subdivision (triangles of about 1e-4 rad) and most triangles per pose: a pose that
#: reaches either keeps the largest open bound (still an upper bound, just a looser one)
MAX_DEPTH = 14
MAX_TRIANGLES = 20_000
#: the four children of a triangle (a, b, c) with midpoints m0 = ab, m1 = bc, m2 = ca: indices
#: into (a, b, c, m0, m1, m2)
CHILDREN = np.array([[0, 3, 5], [3, 1, 4], [5, 4, 2], [3, 4, 5]])


@dataclass(frozen=True)
class LargestCorner:
    """Per pose, the best corner found and a bound of the largest linear error.

    Attributes:
        signs: (N, k) the corner (+-1, int8).
        linear: (N,) its linear error ``|g0 + Z s|`` [same unit as Z].
        upper_bound: (N,) an upper bound of ``max_s |g0 + Z s|``; within ``tolerance`` of
            ``linear`` unless the search stopped at ``MAX_DEPTH`` or ``MAX_TRIANGLES``.
        near: (N,) about how many corners lie within ``margin`` of the largest linear error
            bound (the corner itself included), counted up to ``cap``: the subsets of the
            corner's single flips whose costs ``|e(s)| - |e(s, i flipped)|`` add up to at most
            ``margin + upper_bound - linear``. An estimate (flips' costs do not add exactly),
            for deciding whether listing those corners is worth trying.
        triangles: (N,) triangles visited.
    """

    signs: np.ndarray
    linear: np.ndarray
    upper_bound: np.ndarray
    near: np.ndarray
    triangles: np.ndarray


def largest_corner(
    z: np.ndarray, g0: np.ndarray, tolerance: np.ndarray | float, margin: np.ndarray | float = 0.0, cap: int = 1
) -> LargestCorner:
    """The corner with (nearly) the largest ``|g0 + z s|`` per pose and an upper bound within
    ``tolerance`` of it.

    Args:
        z: (N, 3, k) scaled parameter Jacobians ``G diag(w)``.
        g0: (N, 3) error at the box centre.
        tolerance: (N,) or scalar, >= 0 [same unit]: how far the bound may lie above the corner.
        margin, cap: count the corners near the largest (``LargestCorner.near``) within this
            margin [same unit], up to ``cap``.
    """
    z = np.ascontiguousarray(z, dtype=float)
    if z.ndim != 3 or z.shape[1] != 3 or z.shape[2] < 1:
        raise InvalidParameterError("z", z.shape, "shape (N, 3, k) with k >= 1")
    n = z.shape[0]
    g0 = np.ascontiguousarray(np.broadcast_to(g0, (n, 3)), dtype=float)
    tol = np.ascontiguousarray(np.broadcast_to(np.asarray(tolerance, dtype=float), (n,)))
    if not (np.isfinite(z).all() and np.isfinite(g0).all()):
        raise InvalidParameterError("z", "non-finite entries", "finite Jacobians (solve the poses first)")
    if not (np.isfinite(tol).all() and (tol >= 0).all()):
        raise InvalidParameterError("tolerance", tolerance, "finite values >= 0")
    margins = np.ascontiguousarray(np.broadcast_to(np.asarray(margin, dtype=float), (n,)))
    direction, near, upper, visits = _kernel(z, g0, tol, margins, cap, MAX_DEPTH, MAX_TRIANGLES)
    signs = np.where(np.einsum("nd,ndk->nk", direction, z) >= 0.0, 1, -1).astype(np.int8)
    linear = np.linalg.norm(g0 + np.einsum("ndk,nk->nd", z, signs), axis=1)  # of the signs returned
    return LargestCorner(signs, linear, np.maximum(upper, linear), near, visits)


@numba.njit(cache=True, inline="always")
def _arc(hi: float, hj: float, c: float) -> float:  # pragma: no cover - compiled
    """The largest ``a . u`` on the great-circle arc between unit ``v_i``, ``v_j`` (``v_i . v_j
    = c``) for the ``a`` in their plane with ``a . v_i = hi``, ``a . v_j = hj``."""
    if hi - hj * c >= 0.0 and hj - hi * c >= 0.0:  # the arc holds a's direction
        return float(np.sqrt(max(0.0, (hi * hi + hj * hj - 2.0 * hi * hj * c) / (1.0 - c * c))))
    return max(hi, hj)


@numba.njit(cache=True, inline="always")
def triangle_bound(t: np.ndarray, h: np.ndarray) -> float:  # pragma: no cover - compiled
    """Bound of the support function over the spherical triangle of unit vertices ``t`` (3, 3)
    from its values ``h`` (3,) there (see the module docstring)."""
    ax, ay, az, bx, by, bz, cx, cy, cz = t[0, 0], t[0, 1], t[0, 2], t[1, 0], t[1, 1], t[1, 2], t[2, 0], t[2, 1], t[2, 2]
    ha, hb, hc = h[0], h[1], h[2]
    n0x, n0y, n0z = by * cz - bz * cy, bz * cx - bx * cz, bx * cy - by * cx  # b x c
    n1x, n1y, n1z = cy * az - cz * ay, cz * ax - cx * az, cx * ay - cy * ax  # c x a
    n2x, n2y, n2z = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx  # a x b
    det = ax * n0x + ay * n0y + az * n0z
    # a with a . vertex = h at each vertex (Cramer)
    px = (ha * n0x + hb * n1x + hc * n2x) / det
    py = (ha * n0y + hb * n1y + hc * n2y) / det
    pz = (ha * n0z + hb * n1z + hc * n2z) / det
    inside = (
        (px * n0x + py * n0y + pz * n0z) / det >= 0.0
        and (px * n1x + py * n1y + pz * n1z) / det >= 0.0
        and (px * n2x + py * n2y + pz * n2z) / det >= 0.0
    )
    if inside:
        bound = np.sqrt(px * px + py * py + pz * pz)
    else:
        bound = max(
            _arc(ha, hb, ax * bx + ay * by + az * bz),
            max(_arc(hb, hc, bx * cx + by * cy + bz * cz), _arc(hc, ha, cx * ax + cy * ay + cz * az)),
        )
    return float(bound + 1e-12 * abs(bound) + 1e-300)  # rounding room


@numba.njit(cache=True, inline="always")
def unit_sum(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """``out`` = the unit vector along ``a + b``."""
    x, y, w = a[0] + b[0], a[1] + b[1], a[2] + b[2]
    r = 1.0 / np.sqrt(x * x + y * y + w * w)
    out[0], out[1], out[2] = x * r, y * r, w * r


@numba.njit(parallel=True, cache=True)
def _kernel(
    z: np.ndarray, g0: np.ndarray, tol: np.ndarray, margin: np.ndarray, cap: int, max_depth: int, max_triangles: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Per pose: the best corner's direction (its signs are ``sign(Z^T u)``), the corners near
    it (``LargestCorner.near``), the upper bound and the triangles visited."""
    n = z.shape[0]
    direction = np.zeros((n, 3))
    near_out = np.zeros(n, dtype=np.int64)
    upper_out = np.zeros(n)
    visits = np.zeros(n, dtype=np.int64)
    stack_size = 8 + 3 * (max_depth + 1)
    for p in numba.prange(n):
        zx, zy, zz, g = z[p, 0], z[p, 1], z[p, 2], g0[p]
        bu = np.zeros(3)
        best = ascend(zx, zy, zz, g, bu)
        stack = np.empty((stack_size, 3, 3))  # unit vertices
        values = np.empty((stack_size, 3))  # h at each
        depth = np.empty(stack_size, dtype=np.int64)
        axis_h = np.empty(6)  # h(+x), h(-x), h(+y), ...
        for a in range(3):
            for s in range(2):
                v = np.zeros(3)
                v[a] = 1.0 - 2.0 * s
                axis_h[2 * a + s] = support(zx, zy, zz, g, v[0], v[1], v[2])
        top = 0
        for sx in range(2):
            for sy in range(2):
                for sz in range(2):
                    stack[top] = 0.0
                    stack[top, 0, 0] = 1.0 - 2.0 * sx
                    stack[top, 1, 1] = 1.0 - 2.0 * sy
                    stack[top, 2, 2] = 1.0 - 2.0 * sz
                    values[top, 0], values[top, 1], values[top, 2] = axis_h[sx], axis_h[2 + sy], axis_h[4 + sz]
                    depth[top] = 0
                    top += 1
        upper = 0.0
        visited = 0
        verts = np.empty((6, 3))
        hv = np.empty(6)
        while top > 0:
            top -= 1
            visited += 1
            verts[:3] = stack[top]
            hv[:3] = values[top]
            dep = depth[top]
            bound = triangle_bound(verts[:3], hv[:3])
            if bound <= best + tol[p] or dep >= max_depth or visited >= max_triangles:
                upper = max(upper, bound)
                continue
            for j in range(3):
                unit_sum(verts[j], verts[(j + 1) % 3], verts[3 + j])
                u0, u1, u2 = verts[3 + j, 0], verts[3 + j, 1], verts[3 + j, 2]
                hv[3 + j] = support(zx, zy, zz, g, u0, u1, u2)
                if hv[3 + j] > best:  # the corner there is better still (|e| >= h)
                    size = corner(zx, zy, zz, g, u0, u1, u2)[0]
                    if size > best:
                        best = size
                        bu[0], bu[1], bu[2] = u0, u1, u2
            for c in range(4):
                for j in range(3):
                    v = CHILDREN[c, j]
                    stack[top, j] = verts[v]
                    values[top, j] = hv[v]
                depth[top] = dep + 1
                top += 1
        direction[p] = bu
        upper_out[p] = max(upper, best)
        visits[p] = visited
        near_out[p] = _near(zx, zy, zz, g, bu, margin[p] + upper_out[p] - best, cap) if cap > 1 else 1
    return direction, near_out, upper_out, visits


@numba.njit(cache=True)
def _near(
    zx: np.ndarray, zy: np.ndarray, zz: np.ndarray, g: np.ndarray, u: np.ndarray, budget: float, cap: int
) -> int:  # pragma: no cover - compiled
    """The subsets of single flips of the corner ``sign(Z^T u)`` whose costs add up to at most
    ``budget`` (the empty one included), counted up to ``cap``."""
    k = zx.shape[0]
    size, e0, e1, e2 = corner(zx, zy, zz, g, u[0], u[1], u[2])
    costs = np.empty(k)
    for i in range(k):
        s = 2.0 if u[0] * zx[i] + u[1] * zy[i] + u[2] * zz[i] >= 0.0 else -2.0
        f0, f1, f2 = e0 - s * zx[i], e1 - s * zy[i], e2 - s * zz[i]
        costs[i] = max(size - np.sqrt(f0 * f0 + f1 * f1 + f2 * f2), 0.0)
    costs.sort()
    return _count_subsets(costs, budget, cap)


@numba.njit(cache=True)
def _count_subsets(costs: np.ndarray, budget: float, cap: int) -> int:  # pragma: no cover - compiled
    """The subsets (the empty one included) of ascending ``costs`` whose sum is at most
    ``budget``, counted up to ``cap``."""
    k = costs.shape[0]
    count = 1
    index = np.empty(k + 1, dtype=np.int64)  # the chosen flips, as a stack
    left = np.empty(k + 1)
    top = 0
    index[0] = -1
    left[0] = budget
    nxt = 0
    while count < cap:
        if nxt < k and costs[nxt] <= left[top]:  # extend the subset with the next flip
            top += 1
            index[top] = nxt
            left[top] = left[top - 1] - costs[nxt]
            count += 1
            nxt += 1
        else:  # costs ascend: nothing later fits either; backtrack
            if top == 0:
                break
            nxt = index[top] + 1
            top -= 1
    return min(count, cap)
