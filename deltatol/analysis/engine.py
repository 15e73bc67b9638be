"""One analysis for any model: a robot, a tolerance spec and poses in; a typed result out.

At every pose: the exact worst case over the tolerance box and its corner (proven, or an
estimate with its bound), first-order moments (RSS, covariance), and with ``samples`` a
Monte Carlo probability of meeting the requirement on the exact model; per parameter, its
part of the worst case and of the variance. The error model is chosen from the robot's
structure: the rod-platform fast path for Delta-type closed loops, Pinocchio placement
edits for serial chains. Pure math, no I/O (``deltatol.folders.analysis`` writes results).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import TypeVar

import numpy as np

from deltatol.analysis.chunks import ChunkMap
from deltatol.analysis.contributions import Contributions, contributions
from deltatol.analysis.corners.search import KEEP
from deltatol.analysis.error_model import ErrorModel
from deltatol.analysis.failures import SHOWN, failures_text
from deltatol.analysis.statistics import Moments, Probability, moments, probability
from deltatol.analysis.worst_case import CHUNK, WorstCase, rotation_is_zero, worst_case
from deltatol.arrays import as_rows, check_count, check_seed
from deltatol.errors import AssemblyError, DeltatolWarning, InvalidParameterError, ModelError
from deltatol.kinematics.robot import Robot
from deltatol.limits import MONTE_CARLO_CHUNK, Estimate, analysis_bytes, memory_limit, plan_chunks
from deltatol.tolerance.spec import ToleranceSpec
from deltatol.units import is_number

Progress = Callable[[int], None]

#: rough costs in this process, measured warm on 2 loaded cores (benchmarks/bench_scaling.py,
#: within 2-3x of its cases): per pose [s], per pose and parameter of the first order and of the
#: worst case [s] (twice on a serial arm: point and rotation), and per (pose, Monte Carlo
#: sample) [s] on the exact model (a Delta decides most samples by its remainder bound, a
#: serial arm solves every one: bench_analysis.py, bench_serial.py)
POSE_SECONDS = 3e-5
FIRST_ORDER_SECONDS = 2e-6
WORST_CASE_SECONDS = 2e-6
SAMPLE_SECONDS = {True: 3e-8, False: 3e-7}
#: the advice of a refused analysis
ADVICE = "use fewer poses (a smaller --grid, or a pose CSV), fewer parameters or fewer --samples"
_T = TypeVar("_T", WorstCase, Probability)


@dataclass(frozen=True)
class Analysis:
    """What ``analyze`` found, over the poses that were solved.

    A pose given to ``analyze`` that cannot be solved (the nominal robot does not assemble
    there, no corner of the tolerance box does, or no Monte Carlo sample does) is left out of
    every array, so every maximum, mean and count here is over solved poses; it is listed in
    ``failed_rows`` (its index among the poses given), ``failed_q`` and ``failed_reasons``.

    Attributes:
        robot: the nominal robot.
        spec: the tolerances.
        q: (N, n) the solved poses' actuated joints [rad or m].
        points: (N, 3) nominal tool points [m].
        worst: the worst corner per pose (tool point).
        worst_rotation: the worst corner of the tool's rotation per pose [rad] (serial arms;
            None for a Delta, whose platform translates).
        moments: first-order moments per pose.
        probability: Monte Carlo per pose (None without samples or requirement).
        contributions: per parameter.
        requirement: the accuracy target [m] (None when not given).
        method: which error model served, and whether its geometry edits are exact.
        timings: seconds per stage.
        rows: (N,) the index of each solved pose among the poses given.
        failed_rows: (F,) the indices of the poses given that could not be solved.
        failed_q: (F, n) their actuated joints [rad or m].
        failed_reasons: (F,) why each could not be solved.
        inert: the toleranced parameters that cannot move the tool (off the chain to the tool
            frame and its loops): their parts are zero everywhere.
    """

    robot: Robot
    spec: ToleranceSpec
    q: np.ndarray
    points: np.ndarray
    worst: WorstCase
    worst_rotation: WorstCase | None
    moments: Moments
    probability: Probability | None
    contributions: Contributions
    requirement: float | None
    method: dict[str, object]
    timings: dict[str, float] = field(default_factory=dict)
    rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    failed_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    failed_q: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    failed_reasons: tuple[str, ...] = ()
    inert: tuple[str, ...] = ()
    estimate: Estimate | None = None

    @property
    def worst_pose(self) -> int:
        """Index of the pose with the largest worst-case error."""
        return int(np.nanargmax(self.worst.error))

    @property
    def meets_requirement(self) -> np.ndarray | None:
        """(N,) True where the worst case (its upper bound where unproven) is within the requirement."""
        if self.requirement is None:
            return None
        return self.worst.upper_bound <= self.requirement

    @property
    def largest_rss(self) -> float:
        """The largest first-order RSS over the poses [m]."""
        return float(self.moments.rss.max())

    @property
    def lowest_probability_pose(self) -> int | None:
        """Index of the pose with the lowest Monte Carlo ``P(|error| <= requirement)`` (None
        without Monte Carlo)."""
        return None if self.probability is None else int(np.argmin(self.probability.p_within))

    def failures(self, most: int = SHOWN) -> str:
        """One line on the poses given that were not solved (the first ``most`` named); "" if none."""
        return failures_text(self.robot, self.failed_rows, self.failed_q, self.failed_reasons, len(self.q), most)


def warn_inert(model: ErrorModel, what: str) -> list[str]:
    """The toleranced parameters of ``model`` that cannot move the tool (off the chain from the
    base to the tool frame and its loops: the model's structure says so, at every pose), with a
    ``DeltatolWarning`` naming them; once per ``what`` (an analysis, an allocation)."""
    find = getattr(model, "inert", None)
    names = list(find()) if find is not None else []
    if names:
        warnings.warn(
            f"{', '.join(names)} cannot move the tool (off the chain from the base to the tool frame "
            f"and its loops): {'its tolerance adds' if len(names) == 1 else 'their tolerances add'} "
            f"0 um at every pose of this {what}; tolerance parameters on that chain, or name another "
            "tool frame (--tool)",
            DeltatolWarning,
            stacklevel=3,
        )
    return names


def error_model(
    robot: Robot, names: list[str], box: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[ErrorModel, str]:
    """The error model that fits the robot's structure, and its name; ``box`` (centre,
    half-width) [m] is the tolerance box whose remainder will be asked for (a hint)."""
    if not robot.is_closed_loop:
        from deltatol.analysis.pinocchio_model import PinocchioErrorModel

        return PinocchioErrorModel(robot, names), "pinocchio-serial"
    from deltatol.analysis.rod_platform_model import RodPlatformErrorModel
    from deltatol.analysis.sphere_model import SphereErrorModel
    from deltatol.kinematics import rod_platform as rp

    geometry = robot.rod_platform
    if geometry is None:
        raise ModelError(
            f"{robot.name}: a closed-loop model without the rod-platform structure (Delta-type legs); "
            "deltatol analyses such models on the loop solver in a later release"
        )
    rates = rp.parameter_rates(robot, names)
    spheres = SphereErrorModel.from_geometry(robot, names, geometry, rates, box)
    if spheres is not None:
        return spheres, "rod-platform, equal-rod closed form"
    return RodPlatformErrorModel(robot, names, geometry, rates, box), "rod-platform"


def analysis_estimate(poses: int, k: int, samples: int, closed_loop: bool, cases: int = MONTE_CARLO_CHUNK) -> Estimate:
    """``analyze``'s size before it runs: memory held whole (``limits.analysis_bytes``: results per
    pose, the Monte Carlo's deviations and its chunk of ``cases`` (pose, sample) cases), per pose
    of a worst-case chunk (at most ``2 KEEP[-1]`` candidate corners: their signs, deviations and
    exact errors, about 9 k + 80 bytes each) and rough time [s] in this process
    (``POSE_SECONDS``, ``FIRST_ORDER_SECONDS``, ``WORST_CASE_SECONDS``, ``SAMPLE_SECONDS``)."""
    rounds = 1 if closed_loop else 2  # a serial arm's rotation too
    per_pose = POSE_SECONDS + k * (FIRST_ORDER_SECONDS + rounds * WORST_CASE_SECONDS)
    seconds = poses * (per_pose + samples * SAMPLE_SECONDS[closed_loop])
    return Estimate(
        what=f"an analysis of {poses:,} poses, {k} parameters and {samples:,} samples per pose",
        units=poses,
        held=analysis_bytes(poses, k, samples, cases),
        per_unit=2.0 * KEEP[-1] * (9.0 * k + 80.0),
        chunk=CHUNK,
        seconds=seconds,
    )


def analyze(
    robot: Robot,
    spec: ToleranceSpec,
    q: np.ndarray,
    requirement: float | None = None,
    samples: int = 0,
    seed: int = 0,
    progress: Progress | None = None,
    map_chunks: ChunkMap | None = None,
) -> Analysis:
    """Worst cases, moments, probabilities and contributions of ``spec`` at poses ``q`` (N, n).

    Args:
        robot: the nominal robot.
        spec: the toleranced parameters (checked against the robot).
        q: actuated joint values [rad or m], inside the joint limits.
        requirement: accuracy target [m] for the probabilities (and the pass/fail map).
        samples: Monte Carlo samples per pose on the exact model (0: none).
        seed: the Monte Carlo seed.
        progress: called with the number of poses done, per chunk of the Monte Carlo.
        map_chunks: what runs the chunks of poses of the exact worst cases and the Monte Carlo
            (``deltatol.analysis.distributed``: a Dask cluster that rebuilds this error model from the
            robot's description); default: this process. The results are the same bit for bit.
    """
    q, samples, seed = _checked(robot, spec, q, requirement, samples, seed)
    # planned before anything is allocated: chunks of poses small enough for the memory limit,
    # or refused with the estimate
    cases = MONTE_CARLO_CHUNK
    estimate = analysis_estimate(len(q), len(spec), samples, robot.is_closed_loop, cases)
    while samples and estimate.peak > memory_limit() and cases > samples:
        cases = max(samples, cases // 4)  # fewer (pose, sample) cases at once, down to one pose's
        estimate = analysis_estimate(len(q), len(spec), samples, robot.is_closed_loop, cases)
    block = plan_chunks(estimate, ADVICE)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    model, method = error_model(robot, spec.names, (spec.centre, spec.half_width))
    inexact = model.exactness(spec.lower, spec.upper)
    inert = warn_inert(model, "analysis")
    timings["setup"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    points = model.tool_points(q)
    g_full = model.linear(q)
    # a pose is analysed only where the nominal robot is solved; the others are reported
    poses = _Poses(q)
    poses.drop(
        ~(np.isfinite(points).all(axis=1) & np.isfinite(g_full).all(axis=(1, 2))),
        "the nominal robot is not solved here (it does not assemble at these joints)",
    )
    if not poses.keep.all():
        points, g_full = points[poses.keep], g_full[poses.keep]
    timings["first order"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    qs = poses.q
    worst = _in_blocks(
        block, qs, g_full, lambda q_, g_: worst_case(model, q_, spec.lower, spec.upper, g=g_, map_chunks=map_chunks)
    )
    rotation = (
        _in_blocks(
            block,
            qs,
            g_full,
            lambda q_, g_: worst_case(model, q_, spec.lower, spec.upper, g=g_, rotation=True, map_chunks=map_chunks),
        )
        if method == "pinocchio-serial"
        else None
    )
    timings["worst case"] = time.perf_counter() - t0
    unsolved = ~np.isfinite(worst.error)
    if rotation is not None:
        unsolved |= ~np.isfinite(rotation.error)
    if unsolved.any():
        poses.drop(unsolved, "no corner of the tolerance box is solved here (no as-built extreme assembles)")
        keep = ~unsolved
        worst, points, g_full = _rows(worst, keep), points[keep], g_full[keep]
        rotation = None if rotation is None else _rows(rotation, keep)
    prob = None
    if samples:
        t0 = time.perf_counter()
        limit = float(requirement)  # type: ignore[arg-type]  # samples need a requirement (checked above)
        prob = probability(
            model, poses.q, spec, limit, samples, seed, chunk=cases, progress=progress, map_chunks=map_chunks
        )
        timings["monte carlo"] = time.perf_counter() - t0
        undecided = prob.samples == 0
        if undecided.any():
            poses.drop(undecided, "no Monte Carlo sample is solved here (no as-built variant assembles)")
            keep = ~undecided
            worst, points, g_full, prob = _rows(worst, keep), points[keep], g_full[keep], _rows(prob, keep)
            rotation = None if rotation is None else _rows(rotation, keep)
    g = g_full[:, :3]
    mom = moments(g, spec)
    parts = contributions(g, spec.centre, spec.half_width, worst.signs, worst.error, mom.parts)
    failed = np.flatnonzero(poses.reason != "")
    return Analysis(
        robot=robot,
        spec=spec,
        q=poses.q,
        points=points,
        worst=worst,
        worst_rotation=rotation,
        moments=mom,
        probability=prob,
        contributions=parts,
        requirement=requirement,
        method={"error_model": method, "inexact_geometry": inexact, "rotation_zero": rotation_is_zero(model)},
        timings=timings,
        rows=poses.rows,
        failed_rows=failed,
        failed_q=q[failed],
        failed_reasons=tuple(str(r) for r in poses.reason[failed]),
        inert=tuple(inert),
        estimate=estimate,
    )


def _checked(
    robot: Robot, spec: ToleranceSpec, q: np.ndarray, requirement: float | None, samples: int, seed: int
) -> tuple[np.ndarray, int, int]:
    """``analyze``'s arguments checked: the poses (N, n) [rad or m] as rows, the samples and the seed."""
    if not isinstance(spec, ToleranceSpec):
        raise InvalidParameterError(
            "spec", spec, "give a ToleranceSpec (ToleranceSpec.parse([...], robot.description) or .from_toml)"
        )
    spec.check(robot.description, robot.parameters)
    q, _ = as_rows(q, robot.n_actuated, "q (poses)")
    robot.check_limits(q)
    if requirement is not None and not is_number(requirement):
        raise InvalidParameterError(
            "requirement", requirement, "a length in metres (a number: 1e-4; parse '0.1mm' with units.parse_quantity)"
        )
    if requirement is not None and not (np.isfinite(requirement) and requirement > 0):
        raise InvalidParameterError("requirement", requirement, "a positive length [m]")
    samples = check_count(samples, "samples", minimum=0)
    seed = check_seed(seed)
    if samples and requirement is None:
        raise InvalidParameterError("samples", samples, "Monte Carlo needs a requirement (--require 0.1mm)")
    return q, samples, seed


def _in_blocks(
    block: int, q: np.ndarray, g: np.ndarray, solve: Callable[[np.ndarray, np.ndarray], WorstCase]
) -> WorstCase:
    """``solve(q, g)`` over blocks of at most ``block`` poses (the memory plan), joined."""
    if block >= len(q):
        return solve(q, g)
    parts = [solve(q[s : s + block], g[s : s + block]) for s in range(0, len(q), block)]
    return WorstCase(*(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(WorstCase)))


class _Poses:
    """The poses still analysed (``q``, ``rows`` among those given) and why each other was left out."""

    def __init__(self, q: np.ndarray) -> None:
        self.given = q
        self.rows = np.arange(len(q))
        self.keep = np.ones(len(q), dtype=bool)  # of the current rows, by the last drop
        self.reason = np.full(len(q), "", dtype=object)

    @property
    def q(self) -> np.ndarray:
        return self.given[self.rows]

    def drop(self, bad: np.ndarray, reason: str) -> None:
        """Leave out the current rows where ``bad``; refused (``AssemblyError``) when none is left."""
        self.keep = ~np.asarray(bad, dtype=bool)
        self.reason[self.rows[~self.keep]] = reason
        if not self.keep.any():
            raise AssemblyError(
                np.flatnonzero(self.reason != "").tolist(),
                f"no pose of the {len(self.given):,} given can be analysed; the last {int((~self.keep).sum()):,}: "
                f"{reason}; give poses inside the workspace the robot assembles in",
            )
        self.rows = self.rows[self.keep]


def _rows(value: _T, keep: np.ndarray) -> _T:
    """A per-pose result (``WorstCase``, ``Probability``) at the rows ``keep`` only."""
    return type(value)(*(getattr(value, f.name)[keep] for f in fields(value)))
