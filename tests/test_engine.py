"""``analyze`` end to end on a serial arm: the files, and figures checked independently."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol import analysis_files
from deltatol.analysis.engine import analyze
from deltatol.tolerance import Tolerance, ToleranceSpec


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


def test_analysis_files(abb_analysis: object, tmp_path: Path) -> None:
    out = analysis_files.write(abb_analysis, tmp_path / "abb")
    rows = list(csv.DictReader((out / "worst_case.csv").open()))
    assert len(rows) == 25 and "joint_1_deg" in rows[0] and "sign_offset_3" in rows[0]
    worst = max(float(r["error_um"]) for r in rows)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["worst_error_um"] == pytest.approx(worst, abs=1e-4)
    assert summary["proven_poses"] == 25
    contributions = list(csv.DictReader((out / "contributions.csv").open()))
    assert [r["rank"] for r in contributions] == ["1", "2", "3", "4"]
    stats = list(csv.DictReader((out / "statistics.csv").open()))
    assert all(0.0 <= float(r["p_low"]) <= float(r["p_within"]) <= float(r["p_high"]) <= 1.0 for r in stats)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no partial folders left
