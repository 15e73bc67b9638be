"""Study 1, the Delta-tolerance paper: worst-case tool-point error over the workspace.

Tolerance ``t`` on every arm length; at every pose of the motor grid the worst corner of
the box ``+-t`` is found on the first-order (parameter-Jacobian) zonotope, then its error and
that of the runners-up are re-solved exactly with the closed form of the as-built geometry.
Pure computation: the CLI writes the files and figures.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from .. import closed_form, worst_case
from ..closed_form import DeltaGeometry
from ..parameter_jacobian import ParameterJacobian
from ..robot import Robot
from ..rotations import rotation_angle

#: the paper's Table 1, "Position (Under Tolerance)" at 80, 80, 80 deg [mm], by tolerance [um]
PAPER_TABLE1_MM = {
    10: (-0.05, -0.09, -1368.41),
    20: (0.22, 0.0, -1368.42),
    30: (-0.17, 0.29, -1368.42),
    40: (-0.22, -0.39, -1368.43),
    50: (0.57, 0.0, -1368.43),
    60: (0.68, 0.0, -1368.44),
    70: (-0.39, 0.69, -1368.45),
    80: (-0.45, -0.79, -1368.45),
    90: (1.02, 0.0, -1368.46),
    100: (-0.57, 0.98, -1368.47),
}
ARM_LENGTHS = ["upper_arm_1", "upper_arm_2", "upper_arm_3", "lower_arm_1", "lower_arm_2", "lower_arm_3"]
LEVELS_UM = tuple(range(10, 101, 10))
DEFAULT_TOLERANCES = tuple(np.array(LEVELS_UM) * 1e-6)  # [m]
CHUNK = 8192  # poses per chunk: memory stays bounded for grids far larger than 31^3

Progress = Callable[[int], None]


def motor_grid(robot: Robot, n: int = 31) -> np.ndarray:
    """(n^3, 3) poses: ``n`` values per actuated joint over its limits, first joint slowest."""
    if not isinstance(n, (int, np.integer)) or n < 2:
        from ..errors import InvalidParameterError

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
    """

    tolerance: float
    error: np.ndarray
    linear: np.ndarray
    signs: np.ndarray
    deviated: np.ndarray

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
    """Result of :func:`worst_over_workspace`."""

    names: list[str]
    q: np.ndarray
    nominal: np.ndarray
    nominal_ok: np.ndarray
    levels: list[LevelResult]
    seconds: float
    checks: dict[str, float] = field(default_factory=dict)


def worst_over_workspace(
    geom: DeltaGeometry,
    q: np.ndarray,
    names: Sequence[str] = ARM_LENGTHS,
    tolerances: Sequence[float] = DEFAULT_TOLERANCES,
    top: int = 4,
    progress: Progress | None = None,
) -> WorkspaceStudy:
    """Exact worst-case error of ``+-t`` on ``names`` at every pose ``q`` (N, 3), every level ``t`` [m]."""
    start = time.perf_counter()
    names = list(names)
    n = len(q)
    nominal = np.full((n, 3), np.nan)
    nominal_ok = np.zeros(n, dtype=bool)
    buffers = {key: [np.full((n,), np.nan) for _ in tolerances] for key in ("error", "linear")}
    signs_all = [np.zeros((n, len(names))) for _ in tolerances]
    deviated_all = [np.full((n, 3), np.nan) for _ in tolerances]
    for lo in range(0, n, CHUNK):
        sl = slice(lo, min(n, lo + CHUNK))
        qc = q[sl]
        p, ok = closed_form.forward(geom, qc)
        nominal[sl], nominal_ok[sl] = p, ok
        g = closed_form.parameter_columns(geom, names, closed_form.parameter_jacobian(geom, qc, p))
        g[~ok] = 0.0
        signs, _ = worst_case.worst_corner(g, np.zeros(len(names)), np.ones(len(names)), top=top)
        m = len(qc)
        q_rep = np.repeat(qc, top, axis=0)
        flat = signs.reshape(-1, len(names))
        for li, t in enumerate(tolerances):
            built = closed_form.perturbed(geom, names, t * flat)
            p_built, ok_built = closed_form.forward(built, q_rep)
            err = np.linalg.norm(p_built - np.repeat(p, top, axis=0), axis=1).reshape(m, top)
            err[~ok_built.reshape(m, top)] = np.nan
            err[~ok] = np.nan
            best = np.zeros(m, dtype=int)
            valid = ~np.isnan(err).all(axis=1)
            best[valid] = np.nanargmax(err[valid], axis=1)
            rows = np.arange(m)
            buffers["error"][li][sl] = err[rows, best]
            chosen = signs[rows, best]
            signs_all[li][sl] = chosen
            buffers["linear"][li][sl] = np.linalg.norm(np.einsum("ndk,nk->nd", g, t * chosen), axis=1)
            deviated_all[li][sl] = p_built.reshape(m, top, 3)[rows, best]
        if progress:
            progress(len(qc))
    levels = [
        LevelResult(t, buffers["error"][i], buffers["linear"][i], signs_all[i], deviated_all[i])
        for i, t in enumerate(tolerances)
    ]
    return WorkspaceStudy(names, q, nominal, nominal_ok, levels, time.perf_counter() - start)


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


def verify(study: WorkspaceStudy, geom: DeltaGeometry, stride: int = 29) -> dict[str, float]:
    """Largest gaps on every ``stride``-th pose: reported worst case vs brute force, linear vs exact [m]."""
    sub = np.flatnonzero(study.nominal_ok)[::stride]
    gaps = {"missed_worst_m": 0.0, "linear_vs_exact_m": 0.0, "poses_checked": float(len(sub))}
    for level in study.levels:
        brute = exact_all_corners(geom, study.q[sub], study.names, level.tolerance)
        gaps["missed_worst_m"] = max(gaps["missed_worst_m"], float(np.nanmax(brute - level.error[sub])))
        lin = np.nanmax(np.abs(level.linear - level.error))
        gaps["linear_vs_exact_m"] = max(gaps["linear_vs_exact_m"], float(lin))
    return gaps


@dataclass(frozen=True)
class Table1Row:
    tolerance_um: int
    worst_error: float  # [m]
    position: np.ndarray  # (3,) the tied worst corner nearest the paper's printed position [m]
    ties: int  # how many corners tie for the worst error (mirror images)
    paper_mm: tuple[float, float, float]
    signs: np.ndarray

    @property
    def difference_mm(self) -> float:
        return float(np.abs(self.position * 1e3 - np.array(self.paper_mm)).max())


def table1(geom: DeltaGeometry, names: Sequence[str] = ARM_LENGTHS) -> list[Table1Row]:
    """The paper's Table 1: all corners at 80, 80, 80 deg, exactly, per tolerance level."""
    q = np.radians([[80.0, 80.0, 80.0]])
    corners = worst_case.all_corners(len(names))
    p0, _ = closed_form.forward(geom, q)
    rows = []
    for t_um, paper in PAPER_TABLE1_MM.items():
        built = closed_form.perturbed(geom, list(names), t_um * 1e-6 * corners)
        p, _ = closed_form.forward(built, np.repeat(q, len(corners), axis=0))
        err = np.linalg.norm(p - p0, axis=1)
        tied = np.flatnonzero(err >= err.max() - 1e-12)
        nearest = tied[np.argmin(np.linalg.norm(p[tied] * 1e3 - np.array(paper), axis=1))]
        rows.append(Table1Row(t_um, float(err.max()), p[nearest], len(tied), paper, corners[nearest]))
    return rows


@dataclass(frozen=True)
class Contributions:
    """All parameters at once at one pose: who contributes how much to the worst error."""

    names: list[str]
    pose: np.ndarray  # actuated joints [rad]
    linear_error: float  # [m]
    exact_error: float  # [m], Pinocchio re-solve of the worst corner's as-built model
    signs: np.ndarray
    contribution: np.ndarray  # (k,) [m], projections on the error direction; they sum to linear_error
    tilt: float  # [rad] platform rotation of the as-built model at that pose


def all_parameters(
    robot: Robot, q: np.ndarray, names: Sequence[str], tolerance: float, progress: Progress | None = None
) -> tuple[Contributions, np.ndarray]:
    """Worst corner of ``+-tolerance`` on every named parameter (rods included), on Pinocchio.

    Parameter Jacobians of the 18-joint model at every pose ``q`` (M, 3); the worst corner
    by zonotope vertices; the worst pose re-solved exactly on the as-built Pinocchio model.
    Returns the contributions at the worst pose and the (M,) linear worst error per pose [m].
    """
    names = list(names)
    pj = ParameterJacobian(robot, names)
    full = robot.solve_fk(q)
    jac = np.zeros((len(q), 3, len(names)))
    for i, conf in enumerate(full.configuration):
        if full.ok[i]:
            jac[i] = pj.at(conf)[:3]
        if progress:
            progress(1)
    w = np.full(len(names), tolerance)
    signs, lin = worst_case.worst_corner(jac, np.zeros(len(names)), w)
    worst = int(np.argmax(lin[:, 0]))
    s = signs[worst, 0]
    built = robot.variant(**{n: robot.parameters[n] + tolerance * si for n, si in zip(names, s, strict=True)})
    sol = built.solve_fk(q[worst])
    exact = float(np.linalg.norm(sol.value[0] - full.value[worst])) if sol.ok[0] else float("nan")
    e = jac[worst] @ (tolerance * s)
    direction = e / np.linalg.norm(e)
    contribution = (direction @ jac[worst]) * tolerance * s
    rotation = built.solver.tool_pose(sol.configuration[0]).rotation if sol.ok[0] else np.eye(3)
    tilt = rotation_angle(rotation)
    return Contributions(names, q[worst], float(lin[worst, 0]), exact, s, contribution, tilt), lin[:, 0]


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
