"""What an allocation returns: the certificate on the exact model, a design, the allocation."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from deltatol.analysis.allocation.problem import STATISTICAL, FreeParameter, Requirement
from deltatol.analysis.failures import SHOWN, failures_text
from deltatol.kinematics.robot import Robot
from deltatol.tolerance.spec import Tolerance, ToleranceSpec

#: why a pose given is left out of an allocation
NOT_SOLVED = "the nominal robot is not solved here (it does not assemble at these joints)"
#: a pose binds where its certified worst case is within this fraction of the requirement
BINDING = 0.01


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
            return self.p_low is not None and bool(self.p_low.min() >= requirement.probability)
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
        """(k,) the half-widths [m or rad]."""
        return np.asarray(0.5 * (self.upper - self.lower))

    @property
    def total_cost(self) -> float:
        """The sum of the parameters' costs (the cost model's unit)."""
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
        """The free parameters' names."""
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
