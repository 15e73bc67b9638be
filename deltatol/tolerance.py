"""Tolerance specifications: which parameters deviate, within which bounds, how distributed.

Bounds are deviations from the nominal value in SI units ([m] for lengths and offsets,
[rad] for angles): the as-built value lies in ``[nominal + lower, nominal + upper]``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .description import Description
from .errors import InvalidParameterError, UnknownParameterError
from .units import is_number
from .units import parse_quantity as parse_quantity  # re-exported: the one unit layer is deltatol.units

DISTRIBUTIONS = ("uniform", "normal", "truncnormal")
#: a bound at least this fraction of a length's nominal value is refused as absurd
ABSURD_LENGTH_FRACTION = 0.1
#: an angular bound at least this large [rad] is refused as absurd (about 5.7 deg)
ABSURD_ANGLE = 0.1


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

    @property
    def centre(self) -> float:
        return 0.5 * (self.lower + self.upper)

    @property
    def half_width(self) -> float:
        return 0.5 * (self.upper - self.lower)

    @property
    def std(self) -> float:
        return self.sigma if self.sigma is not None else (self.upper - self.lower) / 6.0


@dataclass(frozen=True)
class ToleranceSpec:
    """Tolerances of several parameters of one model."""

    tolerances: tuple[Tolerance, ...]

    def __post_init__(self) -> None:
        names = [t.name for t in self.tolerances]
        if not names:
            raise InvalidParameterError("tolerances", (), "name at least one parameter")
        if len(set(names)) != len(names):
            raise InvalidParameterError("tolerances", names, "a parameter is named twice")

    @property
    def names(self) -> list[str]:
        return [t.name for t in self.tolerances]

    @property
    def lower(self) -> np.ndarray:
        return np.array([t.lower for t in self.tolerances])

    @property
    def upper(self) -> np.ndarray:
        return np.array([t.upper for t in self.tolerances])

    @property
    def centre(self) -> np.ndarray:
        return np.array([t.centre for t in self.tolerances])

    @property
    def half_width(self) -> np.ndarray:
        return np.array([t.half_width for t in self.tolerances])

    def __len__(self) -> int:
        return len(self.tolerances)

    def check(self, description: Description, nominal: Mapping[str, float]) -> ToleranceSpec:
        """Validate against a model: known parameters, bounds that are not absurd. Returns self."""
        valid = list(description.defaults)
        for tol in self.tolerances:
            if tol.name not in valid:
                raise UnknownParameterError(tol.name, valid, description.name)
            kind = description.kind(tol.name)
            biggest = max(abs(tol.lower), abs(tol.upper))
            if kind == "length" and biggest >= ABSURD_LENGTH_FRACTION * nominal[tol.name]:
                raise InvalidParameterError(
                    tol.name,
                    biggest,
                    f"a tolerance of {biggest * 1e3:g} mm on a {nominal[tol.name] * 1e3:g} mm length is not a "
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
        return self

    @classmethod
    def symmetric(cls, values: Mapping[str, float], distribution: str = "uniform") -> ToleranceSpec:
        """+-value on each named parameter [m or rad]."""
        tols = []
        for name, value in values.items():
            if not is_number(value):
                raise InvalidParameterError(
                    name, value, f"a symmetric tolerance must be a number [m or rad], not a {type(value).__name__}"
                )
            if not (math.isfinite(value) and value > 0):
                raise InvalidParameterError(name, value, "a symmetric tolerance must be a positive number")
            tols.append(Tolerance(name, -value, value, distribution))
        return cls(tuple(tols))

    @classmethod
    def proportional(
        cls, nominal: Mapping[str, float], reference: str, reference_tolerance: float, names: list[str]
    ) -> ToleranceSpec:
        """The serial-robot paper's eq. (4): ``delta_j = delta_ref * length_j / length_ref``."""
        if reference not in nominal:
            raise UnknownParameterError(reference, list(nominal))
        ratio = reference_tolerance / nominal[reference]
        values = {}
        for name in names:
            if name not in nominal:
                raise UnknownParameterError(name, list(nominal))
            values[name] = ratio * nominal[name]
        return cls.symmetric(values)
