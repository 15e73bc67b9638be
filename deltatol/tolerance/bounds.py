"""One parameter's tolerance (:class:`Tolerance`), and the rules a specification obeys against a
model: known, geometric (not joint-range) parameters, no parameter with one whose default follows
it, bounds that are not absurd. Bounds are deviations from nominal [m or rad]."""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from deltatol._arguments import instance
from deltatol._choices import DISTRIBUTIONS
from deltatol.description.models import Description
from deltatol.errors import InvalidParameterError, ParameterConflictError, UnknownParameterError
from deltatol.units import is_number

#: a bound at least this fraction of a length's nominal value is refused as absurd
ABSURD_LENGTH_FRACTION = 0.1
#: an angular bound at least this large [rad] is refused as absurd (about 5.7 deg)
ABSURD_ANGLE = 0.1
#: a normal's or truncated normal's sigma over this many half-widths of its bounds is refused as a
#: typo (the bounds are usually +-3 sigma; a truncated normal that wide is the uniform distribution)
MAX_SIGMA_RATIO = 10.0


@dataclass(frozen=True)
class Tolerance:
    """One parameter's tolerance.

    Attributes:
        name: the parameter.
        lower, upper: deviation bounds from nominal [m or rad], ``lower <= upper``.
        distribution: ``uniform`` over the bounds, ``normal`` (mean at the bounds' centre,
            standard deviation ``sigma``, unbounded) or ``truncnormal`` (normal cut to the bounds).
        sigma: standard deviation [m or rad] for the normal distributions; default: a sixth
            of the width (the bounds are +-3 sigma).
    """

    name: str
    lower: float
    upper: float
    distribution: str = "uniform"
    sigma: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InvalidParameterError("name", self.name, "a tolerance names its parameter (a non-empty str)")
        for label, value in (("lower bound", self.lower), ("upper bound", self.upper), ("sigma", self.sigma)):
            if value is not None and not is_number(value):
                raise InvalidParameterError(
                    self.name, value, f"the {label} must be a number [m or rad], not a {type(value).__name__}"
                )
        for label, value in (("lower", self.lower), ("upper", self.upper)):
            if not math.isfinite(value):
                raise InvalidParameterError(self.name, value, f"the {label} bound must be finite")
        if self.lower > self.upper:
            raise InvalidParameterError(self.name, (self.lower, self.upper), "lower bound above upper bound")
        if self.distribution not in DISTRIBUTIONS:
            raise InvalidParameterError(
                self.name, self.distribution, f"unknown distribution; valid ones are {', '.join(DISTRIBUTIONS)}"
            )
        if self.sigma is not None and not (math.isfinite(self.sigma) and self.sigma > 0):
            raise InvalidParameterError(self.name, self.sigma, "sigma must be a positive number")
        if self.lower == self.upper and self.distribution == "truncnormal":
            raise InvalidParameterError(
                self.name,
                (self.lower, self.upper),
                "a truncated normal needs lower < upper: zero-width bounds leave it nothing to spread over "
                "(use uniform for a fixed deviation)",
            )
        if self.sigma is not None and self.upper > self.lower and self.sigma > MAX_SIGMA_RATIO * self.half_width:
            raise InvalidParameterError(
                self.name,
                self.sigma,
                f"sigma {self.sigma:g} is over {MAX_SIGMA_RATIO:g} times the half-width {self.half_width:g} of the "
                f"bounds [{self.lower:g}, {self.upper:g}] (SI: m or rad): a unit slip? (bounds of +-3 sigma: "
                f"sigma = {self.half_width / 3:g})",
            )
        if self.lower == self.upper and self.distribution == "normal" and self.sigma is None:
            raise InvalidParameterError(
                self.name,
                (self.lower, self.upper),
                "a normal distribution without sigma takes a sixth of the width, and these bounds have "
                "zero width: give a sigma, e.g. @normal(10um)",
            )

    @property
    def centre(self) -> float:
        return 0.5 * (self.lower + self.upper)

    @property
    def half_width(self) -> float:
        return 0.5 * (self.upper - self.lower)

    @property
    def std(self) -> float:
        return self.sigma if self.sigma is not None else (self.upper - self.lower) / 6.0


def check_description(description: object) -> None:
    """The model a spec is read or checked against: a ``Description`` (a model's name or path, or
    the Robot itself, would fail later with an AttributeError)."""
    instance(description, Description, "description", "robot.description gives one")


def expand_pattern(pattern: str, description: Description) -> list[str]:
    """The parameters a name or glob names (globs: geometric parameters only, declaration order)."""
    valid = list(description.defaults)
    if not any(c in pattern for c in "*?["):
        if pattern not in description.defaults:
            raise description.unknown(pattern)
        refuse_limit(pattern, description)
        return [pattern]
    matched = [p for p in valid if fnmatch.fnmatchcase(p, pattern)]
    geometric = [p for p in matched if description.role(p) != "limit"]
    if not geometric:
        if matched:
            raise InvalidParameterError(
                pattern,
                matched,
                f"the pattern matches only joint-range parameters ({', '.join(matched)}); they set joint "
                "limits, not manufactured dimensions, and cannot be toleranced",
            )
        raise UnknownParameterError(pattern, valid, description.name, pattern=True)
    return geometric


def refuse_limit(name: str, description: Description) -> None:
    if description.role(name) == "limit":
        raise InvalidParameterError(
            name,
            name,
            "a joint-range (limit) parameter sets a joint limit, not a manufactured dimension: it cannot be "
            f"toleranced; set it with load(..., {name}=VALUE) instead. Geometric parameters: "
            + ", ".join(k for k in description.defaults if description.role(k) != "limit"),
        )


def check_size(tol: Tolerance, kind: str, nominal: float) -> None:
    """A bound no manufacturing tolerance has (often a bare number meant in mm) is refused."""
    biggest = max(abs(tol.lower), abs(tol.upper))
    if kind == "length" and biggest >= ABSURD_LENGTH_FRACTION * nominal:
        raise InvalidParameterError(
            tol.name,
            biggest,
            f"a tolerance of {biggest * 1e3:g} mm on a {nominal * 1e3:g} mm length is not a "
            f"manufacturing tolerance (limit {ABSURD_LENGTH_FRACTION:.0%} of the length); "
            "bare numbers are metres: write units, e.g. 0.1mm",
        )
    if kind == "angle" and biggest >= ABSURD_ANGLE:
        raise InvalidParameterError(
            tol.name,
            biggest,
            f"an angular tolerance of {math.degrees(biggest):g} deg is not a "
            f"manufacturing tolerance (limit {math.degrees(ABSURD_ANGLE):.2f} deg); bare numbers are "
            "radians: write units, e.g. 0.01deg",
        )


def check_followers(names: Sequence[str], description: Description, sources: Mapping[str, str]) -> None:
    """No parameter together with one whose default follows it (directly or transitively)."""
    chosen = set(names)
    for name in names:
        for leader in description.leaders(name):
            if leader not in chosen:
                continue
            followers = description.followers(leader)
            where = ""
            if leader in sources and name in sources:
                a, b = sources[leader], sources[name]
                where = f" (from {a})" if a == b else f" (from {a} and {b})"
            raise ParameterConflictError(
                [leader, name],
                [sources.get(leader, leader), sources.get(name, name)],
                f"{leader!r} and {name!r} cannot both be toleranced{where}: {leader!r} only sets the default "
                f"of {', '.join(followers)}, and {name!r} follows it"
                + (
                    ""
                    if description.derived.get(name) == leader
                    else " through " + ", ".join(description.leaders(name)[: description.leaders(name).index(leader)])
                )
                + f"; a deviation of {name!r} would replace that of {leader!r} on that part while the spec "
                f"counts both (double counting). Tolerance either {leader!r} alone (one common-mode deviation "
                f"moving all its followers together) or its followers one by one, not both. Independent parameters "
                f"(no followers): {', '.join(_independent(description))}",
            )


def _independent(description: Description) -> list[str]:
    return [k for k in description.defaults if description.role(k) != "limit" and not description.followers(k)]
