"""Tolerance specifications: which parameters deviate, within which bounds, how distributed.

Bounds are deviations from the nominal value in SI units ([m] for lengths and offsets,
[rad] for angles): the as-built value lies in ``[nominal + lower, nominal + upper]``.

Written by users as ``PATTERN=BOUND[@DISTRIBUTION[(SIGMA)]]`` items (``ToleranceSpec.parse``)
or a TOML file (``ToleranceSpec.from_toml``):

- ``PATTERN`` is a parameter name or an fnmatch glob over the model's parameters
  (``upper_arm_?``, ``lower_arm_*``, ``lower_arm_[12]a``); a glob expands over the geometric
  parameters only (never the joint-range ones, see below); a pattern that matches nothing is
  an ``UnknownParameterError`` listing the parameters.
- ``BOUND`` is ``30um`` (symmetric, +-30 um; must be positive) or ``-20um:40um`` (asymmetric,
  ``LOWER:UPPER``, ``LOWER <= UPPER``); each value is parsed against the parameter's kind (a
  length, an offset or an angle): in the Python API by ``units.parse_quantity`` (a bare number
  is SI), from the command line (``parse(..., typed=True)``) and in a TOML file by
  ``units.typed_quantity`` (a person writes the unit; only 0 may be bare).
- ``@DISTRIBUTION`` (optional) overrides the default distribution for that item: ``@uniform``,
  ``@normal``, ``@truncnormal``, with an optional standard deviation ``@truncnormal(10um)``;
  without one, sigma is the spec-wide ``sigma`` or a sixth of the width. A sigma over
  ``MAX_SIGMA_RATIO`` times the bounds' half-width is refused (a typo: 1000 m against 30 um).

Rules (``check``):

- a parameter matched by two items (or two file entries) is a ``ParameterConflictError``
  naming both;
- **derived parameters**: a parameter that sets the default of others (``upper_arm`` ->
  ``upper_arm_1, _2, _3``; ``lower_arm`` -> ``lower_arm_1`` -> ``lower_arm_1a``, ``_1b``)
  cannot be toleranced together with one that follows it, directly or transitively: the
  follower's own deviation would replace the leader's on that part (its override wins) while
  the spec counts both, i.e. the same part counted twice. Tolerancing a defaults-only
  parameter alone is allowed and means a common-mode tolerance: one deviation moves all its
  followers together (the three upper arms cut from one batch, say), which is not the same
  as tolerancing the followers independently;
- **limit parameters** (``<deltatol_parameter ... role="limit"/>``: the Deltas'
  ``motor_lower``, ``motor_upper``, ``slider_lower``, ``slider_upper``) set joint ranges,
  not manufactured dimensions: naming one is an ``InvalidParameterError``; globs skip them.
"""

from __future__ import annotations

import fnmatch
import json
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from deltatol._arguments import file_path, instance
from deltatol._choices import DISTRIBUTIONS as DISTRIBUTIONS  # re-exported: defined without numpy for the CLI
from deltatol.description.models import Description
from deltatol.errors import (
    DeltatolError,
    InvalidParameterError,
    ParameterConflictError,
    ToleranceFileError,
    UnknownParameterError,
)
from deltatol.io.user_files import MAX_TEXT_BYTES, InputFileError, read_text
from deltatol.units import is_number, reason, typed_quantity
from deltatol.units import parse_quantity as parse_quantity  # re-exported: the one unit layer is deltatol.units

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


@dataclass(frozen=True)
class ToleranceSpec:
    """Tolerances of several parameters of one model."""

    tolerances: tuple[Tolerance, ...]

    def __post_init__(self) -> None:
        if isinstance(self.tolerances, str) or not isinstance(self.tolerances, Sequence):
            raise InvalidParameterError("tolerances", self.tolerances, "a tuple of Tolerance")
        for item in self.tolerances:
            if not isinstance(item, Tolerance):
                raise InvalidParameterError(
                    "tolerances", item, f"each item is a deltatol.tolerance.spec.Tolerance, not a {type(item).__name__}"
                )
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

    def require_width(self, what: str) -> None:
        """Refuse (``InvalidParameterError`` naming them) parameters with zero-width bounds, for
        ``what`` (a Sobol design, say) that needs every parameter to vary."""
        flat = [t.name for t in self.tolerances if t.lower == t.upper]
        if flat:
            raise InvalidParameterError(
                flat[0], flat, f"{what} needs lower < upper for every parameter; zero-width bounds: {', '.join(flat)}"
            )

    def check(self, description: Description, nominal: Mapping[str, float]) -> ToleranceSpec:
        """Validate against a model: known parameters, no joint-range (limit) parameters, no
        parameter together with one whose default follows it, bounds that are not absurd.
        Returns self."""
        _check_description(description)
        valid = list(description.defaults)
        for tol in self.tolerances:
            if tol.name not in valid:
                raise UnknownParameterError(tol.name, valid, description.name)
            _refuse_limit(tol.name, description)
            _check_size(tol, description.kind(tol.name), nominal[tol.name])
        _check_followers(self.names, description, {})
        return self

    @classmethod
    def symmetric(cls, values: Mapping[str, float], distribution: str = "uniform") -> ToleranceSpec:
        """+-value on each named parameter [m or rad]."""
        if not isinstance(values, Mapping):
            raise InvalidParameterError(
                "values", values, f"a mapping of parameter name -> tolerance [m or rad], not a {type(values).__name__}"
            )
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
        if not isinstance(nominal, Mapping):
            raise InvalidParameterError("nominal", nominal, "a mapping of parameter -> nominal value [m or rad]")
        if not is_number(reference_tolerance):
            raise InvalidParameterError(
                "reference_tolerance",
                reference_tolerance,
                "a number [m or rad], not a " + type(reference_tolerance).__name__,
            )
        if isinstance(names, str) or not isinstance(names, Sequence):
            raise InvalidParameterError("names", names, "a list of parameter names, such as ['upper_arm_2']")
        if reference not in nominal:
            raise UnknownParameterError(reference, list(nominal))
        ratio = reference_tolerance / nominal[reference]
        values = {}
        for name in names:
            if name not in nominal:
                raise UnknownParameterError(name, list(nominal))
            values[name] = ratio * nominal[name]
        return cls.symmetric(values)

    # ----------------------------------------------------------------- user input
    @classmethod
    def parse(
        cls,
        items: Sequence[str],
        description: Description,
        distribution: str = "uniform",
        sigma: str | float | None = None,
        typed: bool = False,
    ) -> ToleranceSpec:
        """Tolerances from CLI items ``PATTERN=BOUND[@DISTRIBUTION[(SIGMA)]]`` (see the module's
        docstring): ``["upper_arm_?=30um", "lower_arm_1a=-20um:40um@truncnormal(10um)"]``.

        ``distribution`` and ``sigma`` (a quantity of each parameter's dimension, or SI) apply
        to the items that do not give their own. ``typed``: the items and sigma are what a person
        typed (``--tol``, ``--sigma``): every value needs its unit (``units.typed_quantity``).
        The result is validated as ``check`` does (against the model's nominal values), each
        error naming its item.
        """
        _check_description(description)
        if isinstance(items, str):
            items = [items]
        if not isinstance(items, Sequence):
            raise InvalidParameterError("--tol", items, f"give a list of items {_ITEM_SYNTAX}")
        _check_distribution(distribution, "distribution")
        entries = []
        for item in items:
            if not isinstance(item, str):
                raise InvalidParameterError("--tol", item, f"an item is a string {_ITEM_SYNTAX}")
            pattern, sep, rest = item.partition("=")
            if not sep or not pattern.strip() or not rest.strip():
                raise InvalidParameterError("--tol", item, f"write {_ITEM_SYNTAX}")
            bound, dist, item_sigma = _split_distribution(rest, item)
            where = f"--tol {item}"
            entries.append(
                _Entry(
                    label=repr(item),
                    pattern=pattern.strip(),
                    bound=bound,
                    distribution=dist or distribution,
                    sigma=item_sigma if item_sigma is not None else sigma,
                    where=(where,) * len(bound) if typed else None,
                    sigma_where=where if item_sigma is not None else "--sigma",
                )
            )
        return cls._from_entries(entries, description, None)

    @classmethod
    def from_toml(cls, path: str | Path, description: Description) -> ToleranceSpec:
        """Tolerances from a TOML file (read with the standard library's ``tomllib``)::

            [defaults]                      # optional
            distribution = "uniform"        # uniform | normal | truncnormal
            sigma = "10um"                  # optional: for the normal distributions
            [tolerances]
            "upper_arm_?" = "30um"          # the CLI's BOUND[@DISTRIBUTION[(SIGMA)]]
            "lower_arm_1a" = { lower = "-20um", upper = "40um", distribution = "truncnormal", sigma = "10um" }
            "platform_radius" = { bound = "-5um:5um" }
            "base_radius_1" = "20um"        # a bare number would be SI: only 0 may be bare

        Keys are patterns as in ``parse`` (quote them: a dotted bare key such as ``j2.x`` is a
        nested table in TOML). A person writes the file: every length and angle needs its unit
        (``units.typed_quantity``). The file is read through ``user_files.read_text`` (a regular
        file of at most ``MAX_TEXT_BYTES``). Every unusable entry is a ``ToleranceFileError`` naming the file,
        the entry and the valid choices; a parameter given by two entries, or with one whose
        default it follows, a ``ParameterConflictError`` naming both entries.
        """
        file = file_path(path, "path")
        _check_description(description)
        doc = read_toml(file)
        for key in doc:
            if key not in _TOP_KEYS:
                raise ToleranceFileError(
                    file, f"[{key}]", f"unknown table or key; valid ones are {', '.join(f'[{k}]' for k in _TOP_KEYS)}"
                )
        defaults = doc.get("defaults", {})
        if not isinstance(defaults, dict):
            raise ToleranceFileError(file, "defaults", f"must be a table, e.g. {_DEFAULTS_EXAMPLE}")
        for key in defaults:
            if key not in _DEFAULT_KEYS:
                raise ToleranceFileError(
                    file, f"[defaults] {key!r}", f"unknown key; valid keys are {', '.join(_DEFAULT_KEYS)}"
                )
        distribution = defaults.get("distribution", "uniform")
        try:
            _check_distribution(distribution, "distribution")
            sigma = defaults.get("sigma")
            if sigma is not None:
                _check_value_type(sigma, "sigma")
        except DeltatolError as exc:
            raise ToleranceFileError(file, "[defaults]", str(exc), exc) from None
        table = doc.get("tolerances")
        if table is None:
            raise ToleranceFileError(file, "", f"no [tolerances] table; write e.g.\n{_FILE_EXAMPLE}")
        if not isinstance(table, dict) or not table:
            raise ToleranceFileError(
                file, "[tolerances]", f"must be a table with at least one entry, e.g.\n{_FILE_EXAMPLE}"
            )
        entries = []
        for key, value in table.items():
            label = f"[tolerances] {json.dumps(key)}"
            try:
                entries.append(_toml_entry(key, value, label, distribution, sigma))
            except DeltatolError as exc:
                raise ToleranceFileError(file, label, str(exc), exc) from None
        return cls._from_entries(entries, description, file)

    def to_toml(self, description: Description | None = None) -> str:
        """The spec as a TOML file ``from_toml`` reads back exactly: bounds and sigma as SI numbers
        with their unit (``"-3e-05 m"``, ``"0.0001 rad"``: a unit of factor 1 keeps every bit), one
        inline table per parameter. The unit is each parameter's kind in ``description``; without
        one, every bound is written in metres (``from_toml`` refuses that on an angle)."""
        if description is not None:
            _check_description(description)
        lines = ["# deltatol tolerance specification; bounds are deviations from nominal in SI (m or rad)", ""]
        lines += ["[tolerances]"]
        for tol in self.tolerances:
            angle = description is not None and description.kind(tol.name) == "angle"
            si = "rad" if angle else "m"
            fields = [
                f'lower = "{tol.lower!r} {si}"',
                f'upper = "{tol.upper!r} {si}"',
                f"distribution = {json.dumps(tol.distribution)}",
            ]
            if tol.sigma is not None:
                fields.append(f'sigma = "{tol.sigma!r} {si}"')
            lines.append(f"{json.dumps(tol.name)} = {{ {', '.join(fields)} }}")
        return "\n".join(lines) + "\n"

    @classmethod
    def _from_entries(cls, entries: list[_Entry], description: Description, file: Path | None) -> ToleranceSpec:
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
        _check_followers([t.name for t in tolerances], description, {k: f"{where}{v}" for k, v in sources.items()})
        return cls(tuple(tolerances))


# ----------------------------------------------------------------------------- parsing helpers

_ITEM_SYNTAX = (
    "PATTERN=BOUND[@DISTRIBUTION[(SIGMA)]], e.g. upper_arm_?=30um, lower_arm_1a=-20um:40um, "
    "upper_arm_1=30um@normal(10um)"
)
_TOP_KEYS = ("defaults", "tolerances")
_DEFAULT_KEYS = ("distribution", "sigma")
_ENTRY_KEYS = ("bound", "lower", "upper", "distribution", "sigma")
_DEFAULTS_EXAMPLE = '[defaults] distribution = "uniform"'
_FILE_EXAMPLE = (
    '[tolerances]\n"upper_arm_?" = "30um"\n"lower_arm_1a" = { lower = "-20um", upper = "40um", '
    'distribution = "truncnormal", sigma = "10um" }'
)
_DISTRIBUTION_SUFFIX = re.compile(r"^(?P<bound>[^@]*)@\s*(?P<dist>[^()\s]*)\s*(?:\((?P<sigma>[^()]*)\))?\s*$")

Value = str | float


@dataclass(frozen=True)
class _Entry:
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
            _check_size(tol, kind, description.defaults[name])
            out.append(tol)
        return out


def _check_description(description: object) -> None:
    """The model a spec is read or checked against: a ``Description`` (a model's name or path, or
    the Robot itself, would fail later with an AttributeError)."""
    instance(description, Description, "description", "robot.description gives one")


def _check_finite(name: str, text: Value, value: float) -> None:
    if not math.isfinite(value):
        raise InvalidParameterError(
            name, text, "a tolerance bound must be a finite number (this one is infinite or NaN)"
        )


def expand_pattern(pattern: str, description: Description) -> list[str]:
    """The parameters a name or glob names (globs: geometric parameters only, declaration order)."""
    valid = list(description.defaults)
    if not any(c in pattern for c in "*?["):
        if pattern not in description.defaults:
            raise UnknownParameterError(pattern, valid, description.name)
        _refuse_limit(pattern, description)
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


def _refuse_limit(name: str, description: Description) -> None:
    if description.role(name) == "limit":
        raise InvalidParameterError(
            name,
            name,
            "a joint-range (limit) parameter sets a joint limit, not a manufactured dimension: it cannot be "
            f"toleranced; set it with load(..., {name}=VALUE) instead. Geometric parameters: "
            + ", ".join(k for k in description.defaults if description.role(k) != "limit"),
        )


def _check_size(tol: Tolerance, kind: str, nominal: float) -> None:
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


def _check_followers(names: Sequence[str], description: Description, sources: Mapping[str, str]) -> None:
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


def _split_distribution(text: str, label: str) -> tuple[tuple[Value, ...], str | None, str | None]:
    """``BOUND[@DISTRIBUTION[(SIGMA)]]`` -> ((half,) or (lower, upper), distribution or None, sigma or None)."""
    text = text.strip()
    dist = sigma = None
    if "@" in text:
        match = _DISTRIBUTION_SUFFIX.match(text)
        if not match:
            raise InvalidParameterError(label, text, f"write {_ITEM_SYNTAX}")
        text, dist, sigma = match.group("bound").strip(), match.group("dist"), match.group("sigma")
        _check_distribution(dist, label)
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
        raise InvalidParameterError(label, text, f"no bound; write {_ITEM_SYNTAX}")
    if text.count(":") > 1:
        raise InvalidParameterError(label, text, "a bound is VALUE (symmetric) or LOWER:UPPER, with one colon")
    if ":" in text:
        low, _, high = text.partition(":")
        return (low.strip(), high.strip()), dist, sigma
    return (text,), dist, sigma


def _check_distribution(value: object, label: str) -> None:
    if not isinstance(value, str) or value not in DISTRIBUTIONS:
        raise InvalidParameterError(label, value, f"unknown distribution; valid ones are {', '.join(DISTRIBUTIONS)}")


def _check_value_type(value: object, label: str) -> None:
    if isinstance(value, bool) or not (isinstance(value, str) or is_number(value)):
        raise InvalidParameterError(
            label,
            value,
            'write a quantity as a string with a unit ("30um", "0.01deg"), not a number in SI: only 0 may be bare',
        )


def read_toml(file: Path, what: str = "tolerance file") -> dict[str, object]:
    """The TOML document of the file a person gave, read through ``user_files.read_text`` (a regular
    file of at most ``MAX_TEXT_BYTES``: a FIFO, a device or a huge file is refused before reading)."""
    try:
        text = read_text(file, what, MAX_TEXT_BYTES)
    except InputFileError as exc:
        why = reason(exc)
        if "text" in why:  # read_text's refusals of the content (NUL bytes, not UTF-8), not of the file
            raise ToleranceFileError(
                file, "", f"not a text file ({why}); a {what} is TOML, e.g.\n{_FILE_EXAMPLE}"
            ) from None
        raise ToleranceFileError(file, "", f"cannot read the {what}: {why}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        twice = " (a key given twice?)" if "overwrite" in str(exc) else ""
        raise ToleranceFileError(
            file, "", f"not valid TOML ({exc}){twice}; a tolerance file looks like\n{_FILE_EXAMPLE}"
        ) from None


def _toml_entry(key: str, value: object, label: str, distribution: str, sigma: Value | None) -> _Entry:
    """One ``[tolerances]`` entry; its values need units (a person wrote them), each named by its
    field (``bound``, ``lower``, ``upper``, ``sigma``, or ``[defaults] sigma`` when inherited)."""
    inherited = "[defaults] sigma"
    if isinstance(value, str):
        bound, dist, item_sigma = _split_distribution(value, label)
        own = item_sigma is not None
        return _Entry(
            label, key, bound, dist or distribution, item_sigma if own else sigma,
            ("bound",) * len(bound), "bound" if own else inherited,
        )  # fmt: skip
    if is_number(value):
        return _Entry(label, key, (value,), distribution, sigma, ("bound",), inherited)  # type: ignore[arg-type]
    if not isinstance(value, dict):
        raise InvalidParameterError(
            key,
            value,
            'write a string with units ("30um", "-20um:40um", "30um@normal(10um)") or a table '
            '{ lower = "-20um", upper = "40um", distribution = "truncnormal", sigma = "10um" }',
        )
    for field_name in value:
        if field_name not in _ENTRY_KEYS:
            hint = ' (a dotted bare key is a nested table in TOML: quote parameter names, "j2.x")'
            raise InvalidParameterError(
                key,
                field_name,
                f"unknown key {field_name!r}; valid keys are {', '.join(_ENTRY_KEYS)}"
                + (hint if isinstance(value[field_name], (str, dict)) else ""),
            )
    for field_name in ("bound", "lower", "upper", "sigma"):
        if field_name in value:
            _check_value_type(value[field_name], f"{key}: {field_name}")
    dist = value.get("distribution", distribution)
    _check_distribution(dist, f"{key}: distribution")
    if "sigma" in value and dist == "uniform":
        raise InvalidParameterError(
            key, value["sigma"], "a uniform distribution takes no sigma (normal, truncnormal do)"
        )
    item_sigma = value.get("sigma", sigma)
    sigma_where = "sigma" if "sigma" in value else inherited
    if "bound" in value:
        if "lower" in value or "upper" in value:
            raise InvalidParameterError(key, value, "give either bound or lower and upper, not both")
        raw = value["bound"]
        if isinstance(raw, str):
            if "@" in raw:
                raise InvalidParameterError(key, raw, "in a table, give the distribution as its own key")
            bound, _, _ = _split_distribution(raw, label)
        else:
            bound = (raw,)
        return _Entry(label, key, bound, dist, item_sigma, ("bound",) * len(bound), sigma_where)
    if "lower" not in value or "upper" not in value:
        missing = "upper" if "lower" in value else "lower"
        raise InvalidParameterError(key, value, f"no {missing!r}: give lower and upper, or bound")
    return _Entry(label, key, (value["lower"], value["upper"]), dist, item_sigma, ("lower", "upper"), sigma_where)
