"""Issue 20's silent wrong answers from typed values: a length or angle typed by a person carries a
unit (a bare number is refused, only 0 may be bare; the Python API stays SI); one number grammar for
every CSV cell and quantity; absurd values refused with the value; every input file a person gives
read through the one guard (a FIFO, a device, a folder, a huge sparse file refused before reading)."""

from __future__ import annotations

import math
import os
import signal
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol import units
from deltatol.cli import main
from deltatol.errors import InvalidParameterError, ToleranceFileError, UnitError
from deltatol.folders import allocation as allocation_files
from deltatol.io.measurements import MeasurementError, read_measurements
from deltatol.tolerance import workspace
from deltatol.tolerance.spec import Tolerance, ToleranceSpec

D = "delta_revolute"
TOL = ["--tol", "upper_arm_1=30um"]
TWO_LINK = (
    '<robot name="two_link"><link name="base_link"/><link name="l1"/><link name="tool0"/>'
    '<joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/><axis xyz="0 0 1"/>'
    '<limit lower="-3" upper="3" effort="0" velocity="1"/></joint>'
    '<joint name="j2" type="revolute"><parent link="l1"/><child link="tool0"/><origin xyz="0.5 0 0"/>'
    '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint></robot>'
)


@pytest.fixture
def no_hang() -> Iterator[None]:
    """A read that blocks (a FIFO without a writer) fails the test after 20 s instead of hanging it."""

    def expire(signum: int, frame: object) -> None:
        raise TimeoutError("the read blocked")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(20)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _refused(argv: list[str], capsys: pytest.CaptureFixture[str], *named: str) -> str:
    """Run the CLI: exit 2, one ``deltatol: error:`` line naming every string of ``named``."""
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    lines = [line for line in err.splitlines() if line.startswith("deltatol: error: ")]
    assert len(lines) == 1 and "Traceback" not in err, err
    for text in named:
        assert text in lines[0], lines[0]
    return lines[0]


# ----------------------------------------------------------------------------- 1. a typed value needs a unit


def _files(tmp_path: Path) -> dict[str, str]:
    files = {
        "two_link.urdf": TWO_LINK,
        "tol_bare.toml": '[tolerances]\n"upper_arm_1" = 3e-5\n',
        "tol_bare_string.toml": '[tolerances]\n"upper_arm_1" = "3e-5"\n',
        "tol_bare_lower.toml": '[tolerances]\n"upper_arm_1" = { lower = -2e-5, upper = "40um" }\n',
        "tol_bare_sigma.toml": (
            '[defaults]\nsigma = 1e-5\ndistribution = "normal"\n[tolerances]\n"upper_arm_1" = "30um"\n'
        ),
        "free_bare.toml": '[free]\n"upper_arm_1" = "2e-6:3e-4"\n',
        "free_bare_table.toml": '[free]\n"upper_arm_1" = { tightest = 2e-6, loosest = "300um" }\n',
        "as_built_bare.csv": "parameter,value\nupper_arm_1,0.4001\n",
    }
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    return {name: str(tmp_path / name) for name in files}


#: (case, argv with {f} for the files' folder, strings the error line must hold: option, value, units)
BARE = [
    ("set angle", ["info", D, "--set", "motor_upper=80"], ["--set motor_upper=80", "'80'", "deg"]),
    ("set length", ["info", D, "--set", "upper_arm=0.35"], ["--set upper_arm=0.35", "'0.35'", "mm"]),
    ("lock", ["info", "{f}/two_link.urdf", "--lock", "j1=0.5"], ["--lock j1=0.5", "'0.5'", "deg"]),
    ("tol", ["analyze", D, "--tol", "upper_arm_1=3e-5", "--out", "{out}"], ["--tol upper_arm_1=3e-5", "'3e-5'", "um"]),
    (
        "tol asymmetric",
        ["analyze", D, "--tol", "upper_arm_1=-2e-5:40um", "--out", "{out}"],
        ["--tol upper_arm_1=-2e-5:40um", "'-2e-5'", "um"],
    ),
    (
        "tol own sigma",
        ["analyze", D, "--tol", "upper_arm_1=30um@normal(1e-5)", "--out", "{out}"],
        ["--tol upper_arm_1=30um@normal(1e-5)", "'1e-5'", "um"],
    ),
    (
        "sigma",
        ["analyze", D, *TOL, "--distribution", "normal", "--sigma", "1e-5", "--out", "{out}"],
        ["--sigma", "'1e-5'", "um"],
    ),
    ("analyze require", ["analyze", D, *TOL, "--require", "80", "--out", "{out}"], ["--require", "'80'", "mm"]),
    (
        "allocate require",
        ["allocate", D, "--free", "upper_arm_?=2um:300um", "--require", "80", "--out", "{out}"],
        ["--require", "'80'", "mm"],
    ),
    (
        "free",
        ["allocate", D, "--free", "upper_arm_?=2e-6:300um", "--require", "0.1mm", "--out", "{out}"],
        ["--free upper_arm_?=2e-6:300um", "'2e-6'", "um"],
    ),
    (
        "joint range",
        ["analyze", D, *TOL, "--joint-range", "motor_1=0:1", "--out", "{out}"],
        ["--joint-range motor_1=0:1", "'1'", "deg"],
    ),
    (
        "box",
        ["analyze", D, *TOL, "--box", "-0.1:0.1,-0.1:0.1,-1.1:-1.0", "--out", "{out}"],
        ["--box -0.1:0.1,-0.1:0.1,-1.1:-1.0", "'-0.1'", "mm"],
    ),
    (
        "plane",
        ["analyze", D, *TOL, "--plane", "-1.05", "--xy", "-100mm:100mm,-100mm:100mm", "--out", "{out}"],
        ["--plane -1.05", "'-1.05'", "mm"],
    ),
    (
        "xy",
        ["analyze", D, *TOL, "--plane", "-1.05m", "--xy", "-0.1:0.1,-0.1:0.1", "--out", "{out}"],
        ["--xy -0.1:0.1,-0.1:0.1", "'-0.1'", "mm"],
    ),
    ("view q", ["view", D, "--q", "0.1,0.2,0.3", "--html", "{out}.html"], ["--q 0.1,0.2,0.3", "'0.1'", "deg"]),
    (
        "as-built-set",
        ["compensate", D, "--as-built-set", "upper_arm_1=0.4001", "--grid", "3", "--out", "{out}"],
        ["--as-built-set upper_arm_1=0.4001", "'0.4001'", "mm"],
    ),
    (
        "as-built csv value",
        ["compensate", D, "--as-built", "{f}/as_built_bare.csv", "--grid", "3", "--out", "{out}"],
        ["as_built_bare.csv row 2", "'0.4001'", "mm"],
    ),
    (
        "tol file bound",
        ["analyze", D, "--tol-file", "{f}/tol_bare.toml", "--out", "{out}"],
        ["tol_bare.toml", '"upper_arm_1"', "3e-05", "um"],
    ),
    (
        "tol file bound string",
        ["analyze", D, "--tol-file", "{f}/tol_bare_string.toml", "--out", "{out}"],
        ["tol_bare_string.toml", '"upper_arm_1"', "'3e-5'", "um"],
    ),
    (
        "tol file lower",
        ["analyze", D, "--tol-file", "{f}/tol_bare_lower.toml", "--out", "{out}"],
        ["tol_bare_lower.toml", "lower", "-2e-05", "um"],
    ),
    (
        "tol file defaults sigma",
        ["analyze", D, "--tol-file", "{f}/tol_bare_sigma.toml", "--out", "{out}"],
        ["tol_bare_sigma.toml", "[defaults] sigma", "1e-05", "um"],
    ),
    (
        "free file range",
        ["allocate", D, "--free-file", "{f}/free_bare.toml", "--require", "0.1mm", "--out", "{out}"],
        ["free_bare.toml", '"upper_arm_1"', "'2e-6'", "um"],
    ),
    (
        "free file table",
        ["allocate", D, "--free-file", "{f}/free_bare_table.toml", "--require", "0.1mm", "--out", "{out}"],
        ["free_bare_table.toml", "tightest", "2e-06", "um"],
    ),
]


@pytest.mark.parametrize(("argv", "named"), [pytest.param(c[1], c[2], id=c[0]) for c in BARE])
def test_a_bare_length_or_angle_typed_by_a_person_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], named: list[str]
) -> None:
    _files(tmp_path)
    out = tmp_path / "out"
    line = _refused([a.format(f=tmp_path, out=out) for a in argv], capsys, *named, "has no unit")
    assert "only 0 may be bare" in line
    assert not out.exists() and not Path(f"{out}.html").exists()


def test_a_bare_zero_passes_and_units_give_si(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    files = _files(tmp_path)
    assert main(["info", files["two_link.urdf"], "--lock", "j1=0"]) == 0
    assert "locked joints: j1" in capsys.readouterr().out
    # 75 deg typed is the motor range's top: info shows it back in degrees
    assert main(["info", D, "--set", "motor_upper=75deg", "--set", "upper_arm=350mm"]) == 0
    shown = capsys.readouterr().out
    assert "75.000] deg" in shown and "350.0000 mm" in shown
    # the rule itself: SI from the unit, exactly (pint's factors read as decimals)
    assert units.typed_quantity("0", "angle", "--q") == 0.0
    assert units.typed_quantity(0, "length", "file") == 0.0
    assert units.typed_quantity("80deg", "angle", "--set") == pytest.approx(80 * math.pi / 180, rel=1e-15)
    assert units.typed_quantity("0.1mm", "length", "--require") == 1e-4


def test_the_python_api_stays_si() -> None:
    robot = deltatol.load(D, upper_arm_1=0.4, motor_upper="75deg")
    assert robot.parameters["upper_arm_1"] == 0.4
    spec = ToleranceSpec.parse(["upper_arm_1=3e-5"], robot.description, "normal", "1e-5")
    assert spec.tolerances[0] == Tolerance("upper_arm_1", -3e-5, 3e-5, "normal", 1e-5)
    free = allocation_files.parse_free(["upper_arm_1=2e-6:3e-4"], robot.description)
    assert (free[0].tightest, free[0].loosest) == (2e-6, 3e-4)
    grid = workspace.joint_grid(robot, {"motor_1": (0.0, 0.5)}, counts=2)
    assert grid.q[:, 0].max() == 0.5


def test_to_toml_writes_units_and_reads_back_exactly(tmp_path: Path) -> None:
    abb = deltatol.describe("abb_irb2600")
    spec = ToleranceSpec(
        (
            Tolerance("d1", -1.2345678901234568e-05, 3e-05, "truncnormal", 7.000000000000001e-06),
            Tolerance("twist_2", -math.radians(0.01), math.radians(0.02)),
        )
    )
    text = spec.to_toml(abb)
    assert '"-1.2345678901234568e-05 m"' in text and " rad" in text
    path = tmp_path / "again.toml"
    path.write_text(text)
    assert ToleranceSpec.from_toml(path, abb) == spec


# ----------------------------------------------------------------------------- 2. one number grammar


@pytest.mark.parametrize(
    "cell", ["1_0", "1_000", "inf", "-inf", "nan", "NaN", "infinity", "0x10", "1e999", "\u0661\u0660", "1,5"]
)
def test_python_float_syntax_is_not_a_csv_number(cell: str) -> None:
    with pytest.raises(InvalidParameterError, match="row 2"):
        units.parse_number(cell, "row 2")


@pytest.mark.parametrize(("cell", "value"), [(" 1e5 ", 1e5), ("\t-0.5", -0.5), (".5", 0.5), ("5.", 5.0), ("+2", 2.0)])
def test_a_csv_number_with_whitespace(cell: str, value: float) -> None:
    assert units.parse_number(cell) == value


@pytest.mark.parametrize("cell", ["1_0", "inf", "nan", "infinity", "0x10", "1_000"])
def test_every_csv_reader_takes_the_one_grammar(
    delta_revolute: deltatol.Robot, tmp_path: Path, capsys: pytest.CaptureFixture[str], cell: str
) -> None:
    poses = tmp_path / "poses.csv"
    poses.write_text(f"motor_1_deg,motor_2_deg,motor_3_deg\n10,20,30\n{cell},20,30\n")
    with pytest.raises(workspace.WorkspaceError, match=rf"row 3, column 'motor_1_deg': '{cell}' is not a"):
        workspace.from_csv(poses, delta_revolute)
    measured = tmp_path / "measured.csv"
    measured.write_text(f"motor_1_deg,motor_2_deg,motor_3_deg,x_mm,y_mm,z_mm\n10,20,30,{cell},0,-1000\n")
    with pytest.raises(MeasurementError, match=rf"row 2, column 'x_mm': '{cell}' is not a"):
        read_measurements(measured, delta_revolute.actuated, ["angle"] * 3)
    built = tmp_path / "built.csv"
    built.write_text(f"parameter,identified_m\nupper_arm_1,{cell}\n")
    _refused(["compensate", D, "--as-built", str(built), "--grid", "3", "--out", str(tmp_path / "o")], capsys, cell)
    with pytest.raises(InvalidParameterError, match="write a number"):
        units.parse_quantity(f"{cell}mm", "length")


def test_a_pose_cell_with_odd_whitespace_is_its_number(delta_revolute: deltatol.Robot, tmp_path: Path) -> None:
    poses = tmp_path / "poses.csv"
    poses.write_text("motor_1_deg,motor_2_deg,motor_3_deg\n 10 ,\t20, 3e1 \n")
    ws = workspace.from_csv(poses, delta_revolute)
    assert np.array_equal(ws.q[0], np.radians([10.0, 20.0, 30.0]))


# ----------------------------------------------------------------------------- 3. absurd values


@pytest.mark.parametrize("distribution", ["normal", "truncnormal"])
def test_a_sigma_far_beyond_the_bounds_is_refused_naming_both(distribution: str) -> None:
    with pytest.raises(InvalidParameterError, match=r"sigma 1000 is over 10 times the half-width 3e-05") as info:
        Tolerance("upper_arm_1", -3e-5, 3e-5, distribution, 1000.0)
    assert info.value.value == 1000.0
    assert Tolerance("upper_arm_1", -3e-5, 3e-5, distribution, 3e-4).sigma == 3e-4  # 10 half-widths: allowed
    assert Tolerance("upper_arm_1", 1e-5, 1e-5, "normal", 1e-5).sigma == 1e-5  # zero width: a normal about it


def test_cli_sigma_beyond_the_bounds(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = str(tmp_path / "out")
    _refused(["analyze", D, "--tol", "upper_arm_1=30um@normal(1000m)", "--out", out], capsys, "1000", "3e-05")
    argv = ["analyze", D, *TOL, "--distribution", "truncnormal", "--sigma", "1km", "--out", out]
    _refused(argv, capsys, "1000", "3e-05")


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["info", D, "--set", "upper_arm=2km"], ["--set upper_arm=2km", "2000 m"]),
        (["info", D, "--set", "motor_upper=1e6deg"], ["--set motor_upper=1e6deg", "rad"]),
        (["analyze", D, *TOL, "--require", "1e999mm", "--out", "{out}"], ["--require", "'1e999mm'", "inf m"]),
        (["analyze", D, *TOL, "--box", "0m:5km,0m:1mm,-1.1m:-1m", "--out", "{out}"], ["--box", "'5km'"]),
    ],
    ids=["2 km arm", "a million degrees", "overflow", "5 km box"],
)
def test_non_finite_or_absurd_typed_values_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], named: list[str]
) -> None:
    _refused([a.format(out=tmp_path / "out") for a in argv], capsys, *named, "at most")


# ----------------------------------------------------------------------------- 4. input files guarded


def _special_files(tmp_path: Path) -> dict[str, str]:
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    sparse = tmp_path / "sparse.csv"
    with open(sparse, "wb") as fh:
        fh.truncate(2 * 2**30)  # 2 GB of holes: no disk used
    folder = tmp_path / "folder.csv"
    folder.mkdir()
    return {"fifo": str(fifo), "sparse": str(sparse), "folder": str(folder), "zero": "/dev/zero"}


SPECIAL = ["fifo", "sparse", "folder", "zero"]
WHY = {"fifo": "FIFO", "sparse": "MiB", "folder": "folder", "zero": "device"}


@pytest.mark.parametrize("kind", SPECIAL)
def test_every_input_file_is_refused_before_reading(
    delta_revolute: deltatol.Robot, tmp_path: Path, no_hang: None, kind: str
) -> None:
    path = _special_files(tmp_path)[kind]
    readers = [
        (lambda: workspace.from_csv(path, delta_revolute), workspace.WorkspaceError),
        (lambda: read_measurements(path, delta_revolute.actuated, ["angle"] * 3), MeasurementError),
        (lambda: ToleranceSpec.from_toml(path, delta_revolute.description), ToleranceFileError),
        (lambda: allocation_files.read_free(path, delta_revolute.description), ToleranceFileError),
    ]
    for read, error in readers:
        with pytest.raises(error) as info:
            read()
        assert path in str(info.value) and WHY[kind] in str(info.value)


@pytest.mark.parametrize("kind", SPECIAL)
def test_cli_input_files_are_refused_before_reading(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_hang: None, kind: str
) -> None:
    path = _special_files(tmp_path)[kind]
    out = str(tmp_path / "out")
    runs = [
        ["analyze", D, *TOL, "--poses", path, "--out", out],
        ["analyze", D, "--tol-file", path, "--out", out],
        ["allocate", D, "--free-file", path, "--require", "0.1mm", "--out", out],
        ["compensate", D, "--as-built", path, "--grid", "3", "--out", out],
        ["calibrate", D, "--measurements", path, "--out", out],
    ]
    for argv in runs:
        _refused(argv, capsys, path, WHY[kind])
    assert not Path(out).exists()


def test_unit_error_is_the_class_for_a_bare_number() -> None:
    with pytest.raises(UnitError) as info:
        units.typed_quantity("80", "angle", "--set motor_upper=80", "motor_upper")
    assert info.value.accepted == list(units.ANGLE_UNITS) and info.value.value == "80"


@pytest.mark.parametrize(
    ("argv", "where"),
    [
        (["--tol", "upper_arm_1=30um", "--require", "1deg"], "--require"),
        (["--tol", "upper_arm_1=1deg"], "--tol upper_arm_1=1deg"),
    ],
)
def test_a_wrong_unit_typed_names_the_option_and_no_bare_si(
    argv: list[str], where: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A typed value in a unit of the other dimension names the option that gave it, and does not
    offer a bare number (which is refused there) as the way out."""
    assert main(["analyze", "delta_revolute", "--grid", "3", *argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"deltatol: error: {where}") and "\n" not in err
    assert "an angle unit" in err and "bare number" not in err


@pytest.mark.parametrize(("header", "cell"), [("value", "nanm"), ("identified_m", "nan"), ("value", "0.4deg")])
def test_an_as_built_cell_that_is_refused_names_its_parameter(
    header: str, cell: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    built = tmp_path / "b.csv"
    built.write_text(f"parameter,{header}\nupper_arm_1,{cell}\n")
    argv = ["compensate", "delta_revolute", "--as-built", str(built), "--grid", "3", "--out", str(tmp_path / "c")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "row 2" in err and "upper_arm_1" in err and "\n" not in err and "bare number" not in err
