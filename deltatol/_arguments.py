"""The types of the public API's description arguments, checked at its edge.

Python takes a wrong type literally: ``package_paths="/tmp"`` iterates per character (so ``/``
becomes a package folder) and ``trusted="false"`` is truthy (so xacro's own evaluator runs). Every
public function taking these arguments (``load``, ``describe``, ``expand``, the package search
paths) checks them here, and refuses a wrong type with :class:`InvalidParameterError` naming the
argument, the value and what is expected.
"""

from __future__ import annotations

import argparse
import numbers
import os
import re
from collections.abc import Mapping
from pathlib import Path

from deltatol.errors import InvalidParameterError

#: the one number grammar for a typed number or a CSV cell (ASCII digits only: ``float()`` would
#: also take other scripts' digits, underscores, inf and nan); defined in this light module because
#: the command line's parser uses it before numpy is imported; ``units.NUMBER`` is this one
NUMBER = r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
#: a whole number as a person types one: ASCII digits with an optional sign (``int()`` would also
#: take other scripts' digits, such as fullwidth ones, and underscores: ``1_0`` is 10)
_WHOLE = re.compile(r"^\s*[-+]?[0-9]+\s*$")
_REAL = re.compile(rf"^\s*{NUMBER}\s*$")


def brief(value: object) -> object:
    text = repr(value)
    return value if len(text) <= 80 else text[:77] + "..."


def path_list(value: object, name: str = "package_paths") -> tuple[Path, ...]:
    """``value`` as folder paths: a list or tuple of ``str`` / ``os.PathLike`` (a bare str or
    bytes, which would be iterated per character, is refused)."""
    if isinstance(value, str | bytes | os.PathLike):
        raise InvalidParameterError(
            name,
            brief(value),
            f"a list of folder paths is expected, not one {type(value).__name__}; write [{value!r}]",
        )
    if not isinstance(value, list | tuple):
        raise InvalidParameterError(
            name,
            brief(value),
            f"a list or tuple of folder paths (str or pathlib.Path) is expected, not a {type(value).__name__}",
        )
    for item in value:
        if not isinstance(item, str | os.PathLike) or isinstance(item, bytes) or item == "":
            raise InvalidParameterError(
                name, brief(value), f"item {item!r} is not a folder path (a non-empty str or pathlib.Path)"
            )
    return tuple(Path(os.fspath(item)) for item in value)


def flag(value: object, name: str) -> bool:
    """``value`` if it is a real ``bool`` (``"false"`` is a non-empty string, so truthy)."""
    if not isinstance(value, bool):
        raise InvalidParameterError(name, brief(value), f"True or False is expected, not a {type(value).__name__}")
    return value


def tool_frame(value: object, name: str = "tool_frame") -> str | None:
    """``value`` if it is a frame name (``str``) or None."""
    if value is not None and not isinstance(value, str):
        raise InvalidParameterError(
            name, brief(value), f"a frame name (str) or None is expected, not a {type(value).__name__}"
        )
    return value


def lock(value: object, name: str = "lock") -> dict[str, float | str]:
    """``value`` as a dict of joint name (``str``) -> value (a number [rad or m], or a string with
    a unit); None is an empty lock."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise InvalidParameterError(
            name, brief(value), f"a mapping of joint name -> value is expected, not a {type(value).__name__}"
        )
    out: dict[str, float | str] = {}
    for key, item in value.items():
        if not isinstance(key, str):
            raise InvalidParameterError(name, brief(value), f"joint name {key!r} is not a str")
        if isinstance(item, bool) or not isinstance(item, numbers.Real | str):
            raise InvalidParameterError(
                key, brief(item), "a locked joint's value is a number [rad or m] or a string with a unit ('30deg')"
            )
        out[key] = item if isinstance(item, str) else float(item)
    return out


def whole(text: str) -> int:
    """An argparse ``type``: a typed whole number in ASCII digits (``argparse.ArgumentTypeError``,
    one usage line naming the option, for ``1_0``, a fullwidth 3, ``1.5``, text)."""
    if not _WHOLE.match(text):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a whole number: write ASCII digits with an optional sign, e.g. 21 "
            "(not 1_000, 1e3 or other scripts' digits)"
        )
    return int(text)


def real(text: str) -> float:
    """An argparse ``type``: a typed number in the one grammar (``units.NUMBER``), finite."""
    value = float(text) if _REAL.match(text) else float("nan")
    if value != value or value in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a finite number: write ASCII digits with an optional sign, decimal point and "
            "exponent, e.g. 0.5 or 1e-3 (not inf, nan, 1_000 or other scripts' digits)"
        )
    return value


def file_path(value: object, name: str = "path") -> Path:
    """``value`` as a file path: a non-empty ``str`` or ``os.PathLike`` (an int would be taken as
    a file descriptor by ``open``, bytes as a raw name)."""
    if not isinstance(value, str | os.PathLike) or isinstance(value, bytes) or value == "":
        raise InvalidParameterError(
            name,
            brief(value),
            f"a file path (a non-empty str or pathlib.Path) is expected, not a {type(value).__name__}",
        )
    return Path(os.fspath(value))


def instance(value: object, kind: type, name: str, hint: str) -> None:
    """Refuse ``value`` unless it is a ``kind`` (``hint`` says where one comes from, e.g.
    ``robot.description``): a wrong object would fail later with an AttributeError."""
    if not isinstance(value, kind):
        raise InvalidParameterError(
            name,
            brief(value),
            f"a {kind.__module__}.{kind.__name__} is expected ({hint}), not a {type(value).__name__}",
        )


#: the longest xacro argument value and link or group name taken (real ones are a few words)
MAX_NAME_CHARS = 4096


def _text(item: object, name: str, what: str, shown: object) -> str:
    """``item`` if it is a ``str`` of at most :data:`MAX_NAME_CHARS` characters that UTF-8 can
    write (not a command line's undecodable bytes), without NUL."""
    if not isinstance(item, str):
        raise InvalidParameterError(name, brief(shown), f"{what} must be a str, not a {type(item).__name__}")
    if len(item) > MAX_NAME_CHARS:
        raise InvalidParameterError(name, brief(shown), f"{what} is longer than {MAX_NAME_CHARS} characters")
    try:
        item.encode("utf-8")
    except UnicodeEncodeError:
        raise InvalidParameterError(name, brief(shown), f"{what} is not valid UTF-8 text") from None
    if "\x00" in item:
        raise InvalidParameterError(name, brief(shown), f"{what} holds a NUL character")
    return item


def xacro_args(value: object, name: str = "xacro_args") -> tuple[tuple[str, str], ...]:
    """``value`` as xacro arguments: a mapping of argument name (``str``) -> text (``str``, as
    xacro's ``NAME:=VALUE`` gives it; a number is refused, not guessed into text); None is none.
    Returned as (name, text) pairs sorted by name."""
    if value is None:
        return ()
    if isinstance(value, tuple) and all(isinstance(p, tuple) and len(p) == 2 for p in value):
        value = dict(value)  # a Description's own pairs
    if not isinstance(value, Mapping):
        raise InvalidParameterError(
            name,
            brief(value),
            "a mapping of xacro argument name -> text is expected ({'ur_type': 'ur5e'}), "
            f"not a {type(value).__name__}",
        )
    out: dict[str, str] = {}
    for key, item in value.items():
        key = _text(key, name, "an argument name", value)
        if not key.strip() or key != key.strip():
            raise InvalidParameterError(name, brief(value), f"argument name {key!r} is empty or has spaces around it")
        if not isinstance(item, str):
            raise InvalidParameterError(
                key,
                brief(item),
                f"a xacro argument's value is text, as on xacro's command line ('{key}': '{item!r}'), "
                f"not a {type(item).__name__}",
            )
        out[key] = _text(item, key, "a xacro argument's value", item)
    return tuple(sorted(out.items()))


def link_name(value: object, name: str) -> str | None:
    """``value`` if it is a non-empty link or group name (``str``), or None."""
    if value is None:
        return None
    text = _text(value, name, "a name", value)
    if not text.strip():
        raise InvalidParameterError(name, brief(value), "an empty name names nothing")
    return text
