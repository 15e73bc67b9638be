"""Numbers for people: the digits that mean something, with their unit (``8.81 um``, not
``0.008808515668``). Inputs are SI; the unit shown is chosen for the value."""

from __future__ import annotations

import math

#: (factor from metres, unit) from the largest; a length is shown in the first unit it reaches 1 in
_LENGTH_UNITS = ((1.0, "m"), (1e3, "mm"), (1e6, "um"), (1e9, "nm"))


def significant(value: float, digits: int = 3) -> str:
    """``value`` with ``digits`` significant digits, in fixed notation (``1143``, ``8.81``, ``0.0703``)."""
    if not math.isfinite(value):
        return "n/a"
    if value == 0:
        return "0"
    decimals = max(0, digits - 1 - math.floor(math.log10(abs(value))))
    return f"{value:.{decimals}f}"


def length(value: float, digits: int = 3) -> str:
    """A length [m] in m, mm, um or nm, with ``digits`` significant digits: ``8.81 um``; below a
    picometre (numerically zero here) in metres, ``6.7e-16 m``."""
    if not math.isfinite(value):
        return "n/a"
    size = abs(value)
    if size == 0:
        return "0 m"
    if size < 1e-12:
        return f"{value:.1e} m"
    for factor, unit in _LENGTH_UNITS:
        if size * factor >= 1.0 or unit == "nm":
            return f"{significant(value * factor, digits)} {unit}"
    raise AssertionError("unreachable")  # pragma: no cover


def fixed(value: float, decimals: int, unit: str = "") -> str:
    """``value`` to ``decimals`` decimals, without a negative zero, with its unit."""
    if not math.isfinite(value):
        return "n/a"
    text = f"{value:.{decimals}f}"
    if text.lstrip("-").strip("0.") == "":
        text = text.lstrip("-")
    return f"{text} {unit}".rstrip()


def seconds(value: float) -> str:
    """A duration [s]: ``0.27 s``, ``26 s``, ``2 min 10 s``."""
    if value < 60:
        return f"{significant(value, 2)} s"
    minutes, rest = divmod(round(value), 60)
    return f"{minutes} min {rest} s"
