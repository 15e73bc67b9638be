"""Compensation: joint commands that put the as-built robot's tool where the nominal one's is.

Known as-built geometry: IK of the as-built model for the desired tool point (constrained IK
on Pinocchio; for a Delta, cross-checked by the closed form of the as-built geometry, which
is also the fast path over a whole workspace). Pure computation.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from deltatol.kinematics import closed_form
from deltatol.kinematics.closed_form import DeltaGeometry
from deltatol.kinematics.robot import Robot
from deltatol.rotations import rotation_angle
from deltatol.studies import papers
from deltatol.studies.delta_workspace import ARM_LENGTHS, LevelResult, WorkspaceStudy, table1

#: a compensated command is refused within this condition number of the Jacobian (near-singular)
MAX_CONDITION = 1e6


@dataclass(frozen=True)
class CompensationRow:
    """One row of Table 1: tolerance, nominal command, desired, under tolerance, compensated."""

    tolerance_um: int
    q: np.ndarray  # (3,) nominal command [rad]
    desired: np.ndarray  # (3,) [m]
    under_tolerance: np.ndarray  # (3,) as-built tool point at the nominal command [m]
    q_compensated: np.ndarray  # (3,) [rad], constrained IK on the as-built Pinocchio model
    q_closed_form: np.ndarray  # (3,) [rad], closed-form IK of the as-built geometry
    residual: float  # [m] |as-built tool at q_compensated - desired|, on Pinocchio
    signs: np.ndarray  # the worst corner
    q_equivalent: np.ndarray  # (3,) [rad] nominal-model IK of the point under tolerance

    @property
    def compensation(self) -> np.ndarray:
        """theta_compensated - theta_nominal [rad]: what to add to the nominal command."""
        added: np.ndarray = self.q_compensated - self.q
        return added


def table1_compensation(robot: Robot) -> list[CompensationRow]:
    """The paper's Table 1 with the worst corner of each level, compensated on Pinocchio."""
    geom = robot.closed_form()
    q = np.radians(papers.TABLE1_INPUT_DEG)
    desired = robot.fk(q)
    rows = []
    for row in table1(geom):
        dev = row.tolerance_um * 1e-6 * row.signs
        built = robot.variant(**{n: robot.parameters[n] + d for n, d in zip(ARM_LENGTHS, dev, strict=True)})
        under = built.fk(q)
        # compensation may leave the nominal limits (80 deg is the upper one): solve without them
        q_comp = built.ik(desired, q0=q, check_limits=False)
        q_cf, _ = closed_form.inverse(built.closed_form(), desired[None])
        residual = float(np.linalg.norm(built.fk(q_comp, check_limits=False) - desired))
        q_equiv = robot.ik(under, q0=q, check_limits=False)
        rows.append(CompensationRow(row.tolerance_um, q, desired, under, q_comp, q_cf[0], residual, row.signs, q_equiv))
    return rows


@dataclass(frozen=True)
class WorkspaceCompensation:
    """Error before and after compensation over a workspace, for one tolerance level."""

    tolerance: float  # [m]
    q: np.ndarray  # (N, 3) nominal commands [rad]
    before: np.ndarray  # (N,) [m]
    after: np.ndarray  # (N,) [m], NaN where compensation is impossible
    q_compensated: np.ndarray  # (N, 3) [rad]
    reasons: list[str]  # "" where compensated
    seconds: float

    @property
    def impossible(self) -> np.ndarray:
        return np.flatnonzero(np.isnan(self.after))

    @property
    def largest_correction(self) -> float:
        """The largest |compensated - nominal command| over the workspace [rad]."""
        return float(np.nanmax(np.abs(self.q_compensated - self.q)))


def compensate_workspace(
    geom: DeltaGeometry,
    q: np.ndarray,
    level: LevelResult,
    lower: np.ndarray,
    upper: np.ndarray,
    names: Sequence[str] = ARM_LENGTHS,
) -> WorkspaceCompensation:
    """Closed-form compensation of every pose's worst corner (``level.signs`` on ``names``);
    impossible poses get a reason."""
    start = time.perf_counter()
    desired, _ = closed_form.forward(geom, q)
    built = closed_form.perturbed(geom, list(names), level.tolerance * level.signs)
    q_comp, ok = closed_form.inverse(built, desired)
    p_after, ok_after = closed_form.forward(built, np.where(ok[:, None], q_comp, q))
    after = np.linalg.norm(p_after - desired, axis=1)
    jac = closed_form.jacobian(built, np.where(ok[:, None], q_comp, q))
    cond = np.linalg.cond(jac)
    reasons = np.full(len(q), "", dtype=object)
    outside = ok & ((q_comp < lower - 1e-12) | (q_comp > upper + 1e-12)).any(axis=1)
    reasons[outside] = "the compensated command leaves the joint limits"
    reasons[ok & ~outside & (cond > MAX_CONDITION)] = "near a singular pose"
    reasons[~ok | ~ok_after] = "the as-built robot cannot reach the desired point"
    bad = reasons != ""
    after[bad] = np.nan
    return WorkspaceCompensation(
        level.tolerance, q, level.error, after, q_comp, reasons.tolist(), time.perf_counter() - start
    )


@dataclass(frozen=True)
class DeltaCompensation:
    """The Delta study's compensation: the paper's Table 1 and every level over the workspace.

    Attributes:
        table1: Table 1's rows, compensated on Pinocchio (cross-checked by the closed form).
        levels: per tolerance level, the closed-form compensation of every pose's worst corner.
        pinocchio_gap: largest |closed-form - Pinocchio constrained IK| compensated command on
            ``pinocchio_poses`` poses of the last level [rad].
        pinocchio_poses: how many poses were re-solved on Pinocchio.
    """

    table1: tuple[CompensationRow, ...]
    levels: tuple[WorkspaceCompensation, ...]
    pinocchio_gap: float
    pinocchio_poses: int

    @property
    def worst_after(self) -> float:
        """The largest error after compensation over every level and pose [m]."""
        return max(float(np.nanmax(c.after)) for c in self.levels)


def delta_compensation(robot: Robot, study: WorkspaceStudy, pinocchio_checks: int = 12) -> DeltaCompensation:
    """Table 1's compensation and the whole-workspace compensation of every level of ``study``;
    the last level re-solved on the as-built Pinocchio model at ``pinocchio_checks`` poses."""
    geom = robot.closed_form()
    rows = tuple(table1_compensation(robot))
    q = study.q
    levels = tuple(
        compensate_workspace(geom, q, level, robot.lower, robot.upper, study.names) for level in study.levels
    )
    level, comp = study.levels[-1], levels[-1]
    picks = [i for i in np.linspace(0, len(q) - 1, pinocchio_checks).astype(int) if not np.isnan(comp.after[i])]
    gap = 0.0
    for i in picks:
        dev = level.tolerance * level.signs[i]
        built = robot.variant(**{n: robot.parameters[n] + d for n, d in zip(study.names, dev, strict=True)})
        sol = built.solve_ik(study.nominal[i], q0=q[i])
        if sol.ok[0]:
            gap = max(gap, float(np.abs(sol.value[0] - comp.q_compensated[i]).max()))
    return DeltaCompensation(rows, levels, gap, len(picks))


@dataclass(frozen=True)
class ArmCompensation:
    """The worst corner of the whole length box at each survey point, compensated."""

    before_position: np.ndarray  # (P,) [m]
    after_position: np.ndarray  # (P,) [m], 6-D compensation
    after_orientation: np.ndarray  # (P,) [rad], 6-D compensation
    after_position_only: np.ndarray  # (P,) [m], position-only compensation
    q_compensated: np.ndarray  # (P, 6) [rad], 6-D
    reasons: list[str]


def compensate_arm(robot: Robot, q: np.ndarray, deviations: np.ndarray, names: list[str]) -> ArmCompensation:
    """6-D and position-only IK on the as-built arm of each survey point.

    ``deviations`` (P, k) [m or rad] are point j's as-built parameter deviations (for the study:
    the worst position corner, from :func:`serial_links.all_at_once`).
    """
    nominal = robot.pose(q)
    n = len(q)
    before, after, after_rot, after_pos = (np.full(n, np.nan) for _ in range(4))
    q_comp = np.full((n, robot.n_actuated), np.nan)
    reasons = [""] * n
    for j in range(n):
        built = robot.variant(**{k: robot.parameters[k] + d for k, d in zip(names, deviations[j], strict=True)})
        before[j] = np.linalg.norm(built.fk(q[j]) - nominal[j, :3, 3])
        sol = built.solve_ik_pose(nominal[j], q[j])
        if not sol.ok[0]:
            reasons[j] = sol.reasons[0]
            continue
        q_comp[j] = sol.value[0]
        pose = built.pose(sol.value[0])
        after[j] = np.linalg.norm(pose[:3, 3] - nominal[j, :3, 3])
        rel = nominal[j, :3, :3].T @ pose[:3, :3]
        after_rot[j] = rotation_angle(rel)
        pos = built.solve_ik(nominal[j, :3, 3], q0=q[j])
        after_pos[j] = np.linalg.norm(built.fk(pos.value[0]) - nominal[j, :3, 3]) if pos.ok[0] else np.nan
    return ArmCompensation(before, after, after_rot, after_pos, q_comp, reasons)
