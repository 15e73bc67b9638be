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
