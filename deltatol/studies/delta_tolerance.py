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
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from deltatol.kinematics import closed_form
from deltatol.kinematics.closed_form import DeltaGeometry
from deltatol.kinematics.robot import Robot, load
from deltatol.rotations import rotation_angle
from deltatol.studies import papers
from deltatol.studies._progress import Bar, no_bar
from deltatol.studies.compensation import DeltaCompensation, delta_compensation
from deltatol.studies.delta_workspace import ARM_LENGTHS as ARM_LENGTHS
from deltatol.studies.delta_workspace import DEFAULT_TOLERANCES as DEFAULT_TOLERANCES
from deltatol.studies.delta_workspace import LEVELS_UM as LEVELS_UM
from deltatol.studies.delta_workspace import LevelResult as LevelResult
from deltatol.studies.delta_workspace import Progress as Progress
from deltatol.studies.delta_workspace import Table1Row as Table1Row
from deltatol.studies.delta_workspace import Verification as Verification
from deltatol.studies.delta_workspace import WorkspaceStudy as WorkspaceStudy
from deltatol.studies.delta_workspace import exact_all_corners as exact_all_corners
from deltatol.studies.delta_workspace import motor_grid as motor_grid
from deltatol.studies.delta_workspace import table1 as table1
from deltatol.studies.delta_workspace import verify as verify
from deltatol.studies.delta_workspace import worst_over_workspace as worst_over_workspace
from deltatol.tolerance.spec import ToleranceSpec

#: every geometric parameter of the bundled Delta: hip and platform radii, upper arms, each rod
ALL_DELTA_PARAMETERS = [
    *(f"base_radius_{i}" for i in (1, 2, 3)),
    *(f"platform_radius_{i}" for i in (1, 2, 3)),
    *(f"upper_arm_{i}" for i in (1, 2, 3)),
    *(f"lower_arm_{i}{s}" for i in (1, 2, 3) for s in "ab"),
]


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
