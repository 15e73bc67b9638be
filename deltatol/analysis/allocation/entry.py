"""``allocate``: the checks of its arguments, the poses where the nominal robot is solved, the
allocation and the one-scale rules beside it, and what binds.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from deltatol.analysis.allocation.problem import STATISTICAL, FreeParameter, Problem, Requirement
from deltatol.analysis.allocation.result import BINDING, NOT_SOLVED, Allocation, Certificate, Design
from deltatol.analysis.allocation.rules import rule, rule_weights
from deltatol.analysis.allocation.statistical import allocate_statistical
from deltatol.analysis.allocation.worst_case import allocate_along, allocate_symmetric
from deltatol.analysis.chunks import ChunkMap
from deltatol.analysis.engine import error_model, warn_inert
from deltatol.analysis.error_model import ErrorModel
from deltatol.arrays import as_rows
from deltatol.errors import AssemblyError, InvalidParameterError
from deltatol.kinematics.robot import Robot
from deltatol.tolerance.spec import Tolerance, ToleranceSpec

Progress = Callable[[str], None]


def allocate(
    robot: Robot,
    parameters: Sequence[FreeParameter],
    q: np.ndarray,
    requirement: Requirement,
    model: ErrorModel | None = None,
    compare: bool = True,
    progress: Progress | None = None,
    map_chunks: ChunkMap | None = None,
) -> Allocation:
    """The least-cost tolerances of ``parameters`` meeting ``requirement`` at every pose ``q``.

    Args:
        robot: the nominal robot.
        parameters: the free parameters with their ranges [m or rad] and costs.
        q: (N, n) actuated joint values [rad or m] inside the joint limits.
        requirement: what the tool point must meet (its limit [m]).
        model: the error model of ``robot`` for the parameters (built when None).
        compare: also the uniform and proportional designs that meet the requirement.
        progress: called with a short message per stage.
        map_chunks: what runs the certificates' exact worst cases and Monte Carlo in chunks of
            poses (``deltatol.analysis.distributed``; default: this process). The result is the same.

    Returns:
        The allocated design [m or rad] with its certificate [m], the rules' designs and what binds.
    """
    parameters = tuple(parameters)
    names = _check_parameters(robot, parameters)
    given, _ = as_rows(q, robot.n_actuated, "q (poses)")
    robot.check_limits(given)
    say = progress or (lambda message: None)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    method_name = "given"
    if model is None:
        model, method_name = error_model(robot, names)
    inert = warn_inert(model, "allocation")
    timings["setup"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    rows, failed, g, points = _solved_poses(model, given)
    q = given[rows]
    timings["first order"] = time.perf_counter() - t0
    problem = Problem(model, q, g, parameters, requirement, map_chunks)
    say("allocating")
    t0 = time.perf_counter()
    design = allocate_design(problem)
    timings["allocation"] = time.perf_counter() - t0
    comparison: dict[str, Design | None] = {}
    if compare:
        for name in ("uniform", "proportional"):
            say(f"{name} rule")
            t0 = time.perf_counter()
            comparison[name] = rule(problem, name, rule_weights(name, robot, parameters))
            timings[name] = time.perf_counter() - t0
    return Allocation(
        robot=robot,
        parameters=parameters,
        requirement=requirement,
        q=q,
        points=points,
        design=design,
        comparison=comparison,
        status=_status(design.half_width, problem.lo, problem.hi),
        binding=_binding(design.certificate, requirement),
        method={"error_model": method_name, **problem.counts},
        timings=timings,
        rows=rows,
        failed_rows=failed,
        failed_q=given[failed],
        failed_reasons=(NOT_SOLVED,) * len(failed),
        inert=tuple(inert),
    )


def allocate_design(problem: Problem) -> Design:
    """The allocated design of ``problem``: statistical, symmetric worst case or along directions."""
    if problem.requirement.kind == STATISTICAL:
        return allocate_statistical(problem)
    if problem.requirement.symmetric:
        return allocate_symmetric(problem)
    return allocate_along(problem)


def _check_parameters(robot: Robot, parameters: tuple[FreeParameter, ...]) -> list[str]:
    """The free parameters' names, checked: at least one, none twice, each a parameter of ``robot``
    with a range it can be built at."""
    if not parameters:
        raise InvalidParameterError("free parameters", (), "name at least one free parameter (--free PATTERN=LO:HI)")
    names = [p.name for p in parameters]
    if len(set(names)) != len(names):
        raise InvalidParameterError("free parameters", names, "a parameter is named twice")
    probe = ToleranceSpec(tuple(Tolerance(p.name, -p.loosest, p.loosest) for p in parameters))
    probe.check(robot.description, robot.parameters)
    return names


def _solved_poses(model: ErrorModel, given: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The poses where the nominal robot is solved (the allocation holds there; the others are
    reported): their rows among ``given``, the failed rows, their first-order errors (N, 3, k)
    [m per unit] and tool points (N, 3) [m]."""
    g = np.ascontiguousarray(model.linear(given)[:, :3])
    points = model.tool_points(given)
    solved = np.isfinite(g).all(axis=(1, 2)) & np.isfinite(points).all(axis=1)
    failed = np.flatnonzero(~solved)
    if not solved.any():
        raise AssemblyError(
            failed.tolist(),
            f"the nominal robot is solved at none of the {len(given):,} poses given: nothing to allocate over; "
            "give poses inside the workspace it assembles in",
        )
    rows = np.flatnonzero(solved)
    if failed.size:
        g, points = np.ascontiguousarray(g[rows]), points[rows]
    return rows, failed, g, points


def _status(t: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> list[str]:
    """Per parameter of half-width ``t`` in ``[lo, hi]``: ``loosest``, ``tightest`` (held by its
    range) or ``requirement`` (traded off against the requirement)."""
    return [
        "loosest" if ti >= h * (1 - 1e-6) else "tightest" if ti <= lo_i * (1 + 1e-6) else "requirement"
        for ti, lo_i, h in zip(t, lo, hi, strict=True)
    ]


def _binding(cert: Certificate, requirement: Requirement) -> np.ndarray:
    """The poses within ``BINDING`` of the requirement, the closest first."""
    if requirement.kind == STATISTICAL:
        p_low = np.asarray(cert.p_low, dtype=float)
        p_min = float(requirement.probability)  # type: ignore[arg-type]
        gap = p_low - p_min
        binding = np.flatnonzero(gap <= BINDING * (1 - p_min))
        return binding[np.argsort(gap[binding])]
    closeness = np.where(cert.exact, cert.error, -np.inf)
    binding = np.flatnonzero(closeness >= (1 - BINDING) * requirement.limit)
    return binding[np.argsort(-closeness[binding])]
