"""Compiled kernels of the exact errors of as-built variants of a serial arm (``pinocchio_model``):
the tables of as-built placements and the sweep over variants, ``lanes`` at a time. The chain
and its terms are as in ``serial_kernels``. Pure math, no I/O. Lengths [m], angles [rad].
"""

from __future__ import annotations

import math

import numba
import numpy as np

from deltatol.analysis.serial_kernels import _copy, _exp6, _frames, _motions, _mul, _mul_motion, _threads

#: how an as-built placement is found in ``exact`` (per placement)
NOMINAL, BY_SAMPLE, BY_CORNER, DIRECT = 0, 1, 2, 3


@numba.njit(cache=True)
def edited_table(nominal: np.ndarray, twists: np.ndarray, values: np.ndarray) -> np.ndarray:  # pragma: no cover
    """(S, 12) ``exp6(d_1 xi_1) ... exp6(d_n xi_n) M`` for each row ``d`` of ``values`` (S, n);
    ``nominal`` M (12,), ``twists`` (n, 6)."""
    rows, n = values.shape
    out = np.empty((rows, 12))
    work = np.empty((3, 12))  # edit, product, scratch
    for r in range(rows):
        for i in range(12):
            work[1, i] = nominal[i]
        for i in range(n - 1, -1, -1):  # the rightmost first
            _exp6(values[r, i], twists, i, work, 0)
            _mul(work, 0, work, 1, work, 2)
            _copy(work, 2, work, 1)
        _copy(work, 1, out, r)
    return out


@numba.njit(cache=True)
def corner_table(
    nominal: np.ndarray, twists: np.ndarray, low: np.ndarray, high: np.ndarray
) -> np.ndarray:  # pragma: no cover
    """(2^n, 12) ``exp6(d_1 xi_1) ... exp6(d_n xi_n) M`` for every ``d_i`` in ``(low_i, high_i)``,
    row ``code`` with bit ``i - 1`` set where ``d_i = high_i``. Built from the right: each
    parameter doubles the table with one product per row (2n exponentials in all)."""
    n = twists.shape[0]
    out = np.empty((1 << n, 12))
    suffix = np.empty((1 << n, 12))  # rows indexed by code >> i, for the parameters i..n-1
    for i in range(12):
        suffix[0, i] = nominal[i]
    edit = np.empty((2, 12))
    for i in range(n - 1, -1, -1):
        _exp6(low[i], twists, i, edit, 0)
        _exp6(high[i], twists, i, edit, 1)
        rows = 1 << (n - 1 - i)
        for c in range(rows):
            _mul(edit, 0, suffix, c, out, 2 * c)
            _mul(edit, 1, suffix, c, out, 2 * c + 1)
        for c in range(2 * rows):
            _copy(out, c, suffix, c)
    return suffix


@numba.njit(cache=True)
def two_values(dev: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
    """Per parameter of ``dev`` (N, M, k), two values it takes (``low <= high``; equal when one
    was seen) and whether no third one was seen (NaN counts as a third). The poses are read in
    turn until every parameter has shown two values (a box's corners mostly show both in the
    first poses): ``exact`` checks every variant against them anyway."""
    n, m, k = dev.shape
    low = np.empty(k)
    high = np.empty(k)
    for j in range(k):
        low[j] = high[j] = dev[0, 0, j]
    ok = np.ones(k, dtype=np.bool_)
    for j in range(k):
        ok[j] = low[j] == low[j]
    for i in range(n):
        for c in range(m):
            for j in range(k):
                x = dev[i, c, j]
                if (x != low[j]) & (x != high[j]):  # rare: no branch on which of the two it is
                    if low[j] == high[j] and x == x:
                        low[j], high[j] = min(low[j], x), max(low[j], x)
                    else:
                        ok[j] = False
        done = True
        for j in range(k):
            done &= (low[j] != high[j]) | (not ok[j])
        if done:
            break
    return low, high, ok


@numba.njit(cache=True)
def _mul_lanes(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """``out = a b`` lane by lane: rigid motions as columns of (12, lanes) arrays (the lanes'
    loop innermost, its length known at run time only: LLVM vectorises it)."""
    lanes = a.shape[1]
    for i in range(3):
        for j in range(4):
            for v in range(lanes):
                out[4 * i + j, v] = (
                    a[4 * i, v] * b[j, v] + a[4 * i + 1, v] * b[4 + j, v] + a[4 * i + 2, v] * b[8 + j, v]
                )
        for v in range(lanes):
            out[4 * i + 3, v] += a[4 * i + 3, v]


@numba.njit(cache=True)
def _mul_motion_lanes(a: np.ndarray, x: np.ndarray, ix: int, kind: int, out: np.ndarray) -> None:  # pragma: no cover
    """``out = a x[ix]`` lane by lane, one joint motion for every lane."""
    lanes = a.shape[1]
    if kind == 3:
        for i in range(3):
            for j in range(4):
                x0, x1, x2 = x[ix, j], x[ix, 4 + j], x[ix, 8 + j]
                for v in range(lanes):
                    out[4 * i + j, v] = a[4 * i, v] * x0 + a[4 * i + 1, v] * x1 + a[4 * i + 2, v] * x2
            for v in range(lanes):
                out[4 * i + 3, v] += a[4 * i + 3, v]
        return
    i1, i2 = (kind + 1) % 3, (kind + 2) % 3
    c, s = x[ix, 5 * i1], x[ix, 4 * i2 + i1]
    for i in range(3):
        for v in range(lanes):
            out[4 * i + kind, v] = a[4 * i + kind, v]
            out[4 * i + i1, v] = c * a[4 * i + i1, v] + s * a[4 * i + i2, v]
            out[4 * i + i2, v] = c * a[4 * i + i2, v] - s * a[4 * i + i1, v]
            out[4 * i + 3, v] = a[4 * i + 3, v]


@numba.njit(cache=True, nogil=True)
def _exact(
    start: int,
    stop: int,
    placements: np.ndarray,
    q: np.ndarray,
    joint_type: np.ndarray,
    kinds: np.ndarray,
    axis: np.ndarray,
    column: np.ndarray,
    home: np.ndarray,
    given: np.ndarray,
    rows: np.ndarray,
    columns: np.ndarray,
    offset: np.ndarray,
    mode: np.ndarray,
    params: np.ndarray,
    twists: np.ndarray,
    count: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    dev: np.ndarray,
    samples: int,
    lanes: int,
    out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """``out[start:stop]`` (S, 6 each) = tool errors (point [m], rotation vector [rad]) of
    as-built variants.

    The as-built placements are tabulated: ``rows`` (R, 12), and the same as ``columns``
    (12, R). Placement ``e``'s, by ``mode[e]``: ``NOMINAL`` the nominal placement;
    ``BY_SAMPLE`` column ``offset[e] + s`` for variant ``s`` (a multiple of ``lanes`` columns
    per placement, the last repeated); ``BY_CORNER`` row ``offset[e] + code``, bit ``i`` of the
    code set where the deviation of its parameter ``params[e, i]`` equals ``high`` of it, not
    where it equals ``low`` (a variant with any other value there is computed as ``DIRECT``);
    ``DIRECT`` the product of the exponentials of its ``count[e]`` twists ``twists[e, i]`` (6,)
    with the deviations ``dev`` (N, S, k), times the nominal placement. ``samples`` is S
    (``dev`` may be a dummy when no placement is ``DIRECT`` or ``BY_CORNER``). The variants of
    a pose go ``lanes`` at a time, side by side (the lanes' loops innermost: vectorised).
    """
    n_joints = joint_type.shape[0]
    places = n_joints + 1
    frames = np.empty((n_joints + 3, 12))
    motion = np.empty((n_joints, 12))
    fixed = np.empty((places, 12))  # nominal placement times the joint's motion
    acc = np.empty((12, lanes))
    tmp = np.empty((12, lanes))
    edit = np.empty((12, lanes))
    built = np.empty((3, 12))  # a DIRECT placement: product, exponential, scratch
    tool = np.empty(12)
    for p in range(start, stop):
        _motions(q, p, joint_type, kinds, axis, column, home, given, motion)
        _frames(placements, motion, kinds, frames)
        for i in range(12):
            tool[i] = frames[n_joints + 1, i]
        for e in range(n_joints):
            _mul_motion(placements, e, motion, e, kinds[e], fixed, e)
        _copy(placements, n_joints, fixed, n_joints)
        for first in range(0, samples, lanes):
            for e in range(places):
                how = mode[e]
                if how == NOMINAL:
                    if e == 0:
                        for i in range(12):
                            for v in range(lanes):
                                acc[i, v] = fixed[0, i]
                    else:
                        _mul_motion_lanes(acc, fixed, e, 3, tmp)
                        acc, tmp = tmp, acc
                    continue
                if how == BY_SAMPLE:
                    base = np.uint64(offset[e] + first)  # unsigned: no negative-index test, vectorised
                    for i in range(12):
                        for v in range(lanes):
                            edit[i, v] = columns[i, base + np.uint64(v)]
                else:  # written out here, not called: the corner rows go straight into the lanes
                    for v in range(lanes):
                        s = min(first + v, samples - 1)  # the last lanes repeat the last variant
                        listed = how == BY_CORNER
                        c = 0
                        if listed:
                            for i in range(count[e]):
                                j = params[e, i]
                                x = dev[p, s, j]
                                up = x == high[j]
                                listed &= up | (x == low[j])
                                c |= int(up) << i
                        if listed:
                            row = np.uint64(offset[e] + c)
                            for i in range(12):
                                edit[i, v] = rows[row, i]
                            continue
                        # DIRECT (or a value the table lacks): the exponentials of the deviations
                        _copy(placements, e, built, 0)
                        for i in range(count[e] - 1, -1, -1):
                            _exp6(dev[p, s, params[e, i]], twists[e], i, built, 1)
                            _mul(built, 1, built, 0, built, 2)
                            _copy(built, 2, built, 0)
                        for i in range(12):
                            edit[i, v] = built[0, i]
                if e == 0:
                    for i in range(12):
                        for v in range(lanes):
                            tmp[i, v] = edit[i, v]
                else:
                    _mul_lanes(acc, edit, tmp)
                if e < n_joints:
                    _mul_motion_lanes(tmp, motion, e, kinds[e], acc)
                else:
                    acc, tmp = tmp, acc
            for v in range(min(lanes, samples - first)):
                s = first + v
                out[p, s, 0] = acc[3, v] - tool[3]
                out[p, s, 1] = acc[7, v] - tool[7]
                out[p, s, 2] = acc[11, v] - tool[11]
                # the rotation vector of R tool_R^T, from its trace and antisymmetric part
                trace = 0.0
                ax = 0.0
                ay = 0.0
                az = 0.0
                for j in range(3):
                    r0, r1, r2 = acc[j, v], acc[4 + j, v], acc[8 + j, v]
                    n0, n1, n2 = tool[j], tool[4 + j], tool[8 + j]
                    trace += r0 * n0 + r1 * n1 + r2 * n2
                    ax += r2 * n1 - r1 * n2
                    ay += r0 * n2 - r2 * n0
                    az += r1 * n0 - r0 * n1
                sin2 = math.sqrt(ax * ax + ay * ay + az * az)  # 2 sin(theta)
                small = sin2 < 1e-8
                scale = 0.5 + sin2 * sin2 / 48.0 if small else math.atan2(0.5 * sin2, 0.5 * (trace - 1.0)) / sin2
                out[p, s, 3] = ax * scale
                out[p, s, 4] = ay * scale
                out[p, s, 5] = az * scale


def exact(chain: tuple[np.ndarray, ...], *tables: object, samples: int, lanes: int) -> np.ndarray:
    """(N, S, 6) tool errors of as-built variants (``_exact``; ``tables``: its arguments from
    ``rows`` to ``dev``)."""
    n = len(chain[1])
    return _threads(_exact, n, (*chain, *tables, samples, lanes), np.empty((n, samples, 6)))
