"""Compiled kernels of the rod-platform error model: as-built solves and second derivatives.

At a pose, the nominal platform pose ``(p0, R0)`` meets the six rod constraints

    f_k = 1/2 (|p + R b_k - E_k|^2 - l_k^2) = 0,   R = exp([theta]) R0,

with world elbow points ``E_k`` (the actuator's motion folded in). A variant changes the
geometry vector by ``g`` (:func:`deltatol.kinematics.rod_platform.geometry_vector`'s layout: elbows in
their joint frames, platform points, lengths, base translations, base rotation increments
(world), tool point); its elbows are ``E_k = t_a + dt_a + exp([dw_a]) (E0_k - t_a + M_k de_k)``
with ``M_k`` the actuator's frame at the pose. :func:`solve_rows` solves each (pose, variant)
row by Newton from the first-order prediction; :func:`derivatives` differentiates the
solution implicitly, to first and second order, in closed form (no finite differences).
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
def _solve6(a: np.ndarray, b: np.ndarray) -> bool:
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
    (SCRATCH,) is work space (no allocation per row)."""
    e = scratch[0:18].reshape((N_RODS, 3))
    b = scratch[18:36].reshape((N_RODS, 3))
    lens = scratch[36:42]
    rot_a = scratch[42:51].reshape((3, 3))
    w = scratch[51:54]
    arm = scratch[54:57]
    t = scratch[57:60]
    p = scratch[60:63]
    rot = scratch[63:72].reshape((3, 3))
    turn = scratch[72:81].reshape((3, 3))
    jac = scratch[81:117].reshape((6, 6))
    rhs = scratch[117:123]
    rb = scratch[123:126]
    d = scratch[126:129]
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
    for r in range(3):
        p[r] = p0[i, r] + start[r]
        w[r] = start[3 + r]
    exp3(w, turn)
    for r in range(3):
        for c in range(3):
            rot[r, c] = turn[r, 0] * r0[i, 0, c] + turn[r, 1] * r0[i, 1, c] + turn[r, 2] * r0[i, 2, c]
    last = np.inf
    converged = False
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
            converged = True
            break
        if chord:
            for r in range(6):
                acc = 0.0
                for c in range(6):
                    acc += inv[i, r, c] * rhs[c]
                step[r] = acc
            for r in range(6):
                rhs[r] = step[r]
        elif not _solve6(jac, rhs):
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
    if not converged:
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


@numba.njit(cache=True)
def _cross_into(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@numba.njit(cache=True)
def _sym_turn(a: np.ndarray, b: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """``1/2 (a x (b x v) + b x (a x v))``: the second derivative of ``exp([theta]) v`` at 0."""
    ab = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    av = a[0] * v[0] + a[1] * v[1] + a[2] * v[2]
    bv = b[0] * v[0] + b[1] * v[1] + b[2] * v[2]
    for r in range(3):
        # a x (b x v) = b (a.v) - v (a.b); b x (a x v) = a (b.v) - v (a.b)
        out[r] = 0.5 * (b[r] * av + a[r] * bv) - v[r] * ab


@numba.njit(cache=True)
def _rod_vectors(
    r0: np.ndarray,
    p0: np.ndarray,
    elbow0: np.ndarray,
    platform: np.ndarray,
    tool: np.ndarray,
    rb: np.ndarray,
    d: np.ndarray,
    a_mat: np.ndarray,
    rt: np.ndarray,
) -> None:
    """At one nominal pose (``r0`` (3, 3), ``p0`` (3,), elbows (6, 3)): ``R0 b_k`` into ``rb``, the rod
    vectors into ``d`` (6, 3), the constraint Jacobian into ``a_mat`` (6, 6) and ``R0 t`` into ``rt``."""
    for kk in range(N_RODS):
        for r in range(3):
            rb[kk, r] = r0[r, 0] * platform[kk, 0] + r0[r, 1] * platform[kk, 1] + r0[r, 2] * platform[kk, 2]
        for r in range(3):
            d[kk, r] = p0[r] + rb[kk, r] - elbow0[kk, r]
        a_mat[kk, 0], a_mat[kk, 1], a_mat[kk, 2] = d[kk, 0], d[kk, 1], d[kk, 2]
        a_mat[kk, 3] = rb[kk, 1] * d[kk, 2] - rb[kk, 2] * d[kk, 1]
        a_mat[kk, 4] = rb[kk, 2] * d[kk, 0] - rb[kk, 0] * d[kk, 2]
        a_mat[kk, 5] = rb[kk, 0] * d[kk, 1] - rb[kk, 1] * d[kk, 0]
    for r in range(3):
        rt[r] = r0[r, 0] * tool[0] + r0[r, 1] * tool[1] + r0[r, 2] * tool[2]


@numba.njit(cache=True)
def _geometry_changes(
    frames: np.ndarray,
    elbow0: np.ndarray,
    hip: np.ndarray,
    r0: np.ndarray,
    rates: np.ndarray,
    rod_actuator: np.ndarray,
    n_act: int,
    work: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
) -> None:
    """Per parameter at one pose: the world change of each rod's elbow, platform point (R0 db),
    length, base turn and tool (R0 dt), into ``work`` = (me, dw, de, db, dl, dt, arm, turn)."""
    me, dw, de, db, dl, dt, arm, turn = work
    o_len = 36
    o_bt = 42
    o_bw = 42 + 3 * n_act
    o_tool = 42 + 6 * n_act
    for j in range(rates.shape[1]):
        for kk in range(N_RODS):
            a = rod_actuator[kk]
            for r in range(3):
                s = 0.0
                for c in range(3):
                    s += frames[kk, r, c] * rates[3 * kk + c, j]
                me[j, kk, r] = s
                dw[j, kk, r] = rates[o_bw + 3 * a + r, j]
            for r in range(3):
                arm[r] = elbow0[kk, r] - hip[kk, r]
            _cross_into(dw[j, kk], arm, turn)
            for r in range(3):
                de[j, kk, r] = me[j, kk, r] + rates[o_bt + 3 * a + r, j] + turn[r]
                s = 0.0
                for c in range(3):
                    s += r0[r, c] * rates[18 + 3 * kk + c, j]
                db[j, kk, r] = s
            dl[j, kk] = rates[o_len + kk, j]
        for r in range(3):
            s = 0.0
            for c in range(3):
                s += r0[r, c] * rates[o_tool + c, j]
            dt[j, r] = s


@numba.njit(cache=True)
def _invert6(a_mat: np.ndarray, lu: np.ndarray, rhs: np.ndarray, inv: np.ndarray) -> bool:
    """The inverse of ``a_mat`` (6, 6) into ``inv``, column by column; False when it is singular."""
    for c in range(6):
        lu[:, :] = a_mat
        rhs[:] = 0.0
        rhs[c] = 1.0
        if not _solve6(lu, rhs):
            return False
        inv[:, c] = rhs
    return True


@numba.njit(cache=True)
def _first_order(
    d: np.ndarray,
    rb: np.ndarray,
    rt: np.ndarray,
    length: np.ndarray,
    inv: np.ndarray,
    changes: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    work: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    motion: np.ndarray,
    jac: np.ndarray,
) -> None:
    """First order at one pose: ``A x_j = -(d_k . (R0 db_k - dE_k) - l_k dl_k)`` into ``x`` (k, 6),
    the total rod-vector rates ``rho_kj = dp_j + theta_j x R0 b_k + R0 db_kj - dE_kj`` into ``rho``,
    the platform motion (6, k) and the error Jacobian (6, k) of the pose.
    ``changes`` = (db, de, dl, dt), ``work`` = (rhs, x, rho, tmp)."""
    db, de, dl, dt = changes
    rhs, x, rho, tmp = work
    k = x.shape[0]
    for j in range(k):
        for kk in range(N_RODS):
            s = 0.0
            for r in range(3):
                s += d[kk, r] * (db[j, kk, r] - de[j, kk, r])
            rhs[kk] = -(s - length[kk] * dl[j, kk])
        for r in range(6):
            acc = 0.0
            for c in range(6):
                acc += inv[r, c] * rhs[c]
            x[j, r] = acc
    for j in range(k):
        th = x[j, 3:]
        for kk in range(N_RODS):
            _cross_into(th, rb[kk], tmp)
            for r in range(3):
                rho[j, kk, r] = x[j, r] + tmp[r] + db[j, kk, r] - de[j, kk, r]
        _cross_into(th, rt, tmp)
        for r in range(3):
            motion[r, j] = x[j, r]
            motion[3 + r, j] = x[j, 3 + r]
            jac[r, j] = x[j, r] + tmp[r] + dt[j, r]
            jac[3 + r, j] = x[j, 3 + r]


@numba.njit(cache=True)
def _pair_scalars(
    x: np.ndarray,
    d: np.ndarray,
    rb: np.ndarray,
    rt: np.ndarray,
    db: np.ndarray,
    scalars: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    tmp: np.ndarray,
) -> None:
    """The scalars shared by every pair of parameters (the second-order terms as dot products),
    into ``scalars`` = (d_rb, th_rt, d_th, th_rb, db_d):
    ``d.S(t1, t2) rb = 1/2 ((d.t2)(t1.rb) + (d.t1)(t2.rb)) - (d.rb)(t1.t2)``, ``d.(t1 x db2) = t1.(db2 x d)``."""
    d_rb, th_rt, d_th, th_rb, db_d = scalars
    for kk in range(N_RODS):
        d_rb[kk] = d[kk, 0] * rb[kk, 0] + d[kk, 1] * rb[kk, 1] + d[kk, 2] * rb[kk, 2]
    for j in range(x.shape[0]):
        th = x[j, 3:]
        th_rt[j] = th[0] * rt[0] + th[1] * rt[1] + th[2] * rt[2]
        for kk in range(N_RODS):
            d_th[j, kk] = d[kk, 0] * th[0] + d[kk, 1] * th[1] + d[kk, 2] * th[2]
            th_rb[j, kk] = th[0] * rb[kk, 0] + th[1] * rb[kk, 1] + th[2] * rb[kk, 2]
            _cross_into(db[j, kk], d[kk], tmp)
            db_d[j, kk, 0], db_d[j, kk, 1], db_d[j, kk, 2] = tmp[0], tmp[1], tmp[2]


@numba.njit(cache=True)
def _pair_rhs(
    a1: int,
    a2: int,
    t12: float,
    x: np.ndarray,
    rho: np.ndarray,
    dl: np.ndarray,
    scalars: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    turned: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool],
    work: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
) -> None:
    """The constraints' second derivatives for parameters ``a1``, ``a2`` (negated) into ``rhs``.
    ``turned`` = (d, elbow0, hip, dw, me, turns), ``work`` = (arm, s2, tmp, rhs)."""
    d_rb, _, d_th, th_rb, db_d = scalars
    d, elbow0, hip, dw, me, turns = turned
    arm, s2, tmp, rhs = work
    t1 = x[a1, 3:]
    t2 = x[a2, 3:]
    for kk in range(N_RODS):
        g = -dl[a1, kk] * dl[a2, kk]
        g += rho[a1, kk, 0] * rho[a2, kk, 0] + rho[a1, kk, 1] * rho[a2, kk, 1]
        g += rho[a1, kk, 2] * rho[a2, kk, 2]
        g += 0.5 * (d_th[a2, kk] * th_rb[a1, kk] + d_th[a1, kk] * th_rb[a2, kk]) - d_rb[kk] * t12
        g += t1[0] * db_d[a2, kk, 0] + t1[1] * db_d[a2, kk, 1] + t1[2] * db_d[a2, kk, 2]
        g += t2[0] * db_d[a1, kk, 0] + t2[1] * db_d[a1, kk, 1] + t2[2] * db_d[a1, kk, 2]
        if turns:  # d2 E_k = S(w1, w2) arm + w1 x M de_2 + w2 x M de_1 (base rotation increments)
            for r in range(3):
                arm[r] = elbow0[kk, r] - hip[kk, r]
            _sym_turn(dw[a1, kk], dw[a2, kk], arm, s2)
            _cross_into(dw[a1, kk], me[a2, kk], tmp)
            for r in range(3):
                s2[r] += tmp[r]
            _cross_into(dw[a2, kk], me[a1, kk], tmp)
            for r in range(3):
                s2[r] += tmp[r]
            g -= d[kk, 0] * s2[0] + d[kk, 1] * s2[1] + d[kk, 2] * s2[2]
        rhs[kk] = -g


@numba.njit(cache=True)
def _second_order(
    i: int,
    x: np.ndarray,
    rho: np.ndarray,
    dl: np.ndarray,
    dt: np.ndarray,
    rt: np.ndarray,
    inv: np.ndarray,
    scalars: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    turned: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool],
    work: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    weights: np.ndarray,
    hess: np.ndarray,
    sums: np.ndarray,
) -> None:
    """Second order at pose ``i``, every pair of parameters: the Hessian's row ``hess[i]`` (when
    ``hess`` has rows) and the weighted sums ``sums[i]`` (when ``sums`` has rows).
    ``work`` = (arm, s1, s2, tmp, rhs, sol)."""
    arm, s1, s2, tmp, rhs, sol = work
    th_rt = scalars[1]
    k = x.shape[0]
    second = hess.shape[0] > 0
    weighted = sums.shape[0] > 0
    for a1 in range(k):
        t1 = x[a1, 3:]
        for a2 in range(a1, k):
            t2 = x[a2, 3:]
            t12 = t1[0] * t2[0] + t1[1] * t2[1] + t1[2] * t2[2]
            _pair_rhs(a1, a2, t12, x, rho, dl, scalars, turned, (arm, s2, tmp, rhs))
            for r in range(6):
                acc = 0.0
                for c in range(6):
                    acc += inv[r, c] * rhs[c]
                sol[r] = acc
            # tool: dp_12 + theta_12 x R0 t + S(t1, t2) R0 t + t1 x R0 dt_2 + t2 x R0 dt_1
            th12 = sol[3:]
            _cross_into(th12, rt, tmp)
            for r in range(3):
                s1[r] = sol[r] + tmp[r] + 0.5 * (t2[r] * th_rt[a1] + t1[r] * th_rt[a2]) - rt[r] * t12
            _cross_into(t1, dt[a2], tmp)
            for r in range(3):
                s1[r] += tmp[r]
            _cross_into(t2, dt[a1], tmp)
            for r in range(3):
                s1[r] += tmp[r]
            if second:
                for r in range(3):
                    hess[i, r, a1, a2] = s1[r]
                    hess[i, r, a2, a1] = s1[r]
                    hess[i, 3 + r, a1, a2] = th12[r]
                    hess[i, 3 + r, a2, a1] = th12[r]
            if weighted:
                ww = weights[a1] * weights[a2] * (1.0 if a1 == a2 else 2.0)
                for r in range(3):
                    sums[i, r] += abs(s1[r]) * ww
                    sums[i, 3 + r] += abs(th12[r]) * ww


@numba.njit(parallel=True, cache=True)
def derivatives(
    elbow0: np.ndarray,
    hip: np.ndarray,
    frames: np.ndarray,
    p0: np.ndarray,
    r0: np.ndarray,
    ok0: np.ndarray,
    rod_actuator: np.ndarray,
    n_act: int,
    platform: np.ndarray,
    length: np.ndarray,
    tool: np.ndarray,
    rates: np.ndarray,
    second: bool,
    weights: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """First and second derivatives of the tool point and platform rotation w.r.t. parameters.

    ``rates`` (m, k) map parameter deviations to geometry-vector changes. Returns the platform
    motion per parameter (N, 6, k) (dp, theta), the error Jacobian (N, 6, k) (tool point [m],
    rotation vector [rad] per unit), with ``second`` its second derivatives (N, 6, k, k) (else
    an empty array), and with ``weights`` a (k,) (else empty) the weighted sums
    ``sum_ij |H_cij| a_i a_j`` per component (N, 6), without holding the Hessian, and the
    inverse constraint Jacobians (N, 6, 6) (the chord steps of the row solves). NaN where the
    nominal pose is not solved.

    Per pose, in stages: the rod vectors and constraint Jacobian (:func:`_rod_vectors`), the
    geometry's changes per parameter (:func:`_geometry_changes`), the Jacobian's inverse, first
    order (:func:`_first_order`), then the pairs of parameters (:func:`_second_order`).
    """
    n = elbow0.shape[0]
    k = rates.shape[1]
    o_bw = 42 + 3 * n_act
    motion = np.full((n, 6, k), np.nan)
    jac = np.full((n, 6, k), np.nan)
    hess = np.full((n, 6, k, k) if second else (0, 6, k, k), np.nan)
    weighted = weights.shape[0] == k
    sums = np.full((n, 6) if weighted else (0, 6), np.nan)
    inverse = np.full((n, 6, 6), np.nan)
    turns = False  # any base rotation rates (their second-order terms are skipped otherwise)
    for r in range(o_bw, o_bw + 3 * n_act):
        for j in range(k):
            if rates[r, j] != 0.0:
                turns = True
    for blk in numba.prange((n + BLOCK - 1) // BLOCK):
        rb = np.empty((N_RODS, 3))
        d = np.empty((N_RODS, 3))
        a_mat = np.empty((6, 6))
        rt = np.empty(3)
        de = np.empty((k, N_RODS, 3))  # d E_k / d delta_j
        me = np.empty((k, N_RODS, 3))  # M_k de_k (the elbow's own change, world)
        db = np.empty((k, N_RODS, 3))  # R0 d b_k
        dl = np.empty((k, N_RODS))
        dw = np.empty((k, N_RODS, 3))  # base rotation rate of rod k's actuator (world)
        dt = np.empty((k, 3))  # R0 d tool
        arm = np.empty(3)
        turn = np.empty(3)
        inv = np.empty((6, 6))
        lu = np.empty((6, 6))
        rhs = np.empty(6)
        x = np.empty((k, 6))
        rho = np.empty((k, N_RODS, 3))
        tmp = np.empty(3)
        s1 = np.empty(3)
        s2 = np.empty(3)
        sol = np.empty(6)
        scalars = (
            np.empty(N_RODS),
            np.empty(k),
            np.empty((k, N_RODS)),
            np.empty((k, N_RODS)),
            np.empty((k, N_RODS, 3)),
        )
        for i in range(blk * BLOCK, min(n, (blk + 1) * BLOCK)):
            if not ok0[i]:
                continue
            _rod_vectors(r0[i], p0[i], elbow0[i], platform, tool, rb, d, a_mat, rt)
            _geometry_changes(
                frames[i], elbow0[i], hip, r0[i], rates, rod_actuator, n_act, (me, dw, de, db, dl, dt, arm, turn)
            )
            # the constraint Jacobian's inverse, once a pose (every right-hand side below shares it)
            if not _invert6(a_mat, lu, rhs, inv):
                continue
            inverse[i] = inv
            _first_order(d, rb, rt, length, inv, (db, de, dl, dt), (rhs, x, rho, tmp), motion[i], jac[i])
            if not second and not weighted:
                continue
            if weighted:
                sums[i] = 0.0
            _pair_scalars(x, d, rb, rt, db, scalars, tmp)
            turned = (d, elbow0[i], hip, dw, me, turns)
            _second_order(
                i, x, rho, dl, dt, rt, inv, scalars, turned, (arm, s1, s2, tmp, rhs, sol), weights, hess, sums
            )
    return motion, jac, hess, sums, inverse
