"""Units of the values users type (CLI options, measurement files, API strings), with dimension checks.

``parse_quantity("50um", "length") -> 5e-05`` [m]; ``parse_quantity("0.01deg", "angle")`` [rad].
A length (kinds ``length`` and ``offset``, and prismatic joints) takes only length units, an
angle (and revolute joints) only angle units; in the Python API a bare number is already SI (m
or rad); a bool is never a number. Conversion factors come from pint's unit definitions, read
exactly (decimal) so that ``50um`` is the float ``5e-05`` and ``1in`` is ``0.0254``.

What a person types (a CLI option's value, an entry or cell of a file a person writes) goes
through ``typed_quantity``: there a length or an angle needs its unit (``--set motor_upper=80``
would be 80 rad), a bare 0 may pass, and a non-finite or absurdly large value is refused.

One number grammar (``NUMBER``) for every CSV cell and every quantity: an optional sign, digits
with an optional decimal point, an optional exponent (``12``, ``-0.5``, ``.5``, ``1e-5``), with
any whitespace around it. Python's own float syntax is wider and not a CSV number: ``1_0``,
``inf``, ``nan``, ``infinity``, ``0x10`` are refused (``parse_number``).

pint takes about half a second to import and set up: it is imported on the first quantity that
carries a unit, never at import time of deltatol, and its registry is built once.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Iterable
from decimal import Decimal
from numbers import Real
from typing import Any

import numpy as np

from deltatol._arguments import NUMBER
from deltatol.errors import InvalidParameterError, UnitError

#: parameter kind -> the dimension of its values
KINDS = {"length": "length", "offset": "length", "angle": "angle"}
#: the usual units of each dimension (any other unit of the same dimension pint knows is accepted too)
LENGTH_UNITS = ("m", "mm", "um", "µm", "nm", "in")
ANGLE_UNITS = ("rad", "mrad", "urad", "deg", "arcmin", "arcsec")
UNITS = {"length": LENGTH_UNITS, "angle": ANGLE_UNITS}
#: the SI unit of each dimension (what a bare number is, and what every value is converted to)
SI = {"length": "m", "angle": "rad"}
_ROOT = {"length": "meter", "angle": "radian"}

_NUMBER = re.compile(rf"^\s*({NUMBER})\s*$")
_QUANTITY = re.compile(rf"^\s*({NUMBER})\s*((?:[^\W\d]|°)*)\s*$")
#: [m, rad] the largest magnitude of a length or an angle a person may type: beyond it the value
#: is a slip (a kilometre-long arm, a joint range of a hundred turns), not a robot's
MAX_TYPED = {"length": 1e3, "angle": 200 * math.pi}


def dimension(kind: str) -> str:
    """``length`` or ``angle``: the dimension of a parameter kind (``offset`` is a length)."""
    try:
        return KINDS[kind]
    except KeyError:
        raise InvalidParameterError("kind", kind, f"valid kinds are {', '.join(KINDS)}") from None


def joint_kinds(prismatic: Iterable[bool]) -> list[str]:
    """The kind of each joint's values: ``length`` for a prismatic joint, ``angle`` for a revolute one."""
    return ["length" if bool(p) else "angle" for p in prismatic]


def parse_quantity(value: str | float, kind: str, name: str | None = None, what: str = "parameter") -> float:
    """A quantity of a parameter of ``kind`` (``length``, ``offset`` or ``angle``) -> its SI value.

    ``value`` is a string with an optional unit (``0.25mm``, ``100 um``, ``100µm``, ``0.01deg``,
    ``1in``) or a number; a bare number is SI (m or rad). Raises ``UnitError`` for a unit of the
    wrong dimension, an unknown unit or a bool; ``name`` (the parameter, or the joint with
    ``what="joint"``) goes into the message.
    """
    dim = dimension(kind)
    label = name or "quantity"
    if _is_bool(value):
        raise UnitError(
            f"{_subject(name, kind, what)}: {value!r} is a bool, not a number; write a number "
            f"[{SI[dim]}] or one with a unit ({', '.join(UNITS[dim])})",
            name=label,
            value=value,
            kind=kind,
            accepted=UNITS[dim],
        )
    if is_number(value):
        return float(value)
    if not isinstance(value, str):
        raise InvalidParameterError(label, value, f"not a number; write a number [{SI[dim]}] or one with a unit")
    match = _QUANTITY.match(value)
    if not match:
        raise InvalidParameterError(
            label,
            value,
            f"write a number with an optional unit, e.g. {_example(dim)} ({kind}: {', '.join(UNITS[dim])}; "
            f"a bare number is {SI[dim]})",
        )
    number, unit = match.groups()
    if not unit:
        return float(number)
    return float(Decimal(number) * _factor(unit, kind, name, value, what))


def parse_number(text: str, where: str = "value") -> float:
    """The value of ``text`` written in the one number grammar (``NUMBER``; whitespace around it is
    fine), a finite float. ``InvalidParameterError`` naming ``where`` (a file's row and column) for
    anything else: ``1_0``, ``inf``, ``nan``, ``0x10``, ``1e999`` (overflows), text."""
    match = _NUMBER.match(text) if isinstance(text, str) else None
    if not match:
        raise InvalidParameterError(
            where,
            text,
            "not a number: write digits with an optional sign, decimal point and exponent, e.g. 12, -0.5, "
            "1.5e-3 (not inf, nan, 1_000 or 0x10)",
        )
    value = float(match.group(1))
    if not math.isfinite(value):
        raise InvalidParameterError(where, text, "not a finite number: it overflows (beyond 1.8e308)")
    return value


def typed_quantity(value: object, kind: str, where: str, name: str | None = None, what: str = "parameter") -> float:
    """A length or an angle a person typed (``where``: the option or file and row that gave it) -> SI.

    The rule for every value a person writes (CLI options, tolerance and free-range files, the
    as-built CSV's values): a string with a unit of ``kind``'s dimension (``0.35m``, ``75deg``), or a
    bare 0; a bare number would be read as SI (80 as 80 rad), so it is refused. Then the value
    must be finite and at most ``MAX_TYPED`` [m or rad] in magnitude. Raises ``UnitError`` for a
    bare number, a wrong or unknown unit; ``InvalidParameterError`` for a non-finite or absurd value.
    """
    dim = dimension(kind)
    if is_number(value):
        bare: float | None = float(value)  # type: ignore[arg-type]
    else:
        match = _QUANTITY.match(value) if isinstance(value, str) else None
        bare = float(match.group(1)) if match and not match.group(2) else None
    if bare is not None and bare != 0.0:
        of = "" if kind == dim else f"(a {dim}) "
        subject = f"{what} {name!r} = " if name else ""
        raise UnitError(
            f"{where}: {subject}{value!r} has no unit: write units, e.g. {_example(dim)} ({_article(kind)} {kind} "
            f"{of}takes {', '.join(UNITS[dim])}; only 0 may be bare, a bare number would be read as {SI[dim]})",
            name=name or where,
            value=value,
            kind=kind,
            accepted=UNITS[dim],
        )
    try:
        si = parse_quantity(value, kind, name, f"{where}: {what}")  # type: ignore[arg-type]
    except UnitError as exc:  # a unit of the wrong dimension: say which option or row gave it
        text = str(exc).replace(f"; a bare number is {SI[dim]}", "")  # typed here, a bare number is refused
        raise UnitError(
            text if where in text else f"{where}: {text}",
            name=exc.name,
            value=exc.value,
            kind=exc.kind,
            unit=exc.unit,
            accepted=exc.accepted,
        ) from None
    except InvalidParameterError as exc:  # a malformed quantity: say which option or row gave it
        raise InvalidParameterError(where, value, reason(exc).replace(f"; a bare number is {SI[dim]}", "")) from None
    if not math.isfinite(si) or abs(si) > MAX_TYPED[dim]:
        raise InvalidParameterError(
            name or where,
            value,
            f"{where}: {value!r} is {si:g} {SI[dim]}; {_article(dim)} {dim} typed here is finite and at most "
            f"{MAX_TYPED[dim]:g} {SI[dim]} in magnitude (a unit slip?)",
        )
    return si


def reason(exc: InvalidParameterError) -> str:
    """The reason of an ``InvalidParameterError`` without its "invalid value ... for parameter ...: " opening."""
    opening = f"invalid value {exc.value!r} for parameter {exc.name!r}: "
    text = str(exc)
    return text[len(opening) :] if text.startswith(opening) else text


def is_number(value: object) -> bool:
    """A real number (Python, numpy scalar or 0-d array, Decimal); a bool is not one (``True`` would be 1 m)."""
    if _is_bool(value):
        return False
    if isinstance(value, np.ndarray):
        return value.shape == () and value.dtype.kind in "iuf"
    return isinstance(value, (Real, Decimal))


def _is_bool(value: object) -> bool:
    return isinstance(value, (bool, np.bool_)) or (isinstance(value, np.ndarray) and value.dtype.kind == "b")


def unit_factor(unit: str, kind: str, name: str | None = None, what: str = "parameter") -> float:
    """The SI value of one ``unit`` (``mm`` -> 0.001) for a value of ``kind``; ``UnitError`` if
    the unit is unknown or of another dimension."""
    return float(_factor(unit, kind, name, unit, what))


def unit_dimension(unit: str) -> str | None:
    """``length``, ``angle``, another dimension's name, or None if pint does not know ``unit``."""
    parsed = _parse_unit(unit)
    return None if parsed is None else parsed[1]


def describe_unit(unit: str) -> str:
    """``'an angle unit'``, ``'a length unit'``, ``'a unit of [mass]'``, ... for messages."""
    parsed = _parse_unit(unit)
    return "not a unit deltatol knows" if parsed is None else _unit_phrase(parsed[1])


def _factor(unit: str, kind: str, name: str | None, value: object, what: str = "parameter") -> Decimal:
    dim = dimension(kind)
    parsed = _parse_unit(unit)
    if parsed is not None and parsed[1] == dim:
        return parsed[0]
    given = describe_unit(unit)
    raise UnitError(
        f"{_subject(name, kind, what)}: {value!r} is in {unit!r}, {given}; write {_article(dim)} {dim} unit: "
        f"{', '.join(UNITS[dim])} (or another {dim} unit pint knows; a bare number is {SI[dim]})",
        name=name or "quantity",
        value=value,
        kind=kind,
        unit=unit,
        accepted=UNITS[dim],
    )


def _article(word: str) -> str:
    return "an" if word[0] in "aeiou" else "a"


def _subject(name: str | None, kind: str, what: str = "parameter") -> str:
    dim = KINDS[kind]
    text = f"{_article(kind)} {kind}" + ("" if kind == dim else f" (a {dim})") + f" [{SI[dim]}]"
    return f"{what} {name!r} is {text}" if name else f"the quantity is {text}"


def _unit_phrase(dim: str) -> str:
    if dim in _ROOT:
        return f"{_article(dim)} {dim} unit"
    return "a pure number" if dim == "dimensionless" else f"a unit of {dim}"


def _example(dim: str) -> str:
    return "0.25mm or 50um" if dim == "length" else "0.01deg or 50urad"


#: the usual units' SI values, as pint's registry gives them (tests/base/test_units.py compares
#: them): a command that reads only these does not import pint and build its registry (0.5-1.5 s)
_USUAL = {
    **{u: (Decimal(v), "length") for u, v in (("m", "1"), ("mm", "0.001"), ("um", "0.000001"))},
    **{u: (Decimal(v), "length") for u, v in (("µm", "0.000001"), ("nm", "1E-9"))},
    **{u: (Decimal(v), "angle") for u, v in (("rad", "1"), ("mrad", "0.001"), ("urad", "0.000001"))},
    **{u: (Decimal("0.01745329251994329576923690768"), "angle") for u in ("deg", "°")},
}


@functools.cache
def _parse_unit(unit: str) -> tuple[Decimal, str] | None:
    """(SI value of the unit, its dimension: ``length``, ``angle`` or pint's name of another), or
    None if pint does not know it. pint has no angle dimension (radians are pure numbers): an
    angle unit is one whose root unit is the radian."""
    if unit in _USUAL:
        return _USUAL[unit]
    return _parse_with_pint(unit)


def _parse_with_pint(unit: str) -> tuple[Decimal, str] | None:
    """:func:`_parse_unit` by pint's registry."""
    registry = _registry()
    try:
        parsed = registry.parse_units(unit)
        factor, root = registry.get_root_units(parsed)
    except Exception:  # pint raises several types (undefined unit, syntax) for what is not a unit
        return None
    root_name = str(root)
    for dim, root_unit in _ROOT.items():
        if root_name == root_unit:
            return Decimal(factor), dim
    return Decimal(factor), str(parsed.dimensionality)


@functools.cache
def _registry() -> Any:
    from deltatol._environment import import_quietly

    # slow to import: only when a unit is first read; and without dask, which pint imports (0.4 s)
    # only to handle dask arrays, which no quantity here is
    pint = import_quietly("pint", without=("dask",))

    return pint.UnitRegistry(non_int_type=Decimal)
