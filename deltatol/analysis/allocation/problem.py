"""An allocation problem: the cost model, the free parameters, the requirement, and the settings
and state (poses, first-order errors, ranges, remainder envelope) the solvers share.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from deltatol.analysis.chunks import ChunkMap
from deltatol.analysis.corners.support import Directions
from deltatol.analysis.error_model import ErrorModel
from deltatol.errors import InvalidParameterError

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
#: the remainder's envelope box is this many times the first box asked (see ``Problem.remainders``)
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
        return np.asarray(self.a + self.b * (np.asarray(t, dtype=float) / self.unit) ** (-self.k))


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


class Problem:
    """One allocation problem: the model, the poses, the first-order errors and the ranges.

    Attributes:
        model: the error model of the free parameters.
        q: (N, n) the poses [rad or m]; g: (N, 3, k) their first-order errors [m per unit].
        lo, hi: (k,) the tightest and loosest half-widths [m or rad].
        variance: (k,) variance of a unit-half-width deviation of each distribution.
        coarse, fine: the direction sets of the first-order bounds.
        counts: the solver's counts (rounds, cuts, certificates, ...), reported.
        along: (N, D, k) the first-order columns along each direction (requirements along
            directions only).
    """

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
        self.coarse = Directions.build(COARSE_LEVEL)
        self.fine = Directions.build(FINE_LEVEL)
        self.counts: dict[str, int] = {"cut_rounds": 0, "cuts": 0, "certificates": 0}
        # the remainder bound's envelope box and its rho per pose (see ``remainders``)
        self.envelope: tuple[np.ndarray, np.ndarray] | None = None
        if requirement.directions is not None:
            # (N, D, k): the component of each first-order column along each direction
            self.along = np.einsum("dj,njk->ndk", requirement.directions, g)

    def count(self, name: str, added: int = 1) -> None:
        """Add ``added`` to the solver's count ``name``."""
        self.counts[name] = self.counts.get(name, 0) + added

    def cost(self, t: np.ndarray) -> np.ndarray:
        """(k,) the cost of each parameter at half-widths ``t`` [m or rad]."""
        return np.array([c(ti) for c, ti in zip(self.costs, t, strict=True)], dtype=float)

    def remainders(self, centre: np.ndarray, half: np.ndarray) -> np.ndarray:
        """(N,) remainder bounds [m] valid over the box ``centre +- half``: the model's bound over an
        envelope box that contains it (a bound over a larger box bounds every box inside it).
        The envelope is the union of the boxes asked so far, ``ENVELOPE`` times wider, and is
        recomputed only when a box leaves it."""
        reach = np.abs(centre) + half
        if self.envelope is not None and np.all(reach <= self.envelope[0]):
            return self.envelope[1]
        envelope = ENVELOPE * reach
        if self.envelope is not None:
            envelope = np.maximum(envelope, self.envelope[0])
        rho = np.asarray(self.model.remainder(self.q, np.zeros_like(envelope), envelope), dtype=float)
        self.envelope = (envelope, rho)
        self.count("remainders")
        return rho
