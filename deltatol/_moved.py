"""The module paths of deltatol 0.1 before its redesign into layer packages, kept for one release.

``import deltatol.workspace`` (and ``from deltatol import workspace``) still work and give the
module at its new path (``deltatol.tolerance.workspace``), with a ``DeprecationWarning`` that names
the new path. The aliases go in the next release.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import warnings
from collections.abc import Callable, Sequence
from types import ModuleType
from typing import Any

#: old module path -> new module path
MOVED: dict[str, str] = {
    f"deltatol.{old}": f"deltatol.{new}"
    for old, new in {
        "user_files": "io.user_files",
        "output": "io.output",
        "measurements": "io.measurements",
        "xacro_sandbox": "description.xacro_sandbox",
        "packages": "description.packages",
        "structure": "description.structure",
        "urdf_checks": "description.urdf_checks",
        "robot": "kinematics.robot",
        "loop_solver": "kinematics.loop_solver",
        "closed_form": "kinematics.closed_form",
        "rod_platform": "kinematics.rod_platform",
        "assembly": "kinematics.assembly",
        "parameter_jacobian": "kinematics.parameter_jacobian",
        "sensitivity": "kinematics.indices",
        "workspace": "tolerance.workspace",
        "variants": "tolerance.variants",
        "worst_case": "analysis.corners.zonotope",
        "largest_corner": "analysis.corners.largest",
        "corner_search": "analysis.corners.search",
        "calibration": "analysis.calibration",
        "distributed": "analysis.distributed",
        "plots": "view.plots",
        "analysis_plots": "view.analysis_plots",
        "allocation_plots": "view.allocation_plots",
        "visualization": "view.visualization",
        "analysis_report": "view.analysis_report",
        "scenes": "folders.scenes",
        "analysis_files": "folders.analysis",
        "allocation_files": "folders.allocation",
        "study_files": "folders.studies",
        "report": "folders.reproduce",
    }.items()
}


class _Alias(importlib.abc.Loader):
    """Loads an old path as the module at its new path (the import system takes what the loader
    leaves in ``sys.modules``), warning once per import."""

    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType | None:
        return None

    def exec_module(self, module: ModuleType) -> None:
        warnings.warn(
            f"{module.__name__} is now {self.new}; the old path goes in the next release",
            DeprecationWarning,
            stacklevel=2,
        )
        sys.modules[module.__name__] = importlib.import_module(self.new)


class MovedFinder(importlib.abc.MetaPathFinder):
    """Finds the old paths of :data:`MOVED` and nothing else."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        new = MOVED.get(fullname)
        return None if new is None else importlib.util.spec_from_loader(fullname, _Alias(new))


def install() -> None:
    """Put the finder on ``sys.meta_path`` once."""
    if not any(isinstance(finder, MovedFinder) for finder in sys.meta_path):
        sys.meta_path.append(MovedFinder())


def old_names(package: str, module: str) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``package``, a 0.1 module that is now a package: a name of the
    old module comes from ``package.module`` with one DeprecationWarning; a submodule of the
    package is imported as usual, without one."""

    def look_up(name: str) -> Any:
        if name.startswith("__") or importlib.util.find_spec(f"{package}.{name}") is not None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)  # AttributeError if it never was
        warnings.warn(
            f"{package}.{name} is now {package}.{module}.{name}; the old path goes in the next release",
            DeprecationWarning,
            stacklevel=2,
        )
        setattr(sys.modules[package], name, value)  # warned once: ``from x import name`` looks a name up twice
        return value

    return look_up
