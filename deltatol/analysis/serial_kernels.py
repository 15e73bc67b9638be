"""Compiled kernels of the serial-arm error model (``pinocchio_model``): the chain's forward
kinematics, the first-order map and the remainder bound (the exact errors of as-built variants
are ``serial_exact``'s).

Rigid motions are rows of 12 numbers, ``[R | p]`` (3, 4) row-major. The chain has ``J``
moving joints, root first. ``placements`` (J + 1, 12) holds each joint's nominal placement in
its parent joint's frame, then the tool frame's placement in the last joint's frame. A joint
``e`` moves by ``joint_type[e]``: ``REVOLUTE`` about the unit ``axis[e]`` of its frame,
``PRISMATIC`` along it, or ``GIVEN`` (its motion read from ``given`` (N, J, 12)); its value is
column ``column[e]`` of the poses ``q`` (N, n), or ``home[e]`` where the column is -1.
``kinds[e]`` is 0, 1 or 2 for a rotation about the frame's x, y or z axis (only the columns
it mixes are computed), else 3.

A parameter acts on a placement ``M`` as ``exp6(d xi) M`` with a twist ``xi = (v, w)`` in the
placement's parent frame; the parameters of one placement compose leftmost first. The
*terms* (T of them) are these twists in composition order (placements root first):
``term_place`` (T,) the placement, ``term_param`` (T,) the parameter, ``term_twist`` (T, 6).
Pure math, no I/O. Lengths [m], angles [rad].
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np

#: joint types
REVOLUTE, PRISMATIC, GIVEN = 0, 1, 2
#: below this rotation angle [rad] the exponential's coefficients come from their series
_SERIES_ANGLE = 1e-2
#: fewest poses per task given to a thread
_TASK = 256


@numba.njit(cache=True, inline="always")
def _mul(a: np.ndarray, ia: int, b: np.ndarray, ib: int, out: np.ndarray, io: int) -> None:  # pragma: no cover
    """``out[io] = a[ia] b[ib]`` for rigid motions (rows of 12); ``out[io]`` is neither input."""
    for i in range(3):
        a0, a1, a2 = a[ia, 4 * i], a[ia, 4 * i + 1], a[ia, 4 * i + 2]
        out[io, 4 * i] = a0 * b[ib, 0] + a1 * b[ib, 4] + a2 * b[ib, 8]
        out[io, 4 * i + 1] = a0 * b[ib, 1] + a1 * b[ib, 5] + a2 * b[ib, 9]
        out[io, 4 * i + 2] = a0 * b[ib, 2] + a1 * b[ib, 6] + a2 * b[ib, 10]
        out[io, 4 * i + 3] = a0 * b[ib, 3] + a1 * b[ib, 7] + a2 * b[ib, 11] + a[ia, 4 * i + 3]


@numba.njit(cache=True, inline="always")
def _copy(a: np.ndarray, ia: int, out: np.ndarray, io: int) -> None:  # pragma: no cover - compiled
    """``out[io] = a[ia]`` (rows of 12; loops compile far faster than array assignments)."""
    for i in range(12):
        out[io, i] = a[ia, i]


@numba.njit(cache=True, inline="always")
def _mul_motion(
    a: np.ndarray, ia: int, x: np.ndarray, ix: int, kind: int, out: np.ndarray, io: int
) -> None:  # pragma: no cover - compiled
    """``out[io] = a[ia] x[ix]`` for a joint motion of the given kind (see the module docstring)."""
    if kind == 3:
        _mul(a, ia, x, ix, out, io)
        return
    i1, i2 = (kind + 1) % 3, (kind + 2) % 3
    c, s = x[ix, 5 * i1], x[ix, 4 * i2 + i1]  # R[i1, i1], R[i2, i1]
    for i in range(3):
        ai1, ai2 = a[ia, 4 * i + i1], a[ia, 4 * i + i2]
        out[io, 4 * i + kind] = a[ia, 4 * i + kind]
        out[io, 4 * i + i1] = c * ai1 + s * ai2
        out[io, 4 * i + i2] = c * ai2 - s * ai1
        out[io, 4 * i + 3] = a[ia, 4 * i + 3]


@numba.njit(cache=True)
def _exp6(d: float, xi: np.ndarray, ix: int, out: np.ndarray, io: int) -> None:  # pragma: no cover - compiled
    """``out[io] = exp6(d xi[ix])`` for a twist ``(v, w)`` (6,) scaled by ``d``."""
    vx, vy, vz = d * xi[ix, 0], d * xi[ix, 1], d * xi[ix, 2]
    wx, wy, wz = d * xi[ix, 3], d * xi[ix, 4], d * xi[ix, 5]
    t2 = wx * wx + wy * wy + wz * wz
    if t2 < _SERIES_ANGLE * _SERIES_ANGLE:
        a = 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0)))
        b = 0.5 * (1.0 - t2 / 12.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0 * (1.0 - t2 / 90.0))))
        c = (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0 * (1.0 - t2 / 110.0)))) / 6.0
    else:
        theta = math.sqrt(t2)
        s = math.sin(theta)
        a = s / theta
        b = (1.0 - math.cos(theta)) / t2
        c = (theta - s) / (t2 * theta)
    # R = I + a hat(w) + b hat(w)^2 and V = I + b hat(w) + c hat(w)^2, hat(w)^2 = w w^T - t2 I
    xx, yy, zz = wx * wx - t2, wy * wy - t2, wz * wz - t2
    xy, xz, yz = wx * wy, wx * wz, wy * wz
    out[io, 0] = 1.0 + b * xx
    out[io, 1] = -a * wz + b * xy
    out[io, 2] = a * wy + b * xz
    out[io, 4] = a * wz + b * xy
    out[io, 5] = 1.0 + b * yy
    out[io, 6] = -a * wx + b * yz
    out[io, 8] = -a * wy + b * xz
    out[io, 9] = a * wx + b * yz
    out[io, 10] = 1.0 + b * zz
    out[io, 3] = (1.0 + c * xx) * vx + (-b * wz + c * xy) * vy + (b * wy + c * xz) * vz
    out[io, 7] = (b * wz + c * xy) * vx + (1.0 + c * yy) * vy + (-b * wx + c * yz) * vz
    out[io, 11] = (-b * wy + c * xz) * vx + (b * wx + c * yz) * vy + (1.0 + c * zz) * vz


@numba.njit(cache=True)
def _motions(
    q: np.ndarray,
    p: int,
    joint_type: np.ndarray,
    kinds: np.ndarray,
    axis: np.ndarray,
    column: np.ndarray,
    home: np.ndarray,
    given: np.ndarray,
    out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """``out[e]`` = joint ``e``'s motion at pose ``p`` (rows of 12)."""
    for e in range(joint_type.shape[0]):
        if joint_type[e] == GIVEN:
            for i in range(12):
                out[e, i] = given[p, e, i]
            continue
        value = q[p, column[e]] if column[e] >= 0 else home[e]
        for i in range(12):
            out[e, i] = 0.0
        if joint_type[e] == PRISMATIC:
            for i in range(3):
                out[e, 5 * i] = 1.0
                out[e, 4 * i + 3] = value * axis[e, i]
            continue
        c, s = math.cos(value), math.sin(value)
        kind = kinds[e]
        if kind < 3:  # about a frame axis: cos and sin themselves, exact zeros and ones
            i1, i2 = (kind + 1) % 3, (kind + 2) % 3
            out[e, 5 * kind] = 1.0
            out[e, 5 * i1] = c
            out[e, 5 * i2] = c
            out[e, 4 * i1 + i2] = -s
            out[e, 4 * i2 + i1] = s
            continue
        ux, uy, uz = axis[e, 0], axis[e, 1], axis[e, 2]
        r = 1.0 - c  # R = c I + s hat(u) + (1 - c) u u^T
        out[e, 0] = c + r * ux * ux
        out[e, 1] = -s * uz + r * ux * uy
        out[e, 2] = s * uy + r * ux * uz
        out[e, 4] = s * uz + r * uy * ux
        out[e, 5] = c + r * uy * uy
        out[e, 6] = -s * ux + r * uy * uz
        out[e, 8] = -s * uy + r * uz * ux
        out[e, 9] = s * ux + r * uz * uy
        out[e, 10] = c + r * uz * uz


@numba.njit(cache=True)
def _frames(
    placements: np.ndarray, motion: np.ndarray, kinds: np.ndarray, frames: np.ndarray
) -> None:  # pragma: no cover - compiled
    """``frames`` (J + 3, 12): the world frame each placement is expressed in (0: the world;
    e: joint e - 1 after its motion), then the tool pose; row J + 2 is scratch."""
    n_joints = motion.shape[0]
    scratch = n_joints + 2
    for i in range(12):
        frames[0, i] = 1.0 if i % 5 == 0 else 0.0
    for e in range(n_joints):
        _mul(frames, e, placements, e, frames, scratch)
        _mul_motion(frames, scratch, motion, e, kinds[e], frames, e + 1)
    _mul(frames, n_joints, placements, n_joints, frames, n_joints + 1)


@numba.njit(cache=True, nogil=True)
def _tool_poses(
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
    out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """``out[start:stop]`` = nominal tool poses (rows of 12)."""
    n_joints = joint_type.shape[0]
    frames = np.empty((n_joints + 3, 12))
    motion = np.empty((n_joints, 12))
    for p in range(start, stop):
        _motions(q, p, joint_type, kinds, axis, column, home, given, motion)
        _frames(placements, motion, kinds, frames)
        for i in range(12):
            out[p, i] = frames[n_joints + 1, i]


@numba.njit(cache=True)
def _world_terms(
    frames: np.ndarray, tool: int, term_place: np.ndarray, term_twist: np.ndarray, w: np.ndarray, u: np.ndarray
) -> None:  # pragma: no cover - compiled
    """World turn ``w`` (3, T) of each term, and ``u`` (3, T) its first-order move of the tool point."""
    px, py, pz = frames[tool, 3], frames[tool, 7], frames[tool, 11]
    for t in range(term_place.shape[0]):
        f = term_place[t]
        wx = frames[f, 0] * term_twist[t, 3] + frames[f, 1] * term_twist[t, 4] + frames[f, 2] * term_twist[t, 5]
        wy = frames[f, 4] * term_twist[t, 3] + frames[f, 5] * term_twist[t, 4] + frames[f, 6] * term_twist[t, 5]
        wz = frames[f, 8] * term_twist[t, 3] + frames[f, 9] * term_twist[t, 4] + frames[f, 10] * term_twist[t, 5]
        vx = frames[f, 0] * term_twist[t, 0] + frames[f, 1] * term_twist[t, 1] + frames[f, 2] * term_twist[t, 2]
        vy = frames[f, 4] * term_twist[t, 0] + frames[f, 5] * term_twist[t, 1] + frames[f, 6] * term_twist[t, 2]
        vz = frames[f, 8] * term_twist[t, 0] + frames[f, 9] * term_twist[t, 1] + frames[f, 10] * term_twist[t, 2]
        ox, oy, oz = frames[f, 3], frames[f, 7], frames[f, 11]
        vx += oy * wz - oz * wy  # + origin x w: the twist in the world
        vy += oz * wx - ox * wz
        vz += ox * wy - oy * wx
        w[0, t], w[1, t], w[2, t] = wx, wy, wz
        u[0, t] = vx + wy * pz - wz * py  # + w x tool point
        u[1, t] = vy + wz * px - wx * pz
        u[2, t] = vz + wx * py - wy * px


@numba.njit(cache=True, nogil=True)
def _linear(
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
    term_place: np.ndarray,
    term_param: np.ndarray,
    term_twist: np.ndarray,
    k: int,
    out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """``out[start:stop]`` (6, k each) = d(tool point, tool rotation) / d parameters, the sum of each
    parameter's terms."""
    n_joints = joint_type.shape[0]
    n_terms = term_place.shape[0]
    frames = np.empty((n_joints + 3, 12))
    motion = np.empty((n_joints, 12))
    w = np.empty((3, n_terms))
    u = np.empty((3, n_terms))
    g = np.empty((6, k))
    for p in range(start, stop):
        _motions(q, p, joint_type, kinds, axis, column, home, given, motion)
        _frames(placements, motion, kinds, frames)
        _world_terms(frames, n_joints + 1, term_place, term_twist, w, u)
        for i in range(6):
            for j in range(k):
                g[i, j] = 0.0
        for t in range(n_terms):
            j = term_param[t]
            for i in range(3):
                g[i, j] += u[i, t]
                g[3 + i, j] += w[i, t]
        for i in range(6):
            for j in range(k):
                out[p, i, j] = g[i, j]


@numba.njit(cache=True, nogil=True)
def _remainder(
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
    term_place: np.ndarray,
    term_param: np.ndarray,
    term_twist: np.ndarray,
    reach: np.ndarray,
    rotation: bool,
    out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """A bound of ``|exact - linear|`` of the tool point [m] (with ``rotation``: of the tool's
    rotation vector [rad]) for deviations ``|d_k| <= reach_k``, at poses ``start..stop``.

    Point: with ``x_t`` the tool point after the terms ``t..T`` (applied right to left), the
    exact point is ``p + sum_t d_t u_t + r`` with
    ``r = sum_t d_t w_t x (x_{t+1} - p) + (the exponentials' terms of order >= 2)``. Its
    second-order part ``sum_{t<s} d_t d_s w_t x u_s + sum_t d_t^2 / 2 w_t x u_t`` is bounded per
    component, ``|(w x u)_c| <= |w_c1| |u_c2| + |w_c2| |u_c1|`` summed with suffix sums (within
    about 10 % of the pairwise bound, in O(T)); the rest (third order and beyond) by
    recursions on norms, ``|x_t - p| <= D_t``, ``|r_t| <= R_t``, with the exponential series
    bounded by geometric ones (``sum_{n>=2} a^(n-1)/n! <= (a/2) / (1 - a/3)``); the result is
    ``min(R_1, second-order bound + rest)``.
    Rotation: in Gibbs vectors ``g = tan(theta/2) axis`` the composition is exact,
    ``g_ab = (g_a + g_b + g_a x g_b) / (1 - g_a.g_b)``; its second-order part
    ``sum_{t<s} g_t x g_s`` is bounded per component as above, the rest by norms (angles add up
    to at most their sum), and ``2 atan|G| - 2|G|``, ``2 tan(theta/2) - theta`` convert exactly.
    Infinite where the turns add up to pi / 2 or more (far outside any tolerance).
    """
    n_joints = joint_type.shape[0]
    n_terms = term_place.shape[0]
    frames = np.empty((n_joints + 3, 12))
    motion = np.empty((n_joints, 12))
    w = np.empty((3, n_terms))
    u = np.empty((3, n_terms))
    for p in range(start, stop):
        _motions(q, p, joint_type, kinds, axis, column, home, given, motion)
        _frames(placements, motion, kinds, frames)
        _world_terms(frames, n_joints + 1, term_place, term_twist, w, u)
        total = 0.0
        for t in range(n_terms):
            total += reach[term_param[t]] * math.sqrt(w[0, t] ** 2 + w[1, t] ** 2 + w[2, t] ** 2)
        if total >= 0.5 * math.pi:
            out[p] = np.inf
            continue
        b0 = b1 = b2 = 0.0  # the second-order bound, per component
        s0 = s1 = s2 = 0.0  # suffix sums over the terms applied so far (right of t)
        tail = 0.0
        if not rotation:
            shift = 0.0  # D_{t+1}
            rest = 0.0  # R_{t+1}
            for t in range(n_terms - 1, -1, -1):
                a = reach[term_param[t]]
                w0, w1, w2 = a * abs(w[0, t]), a * abs(w[1, t]), a * abs(w[2, t])
                u0, u1, u2 = a * abs(u[0, t]), a * abs(u[1, t]), a * abs(u[2, t])
                b0 += w1 * (s2 + 0.5 * u2) + w2 * (s1 + 0.5 * u1)
                b1 += w2 * (s0 + 0.5 * u0) + w0 * (s2 + 0.5 * u2)
                b2 += w0 * (s1 + 0.5 * u1) + w1 * (s0 + 0.5 * u0)
                s0 += u0
                s1 += u1
                s2 += u2
                al = a * math.sqrt(w[0, t] ** 2 + w[1, t] ** 2 + w[2, t] ** 2)
                moved = a * math.sqrt(u[0, t] ** 2 + u[1, t] ** 2 + u[2, t] ** 2) + al * shift
                psi2 = 0.5 * al / (1.0 - al / 3.0)
                psi3 = al * al / 6.0 / (1.0 - al / 4.0)
                tail += al * rest + 0.5 * al * al * shift + moved * psi3
                rest += al * shift + moved * psi2
                shift += moved * (1.0 + psi2)
            out[p] = min(rest, math.sqrt(b0 * b0 + b1 * b1 + b2 * b2) + tail)
        else:
            first = 0.0
            eps = 0.0  # bound of |G_{t+1} - sum_{s>t} g_s|
            angle = 0.0  # the turns applied so far
            big = 0.0  # tan(angle / 2)
            for t in range(n_terms - 1, -1, -1):
                norm = math.sqrt(w[0, t] ** 2 + w[1, t] ** 2 + w[2, t] ** 2)
                al = reach[term_param[t]] * norm
                if al == 0.0:
                    continue
                g = math.tan(0.5 * al)
                first += 2.0 * g - al
                f = 2.0 * g / norm  # the unit axis times 2 tan(alpha / 2)
                n0, n1, n2 = f * abs(w[0, t]), f * abs(w[1, t]), f * abs(w[2, t])
                b0 += 0.5 * (n1 * s2 + n2 * s1)  # 2 g_t x g_s = (1/2) (2 g_t) x (2 g_s)
                b1 += 0.5 * (n2 * s0 + n0 * s2)
                b2 += 0.5 * (n0 * s1 + n1 * s0)
                s0 += n0
                s1 += n1
                s2 += n2
                c = g * big
                tail += 2.0 * g * eps + 2.0 * c * (c + g + big) / (1.0 - c)
                eps += c * (1.0 + g + big) / (1.0 - c)
                angle += al
                big = math.tan(0.5 * angle)
            out[p] = first + math.sqrt(b0 * b0 + b1 * b1 + b2 * b2) + tail + 2.0 * (big - math.atan(big))


def _threads(kernel: Callable[..., None], n: int, args: tuple[object, ...], out: np.ndarray) -> np.ndarray:
    """``kernel(start, stop, *args, out)`` over the poses ``0..n`` in tasks shared by numba's
    number of threads (the kernels release the GIL; each pose is computed alone, so the result
    does not depend on the split)."""
    threads = numba.get_num_threads()
    tasks = min(4 * threads, n // _TASK)
    if threads <= 1 or tasks <= 1:
        kernel(0, n, *args, out)
        return out
    bounds = np.linspace(0, n, tasks + 1).astype(np.int64)
    with ThreadPoolExecutor(threads) as pool:
        for done in [pool.submit(kernel, int(a), int(b), *args, out) for a, b in itertools.pairwise(bounds)]:
            done.result()
    return out


def tool_poses(chain: tuple[np.ndarray, ...]) -> np.ndarray:
    """(N, 12) nominal tool poses; ``chain``: placements, q, joint_type, kinds, axis, column,
    home, given (see the module docstring)."""
    n = len(chain[1])
    return _threads(_tool_poses, n, chain, np.empty((n, 12)))


def linear(
    chain: tuple[np.ndarray, ...], term_place: np.ndarray, term_param: np.ndarray, term_twist: np.ndarray, k: int
) -> np.ndarray:
    """(N, 6, k) d(tool point [m], tool rotation [rad]) / d parameters, the sum of each
    parameter's terms (``_linear``)."""
    n = len(chain[1])
    return _threads(_linear, n, (*chain, term_place, term_param, term_twist, k), np.empty((n, 6, k)))


def remainder(
    chain: tuple[np.ndarray, ...],
    term_place: np.ndarray,
    term_param: np.ndarray,
    term_twist: np.ndarray,
    reach: np.ndarray,
    rotation: bool,
) -> np.ndarray:
    """(N,) a bound of ``|exact - linear|`` of the tool point [m] or rotation [rad] (``_remainder``)."""
    n = len(chain[1])
    return _threads(_remainder, n, (*chain, term_place, term_param, term_twist, reach, rotation), np.empty(n))
