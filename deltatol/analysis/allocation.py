"""Tolerance allocation: the cheapest tolerances whose tool error meets a requirement everywhere.

The inverse of the analysis: given free parameters, each with a range of achievable
tolerances ``[tightest, loosest]`` (half-widths, [m] or [rad]) and a cost ``c_i(t)``, and a
requirement on the tool point at every pose of a workspace, find the tolerances of least total
cost that meet it, and certify them on the exact model.

Requirements (``Requirement``):

- **worst case** (``kind="worst-case"``): at every pose the exact worst case of ``|error|``
  over the allocated box is at most ``limit``; symmetric tolerances ``+-t_i``;
- **along directions** (``directions``): the same on the components ``u . error`` (``+z``: a
  one-sided requirement, ``z``: both signs), where bounds may be asymmetric
  (``lower_i <= 0 <= upper_i``): a parameter whose error along ``u`` keeps one sign over the
  workspace can put its whole zone on the harmless side;
- **statistical** (``kind="statistical"``): at every pose ``P(|error| <= limit) >= probability``
  under each parameter's distribution (its shape fixed, its width the allocated one).

Cost (``CostModel``): the reciprocal-power family of the tolerance-cost literature,
``c(t) = a + b / (t / unit)^k`` with ``t`` the half-width in micrometres (lengths) or
microradians (angles); defaults ``a = 0, b = 1, k = 1`` (the reciprocal rule). Sources:
Sutherland & Roth (1975), "Mechanism design: accounting for manufacturing tolerances and costs
in function generating problems", ASME J. Eng. Ind. 97(1):283-286 (the reciprocal power law);
Chase, Greenwood, Loosli & Hauglund (1990), "Least cost tolerance allocation for mechanical
assemblies with automated process selection", Manufacturing Review 3(1):49-59 (the family
beside the exponential and reciprocal-square rules). Fit ``a, b, k`` to your shop's data.

Method (worst case; the tests check each step against an independent computation):

1. First order: the worst error at pose ``p`` over ``+-t`` is ``f_p(t) = max_s |G_p diag(t) s|
   = max_{|u|=1} sum_i t_i |u . g_pi|`` (the zonotope's support), convex and positively
   homogeneous in ``t``. Each direction ``u`` gives a linear cut ``sum_i t_i |u . g_pi| <= r'``
   that every feasible ``t`` satisfies. A cutting-plane loop (Kelley) solves the convex
   program ``min sum c_i(t_i)`` over the cuts (scipy SLSQP in ``log t``: a geometric program), evaluates
   ``f_p`` at every pose by a compiled fixed-point ascent (warm-started from the last round's
   directions), adds the cuts of the most violated poses, and stops when no pose exceeds the
   target ``r'``.
2. Certificate on the exact model: a proven upper bound of ``f_p`` at every pose (the support
   over a geodesic direction set of covering angle ``theta``, divided by ``cos theta``) plus
   the model's remainder rules out every pose that cannot hold the workspace's worst; the
   rest go through ``worst_case`` (the proven exact worst corner). The workspace maximum is
   exact: no pose left out can exceed it.
3. Tight: if the certified worst ``W`` is above the requirement, or more than
   ``TIGHTNESS`` below it, the first-order target becomes ``r' * r (1 - TIGHTNESS/4) / W``
   (the worst corners' directions are added as cuts) and steps 1-2 run again.

Statistical: the first-order covariance ``C_p(t) = sum_i v_i t_i^2 g_pi g_pi^T`` (``v_i`` the
variance of a unit-half-width deviation of that shape) must satisfy ``u^T C_p u <= (r /
chi_3(p))^2`` for every direction: cuts linear in ``t^2``, the same loop. Then a scale on the
allocated shape is bisected on Monte Carlo of the exact model (``statistics.probability``,
common random numbers) until the lowest 95 % Wilson bound over the workspace meets the
probability. Pure math, no I/O.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numba
import numpy as np
from scipy import optimize, stats

from deltatol.analysis.chunks import ChunkMap
from deltatol.analysis.error_model import ErrorModel
from deltatol.analysis.failures import SHOWN, failures_text
from deltatol.analysis.statistics import Probability, probability
from deltatol.analysis.worst_case import worst_case
from deltatol.arrays import as_rows
from deltatol.errors import AssemblyError, InvalidParameterError
from deltatol.kinematics.robot import Robot
from deltatol.tolerance.spec import Tolerance, ToleranceSpec

#: the certified worst case must lie in [requirement (1 - TIGHTNESS), requirement]
TIGHTNESS = 0.0005
#: most rounds of the exact-certificate correction
CERTIFY_ROUNDS = 8
#: most cutting-plane rounds per first-order solve, and cuts added per round
CUT_ROUNDS = 200
CUTS_PER_ROUND = 24
#: the solver starts from the cuts within this fraction of the most active one
ACTIVE_CUT = 0.9
#: a first-order value within this fraction of the target counts as meeting it
CUT_TOLERANCE = 1e-5
#: one-scale rules search their scale on the poses within this fraction of the first-order worst
RULE_POSES = 0.2
#: the remainder's envelope box is this many times the first box asked (see ``_remainders``)
ENVELOPE = 1.25
#: the octahedron's subdivision levels of the coarse and the fine direction sets of the bound
COARSE_LEVEL = 3
FINE_LEVEL = 6
#: cost units: the cost's ``t`` is in micrometres (lengths) and microradians (angles)
COST_UNIT = 1e-6
#: Monte Carlo: bisection steps on the scale, and the poses watched during the bisection
SCALE_STEPS = 24
WATCHED_POSES = 48

WORST_CASE = "worst-case"
STATISTICAL = "statistical"
KINDS = (WORST_CASE, STATISTICAL)
#: variance of a deviation of half-width 1 per distribution (normal: the bounds are +-3 sigma)
UNIT_VARIANCE = {"uniform": 1.0 / 3.0, "normal": 1.0 / 9.0}


@dataclass(frozen=True)
class CostModel:
    """``c(t) = a + b / (t / unit)^k``: the cost of a tolerance of half-width ``t`` [m or rad].

    Attributes:
        a: fixed cost (any currency or relative unit).
        b: cost scale.
        k: exponent (> 0).
        unit: what ``t`` is measured in [m or rad]: ``1e-6`` (micrometres, microradians).
    """

    a: float = 0.0
    b: float = 1.0
    k: float = 1.0
    unit: float = COST_UNIT

    def __post_init__(self) -> None:
        for label, value, positive in (("a", self.a, False), ("b", self.b, True), ("k", self.k, True)):
            if not (isinstance(value, (int, float)) and math.isfinite(value)) or isinstance(value, bool):
                raise InvalidParameterError(f"cost {label}", value, "a finite number")
            if positive and value <= 0:
                raise InvalidParameterError(f"cost {label}", value, "a positive number (c = a + b / t^k)")
        if not (math.isfinite(self.unit) and self.unit > 0):
            raise InvalidParameterError("cost unit", self.unit, "a positive length or angle [m or rad]")

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        """Cost of half-width(s) ``t`` [m or rad]."""
        return self.a + self.b * (np.asarray(t, dtype=float) / self.unit) ** (-self.k)


@dataclass(frozen=True)
class FreeParameter:
    """A parameter whose tolerance is to be allocated.

    Attributes:
        name: the parameter.
        tightest, loosest: the achievable half-widths [m or rad], ``0 < tightest <= loosest``
            (equal: the tolerance is fixed).
        cost: its cost model.
        distribution: ``uniform`` or ``normal`` (the statistical requirement; a normal's bounds
            are +-3 sigma).
    """

    name: str
    tightest: float
    loosest: float
    cost: CostModel = field(default_factory=CostModel)
    distribution: str = "uniform"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.tightest) and math.isfinite(self.loosest) and 0 < self.tightest <= self.loosest):
            raise InvalidParameterError(
                self.name, (self.tightest, self.loosest), "a range 0 < TIGHTEST <= LOOSEST of half-widths [m or rad]"
            )
        if self.distribution not in UNIT_VARIANCE:
            raise InvalidParameterError(
                self.name, self.distribution, f"allocation distributions are {', '.join(UNIT_VARIANCE)}"
            )


@dataclass(frozen=True)
class Requirement:
    """What the tool point must meet at every pose.

    Attributes:
        limit: the accuracy [m] (> 0).
        kind: ``worst-case`` or ``statistical``.
        probability: for ``statistical``, the least ``P(|error| <= limit)`` per pose.
        directions: (D, 3) unit vectors: the requirement is ``u . error <= limit`` for each
            (worst case only); None: ``|error| <= limit``.
        samples: Monte Carlo samples per pose of the statistical certificate.
        seed: their seed.
    """

    limit: float
    kind: str = WORST_CASE
    probability: float | None = None
    directions: np.ndarray | None = None
    samples: int = 4000
    seed: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.limit) and self.limit > 0):
            raise InvalidParameterError("requirement", self.limit, "a positive length [m]")
        if self.kind not in KINDS:
            raise InvalidParameterError("requirement kind", self.kind, f"one of {', '.join(KINDS)}")
        if self.kind == STATISTICAL:
            p = self.probability
            if p is None or not (0.0 < p < 1.0):
                raise InvalidParameterError("probability", p, "a probability strictly between 0 and 1 (0.9973)")
            if self.directions is not None:
                raise InvalidParameterError(
                    "directions", "given", "a statistical requirement is on |error|; directions are worst case only"
                )
            if self.samples < 100:
                raise InvalidParameterError("samples", self.samples, "at least 100 Monte Carlo samples per pose")
        if self.directions is not None:
            u = np.atleast_2d(np.asarray(self.directions, dtype=float))
            if u.shape[1] != 3 or not np.allclose(np.linalg.norm(u, axis=1), 1.0):
                raise InvalidParameterError("directions", u.tolist(), "unit vectors (D, 3)")
            object.__setattr__(self, "directions", u)

    @property
    def symmetric(self) -> bool:
        """True where the allocation is symmetric (``+-t``): every requirement on ``|error|``."""
        return self.directions is None


@dataclass(frozen=True)
class Certificate:
    """The allocated box checked on the exact model over the whole workspace.

    Attributes:
        error: (N,) the exact worst case per pose [m] (of ``|error|``, or the largest
            ``u . error``); NaN where the pose was ruled out by its bound.
        bound: (N,) a proven upper bound of the exact worst case per pose [m].
        exact: (N,) True where the exact worst case was computed.
        worst: the workspace's exact worst case [m].
        pose: the index of its pose.
        proven: True where every computed pose was proven and no pose left out can exceed
            ``worst``.
        p_within, p_low, p_high: (N,) Monte Carlo ``P(|error| <= limit)`` and its 95 % Wilson
            interval (statistical requirements; else None).
        samples: Monte Carlo samples per pose (0 without).
    """

    error: np.ndarray
    bound: np.ndarray
    exact: np.ndarray
    worst: float
    pose: int
    proven: bool
    p_within: np.ndarray | None = None
    p_low: np.ndarray | None = None
    p_high: np.ndarray | None = None
    samples: int = 0

    def meets(self, requirement: Requirement) -> bool:
        """True where the certificate shows the requirement met at every pose."""
        if requirement.kind == STATISTICAL:
            return self.p_low is not None and bool(self.p_low.min() >= requirement.probability)  # type: ignore[operator]
        return bool(np.nanmax(self.bound) <= requirement.limit)

    @property
    def lowest_probability(self) -> int:
        """Index of the pose with the lowest Wilson lower bound (statistical)."""
        return int(np.argmin(self.p_low)) if self.p_low is not None else self.pose


@dataclass(frozen=True)
class Design:
    """One set of tolerances and what it costs.

    Attributes:
        rule: ``allocated``, ``uniform`` or ``proportional``.
        lower, upper: (k,) deviation bounds [m or rad].
        cost: (k,) cost per parameter.
        certificate: the exact check over the workspace.
        scale: the rule's scale (uniform: the common tolerance [SI]; proportional: the ratio to
            the nominal value); NaN for the allocation.
    """

    rule: str
    lower: np.ndarray
    upper: np.ndarray
    cost: np.ndarray
    certificate: Certificate
    scale: float = float("nan")

    @property
    def half_width(self) -> np.ndarray:
        return 0.5 * (self.upper - self.lower)

    @property
    def total_cost(self) -> float:
        return float(self.cost.sum())

    def spec(self, names: Sequence[str], distributions: Sequence[str]) -> ToleranceSpec:
        """The design as a tolerance spec (for ``analyze``)."""
        return ToleranceSpec(
            tuple(
                Tolerance(n, float(lo), float(hi), d)
                for n, lo, hi, d in zip(names, self.lower, self.upper, distributions, strict=True)
            )
        )


@dataclass(frozen=True)
class Allocation:
    """What ``allocate`` found.

    Attributes:
        robot: the nominal robot.
        parameters: the free parameters.
        requirement: the requirement.
        q: (N, n) the workspace's poses [rad or m].
        points: (N, 3) their nominal tool points [m].
        design: the allocated tolerances with their certificate.
        comparison: the uniform and the proportional (serial paper's eq. 4) designs that meet
            the same requirement (each None where the rule cannot meet it within the ranges).
        status: (k,) per parameter: ``requirement`` (traded off against the requirement),
            ``loosest`` or ``tightest`` (held by its range).
        binding: indices of the poses within ``BINDING`` of the requirement (worst first).
        method: the error model and the solver's counts (rounds, cuts, certificate rounds).
        timings: seconds per stage.
        rows: (N,) the index of each pose among the poses given.
        failed_rows: (F,) the poses given where the nominal robot is not solved: left out of
            the allocation and its certificate (``failed_q`` their joints, ``failed_reasons`` why).
        inert: the free parameters that cannot move the tool (off the chain to the tool frame).
    """

    robot: Robot
    parameters: tuple[FreeParameter, ...]
    requirement: Requirement
    q: np.ndarray
    points: np.ndarray
    design: Design
    comparison: dict[str, Design | None]
    status: list[str]
    binding: np.ndarray
    method: dict[str, object]
    timings: dict[str, float]
    rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    failed_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    failed_q: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    failed_reasons: tuple[str, ...] = ()
    inert: tuple[str, ...] = ()

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.parameters]

    def failures(self, most: int = SHOWN) -> str:
        """One line on the poses given that were not solved (the first ``most`` named); "" if none."""
        return failures_text(self.robot, self.failed_rows, self.failed_q, self.failed_reasons, len(self.q), most)

    def saving(self, rule: str) -> float | None:
        """The allocation's saving against ``rule`` [% of that rule's total cost]."""
        other = self.comparison.get(rule)
        if other is None:
            return None
        return 100.0 * (1.0 - self.design.total_cost / other.total_cost)


#: why a pose given is left out of an allocation
NOT_SOLVED = "the nominal robot is not solved here (it does not assemble at these joints)"
#: a pose binds where its certified worst case is within this fraction of the requirement
BINDING = 0.01

Progress = Callable[[str], None]


# ----------------------------------------------------------------------------- entry point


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
        parameters: the free parameters with their ranges and costs.
        q: (N, n) actuated joint values [rad or m] inside the joint limits.
        requirement: what the tool point must meet.
        model: the error model of ``robot`` for the parameters (built when None).
        compare: also the uniform and proportional designs that meet the requirement.
        progress: called with a short message per stage.
        map_chunks: what runs the certificates' exact worst cases and Monte Carlo in chunks of
            poses (``deltatol.analysis.distributed``; default: this process). The result is the same.
    """
    from deltatol.analysis.engine import error_model, warn_inert

    parameters = tuple(parameters)
    if not parameters:
        raise InvalidParameterError("free parameters", (), "name at least one free parameter (--free PATTERN=LO:HI)")
    names = [p.name for p in parameters]
    if len(set(names)) != len(names):
        raise InvalidParameterError("free parameters", names, "a parameter is named twice")
    probe = ToleranceSpec(tuple(Tolerance(p.name, -p.loosest, p.loosest) for p in parameters))
    probe.check(robot.description, robot.parameters)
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
    g = np.ascontiguousarray(model.linear(given)[:, :3])
    points = model.tool_points(given)
    # the allocation holds where the nominal robot is solved; the other poses are reported
    solved = np.isfinite(g).all(axis=(1, 2)) & np.isfinite(points).all(axis=1)
    failed = np.flatnonzero(~solved)
    if not solved.any():
        raise AssemblyError(
            failed.tolist(),
            f"the nominal robot is solved at none of the {len(given):,} poses given: nothing to allocate over; "
            "give poses inside the workspace it assembles in",
        )
    rows = np.flatnonzero(solved)
    q = given[rows]
    if failed.size:
        g, points = np.ascontiguousarray(g[rows]), points[rows]
    timings["first order"] = time.perf_counter() - t0
    problem = _Problem(model, q, g, parameters, requirement, map_chunks)
    say("allocating")
    t0 = time.perf_counter()
    design = problem.allocate()
    timings["allocation"] = time.perf_counter() - t0
    comparison: dict[str, Design | None] = {}
    if compare:
        for rule in ("uniform", "proportional"):
            say(f"{rule} rule")
            t0 = time.perf_counter()
            comparison[rule] = problem.rule(rule, _rule_weights(rule, robot, parameters))
            timings[rule] = time.perf_counter() - t0
    lo, hi = problem.lo, problem.hi
    t = design.half_width
    status = [
        "loosest" if ti >= h * (1 - 1e-6) else "tightest" if ti <= lo_i * (1 + 1e-6) else "requirement"
        for ti, lo_i, h in zip(t, lo, hi, strict=True)
    ]
    cert = design.certificate
    if requirement.kind == STATISTICAL:
        p_low = np.asarray(cert.p_low, dtype=float)
        p_min = float(requirement.probability)  # type: ignore[arg-type]
        gap = p_low - p_min
        binding = np.flatnonzero(gap <= BINDING * (1 - p_min))
        binding = binding[np.argsort(gap[binding])]
    else:
        closeness = np.where(cert.exact, cert.error, -np.inf)
        binding = np.flatnonzero(closeness >= (1 - BINDING) * requirement.limit)
        binding = binding[np.argsort(-closeness[binding])]
    return Allocation(
        robot=robot,
        parameters=parameters,
        requirement=requirement,
        q=q,
        points=points,
        design=design,
        comparison=comparison,
        status=status,
        binding=binding,
        method={"error_model": method_name, **problem.counts},
        timings=timings,
        rows=rows,
        failed_rows=failed,
        failed_q=given[failed],
        failed_reasons=(NOT_SOLVED,) * len(failed),
        inert=tuple(inert),
    )


def _rule_weights(rule: str, robot: Robot, parameters: Sequence[FreeParameter]) -> np.ndarray:
    """The shape ``w`` of a one-scale rule ``t = clip(lambda w, tightest, loosest)``: uniform, the
    same number in SI for every parameter; proportional (eq. 4 of the serial paper,
    ``delta_j = delta_i d_j / d_i``), each parameter's nominal value's magnitude (a parameter at
    zero nominal sits at its tightest)."""
    if rule == "uniform":
        return np.ones(len(parameters))
    return np.array([abs(robot.parameters[p.name]) for p in parameters])


# ----------------------------------------------------------------------------- the problem


class _Problem:
    """One allocation problem: the model, the poses, the first-order errors and the ranges."""

    def __init__(
        self,
        model: ErrorModel,
        q: np.ndarray,
        g: np.ndarray,
        parameters: tuple[FreeParameter, ...],
        requirement: Requirement,
        map_chunks: ChunkMap | None = None,
    ) -> None:
        self.model = model
        self.map_chunks = map_chunks
        self.q = q
        self.g = g  # (N, 3, k)
        self.parameters = parameters
        self.requirement = requirement
        self.lo = np.array([p.tightest for p in parameters])
        self.hi = np.array([p.loosest for p in parameters])
        self.costs = [p.cost for p in parameters]
        self.variance = np.array([UNIT_VARIANCE[p.distribution] for p in parameters])
        self.coarse = _Directions.build(COARSE_LEVEL)
        self.fine = _Directions.build(FINE_LEVEL)
        self.counts: dict[str, object] = {"cut_rounds": 0, "cuts": 0, "certificates": 0}
        self._remainder: tuple[np.ndarray, np.ndarray] | None = None  # (envelope box, rho per pose)
        if requirement.directions is not None:
            # (N, D, k): the component of each first-order column along each direction
            self.along = np.einsum("dj,njk->ndk", requirement.directions, g)

    # ------------------------------------------------------------------ costs
    def cost(self, t: np.ndarray) -> np.ndarray:
        return np.array([c(ti) for c, ti in zip(self.costs, t, strict=True)], dtype=float)

    # ------------------------------------------------------------------ the allocation
    def allocate(self) -> Design:
        if self.requirement.kind == STATISTICAL:
            return self._allocate_statistical()
        if self.requirement.symmetric:
            return self._allocate_symmetric()
        return self._allocate_along()

    def _allocate_symmetric(self) -> Design:
        r = self.requirement.limit
        target = r
        cuts = _Cuts(len(self.lo))
        u = self.coarse.best(self.g, self.hi)[1]  # warm starts of the ascent
        t = self.hi.copy()
        cert = None
        for _ in range(CERTIFY_ROUNDS):
            t, u = self._first_order_symmetric(target, cuts, t, u)
            cert, corners = self._certify_norm(t)
            self.counts["certificates"] += 1  # type: ignore[operator]
            w = cert.worst
            for p, s in corners:  # the worst corners' first-order directions as cuts
                e = self.g[p] @ (s * t)
                norm = np.linalg.norm(e)
                if norm > 0:
                    cuts.add(np.abs((e / norm) @ self.g[p]))
            if w <= r and (w >= r * (1 - TIGHTNESS) or np.all(t >= self.hi * (1 - 1e-9))):
                break
            target *= r * (1 - TIGHTNESS / 4) / w
        assert cert is not None
        if not cert.meets(self.requirement):
            t, cert = self._shrink_until_met(t, cert)
        return Design("allocated", -t, t, self.cost(t), cert)

    def _first_order_symmetric(
        self, target: float, cuts: _Cuts, t: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Cutting planes until no pose's first-order worst case exceeds ``target``."""
        if len(cuts):  # the program's optimum for this target over the cuts found so far
            t = self._solve(cuts.matrix, target, power=1, start=t)
        for _ in range(CUT_ROUNDS):
            value, u = _ascent(self.g, t, u)
            over = np.flatnonzero(value > target * (1 + CUT_TOLERANCE))
            if not over.size:
                return t, u
            worst = over[np.argsort(-value[over])[:CUTS_PER_ROUND]]
            for p in worst:
                cuts.add(np.abs(u[p] @ self.g[p]))
            self.counts["cut_rounds"] += 1  # type: ignore[operator]
            self.counts["cuts"] = len(cuts)
            t = self._solve(cuts.matrix, target, power=1, start=t)
        raise InvalidParameterError(
            "allocation", CUT_ROUNDS, "the cutting-plane loop did not converge (report this robot and workspace)"
        )

    def _solve(self, cuts: np.ndarray, target: float, power: int, start: np.ndarray) -> np.ndarray:
        """``min sum c_i(t_i)`` subject to ``cuts @ t**power <= target**power`` within the ranges."""
        lo, hi = self.lo, self.hi
        scale = hi**power
        matrix = cuts * scale[None, :] / target**power  # in z = t**power / hi**power: matrix @ z <= 1
        lowest = (lo / hi) ** power
        if (matrix @ lowest).max() > 1 + 1e-9:
            worst = float((matrix @ lowest).max()) ** (1 / power) * target
            raise InvalidParameterError(
                "--require",
                f"{self.requirement.limit * 1e6:.4g} um",
                f"cannot be met within the ranges: with every free parameter at its tightest the first-order "
                f"{'worst case' if self.requirement.kind == WORST_CASE else 'error scale'} reaches "
                f"{worst * 1e6:.4g} um against a target of {target * 1e6:.4g} um; loosen the requirement, "
                "tighten the TIGHTEST bounds or free more parameters",
            )
        kappa = np.array([c.k for c in self.costs]) / power
        weight = np.array([c.b * (h / c.unit) ** (-c.k) for c, h in zip(self.costs, hi, strict=True)])
        weight = weight / weight.sum()

        def log_objective(y: np.ndarray) -> tuple[float, np.ndarray]:
            """The cost in ``y = log z`` (a geometric program's convex form)."""
            terms = weight * np.exp(-kappa * y)
            return float(terms.sum()), -kappa * terms

        z = np.clip((start / hi) ** power, lowest, 1.0)
        # SLSQP on the cuts that are near active at the start; a cut it left out and the result
        # violates joins, and the program is solved again (every cut holds at the end)
        use = (matrix @ z) >= ACTIVE_CUT * (matrix @ z).max()
        for _ in range(len(matrix)):
            part = matrix[use]
            z0 = z.copy()
            excess = (part @ z0).max()
            if excess > 1:
                z0 = np.maximum(z0 / excess, lowest)
            result = optimize.minimize(
                log_objective,
                np.log(z0),
                jac=True,
                method="SLSQP",
                bounds=list(zip(np.log(lowest), np.zeros_like(lowest), strict=True)),
                constraints=[{"type": "ineq", "fun": _log_cut, "jac": _log_cut_jacobian, "args": (part,)}],
                options={"maxiter": 500, "ftol": 1e-12},
            )
            iterations = int(self.counts.get("solver_iterations", 0)) + int(result.nit)  # type: ignore[call-overload]
            self.counts["solver_iterations"] = iterations
            z = np.clip(np.exp(result.x), lowest, 1.0)
            violated = (matrix @ z > 1 + 1e-9) & ~use
            if not violated.any():
                break
            use |= violated
        excess = (matrix @ z).max()
        if excess > 1:  # SLSQP's own feasibility tolerance: stay inside the cuts
            z = np.maximum(z / excess, lowest)
        return hi * z ** (1.0 / power)

    # ------------------------------------------------------------------ certificates
    def _remainders(self, centre: np.ndarray, half: np.ndarray) -> np.ndarray:
        """(N,) remainder bounds valid over the box ``centre +- half``: the model's bound over an
        envelope box that contains it (a bound over a larger box bounds every box inside it).
        The envelope is the union of the boxes asked so far, ``ENVELOPE`` times wider, and is
        recomputed only when a box leaves it."""
        reach = np.abs(centre) + half
        if self._remainder is not None and np.all(reach <= self._remainder[0]):
            return self._remainder[1]
        envelope = ENVELOPE * reach
        if self._remainder is not None:
            envelope = np.maximum(envelope, self._remainder[0])
        rho = np.asarray(self.model.remainder(self.q, np.zeros_like(envelope), envelope), dtype=float)
        self._remainder = (envelope, rho)
        self.counts["remainders"] = int(self.counts.get("remainders", 0)) + 1  # type: ignore[call-overload]
        return rho

    def _certify_norm(self, t: np.ndarray) -> tuple[Certificate, list[tuple[int, np.ndarray]]]:
        """The exact worst case of ``|error|`` over ``+-t`` over the workspace, and the worst
        corners found (pose, signs), largest first."""
        n = len(self.q)
        rho = self._remainders(np.zeros_like(t), t)
        support, start = self.coarse.best(self.g, t)
        low, _ = _ascent(self.g, t, start)  # first-order errors of real corners
        bound = support / self.coarse.cos_theta
        floor = float(np.max(low - rho))  # the exact worst case of the workspace is at least this
        maybe = np.flatnonzero(bound + rho >= floor)
        fine = self.fine.bound(self.g[maybe], t)
        bound[maybe] = np.minimum(bound[maybe], fine)
        candidates = np.flatnonzero(bound + rho >= floor)
        found = worst_case(self.model, self.q[candidates], -t, t, g=self.g[candidates], map_chunks=self.map_chunks)
        error = np.full(n, np.nan)
        upper = bound + rho
        exact = np.zeros(n, dtype=bool)
        error[candidates] = found.error
        upper[candidates] = np.where(np.isfinite(found.upper_bound), found.upper_bound, upper[candidates])
        exact[candidates] = True
        if not np.isfinite(found.error).any():
            raise AssemblyError(
                candidates.tolist(),
                "no corner of the tolerance box assembles at the poses that could hold the worst case "
                f"(half-widths {', '.join(f'{x:.4g}' for x in t)} [m or rad]): tighten the LOOSEST bounds",
            )
        best = int(candidates[np.nanargmax(found.error)])
        worst = float(error[best])
        proven = bool(found.proven.all() and np.nanmax(np.where(exact, -np.inf, upper)) <= worst)
        order = np.argsort(-np.nan_to_num(found.error, nan=-np.inf))[:CUTS_PER_ROUND]
        corners = [(int(candidates[i]), found.signs[i]) for i in order]
        return Certificate(error, upper, exact, worst, best, proven), corners

    def _shrink_until_met(self, t: np.ndarray, cert: Certificate) -> tuple[np.ndarray, Certificate]:
        """Scale the tolerances down until the exact certificate meets the requirement."""
        r = self.requirement.limit
        for _ in range(CERTIFY_ROUNDS):
            top = float(np.nanmax(cert.bound))
            t = np.maximum(t * r * (1 - TIGHTNESS / 4) / top, self.lo)
            cert = self._certify_norm(t)[0] if self.requirement.symmetric else self._certify_along(-t, t)
            self.counts["certificates"] += 1  # type: ignore[operator]
            if cert.meets(self.requirement):
                return t, cert
        raise InvalidParameterError(
            "--require", f"{r * 1e6:.4g} um", f"no certified allocation found (worst {cert.worst * 1e6:.4g} um)"
        )

    # ------------------------------------------------------------------ one-scale rules
    def rule(self, rule: str, weights: np.ndarray) -> Design | None:
        """The design ``t = clip(lambda w, tightest, loosest)`` with the largest certified
        ``lambda`` meeting the requirement (None where even ``lambda = 0`` fails)."""
        r = self.requirement.limit
        positive = weights > 0

        def tolerances(scale: float) -> np.ndarray:
            return np.clip(scale * weights, self.lo, self.hi)

        if self.requirement.kind == STATISTICAL:
            return self._rule_statistical(rule, tolerances, weights)
        top = float(np.max(self.hi[positive] / weights[positive])) if positive.any() else 0.0
        # the search for the scale runs on the poses near the workspace's first-order worst at
        # the unclipped rule's scale (the certificate is over every pose; its worst joins them)
        poses = np.arange(len(self.q))
        start = np.zeros((len(self.q), 3))
        if self.requirement.symmetric:
            start = self.coarse.best(self.g, self.hi)[1]
            reference = tolerances(r / max(float(first_order_worst(self.g, weights).max()), 1e-300))
            value = _ascent(self.g, reference, start)[0]
            poses = np.flatnonzero(value >= (1 - RULE_POSES) * value.max())

        def first_order(scale: float) -> float:
            t = tolerances(scale)
            if self.requirement.symmetric:
                return float(_ascent(self.g[poses], t, start[poses])[0].max())
            return float(_linear_along(self.along, -t, t).max())

        if first_order(0.0) > r:
            return None
        target = r
        scale = top
        cert = None
        for _ in range(CERTIFY_ROUNDS):
            scale = _largest_scale(first_order, target, top)
            t = tolerances(scale)
            cert = self._certify_norm(t)[0] if self.requirement.symmetric else self._certify_along(-t, t)
            self.counts["certificates"] += 1  # type: ignore[operator]
            if cert.worst <= r and (cert.worst >= r * (1 - TIGHTNESS) or scale >= top):
                break
            target *= r * (1 - TIGHTNESS / 4) / cert.worst
            poses = np.union1d(poses, [cert.pose])
        assert cert is not None
        t = tolerances(scale)
        if not cert.meets(self.requirement):
            return None
        return Design(rule, -t, t, self.cost(t), cert, scale)

    # ------------------------------------------------------------------ along directions
    def _allocate_along(self) -> Design:
        """Asymmetric bounds ``[-L, H]`` (``L, H >= 0``) for ``u . error <= limit`` along each
        direction: variables the half-width ``w = (L + H) / 2`` and the offset ``c = (H - L) / 2``,
        ``|c| <= w``; at a pose the first-order worst is ``sum_i a_i c_i + |a_i| w_i`` (linear)."""
        r = self.requirement.limit
        target = r
        k = len(self.lo)
        rows: list[np.ndarray] = []
        w, c = self.hi.copy(), np.zeros(k)
        cert = None
        for _ in range(CERTIFY_ROUNDS):
            if rows:
                w, c = self._solve_offsets(np.array(rows), target, w, c)
            for _ in range(CUT_ROUNDS):
                value = _linear_along(self.along, c - w, c + w)  # (N, D)
                over = np.argwhere(value > target * (1 + CUT_TOLERANCE))
                if not len(over):
                    break
                order = np.argsort(-value[over[:, 0], over[:, 1]])[:CUTS_PER_ROUND]
                for p, d in over[order]:
                    a = self.along[p, d]
                    rows.append(np.concatenate([np.abs(a), a]))
                self.counts["cut_rounds"] += 1  # type: ignore[operator]
                self.counts["cuts"] = len(rows)
                w, c = self._solve_offsets(np.array(rows), target, w, c)
            else:
                raise InvalidParameterError("allocation", CUT_ROUNDS, "the cutting-plane loop did not converge")
            cert = self._certify_along(c - w, c + w)
            self.counts["certificates"] += 1  # type: ignore[operator]
            if cert.worst <= r and (cert.worst >= r * (1 - TIGHTNESS) or np.all(w >= self.hi * (1 - 1e-9))):
                break
            target *= r * (1 - TIGHTNESS / 4) / cert.worst
        assert cert is not None
        if not cert.meets(self.requirement):
            raise InvalidParameterError(
                "--require", f"{r * 1e6:.4g} um", f"no certified allocation found (worst {cert.worst * 1e6:.4g} um)"
            )
        return Design("allocated", c - w, c + w, self.cost(w), cert)

    def _solve_offsets(
        self, rows: np.ndarray, target: float, w0: np.ndarray, c0: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``min sum c_i(w_i)`` subject to ``rows @ [w, c] <= target``, ``tightest <= w <= loosest``,
        ``|c| <= w``."""
        k = len(self.lo)
        hi = self.hi
        lowest = self.lo / hi
        matrix = rows * np.concatenate([hi, hi])[None, :] / target  # variables x = [w, c] / hi
        if (matrix[:, :k] @ lowest - np.abs(matrix[:, k:]) @ lowest).max() > 1 + 1e-9:
            raise InvalidParameterError(
                "--require",
                f"{self.requirement.limit * 1e6:.4g} um",
                "cannot be met within the ranges even with every free parameter at its tightest and its zone "
                "on the harmless side; loosen the requirement or tighten the TIGHTEST bounds",
            )
        box = np.zeros((2 * k, 2 * k))  # c - w <= 0 and -c - w <= 0
        box[:k, :k] = box[k:, :k] = -np.eye(k)
        box[:k, k:] = np.eye(k)
        box[k:, k:] = -np.eye(k)
        kappa = np.array([cm.k for cm in self.costs])
        weight = np.array([cm.b * (h / cm.unit) ** (-cm.k) for cm, h in zip(self.costs, hi, strict=True)])
        weight = weight / weight.sum()

        def objective(x: np.ndarray) -> tuple[float, np.ndarray]:
            z = np.maximum(x[:k], 1e-300)
            terms = weight * z ** (-kappa)
            return float(terms.sum()), np.concatenate([-kappa * terms / z, np.zeros(k)])

        x0 = np.concatenate([np.clip(w0 / hi, lowest, 1.0), c0 / hi])
        result = optimize.minimize(
            objective,
            x0,
            jac=True,
            method="SLSQP",
            bounds=[*zip(lowest, np.ones(k), strict=True), *([(-1.0, 1.0)] * k)],
            constraints=[
                {"type": "ineq", "fun": lambda x: 1.0 - matrix @ x, "jac": lambda x: -matrix},
                {"type": "ineq", "fun": lambda x: -box @ x, "jac": lambda x: -box},
            ],
            options={"maxiter": 500, "ftol": 1e-12},
        )
        x = result.x
        w = np.clip(x[:k], lowest, 1.0)
        c = np.clip(x[k:], -w, w)
        # stay inside the cuts: shrink the zones toward the harmless side until feasible
        excess = (matrix @ np.concatenate([w, c])).max()
        if excess > 1:
            scale = 1.0 / excess
            w, c = np.maximum(w * scale, lowest), c * scale
            c = np.clip(c, -w, w)
        return w * hi, c * hi

    def _certify_along(self, lower: np.ndarray, upper: np.ndarray) -> Certificate:
        """The exact worst case of ``max_u u . error`` over the box, over the workspace: per
        pose, every corner whose first-order value is within twice the remainder of the
        first-order maximum is solved exactly (the worst corner is among them)."""
        n = len(self.q)
        centre, half = 0.5 * (lower + upper), 0.5 * (upper - lower)
        rho = self._remainders(centre, half)
        linear = _linear_along(self.along, lower, upper)  # (N, D)
        floor = float(np.max(linear - rho[:, None]))
        error = np.full(n, np.nan)
        upper_bound = linear.max(axis=1) + rho
        exact = np.zeros(n, dtype=bool)
        proven = True
        poses, dirs = np.nonzero(linear + rho[:, None] >= floor)
        for p in np.unique(poses):
            best = -np.inf
            for d in dirs[poses == p]:
                a = self.along[p, d]
                signs, complete = _near_corners(a * half, 2 * rho[p])
                deviations = centre + signs * half
                err, ok = self.model.exact(self.q[p : p + 1], deviations[None])
                values = err[0, :, :3] @ self.requirement.directions[d]  # type: ignore[index]
                proven &= bool(complete and ok.all())
                best = max(best, float(np.max(np.where(ok[0], values, -np.inf))))
            error[p] = best
            exact[p] = True
            upper_bound[p] = best if proven else upper_bound[p]
        if not np.isfinite(error).any():
            raise AssemblyError(
                np.flatnonzero(exact).tolist(),
                "no corner of the tolerance box assembles at the poses that could hold the worst case: "
                "tighten the LOOSEST bounds",
            )
        top = int(np.nanargmax(error))
        worst = float(error[top])
        proven &= bool(np.max(np.where(exact, -np.inf, upper_bound)) <= worst)
        return Certificate(error, upper_bound, exact, worst, top, proven)

    # ------------------------------------------------------------------ statistical
    def _allocate_statistical(self) -> Design:
        req = self.requirement
        chi = math.sqrt(stats.chi2.ppf(req.probability, 3))
        target = req.limit / chi
        cuts = _Cuts(len(self.lo))
        t = self.hi.copy()
        for _ in range(CUT_ROUNDS):
            value, u = _largest_spread(self.g, t, self.variance)
            over = np.flatnonzero(value > target * (1 + CUT_TOLERANCE))
            if not over.size:
                break
            for p in over[np.argsort(-value[over])[:CUTS_PER_ROUND]]:
                cuts.add(self.variance * (u[p] @ self.g[p]) ** 2)
            self.counts["cut_rounds"] += 1  # type: ignore[operator]
            self.counts["cuts"] = len(cuts)
            t = self._solve(cuts.matrix, target, power=2, start=t)
        else:
            raise InvalidParameterError("allocation", CUT_ROUNDS, "the cutting-plane loop did not converge")
        top = float(np.max(self.hi / t))
        design = self._scaled_statistical("allocated", lambda s: np.clip(s * t, self.lo, self.hi), top)
        if design is None:
            raise InvalidParameterError(
                "--probability",
                req.probability,
                "cannot be met within the ranges: with every free parameter at its tightest, Monte Carlo "
                "on the exact model stays below it at some pose; loosen the requirement or tighten TIGHTEST",
            )
        return design

    def _rule_statistical(
        self, rule: str, tolerances: Callable[[float], np.ndarray], weights: np.ndarray
    ) -> Design | None:
        positive = weights > 0
        top = float(np.max(self.hi[positive] / weights[positive])) if positive.any() else 0.0
        return self._scaled_statistical(rule, tolerances, top, rule_scale=True)

    def _scaled_statistical(
        self, rule: str, tolerances: Callable[[float], np.ndarray], top: float, rule_scale: bool = False
    ) -> Design | None:
        """The largest scale ``s`` in ``[0, top]`` whose tolerances ``tolerances(s)`` meet the
        probability at every pose by Monte Carlo on the exact model (its 95 % Wilson lower bound;
        the same samples at every scale). The bisection watches the poses of largest spread and
        every pose that failed a whole-workspace check; None where even ``s = 0`` fails."""
        req = self.requirement
        p_min = float(req.probability)  # type: ignore[arg-type]

        def run(scale: float, poses: np.ndarray) -> Probability:
            t = tolerances(scale)
            spec = ToleranceSpec(
                tuple(
                    Tolerance(p.name, -ti, ti, p.distribution, ti / 3.0 if p.distribution == "normal" else None)
                    for p, ti in zip(self.parameters, t, strict=True)
                )
            )
            return probability(
                self.model, self.q[poses], spec, req.limit, req.samples, req.seed, map_chunks=self.map_chunks
            )

        spread, _ = _largest_spread(self.g, tolerances(top), self.variance)
        watched = np.argsort(-spread)[:WATCHED_POSES]
        if run(0.0, watched).p_low.min() < p_min:
            return None
        everywhere = np.arange(len(self.q))
        high = top
        for _ in range(CERTIFY_ROUNDS):

            def meets(scale: float, poses: np.ndarray = watched) -> bool:
                return bool(run(scale, poses).p_low.min() >= p_min)

            scale = _bisect(meets, 0.0, high, steps=SCALE_STEPS)
            prob = run(scale, everywhere)
            self.counts["certificates"] += 1  # type: ignore[operator]
            if prob.p_low.min() >= p_min:
                t = tolerances(scale)
                worst = int(np.argmin(prob.p_low))
                n = len(self.q)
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
                return Design(rule, -t, t, self.cost(t), cert, scale if rule_scale else float("nan"))
            failing = np.flatnonzero(prob.p_low < p_min)
            watched = np.union1d(watched, failing[np.argsort(prob.p_low[failing])][:WATCHED_POSES])
            high = scale
        raise InvalidParameterError("--probability", p_min, "no certified scale found (report this case)")


# ----------------------------------------------------------------------------- pieces


class _Cuts:
    """Linear cuts ``a @ t <= target`` (rows), without duplicates."""

    def __init__(self, k: int) -> None:
        self.rows: list[np.ndarray] = []
        self._seen: set[bytes] = set()
        self.k = k

    def add(self, row: np.ndarray) -> None:
        key = np.round(row / max(float(np.abs(row).max()), 1e-300), 12).tobytes()
        if key not in self._seen:
            self._seen.add(key)
            self.rows.append(np.asarray(row, dtype=float))

    def __len__(self) -> int:
        return len(self.rows)

    @property
    def matrix(self) -> np.ndarray:
        return np.array(self.rows).reshape(-1, self.k)


def _bisect(ok: Callable[[float], bool], low: float, high: float, steps: int = 60) -> float:
    """The largest ``s`` in ``[low, high]`` with ``ok(s)`` (``ok`` monotone, true at ``low``), to
    ``steps`` halvings."""
    if ok(high):
        return high
    for _ in range(steps):
        mid = 0.5 * (low + high)
        if ok(mid):
            low = mid
        else:
            high = mid
        if high - low <= 1e-9 * high:
            break
    return low


def _log_cut(y: np.ndarray, cuts: np.ndarray) -> np.ndarray:
    """``-log(cuts @ exp(y)) >= 0``: the cuts ``cuts @ z <= 1`` in log variables (convex)."""
    return -np.log(cuts @ np.exp(y))


def _log_cut_jacobian(y: np.ndarray, cuts: np.ndarray) -> np.ndarray:
    z = np.exp(y)
    return -(cuts * z[None, :]) / (cuts @ z)[:, None]


def _largest_scale(value: Callable[[float], float], target: float, top: float) -> float:
    """The largest ``s`` in ``[0, top]`` with ``value(s) <= target`` (``value`` nondecreasing,
    within ``target`` at 0): Brent's root of ``value - target``, stepped back onto the feasible side."""
    if value(top) <= target:
        return top
    root = optimize.brentq(lambda s: value(s) - target, 0.0, top, xtol=1e-12 * top, rtol=1e-10)
    while root > 0 and value(root) > target:
        root *= 1 - 1e-9
    return root


def _linear_along(along: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(N, D) the first-order maximum of ``u . error`` over the box ``[lower, upper]``."""
    return np.maximum(along * lower, along * upper).sum(axis=2)


def _largest_spread(g: np.ndarray, t: np.ndarray, variance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N,) the first-order standard deviation along the covariance's major axis [m], and (N, 3) the axis."""
    cov = np.einsum("njk,k,nlk->njl", g, variance * t**2, g)
    values, vectors = np.linalg.eigh(cov)
    return np.sqrt(np.maximum(values[:, -1], 0.0)), vectors[:, :, -1]


def _near_corners(scaled: np.ndarray, margin: float, limit: int = 4096) -> tuple[np.ndarray, bool]:
    """Corners ``s`` of a linear functional ``sum_i scaled_i s_i`` within ``margin`` of its
    maximum (``s* = sign(scaled)``): the flips whose swings ``2 |scaled_i|`` add up to at most
    ``margin``. Returns (C, k) signs, the best first, and whether every such corner is listed."""
    best = np.where(scaled >= 0, 1.0, -1.0)
    swing = 2 * np.abs(scaled)
    order = [int(i) for i in np.argsort(swing) if swing[i] <= margin]
    found = [best]
    complete = True
    stack: list[tuple[int, float, tuple[int, ...]]] = [(0, 0.0, ())]
    while stack:
        start, used, flipped = stack.pop()
        for j in range(start, len(order)):
            i = order[j]
            total = used + swing[i]
            if total > margin:
                break  # sorted: the later ones swing more
            s = best.copy()
            s[list((*flipped, i))] *= -1
            found.append(s)
            if len(found) >= limit:
                return np.array(found), False
            stack.append((j + 1, total, (*flipped, i)))
    return np.array(found), complete


@dataclass(frozen=True)
class _Directions:
    """Unit directions of a subdivided octahedron, one of each antipodal pair, and the angle
    ``theta`` within which every direction of the sphere has one of them (or its opposite)."""

    u: np.ndarray  # (D, 3)
    cos_theta: float

    @classmethod
    def build(cls, level: int) -> _Directions:
        key = level
        if key in _DIRECTIONS:
            return _DIRECTIONS[key]
        corners = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)
        faces = [
            (corners[a], corners[b], corners[c])
            for a, b, c in itertools.product((0, 1), (2, 3), (4, 5))  # the 8 octants
        ]
        for _ in range(level):
            finer = []
            for a, b, c in faces:
                ab, bc, ca = (_unit(a + b), _unit(b + c), _unit(c + a))
                finer += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]
            faces = finer
        tri = np.array(faces)  # (F, 3 vertices, 3)
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normal /= np.linalg.norm(normal, axis=1)[:, None]
        normal *= np.sign(np.einsum("fj,fj->f", normal, tri.sum(axis=1)))[:, None]
        # the circumcentre's angle to the vertices bounds the distance from any point of the face
        cos_theta = float(np.einsum("fj,fvj->fv", normal, tri).min())
        points = np.unique(np.round(tri.reshape(-1, 3), 12), axis=0)
        points /= np.linalg.norm(points, axis=1)[:, None]
        keep = (points[:, 2] > 1e-12) | (
            (np.abs(points[:, 2]) <= 1e-12)
            & ((points[:, 1] > 1e-12) | ((np.abs(points[:, 1]) <= 1e-12) & (points[:, 0] > 0)))
        )
        # rounding of the vertex coordinates: a safety margin on the covering angle
        made = cls(np.ascontiguousarray(points[keep]), cos_theta * (1 - 1e-9) - 1e-12)
        _DIRECTIONS[key] = made
        return made

    def bound(self, g: np.ndarray, t: np.ndarray) -> np.ndarray:
        """(N,) proven upper bound of the first-order worst case ``max_s |G diag(t) s|`` [m]."""
        return _support_max(np.ascontiguousarray(g), np.ascontiguousarray(t), self.u)[0] / self.cos_theta

    def best(self, g: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N,) the largest support over the directions (a lower bound), and (N, 3) its direction."""
        value, index = _support_max(np.ascontiguousarray(g), np.ascontiguousarray(t), self.u)
        return value, self.u[index]


_DIRECTIONS: dict[int, _Directions] = {}


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


@numba.njit(parallel=True, cache=True)
def _support_max(g: np.ndarray, t: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
    """Per pose, ``max_j sum_i t_i |u_j . g_i|`` and its ``j`` (compiled, parallel over poses)."""
    n, _, k = g.shape
    d = u.shape[0]
    value = np.zeros(n)
    index = np.zeros(n, dtype=np.int64)
    for p in numba.prange(n):
        gx = g[p, 0] * t
        gy = g[p, 1] * t
        gz = g[p, 2] * t
        best = -1.0
        arg = 0
        for j in range(d):
            ux, uy, uz = u[j, 0], u[j, 1], u[j, 2]
            h = 0.0
            for i in range(k):
                h += abs(ux * gx[i] + uy * gy[i] + uz * gz[i])
            if h > best:
                best = h
                arg = j
        value[p] = best
        index[p] = arg
    return value, index


@numba.njit(parallel=True, cache=True)
def _ascent_kernel(
    g: np.ndarray, t: np.ndarray, u0: np.ndarray, iterations: int
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
    """Per pose, the fixed-point ascent ``s = sign(Z^T u), u = Z s / |Z s|`` from ``u0``: the
    first-order error of a real corner (a lower bound of the worst) and its direction."""
    n, _, k = g.shape
    value = np.zeros(n)
    direction = np.zeros((n, 3))
    for p in numba.prange(n):
        ux, uy, uz = u0[p, 0], u0[p, 1], u0[p, 2]
        best = -1.0
        for _ in range(iterations):
            ex = 0.0
            ey = 0.0
            ez = 0.0
            for i in range(k):
                zx, zy, zz = g[p, 0, i] * t[i], g[p, 1, i] * t[i], g[p, 2, i] * t[i]
                if ux * zx + uy * zy + uz * zz >= 0.0:
                    ex += zx
                    ey += zy
                    ez += zz
                else:
                    ex -= zx
                    ey -= zy
                    ez -= zz
            norm = np.sqrt(ex * ex + ey * ey + ez * ez)
            if norm <= best * (1.0 + 1e-15):
                break
            best = norm
            if norm > 0.0:
                ux, uy, uz = ex / norm, ey / norm, ez / norm
        value[p] = max(best, 0.0)
        direction[p, 0], direction[p, 1], direction[p, 2] = ux, uy, uz
    return value, direction


def _ascent(g: np.ndarray, t: np.ndarray, u0: np.ndarray, iterations: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """(N,) first-order error of the corner the ascent reaches from ``u0`` (N, 3) [m], and (N, 3)
    its direction (the next round's warm start)."""
    g, t, u0 = np.ascontiguousarray(g), np.ascontiguousarray(t, dtype=float), np.ascontiguousarray(u0)
    return _ascent_kernel(g, t, u0, iterations)


def first_order_worst(g: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N,) the first-order worst case ``max_s |G diag(t) s|`` [m] of first-order errors ``g``
    (N, 3, k) over ``+-t`` (the ascent from the best of a coarse direction set: a lower bound,
    the worst itself at most poses; the certificate never relies on it)."""
    coarse = _Directions.build(COARSE_LEVEL)
    return _ascent(g, t, coarse.best(g, t)[1])[0]


def first_order_bound(g: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N,) a proven upper bound of the first-order worst case over ``+-t`` [m]."""
    return _Directions.build(FINE_LEVEL).bound(g, t)
