"""What deviates and where: tolerance specifications (:mod:`.spec`, from :mod:`.bounds`,
:mod:`.items` and :mod:`.toml_file`), workspaces, variants."""

from __future__ import annotations

import importlib
import importlib.util
import warnings
from typing import Any


def __getattr__(name: str) -> Any:
    """The names of the 0.1 module ``deltatol.tolerance``, now in ``spec``: a DeprecationWarning, then
    the name. A submodule of this package is imported as usual, without one."""
    if name.startswith("__") or importlib.util.find_spec(f"{__name__}.{name}") is not None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module("deltatol.tolerance.spec"), name)  # AttributeError if it never was
    warnings.warn(
        f"deltatol.tolerance.{name} is now deltatol.tolerance.spec.{name}; the old path goes in the next release",
        DeprecationWarning,
        stacklevel=2,
    )
    globals()[name] = value  # warned once: ``from x import name`` looks a name up twice
    return value
