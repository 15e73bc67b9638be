"""Every script in scripts/ runs on its bundled defaults (they are the documentation users copy)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPTS = sorted((Path(__file__).parents[1] / "scripts").glob("*.py"))
SMALL = {"tolerance_third_party_arm.py": ["--poses", "200"]}


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.stem for s in SCRIPTS])
def test_script_runs(script: Path, tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-P", str(script), "--out", str(tmp_path / "out"), *SMALL.get(script.name, [])],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "out").is_dir()
    print(done.stdout)


def test_variants_script_reads_back_in_plain_pinocchio(tmp_path: Path) -> None:
    script = next(s for s in SCRIPTS if s.name == "monte_carlo_variants_in_pinocchio.py")
    done = subprocess.run(
        [sys.executable, "-P", str(script), "--out", str(tmp_path / "v"), "--n", "5"], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-3000:]
    difference = float(done.stdout.strip().rsplit(" ", 2)[-2])
    assert difference < 1e-12
