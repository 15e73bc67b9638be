"""Study 1, the Delta-tolerance paper (000): worst-case tool-point error over the workspace.

The preset: the bundled revolute Delta, tolerance ``t`` on every arm length (the paper's
10-100 um), the paper's 31^3 motor grid, and the comparison with its Table 1. At every pose the
exact worst corner of the box ``+-t`` comes from the general engine
(:func:`deltatol.analysis.engine.analyze`: every one of the 64 corners solved exactly on the
rod-platform solver); the closed form of the as-built geometry checks it by brute force on a
subset, and Pinocchio's closed-loop FK checks the closed form. Beyond the paper: all 15
geometric parameters at once (the engine again, re-solved on Pinocchio), the kinematic
reliability of the paper's conclusion (first-order Monte Carlo), and the compensation of every
pose (:mod:`deltatol.studies.compensation`). Pure computation: ``deltatol.folders.studies`` writes
the files and figures.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy import stats

from deltatol.analysis.corners import zonotope as worst_case
from deltatol.kinematics import closed_form
from deltatol.kinematics.closed_form import DeltaGeometry
from deltatol.kinematics.robot import Robot, load
from deltatol.rotations import rotation_angle
from deltatol.studies import papers
from deltatol.studies._progress import Bar, no_bar
from deltatol.tolerance.spec import ToleranceSpec

if TYPE_CHECKING:
    from deltatol.studies.compensation import DeltaCompensation

ARM_LENGTHS = ["upper_arm_1", "upper_arm_2", "upper_arm_3", "lower_arm_1", "lower_arm_2", "lower_arm_3"]
#: every geometric parameter of the bundled Delta: hip and platform radii, upper arms, each rod
ALL_DELTA_PARAMETERS = [
    *(f"base_radius_{i}" for i in (1, 2, 3)),
    *(f"platform_radius_{i}" for i in (1, 2, 3)),
    *(f"upper_arm_{i}" for i in (1, 2, 3)),
    *(f"lower_arm_{i}{s}" for i in (1, 2, 3) for s in "ab"),
]
LEVELS_UM = papers.DELTA_TOLERANCES_UM
DEFAULT_TOLERANCES = tuple(float(t) * 1e-6 for t in LEVELS_UM)  # [m]

Progress = Callable[[int], None]


@dataclass(frozen=True)
class DeltaTolerancePreset:
    """The paper's study as data: robot, tolerances, workspace, and what else is computed.

    Attributes:
        robot: bundled name (or path) of the Delta.
        names: the toleranced parameters (the paper: the six arm lengths).
        tolerances: the levels t [m]; each level is the box +-t on ``names``.
        grid: values per motor over the joint limits (the paper's 31).
        all_parameters: parameters of the beyond-the-paper box, at ``all_parameters_tolerance`` [m]
            on a ``all_parameters_grid``^3 motor grid.
        reliability_tolerance: half-width [m] of the uniform arm lengths of the reliability;
            ``reliability_epsilon`` its threshold [m], ``reliability_samples`` per pose.
        pinocchio_checks: poses whose workspace compensation is re-solved by constrained IK on
            the as-built Pinocchio model.
    """

    robot: str = "delta_revolute"
    names: tuple[str, ...] = tuple(ARM_LENGTHS)
    tolerances: tuple[float, ...] = DEFAULT_TOLERANCES
    grid: int = papers.DELTA_GRID_PER_MOTOR
    all_parameters: tuple[str, ...] = tuple(ALL_DELTA_PARAMETERS)
    all_parameters_tolerance: float = 50e-6
    all_parameters_grid: int = 9
    reliability_tolerance: float = 50e-6
    reliability_epsilon: float = 0.2e-3
    reliability_samples: int = 2000
    pinocchio_checks: int = 12

    def spec(self, tolerance: float) -> ToleranceSpec:
        """The box +-``tolerance`` [m] on the preset's parameters."""
        return ToleranceSpec.symmetric({n: tolerance for n in self.names})


#: the paper's study
PRESET = DeltaTolerancePreset()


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


@dataclass(frozen=True)
class Contributions:
    """All parameters at once: the worst corner over a workspace and who contributes how much.

    Attributes:
        names: the parameters.
        pose: actuated joints of the worst pose [rad].
        linear_error: first-order error of the worst corner there [m].
        exact_error: its exact error (the engine's proven worst case) [m].
        pinocchio_error: the same corner's error from Pinocchio's closed-loop FK of the as-built
            model [m] (an independent solver).
        signs: the worst corner.
        contribution: (k,) each parameter's first-order part of the worst error along its
            direction [m]; they sum to ``linear_error``.
        tilt: platform rotation of the as-built model at that pose [rad].
        proven: True where the engine proved the worst corner at every pose.
    """

    names: list[str]
    pose: np.ndarray
    linear_error: float
    exact_error: float
    pinocchio_error: float
    signs: np.ndarray
    contribution: np.ndarray
    tilt: float
    proven: bool


def all_parameters(
    robot: Robot, q: np.ndarray, names: Sequence[str], tolerance: float
) -> tuple[Contributions, np.ndarray]:
    """Worst corner of ``+-tolerance`` [m] on every named parameter (rods included) over poses ``q``.

    The general engine finds the worst corner per pose (every corner visited, proven); the
    worst pose's as-built model is re-solved on Pinocchio's closed loop for the platform tilt
    and as a check. Returns the contributions at the worst pose and the (M,) exact worst error
    per pose [m].
    """
    from deltatol.analysis.engine import analyze

    names = list(names)
    found = analyze(robot, ToleranceSpec.symmetric({n: tolerance for n in names}), q)
    worst = found.worst_pose
    s = found.worst.signs[worst]
    built = robot.variant(**{n: robot.parameters[n] + tolerance * si for n, si in zip(names, s, strict=True)})
    sol = built.solve_fk(q[worst])
    pin = float(np.linalg.norm(sol.value[0] - robot.fk(q[worst]))) if sol.ok[0] else float("nan")
    rotation = built.solver.tool_pose(sol.configuration[0]).rotation if sol.ok[0] else np.eye(3)
    contributions = Contributions(
        names,
        q[worst],
        float(found.worst.linear[worst]),
        float(found.worst.error[worst]),
        pin,
        s,
        found.contributions.worst_case,
        rotation_angle(rotation),
        bool(found.worst.proven.all()),
    )
    return contributions, found.worst.error


@dataclass(frozen=True)
class Reliability:
    """Kinematic reliability per pose: P(|as-built - desired| <= epsilon)."""

    epsilon: float  # [m]
    tolerance: float  # [m]
    samples: int
    probability: np.ndarray  # (N,)
    low: np.ndarray  # (N,) 95 % Clopper-Pearson bounds
    high: np.ndarray
    linear_vs_exact: float  # largest first-order gap on the checked samples [m]


def reliability(
    geom: DeltaGeometry,
    q: np.ndarray,
    names: Sequence[str],
    tolerance: float,
    epsilon: float,
    samples: int = 2000,
    seed: int = 0,
    distribution: str = "uniform",
) -> Reliability:
    """Monte Carlo reliability: parameters uniform in ``+-tolerance`` (or normal, sigma = t/3)."""
    names = list(names)
    rng = np.random.default_rng(seed)
    k = len(names)
    if distribution == "uniform":
        dev = rng.uniform(-tolerance, tolerance, size=(samples, k))
    else:
        dev = rng.normal(0.0, tolerance / 3.0, size=(samples, k))
    hits = np.zeros(len(q))
    for lo in range(0, len(q), 1024):
        qc = q[lo : lo + 1024]
        p, _ = closed_form.forward(geom, qc)
        g = closed_form.parameter_columns(geom, names, closed_form.parameter_jacobian(geom, qc, p))
        err = np.linalg.norm(np.einsum("ndk,sk->nsd", g, dev), axis=2)
        hits[lo : lo + 1024] = (err <= epsilon).sum(axis=1)
    # first-order check: exact re-solve of (up to) 200 samples at the 20 poses nearest the threshold
    pick = np.argsort(np.abs(hits / samples - 0.5))[:20]
    gap = 0.0
    check = min(200, samples)
    for i in pick:
        p0, _ = closed_form.forward(geom, q[i : i + 1])
        built = closed_form.perturbed(geom, names, dev[:check])
        p_built, _ = closed_form.forward(built, np.repeat(q[i : i + 1], check, axis=0))
        g = closed_form.parameter_columns(geom, names, closed_form.parameter_jacobian(geom, q[i : i + 1], p0))
        gap = max(
            gap, float(np.abs(np.linalg.norm(p_built - p0, axis=1) - np.linalg.norm(dev[:200] @ g[0].T, axis=1)).max())
        )
    prob = hits / samples
    low = np.where(hits > 0, stats.beta.ppf(0.025, hits, samples - hits + 1), 0.0)
    high = np.where(hits < samples, stats.beta.ppf(0.975, hits + 1, samples - hits), 1.0)
    return Reliability(epsilon, tolerance, samples, prob, low, high, gap)


@dataclass(frozen=True)
class DeltaToleranceResult:
    """Everything the Delta-tolerance study found (``deltatol.folders.studies`` writes it).

    Attributes:
        preset: what was run.
        robot: the nominal robot.
        study: worst cases of every level over the workspace.
        verification: the independent checks of ``study``.
        table1: the paper's Table 1 recomputed, one row per level.
        all_parameters: every geometric parameter at once (its own coarser grid).
        all_parameters_q: that grid's poses [rad].
        reliability: P(|error| <= epsilon) per pose of the workspace.
        compensation: Table 1's compensation and the workspace's, per level.
        seconds: wall time of the whole study [s].
    """

    preset: DeltaTolerancePreset
    robot: Robot
    study: WorkspaceStudy
    verification: Verification
    table1: tuple[Table1Row, ...]
    all_parameters: Contributions
    all_parameters_q: np.ndarray
    reliability: Reliability
    compensation: DeltaCompensation
    seconds: float

    @property
    def tolerances_um(self) -> list[float]:
        return [round(lv.tolerance * 1e6, 6) for lv in self.study.levels]


def run(preset: DeltaTolerancePreset = PRESET, bar: Bar = no_bar) -> DeltaToleranceResult:
    """Run the study of ``preset``; ``bar(description, total, unit)`` makes progress bars."""
    from deltatol.studies.compensation import delta_compensation

    started = time.perf_counter()
    robot = load(preset.robot)
    geom = robot.closed_form()
    q = motor_grid(robot, preset.grid)
    with bar("worst case over the workspace", len(preset.tolerances), "level") as update:
        study = worst_over_workspace(robot, q, preset.names, preset.tolerances, progress=update)
    checks = verify(study, robot)
    rows = tuple(table1(geom, preset.names))
    q_coarse = motor_grid(robot, preset.all_parameters_grid)
    with bar("all parameters at once", 1, "run") as update:
        contrib, _ = all_parameters(robot, q_coarse, preset.all_parameters, preset.all_parameters_tolerance)
        update(1)
    rel = reliability(
        geom, q, preset.names, preset.reliability_tolerance, preset.reliability_epsilon, preset.reliability_samples
    )
    comp = delta_compensation(robot, study, preset.pinocchio_checks)
    return DeltaToleranceResult(
        preset, robot, study, checks, rows, contrib, q_coarse, rel, comp, time.perf_counter() - started
    )
