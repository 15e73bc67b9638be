"""Tolerance specifications and variant generation."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.cli import main
from deltatol.io.output import OutputError
from deltatol.studies.papers import SERIAL_TABLE2_MM as PAPER_TABLE2_MM
from deltatol.studies.serial_links import LINKS
from deltatol.tolerance import variants
from deltatol.tolerance.spec import Tolerance, ToleranceSpec, parse_quantity


@pytest.mark.parametrize(
    ("text", "kind", "value"),
    [
        ("0.25mm", "length", 0.25e-3),
        ("100um", "offset", 1e-4),
        ("1e-4", "length", 1e-4),
        ("0.01deg", "angle", np.radians(0.01)),
        ("-20 um", "length", -2e-5),
    ],
)
def test_quantities_take_units(text: str, kind: str, value: float) -> None:
    assert parse_quantity(text, kind) == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize("text", ["0.25 furlongz", "mm", "", "1..2mm", "0.01deg"])
def test_bad_quantities(text: str) -> None:
    with pytest.raises(deltatol.InvalidParameterError, match="unit"):
        parse_quantity(text, "length")


@pytest.mark.parametrize("robot", ["abb_irb2600", "kuka_kr6"])
def test_proportional_rule_gives_table2(robot: str) -> None:
    nominal = deltatol.describe(robot).defaults
    ref = PAPER_TABLE2_MM[robot]["d1"] * 1e-3
    spec = ToleranceSpec.proportional(nominal, "d1", ref, LINKS)
    for tol in spec.tolerances:
        # Table 2 prints three decimals
        assert tol.half_width * 1e3 == pytest.approx(PAPER_TABLE2_MM[robot][tol.name], abs=5e-4)


def test_spec_checks_against_the_model() -> None:
    robot = deltatol.load("delta_revolute")
    with pytest.raises(deltatol.UnknownParameterError) as info:
        ToleranceSpec.symmetric({"upper_arm_4": 1e-5}).check(robot.description, robot.parameters)
    assert "upper_arm_3" in info.value.choices
    with pytest.raises(deltatol.InvalidParameterError, match="not a manufacturing tolerance"):
        ToleranceSpec.symmetric({"upper_arm_1": 0.1}).check(robot.description, robot.parameters)
    arm = deltatol.load("abb_irb2600")
    with pytest.raises(deltatol.InvalidParameterError, match="deg"):
        ToleranceSpec.symmetric({"twist_2": 0.5}).check(arm.description, arm.parameters)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lower": float("nan"), "upper": 1e-5}, "finite"),
        ({"lower": 2e-5, "upper": 1e-5}, "above"),
        ({"lower": -1e-5, "upper": 1e-5, "distribution": "cauchy"}, "uniform, normal, truncnormal"),
        ({"lower": -1e-5, "upper": 1e-5, "sigma": -1.0}, "sigma"),
    ],
)
def test_bad_bounds_and_distributions(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(deltatol.InvalidParameterError, match=match):
        Tolerance("upper_arm_1", **kwargs)  # type: ignore[arg-type]


def test_empty_spec_and_empty_sweep() -> None:
    with pytest.raises(deltatol.InvalidParameterError, match="at least one"):
        ToleranceSpec(())
    spec = ToleranceSpec.symmetric({"d1": 1e-4})
    with pytest.raises(deltatol.InvalidParameterError, match=">= 1"):
        variants.sweep(spec, 0)
    with pytest.raises(deltatol.InvalidParameterError, match="sweep, corners"):
        variants.generate(spec, "grid")


def test_sweep_corners_and_samples() -> None:
    spec = ToleranceSpec(
        (
            Tolerance("a", -1e-4, 1e-4),
            Tolerance("b", -2e-5, 6e-5, "truncnormal"),
            Tolerance("c", -1e-4, 1e-4, "normal", sigma=2e-5),
        )
    )
    sw = variants.sweep(spec, 10001)
    assert sw.shape == (30003, 3)
    assert sw[0, 0] == -1e-4 and sw[10000, 0] == 1e-4 and np.all(sw[:10001, 1:] == 0)
    assert sw[10001, 1] == -2e-5 and sw[20001, 1] == 6e-5
    assert variants.corners(spec).shape == (8, 3)
    assert set(np.round(variants.corners(spec)[:, 1] * 1e6).astype(int)) == {-20, 60}
    mc = variants.monte_carlo(spec, 20000, seed=3)
    assert np.array_equal(mc, variants.monte_carlo(spec, 20000, seed=3))
    assert np.all(np.abs(mc[:, 0]) <= 1e-4) and np.all((mc[:, 1] >= -2e-5) & (mc[:, 1] <= 6e-5))
    assert np.std(mc[:, 2]) == pytest.approx(2e-5, rel=0.03)
    assert np.std(mc[:, 0]) == pytest.approx(2e-4 / np.sqrt(12), rel=0.03)
    sob = variants.sobol(spec, 64, seed=1)
    assert sob.shape == (64 * 8, 3)


def test_cli_writes_urdf_variants_and_index(tmp_path: Path) -> None:
    out = tmp_path / "variants"
    assert (
        main(
            [
                "variants",
                "delta_revolute",
                "--tol",
                "upper_arm_1=50um",
                "--tol",
                "lower_arm_2=-20um:40um",
                "--mode",
                "corners",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    with open(out / "index.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 4
    assert {float(r["lower_arm_2_m"]) for r in rows} == {1.0 - 2e-5, 1.0 + 4e-5}
    # a written URDF is the variant: same kinematics as loading with the overrides
    row = rows[3]
    from_file = deltatol.load(out / row["file"])
    direct = deltatol.load(
        "delta_revolute", upper_arm_1=float(row["upper_arm_1_m"]), lower_arm_2=float(row["lower_arm_2_m"])
    )
    q = np.radians([10.0, 20.0, 30.0])
    assert np.allclose(from_file.fk(q), direct.fk(q), atol=1e-12)


def test_cli_bad_input_is_a_clear_message(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["variants", "abb_irb2600", "--tol", "d2=0.25mm", "--out", str(tmp_path)]) == 2
    assert "valid parameters are d1" in capsys.readouterr().err
    assert main(["variants", "abb_irb2600", "--tol", "d1=0.25", "--out", str(tmp_path)]) == 2
    assert "write units" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError):
        from deltatol.io.output import prepare_dir

        prepare_dir(blocker / "sub")
    assert main(["variants", "abb_irb2600", "--tol", "d1=0.25mm", "--out", str(blocker / "sub")]) == 2
