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

The types and rules live in :mod:`deltatol.tolerance.bounds`, the items in
:mod:`deltatol.tolerance.items`, the files in :mod:`deltatol.tolerance.toml_file`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from deltatol._arguments import file_path
from deltatol._choices import DISTRIBUTIONS as DISTRIBUTIONS  # re-exported: defined without numpy for the CLI
from deltatol.description.models import Description
from deltatol.errors import InvalidParameterError, UnknownParameterError
from deltatol.tolerance.bounds import ABSURD_ANGLE as ABSURD_ANGLE
from deltatol.tolerance.bounds import ABSURD_LENGTH_FRACTION as ABSURD_LENGTH_FRACTION
from deltatol.tolerance.bounds import MAX_SIGMA_RATIO as MAX_SIGMA_RATIO
from deltatol.tolerance.bounds import Tolerance as Tolerance
from deltatol.tolerance.bounds import check_description, check_followers, check_size, refuse_limit
from deltatol.tolerance.bounds import expand_pattern as expand_pattern
from deltatol.tolerance.items import item_entries, spec_tolerances
from deltatol.tolerance.toml_file import file_entries
from deltatol.tolerance.toml_file import read_toml as read_toml
from deltatol.units import is_number
from deltatol.units import parse_quantity as parse_quantity  # re-exported: the one unit layer is deltatol.units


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
        check_description(description)
        valid = list(description.defaults)
        for tol in self.tolerances:
            if tol.name not in valid:
                raise description.unknown(tol.name)
            refuse_limit(tol.name, description)
            check_size(tol, description.kind(tol.name), nominal[tol.name])
        check_followers(self.names, description, {})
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
        check_description(description)
        entries = item_entries(items, distribution, sigma, typed)
        return cls(tuple(spec_tolerances(entries, description, None)))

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
        check_description(description)
        entries = file_entries(file)
        return cls(tuple(spec_tolerances(entries, description, file)))

    def to_toml(self, description: Description | None = None) -> str:
        """The spec as a TOML file ``from_toml`` reads back exactly: bounds and sigma as SI numbers
        with their unit (``"-3e-05 m"``, ``"0.0001 rad"``: a unit of factor 1 keeps every bit), one
        inline table per parameter. The unit is each parameter's kind in ``description``; without
        one, every bound is written in metres (``from_toml`` refuses that on an angle)."""
        if description is not None:
            check_description(description)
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
