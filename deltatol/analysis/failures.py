"""How the analyses report the poses they could not solve (left out of every result).

Pure formatting of indices, joint values [rad or m] and reasons; no I/O.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from deltatol.kinematics.robot import Robot

#: poses named in a one-line account of the poses left out
SHOWN = 5


def failures_text(
    robot: Robot, rows: np.ndarray, q: np.ndarray, reasons: Sequence[str], solved: int, most: int = SHOWN
) -> str:
    """``"2 of 8 poses given were not solved and are left out of every result: REASON at poses
    3 (motor_1 = 170 deg, ...), 5 (...)"``, by reason, naming the first ``most`` poses; "" where
    none failed. ``rows`` are the failed poses' indices among those given (not among the
    results), ``q`` (F, n) their joints, ``solved`` how many were solved."""
    if not len(rows):
        return ""
    by_reason: dict[str, list[str]] = {}
    for i, qa, reason in zip(rows[:most], q[:most], reasons[:most], strict=True):
        joints = ", ".join(
            f"{n} = {v * 1e3:.6g} mm" if prismatic else f"{n} = {np.degrees(v):.6g} deg"
            for n, v, prismatic in zip(robot.actuated, qa, robot.solver.prismatic, strict=True)
        )
        by_reason.setdefault(reason, []).append(f"{int(i)} ({joints})")
    shown = "; ".join(
        f"{reason} at given pose{'s' if len(p) > 1 else ''} {', '.join(p)}" for reason, p in by_reason.items()
    )
    more = f"; ... ({len(rows) - most:,} more)" if len(rows) > most else ""
    given = len(rows) + solved
    return f"{len(rows):,} of {given:,} poses given were not solved and are left out of every result: {shown}{more}"
