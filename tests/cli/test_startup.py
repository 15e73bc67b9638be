"""Start-up: ``deltatol --help`` and ``import deltatol`` load none of the heavy libraries.

Building the command line's parser must not import numpy, Pinocchio, scipy, xacro, pint or
matplotlib (each command imports what it needs when it runs), and ``deltatol/__init__.py``
imports ``Robot``, ``load`` and ``describe`` on first access. Timing is not asserted here (the
machine may be loaded): ``benchmarks/bench_startup.py`` measures it. Subprocesses run with
``-P`` so that ``import deltatol`` is the installed copy (see ``.ci/run``).
"""

from __future__ import annotations

import subprocess
import sys

import pytest

import deltatol

HEAVY = {"numpy", "pinocchio", "scipy", "xacro", "pint", "matplotlib"}


def _imported_modules(code: str) -> set[str]:
    """Names of the modules ``python -X importtime -c code`` imports, read from its stderr."""
    result = subprocess.run(
        [sys.executable, "-P", "-X", "importtime", "-c", code], capture_output=True, text=True, check=True
    )
    # lines are "import time: <self us> | <cumulative us> | <indented module name>"
    names = {
        line.rsplit("|", 1)[1].strip()
        for line in result.stderr.splitlines()
        if line.startswith("import time:") and line.count("|") == 2
    }
    names.discard("imported package")  # the header line
    assert "deltatol" in names, result.stderr[-2000:]  # the output is what we think it is
    return names


@pytest.mark.parametrize(
    "code",
    [
        "import deltatol.cli; deltatol.cli.build_parser().format_help()",
        "import deltatol, deltatol.errors; deltatol.bundled_robots(); deltatol.UnknownRobotError",
    ],
    ids=["cli-help", "import-deltatol"],
)
def test_heavy_libraries_are_not_imported(code: str) -> None:
    names = _imported_modules(code)
    assert "deltatol.kinematics.robot" not in names and "deltatol.description.models" not in names
    assert not {name.split(".")[0] for name in names} & HEAVY, sorted(n for n in names if n.split(".")[0] in HEAVY)


def test_importtime_parsing_sees_the_heavy_libraries() -> None:
    # the negative test above is only worth something if the parser catches a heavy import
    assert {"numpy", "xacro"} <= {name.split(".")[0] for name in _imported_modules("import deltatol; deltatol.load")}


@pytest.mark.slow
@pytest.mark.parametrize("name", deltatol.__all__)
def test_every_public_name_imports_from_a_fresh_interpreter(name: str) -> None:
    code = (
        f"import deltatol; from deltatol import {name}; "
        f"assert {name} is getattr(deltatol, {name!r}); assert {name!r} in dir(deltatol)"
    )
    subprocess.run([sys.executable, "-P", "-c", code], check=True)


def test_star_import_and_lazy_attributes() -> None:
    namespace: dict[str, object] = {}
    exec("from deltatol import *", namespace)
    assert set(deltatol.__all__) <= set(namespace)
    assert deltatol.load is namespace["load"] and deltatol.Robot is namespace["Robot"]
    assert deltatol.bundled_robots is deltatol.description.bundled.bundled_robots  # a submodule by attribute
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        deltatol.no_such_name  # noqa: B018


@pytest.mark.parametrize(
    ("args", "shown"),
    [(["--help"], "analyze"), (["analyze", "--help"], "delta_revolute")],  # ROBOT's help names the bundled models
    ids=["help", "analyze-help"],
)
def test_help_exits_0(args: list[str], shown: str) -> None:
    result = subprocess.run(
        [sys.executable, "-P", "-m", "deltatol.cli", *args], capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("usage: deltatol") and shown in result.stdout
