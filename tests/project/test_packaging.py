"""The installed distribution: every subpackage and the bundled robot files are in it, and it runs.

CI (``.ci/run``) installs the built wheel into a fresh environment and sets
DELTATOL_INSTALLED_TEST=1: then ``import deltatol`` must come from that installation, not from
the repository's deltatol/ folder. Elsewhere (an editable install) the same tests check the
files the editable install maps.
"""

from __future__ import annotations

import csv
import importlib
import os
import subprocess
import sys
from importlib import resources
from pathlib import Path

import pytest

import deltatol

REPO = Path(__file__).resolve().parents[2]
INSTALLED = os.environ.get("DELTATOL_INSTALLED_TEST") == "1"


def _subpackages() -> list[str]:
    """Every package of the source tree: deltatol and each folder below it with an __init__.py."""
    names = []
    for init in sorted((REPO / "deltatol").rglob("__init__.py")):
        parts = init.parent.relative_to(REPO).parts
        if all((REPO.joinpath(*parts[: i + 1]) / "__init__.py").is_file() for i in range(len(parts))):
            names.append(".".join(parts))
    return names


@pytest.mark.skipif(not INSTALLED, reason="DELTATOL_INSTALLED_TEST=1 is set by .ci/run, which tests the wheel")
def test_deltatol_comes_from_the_installed_wheel_not_the_repository() -> None:
    location = Path(deltatol.__file__).resolve()
    assert not location.is_relative_to(REPO / "deltatol"), f"deltatol was imported from the source tree: {location}"
    assert not location.is_relative_to(REPO), f"deltatol is installed inside the repository: {location}"
    assert "site-packages" in location.parts
    assert str(REPO) not in sys.path and "" not in sys.path and "." not in sys.path


def test_every_subpackage_is_importable_from_the_distribution() -> None:
    names = _subpackages()
    assert {"deltatol", "deltatol.studies"} <= set(names)
    root = Path(deltatol.__file__).resolve().parent
    for name in names:
        module = importlib.import_module(name)
        if INSTALLED:  # from the installed copy, beside the installed deltatol/__init__.py
            assert Path(module.__file__ or "").resolve().is_relative_to(root), name
    importlib.import_module("deltatol.robots")


def test_the_bundled_robot_files_are_installed() -> None:
    bundled = resources.files("deltatol.robots")
    sources = sorted(
        p.relative_to(REPO / "robots") for p in (REPO / "robots").rglob("*") if p.suffix in (".xacro", ".md")
    )
    assert any(p.parts[0] == "common" for p in sources)  # the shared xacro macros too
    for rel in sources:
        assert bundled.joinpath(*rel.parts).is_file(), f"robots/{rel} is not in the distribution"
    for name in deltatol.bundled_robots():
        assert bundled.joinpath(name, f"{name}.urdf.xacro").is_file()
    assert set(deltatol.bundled_robots()) >= {"delta_revolute", "delta_prismatic", "abb_irb2600", "kuka_kr6"}


@pytest.mark.slow
def test_the_installed_command_runs_a_study(tmp_path: Path) -> None:
    """The ``deltatol`` script of this environment, outside the source tree, runs the smallest study."""
    script = Path(sys.executable).with_name("deltatol")
    assert script.is_file(), f"no deltatol script beside {sys.executable}: is the package installed?"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = tmp_path / "kuka"
    args = ["study", "serial-links", "kuka_kr6", "--points", "2", "--link-samples", "11", "--no-xlsx"]
    done = subprocess.run(
        [str(script), *args, "--quiet", "--out", str(out)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    assert "ranking d1, d4, a2" in done.stdout
    with open(out / "deviations.csv") as handle:
        assert len(list(csv.reader(handle))) == 1 + 2 * 6 * 11
    assert (out / "link_deviations.png").read_bytes()[:4] == b"\x89PNG"
