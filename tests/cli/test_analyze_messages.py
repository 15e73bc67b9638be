"""``deltatol analyze`` says what it does while it works (stderr), and nothing with ``--quiet``."""

from __future__ import annotations

from pathlib import Path

import pytest

from deltatol.cli import main

JOB = ["analyze", "delta_revolute", "--tol", "upper_arm_?=30um", "--grid", "3", "--in-process"]


def test_each_step_is_announced_and_timed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*JOB, "--out", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    assert "deltatol: analysing 27 poses, 3 tolerances: rates, first order, worst case" in err, err
    assert "deltatol: done in setup " in err and "worst case " in err
    assert "deltatol: wrote the tables, figures, scene and report in " in err


def test_quiet_says_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*JOB, "--quiet", "--out", str(tmp_path / "out")]) == 0
    assert "deltatol:" not in capsys.readouterr().err


def test_the_worst_pose_is_named_by_its_joint_values(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The summary line names the worst pose as the report does, and its row, whose joints are the same."""
    import csv
    import re

    out = tmp_path / "out"
    assert main([*JOB, "--quiet", "--out", str(out)]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    found = re.search(
        r"at motor_1 = (\S+) deg, motor_2 = (\S+) deg, motor_3 = (\S+) deg \(pose (\d+) of worst_case", line
    )
    assert found, line
    rows = list(csv.DictReader((out / "worst_case.csv").open()))
    row = rows[int(found.group(4))]
    for k in (1, 2, 3):
        assert abs(float(row[f"motor_{k}_deg"]) - float(found.group(k))) < 0.05 + 1e-9  # printed to 0.1 deg
    assert float(row["error_um"]) == max(float(r["error_um"]) for r in rows)
