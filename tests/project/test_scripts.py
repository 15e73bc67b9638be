"""Every script in scripts/ runs on its bundled defaults (they are the documentation users copy)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPTS = sorted((Path(__file__).parents[2] / "scripts").glob("*.py"))
SMALL = {"tolerance_third_party_arm.py": ["--poses", "200"]}


#: scripts with a test of their own below (each is run once)
OWN_TESTS = {"compensate_from_measurements.py", "analyse_own_delta.py"}
GENERIC = [s for s in SCRIPTS if s.name not in OWN_TESTS]


@pytest.mark.slow
@pytest.mark.parametrize("script", GENERIC, ids=[s.stem for s in GENERIC])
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


@pytest.mark.slow
def test_variants_script_reads_back_in_plain_pinocchio(tmp_path: Path) -> None:
    script = next(s for s in SCRIPTS if s.name == "monte_carlo_variants_in_pinocchio.py")
    done = subprocess.run(
        [sys.executable, "-P", str(script), "--out", str(tmp_path / "v"), "--n", "5"], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-3000:]
    difference = float(done.stdout.strip().rsplit(" ", 2)[-2])
    assert difference < 1e-12


@pytest.mark.slow
def test_compensation_script_takes_back_most_of_the_error(tmp_path: Path) -> None:
    """Checked on the hidden true robot (not the identified one): the compensated commands leave
    under a tenth of the error, and the measurement file is the one calibrate reads."""
    script = next(s for s in SCRIPTS if s.name == "compensate_from_measurements.py")
    done = subprocess.run(
        [sys.executable, "-P", str(script), "--out", str(tmp_path / "c")], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-3000:]
    line = next(x for x in done.stdout.splitlines() if "before and" in x)
    before = float(line.split("is ")[1].split(" um")[0])
    after = float(line.split("before and ")[1].split(" um")[0])
    assert after < 0.1 * before
    header = (tmp_path / "c" / "measurements.csv").read_text().splitlines()[0]
    assert header == "motor_1_deg,motor_2_deg,motor_3_deg,x_mm,y_mm,z_mm"


@pytest.mark.slow
def test_own_delta_script_runs_outside_the_repository(tmp_path: Path) -> None:
    """The copied xacro includes the installed leg macros from a folder outside the repository."""
    script = next(s for s in SCRIPTS if s.name == "analyse_own_delta.py")
    done = subprocess.run(
        [sys.executable, "-P", str(script), "--out", str(tmp_path / "d"), "--grid", "5"], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "15 toleranced parameters over 125 poses" in done.stdout
    assert (tmp_path / "d" / "inputs" / "my_delta.urdf.xacro").is_file()
    assert (tmp_path / "d" / "analysis" / "summary.json").is_file()
