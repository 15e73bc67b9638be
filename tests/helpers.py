"""Helpers shared by the tests."""

from __future__ import annotations

import numpy as np

import deltatol
from deltatol import closed_form


def standard_mode_poses(robot: deltatol.Robot, n: int, seed: int) -> np.ndarray:
    """Seeded random actuated poses inside the limits whose IK branch is the standard one.

    A Delta has several IK solutions for one platform point; deltatol's IK returns the
    standard working mode (elbows out, carriages above the platform), so "IK(FK(q)) = q"
    is only meaningful on poses of that mode. The closed form picks them out.
    """
    geom = robot.closed_form()
    rng = np.random.default_rng(seed)
    out: list[np.ndarray] = []
    while sum(len(o) for o in out) < n:
        q = rng.uniform(robot.lower, robot.upper, size=(4 * n, 3))
        p, ok = closed_form.forward(geom, q)
        q_back, ok_back = closed_form.inverse(geom, np.where(ok[:, None], p, 0.0))
        keep = ok & ok_back & (np.abs(q_back - q).max(axis=1) < 1e-9)
        out.append(q[keep])
    return np.concatenate(out)[:n]
