"""Compiled kernel of the rod-platform error model's derivatives: first and second order.

At a pose, the nominal platform pose ``(p0, R0)`` meets the six rod constraints

    f_k = 1/2 (|p + R b_k - E_k|^2 - l_k^2) = 0,   R = exp([theta]) R0,

(:mod:`deltatol.analysis.rod_platform_kernels`, whose geometry-vector layout this shares).
:func:`derivatives` differentiates the solution implicitly w.r.t. parameter deviations, to
first and second order, in closed form (no finite differences), in named stages. Pure math on
arrays, SI units; no I/O.
"""

from __future__ import annotations

import numba
import numpy as np

from deltatol.analysis.rod_platform_kernels import solve6
from deltatol.kinematics.rod_platform.geometry import N_RODS
from deltatol.kinematics.rod_platform.kernels import BLOCK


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


@numba.njit(cache=True, inline="always")  # a stage of the fused per-pose loop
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


@numba.njit(cache=True, inline="always")  # a stage of the fused per-pose loop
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


@numba.njit(cache=True, inline="always")  # a stage of the fused per-pose loop
def _invert6(a_mat: np.ndarray, lu: np.ndarray, rhs: np.ndarray, inv: np.ndarray) -> bool:
    """The inverse of ``a_mat`` (6, 6) into ``inv``, column by column; False when it is singular."""
    for c in range(6):
        lu[:, :] = a_mat
        rhs[:] = 0.0
        rhs[c] = 1.0
        if not solve6(lu, rhs):
            return False
        inv[:, c] = rhs
    return True


@numba.njit(cache=True, inline="always")  # a stage of the fused per-pose loop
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


@numba.njit(cache=True, inline="always")  # a stage of the fused per-pose loop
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


@numba.njit(cache=True, inline="always")  # a stage of the fused per-pose loop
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


@numba.njit(cache=True, inline="always")  # a stage of the fused per-pose loop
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
