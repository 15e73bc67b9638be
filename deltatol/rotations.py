"""Small rotation helpers."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def rotation_angle(rotation: np.ndarray) -> float:
    """Angle [rad] of a rotation matrix, accurate near zero (the norm of its log, not an arccos)."""
    return float(np.linalg.norm(pin.log3(np.asarray(rotation, dtype=float))))
