"""One unit layer for the CLI, files and API: a length takes length units, an angle angle units."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.cli import main
from deltatol.io.measurements import MeasurementError, read_measurements
from deltatol.tolerance.spec import Tolerance, ToleranceSpec
from deltatol.units import parse_quantity, unit_factor


@pytest.mark.parametrize(
    ("text", "kind", "si"),
    [
        ("50um", "length", 5e-5),
        ("50µm", "length", 5e-5),  # micro sign
        ("50 μm", "length", 5e-5),  # Greek mu
        ("1in", "length", 0.0254),
        ("0.25mm", "offset", 0.25e-3),
        ("-20 um", "length", -2e-5),
        ("12nm", "length", 1.2e-8),
        ("1e-4", "length", 1e-4),  # a bare number is SI
        ("0.4 m", "length", 0.4),
        ("5mrad", "angle", 5e-3),
        ("7urad", "angle", 7e-6),
        ("1e-4", "angle", 1e-4),
        (0.125, "angle", 0.125),
        (np.float64(0.5), "length", 0.5),
        (np.array(0.5), "length", 0.5),
        (3, "length", 3.0),
    ],
)
def test_right_dimension_converts_exactly(text: str | float, kind: str, si: float) -> None:
    assert parse_quantity(text, kind) == si


@pytest.mark.parametrize(
    ("text", "si"),
    [("0.01deg", math.pi / 18000), ("3arcmin", math.pi / 3600), ("2arcsec", math.pi / 324000), ("90deg", math.pi / 2)],
)
def test_angles_convert_to_radians(text: str, si: float) -> None:
    # pi / 18000 is itself rounded: agree to the last bit or two
    assert parse_quantity(text, "angle") == pytest.approx(si, rel=1e-15, abs=0)


@pytest.mark.parametrize(
    ("text", "kind", "unit", "accepted"),
    [
        ("0.01deg", "length", "deg", "m, mm, um, µm, nm, in"),
        ("2arcmin", "offset", "arcmin", "m, mm, um, µm, nm, in"),
        ("50um", "angle", "um", "rad, mrad, urad, deg, arcmin, arcsec"),
        ("1in", "angle", "in", "rad, mrad, urad, deg, arcmin, arcsec"),
        ("3kg", "length", "kg", "m, mm"),
        ("5percent", "angle", "percent", "rad, mrad"),
        ("0.25frobs", "length", "frobs", "m, mm"),  # not a unit
    ],
)
def test_wrong_dimension_or_unknown_unit_is_refused(text: str, kind: str, unit: str, accepted: str) -> None:
    with pytest.raises(deltatol.UnitError) as info:
        parse_quantity(text, kind, name="upper_arm_1")
    message = str(info.value)
    assert "'upper_arm_1'" in message and f"{kind}" in message and f"'{unit}'" in message and accepted in message
    err = info.value
    assert (err.name, err.kind, err.unit, err.value) == ("upper_arm_1", kind, unit, text)
    assert isinstance(err, deltatol.InvalidParameterError) and isinstance(err, deltatol.DeltatolError)


@pytest.mark.parametrize("value", [True, False, np.bool_(True), np.array(True)])
def test_bools_are_not_numbers(value: object) -> None:
    with pytest.raises(deltatol.UnitError, match=r"'upper_arm_1' is a length.*bool"):
        parse_quantity(value, "length", name="upper_arm_1")  # type: ignore[arg-type]


@pytest.mark.parametrize("text", ["mm", "", "1..2mm", "5%", "2*3mm"])
def test_malformed_quantities(text: str) -> None:
    with pytest.raises(deltatol.InvalidParameterError, match="write a number with an optional unit"):
        parse_quantity(text, "length")


@pytest.mark.parametrize("value", [None, [0.1], np.array([0.1, 0.2]), {"m": 1}])
def test_non_numbers(value: object) -> None:
    with pytest.raises(deltatol.InvalidParameterError, match="not a number"):
        parse_quantity(value, "angle", name="twist_2")  # type: ignore[arg-type]


def test_unknown_kind() -> None:
    with pytest.raises(deltatol.InvalidParameterError, match="length, offset, angle"):
        parse_quantity("1mm", "mass")


def test_unit_factor() -> None:
    assert unit_factor("mm", "length") == 1e-3 and unit_factor("rad", "angle") == 1.0
    with pytest.raises(deltatol.UnitError, match="'deg'"):
        unit_factor("deg", "length")


# --- the API: load(), Tolerance, ToleranceSpec -------------------------------------------------


def test_load_refuses_bools_and_takes_unit_strings() -> None:
    with pytest.raises(deltatol.UnitError, match=r"'upper_arm_1' is a length.*bool") as info:
        deltatol.load("delta_revolute", upper_arm_1=True)
    assert info.value.name == "upper_arm_1"
    with pytest.raises(deltatol.UnitError, match=r"'upper_arm_1' is a length.*'deg'"):
        deltatol.load("delta_revolute", upper_arm_1="0.4deg")  # type: ignore[arg-type]
    described = deltatol.describe("abb_irb2600")
    assert described.check_overrides({"d1": "444.75mm", "twist_2": "0.01deg"}) == {  # type: ignore[dict-item]
        "d1": 0.44475,
        "twist_2": pytest.approx(math.pi / 18000, rel=1e-15),
    }
    with pytest.raises(deltatol.UnitError, match=r"'twist_2' is an angle.*'um'"):
        described.check_overrides({"twist_2": "50um"})  # type: ignore[dict-item]


@pytest.mark.parametrize(
    "kwargs",
    [{"lower": True, "upper": 1e-5}, {"lower": -1e-5, "upper": True}, {"lower": -1e-5, "upper": 1e-5, "sigma": True}],
)
def test_tolerance_refuses_bools(kwargs: dict[str, object]) -> None:
    with pytest.raises(deltatol.InvalidParameterError, match="bool") as info:
        Tolerance("upper_arm_1", distribution="normal", **kwargs)  # type: ignore[arg-type]
    assert info.value.name == "upper_arm_1"


def test_symmetric_spec_refuses_bools() -> None:
    with pytest.raises(deltatol.InvalidParameterError, match="bool") as info:
        ToleranceSpec.symmetric({"upper_arm_1": True})
    assert info.value.name == "upper_arm_1"


# --- the CLI -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("robot", "tol", "expected"),
    [
        ("delta_revolute", "upper_arm_1=0.01deg", ["'upper_arm_1' is a length", "'deg'", "m, mm, um"]),
        ("delta_revolute", "upper_arm_1=-20um:0.01deg", ["'upper_arm_1' is a length", "'deg'"]),
        ("abb_irb2600", "twist_2=50um", ["'twist_2' is an angle", "'um'", "rad, mrad, urad, deg"]),
        ("delta_revolute", "upper_arm_1=True", ["upper_arm_1", "True"]),
    ],
)
def test_cli_refuses_tolerances_of_the_wrong_dimension(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], robot: str, tol: str, expected: list[str]
) -> None:
    out = tmp_path / "variants"
    assert main(["variants", robot, "--tol", tol, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("deltatol: error: ")
    for text in expected:
        assert text in err
    assert not out.exists()


def test_cli_sigma_takes_the_parameters_dimension(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["variants", "abb_irb2600", "--distribution", "normal", "--mode", "monte-carlo", "--count", "2"]
    assert main([*args, "--tol", "twist_2=0.01deg", "--sigma", "5um", "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("deltatol: error: ") and "'twist_2' is an angle" in err and "'um'" in err
    assert main([*args, "--tol", "d1=0.25mm", "--sigma", "0.01deg", "--out", str(tmp_path / "b")]) == 2
    assert "'d1' is a length" in capsys.readouterr().err


def test_cli_angle_tolerance_in_degrees(tmp_path: Path) -> None:
    out = tmp_path / "v"
    assert main(["variants", "abb_irb2600", "--tol", "twist_2=0.01deg", "--tol", "d1=1in", "--out", str(out)]) == 0
    with open(out / "index.csv") as handle:
        rows = list(csv.DictReader(handle))
    nominal = deltatol.describe("abb_irb2600").defaults
    assert nominal["twist_2"] == 0.0
    twists = sorted({float(r["twist_2_rad"]) for r in rows})
    assert twists == pytest.approx([-math.pi / 18000, math.pi / 18000], rel=1e-15, abs=0)
    assert {float(r["d1_m"]) for r in rows} == {nominal["d1"] - 0.0254, nominal["d1"] + 0.0254}


def test_cli_view_q_takes_each_joints_dimension(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    html = tmp_path / "scene.html"
    assert main(["view", "delta_revolute", "--q", "20mm,30deg,40deg", "--html", str(html)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("deltatol: error: ") and "'motor_1' is an angle" in err and "'mm'" in err
    assert main(["view", "delta_prismatic", "--q", "100mm,0.1m,10deg", "--html", str(html)]) == 2
    err = capsys.readouterr().err
    assert "'slider_3' is a length" in err and "'deg'" in err
    assert main(["view", "delta_revolute", "--q", "20deg,30deg", "--html", str(html)]) == 2
    assert "3 values" in capsys.readouterr().err
    assert not html.exists()


# --- measurement files -------------------------------------------------------------------------


def _write(path: Path, header: list[str], rows: list[list[object]]) -> Path:
    with open(path, "w", newline="") as handle:
        w = csv.writer(handle)
        w.writerow(header)
        w.writerows(rows)
    return path


ROW = [10.0, 20.0, 30.0, 1.0, 2.0, -1200.0]
XYZ = ["x_mm", "y_mm", "z_mm"]


@pytest.mark.parametrize(
    ("header", "column", "accepted"),
    [
        (["motor_1_deg", "motor_2_deg", "motor_3_deg", "x_deg", "y_mm", "z_mm"], "x_deg", "x_m, x_mm, x_um"),
        (["motor_1_mm", "motor_2_deg", "motor_3_deg", *XYZ], "motor_1_mm", "motor_1_rad, motor_1_deg"),
        (["motor_1_deg", "motor_2_deg", "motor_3_um", *XYZ], "motor_3_um", "motor_3_rad, motor_3_deg"),
    ],
)
def test_measurement_columns_of_the_wrong_dimension(
    tmp_path: Path, delta_revolute: deltatol.Robot, header: list[str], column: str, accepted: str
) -> None:
    path = _write(tmp_path / "m.csv", header, [ROW])
    with pytest.raises(deltatol.UnitError) as info:
        read_measurements(path, delta_revolute.actuated, ["angle"] * 3)
    message = str(info.value)
    assert f"'{column}'" in message and accepted in message
    assert info.value.unit == column.rpartition("_")[2]


def test_measurement_columns_of_a_prismatic_robot(tmp_path: Path, delta_prismatic: deltatol.Robot) -> None:
    header = ["slider_1_mm", "slider_2_m", "slider_3_mm", "x_um", "y_mm", "z_m"]
    q, p = read_measurements(_write(tmp_path / "ok.csv", header, [ROW]), delta_prismatic.actuated, ["length"] * 3)
    assert np.allclose(q, [[0.01, 20.0, 0.03]], rtol=1e-15) and np.allclose(p, [[1e-6, 2e-3, -1200.0]], rtol=1e-15)
    bad = _write(tmp_path / "bad.csv", ["slider_1_deg", *header[1:]], [ROW])
    with pytest.raises(deltatol.UnitError, match=r"'slider_1_deg'.*prismatic.*slider_1_m, slider_1_mm"):
        read_measurements(bad, delta_prismatic.actuated, ["length"] * 3)


def test_measurement_columns_twice(tmp_path: Path, delta_revolute: deltatol.Robot) -> None:
    header = ["motor_1_deg", "motor_1_rad", "motor_2_deg", "motor_3_deg", "x_mm", "y_mm", "z_mm"]
    path = _write(tmp_path / "twice.csv", header, [[10.0, 0.17, 20.0, 30.0, 1.0, 2.0, -1200.0]])
    with pytest.raises(MeasurementError, match=r"'motor_1_deg' and 'motor_1_rad'"):
        read_measurements(path, delta_revolute.actuated, ["angle"] * 3)
    header = ["motor_1_deg", "motor_2_deg", "motor_3_deg", "x_mm", "x_m", "y_mm", "z_mm"]
    path = _write(tmp_path / "twice_x.csv", header, [[10.0, 20.0, 30.0, 1.0, 0.001, 2.0, -1200.0]])
    with pytest.raises(MeasurementError, match=r"'x_mm' and 'x_m'"):
        read_measurements(path, delta_revolute.actuated, ["angle"] * 3)


def test_calibrate_cli_refuses_mm_on_a_revolute_joint(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    header = ["motor_1_mm", "motor_2_deg", "motor_3_deg", "x_mm", "y_mm", "z_mm"]
    path = _write(tmp_path / "m.csv", header, [ROW] * 5)
    assert main(["calibrate", "delta_revolute", "--measurements", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("deltatol: error: ") and "'motor_1_mm'" in err and "motor_1_deg" in err


# --- import time -------------------------------------------------------------------------------


def test_pint_is_not_imported_by_the_cli() -> None:
    # deltatol --help stays fast; numbers (SI) never need pint, only a value with a unit does
    code = (
        "import sys, deltatol.cli; deltatol.cli.build_parser().format_help(); "
        "deltatol.describe('abb_irb2600').check_overrides({'d1': 0.44, 'twist_2': '0.01'}); "
        "print('pint' in sys.modules)"
    )
    result = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "False"


def test_the_usual_units_read_without_pint_are_pints_own() -> None:
    # units._USUAL spares pint's import for the usual units: each is what pint's registry gives
    from deltatol import units

    for unit, expected in units._USUAL.items():
        assert units._parse_with_pint(unit) == expected, unit
    assert set(units._USUAL) <= set(units.LENGTH_UNITS + units.ANGLE_UNITS + ("°",))


def test_usual_units_do_not_import_pint() -> None:
    code = (
        "import sys; from deltatol.units import parse_quantity; "
        "assert parse_quantity('30um', 'length') == 3e-5 and parse_quantity('1deg', 'angle') > 0; "
        "assert 'pint' not in sys.modules; parse_quantity('1in', 'length'); assert 'pint' in sys.modules"
    )
    subprocess.run([sys.executable, "-P", "-c", code], check=True)
