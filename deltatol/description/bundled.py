"""The bundled robot models, found without importing xacro (``deltatol --help`` lists them)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def robots_dir() -> Path:
    """Folder of the bundled robot descriptions."""
    return Path(str(resources.files("deltatol.robots")))


def bundled_robots() -> list[str]:
    """Names of the bundled models (one folder each, holding ``NAME.urdf.xacro``)."""
    root = robots_dir()
    return sorted(p.name for p in root.iterdir() if (p / f"{p.name}.urdf.xacro").is_file())
