"""Checks that turn user arrays into well-shaped, finite float arrays."""

from __future__ import annotations

import numpy as np

from .errors import ModelError, NonFiniteError, ShapeError


def as_rows(values: object, width: int, what: str) -> tuple[np.ndarray, bool]:
    """``values`` as a float (N, width) array, and whether a single (width,) row was given."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(what, (), f"numbers of shape ({width},) or (N, {width})") from None
    original = tuple(arr.shape)
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] == 0:
        raise ShapeError(what, original, f"({width},) or (N, {width}) with N >= 1")
    bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
    if bad.size:
        raise NonFiniteError(what, bad.tolist())
    return arr, single


def three_numbers(text: str, what: str) -> list[float]:
    """The three numbers of a URDF attribute such as ``xyz="0 0 0.1"`` (``what`` names it in errors)."""
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    if len(values) != 3:
        raise ModelError(f"{what} needs three numbers, got {text!r}")
    return values
