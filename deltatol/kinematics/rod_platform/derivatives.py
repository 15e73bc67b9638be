"""Derivatives of the rod-platform solve: joint and geometry Jacobians, and the rods' frames
the compiled error-model kernels start from. Implicit differentiation of the rod constraints;
pure numpy (one compiled kernel); SI units.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from deltatol.errors import ModelError
from deltatol.kinematics.rod_platform.geometry import _BATCHED, N_RODS, RodPlatform, _rodrigues
from deltatol.kinematics.rod_platform.solve import _CHUNK_ROWS, _arms, _elbows, _Pair, _run, _solve, _Solved


def _rods(s: _Solved, chunk: RodPlatform, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rod vectors d (elbow -> platform point), R b, d elbow / dq and hip -> elbow, all (B, N, 6, 3)."""
    elbows, d_elbow, arm = _elbows(chunk, q)
    rb = np.einsum("bnij,bkj->bnki", s.rot, chunk.platform_point)
    return s.p[..., None, :] + rb - elbows, rb, d_elbow, arm


def _implicit(s: _Solved, d: np.ndarray, rb: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """d(p, theta) = -A^-1 rhs for constraint derivatives ``rhs`` (B, N, 6, m): (B, N, 3, m) twice."""
    jac = np.concatenate([d, np.cross(rb, d)], axis=-1)
    jac = np.where(s.ok[..., None, None], jac, np.eye(6))
    x = -np.linalg.solve(jac, rhs)
    x[~s.ok] = np.nan
    return x[..., :3, :], x[..., 3:, :]


def jacobian(geom: RodPlatform, q: object) -> np.ndarray:
    """d tool point / d actuated joints (S..., N, 3, A) by implicit differentiation of the rod constraints."""

    def fn(chunk: RodPlatform, qc: np.ndarray, st: _Pair | None, cs: _Pair) -> list[np.ndarray]:
        s = _solve(chunk, qc, None, cs)
        d, rb, d_elbow, _ = _rods(s, chunk, qc)
        a_n = chunk.n_actuated
        onehot = (chunk.rod_actuator[:, None] == np.arange(a_n)[None]).astype(float)  # (6, A)
        rhs = -np.einsum("bnki,bnki->bnk", d, d_elbow)[..., None] * onehot  # (B, N, 6, A)
        dp, dth = _implicit(s, d, rb, rhs)
        c = np.einsum("bnij,bj->bni", s.rot, chunk.tool)
        return [dp + np.cross(dth, c[..., None, :], axisa=-2, axisb=-1, axisc=-2)]

    return _run(geom, q, fn)[0]


def geometry_jacobian(geom: RodPlatform, q: object) -> np.ndarray:
    """d(tool point, platform rotation) / d(geometry vector) (S..., N, 6, m), actuators held.

    The geometry vector is :func:`geometry_vector`'s: elbows, platform points, lengths, base
    translations, base rotation increments (world frame, ``R <- exp([w]) R``), tool point.
    Rows 0-2: tool point [m per unit]; rows 3-5: platform rotation increment (world) [rad per unit].
    """

    def fn(chunk: RodPlatform, qc: np.ndarray, st: _Pair | None, cs: _Pair) -> list[np.ndarray]:
        s = _solve(chunk, qc, None, cs)
        d, rb, _, arm = _rods(s, chunk, qc)
        a_n = chunk.n_actuated
        b_n, n = s.ok.shape
        act = chunk.rod_actuator
        eye6 = np.eye(N_RODS)
        # elbow e_k: d elbow_world = R_a Rot(q) de  -> df = -d^T R_a Rot(q) de
        rot_a = chunk.base_rotation[:, act]  # (B, 6, 3, 3)
        axis = chunk.axis[act]
        qk = qc[:, act]  # (N, 6)
        rot_q = _rodrigues(axis[None] * qk[..., None])  # (N, 6, 3, 3)
        rot_q = np.where(chunk.prismatic[act][None, :, None, None], np.eye(3), rot_q)
        full = np.einsum("bkij,nkjl->bnkil", rot_a, rot_q)  # (B, N, 6, 3, 3)
        g_e = -np.einsum("bnki,bnkil->bnkl", d, full)  # (B, N, 6, 3)
        g_b = np.einsum("bnki,bnil->bnkl", d, s.rot)
        g_l = -np.broadcast_to(chunk.length[:, None], (b_n, n, N_RODS))
        g_t = -d
        g_w = -np.cross(arm, d)
        blocks = [
            (g_e[..., :, None, :] * eye6[:, :, None]).reshape(b_n, n, N_RODS, 18),
            (g_b[..., :, None, :] * eye6[:, :, None]).reshape(b_n, n, N_RODS, 18),
            g_l[..., None] * eye6,
        ]
        onehot = (act[:, None] == np.arange(a_n)[None]).astype(float)  # (6, A)
        for g in (g_t, g_w):
            blocks.append((g[..., None, :] * onehot[None, None, :, :, None]).reshape(b_n, n, N_RODS, 3 * a_n))
        blocks.append(np.zeros((b_n, n, N_RODS, 3)))
        rhs = np.concatenate(blocks, axis=-1)
        dp, dth = _implicit(s, d, rb, rhs)
        c = np.einsum("bnij,bj->bni", s.rot, chunk.tool)
        dt = dp + np.cross(dth, c[..., None, :], axisa=-2, axisb=-1, axisc=-2)
        dt[..., -3:] += s.rot
        return [np.concatenate([dt, dth], axis=-2)]

    return _run(geom, q, fn)[0]


@dataclass(frozen=True)
class PoseFrames:
    """One geometry solved at poses: what the compiled error-model kernels start from.

    Attributes:
        elbow: (N, 6, 3) world elbow points [m].
        hip: (6, 3) each rod's actuator-frame origin (world) [m].
        frames: (N, 6, 3, 3) each rod's actuator frame at the pose (world), which carries the
            elbow's joint-frame coordinates.
        platform: (N, 3) platform origins [m]; rotation: (N, 3, 3) platform rotations.
        points: (N, 3) tool points [m] (NaN where not solved); ok: (N,) solved.
    """

    elbow: np.ndarray
    hip: np.ndarray
    frames: np.ndarray
    platform: np.ndarray
    rotation: np.ndarray
    points: np.ndarray
    ok: np.ndarray


def pose_frames(geom: RodPlatform, q: object) -> PoseFrames:
    """The nominal solution of one geometry at poses ``q`` (N, A), with each rod's frames."""
    if geom.batch_shape:
        raise ModelError("pose_frames() takes one geometry, not a batch")
    qa = np.atleast_2d(np.asarray(q, dtype=float))
    if qa.ndim != 2 or qa.shape[-1] != geom.n_actuated:
        raise ModelError(f"q has shape {qa.shape}; the model has {geom.n_actuated} actuators: (N, {geom.n_actuated})")
    from deltatol.kinematics.rod_platform.kernels import rod_frames  # numba: imported when first needed

    batch = replace(geom, **{f: getattr(geom, f)[None] for f in _BATCHED})
    p = np.empty((len(qa), 3))
    rot = np.empty((len(qa), 3, 3))
    ok = np.empty(len(qa), dtype=bool)
    for lo in range(0, len(qa), _CHUNK_ROWS):
        sub = slice(lo, lo + _CHUNK_ROWS)
        solved = _solve(batch, qa[sub])
        p[sub], rot[sub], ok[sub] = solved.p[0], solved.rot[0], solved.ok[0]
    act = geom.rod_actuator
    arms = _arms(batch)
    elbow, frames = rod_frames(
        np.ascontiguousarray(qa), act.astype(np.int64), np.ascontiguousarray(geom.base_rotation[act]),
        np.ascontiguousarray(geom.axis[act]), np.ascontiguousarray(geom.prismatic[act]),
        np.ascontiguousarray(arms.w[0]), np.ascontiguousarray(arms.u[0]), np.ascontiguousarray(arms.v[0]),
    )  # fmt: skip
    points = p + np.einsum("nij,j->ni", rot, geom.tool)
    points[~ok] = np.nan
    return PoseFrames(elbow, geom.base_translation[act].copy(), frames, p, rot, points, ok)
