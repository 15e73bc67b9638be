"""Robot descriptions: xacro expanded without running code, ROS packages, URDF checks, loop
closures.
"""

from __future__ import annotations

import importlib
import importlib.util
import warnings
from typing import Any


def __getattr__(name: str) -> Any:
    """The names of the 0.1 module ``deltatol.description``, now in ``models``: a DeprecationWarning, then
    the name. A submodule of this package is imported as usual, without one."""
    if name.startswith("__") or importlib.util.find_spec(f"{__name__}.{name}") is not None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module("deltatol.description.models"), name)  # AttributeError if it never was
    warnings.warn(
        f"deltatol.description.{name} is now deltatol.description.models.{name}; the old path goes in the next release",
        DeprecationWarning,
        stacklevel=2,
    )
    globals()[name] = value  # warned once: ``from x import name`` looks a name up twice
    return value
