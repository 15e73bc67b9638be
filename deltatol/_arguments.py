"""The types of the public API's description arguments, checked at its edge.

Python takes a wrong type literally: ``package_paths="/tmp"`` iterates per character (so ``/``
becomes a package folder) and ``trusted="false"`` is truthy (so xacro's own evaluator runs). Every
public function taking these arguments (``load``, ``describe``, ``expand``, the package search
paths) checks them here, and refuses a wrong type with :class:`InvalidParameterError` naming the
argument, the value and what is expected.
"""

from __future__ import annotations

import numbers
import os
from collections.abc import Mapping
from pathlib import Path

from ._bundled import bundled_robots
from .errors import InvalidParameterError, UnknownRobotError


def _brief(value: object) -> object:
    text = repr(value)
    return value if len(text) <= 80 else text[:77] + "..."


def path_list(value: object, name: str = "package_paths") -> tuple[Path, ...]:
    """``value`` as folder paths: a list or tuple of ``str`` / ``os.PathLike`` (a bare str or
    bytes, which would be iterated per character, is refused)."""
    if isinstance(value, str | bytes | os.PathLike):
        raise InvalidParameterError(
            name,
            _brief(value),
            f"a list of folder paths is expected, not one {type(value).__name__}; write [{value!r}]",
        )
    if not isinstance(value, list | tuple):
        raise InvalidParameterError(
            name,
            _brief(value),
            f"a list or tuple of folder paths (str or pathlib.Path) is expected, not a {type(value).__name__}",
        )
    for item in value:
        if not isinstance(item, str | os.PathLike) or isinstance(item, bytes) or item == "":
            raise InvalidParameterError(
                name, _brief(value), f"item {item!r} is not a folder path (a non-empty str or pathlib.Path)"
            )
    return tuple(Path(os.fspath(item)) for item in value)


def flag(value: object, name: str) -> bool:
    """``value`` if it is a real ``bool`` (``"false"`` is a non-empty string, so truthy)."""
    if not isinstance(value, bool):
        raise InvalidParameterError(name, _brief(value), f"True or False is expected, not a {type(value).__name__}")
    return value


def tool_frame(value: object, name: str = "tool_frame") -> str | None:
    """``value`` if it is a frame name (``str``) or None."""
    if value is not None and not isinstance(value, str):
        raise InvalidParameterError(
            name, _brief(value), f"a frame name (str) or None is expected, not a {type(value).__name__}"
        )
    return value


def lock(value: object, name: str = "lock") -> dict[str, float | str]:
    """``value`` as a dict of joint name (``str``) -> value (a number [rad or m], or a string with
    a unit); None is an empty lock."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise InvalidParameterError(
            name, _brief(value), f"a mapping of joint name -> value is expected, not a {type(value).__name__}"
        )
    out: dict[str, float | str] = {}
    for key, item in value.items():
        if not isinstance(key, str):
            raise InvalidParameterError(name, _brief(value), f"joint name {key!r} is not a str")
        if isinstance(item, bool) or not isinstance(item, numbers.Real | str):
            raise InvalidParameterError(
                key, _brief(item), "a locked joint's value is a number [rad or m] or a string with a unit ('30deg')"
            )
        out[key] = item if isinstance(item, str) else float(item)
    return out


def description_name(value: object) -> str | os.PathLike[str]:
    """``value`` if it is a bundled model's name or a file path (``str`` or ``os.PathLike``),
    else UnknownRobotError naming it and the bundled models."""
    if not isinstance(value, str | os.PathLike) or isinstance(value, bytes):
        raise UnknownRobotError(str(_brief(value)), bundled_robots())
    return value
