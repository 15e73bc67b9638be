"""One-scale rules beside the allocation: uniform (the same tolerance for every parameter) and
proportional (eq. 4 of the serial paper), each at the largest certified scale.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from deltatol.analysis.allocation.problem import (
    CERTIFY_ROUNDS,
    RULE_POSES,
    STATISTICAL,
    TIGHTNESS,
    FreeParameter,
    Problem,
)
from deltatol.analysis.allocation.program import largest_scale
from deltatol.analysis.allocation.result import Design
from deltatol.analysis.allocation.statistical import rule_statistical
from deltatol.analysis.allocation.worst_case import certify_along, certify_norm, first_order_worst, linear_along
from deltatol.analysis.corners.support import ascent_from
from deltatol.kinematics.robot import Robot


def rule_weights(rule: str, robot: Robot, parameters: Sequence[FreeParameter]) -> np.ndarray:
    """The shape ``w`` of a one-scale rule ``t = clip(lambda w, tightest, loosest)``: uniform, the
    same number in SI for every parameter; proportional (eq. 4 of the serial paper,
    ``delta_j = delta_i d_j / d_i``), each parameter's nominal value's magnitude (a parameter at
    zero nominal sits at its tightest)."""
    if rule == "uniform":
        return np.ones(len(parameters))
    return np.array([abs(robot.parameters[p.name]) for p in parameters])


def rule(problem: Problem, rule: str, weights: np.ndarray) -> Design | None:
    """The design ``t = clip(lambda w, tightest, loosest)`` with the largest certified
    ``lambda`` meeting the requirement (None where even ``lambda = 0`` fails)."""
    r = problem.requirement.limit
    positive = weights > 0

    def tolerances(scale: float) -> np.ndarray:
        return np.asarray(np.clip(scale * weights, problem.lo, problem.hi))

    if problem.requirement.kind == STATISTICAL:
        return rule_statistical(problem, rule, tolerances, weights)
    top = float(np.max(problem.hi[positive] / weights[positive])) if positive.any() else 0.0
    # the search for the scale runs on the poses near the workspace's first-order worst at
    # the unclipped rule's scale (the certificate is over every pose; its worst joins them)
    poses = np.arange(len(problem.q))
    start = np.zeros((len(problem.q), 3))
    if problem.requirement.symmetric:
        start = problem.coarse.best(problem.g * problem.hi)[1]
        reference = tolerances(r / max(float(first_order_worst(problem.g, weights).max()), 1e-300))
        value = ascent_from(problem.g * reference, start)[0]
        poses = np.flatnonzero(value >= (1 - RULE_POSES) * value.max())

    def first_order(scale: float) -> float:
        t = tolerances(scale)
        if problem.requirement.symmetric:
            return float(ascent_from(problem.g[poses] * t, start[poses])[0].max())
        return float(linear_along(problem.along, -t, t).max())

    if first_order(0.0) > r:
        return None
    target = r
    scale = top
    cert = None
    for _ in range(CERTIFY_ROUNDS):
        scale = largest_scale(first_order, target, top)
        t = tolerances(scale)
        cert = certify_norm(problem, t)[0] if problem.requirement.symmetric else certify_along(problem, -t, t)
        problem.count("certificates")
        if cert.worst <= r and (cert.worst >= r * (1 - TIGHTNESS) or scale >= top):
            break
        target *= r * (1 - TIGHTNESS / 4) / cert.worst
        poses = np.union1d(poses, [cert.pose])
    assert cert is not None
    t = tolerances(scale)
    if not cert.meets(problem.requirement):
        return None
    return Design(rule, -t, t, problem.cost(t), cert, scale)
