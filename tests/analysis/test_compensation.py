"""Compensation by joint commands, and identification from measurements."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from helpers import standard_mode_poses

import deltatol
from deltatol.analysis.calibration import identify
from deltatol.cli import main
from deltatol.io.measurements import MeasurementError, read_measurements
from deltatol.kinematics import closed_form
from deltatol.studies import compensation as cp
from deltatol.studies import delta_tolerance as dt
from deltatol.studies import papers
from deltatol.studies import serial_links as sl


def trunc2(x: float) -> float:
    return math.trunc(x * 100) / 100


@pytest.fixture(scope="module")
def table() -> list[cp.CompensationRow]:
    return cp.table1_compensation(deltatol.load("delta_revolute"))


def test_table1_compensation_is_exact(table: list[cp.CompensationRow]) -> None:
    for row in table:
        assert row.residual < 1e-9  # below 1 nm
        assert np.abs(row.q_compensated - row.q_closed_form).max() < 1e-10  # Pinocchio vs closed form


def test_table1_compensation_column_convention(table: list[cp.CompensationRow]) -> None:
    """The paper's "Error Compensation" is theta_equiv - theta (the nominal-model IK of the point under
    tolerance, minus the command), cut to two decimals: minus our correction theta_comp - theta."""
    for row in table:
        paper = papers.TABLE1_COMPENSATION_DEG[row.tolerance_um]
        ours = np.degrees(row.compensation)
        equiv = np.degrees(row.q_equivalent - row.q)
        assert np.allclose(equiv, -ours, rtol=1e-2, atol=1e-5)  # first order: same angles, opposite sign
        for k in range(3):
            assert abs(paper[k]) == pytest.approx(trunc2(abs(ours[k])), abs=1e-9)
            if (row.tolerance_um, k) != (70, 1):  # the paper's 70 um row prints +0.04 where -0.04 belongs
                assert paper[k] == pytest.approx(trunc2(equiv[k]), abs=1e-9) or paper[k] == 0.0


def test_table1_angles_under_tolerance_column(table: list[cp.CompensationRow]) -> None:
    for row in table:
        paper = papers.TABLE1_ANGLES_UNDER_TOLERANCE_DEG[row.tolerance_um]
        ours = [trunc2(v) for v in np.degrees(row.q_equivalent)]
        if row.tolerance_um == 10:
            # the paper prints 79.92 for theta3; its own compensation column (0.00) and the
            # computation say 79.99: a misprint
            assert ours == [80.0, 80.0, 79.99] and paper[2] == 79.92
        elif row.tolerance_um == 70:
            assert abs(ours[1] - paper[1]) <= 0.01 + 1e-9
        else:
            assert np.allclose(ours, paper, atol=0.01 + 1e-9)


def test_workspace_compensation_or_a_reason() -> None:
    robot = deltatol.load("delta_revolute")
    geom = robot.closed_form()
    q = dt.motor_grid(robot, 9)
    level = dt.worst_over_workspace(robot, q, tolerances=[100e-6]).levels[0]
    comp = cp.compensate_workspace(geom, q, level, robot.lower, robot.upper)
    ok = ~np.isnan(comp.after)
    assert np.nanmax(comp.after) < 1e-9
    assert comp.impossible.size > 0
    for i in comp.impossible:
        assert comp.reasons[i] == "the compensated command leaves the joint limits"
        assert np.any((comp.q_compensated[i] > robot.upper) | (comp.q_compensated[i] < robot.lower))
    # the before-error is the worst-case error; after is independent, exact, of the as-built closed form
    built = closed_form.perturbed(geom, dt.ARM_LENGTHS, level.tolerance * level.signs)
    p, _ = closed_form.forward(built, comp.q_compensated)
    desired, _ = closed_form.forward(geom, q)
    assert np.abs(p[ok] - desired[ok]).max() < 1e-9


@pytest.mark.parametrize("name", ["abb_irb2600", "kuka_kr6"])
def test_arm_compensation_6d_and_position_only(name: str) -> None:
    robot = deltatol.load(name)
    spec = sl.PRESETS[name].spec(robot)
    q = sl.survey_points(robot, 3, seed=4)
    corners = sl.all_at_once(robot, q, spec).signs
    comp = cp.compensate_arm(robot, q, spec.centre + corners * spec.half_width, spec.names)
    assert np.all(comp.before_position > sl.PRESETS[name].reference_tolerance)
    assert np.nanmax(comp.after_position) < 1e-9 and np.nanmax(comp.after_orientation) < 1e-9
    assert np.nanmax(comp.after_position_only) < 1e-9
    assert comp.reasons == ["", "", ""]


DELTA_NAMES = [f"{p}_{i}" for p in ("base_radius", "platform_radius", "upper_arm", "lower_arm") for i in (1, 2, 3)]


@pytest.fixture(scope="module")
def truth() -> tuple[deltatol.Robot, deltatol.Robot, np.ndarray, np.ndarray]:
    robot = deltatol.load("delta_revolute")
    rng = np.random.default_rng(8)
    dev = rng.uniform(-50e-6, 50e-6, len(DELTA_NAMES))
    true = robot.variant(**{n: robot.parameters[n] + d for n, d in zip(DELTA_NAMES, dev, strict=True)})
    q = standard_mode_poses(robot, 25, seed=9)
    return robot, true, dev, q


@pytest.mark.slow
def test_identification_and_observability(truth: tuple[deltatol.Robot, deltatol.Robot, np.ndarray, np.ndarray]) -> None:
    robot, true, dev, q = truth
    ident = identify(robot, q, true.fk(q), DELTA_NAMES)
    assert ident.rank == 9
    # unobservable: each hip radius with its leg's platform radius (they enter as R_i - r_i)
    assert ident.identifiable.tolist() == [False] * 6 + [True] * 6
    for v in ident.null_space.T:
        assert np.allclose(v[0:3], v[3:6], atol=1e-9) and np.abs(v[6:]).max() < 1e-9
    found = ident.identified - ident.nominal
    assert np.allclose(found[6:], dev[6:], atol=1e-9)
    assert np.allclose(found[0:3] - found[3:6], dev[0:3] - dev[3:6], atol=1e-9)
    assert ident.rms_after < 1e-10 < ident.rms_before


def test_identification_with_noise_reports_uncertainty(
    truth: tuple[deltatol.Robot, deltatol.Robot, np.ndarray, np.ndarray],
) -> None:
    robot, true, dev, q = truth
    noisy = true.fk(q) + np.random.default_rng(2).normal(0, 10e-6, (len(q), 3))
    ident = identify(robot, q, noisy, DELTA_NAMES)
    err = (ident.identified - ident.nominal - dev)[6:]
    assert np.all(np.abs(err) < 5 * ident.std[6:])
    assert np.all(np.isnan(ident.std[:6]))
    with pytest.raises(deltatol.InvalidParameterError, match="at least 4 poses"):
        identify(robot, q[:3], noisy[:3], DELTA_NAMES)


KINDS = ["angle", "angle", "angle"]  # the revolute Delta's motors


def _write(path: Path, header: list[str], rows: list[list[object]]) -> Path:
    with open(path, "w", newline="") as handle:
        w = csv.writer(handle)
        w.writerow(header)
        w.writerows(rows)
    return path


@pytest.mark.slow
def test_measurement_files_and_cli(
    tmp_path: Path, truth: tuple[deltatol.Robot, deltatol.Robot, np.ndarray, np.ndarray]
) -> None:
    robot, true, dev, q = truth
    p = true.fk(q)
    header = ["motor_1_deg", "motor_2_deg", "motor_3_deg", "x_mm", "y_mm", "z_mm", "comment"]
    rows = [[*np.degrees(qi), *(pi * 1e3), "ok"] for qi, pi in zip(q, p, strict=True)]
    good = _write(tmp_path / "m.csv", header, rows)
    q_read, p_read = read_measurements(good, robot.actuated, KINDS)
    assert np.allclose(q_read, q, atol=1e-12) and np.allclose(p_read, p, atol=1e-12)
    out = tmp_path / "cal"
    assert main(["calibrate", "delta_revolute", "--measurements", str(good), "--out", str(out)]) == 0
    with open(out / "identified_parameters.csv") as handle:
        params = {r["parameter"]: r for r in csv.DictReader(handle)}
    assert float(params["upper_arm_2"]["deviation_um"]) == pytest.approx(
        dev[DELTA_NAMES.index("upper_arm_2")] * 1e6, abs=1e-3
    )
    assert params["base_radius_1"]["identifiable"] == "False"
    assert json.loads((out / "identification.json").read_text())["rank"] == 9

    missing = _write(tmp_path / "missing.csv", header[:5], [r[:5] for r in rows])
    with pytest.raises(MeasurementError, match=r"'z'.*z_m"):
        read_measurements(missing, robot.actuated, KINDS)
    bad = [list(r) for r in rows]
    bad[3][4] = "nan"
    with pytest.raises(MeasurementError, match=r"row 5, column 'y_mm'"):
        read_measurements(_write(tmp_path / "nan.csv", header, bad), robot.actuated, KINDS)
    bad[3][4] = "abc"
    with pytest.raises(MeasurementError, match="not a number"):
        read_measurements(_write(tmp_path / "text.csv", header, bad), robot.actuated, KINDS)
    few = _write(tmp_path / "few.csv", header, rows[:2])
    assert main(["calibrate", "delta_revolute", "--measurements", str(few), "--out", str(out)]) == 2
