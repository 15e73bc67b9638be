"""deltatol: how manufacturing tolerances of a robot's links move its tool point."""

from .description import bundled_robots, describe
from .errors import (
    AssemblyError,
    DeltatolError,
    InvalidParameterError,
    JointLimitError,
    ModelError,
    NonFiniteError,
    PackageNotFoundError,
    ParameterConflictError,
    ShapeError,
    ToleranceFileError,
    ToolFrameError,
    UnitError,
    UnknownParameterError,
    UnknownRobotError,
    UnreachableError,
)
from .robot import Robot, Solution, load

__version__ = "0.1.0"

__all__ = [
    "AssemblyError",
    "DeltatolError",
    "InvalidParameterError",
    "JointLimitError",
    "ModelError",
    "NonFiniteError",
    "PackageNotFoundError",
    "ParameterConflictError",
    "Robot",
    "ShapeError",
    "Solution",
    "ToleranceFileError",
    "ToolFrameError",
    "UnitError",
    "UnknownParameterError",
    "UnknownRobotError",
    "UnreachableError",
    "bundled_robots",
    "describe",
    "load",
]
