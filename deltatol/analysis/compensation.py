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

from deltatol.arrays import as_rows
from deltatol.errors import AssemblyError
from deltatol.kinematics.robot import Robot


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
        """(N,) tool-point error without compensation [m]; NaN where either robot is not solved."""
        return np.asarray(np.linalg.norm(self.uncompensated - self.desired, axis=1))

    @property
    def largest_error_before(self) -> float | None:
        """The largest error without compensation over the poses where both robots are solved
        [m]; None where there is none."""
        before = self.error_before
        solved = np.isfinite(before)
        return float(before[solved].max()) if solved.any() else None

    @property
    def largest_residual(self) -> float | None:
        """The largest residual over the compensated poses [m]; None where none was."""
        return float(self.residual[self.ok].max()) if self.ok.any() else None


def compensate(nominal: Robot, as_built: Robot, q: np.ndarray) -> Compensation:
    """Commands for ``as_built`` that reach ``nominal``'s tool points at commands ``q`` (N, n).

    A pose where the nominal robot itself is not solved is reported (``ok`` False, its reason)
    and left out of the work; none solved is an ``AssemblyError``.
    """
    q, _ = as_rows(q, nominal.n_actuated, "q (poses)")
    start = nominal.solve_fk(q)
    if not start.ok.all():
        if not start.ok.any():
            raise AssemblyError(
                start.failed_rows,
                f"the nominal robot assembles at none of the {len(q):,} poses given (first: {start.reasons[0]}); "
                "give poses inside its workspace",
            )
        rows = np.flatnonzero(start.ok)
        part = compensate(nominal, as_built, q[rows])
        n = len(q)

        def spread(values: np.ndarray, fill: object) -> np.ndarray:
            out = np.full((n, *values.shape[1:]), fill, dtype=values.dtype)
            out[rows] = values
            return out

        reasons = [f"the nominal robot is not solved here: {r}" for r in start.reasons]
        for i, r in zip(rows, part.reasons, strict=True):
            reasons[i] = r
        return Compensation(
            q,
            spread(part.desired, np.nan),
            spread(part.uncompensated, np.nan),
            spread(part.commands, np.nan),
            spread(part.residual, np.nan),
            spread(part.ok, False),
            reasons,
        )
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
