"""Checked rigid transforms: the tool poses a 6-D inverse kinematics takes."""

from __future__ import annotations

import numpy as np

from deltatol.arrays import real_array
from deltatol.errors import NonFiniteError, RotationError, ShapeError

#: largest |R^T R - I| and |det R - 1| of a target's rotation block taken as rounding
ROTATION_TOLERANCE = 1e-6


def rigid_transforms(target: object, what: str) -> np.ndarray:
    """``target`` (4, 4) or (N, 4, 4) as (N, 4, 4) homogeneous transforms, checked: finite
    (``NonFiniteError``), last row ``0 0 0 1`` and a rotation block that is orthonormal with
    det +1 (``RotationError``, naming the rows)."""
    poses = real_array(target, what, "(4, 4) or (N, 4, 4)")
    if poses.ndim == 2:
        poses = poses[None]
    if poses.ndim != 3 or poses.shape[1:] != (4, 4) or poses.shape[0] == 0:
        raise ShapeError(what, poses.shape, "(4, 4) or (N, 4, 4)")
    bad = np.flatnonzero(~np.isfinite(poses).all(axis=(1, 2)))
    if bad.size:
        raise NonFiniteError(what, bad.tolist())
    rows = np.flatnonzero(np.abs(poses[:, 3] - [0.0, 0.0, 0.0, 1.0]).max(axis=1) > ROTATION_TOLERANCE)
    if rows.size:
        raise RotationError(what, rows.tolist(), f"the last row is {poses[rows[0], 3].tolist()}, not [0, 0, 0, 1]")
    rot = poses[:, :3, :3]
    gram = np.abs(np.swapaxes(rot, 1, 2) @ rot - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(rot)
    rows = np.flatnonzero((gram > ROTATION_TOLERANCE) | (np.abs(det - 1.0) > ROTATION_TOLERANCE))
    if rows.size:
        i = int(rows[0])
        detail = (
            f"the rotation block has det {det[i]:.6g} (a reflection, not a rotation)"
            if gram[i] <= ROTATION_TOLERANCE
            else f"the rotation block is not orthonormal (|R^T R - I| = {gram[i]:.3g}, det {det[i]:.6g})"
        )
        raise RotationError(what, rows.tolist(), detail)
    return poses
