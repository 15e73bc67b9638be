"""``analyze`` end to end on a serial arm: the files, and figures checked independently."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.analysis.engine import analyze
from deltatol.folders import analysis as analysis_files
from deltatol.tolerance.spec import Tolerance, ToleranceSpec


@pytest.fixture(scope="module")
def abb_analysis() -> object:
    robot = deltatol.load("abb_irb2600")
    spec = ToleranceSpec(
        (
            Tolerance("a2", -50e-6, 50e-6),
            Tolerance("d4", -20e-6, 60e-6),
            Tolerance("twist_2", -1e-4, 1e-4, "normal", 4e-5),
            Tolerance("offset_3", -1e-4, 1e-4, "truncnormal", 5e-5),
        )
    )
    q = np.random.default_rng(0).uniform(robot.lower, robot.upper, size=(25, 6))
    return analyze(robot, spec, q, requirement=150e-6, samples=800, seed=2)


def test_analysis_figures(abb_analysis: object) -> None:
    a = abb_analysis
    assert a.method["error_model"] == "pinocchio-serial" and a.method["inexact_geometry"] == []
    assert a.worst.proven.all()
    # worst case >= every sampled error (Monte Carlo never beats the exact worst corner)
    assert a.probability is not None and (a.probability.failed == 0).all()
    # first-order RSS agrees with the Monte Carlo RMS of the exact model
    assert np.allclose(a.probability.rms, a.moments.rss, rtol=0.08)
    # the contributions add up to the first-order worst error at the worst pose
    pose = a.worst_pose
    assert a.contributions.pose == pose
    assert a.contributions.worst_case.sum() == pytest.approx(a.worst.linear[pose], rel=1e-9)
    assert sorted(a.contributions.rank) == [1, 2, 3, 4]


@pytest.mark.slow
def test_analysis_files(abb_analysis: object, tmp_path: Path) -> None:
    out = analysis_files.write(abb_analysis, tmp_path / "abb")
    rows = list(csv.DictReader((out / "worst_case.csv").open()))
    assert len(rows) == 25 and "joint_1_deg" in rows[0] and "sign_offset_3" in rows[0]
    assert all(r["rotation_proven"] == "True" and float(r["rotation_deg"]) > 0 for r in rows)
    worst = max(float(r["error_um"]) for r in rows)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["worst_error_um"] == pytest.approx(worst, abs=1e-4)
    assert summary["proven_poses"] == 25
    contributions = list(csv.DictReader((out / "contributions.csv").open()))
    assert [r["rank"] for r in contributions] == ["1", "2", "3", "4"]
    stats = list(csv.DictReader((out / "statistics.csv").open()))
    assert all(0.0 <= float(r["p_low"]) <= float(r["p_within"]) <= float(r["p_high"]) <= 1.0 for r in stats)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no partial folders left


@pytest.mark.slow
def test_cli_analyze_with_a_tolerance_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from deltatol.cli import main

    tol = tmp_path / "tol.toml"
    tol.write_text('[tolerances]\n"a?" = "40um"\n"d4" = { lower = "-20um", upper = "60um" }\n')
    out = tmp_path / "run"
    args = ["analyze", "abb_irb2600", "--set", "d1=444.75mm", "--tol-file", str(tol), "--grid", "3"]
    assert main([*args, "--require", "0.1mm", "--samples", "50", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["parameters"]["d1"] == pytest.approx(0.44475)
    assert [t["parameter"] for t in summary["tolerances"]] == ["a1", "a2", "a3", "d4"]
    assert summary["poses"] == 3**6 and summary["proven_poses"] == 3**6
    # lengths only: the error is affine in them, so the worst case is the first-order one exactly
    rows = list(csv.DictReader((out / "worst_case.csv").open()))
    assert all(r["proven"] == "True" for r in rows)
    capsys.readouterr()
    # bad invocations are refused with the value named
    assert main(["analyze", "abb_irb2600", "--out", str(tmp_path / "x")]) == 2
    assert "--tol" in capsys.readouterr().err
    assert (
        main(["analyze", "abb_irb2600", "--tol", "a1=1um", "--tol-file", str(tol), "--out", str(tmp_path / "x")]) == 2
    )
    assert "not both" in capsys.readouterr().err
    assert main(["analyze", "abb_irb2600", "--tol", "a1=1um", "--samples", "10", "--out", str(tmp_path / "x")]) == 2
    assert "requirement" in capsys.readouterr().err
    assert main(["analyze", "abb_irb2600", "--tol", "a1=1um", "--seed", "-1", "--out", str(tmp_path / "x")]) == 2
    assert "'--seed'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
