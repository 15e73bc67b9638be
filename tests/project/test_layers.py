"""The import graph holds its shape: no cycle, no upward import, no private name across packages.

``tools/check_layers.py`` measures the graph from the source (every import, also inside functions
and under TYPE_CHECKING); these tests fail when a change breaks a rule, and check the checker on a
graph made to break each rule.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TOOL = ROOT / "tools" / "check_layers.py"
pytestmark = pytest.mark.skipif(not (ROOT / "deltatol").is_dir(), reason="needs the repository's source")


def _load_tool():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("check_layers", TOOL)
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_the_package_has_no_cycle_no_upward_and_no_private_import() -> None:
    result = subprocess.run([sys.executable, "-P", str(TOOL), "--json"], capture_output=True, text=True, check=False)
    facts = json.loads(result.stdout)
    assert facts["cycles"] == []
    assert facts["upward"] == []
    assert facts["private"] == []
    assert result.returncode == 0
    assert facts["layers"]["kinematics"] and facts["layers"]["analysis"] and facts["layers"]["cli"]


@pytest.mark.slow
def test_no_module_is_over_the_size_limit() -> None:
    facts = _load_tool().report()
    too_long = {m: n for m, n in facts["lines"].items() if n > 650}
    assert too_long == {}


@pytest.mark.parametrize(
    ("files", "kind"),
    [
        ({"kinematics/a.py": "from deltatol.analysis import b\n", "analysis/b.py": ""}, "upward"),
        (
            {
                "kinematics/a.py": "def f():\n    from deltatol.kinematics import b\n",
                "kinematics/b.py": (
                    "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from deltatol.kinematics import a\n"
                ),
            },
            "cycles",
        ),
        (
            {"analysis/a.py": "from deltatol.kinematics.b import _hidden\n", "kinematics/b.py": "_hidden = 1\n"},
            "private",
        ),
    ],
)
def test_the_checker_finds_each_kind_of_break(tmp_path: Path, files: dict[str, str], kind: str) -> None:
    tool = _load_tool()
    package = tmp_path / "deltatol"
    for folder in ("", "kinematics", "analysis"):
        (package / folder).mkdir(parents=True, exist_ok=True)
        (package / folder / "__init__.py").write_text("")
    for name, text in files.items():
        (package / name).write_text(text)
    tool.PACKAGE = package
    facts = tool.report()
    assert facts[kind], facts
    others = {"upward", "cycles", "private"} - {kind}
    assert all(facts[k] == [] for k in others), facts
