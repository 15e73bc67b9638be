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


#: libraries an ``analyze`` does not use unless asked: scipy.stats (truncated normal tolerances
#: only), trimesh and networkx (pinocchio.visualize's viser viewer), dask (pint's dask arrays;
#: a local cluster imports it itself)
UNUSED_BY_ANALYZE = {"scipy.stats", "trimesh", "networkx", "dask", "viser"}


@pytest.mark.parametrize(
    "code",
    [
        "import deltatol.analysis.engine, deltatol.folders.analysis, deltatol.cli.analyze",
        "from deltatol.units import parse_quantity; parse_quantity('30um', 'length')",
        "from deltatol._environment import import_quietly; import_quietly('pinocchio.visualize', ('trimesh', 'viser'))",
    ],
    ids=["analyze-modules", "units", "pinocchio-visualize"],
)
def test_analyze_does_not_import_what_it_does_not_use(code: str) -> None:
    assert not _loaded(code) & UNUSED_BY_ANALYZE, sorted(_loaded(code) & UNUSED_BY_ANALYZE)


def _loaded(code: str) -> set[str]:
    """The modules in ``sys.modules`` after ``code`` in a fresh interpreter (``-X importtime``
    also lists an import that was refused, so it cannot tell a hidden library from a loaded one)."""
    probe = f"import deltatol; {code}; import sys; print(' '.join(m for m in sys.modules if sys.modules[m]))"
    result = subprocess.run([sys.executable, "-P", "-c", probe], capture_output=True, text=True, check=True)
    return set(result.stdout.split())


def test_the_check_sees_trimesh_through_pinocchio_visualize() -> None:
    # the test above is worth something only if a plain import of pinocchio.visualize brings trimesh
    pytest.importorskip("trimesh")
    assert {"trimesh", "networkx"} <= _loaded("import pinocchio.visualize")


def test_hidden_libraries_import_again_afterwards() -> None:
    code = (
        "import sys; from deltatol._environment import import_quietly; "
        "m = import_quietly('pinocchio.visualize', ('trimesh', 'viser')); assert m.MeshcatVisualizer; "
        "assert 'trimesh' not in sys.modules; import trimesh; assert trimesh.creation"
    )
    pytest.importorskip("trimesh")
    subprocess.run([sys.executable, "-P", "-c", code], check=True)
