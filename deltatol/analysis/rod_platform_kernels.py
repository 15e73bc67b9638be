"""Compiled kernels of the rod-platform error model: as-built solves and second derivatives.

At a pose, the nominal platform pose ``(p0, R0)`` meets the six rod constraints

    f_k = 1/2 (|p + R b_k - E_k|^2 - l_k^2) = 0,   R = exp([theta]) R0,

with world elbow points ``E_k`` (the actuator's motion folded in). A variant changes the
geometry vector by ``g`` (:func:`deltatol.kinematics.rod_platform.geometry_vector`'s layout: elbows in
their joint frames, platform points, lengths, base translations, base rotation increments
(world), tool point); its elbows are ``E_k = t_a + dt_a + exp([dw_a]) (E0_k - t_a + M_k de_k)``
with ``M_k`` the actuator's frame at the pose. :func:`solve_rows` solves each (pose, variant)
row by Newton from the first-order prediction (:func:`solve_grid`: every variant at every
pose); ``deltatol.analysis.rod_platform_derivatives`` differentiates the solution implicitly.
Pure math on arrays, SI units; no I/O.
"""

from __future__ import annotations

import numba
import numpy as np

from deltatol.kinematics.rod_platform.geometry import N_RODS
from deltatol.kinematics.rod_platform.kernels import BLOCK, exp3

#: Newton stops when every rod length is met to this [m per m of the longest rod]
POLISHED = 1e-14
#: ... or to this [m] after a step under STEP_TOL [m or rad]
RESIDUAL_TOL = 1e-13
STEP_TOL = 1e-11
MAX_NEWTON = 30
#: first steps of a row's solve on the nominal pose's inverse constraint Jacobian
CHORD_STEPS = 4
#: work space of one row's solve (floats)
SCRATCH = 135


@numba.njit(cache=True)
def solve6(a: np.ndarray, b: np.ndarray) -> bool:
    """Solve ``a x = b`` in place (``b`` becomes x) by Gaussian elimination with partial pivoting;
    False when ``a`` is singular to rounding. ``a`` is overwritten."""
    n = b.shape[0]
    scale = 0.0
    for i in range(n):
        for j in range(n):
            scale = max(scale, abs(a[i, j]))
    if not scale > 0.0:
        return False
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(a[r, c]) > abs(a[piv, c]):
                piv = r
        if not abs(a[piv, c]) > 1e-14 * scale:
            return False
        if piv != c:
            for j in range(n):
                a[c, j], a[piv, j] = a[piv, j], a[c, j]
            b[c], b[piv] = b[piv], b[c]
        inv = 1.0 / a[c, c]
        for r in range(c + 1, n):
            f = a[r, c] * inv
            if f != 0.0:
                for j in range(c, n):
                    a[r, j] -= f * a[c, j]
                b[r] -= f * b[c]
    for c in range(n - 1, -1, -1):
        s = b[c]
        for j in range(c + 1, n):
            s -= a[c, j] * b[j]
        b[c] = s / a[c, c]
    return True


@numba.njit(cache=True)
def _as_built(
    i: int,
    g: np.ndarray,
    elbow0: np.ndarray,
    hip: np.ndarray,
    frames: np.ndarray,
    rod_actuator: np.ndarray,
    n_act: int,
    nominal: tuple[np.ndarray, np.ndarray, np.ndarray],
    scratch: np.ndarray,
) -> None:
    """The variant with geometry change ``g`` (m,) at pose ``i``: its world elbows, platform points,
    rod lengths and tool point into ``scratch`` (the layout of :func:`_solve_one`).
    ``nominal`` = (platform points, lengths, tool point) of the nominal geometry."""
    platform, length, tool = nominal
    e = scratch[0:18].reshape((N_RODS, 3))
    b = scratch[18:36].reshape((N_RODS, 3))
    lens = scratch[36:42]
    rot_a = scratch[42:51].reshape((3, 3))
    w = scratch[51:54]
    arm = scratch[54:57]
    t = scratch[57:60]
    o_len = 36
    o_bt = 42
    o_bw = 42 + 3 * n_act
    o_tool = 42 + 6 * n_act
    for k in range(N_RODS):
        a = rod_actuator[k]
        for r in range(3):
            s = elbow0[i, k, r] - hip[k, r]
            for c in range(3):
                s += frames[i, k, r, c] * g[3 * k + c]
            arm[r] = s
        for r in range(3):
            w[r] = g[o_bw + 3 * a + r]
        exp3(w, rot_a)
        for r in range(3):
            turned = rot_a[r, 0] * arm[0] + rot_a[r, 1] * arm[1] + rot_a[r, 2] * arm[2]
            e[k, r] = hip[k, r] + g[o_bt + 3 * a + r] + turned
            b[k, r] = platform[k, r] + g[18 + 3 * k + r]
        lens[k] = length[k] + g[o_len + k]
    for r in range(3):
        t[r] = tool[r] + g[o_tool + r]


@numba.njit(cache=True)
def _newton(i: int, inv: np.ndarray, polished: float, scratch: np.ndarray) -> bool:
    """Newton on the platform pose (``p``, ``rot`` of ``scratch``, started there) against the
    as-built rods of ``scratch``: the first ``CHORD_STEPS`` steps on the nominal pose's inverse
    constraint Jacobian ``inv[i]``, then Newton. False when it does not converge."""
    e = scratch[0:18].reshape((N_RODS, 3))
    b = scratch[18:36].reshape((N_RODS, 3))
    lens = scratch[36:42]
    w = scratch[51:54]
    p = scratch[60:63]
    rot = scratch[63:72].reshape((3, 3))
    turn = scratch[72:81].reshape((3, 3))
    jac = scratch[81:117].reshape((6, 6))
    rhs = scratch[117:123]
    rb = scratch[123:126]
    d = scratch[126:129]
    last = np.inf
    step = scratch[129:135]
    for it in range(CHORD_STEPS + MAX_NEWTON + 1):
        chord = it < CHORD_STEPS
        res = 0.0
        for k in range(N_RODS):
            for r in range(3):
                rb[r] = rot[r, 0] * b[k, 0] + rot[r, 1] * b[k, 1] + rot[r, 2] * b[k, 2]
                d[r] = p[r] + rb[r] - e[k, r]
            sq = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
            res = max(res, abs(np.sqrt(sq) - lens[k]))
            rhs[k] = -0.5 * (sq - lens[k] * lens[k])
            if not chord:
                jac[k, 0], jac[k, 1], jac[k, 2] = d[0], d[1], d[2]
                jac[k, 3] = rb[1] * d[2] - rb[2] * d[1]
                jac[k, 4] = rb[2] * d[0] - rb[0] * d[2]
                jac[k, 5] = rb[0] * d[1] - rb[1] * d[0]
        if not np.isfinite(res):
            return False
        if res < polished or (res < RESIDUAL_TOL and last < STEP_TOL):
            return True
        if chord:
            for r in range(6):
                acc = 0.0
                for c in range(6):
                    acc += inv[i, r, c] * rhs[c]
                step[r] = acc
            for r in range(6):
                rhs[r] = step[r]
        elif not solve6(jac, rhs):
            return False
        last = 0.0
        for r in range(6):
            last = max(last, abs(rhs[r]))
        for r in range(3):
            p[r] += rhs[r]
            w[r] = rhs[3 + r]
        exp3(w, turn)
        for c in range(3):
            x0, x1, x2 = rot[0, c], rot[1, c], rot[2, c]
            for r in range(3):
                rot[r, c] = turn[r, 0] * x0 + turn[r, 1] * x1 + turn[r, 2] * x2
    return False


@numba.njit(cache=True)
def _solve_one(
    i: int,
    g: np.ndarray,
    start: np.ndarray,
    elbow0: np.ndarray,
    hip: np.ndarray,
    frames: np.ndarray,
    p0: np.ndarray,
    r0: np.ndarray,
    rod_actuator: np.ndarray,
    n_act: int,
    platform: np.ndarray,
    length: np.ndarray,
    tool: np.ndarray,
    polished: float,
    max_tilt_cos: float,
    inv: np.ndarray,
    out: np.ndarray,
    scratch: np.ndarray,
) -> bool:
    """Solve the variant with geometry change ``g`` (m,) at pose ``i``; its tool point into
    ``out`` (3,). ``start`` (6,) is the first-order platform motion (dp, theta); the first
    ``CHORD_STEPS`` steps use the nominal pose's inverse constraint Jacobian ``inv[i]`` (a
    chord method: tolerances move it by parts per thousand), then Newton; ``scratch``
    (SCRATCH,) is work space (no allocation per row): the as-built elbows [0:18], platform
    points [18:36], lengths [36:42] and tool point [57:60], the platform pose p [60:63] and
    rot [63:72], and the stages' work arrays."""
    _as_built(i, g, elbow0, hip, frames, rod_actuator, n_act, (platform, length, tool), scratch)
    w = scratch[51:54]
    t = scratch[57:60]
    p = scratch[60:63]
    rot = scratch[63:72].reshape((3, 3))
    turn = scratch[72:81].reshape((3, 3))
    for r in range(3):
        p[r] = p0[i, r] + start[r]
        w[r] = start[3 + r]
    exp3(w, turn)
    for r in range(3):
        for c in range(3):
            rot[r, c] = turn[r, 0] * r0[i, 0, c] + turn[r, 1] * r0[i, 1, c] + turn[r, 2] * r0[i, 2, c]
    if not _newton(i, inv, polished, scratch):
        return False
    # tilt from the nominal platform rotation at this pose: trace(R R0^T) = 1 + 2 cos(angle)
    tr = 0.0
    for r in range(3):
        for c in range(3):
            tr += rot[r, c] * r0[i, r, c]
    if 0.5 * (tr - 1.0) < max_tilt_cos:
        return False
    for r in range(3):
        out[r] = p[r] + rot[r, 0] * t[0] + rot[r, 1] * t[1] + rot[r, 2] * t[2]
    return True


@numba.njit(parallel=True, cache=True)
def solve_rows(
    pose: np.ndarray,
    deviations: np.ndarray,
    rates: np.ndarray,
    motion: np.ndarray,
    elbow0: np.ndarray,
    hip: np.ndarray,
    frames: np.ndarray,
    p0: np.ndarray,
    r0: np.ndarray,
    rod_actuator: np.ndarray,
    n_act: int,
    platform: np.ndarray,
    length: np.ndarray,
    tool: np.ndarray,
    polished: float,
    max_tilt_cos: float,
    inv: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Tool points (R, 3) and ok flags (R,) of rows: pose ``pose[r]``, parameter deviations
    ``deviations[r]`` (k,), whose geometry change is ``rates @ deviations[r]`` (``rates`` (m, k)),
    Newton started at the first-order platform motion ``motion[pose[r]] @ deviations[r]``
    (``motion`` (N, 6, k))."""
    n = pose.shape[0]
    m, k = rates.shape
    points = np.full((n, 3), np.nan)
    ok = np.zeros(n, dtype=np.bool_)
    for blk in numba.prange((n + BLOCK - 1) // BLOCK):
        scratch = np.empty(SCRATCH)
        out = np.empty(3)
        change = np.empty(m)
        start = np.empty(6)
        for r in range(blk * BLOCK, min(n, (blk + 1) * BLOCK)):
            i = pose[r]
            for c in range(m):
                acc = 0.0
                for j in range(k):
                    acc += rates[c, j] * deviations[r, j]
                change[c] = acc
            for c in range(6):
                acc = 0.0
                for j in range(k):
                    acc += motion[i, c, j] * deviations[r, j]
                start[c] = acc
            if _solve_one(
                i, change, start, elbow0, hip, frames, p0, r0, rod_actuator, n_act,
                platform, length, tool, polished, max_tilt_cos, inv, out, scratch,
            ):  # fmt: skip
                points[r] = out
                ok[r] = True
    return points, ok


@numba.njit(parallel=True, cache=True)
def solve_grid(
    poses: np.ndarray,
    change: np.ndarray,
    motion: np.ndarray,
    deviations: np.ndarray,
    elbow0: np.ndarray,
    hip: np.ndarray,
    frames: np.ndarray,
    p0: np.ndarray,
    r0: np.ndarray,
    rod_actuator: np.ndarray,
    n_act: int,
    platform: np.ndarray,
    length: np.ndarray,
    tool: np.ndarray,
    polished: float,
    max_tilt_cos: float,
    inv: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Every variant (geometry changes ``change`` (M, m), deviations (M, k)) at every pose of
    ``poses`` (P,): tool points (P, M, 3) and ok (P, M). ``motion`` (N, 6, k) is the first-order
    platform motion per pose, the Newton start."""
    n_p = poses.shape[0]
    n_m = change.shape[0]
    k = deviations.shape[1]
    points = np.full((n_p, n_m, 3), np.nan)
    ok = np.zeros((n_p, n_m), dtype=np.bool_)
    total = n_p * n_m
    for blk in numba.prange((total + BLOCK - 1) // BLOCK):
        scratch = np.empty(SCRATCH)
        out = np.empty(3)
        start = np.empty(6)
        for row in range(blk * BLOCK, min(total, (blk + 1) * BLOCK)):
            a = row // n_m
            j = row % n_m
            i = poses[a]
            for r in range(6):
                s = 0.0
                for c in range(k):
                    s += motion[i, r, c] * deviations[j, c]
                start[r] = s
            if _solve_one(
                i, change[j], start, elbow0, hip, frames, p0, r0, rod_actuator, n_act,
                platform, length, tool, polished, max_tilt_cos, inv, out, scratch,
            ):  # fmt: skip
                points[a, j] = out
                ok[a, j] = True
    return points, ok
