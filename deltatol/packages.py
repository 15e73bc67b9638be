"""Temporary stand-in (replaced by the package-lookup module)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from .errors import DeltatolError


class PackageNotFoundError(DeltatolError):
    pass


def search_paths(extra: Sequence[str | Path] = ()) -> list[Path]:
    paths = [Path(p) for p in extra]
    paths += [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    paths += [Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return paths


def find_package(name: str, paths: Sequence[Path]) -> Path:
    for p in paths:
        if (p / name).is_dir():
            return p / name
    raise PackageNotFoundError(f"package {name!r} not found in {', '.join(map(str, paths)) or '(no folders)'}")
