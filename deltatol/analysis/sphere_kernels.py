"""Compiled kernels of the equal-rod (three-sphere) error model of Delta robots.

When each actuator drives a parallelogram of equal rods whose platform points are the
elbows' offsets, the platform keeps its rotation and its origin ``p`` lies on three spheres:

    f_a = 1/2 (|p - C_a|^2 - l_a^2) = 0,   C_a = W_a + c_a U_a + s_a V_a,

with ``c, s = cos q_a, sin q_a`` (revolute) or ``q_a, 0`` (prismatic). A tolerance changes
``W, U, V, l`` affinely (rates ``dW, dU, dV, dl`` per unit deviation) and the tool offset
``t`` by ``dt``. :func:`solve_rows` solves each (pose, variant) row in closed form
(trilateration); :func:`derivatives` differentiates ``p`` implicitly:
``A dp_j = (p - C_a).dC_aj + l_a dl_aj`` and, the centres being affine,
``A dp_ij = dl_ai dl_aj - (dp_i - dC_ai).(dp_j - dC_aj)`` with rows ``A_a = (p - C_a)``.
Pure math on arrays, SI units; no I/O.
"""

from __future__ import annotations

import numba
import numpy as np

#: rows per block of the parallel loops (work space allocated once a block)
BLOCK = 512


@numba.njit(cache=True)
def _centre(
    q: np.ndarray, i: int, a: int, w: np.ndarray, u: np.ndarray, v: np.ndarray, prismatic: np.ndarray, out: np.ndarray
) -> tuple[float, float]:  # pragma: no cover - compiled
    """Sphere centre of actuator ``a`` at pose ``i`` into ``out`` (3,); returns its ``c, s``."""
    if prismatic[a]:
        c, s = q[i, a], 0.0
    else:
        c, s = np.cos(q[i, a]), np.sin(q[i, a])
    for r in range(3):
        out[r] = w[a, r] + c * u[a, r] + s * v[a, r]
    return c, s


@numba.njit(cache=True)
def _trilaterate(centres: np.ndarray, radii: np.ndarray, branch: float, out: np.ndarray) -> bool:  # pragma: no cover
    """The point (into ``out`` (3,)) at distances ``radii`` (3,) from ``centres`` (3, 3) on the
    ``branch`` side (+1 / -1 along ``(C2 - C1) x (C3 - C1)``); False where the spheres miss."""
    ex0, ex1, ex2 = centres[1, 0] - centres[0, 0], centres[1, 1] - centres[0, 1], centres[1, 2] - centres[0, 2]
    d = np.sqrt(ex0 * ex0 + ex1 * ex1 + ex2 * ex2)
    if not d > 0.0:
        return False
    ex0, ex1, ex2 = ex0 / d, ex1 / d, ex2 / d
    v0, v1, v2 = centres[2, 0] - centres[0, 0], centres[2, 1] - centres[0, 1], centres[2, 2] - centres[0, 2]
    i = ex0 * v0 + ex1 * v1 + ex2 * v2
    ey0, ey1, ey2 = v0 - i * ex0, v1 - i * ex1, v2 - i * ex2
    j = np.sqrt(ey0 * ey0 + ey1 * ey1 + ey2 * ey2)
    if not j > 0.0:
        return False
    ey0, ey1, ey2 = ey0 / j, ey1 / j, ey2 / j
    ez0, ez1, ez2 = ex1 * ey2 - ex2 * ey1, ex2 * ey0 - ex0 * ey2, ex0 * ey1 - ex1 * ey0
    r1, r2, r3 = radii[0], radii[1], radii[2]
    x = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d)
    y = (r1 * r1 - r3 * r3 + i * i + j * j - 2.0 * i * x) / (2.0 * j)
    h2 = r1 * r1 - x * x - y * y
    if not h2 >= 0.0:
        return False
    z = np.sqrt(h2) * branch
    out[0] = centres[0, 0] + x * ex0 + y * ey0 + z * ez0
    out[1] = centres[0, 1] + x * ex1 + y * ey1 + z * ez1
    out[2] = centres[0, 2] + x * ex2 + y * ey2 + z * ez2
    return True


@numba.njit(parallel=True, cache=True)
def nominal(
    q: np.ndarray,
    w: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    length: np.ndarray,
    prismatic: np.ndarray,
    branch: float,
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Platform origins (N, 3) [m] at poses ``q`` (N, 3) and whether each was solved (N,)."""
    n = q.shape[0]
    p = np.full((n, 3), np.nan)
    ok = np.zeros(n, dtype=np.bool_)
    for blk in numba.prange((n + BLOCK - 1) // BLOCK):
        centres = np.empty((3, 3))
        out = np.empty(3)
        for i in range(blk * BLOCK, min(n, (blk + 1) * BLOCK)):
            for a in range(3):
                _centre(q, i, a, w, u, v, prismatic, centres[a])
            if _trilaterate(centres, length, branch, out):
                p[i] = out
                ok[i] = True
    return p, ok


#: poses up to which :func:`origins` runs numpy's path, not the compiled :func:`nominal`
NUMPY_POSES = 200_000


def origins(
    q: np.ndarray,
    w: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    length: np.ndarray,
    prismatic: np.ndarray,
    branch: float,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`nominal`, by numpy up to :data:`NUMPY_POSES` poses: a small job's first run does
    not compile the parallel kernel (about 20 s on 2 loaded cores), and it is as fast there."""
    if len(q) > NUMPY_POSES:
        return nominal(q, w, u, v, length, prismatic, branch)  # type: ignore[no-any-return]
    return nominal_numpy(q, w, u, v, length, prismatic, branch)


def nominal_numpy(
    q: np.ndarray,
    w: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    length: np.ndarray,
    prismatic: np.ndarray,
    branch: float,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`nominal` on whole arrays: the same operations as :func:`_centre` and
    :func:`_trilaterate`, in the same order, per pose."""
    q = np.asarray(q, dtype=float)
    slide = np.asarray(prismatic, dtype=bool)
    c = np.where(slide, q, np.cos(q))[:, :, None]  # (N, 3 actuators, 1)
    s = np.where(slide, 0.0, np.sin(q))[:, :, None]
    centres = w + c * u + s * v  # (N, 3 actuators, 3)
    with np.errstate(all="ignore"):  # a pose whose spheres miss is NaN and not ok, as in the kernel
        ex = centres[:, 1] - centres[:, 0]
        d = np.sqrt(ex[:, 0] * ex[:, 0] + ex[:, 1] * ex[:, 1] + ex[:, 2] * ex[:, 2])
        ex = ex / d[:, None]
        vv = centres[:, 2] - centres[:, 0]
        i = ex[:, 0] * vv[:, 0] + ex[:, 1] * vv[:, 1] + ex[:, 2] * vv[:, 2]
        ey = vv - i[:, None] * ex
        j = np.sqrt(ey[:, 0] * ey[:, 0] + ey[:, 1] * ey[:, 1] + ey[:, 2] * ey[:, 2])
        ey = ey / j[:, None]
        ez = np.stack(
            [
                ex[:, 1] * ey[:, 2] - ex[:, 2] * ey[:, 1],
                ex[:, 2] * ey[:, 0] - ex[:, 0] * ey[:, 2],
                ex[:, 0] * ey[:, 1] - ex[:, 1] * ey[:, 0],
            ],
            axis=1,
        )
        r1, r2, r3 = float(length[0]), float(length[1]), float(length[2])
        x = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d)
        y = (r1 * r1 - r3 * r3 + i * i + j * j - 2.0 * i * x) / (2.0 * j)
        h2 = r1 * r1 - x * x - y * y
        ok = (d > 0.0) & (j > 0.0) & (h2 >= 0.0)
        z = np.sqrt(h2) * branch
        p = centres[:, 0] + x[:, None] * ex + y[:, None] * ey + z[:, None] * ez
    p[~ok] = np.nan
    return p, ok


@numba.njit(cache=True)
def _inverse3(a: np.ndarray, out: np.ndarray) -> bool:  # pragma: no cover - compiled
    """Inverse of ``a`` (3, 3) into ``out`` by cofactors; False when singular to rounding."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    scale = 0.0
    for r in range(3):
        for c in range(3):
            scale = max(scale, abs(a[r, c]))
    if not abs(det) > 1e-14 * scale * scale * scale:
        return False
    inv = 1.0 / det
    out[0, 0] = c00 * inv
    out[1, 0] = c01 * inv
    out[2, 0] = c02 * inv
    out[0, 1] = (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) * inv
    out[1, 1] = (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) * inv
    out[2, 1] = (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) * inv
    out[0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) * inv
    out[1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) * inv
    out[2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) * inv
    return True


@numba.njit(cache=True, inline="always")
def _centre_rate(
    dw: np.ndarray, du: np.ndarray, dv: np.ndarray, a: int, r: int, j: int, c: float, s: float
) -> float:  # pragma: no cover - compiled
    """Component r of leg a's sphere centre's rate w.r.t. parameter j [m per unit], at the
    actuator's (cos, sin) = (c, s): ``dw + c du + s dv``."""
    value: float = dw[a, r, j] + c * du[a, r, j] + s * dv[a, r, j]
    return value


@numba.njit(parallel=True, cache=True)
def derivatives(
    q: np.ndarray,
    p: np.ndarray,
    ok: np.ndarray,
    w: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    length: np.ndarray,
    prismatic: np.ndarray,
    dw: np.ndarray,
    du: np.ndarray,
    dv: np.ndarray,
    dl: np.ndarray,
    dt: np.ndarray,
    second: bool,
    weights: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """First and second derivatives of the tool point w.r.t. the parameters.

    ``dw, du, dv`` (3, 3, k) and ``dl`` (3, k) are the sphere rates per actuator, ``dt`` (3, k)
    the tool offset's (world). Returns the Jacobian (N, 3, k) [m per unit], with ``second`` the
    Hessian (N, 3, k, k) (else empty), with ``weights`` (k,) (else empty) the sums
    ``sum_ij |H_cij| a_i a_j`` per component (N, 3). NaN where the nominal pose is not solved
    or the sphere normals are singular (a singular pose).
    """
    n = q.shape[0]
    k = dl.shape[1]
    jac = np.full((n, 3, k), np.nan)
    hess = np.full((n, 3, k, k) if second else (0, 3, k, k), np.nan)
    weighted = weights.shape[0] == k
    sums = np.full((n, 3) if weighted else (0, 3), np.nan)
    for blk in numba.prange((n + BLOCK - 1) // BLOCK):
        centres = np.empty((3, 3))
        a_mat = np.empty((3, 3))
        inv = np.empty((3, 3))
        dc = np.empty((k, 3, 3))  # dC_aj
        rel = np.empty((k, 3, 3))  # dp_j - dC_aj
        dp = np.empty((k, 3))
        rhs = np.empty(3)
        for i in range(blk * BLOCK, min(n, (blk + 1) * BLOCK)):
            if not ok[i]:
                continue
            for a in range(3):
                c, s = _centre(q, i, a, w, u, v, prismatic, centres[a])
                for r in range(3):
                    a_mat[a, r] = p[i, r] - centres[a, r]
                for j in range(k):
                    for r in range(3):
                        dc[j, a, r] = _centre_rate(dw, du, dv, a, r, j, c, s)
            if not _inverse3(a_mat, inv):
                continue
            for j in range(k):
                for a in range(3):
                    rhs[a] = (
                        a_mat[a, 0] * dc[j, a, 0] + a_mat[a, 1] * dc[j, a, 1] + a_mat[a, 2] * dc[j, a, 2]
                    ) + length[a] * dl[a, j]
                for r in range(3):
                    dp[j, r] = inv[r, 0] * rhs[0] + inv[r, 1] * rhs[1] + inv[r, 2] * rhs[2]
                    jac[i, r, j] = dp[j, r] + dt[r, j]
                for a in range(3):
                    for r in range(3):
                        rel[j, a, r] = dp[j, r] - dc[j, a, r]
            if not second and not weighted:
                continue
            if weighted:
                sums[i] = 0.0
            for j1 in range(k):
                for j2 in range(j1, k):
                    for a in range(3):
                        dot = rel[j1, a, 0] * rel[j2, a, 0] + rel[j1, a, 1] * rel[j2, a, 1]
                        rhs[a] = dl[a, j1] * dl[a, j2] - (dot + rel[j1, a, 2] * rel[j2, a, 2])
                    ww = 0.0
                    if weighted:
                        ww = weights[j1] * weights[j2] * (1.0 if j1 == j2 else 2.0)
                    for r in range(3):
                        h = inv[r, 0] * rhs[0] + inv[r, 1] * rhs[1] + inv[r, 2] * rhs[2]
                        if second:
                            hess[i, r, j1, j2] = h
                            hess[i, r, j2, j1] = h
                        if weighted:
                            sums[i, r] += abs(h) * ww
    return jac, hess, sums


@numba.njit(parallel=True, cache=True)
def solve_rows(
    pose: np.ndarray,
    deviations: np.ndarray,
    q: np.ndarray,
    w: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    length: np.ndarray,
    prismatic: np.ndarray,
    dw: np.ndarray,
    du: np.ndarray,
    dv: np.ndarray,
    dl: np.ndarray,
    tool: np.ndarray,
    dt: np.ndarray,
    branch: float,
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Tool points (R, 3) [m] and solved flags (R,) of rows: the variant of parameter
    ``deviations[r]`` (k,) at pose ``q[pose[r]]``, in closed form. ``tool`` (3,) is the nominal
    tool offset (world), ``dt`` (3, k) its rates."""
    n = pose.shape[0]
    k = dl.shape[1]
    points = np.full((n, 3), np.nan)
    ok = np.zeros(n, dtype=np.bool_)
    for blk in numba.prange((n + BLOCK - 1) // BLOCK):
        centres = np.empty((3, 3))
        radii = np.empty(3)
        out = np.empty(3)
        for row in range(blk * BLOCK, min(n, (blk + 1) * BLOCK)):
            i = pose[row]
            for a in range(3):
                c, s = _centre(q, i, a, w, u, v, prismatic, centres[a])
                radius = length[a]
                for j in range(k):
                    dj = deviations[row, j]
                    if dj != 0.0:
                        for r in range(3):
                            centres[a, r] += dj * _centre_rate(dw, du, dv, a, r, j, c, s)
                        radius += dj * dl[a, j]
                radii[a] = radius
            if _trilaterate(centres, radii, branch, out):
                for r in range(3):
                    acc = tool[r]
                    for j in range(k):
                        acc += dt[r, j] * deviations[row, j]
                    points[row, r] = out[r] + acc
                ok[row] = True
    return points, ok
