"""The exact, vectorised solve of a rod-platform mechanism's six rod constraints.

    |p + R b_k - X_a(k)(q) e_k| = l_k,   k = 1..6,

by Newton over a batch of poses and of as-built geometries at once, from the equal-rod
(three-sphere) closed form's guess. Pure numpy; SI units.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from deltatol.errors import ModelError
from deltatol.kinematics.rod_platform.geometry import _BATCHED, RodPlatform, _as_batch, _rodrigues, _rotation_angle

RESIDUAL_TOL = 1e-13  # [m] rod-length residual accepted as converged
MAX_TILT = np.radians(5.0)  # [rad] platform rotation allowed away from the nominal one
MAX_NEWTON = 30
_STEP_TOL = 1e-11  # [m or rad] Newton step under which a row that meets RESIDUAL_TOL stops
_POLISHED = 1e-14  # [m per m of rod] residual at which a row stops at once
_CHUNK_ROWS = 1 << 15  # rows (variant x pose) solved at once: bounded memory, cache-friendly


@dataclass(frozen=True)
class _Arms:
    """Per-variant world vectors (B, 6, 3) of the rods' elbows: ``E = w + c u + s v`` with
    ``c, s = cos q, sin q`` for a revolute actuator, ``c, s = q, 0`` for a prismatic one."""

    w: np.ndarray
    u: np.ndarray
    v: np.ndarray


def _arms(geom: RodPlatform) -> _Arms:
    act = geom.rod_actuator
    rot = geom.base_rotation[:, act]  # (B, 6, 3, 3)
    trans = geom.base_translation[:, act]
    axis = geom.axis[act]  # (6, 3)
    e = geom.elbow
    r_axis = np.einsum("bkij,kj->bki", rot, axis)
    r_e = np.einsum("bkij,bkj->bki", rot, e)
    along = np.einsum("kj,bkj->bk", axis, e)[..., None] * r_axis
    r_ae = np.einsum("bkij,bkj->bki", rot, np.cross(axis[None], e))
    pris = geom.prismatic[act][None, :, None]
    return _Arms(
        np.where(pris, trans + r_e, trans + along),
        np.where(pris, r_axis, r_e - along),
        np.where(pris, 0.0, r_ae),
    )


def _cos_sin(geom: RodPlatform, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-actuator ``c, s`` (N, A) of the elbow formula."""
    if geom.prismatic.all():
        return q, np.zeros_like(q)
    c, s = np.cos(q), np.sin(q)
    if geom.prismatic.any():
        c, s = np.where(geom.prismatic, q, c), np.where(geom.prismatic, 0.0, s)
    return c, s


def _elbows(geom: RodPlatform, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World elbow points (B, N, 6, 3), their d/dq (B, N, 6, 3) and the vectors hip -> elbow (B, N, 6, 3).

    ``geom`` carries one batch axis B (possibly 1); ``q`` is (N, A).
    """
    arms = _arms(geom)
    act = geom.rod_actuator
    c, s = _cos_sin(geom, q)
    ck, sk = c[None, :, act, None], s[None, :, act, None]
    u, v = arms.u[:, None], arms.v[:, None]
    points = arms.w[:, None] + ck * u + sk * v
    pris = geom.prismatic[act][None, None, :, None]
    rev_d = np.cos(q)[None, :, act, None] * v - np.sin(q)[None, :, act, None] * u
    d_points = np.where(pris, np.broadcast_to(u, points.shape), rev_d)
    trans = geom.base_translation[:, act][:, None]
    return points, d_points, points - trans


def _groups(geom: RodPlatform) -> list[np.ndarray] | None:
    groups = [np.flatnonzero(geom.rod_actuator == a) for a in range(geom.n_actuated)]
    return groups if len(groups) == 3 and all(g.size for g in groups) else None


def _centres(
    geom: RodPlatform, q: np.ndarray, arms: _Arms | None = None, cs: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[np.ndarray, ...] | None:
    """Sphere centres (B, N, 3, 3) and radii (B, 1, 3) of the equal-rod approximation (each
    actuator's rods averaged; exact for a parallelogram of equal rods), and each rod's offset
    from its actuator's average, (B, 6, 3) three times: ``E_k - R0 b_k = C_a + dw + c du + s dv``."""
    groups = _groups(geom)
    if groups is None:
        return None
    arms = _arms(geom) if arms is None else arms
    rb = np.einsum("ij,bkj->bki", geom.rotation0, geom.platform_point)  # (B, 6, 3)
    act = geom.rod_actuator
    means = []
    for vec in (arms.w - rb, arms.u, arms.v):
        mean = np.stack([vec[:, g].mean(axis=1) for g in groups], axis=1)  # (B, 3, 3)
        means.append((mean, vec - mean[:, act]))
    (w, dw), (u, du), (v, dv) = means
    c, s = _cos_sin(geom, q) if cs is None else cs
    centres = w[:, None] + c[None, :, :, None] * u[:, None] + s[None, :, :, None] * v[:, None]
    radii = np.stack([geom.length[:, g].mean(axis=1) for g in groups], axis=1)[:, None]
    return centres, radii, dw, du, dv


def _side(geom: RodPlatform, q: np.ndarray, p: np.ndarray) -> np.ndarray | None:
    """Signed height (N,) of platform origins ``p`` over the plane of the sphere centres (one geometry)."""
    batch, _ = _as_batch(geom)
    cr = _centres(batch, q)
    if cr is None:
        return None
    return _height(cr[0][0], p)


def _height(c: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Signed distances (...) of points ``p`` (..., 3) from the planes through centres ``c`` (..., 3, 3)."""
    n = np.cross(c[..., 1, :] - c[..., 0, :], c[..., 2, :] - c[..., 0, :])
    out: np.ndarray = np.einsum("...i,...i->...", p - c[..., 0, :], n) / np.linalg.norm(n, axis=-1)
    return out


def _guess(geom: RodPlatform, cr: tuple[np.ndarray, ...] | None) -> np.ndarray:
    """Platform origins (B, N, 3) from three spheres (the equal-rod closed form), on the home side."""
    if cr is None:
        raise ModelError("the start guess needs three actuators with rods each; pass start=")
    c, rad = cr[0], cr[1]
    c1, c2, c3 = c[..., 0, :], c[..., 1, :], c[..., 2, :]
    r1, r2, r3 = rad[..., 0], rad[..., 1], rad[..., 2]
    ex = c2 - c1
    d = np.sqrt(np.einsum("...j,...j->...", ex, ex))
    ex = ex / d[..., None]
    v = c3 - c1
    i = np.einsum("...j,...j->...", ex, v)
    ey = v - i[..., None] * ex
    j = np.sqrt(np.einsum("...j,...j->...", ey, ey))
    ey = ey / j[..., None]
    ez = np.cross(ex, ey)
    x = (r1**2 - r2**2 + d**2) / (2 * d)
    y = (r1**2 - r3**2 + i**2 + j**2 - 2 * i * x) / (2 * j)
    z = np.sqrt(np.maximum(r1**2 - x**2 - y**2, 0.0))
    z *= geom.branch  # ez is along the normal of the centres' plane: the height's sign is the branch
    out: np.ndarray = c1 + x[..., None] * ex + y[..., None] * ey + z[..., None] * ez
    return out


@dataclass(frozen=True)
class _Solved:
    p: np.ndarray  # (B, N, 3) platform origin
    rot: np.ndarray  # (B, N, 3, 3)
    ok: np.ndarray  # (B, N)
    moved: np.ndarray  # flat rows whose rotation is not rotation0 (Newton or start rows)


def _turn(rot: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """``R b_k`` (n, 6, 3) for rotations (n, 3, 3) and points (n, 6, 3), without einsum's overhead."""
    out: np.ndarray = (
        pts[..., 0, None] * rot[:, None, :, 0]
        + pts[..., 1, None] * rot[:, None, :, 1]
        + pts[..., 2, None] * rot[:, None, :, 2]
    )
    return out


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _newton(
    active: np.ndarray,
    failed: np.ndarray,
    p_f: np.ndarray,
    rot_f: np.ndarray,
    arms: _Arms,
    c: np.ndarray,
    s: np.ndarray,
    geom: RodPlatform,
    n_poses: int,
) -> None:
    """Newton on flat rows ``active``, in place on ``p_f`` (R, 3), ``rot_f`` (R, 3, 3) and ``failed``.

    Unknowns: the platform origin and a world rotation increment (``R <- exp([w]) R``); the
    rows still iterating are kept compact and written back as they finish. A row stops when
    its rod-length residual is near the rounding floor (``_POLISHED`` per metre of the longest
    rod), or under ``RESIDUAL_TOL`` after a step under ``_STEP_TOL`` (one polishing step past
    quadratic convergence).
    """
    act = geom.rod_actuator
    bi, ni = active // n_poses, active % n_poses
    el = arms.w[bi] + c[ni][:, act, None] * arms.u[bi] + s[ni][:, act, None] * arms.v[bi]  # (n, 6, 3)
    pts, lens = geom.platform_point[bi], geom.length[bi]
    rows, p, rot = active, p_f[active], rot_f[active]
    last = np.full(rows.size, np.inf)
    polished = _POLISHED * max(1.0, float(geom.length.max()))  # near the rounding floor of |d| - l
    for _ in range(MAX_NEWTON + 1):
        rb = _turn(rot, pts)
        d = p[:, None, :] + rb - el
        sq = (d * d).sum(axis=-1)
        res = np.abs(np.sqrt(sq) - lens).max(axis=1)
        done = (res < polished) | ((res < RESIDUAL_TOL) & (last < _STEP_TOL))
        bad = ~np.isfinite(res)
        finish = done | bad
        if finish.any():
            p_f[rows[finish]], rot_f[rows[finish]] = p[finish], rot[finish]
            failed[rows[bad]] = True
            keep = ~finish
            rows, p, rot, el, pts, lens = rows[keep], p[keep], rot[keep], el[keep], pts[keep], lens[keep]
            rb, d, sq = rb[keep], d[keep], sq[keep]
        if rows.size == 0:
            return
        f = 0.5 * (sq - lens**2)
        jac = np.concatenate([d, _cross(rb, d)], axis=-1)  # (n, 6, 6)
        try:
            step = np.linalg.solve(jac, -f[..., None])[..., 0]
        except np.linalg.LinAlgError:  # some singular rows: solve the others, fail these
            singular = ~(np.abs(np.linalg.det(jac)) > 1e-300)
            step = np.full((rows.size, 6), np.nan)
            if (~singular).any():
                step[~singular] = np.linalg.solve(jac[~singular], -f[~singular][..., None])[..., 0]
        p = p + step[:, :3]
        rot = _rodrigues(step[:, 3:]) @ rot
        last = np.abs(step).max(axis=1)
        last[~np.isfinite(last)] = np.inf
        p[~np.isfinite(step).all(axis=1)] = np.nan  # a singular row fails at the next check
    p_f[rows], rot_f[rows] = p, rot
    failed[rows] = True


def _solve(
    geom: RodPlatform,
    q: np.ndarray,
    start: tuple[np.ndarray, np.ndarray] | None = None,
    cs: tuple[np.ndarray, np.ndarray] | None = None,
) -> _Solved:
    """Newton on the six rod constraints; ``geom`` has one batch axis B, ``q`` is (N, A); ``cs``
    the poses' :func:`_cos_sin` when already known."""
    arms = _arms(geom)
    act = geom.rod_actuator
    cs = _cos_sin(geom, q) if cs is None else cs
    c, s = cs
    b_n, n_poses = geom.length.shape[0], q.shape[0]
    shape = (b_n, n_poses)
    centres = _centres(geom, q, arms, cs)
    pts, lens = geom.platform_point, geom.length
    # d_k = p + R b_k - E_k, E_k = w_k + c u_k + s v_k
    ck, sk = c[None, :, act, None], s[None, :, act, None]
    if start is None and centres is not None:
        p = _guess(geom, centres)
        rot = np.empty((*shape, 3, 3))
        rot[:] = geom.rotation0
        # rod k of actuator a: d_k = (p - C_a) - (dw_k + c du_k + s dv_k); du = dv = 0 for parallelograms
        _, _, dw, du, dv = centres
        d = (p[:, :, None, :] - centres[0])[:, :, act] - dw[:, None]
        if du.any():
            d -= ck * du[:, None]
        if dv.any():
            d -= sk * dv[:, None]
    else:
        if start is None:
            raise ModelError("the start guess needs three actuators with rods each; pass start=")
        rot = np.array(np.broadcast_to(start[1], (*shape, 3, 3)), dtype=float)
        p = np.broadcast_to(start[0], (*shape, 3)) - np.einsum("bnij,bj->bni", rot, geom.tool)
        d = p[..., None, :] + np.einsum("bnij,bkj->bnki", rot, pts) - arms.w[:, None]
        d -= ck * arms.u[:, None]
        d -= sk * arms.v[:, None]
    sq = np.einsum("bnki,bnki->bnk", d, d)
    # |d| - l = (|d|^2 - l^2) / (|d| + l): compared with the shortest rod's 2 l, a little stricter
    err = (np.abs(sq - lens[:, None] ** 2).max(axis=-1) / (2 * lens.min(axis=-1)[:, None])).reshape(-1)
    active = np.flatnonzero(~(err < RESIDUAL_TOL))  # NaN rows are active too, and fail
    checked = active if start is None else np.arange(b_n * n_poses)
    failed = np.zeros(b_n * n_poses, dtype=bool)
    p_f, rot_f = p.reshape(-1, 3).copy(), rot.reshape(-1, 3, 3)
    if active.size:
        _newton(active, failed, p_f, rot_f, arms, c, s, geom, n_poses)
    if checked.size:  # Newton may have tilted the platform away or crossed to the mirror assembly
        tilt = _rotation_angle(rot_f[checked] @ geom.rotation0.T)
        failed[checked[~(tilt < MAX_TILT)]] = True
        if centres is not None:
            height = _height(centres[0].reshape(-1, 3, 3)[checked], p_f[checked])
            failed[checked[np.sign(height) != geom.branch]] = True
    return _Solved(p_f.reshape(*shape, 3), rot_f.reshape(*shape, 3, 3), ~failed.reshape(shape), checked)


_Pair = tuple[np.ndarray, np.ndarray]
_Chunk = Callable[[RodPlatform, np.ndarray, "_Pair | None", _Pair], list[np.ndarray]]


def _run(
    geom: RodPlatform, q: object, fn: _Chunk, start: tuple[np.ndarray, np.ndarray] | None = None
) -> list[np.ndarray]:
    """Apply ``fn(geometry chunk (B batch), poses, start chunk)`` over chunks of variants x poses.

    Outputs have the geometry's batch shape, then the poses, then ``fn``'s trailing axes.
    """
    qa = np.atleast_2d(np.asarray(q, dtype=float))
    if qa.ndim != 2 or qa.shape[-1] != geom.n_actuated:
        raise ModelError(f"q has shape {qa.shape}; the model has {geom.n_actuated} actuators: (N, {geom.n_actuated})")
    batch, shape = _as_batch(geom)
    if not shape:
        batch = replace(batch, **{f: getattr(batch, f).reshape(1, *getattr(geom, f).shape) for f in _BATCHED})
    b_n, n = batch.length.shape[0], qa.shape[0]
    per = max(1, _CHUNK_ROWS // max(n, 1))
    n_step = n if per > 1 else _CHUNK_ROWS
    st_p = st_r = None
    if start is not None:
        st_p = np.broadcast_to(start[0], (*(shape or (1,)), n, 3)).reshape(b_n, n, 3)
        st_r = np.broadcast_to(start[1], (*(shape or (1,)), n, 3, 3)).reshape(b_n, n, 3, 3)
    out: list[np.ndarray] = []
    trig = {n_lo: _cos_sin(geom, qa[n_lo : n_lo + n_step]) for n_lo in range(0, n, n_step)}  # once per pose chunk
    for lo in range(0, b_n, per):
        chunk = batch[lo : lo + per]
        for n_lo in range(0, n, n_step):
            sub = slice(n_lo, n_lo + n_step)
            st = None if st_p is None or st_r is None else (st_p[lo : lo + per, sub], st_r[lo : lo + per, sub])
            results = fn(chunk, qa[sub], st, trig[n_lo])
            if not out:
                out = [np.empty((b_n, n, *r.shape[2:]), dtype=r.dtype) for r in results]
            for o, r in zip(out, results, strict=True):
                o[lo : lo + per, sub] = r
    return [o.reshape(*shape, *o.shape[1:]) if shape else o[0] for o in out]


def forward(
    geom: RodPlatform, q: object, start: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tool points, platform rotations and ok flags at poses ``q`` (N, A).

    With a batch of geometries (leading shape ``S``), every geometry at every pose: outputs
    (S..., N, 3), (S..., N, 3, 3), (S..., N). ``start`` = (tool points, rotations) broadcastable
    to the outputs starts Newton there instead of the equal-rod closed-form guess. A row is ok
    when the six rod lengths are met to ``RESIDUAL_TOL`` on the home side of the base, with the
    platform within ``MAX_TILT`` of its nominal rotation; other rows are NaN.
    """

    def fn(chunk: RodPlatform, qc: np.ndarray, st: _Pair | None, cs: _Pair) -> list[np.ndarray]:
        s = _solve(chunk, qc, st, cs)
        t = s.p + (chunk.tool @ chunk.rotation0.T)[:, None]
        if s.moved.size:
            rows, tool = s.moved, chunk.tool[s.moved // qc.shape[0]]
            turned = np.einsum("nij,nj->ni", s.rot.reshape(-1, 3, 3)[rows], tool)
            t.reshape(-1, 3)[rows] = s.p.reshape(-1, 3)[rows] + turned
        t[~s.ok] = np.nan
        s.rot[~s.ok] = np.nan
        return [t, s.rot, s.ok]

    points, rotations, ok = _run(geom, q, fn, start)
    return points, rotations, ok
