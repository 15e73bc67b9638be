"""Compiled kernels of the rod-platform kinematics: Rodrigues' formula and the rods' frames at poses.

The analysis layer's error-model kernels (``deltatol.analysis.rod_platform_kernels``) build on
these. Pure math on arrays, SI units; no I/O.
"""

from __future__ import annotations

import numba
import numpy as np

from deltatol.kinematics.rod_platform.geometry import N_RODS

#: rows per block of the parallel loops (work space allocated once a block)
BLOCK = 256


@numba.njit(cache=True)
def exp3(w: np.ndarray, out: np.ndarray) -> None:
    """Rotation matrix of the rotation vector ``w`` (3,) into ``out`` (3, 3) (Rodrigues)."""
    t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    if t2 < 1e-10:  # the series' next terms are below 1e-21
        a = 1.0 - t2 / 6.0
        b = 0.5 - t2 / 24.0
    else:
        t = np.sqrt(t2)
        a = np.sin(t) / t
        b = (1.0 - np.cos(t)) / t2
    x, y, z = w[0], w[1], w[2]
    out[0, 0] = 1.0 - b * (y * y + z * z)
    out[1, 1] = 1.0 - b * (x * x + z * z)
    out[2, 2] = 1.0 - b * (x * x + y * y)
    out[0, 1] = -a * z + b * x * y
    out[1, 0] = a * z + b * x * y
    out[0, 2] = a * y + b * x * z
    out[2, 0] = -a * y + b * x * z
    out[1, 2] = -a * x + b * y * z
    out[2, 1] = a * x + b * y * z


@numba.njit(parallel=True, cache=True)
def rod_frames(
    q: np.ndarray,
    rod_actuator: np.ndarray,
    rotation: np.ndarray,
    axis: np.ndarray,
    prismatic: np.ndarray,
    w: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Each rod's elbow point (N, 6, 3) [m] and actuator frame (N, 6, 3, 3) at poses ``q`` (N, A).

    Rod ``k`` hangs from actuator ``a = rod_actuator[k]``: its elbow is ``w_k + c u_k + s v_k``
    with ``c, s = cos q_a, sin q_a`` (revolute) or ``q_a, 0`` (prismatic), and its frame is the
    actuator's base rotation ``rotation[k]`` (6, 3, 3) times ``exp([axis_k q_a])`` (revolute) or
    the base rotation alone (prismatic)."""
    n = q.shape[0]
    elbow = np.empty((n, N_RODS, 3))
    frames = np.empty((n, N_RODS, 3, 3))
    for blk in numba.prange((n + BLOCK - 1) // BLOCK):
        turn = np.empty((3, 3))
        vec = np.empty(3)
        for i in range(blk * BLOCK, min(n, (blk + 1) * BLOCK)):
            for k in range(N_RODS):
                angle = q[i, rod_actuator[k]]
                if prismatic[k]:
                    c, s = angle, 0.0
                    for r in range(3):
                        for col in range(3):
                            frames[i, k, r, col] = rotation[k, r, col]
                else:
                    c, s = np.cos(angle), np.sin(angle)
                    for r in range(3):
                        vec[r] = axis[k, r] * angle
                    exp3(vec, turn)
                    for r in range(3):
                        for col in range(3):
                            frames[i, k, r, col] = (
                                rotation[k, r, 0] * turn[0, col]
                                + rotation[k, r, 1] * turn[1, col]
                                + rotation[k, r, 2] * turn[2, col]
                            )
                for r in range(3):
                    elbow[i, k, r] = w[k, r] + c * u[k, r] + s * v[k, r]
    return elbow, frames
