"""The worst case over a Delta's workspace at each tolerance level (the Delta-tolerance paper, 000):
the motor grid, one engine run per level, the independent checks, and the paper's Table 1.

Shared by :mod:`deltatol.studies.delta_tolerance` (the study) and
:mod:`deltatol.studies.compensation` (which compensates these poses). Pure computation.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from deltatol.analysis.corners import zonotope as worst_case
from deltatol.kinematics import closed_form
from deltatol.kinematics.closed_form import DeltaGeometry
from deltatol.kinematics.robot import Robot
from deltatol.studies import papers
from deltatol.tolerance.spec import ToleranceSpec

LEVELS_UM = papers.DELTA_TOLERANCES_UM
DEFAULT_TOLERANCES = tuple(float(t) * 1e-6 for t in LEVELS_UM)  # [m]
ARM_LENGTHS = ["upper_arm_1", "upper_arm_2", "upper_arm_3", "lower_arm_1", "lower_arm_2", "lower_arm_3"]
Progress = Callable[[int], None]


def motor_grid(robot: Robot, n: int = papers.DELTA_GRID_PER_MOTOR) -> np.ndarray:
    """(n^3, 3) poses: ``n`` values per actuated joint over its limits, first joint slowest."""
    if not isinstance(n, (int, np.integer)) or n < 2:
        from deltatol.errors import InvalidParameterError

        raise InvalidParameterError("grid", n, "values per joint must be a whole number >= 2")
    axes = [np.linspace(lo, hi, n) for lo, hi in zip(robot.lower, robot.upper, strict=True)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))


@dataclass(frozen=True)
class LevelResult:
    """Worst case of one tolerance level over the workspace.

    Attributes:
        tolerance: the half-width t [m].
        error: (N,) exact error of the worst corner per pose [m]; NaN where it cannot assemble.
        linear: (N,) first-order error of the same corner [m].
        signs: (N, k) the worst corner (+-1 per parameter).
        deviated: (N, 3) as-built tool point at that corner [m].
        proven: (N,) True where every corner that could be the worst was solved exactly.
    """

    tolerance: float
    error: np.ndarray
    linear: np.ndarray
    signs: np.ndarray
    deviated: np.ndarray
    proven: np.ndarray

    @property
    def worst_pose(self) -> int:
        return int(np.nanargmax(self.error))

    @property
    def max_error(self) -> float:
        return float(np.nanmax(self.error))

    @property
    def failed(self) -> np.ndarray:
        return np.flatnonzero(np.isnan(self.error))


@dataclass(frozen=True)
class WorkspaceStudy:
    """Result of :func:`worst_over_workspace`: the poses, their nominal tool points [m], and one
    :class:`LevelResult` per tolerance level; ``seconds`` of computation."""

    names: list[str]
    q: np.ndarray
    nominal: np.ndarray
    nominal_ok: np.ndarray
    levels: list[LevelResult]
    seconds: float
    checks: dict[str, float] = field(default_factory=dict)


def worst_over_workspace(
    robot: Robot,
    q: np.ndarray,
    names: Sequence[str] = ARM_LENGTHS,
    tolerances: Sequence[float] = DEFAULT_TOLERANCES,
    progress: Progress | None = None,
) -> WorkspaceStudy:
    """Exact worst-case error of ``+-t`` on ``names`` at every pose ``q`` (N, 3), every level ``t`` [m].

    Each level is one run of the general engine (:func:`deltatol.analysis.engine.analyze`);
    ``progress`` is called with 1 per level done.
    """
    from deltatol.analysis.engine import analyze

    start = time.perf_counter()
    names = list(names)
    levels = []
    nominal = np.full((len(q), 3), np.nan)
    for t in tolerances:
        found = analyze(robot, ToleranceSpec.symmetric({n: t for n in names}), q)
        nominal = found.points
        w = found.worst
        levels.append(LevelResult(t, w.error, w.linear, w.signs, found.points + w.vector, w.proven))
        if progress:
            progress(1)
    ok = np.isfinite(nominal).all(axis=1)
    return WorkspaceStudy(names, q, nominal, ok, levels, time.perf_counter() - start)


def exact_all_corners(geom: DeltaGeometry, q: np.ndarray, names: Sequence[str], t: float) -> np.ndarray:
    """(S,) largest exact error over every corner of ``+-t`` at poses ``q`` (S, 3): brute force [m]."""
    corners = worst_case.all_corners(len(names))
    p, _ = closed_form.forward(geom, q)
    out = np.zeros(len(q))
    for lo in range(0, len(q), 512):
        qc = q[lo : lo + 512]
        m = len(qc)
        built = closed_form.perturbed(geom, list(names), np.tile(t * corners, (m, 1)))
        p_built, _ = closed_form.forward(built, np.repeat(qc, len(corners), axis=0))
        err = np.linalg.norm(p_built - np.repeat(p[lo : lo + 512], len(corners), axis=0), axis=1)
        out[lo : lo + m] = err.reshape(m, len(corners)).max(axis=1)
    return out


@dataclass(frozen=True)
class Verification:
    """Independent checks of the workspace study [m].

    Attributes:
        missed_worst: largest amount by which the brute force over every corner (closed form of
            each as-built geometry) exceeds the reported worst case, on every ``stride``-th pose.
        linear_vs_exact: largest gap between the first-order and exact error of the worst corners.
        poses_checked: poses of the brute force.
        closed_form_vs_pinocchio: largest gap between the closed form's nominal tool points and
            Pinocchio's closed-loop FK, on ``pinocchio_poses`` poses.
    """

    missed_worst: float
    linear_vs_exact: float
    poses_checked: int
    closed_form_vs_pinocchio: float
    pinocchio_poses: int


def verify(study: WorkspaceStudy, robot: Robot, stride: int = 29) -> Verification:
    """Brute force over every corner on every ``stride``-th pose, first order against exact, and the
    closed form's nominal points against Pinocchio's closed-loop FK on about 300 poses."""
    geom = robot.closed_form()
    sub = np.flatnonzero(study.nominal_ok)[::stride]
    missed, lin = 0.0, 0.0
    for level in study.levels:
        brute = exact_all_corners(geom, study.q[sub], study.names, level.tolerance)
        missed = max(missed, float(np.nanmax(brute - level.error[sub])))
        lin = max(lin, float(np.nanmax(np.abs(level.linear - level.error))))
    picks = np.arange(0, len(study.q), max(1, len(study.q) // 300))
    cf, _ = closed_form.forward(geom, study.q[picks])
    pin_gap = float(np.abs(robot.fk(study.q[picks]) - cf).max())
    return Verification(missed, lin, len(sub), pin_gap, len(picks))


@dataclass(frozen=True)
class Table1Row:
    """One row of the paper's Table 1 (its "Position (Under Tolerance)" column) recomputed.

    Attributes:
        tolerance_um: the level [um].
        worst_error: the largest error over the 64 corners at the table's pose [m].
        position: (3,) the tied worst corner's tool point nearest the paper's printed one [m].
        ties: how many corners tie for the worst error (mirror images).
        paper_mm: the paper's printed position [mm].
        signs: that corner (+-1 per arm length).
    """

    tolerance_um: int
    worst_error: float
    position: np.ndarray
    ties: int
    paper_mm: tuple[float, float, float]
    signs: np.ndarray

    @property
    def difference_mm(self) -> float:
        return float(np.abs(self.position * 1e3 - np.array(self.paper_mm)).max())


def table1(geom: DeltaGeometry, names: Sequence[str] = ARM_LENGTHS) -> list[Table1Row]:
    """The paper's Table 1: all corners at its input angles, exactly, per tolerance level."""
    q = np.radians([papers.TABLE1_INPUT_DEG])
    corners = worst_case.all_corners(len(names))
    p0, _ = closed_form.forward(geom, q)
    rows = []
    for t_um, paper in papers.TABLE1_POSITION_MM.items():
        built = closed_form.perturbed(geom, list(names), t_um * 1e-6 * corners)
        p, _ = closed_form.forward(built, np.repeat(q, len(corners), axis=0))
        err = np.linalg.norm(p - p0, axis=1)
        tied = np.flatnonzero(err >= err.max() - 1e-12)
        nearest = tied[np.argmin(np.linalg.norm(p[tied] * 1e3 - np.array(paper), axis=1))]
        rows.append(Table1Row(t_um, float(err.max()), p[nearest], len(tied), paper, corners[nearest]))
    return rows
