"""The catalogue: every module's cases()."""

from __future__ import annotations

import importlib

MODULES = ["c_desc", "c_xacro", "c_options", "c_files", "c_output", "c_commands", "c_api", "c_proc", "c_ros"]


def all_cases():
    out = []
    for name in MODULES:
        try:
            mod = importlib.import_module(f"cases.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"cases.{name}":
                continue
            raise
        out.extend(mod.cases())
    return out
