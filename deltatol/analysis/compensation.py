"""Compensation of an as-built robot: per pose, the joint commands that put its tool point where
the nominal robot's is, the residual, and why where it is impossible.

Constrained IK on the as-built Pinocchio model, started from the nominal command (the
correction is small), each row reported: a command outside the joint limits is returned with
the reason "joint limit" (it shows how far the correction would have to go), an unsolvable
row with the solver's reason. Pure math, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import AssemblyError
from ..robot import Robot


@dataclass(frozen=True)
class Compensation:
    """Per pose (N rows).

    Attributes:
        q: (N, n) nominal commands [rad or m].
        desired: (N, 3) the nominal robot's tool points [m].
        uncompensated: (N, 3) the as-built robot's tool points at the nominal commands [m].
        commands: (N, n) compensated commands [rad or m]; NaN where no solution was found.
        residual: (N,) |as-built tool at the command - desired| [m]; NaN where unsolved.
        ok: (N,) a command within the joint limits that reaches the point.
        reasons: (N,) why not ("" where ok).
    """

    q: np.ndarray
    desired: np.ndarray
    uncompensated: np.ndarray
    commands: np.ndarray
    residual: np.ndarray
    ok: np.ndarray
    reasons: list[str]

    @property
    def error_before(self) -> np.ndarray:
        """(N,) tool-point error without compensation [m]."""
        return np.linalg.norm(self.uncompensated - self.desired, axis=1)


def compensate(nominal: Robot, as_built: Robot, q: np.ndarray) -> Compensation:
    """Commands for ``as_built`` that reach ``nominal``'s tool points at commands ``q`` (N, n)."""
    q = np.asarray(q, dtype=float)
    start = nominal.solve_fk(q)
    if not start.ok.all():
        raise AssemblyError(start.failed_rows, start.reasons[start.failed_rows[0]])
    desired = start.value
    # the as-built robot from the nominal's assembly at each pose: one Newton solve a pose
    before = as_built.solve_fk(q, check_limits=False, near=start.configuration)
    free = as_built.solve_ik(desired, q0=q, check_limits=False)
    commands = free.value.copy()
    reasons = list(free.reasons)
    near = np.where(before.ok[:, None], before.configuration, start.configuration)
    reached = as_built.solve_fk(np.where(free.ok[:, None], commands, q), check_limits=False, near=near)
    residual = np.where(free.ok & reached.ok, np.linalg.norm(reached.value - desired, axis=1), np.nan)
    low = commands < as_built.lower - 1e-9
    high = commands > as_built.upper + 1e-9
    ok = free.ok & reached.ok & ~(low | high).any(axis=1)
    for i in np.flatnonzero(free.ok & (low | high).any(axis=1)):
        j = int(np.flatnonzero(low[i] | high[i])[0])
        reasons[i] = (
            f"joint limit: {as_built.actuated[j]} would need {commands[i, j]:.6g} outside "
            f"[{as_built.lower[j]:.6g}, {as_built.upper[j]:.6g}]"
        )
    for i in np.flatnonzero(free.ok & ~reached.ok):
        reasons[i] = f"the command does not assemble: {reached.reasons[i]}"
    for i in np.flatnonzero(~free.ok):
        reasons[i] = f"unreachable: {free.reasons[i]}" if not reasons[i].startswith("unreachable") else reasons[i]
    return Compensation(q, desired, before.value, commands, residual, ok, reasons)
