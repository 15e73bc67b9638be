"""deltatol compensate: per-pose commands for an as-built robot, against the closed-form IK."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.analysis.compensation import compensate
from deltatol.cli import main
from deltatol.kinematics import closed_form


def test_commands_equal_the_as_built_closed_form_ik() -> None:
    nominal = deltatol.load("delta_revolute")
    built = nominal.variant(lower_arm_2=1.0001, upper_arm_1=0.40005, base_radius_3=0.20497)
    q = np.radians([[80.0, 80.0, 80.0], [10.0, 20.0, 30.0], [-39.0, 60.0, 70.0], [0.0, 0.0, 0.0]])
    result = compensate(nominal, built, q)
    assert result.ok.all() and np.nanmax(result.residual) < 1e-12
    q_cf, ok = closed_form.inverse(built.closed_form(), result.desired)
    assert ok.all() and np.abs(q_cf - result.commands).max() < 1e-9
    # uncompensated error = as-built closed-form FK at the nominal command
    p_built, _ = closed_form.forward(built.closed_form(), q)
    assert np.allclose(result.error_before, np.linalg.norm(p_built - result.desired, axis=1), atol=1e-12)


def test_a_correction_beyond_the_joint_limit_is_reported() -> None:
    nominal = deltatol.load("delta_revolute")
    built = nominal.variant(upper_arm_1=0.399)  # 1 mm short: motor 1 must go below -40 deg at the edge
    q = np.radians([[-40.0, 80.0, 80.0], [30.0, 30.0, 30.0]])
    result = compensate(nominal, built, q)
    assert not result.ok[0] and result.reasons[0].startswith("joint limit: motor_1 would need")
    assert result.commands[0, 0] < np.radians(-40.0)  # how far it would have to go
    assert result.ok[1] and result.reasons[1] == ""


def test_cli_compensate_from_a_calibration_style_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    poses = tmp_path / "poses.csv"
    poses.write_text("motor_1_deg,motor_2_deg,motor_3_deg\n80,80,80\n10,20,30\n")
    built = tmp_path / "as_built.csv"
    built.write_text("parameter,value\nlower_arm_2,1000.1mm\nupper_arm_1,400.05mm\n")
    out = tmp_path / "comp"
    assert (
        main(["compensate", "delta_revolute", "--as-built", str(built), "--poses", str(poses), "--out", str(out)]) == 0
    )
    rows = list(csv.DictReader((out / "compensation.csv").open()))
    assert len(rows) == 2 and all(r["ok"] == "True" for r in rows)
    assert float(rows[0]["error_before_um"]) > 100 and float(rows[0]["residual_um"]) < 1e-6
    capsys.readouterr()
    twice = tmp_path / "twice.csv"
    twice.write_text("parameter,value\nupper_arm_1,0.4m\nupper_arm_1,0.41m\n")
    assert (
        main(["compensate", "delta_revolute", "--as-built", str(twice), "--poses", str(poses), "--out", str(out)]) == 2
    )
    assert "listed twice" in capsys.readouterr().err
    assert main(["compensate", "delta_revolute", "--poses", str(poses), "--out", str(tmp_path / "none")]) == 2
    assert "--as-built" in capsys.readouterr().err
