"""``allocate`` and ``compensate`` write report.html too: the robot and the settings at the top, and
their key numbers (read from the folder's own summary.json and CSV) on the page."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.analysis import allocation as al
from deltatol.cli import main
from deltatol.folders import allocation as allocation_files


def _text(folder: Path) -> str:
    return re.sub(r"base64,[^']+", "", (folder / "report.html").read_text())


def test_allocate_writes_a_report_with_its_key_numbers(tmp_path: Path) -> None:
    robot = deltatol.load("delta_revolute").variant(lower_arm="0.95m")
    free = [al.FreeParameter(f"upper_arm_{i}", 5e-6, 100e-6) for i in (1, 2, 3)]
    q = np.random.default_rng(5).uniform(robot.lower, robot.upper, size=(30, 3))
    out = allocation_files.write(al.allocate(robot, free, q, al.Requirement(150e-6)), tmp_path / "alloc")
    page = _text(out)
    summary = json.loads((out / "summary.json").read_text())
    assert "<h1>Tolerance allocation: delta_revolute</h1>" in page
    top = page[: page.index("<h2>Results</h2>")]
    assert "<tr class='changed'><td>--set</td><td>lower_arm=950 mm</td></tr>" in top
    assert "|error| &lt;= 150 um at every pose (worst case)" in top
    assert "<td>upper_arm_2</td><td>length</td><td class='n'>5 um</td><td class='n'>100 um</td>" in top
    assert "30 poses: poses sampled or given (not a grid)" in top
    assert f"<dd class=''>{summary['total_cost']:.4g}</dd>" in page
    assert f"worst case {summary['certificate']['worst']['worst_um']:.2f} um" in page
    pose = summary["certificate"]["pose_joints"]
    assert ", ".join(f"{n} = {np.degrees(v):.1f} deg" for n, v in pose.items()) in page
    with (out / "allocation.csv").open() as handle:
        for row in csv.DictReader(handle):
            assert f"<td>{row['parameter']}</td><td class='n'>+-{float(row['tolerance_um']):.4g} um</td>" in page
    for name in ("tolerances.png", "workspace.png"):
        assert f"data-file='{name}'" in page and (out / name).is_file()


def test_compensate_writes_a_report_with_its_key_numbers(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "comp"
    argv = ["compensate", "delta_revolute", "--as-built-set", "upper_arm_1=+40um", "--grid", "5", "--out", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    page = _text(out)
    summary = json.loads((out / "summary.json").read_text())
    assert "<h1>Compensation: delta_revolute</h1>" in page and "nominal geometry, as the description gives it" in page
    assert "<tr><td>upper_arm_1</td><td class='n'>400.000000 mm</td><td class='n'>400.040000 mm</td>" in page
    assert "<td class='n'>+40 um</td>" in page
    assert f"{summary['compensated']:,} of {summary['poses']:,}" in page
    assert f"{summary['largest_error_before_um']:.2f} um" in page
    assert f"{summary['largest_residual_um']:.3g} um" in page
    with (out / "compensation.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    worst = max(rows, key=lambda r: float(r["error_before_um"]))
    name = ", ".join(f"motor_{k} = {float(worst[f'motor_{k}_deg']):.1f} deg" for k in (1, 2, 3))
    assert f"<tr><td>{name}</td><td class='n'>{float(worst['error_before_um']):.2f} um</td>" in page
    assert "data-file='compensation.png'" in page and (out / "compensation.png").is_file()
    assert not re.search(r"pose \d", page)
