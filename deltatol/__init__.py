"""deltatol: how manufacturing tolerances of a robot's links move its tool point.

``Robot``, ``Solution``, ``load`` and ``describe`` (numpy, Pinocchio, xacro) are imported on
first use, through the module ``__getattr__`` below, so ``import deltatol`` and ``deltatol --help``
start fast; the errors and ``bundled_robots`` need none of them and are imported here.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from deltatol.description.bundled import bundled_robots
from deltatol.errors import (
    AssemblyError,
    ClosedFormError,
    DeltatolError,
    DeltatolWarning,
    ExpansionLimitError,
    IdentificationError,
    InvalidParameterError,
    JointLimitError,
    ModelError,
    NonFiniteError,
    NotNumbersError,
    PackageNotFoundError,
    ParameterConflictError,
    RotationError,
    ShapeError,
    ToleranceFileError,
    TooLargeError,
    ToolFrameError,
    UnitError,
    UnknownParameterError,
    UnknownRobotError,
    UnreachableError,
    UnsafeDescriptionError,
)

if TYPE_CHECKING:  # what the lazy names are, for type checkers and editors
    from deltatol.description.models import describe
    from deltatol.kinematics.robot import Robot, Solution, load

__version__ = "0.1.0"

__all__ = [
    "AssemblyError",
    "ClosedFormError",
    "DeltatolError",
    "DeltatolWarning",
    "ExpansionLimitError",
    "IdentificationError",
    "InvalidParameterError",
    "JointLimitError",
    "ModelError",
    "NonFiniteError",
    "NotNumbersError",
    "PackageNotFoundError",
    "ParameterConflictError",
    "Robot",
    "RotationError",
    "ShapeError",
    "Solution",
    "ToleranceFileError",
    "TooLargeError",
    "ToolFrameError",
    "UnitError",
    "UnknownParameterError",
    "UnknownRobotError",
    "UnreachableError",
    "UnsafeDescriptionError",
    "bundled_robots",
    "describe",
    "load",
]

#: public name -> the submodule that defines it, imported on first access
_LAZY = {
    "Robot": "kinematics.robot",
    "Solution": "kinematics.robot",
    "load": "kinematics.robot",
    "describe": "description.models",
}


def __getattr__(name: str) -> Any:
    """``deltatol.load`` and the other heavy names (PEP 562), and any submodule (``deltatol.description.models``)."""
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value  # later look-ups do not come here
        return value
    if not name.startswith("__"):
        try:
            return importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise  # the submodule exists but needs something missing
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
