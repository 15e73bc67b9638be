"""The package is ``mypy --strict`` clean (``[tool.mypy]`` in pyproject.toml: strict, files = deltatol)."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.skipif(not (ROOT / "pyproject.toml").is_file(), reason="needs the repository's source")


@pytest.mark.slow
def test_the_package_is_typed_strictly() -> None:
    pytest.importorskip("mypy")
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]
    assert config["strict"] is True
    assert config["files"] == ["deltatol"]
    result = subprocess.run(
        [sys.executable, "-m", "mypy", "--no-incremental", "--cache-dir", "/dev/null"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]


def test_the_wheel_says_it_is_typed() -> None:
    import deltatol

    assert (Path(deltatol.__file__).parent / "py.typed").is_file()
