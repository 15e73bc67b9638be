"""Helpers shared by the tests."""

from __future__ import annotations

import numpy as np

import deltatol
from deltatol.kinematics import closed_form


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


#: a planar two-link arm as a user's plain URDF (link lengths 0.5 m, joints about z)
TWO_LINK_URDF = """<robot name="two_link"><link name="base_link"/><link name="l1"/><link name="tool0"/>
<joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/>
  <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
<joint name="j2" type="revolute"><parent link="l1"/><child link="tool0"/>
  <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
</robot>"""
