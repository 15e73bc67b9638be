"""Small rotation helpers: the angle of a rotation, and between two."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def rotation_angle(rotation: np.ndarray) -> float:
    """Angle [rad] of a rotation matrix, accurate near zero (the norm of its log, not an arccos)."""
    return float(np.linalg.norm(pin.log3(np.asarray(rotation, dtype=float))))


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """Angle [rad] of the rotation taking ``a`` to ``b`` (3 x 3 rotation matrices): that of ``a^T b``."""
    return rotation_angle(a.T @ b)
