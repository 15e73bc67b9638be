"""deltatol: how manufacturing tolerances of a robot's links move its tool point.

Load a robot, state its tolerances and a workspace, then ask:

```python
import deltatol
robot = deltatol.load("delta_revolute")  # a bundled name, a URDF or a xacro, package://PKG/PATH
spec = deltatol.ToleranceSpec.parse(["upper_arm_?=50um"], robot.description)
poses = deltatol.joint_grid(robot, counts=5)  # or cartesian_grid, ...
result = deltatol.analyze(robot, spec, poses.q[poses.ok])
result.worst.error.max()  # the worst tool-point error [m]
```

A ROS description takes its xacro arguments, a base link and an SRDF group:
``deltatol.load("ur_description/urdf/ur.urdf.xacro", xacro_args={"ur_type": "ur5e", "name": "ur"})``,
``deltatol.load("tiago.urdf", base="torso_lift_link")``, ``deltatol.load("panda.urdf", srdf="panda.srdf",
group="arm")``.

``allocate`` finds the loosest tolerances that meet a requirement, ``compensate`` the joint commands
that take an as-built robot's error back, ``identify`` the as-built parameters from measured tool
positions. Lengths are in metres and angles in radians inside; strings with units (``"50um"``,
``"0.01deg"``) are accepted wherever a person types a value. Every error is a ``DeltatolError``.

The heavy names (numpy, Pinocchio, xacro) are imported on first use through the module
``__getattr__`` below, so ``import deltatol`` and ``deltatol --help`` start fast.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from deltatol import _moved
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

_moved.install()  # the paths of 0.1 (deltatol.workspace, ...), deprecated

if TYPE_CHECKING:  # what the lazy names are, for type checkers and editors
    from deltatol.analysis.allocation import Allocation, CostModel, FreeParameter, Requirement, allocate
    from deltatol.analysis.calibration import Identification, identify
    from deltatol.analysis.compensation import Compensation, compensate
    from deltatol.analysis.contributions import Contributions
    from deltatol.analysis.engine import Analysis, analyze
    from deltatol.analysis.statistics import Moments, Probability
    from deltatol.description.models import Description, describe
    from deltatol.kinematics.robot import Robot, Solution, load
    from deltatol.tolerance.spec import Tolerance, ToleranceSpec
    from deltatol.tolerance.workspace import Workspace, cartesian_grid, joint_grid
    from deltatol.tolerance.workspace import from_csv as workspace_from_csv

__version__ = "0.1.0"

__all__ = [
    "Allocation",
    "Analysis",
    "AssemblyError",
    "ClosedFormError",
    "Compensation",
    "Contributions",
    "CostModel",
    "DeltatolError",
    "DeltatolWarning",
    "Description",
    "ExpansionLimitError",
    "FreeParameter",
    "Identification",
    "IdentificationError",
    "InvalidParameterError",
    "JointLimitError",
    "ModelError",
    "Moments",
    "NonFiniteError",
    "NotNumbersError",
    "PackageNotFoundError",
    "ParameterConflictError",
    "Probability",
    "Requirement",
    "Robot",
    "RotationError",
    "ShapeError",
    "Solution",
    "Tolerance",
    "ToleranceFileError",
    "ToleranceSpec",
    "TooLargeError",
    "ToolFrameError",
    "UnitError",
    "UnknownParameterError",
    "UnknownRobotError",
    "UnreachableError",
    "UnsafeDescriptionError",
    "Workspace",
    "allocate",
    "analyze",
    "bundled_robots",
    "cartesian_grid",
    "compensate",
    "describe",
    "identify",
    "joint_grid",
    "load",
    "workspace_from_csv",
]

#: public name -> (submodule, name there), imported on first access
_LAZY: dict[str, tuple[str, str]] = {
    "Robot": ("kinematics.robot", "Robot"),
    "Solution": ("kinematics.robot", "Solution"),
    "load": ("kinematics.robot", "load"),
    "Description": ("description.models", "Description"),
    "describe": ("description.models", "describe"),
    "Tolerance": ("tolerance.spec", "Tolerance"),
    "ToleranceSpec": ("tolerance.spec", "ToleranceSpec"),
    "Workspace": ("tolerance.workspace", "Workspace"),
    "joint_grid": ("tolerance.workspace", "joint_grid"),
    "cartesian_grid": ("tolerance.workspace", "cartesian_grid"),
    "workspace_from_csv": ("tolerance.workspace", "from_csv"),
    "Analysis": ("analysis.engine", "Analysis"),
    "analyze": ("analysis.engine", "analyze"),
    "Moments": ("analysis.statistics", "Moments"),
    "Probability": ("analysis.statistics", "Probability"),
    "Contributions": ("analysis.contributions", "Contributions"),
    "Allocation": ("analysis.allocation", "Allocation"),
    "CostModel": ("analysis.allocation", "CostModel"),
    "FreeParameter": ("analysis.allocation", "FreeParameter"),
    "Requirement": ("analysis.allocation", "Requirement"),
    "allocate": ("analysis.allocation", "allocate"),
    "Compensation": ("analysis.compensation", "Compensation"),
    "compensate": ("analysis.compensation", "compensate"),
    "Identification": ("analysis.calibration", "Identification"),
    "identify": ("analysis.calibration", "identify"),
}


def __getattr__(name: str) -> Any:
    """``deltatol.load`` and the other heavy names (PEP 562), and any submodule (``deltatol.description.models``)."""
    if name in _LAZY:
        module, attribute = _LAZY[name]
        value = getattr(importlib.import_module(f".{module}", __name__), attribute)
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
