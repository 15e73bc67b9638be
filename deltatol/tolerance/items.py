"""``PATTERN=BOUND[@DISTRIBUTION[(SIGMA)]]`` items, as a person types them (``--tol``) or the Python
API passes them, and what every item or file entry becomes against a model: its tolerances."""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from deltatol._choices import DISTRIBUTIONS
from deltatol.description.models import Description
from deltatol.errors import DeltatolError, InvalidParameterError, ParameterConflictError, ToleranceFileError
from deltatol.tolerance.bounds import Tolerance, check_followers, check_size, expand_pattern
from deltatol.units import parse_quantity, typed_quantity

ITEM_SYNTAX = (
    "PATTERN=BOUND[@DISTRIBUTION[(SIGMA)]], e.g. upper_arm_?=30um, lower_arm_1a=-20um:40um, "
    "upper_arm_1=30um@normal(10um)"
)
_DISTRIBUTION_SUFFIX = re.compile(r"^(?P<bound>[^@]*)@\s*(?P<dist>[^()\s]*)\s*(?:\((?P<sigma>[^()]*)\))?\s*$")

Value = str | float


@dataclass(frozen=True)
class Entry:
    """One CLI item or file entry before it is matched against a model."""

    label: str
    pattern: str
    bound: tuple[Value, ...]  # (half,) symmetric or (lower, upper)
    distribution: str
    sigma: Value | None
    #: what gave each bound value when a person typed it (an option, a file's field): the values
    #: then need their units; None: the Python API, where a bare number is SI
    where: tuple[str, ...] | None = None
    sigma_where: str = "sigma"

    def _value(self, value: Value, kind: str, name: str, where: str) -> float:
        if self.where is None:
            return parse_quantity(value, kind, name)
        return typed_quantity(value, kind, where, name)

    def tolerances(self, description: Description) -> list[Tolerance]:
        out = []
        wheres = self.where or ("",) * len(self.bound)
        for name in expand_pattern(self.pattern, description):
            kind = description.kind(name)
            if len(self.bound) == 1:
                half = self._value(self.bound[0], kind, name, wheres[0])
                _check_finite(name, self.bound[0], half)
                if not half > 0:
                    raise InvalidParameterError(
                        name,
                        self.bound[0],
                        "a symmetric tolerance (+-VALUE) must be positive; write LOWER:UPPER for other bounds",
                    )
                lower, upper = -half, half
            else:
                lower, upper = (self._value(v, kind, name, w) for v, w in zip(self.bound, wheres, strict=True))
                _check_finite(name, self.bound[0], lower)
                _check_finite(name, self.bound[1], upper)
                if lower > upper:
                    raise InvalidParameterError(
                        name, f"{self.bound[0]}:{self.bound[1]}", "lower bound above upper bound (write LOWER:UPPER)"
                    )
            # a spec-wide sigma applies to the normal distributions only
            sigma = (
                None
                if self.sigma is None or self.distribution == "uniform"
                else self._value(self.sigma, kind, name, self.sigma_where)
            )
            tol = Tolerance(name, lower, upper, self.distribution, sigma)
            check_size(tol, kind, description.defaults[name])
            out.append(tol)
        return out


def _check_finite(name: str, text: Value, value: float) -> None:
    if not math.isfinite(value):
        raise InvalidParameterError(
            name, text, "a tolerance bound must be a finite number (this one is infinite or NaN)"
        )


def split_distribution(text: str, label: str) -> tuple[tuple[Value, ...], str | None, str | None]:
    """``BOUND[@DISTRIBUTION[(SIGMA)]]`` -> ((half,) or (lower, upper), distribution or None, sigma or None)."""
    text = text.strip()
    dist = sigma = None
    if "@" in text:
        match = _DISTRIBUTION_SUFFIX.match(text)
        if not match:
            raise InvalidParameterError(label, text, f"write {ITEM_SYNTAX}")
        text, dist, sigma = match.group("bound").strip(), match.group("dist"), match.group("sigma")
        check_distribution(dist, label)
        if sigma is not None:
            sigma = sigma.strip()
            if not sigma:
                raise InvalidParameterError(
                    label, "()", "write the standard deviation inside the brackets, e.g. @normal(10um)"
                )
            if dist == "uniform":
                raise InvalidParameterError(
                    label, sigma, "a uniform distribution takes no sigma (normal, truncnormal do)"
                )
    if not text:
        raise InvalidParameterError(label, text, f"no bound; write {ITEM_SYNTAX}")
    if text.count(":") > 1:
        raise InvalidParameterError(label, text, "a bound is VALUE (symmetric) or LOWER:UPPER, with one colon")
    if ":" in text:
        low, _, high = text.partition(":")
        return (low.strip(), high.strip()), dist, sigma
    return (text,), dist, sigma


def check_distribution(value: object, label: str) -> None:
    if not isinstance(value, str) or value not in DISTRIBUTIONS:
        raise InvalidParameterError(label, value, f"unknown distribution; valid ones are {', '.join(DISTRIBUTIONS)}")


def item_entries(items: Sequence[str], distribution: str, sigma: str | float | None, typed: bool) -> list[Entry]:
    """The entries of CLI items (``ToleranceSpec.parse``); ``typed``: a person typed them, every
    value needs its unit."""
    if isinstance(items, str):
        items = [items]
    if not isinstance(items, Sequence):
        raise InvalidParameterError("--tol", items, f"give a list of items {ITEM_SYNTAX}")
    check_distribution(distribution, "distribution")
    entries = []
    for item in items:
        if not isinstance(item, str):
            raise InvalidParameterError("--tol", item, f"an item is a string {ITEM_SYNTAX}")
        pattern, sep, rest = item.partition("=")
        if not sep or not pattern.strip() or not rest.strip():
            raise InvalidParameterError("--tol", item, f"write {ITEM_SYNTAX}")
        bound, dist, item_sigma = split_distribution(rest, item)
        where = f"--tol {item}"
        entries.append(
            Entry(
                label=repr(item),
                pattern=pattern.strip(),
                bound=bound,
                distribution=dist or distribution,
                sigma=item_sigma if item_sigma is not None else sigma,
                where=(where,) * len(bound) if typed else None,
                sigma_where=where if item_sigma is not None else "--sigma",
            )
        )
    return entries


def spec_tolerances(entries: list[Entry], description: Description, file: Path | None) -> list[Tolerance]:
    """The tolerances ``entries`` give against ``description``: each parameter once, none with one
    whose default follows it (errors name the entries, and ``file`` if they come from one)."""
    tolerances: list[Tolerance] = []
    sources: dict[str, str] = {}
    where = f"{file} " if file is not None else ""
    for entry in entries:
        try:
            found = entry.tolerances(description)
        except DeltatolError as exc:
            if file is None or isinstance(exc, ParameterConflictError):
                raise
            raise ToleranceFileError(file, entry.label, str(exc), exc) from None
        for tol in found:
            if tol.name in sources:
                first = sources[tol.name]
                raise ParameterConflictError(
                    [tol.name, tol.name],
                    [f"{where}{first}", f"{where}{entry.label}"],
                    f"parameter {tol.name!r} is matched by {where}{first} and by {entry.label}: give each "
                    "parameter one tolerance (narrow one of the patterns)",
                )
            sources[tol.name] = entry.label
            tolerances.append(tol)
    check_followers([t.name for t in tolerances], description, {k: f"{where}{v}" for k, v in sources.items()})
    return tolerances
