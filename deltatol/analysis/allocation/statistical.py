"""The statistical allocation: cutting planes on the first-order covariance, then a scale on the
allocated shape bisected on Monte Carlo of the exact model (see the package docstring).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy import stats

from deltatol.analysis.allocation.problem import (
    CERTIFY_ROUNDS,
    CUT_ROUNDS,
    CUT_TOLERANCE,
    CUTS_PER_ROUND,
    SCALE_STEPS,
    WATCHED_POSES,
    Problem,
)
from deltatol.analysis.allocation.program import Cuts, bisect, solve
from deltatol.analysis.allocation.result import Certificate, Design
from deltatol.analysis.statistics import Probability, probability
from deltatol.errors import InvalidParameterError
from deltatol.tolerance.spec import Tolerance, ToleranceSpec


def largest_spread(g: np.ndarray, t: np.ndarray, variance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N,) the first-order standard deviation along the covariance's major axis [m], and (N, 3) the
    axis, of first-order errors ``g`` (N, 3, k) at half-widths ``t`` [m or rad] of unit variances
    ``variance``."""
    cov = np.einsum("njk,k,nlk->njl", g, variance * t**2, g)
    values, vectors = np.linalg.eigh(cov)
    return np.sqrt(np.maximum(values[:, -1], 0.0)), vectors[:, :, -1]


def allocate_statistical(problem: Problem) -> Design:
    """The least-cost half-widths [m or rad] whose first-order spread meets ``limit / chi_3(p)``
    [m], scaled until Monte Carlo on the exact model meets the probability at every pose."""
    req = problem.requirement
    chi = math.sqrt(stats.chi2.ppf(req.probability, 3))
    target = req.limit / chi
    cuts = Cuts(len(problem.lo))
    t = problem.hi.copy()
    for _ in range(CUT_ROUNDS):
        value, u = largest_spread(problem.g, t, problem.variance)
        over = np.flatnonzero(value > target * (1 + CUT_TOLERANCE))
        if not over.size:
            break
        for p in over[np.argsort(-value[over])[:CUTS_PER_ROUND]]:
            cuts.add(problem.variance * (u[p] @ problem.g[p]) ** 2)
        problem.count("cut_rounds")
        problem.counts["cuts"] = len(cuts)
        t = solve(problem, cuts.matrix, target, power=2, start=t)
    else:
        raise InvalidParameterError("allocation", CUT_ROUNDS, "the cutting-plane loop did not converge")
    top = float(np.max(problem.hi / t))
    design = scaled_statistical(problem, "allocated", lambda s: np.clip(s * t, problem.lo, problem.hi), top)
    if design is None:
        raise InvalidParameterError(
            "--probability",
            req.probability,
            "cannot be met within the ranges: with every free parameter at its tightest, Monte Carlo "
            "on the exact model stays below it at some pose; loosen the requirement or tighten TIGHTEST",
        )
    return design


def rule_statistical(
    problem: Problem, rule: str, tolerances: Callable[[float], np.ndarray], weights: np.ndarray
) -> Design | None:
    """The one-scale rule ``tolerances`` (of the shape ``weights``) at the largest scale whose Monte
    Carlo meets the probability (None where even 0 fails)."""
    positive = weights > 0
    top = float(np.max(problem.hi[positive] / weights[positive])) if positive.any() else 0.0
    return scaled_statistical(problem, rule, tolerances, top, rule_scale=True)


def scaled_statistical(
    problem: Problem, rule: str, tolerances: Callable[[float], np.ndarray], top: float, rule_scale: bool = False
) -> Design | None:
    """The largest scale ``s`` in ``[0, top]`` whose tolerances ``tolerances(s)`` meet the
    probability at every pose by Monte Carlo on the exact model (its 95 % Wilson lower bound;
    the same samples at every scale). The bisection watches the poses of largest spread and
    every pose that failed a whole-workspace check; None where even ``s = 0`` fails."""
    req = problem.requirement
    p_min = float(req.probability)  # type: ignore[arg-type]

    def run(scale: float, poses: np.ndarray) -> Probability:
        t = tolerances(scale)
        spec = ToleranceSpec(
            tuple(
                Tolerance(p.name, -ti, ti, p.distribution, ti / 3.0 if p.distribution == "normal" else None)
                for p, ti in zip(problem.parameters, t, strict=True)
            )
        )
        return probability(
            problem.model, problem.q[poses], spec, req.limit, req.samples, req.seed, map_chunks=problem.map_chunks
        )

    spread, _ = largest_spread(problem.g, tolerances(top), problem.variance)
    watched = np.argsort(-spread)[:WATCHED_POSES]
    if run(0.0, watched).p_low.min() < p_min:
        return None
    everywhere = np.arange(len(problem.q))
    high = top
    for _ in range(CERTIFY_ROUNDS):

        def meets(scale: float, poses: np.ndarray = watched) -> bool:
            return bool(run(scale, poses).p_low.min() >= p_min)

        scale = bisect(meets, 0.0, high, steps=SCALE_STEPS)
        prob = run(scale, everywhere)
        problem.count("certificates")
        if prob.p_low.min() >= p_min:
            t = tolerances(scale)
            worst = int(np.argmin(prob.p_low))
            n = len(problem.q)
            cert = Certificate(
                error=np.full(n, np.nan),
                bound=np.full(n, np.nan),
                exact=np.zeros(n, dtype=bool),
                worst=float(prob.p_low[worst]),
                pose=worst,
                proven=False,
                p_within=prob.p_within,
                p_low=prob.p_low,
                p_high=prob.p_high,
                samples=req.samples,
            )
            return Design(rule, -t, t, problem.cost(t), cert, scale if rule_scale else float("nan"))
        failing = np.flatnonzero(prob.p_low < p_min)
        watched = np.union1d(watched, failing[np.argsort(prob.p_low[failing])][:WATCHED_POSES])
        high = scale
    raise InvalidParameterError("--probability", p_min, "no certified scale found (report this case)")
