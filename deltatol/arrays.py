"""Checks that turn user arrays into well-shaped, finite float arrays, and user counts and seeds
into checked integers."""

from __future__ import annotations

import itertools
from decimal import Decimal
from numbers import Real

import numpy as np

from deltatol.errors import InvalidParameterError, ModelError, NonFiniteError, NotNumbersError, ShapeError
from deltatol.limits import FLOAT, check_rows

#: floats per row a batched call keeps besides its input (results, temporaries) when it does not
#: say: an upper estimate for the light per-row results (a point, a configuration)
ROW_FLOATS = 64


def as_rows(
    values: object, width: int, what: str, *, row_bytes: float | None = None, row_seconds: float = 0.0
) -> tuple[np.ndarray, bool]:
    """``values`` as a float (N, width) array, and whether a single (width,) row was given.

    The batch's size is checked before any work (:func:`check_batch`): ``row_bytes`` [bytes] of
    arrays (default :data:`ROW_FLOATS` floats and the row itself) and ``row_seconds`` [s] of work
    per row.

    Raises ``NotNumbersError`` (naming the value) for what is not real numbers: a string, bools,
    complex values, None or other objects, rows of different lengths; ``ShapeError`` for another
    shape; ``NonFiniteError`` naming the rows with NaN or infinity; ``TooLargeError`` for a batch
    over the limits (``deltatol.limits``).
    """
    arr = real_array(values, what, f"({width},) or (N, {width})")
    original = tuple(arr.shape)
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] == 0:
        raise ShapeError(what, original, f"({width},) or (N, {width}) with N >= 1")
    check_batch(arr.shape[0], width, what, row_bytes, row_seconds)
    bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
    if bad.size:
        raise NonFiniteError(what, bad.tolist())
    return arr, single


def check_batch(rows: int, width: int, what: str, row_bytes: float | None = None, row_seconds: float = 0.0) -> None:
    """Refuse (``TooLargeError``, with the estimate and the limit) a batch of ``rows`` rows of
    ``width`` numbers whose arrays, ``row_bytes`` [bytes] per row (default :data:`ROW_FLOATS`
    floats and the row), or whose work, ``row_seconds`` [s] per row, would pass the limits of
    ``deltatol.limits``: the one size rule of every batched entry point (``as_rows`` applies it)."""
    per_row = FLOAT * (ROW_FLOATS + width) if row_bytes is None else row_bytes
    check_rows(rows, what, per_row, row_seconds)


def real_array(values: object, what: str, expected: str) -> np.ndarray:
    """``values`` as a float array of any shape; ``NotNumbersError`` for what is not real numbers
    (``expected`` describes the shape wanted, for the message)."""
    if values is None:
        raise NotNumbersError(what, values, "None, not numbers", expected)
    if isinstance(values, (str, bytes)):
        raise NotNumbersError(what, values, "a string, not numbers (give numbers in SI: rad or m)", expected)
    try:
        raw = np.asarray(values)
    except (TypeError, ValueError):
        raise NotNumbersError(what, values, "not an array (rows of different lengths?)", expected) from None
    kind = raw.dtype.kind
    reasons = {
        "b": "bools, not numbers",
        "c": "complex, not real numbers",
        "U": "strings, not numbers (give numbers in SI: rad or m)",
        "S": "bytes, not numbers",
        "M": "dates, not numbers",
        "m": "time spans, not numbers",
        "V": "not numbers",
    }
    if kind in reasons:
        raise NotNumbersError(what, values, reasons[kind], expected)
    if kind == "O":
        for item in raw.flat:
            if isinstance(item, (bool, np.bool_)) or not isinstance(item, (Real, Decimal, np.integer, np.floating)):
                raise NotNumbersError(what, values, f"not all real numbers ({item!r} among them)", expected)
    try:
        return np.asarray(raw, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise NotNumbersError(what, values, "not real numbers", expected) from None


def check_count(value: object, what: str, minimum: int = 1) -> int:
    """``value`` as an int >= ``minimum`` (a bool or a float is refused: ``2.5`` samples mean nothing)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidParameterError(what, value, f"must be a whole number >= {minimum}")
    return int(value)


def check_seed(value: object, what: str = "seed") -> int:
    """A random seed: a whole number >= 0 (numpy's generators take no negative seeds)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 0:
        raise InvalidParameterError(what, value, "a seed is a whole number >= 0")
    return int(value)


def three_numbers(text: str, what: str) -> list[float]:
    """The three numbers of a URDF attribute such as ``xyz="0 0 0.1"`` (``what`` names it in errors)."""
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    if len(values) != 3:
        hint = " (URDF values are bare SI numbers, without units)" if any(c.isalpha() for c in text) else ""
        raise ModelError(f"{what} needs three numbers, got {text!r}{hint}")
    return values


def all_corners(k: int) -> np.ndarray:
    """(2^k, k) every sign vector of a k-dimensional box's corners."""
    return np.array(list(itertools.product((-1.0, 1.0), repeat=k)))
