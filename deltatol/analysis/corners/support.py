"""The support function of a zonotope, the corner-sign ascent and direction-set bounds, compiled.

The corners ``s`` in ``{-1, 1}^k`` of a tolerance box ``c +- w`` under a linear map ``G`` have
the errors ``e(s) = g0 + Z s`` (``g0 = G c``, ``Z = G diag(w)``): the vertices of a zonotope.
Its support function ``h(u) = u . g0 + sum_i |u . z_i|`` is attained at the corner
``sign(Z^T u)``, so ``max_s |e(s)| = max_{|u| = 1} h(u)``.

- ``support``: ``h(u)`` (``support_in_order``: the same, summed in order).
- ``corner``: the corner ``sign(Z^T u)`` (ties +1), its error and norm.
- ``ascend_from``: the fixed-point ascent ``s <- sign(Z^T u)``, ``u <- e(s) / |e(s)|`` (a tie
  keeps the sign); each step can only grow ``|e|`` (``<e(s'), u> >= <e(s), u>``), so it ends
  at a local maximum: a real corner, a lower bound of the largest error. ``ascend`` runs it
  from the two standard starts; ``ascent``, ``ascent_from`` and ``ascent_signs`` vectorise it
  over poses.
- ``Directions``: unit directions of a subdivided octahedron and their covering angle
  ``theta``; ``max_j h(u_j) / cos theta`` bounds ``max_s |e(s)|`` (``support_bound``).

Errors are in the unit of ``Z`` and ``g0`` ([m] for positions, [rad] for rotations).
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numba
import numpy as np

#: fixed-point ascent iterations per start (``ascend``)
ASCENT_ITERATIONS = 30


def _support(zx: np.ndarray, zy: np.ndarray, zz: np.ndarray, g: np.ndarray, u0: float, u1: float, u2: float) -> float:
    """``h(u) = u . g0 + sum_i |u . z_i|``."""
    acc = 0.0
    for i in range(zx.shape[0]):
        acc += abs(u0 * zx[i] + u1 * zy[i] + u2 * zz[i])
    return float(acc + u0 * g[0] + u1 * g[1] + u2 * g[2])


#: ``h(u)`` for the branch and bounds: its sum in any order (rounding covered by their room)
support = numba.njit(cache=True, fastmath=True)(_support)
#: ``h(u)`` summed in order, for the direction-set bounds (the allocation's certificates keep
#: their rounding); compiled into the kernels that call it, which are cached (a second cached
#: compilation of the same function would share its cache entry)
support_in_order = numba.njit(_support)


@numba.njit(cache=True)
def corner(
    zx: np.ndarray, zy: np.ndarray, zz: np.ndarray, g: np.ndarray, u0: float, u1: float, u2: float
) -> tuple[float, float, float, float]:  # pragma: no cover - compiled
    """The corner ``sign(Z^T u)`` (ties +1): its error's norm and vector."""
    e0, e1, e2 = g[0], g[1], g[2]
    for i in range(zx.shape[0]):
        if u0 * zx[i] + u1 * zy[i] + u2 * zz[i] >= 0.0:
            e0 += zx[i]
            e1 += zy[i]
            e2 += zz[i]
        else:
            e0 -= zx[i]
            e1 -= zy[i]
            e2 -= zz[i]
    return np.sqrt(e0 * e0 + e1 * e1 + e2 * e2), e0, e1, e2


@numba.njit(cache=True)
def ascend_from(
    zx: np.ndarray,
    zy: np.ndarray,
    zz: np.ndarray,
    g: np.ndarray,
    u: np.ndarray,
    s: np.ndarray,
    iterations: int,
    growth: float,
    start: np.ndarray,
) -> float:  # pragma: no cover - compiled
    """The fixed-point ascent ``s <- sign(Z^T u)``, ``u <- e(s) / |e(s)|`` from the direction ``u``
    (3,) and the signs ``s`` (k,) (a tie ``u . z_i = 0`` keeps the sign ``s_i`` had), at most
    ``iterations`` corners; it stops where a corner's ``|e|`` grows by no more than the fraction
    ``growth``. Returns the largest ``|e|`` reached (-1 with no iteration); ``s`` is set to its
    corner, ``start`` to the direction that gave it and ``u`` to its error direction."""
    k = zx.shape[0]
    trial = s.copy()
    u0, u1, u2 = u[0], u[1], u[2]
    best = -1.0
    for _ in range(iterations):
        e0, e1, e2 = g[0], g[1], g[2]
        for i in range(k):
            d = u0 * zx[i] + u1 * zy[i] + u2 * zz[i]
            if d > 0.0 or (d == 0.0 and trial[i] > 0.0):
                trial[i] = 1.0
                e0 += zx[i]
                e1 += zy[i]
                e2 += zz[i]
            else:
                trial[i] = -1.0
                e0 -= zx[i]
                e1 -= zy[i]
                e2 -= zz[i]
        size = np.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        if size <= best * (1.0 + growth):
            break
        best = size
        s[:] = trial
        start[0], start[1], start[2] = u0, u1, u2
        if size > 0.0:
            u0, u1, u2 = e0 / size, e1 / size, e2 / size
    u[0], u[1], u[2] = u0, u1, u2
    return best


@numba.njit(cache=True)
def ascend(zx: np.ndarray, zy: np.ndarray, zz: np.ndarray, g: np.ndarray, u: np.ndarray) -> float:  # pragma: no cover
    """The ascent from the largest generator and from ``g0 + sum z_i``: the largest ``|e|``
    reached (a lower bound of the maximum, usually equal to it); ``u`` is set to the direction
    whose corner gave it."""
    best = -1.0
    k = zx.shape[0]
    here = np.empty(3)
    start = np.empty(3)
    for first in range(2):
        if first == 0:
            big, size = 0, -1.0
            for i in range(k):
                norm = zx[i] * zx[i] + zy[i] * zy[i] + zz[i] * zz[i]
                if norm > size:
                    big, size = i, norm
            here[0], here[1], here[2] = zx[big], zy[big], zz[big]
        else:
            here[0], here[1], here[2] = g[0] + zx.sum(), g[1] + zy.sum(), g[2] + zz.sum()
        if here[0] == 0.0 and here[1] == 0.0 and here[2] == 0.0:
            here[0] = 1.0
        size = ascend_from(zx, zy, zz, g, here, np.ones(k), ASCENT_ITERATIONS, 0.0, start)
        if size > best:
            best = size
            u[0], u[1], u[2] = start[0], start[1], start[2]
    return best


def ascent(z: np.ndarray, g0: np.ndarray) -> np.ndarray:
    """(N,) the linear error of a corner reached by fixed-point ascent (``s <- sign(z^T u)``,
    ``u <- e(s) / |e(s)|``) from the largest generator and from ``g0 + sum z_i``: a lower bound
    of the largest ``|g0 + z s|`` (usually equal to it)."""
    return _start_ascent_kernel(np.ascontiguousarray(z, dtype=float), np.ascontiguousarray(g0, dtype=float))


@numba.njit(parallel=True, cache=True)
def _start_ascent_kernel(z: np.ndarray, g0: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    n = z.shape[0]
    best = np.zeros(n)
    for p in numba.prange(n):
        best[p] = max(0.0, ascend(z[p, 0], z[p, 1], z[p, 2], g0[p], np.zeros(3)))
    return best


@numba.njit(parallel=True, cache=True)
def _ascent_kernel(
    z: np.ndarray, g0: np.ndarray, u0: np.ndarray, s0: np.ndarray, iterations: int, growth: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Per pose and start (directions ``u0`` (N, T, 3), signs ``s0`` (N, T, k)): the ascent's
    ``|e|``, error direction and corner."""
    n = z.shape[0]
    starts = u0.shape[1]
    value = np.zeros((n, starts))
    direction = np.zeros((n, starts, 3))
    signs = s0.copy()
    for p in numba.prange(n):
        zx, zy, zz, g = z[p, 0], z[p, 1], z[p, 2], g0[p]
        u = np.empty(3)
        start = np.zeros(3)
        for c in range(starts):
            u[:] = u0[p, c]
            value[p, c] = max(ascend_from(zx, zy, zz, g, u, signs[p, c], iterations, growth, start), 0.0)
            direction[p, c] = u
    return value, direction, signs


def ascent_from(
    z: np.ndarray, u0: np.ndarray, g0: np.ndarray | None = None, iterations: int = 50, growth: float = 1e-15
) -> tuple[np.ndarray, np.ndarray]:
    """The ascent from one direction per pose.

    Args:
        z: (N, 3, k) scaled parameter Jacobians ``G diag(w)`` [m or rad per unit].
        u0: (N, 3) start directions.
        g0: (N, 3) error at the box centre [same unit]; None: 0 (a symmetric box).
        iterations, growth: see ``ascend_from``.

    Returns:
        (N,) the first-order error of the corner reached [same unit] (a lower bound of the
        largest), and (N, 3) its direction (a warm start for a nearby problem).
    """
    z = np.ascontiguousarray(z, dtype=float)
    g0 = np.zeros((len(z), 3)) if g0 is None else np.ascontiguousarray(g0, dtype=float)
    u = np.ascontiguousarray(u0, dtype=float)[:, None, :]
    value, direction, _ = _ascent_kernel(z, g0, u, np.ones((len(z), 1, z.shape[2])), iterations, growth)
    return value[:, 0], direction[:, 0]


def ascent_signs(z: np.ndarray, g0: np.ndarray, signs: np.ndarray, u0: np.ndarray, iterations: int) -> np.ndarray:
    """(N, T, k) the corners (+-1.0) the ascent reaches from the corners ``signs`` (N, T, k) and
    the directions ``u0`` (N, T, 3) (their errors, say) of the zonotopes ``g0 + z s`` (``z``
    (N, 3, k), ``g0`` (N, 3)); a tie keeps a corner's sign."""
    z = np.ascontiguousarray(z, dtype=float)
    g0 = np.ascontiguousarray(np.broadcast_to(g0, (len(z), 3)), dtype=float)
    s0 = np.ascontiguousarray(signs, dtype=float)
    return _ascent_kernel(z, g0, np.ascontiguousarray(u0, dtype=float), s0, iterations, 0.0)[2]


@numba.njit(parallel=True, cache=True)
def _support_max(z: np.ndarray, g0: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
    """Per pose, ``max_j h(u_j)`` and its ``j`` (compiled, parallel over poses)."""
    n = z.shape[0]
    value = np.zeros(n)
    index = np.zeros(n, dtype=np.int64)
    for p in numba.prange(n):
        zx, zy, zz, g = z[p, 0], z[p, 1], z[p, 2], g0[p]
        best = -1.0
        arg = 0
        for j in range(u.shape[0]):
            h = support_in_order(zx, zy, zz, g, u[j, 0], u[j, 1], u[j, 2])
            if h > best:
                best = h
                arg = j
        value[p] = best
        index[p] = arg
    return value, index


def support_max(z: np.ndarray, u: np.ndarray, g0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(N,) ``max_j h(u_j)`` over the directions ``u`` (D, 3) of the zonotopes ``g0 + z s``
    (``z`` (N, 3, k); ``g0`` (N, 3), None: 0) [unit of z], and (N,) the index ``j``."""
    z = np.ascontiguousarray(z, dtype=float)
    g0 = np.zeros((len(z), 3)) if g0 is None else np.ascontiguousarray(g0, dtype=float)
    return _support_max(z, g0, np.ascontiguousarray(u, dtype=float))


@dataclass(frozen=True)
class Directions:
    """Unit directions of a subdivided octahedron, one of each antipodal pair, and the angle
    ``theta`` within which every direction of the sphere has one of them (or its opposite).

    Attributes:
        u: (D, 3) the directions.
        cos_theta: the cosine of the covering angle (with a safety margin for rounding).
    """

    u: np.ndarray
    cos_theta: float

    @classmethod
    def build(cls, level: int) -> Directions:
        """The set of ``level`` subdivisions of the octahedron's faces (built once per level)."""
        return _directions(level)

    def bound(self, z: np.ndarray) -> np.ndarray:
        """(N,) proven upper bound of ``max_s |z s|`` of the symmetric zonotopes ``z`` (N, 3, k)
        [unit of z]."""
        return np.asarray(support_max(z, self.u)[0] / self.cos_theta)

    def best(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N,) the largest support of ``z`` (N, 3, k) over the directions (a lower bound of
        ``max_s |z s|``) [unit of z], and (N, 3) its direction."""
        value, index = support_max(z, self.u)
        return value, self.u[index]


@functools.lru_cache(maxsize=16)
def _directions(level: int) -> Directions:
    """The direction set of ``level`` subdivisions (see ``Directions``)."""
    corners = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)
    faces = [(corners[a], corners[b], corners[c]) for a, b, c in itertools.product((0, 1), (2, 3), (4, 5))]
    for _ in range(level):
        finer = []
        for a, b, c in faces:
            ab, bc, ca = (_unit(a + b), _unit(b + c), _unit(c + a))
            finer += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]
        faces = finer
    tri = np.array(faces)  # (F, 3 vertices, 3)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    normal *= np.sign(np.einsum("fj,fj->f", normal, tri.sum(axis=1)))[:, None]
    # the circumcentre's angle to the vertices bounds the distance from any point of the face
    cos_theta = float(np.einsum("fj,fvj->fv", normal, tri).min())
    points = np.unique(np.round(tri.reshape(-1, 3), 12), axis=0)
    points /= np.linalg.norm(points, axis=1)[:, None]
    keep = (points[:, 2] > 1e-12) | (
        (np.abs(points[:, 2]) <= 1e-12)
        & ((points[:, 1] > 1e-12) | ((np.abs(points[:, 1]) <= 1e-12) & (points[:, 0] > 0)))
    )
    # rounding of the vertex coordinates: a safety margin on the covering angle
    return Directions(np.ascontiguousarray(points[keep]), cos_theta * (1 - 1e-9) - 1e-12)


def _unit(v: np.ndarray) -> np.ndarray:
    return np.asarray(v / np.linalg.norm(v))


#: the subdivision level of ``support_bound``'s directions
BOUND_LEVEL = 6


def support_bound(z: np.ndarray, g0: np.ndarray, level: int = BOUND_LEVEL) -> np.ndarray:
    """(N,) an upper bound of ``max_s |g0 + z s|`` [unit of z] from the support function over
    the directions of ``Directions.build(level)`` and their opposites (3-D; beyond, the crude
    ``|g0| + sum_i |z_i|``)."""
    if z.shape[1] != 3:
        return np.asarray(np.linalg.norm(g0, axis=1) + np.linalg.norm(z, axis=1).sum(axis=1))
    found = Directions.build(level)
    both = np.concatenate([found.u, -found.u])
    return np.asarray(support_max(z, both, np.broadcast_to(g0, (len(z), 3)))[0] / found.cos_theta)
