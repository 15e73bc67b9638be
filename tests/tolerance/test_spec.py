"""Tolerance specifications as users write them: globs, asymmetric bounds, distributions, TOML
files, derived-parameter conflicts, joint-range parameters; `deltatol info` marks followers."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.cli import main
from deltatol.description.models import Description
from deltatol.errors import ParameterConflictError, ToleranceFileError
from deltatol.tolerance.spec import Tolerance, ToleranceSpec
from deltatol.units import parse_quantity

DATA = Path(__file__).parents[1] / "data"


@pytest.fixture(scope="module")
def revolute() -> Description:
    return deltatol.describe("delta_revolute")


def test_globs_expand_to_the_right_names(revolute: Description) -> None:
    spec = ToleranceSpec.parse(["upper_arm_?=30um", "lower_arm_[12]?=10um", "platform_radius_3=5um"], revolute)
    assert spec.names == [
        "upper_arm_1",
        "upper_arm_2",
        "upper_arm_3",
        "lower_arm_1a",
        "lower_arm_1b",
        "lower_arm_2a",
        "lower_arm_2b",
        "platform_radius_3",
    ]
    # a defaults-only parameter alone is a common-mode tolerance: its deviation moves all its followers
    assert ToleranceSpec.parse(["upper_arm=30um"], revolute).names == ["upper_arm"]
    moved = revolute.values({"upper_arm": 0.40003})
    assert [moved[f"upper_arm_{i}"] for i in (1, 2, 3)] == [0.40003] * 3
    assert revolute.followers("lower_arm_1") == ["lower_arm_1a", "lower_arm_1b"]
    assert revolute.leaders("lower_arm_1a") == ["lower_arm_1", "lower_arm"]
    # a glob never expands over the joint-range parameters
    assert ToleranceSpec.parse(["*_[0-9]?=10um"], revolute).names == [
        "lower_arm_1a",
        "lower_arm_1b",
        "lower_arm_2a",
        "lower_arm_2b",
        "lower_arm_3a",
        "lower_arm_3b",
    ]


def test_a_pattern_matching_nothing_lists_the_parameters(revolute: Description) -> None:
    with pytest.raises(deltatol.UnknownParameterError, match="pattern 'forearm_\\*' matches no parameter") as info:
        ToleranceSpec.parse(["forearm_*=30um"], revolute)
    assert "upper_arm_1" in info.value.choices
    with pytest.raises(deltatol.UnknownParameterError, match="unknown parameter 'upper_arm_4'"):
        ToleranceSpec.parse(["upper_arm_4=30um"], revolute)


def test_asymmetric_bounds_units_and_distributions_are_exact(revolute: Description) -> None:
    spec = ToleranceSpec.parse(
        [
            "lower_arm_1a=-20um:40um",
            "upper_arm_1=30um@normal",
            "upper_arm_2=0.03mm@truncnormal(10um)",
            "base_radius_1=1e-5:2e-5",
        ],
        revolute,
        sigma="5um",
    )
    a, b, c, d = spec.tolerances
    assert a == Tolerance("lower_arm_1a", -2e-05, 4e-05, "uniform", None)  # sigma is for the normal ones
    assert (b.lower, b.upper, b.distribution, b.sigma) == (-3e-05, 3e-05, "normal", 5e-06)
    assert (c.lower, c.upper, c.distribution, c.sigma) == (-3e-05, 3e-05, "truncnormal", 1e-05)
    assert (d.lower, d.upper) == (1e-05, 2e-05)  # a biased tolerance: both bounds above nominal
    arm = deltatol.describe("kuka_kr6")
    (twist,) = ToleranceSpec.parse(["twist_2=-0.01deg:0.02deg"], arm).tolerances
    # the values are exactly what the one units layer gives for each half (pi / 18000 is itself rounded)
    assert (twist.lower, twist.upper) == (parse_quantity("-0.01deg", "angle"), parse_quantity("0.02deg", "angle"))
    assert twist.upper == pytest.approx(math.pi / 9000, rel=1e-15, abs=0)


@pytest.mark.parametrize(
    ("item", "error", "match"),
    [
        ("upper_arm_1=1deg", deltatol.UnitError, "length"),
        ("upper_arm_1=40um:-20um", deltatol.InvalidParameterError, "lower bound above upper bound"),
        ("upper_arm_1=-30um", deltatol.InvalidParameterError, "must be positive"),
        ("upper_arm_1=30um@cauchy", deltatol.InvalidParameterError, "uniform, normal, truncnormal"),
        ("upper_arm_1=30um@uniform(5um)", deltatol.InvalidParameterError, "takes no sigma"),
        ("upper_arm_1", deltatol.InvalidParameterError, "PATTERN=BOUND"),
        ("upper_arm_1=50mm", deltatol.InvalidParameterError, "not a manufacturing tolerance"),
    ],
)
def test_bad_items_are_refused(revolute: Description, item: str, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        ToleranceSpec.parse([item], revolute)


def test_a_parameter_matched_twice_names_both_items(revolute: Description) -> None:
    with pytest.raises(ParameterConflictError) as info:
        ToleranceSpec.parse(["upper_arm_?=30um", "upper_arm_2=10um"], revolute)
    assert "'upper_arm_?=30um'" in str(info.value) and "'upper_arm_2=10um'" in str(info.value)
    assert isinstance(info.value, deltatol.InvalidParameterError)


@pytest.mark.parametrize(
    ("items", "leader", "follower"),
    [
        (["upper_arm=10um", "upper_arm_1=30um"], "upper_arm", "upper_arm_1"),
        (["lower_arm_1a=30um", "lower_arm=10um"], "lower_arm", "lower_arm_1a"),  # transitive, any order
        (["lower_arm_2*=10um"], "lower_arm_2", "lower_arm_2a"),  # one glob matching both
    ],
)
def test_derived_conflicts_are_refused(revolute: Description, items: list[str], leader: str, follower: str) -> None:
    with pytest.raises(ParameterConflictError, match="double counting") as info:
        ToleranceSpec.parse(items, revolute)
    assert info.value.names == [leader, follower]
    assert f"{leader!r} and {follower!r} cannot both be toleranced" in str(info.value)
    # the same rule for specs built in code
    with pytest.raises(ParameterConflictError):
        ToleranceSpec.symmetric({leader: 1e-5, follower: 1e-5}).check(revolute, revolute.defaults)


def test_limit_parameters_cannot_be_toleranced(revolute: Description) -> None:
    with pytest.raises(deltatol.InvalidParameterError, match=r"joint-range .* cannot be toleranced"):
        ToleranceSpec.parse(["motor_lower=0.01deg"], revolute)
    with pytest.raises(deltatol.InvalidParameterError, match="only joint-range parameters"):
        ToleranceSpec.parse(["slider_*=10um"], deltatol.describe("delta_prismatic"))
    with pytest.raises(deltatol.InvalidParameterError, match="joint-range"):
        ToleranceSpec.symmetric({"motor_upper": 1e-4}).check(revolute, revolute.defaults)


def test_toml_file_and_round_trip(revolute: Description, tmp_path: Path) -> None:
    file = tmp_path / "tol.toml"
    file.write_text(
        "[defaults]\n"
        'distribution = "normal"\n'
        'sigma = "8um"\n'
        "[tolerances]\n"
        '"upper_arm_?" = "30um"\n'
        '"lower_arm_1a" = { lower = "-20um", upper = "40um", distribution = "truncnormal", sigma = "10um" }\n'
        '"lower_arm_1b" = { bound = "-5um:15um", distribution = "uniform" }\n'
        '"base_radius_2" = "20um"\n'
        '"platform_radius_1" = "10um@uniform"\n'
    )
    spec = ToleranceSpec.from_toml(file, revolute)
    assert spec.names == [
        "upper_arm_1",
        "upper_arm_2",
        "upper_arm_3",
        "lower_arm_1a",
        "lower_arm_1b",
        "base_radius_2",
        "platform_radius_1",
    ]
    assert spec.tolerances[0] == Tolerance("upper_arm_1", -3e-05, 3e-05, "normal", 8e-06)
    assert spec.tolerances[3] == Tolerance("lower_arm_1a", -2e-05, 4e-05, "truncnormal", 1e-05)
    assert spec.tolerances[4] == Tolerance("lower_arm_1b", -5e-06, 1.5e-05, "uniform", None)
    assert spec.tolerances[5] == Tolerance("base_radius_2", -2e-05, 2e-05, "normal", 8e-06)
    assert spec.tolerances[6].distribution == "uniform"
    again = tmp_path / "again.toml"
    again.write_text(spec.to_toml())
    assert ToleranceSpec.from_toml(again, revolute) == spec
    # the same spec from the CLI items
    cli = ToleranceSpec.parse(
        [
            "upper_arm_?=30um",
            "lower_arm_1a=-20um:40um@truncnormal(10um)",
            "lower_arm_1b=-5um:15um@uniform",
            "base_radius_2=2e-5",
            "platform_radius_1=10um@uniform",
        ],
        revolute,
        distribution="normal",
        sigma="8um",
    )
    assert cli == spec


BAD_TOML = [
    ('[tolerance]\n"upper_arm_1" = "30um"\n', "[tolerance]", "valid ones are [defaults], [tolerances]"),
    ('[defaults]\nspread = "normal"\n[tolerances]\n"upper_arm_1" = "30um"\n', "'spread'", "distribution, sigma"),
    ('[defaults]\ndistribution = "gauss"\n[tolerances]\n"upper_arm_1" = "30um"\n', "[defaults]", "truncnormal"),
    ('[tolerances]\n"upper_arm_1" = "30 furlongz"\n', '"upper_arm_1"', "length unit"),
    ('[tolerances]\n"upper_arm_1" = "1deg"\n', '"upper_arm_1"', "m, mm, um"),
    (
        '[tolerances]\n"upper_arm_1" = { lower = "-1um", upper = "1um", distribution = "cauchy" }\n',
        '"upper_arm_1"',
        "uniform, normal, truncnormal",
    ),
    ('[tolerances]\n"upper_arm_1" = { lower = "40um", upper = "-20um" }\n', '"upper_arm_1"', "lower bound above upper"),
    (
        '[tolerances]\n"upper_arm_1" = { lower = "-20um", upper = "40um", tol = 1 }\n',
        "'tol'",
        "bound, lower, upper, distribution, sigma",
    ),
    ('[tolerances]\n"upper_arm_1" = { lower = "-20um" }\n', '"upper_arm_1"', "no 'upper'"),
    ('[tolerances]\n"upper_arm_1" = true\n', '"upper_arm_1"', "a table"),
    ('[tolerances]\n"upper_arm_1" = { lower = true, upper = "1um" }\n', "lower", "a number in SI"),
    ('[tolerances]\n"forearm" = "30um"\n', '"forearm"', "valid parameters are base_radius"),
    ('[tolerances]\n"motor_upper" = "0.01deg"\n', '"motor_upper"', "cannot be toleranced"),
    ('[tolerances]\nupper_arm_1 = "30um\n', "not valid TOML", "[tolerances]"),
    ("[defaults]\n", "no [tolerances] table", '"upper_arm_?" = "30um"'),
    ("[tolerances]\n", "[tolerances]", "at least one entry"),
    ('[tolerances]\nj2.x = "10um"\n', '"j2"', "quote parameter names"),
]


@pytest.mark.parametrize(("text", "entry", "choices"), BAD_TOML)
def test_bad_toml_entries_name_file_entry_and_choices(
    revolute: Description, tmp_path: Path, text: str, entry: str, choices: str
) -> None:
    file = tmp_path / "bad.toml"
    file.write_text(text)
    with pytest.raises(ToleranceFileError) as info:
        ToleranceSpec.from_toml(file, revolute)
    message = str(info.value)
    assert str(file) in message
    assert entry in message
    assert choices in message


def test_binary_missing_and_conflicting_toml_files(revolute: Description, tmp_path: Path) -> None:
    binary = tmp_path / "tol.toml"
    binary.write_bytes(bytes(range(256)))
    with pytest.raises(ToleranceFileError, match="not a text file"):
        ToleranceSpec.from_toml(binary, revolute)
    png = tmp_path / "image.toml"
    png.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    with pytest.raises(ToleranceFileError, match="not a text file"):
        ToleranceSpec.from_toml(png, revolute)
    with pytest.raises(ToleranceFileError, match="cannot read"):
        ToleranceSpec.from_toml(tmp_path / "missing.toml", revolute)
    with pytest.raises(ToleranceFileError, match="cannot read"):
        ToleranceSpec.from_toml(tmp_path, revolute)
    conflict = tmp_path / "conflict.toml"
    conflict.write_text('[tolerances]\n"upper_arm" = "10um"\n"upper_arm_3" = "30um"\n')
    with pytest.raises(ParameterConflictError, match="double counting") as info:
        ToleranceSpec.from_toml(conflict, revolute)
    assert str(conflict) in str(info.value) and '"upper_arm_3"' in str(info.value)
    twice = tmp_path / "twice.toml"
    twice.write_text('[tolerances]\n"upper_arm_?" = "10um"\n"upper_arm_3" = "30um"\n')
    with pytest.raises(ParameterConflictError, match='"upper_arm_\\?"'):
        ToleranceSpec.from_toml(twice, revolute)


def test_motor_and_slider_ranges_are_parameters() -> None:
    robot = deltatol.load("delta_revolute", motor_lower="-30deg", motor_upper="75deg")
    assert np.allclose(robot.lower, math.radians(-30), rtol=0, atol=1e-15)
    assert np.allclose(robot.upper, math.radians(75), rtol=0, atol=1e-15)
    nominal = deltatol.describe("delta_revolute")
    assert nominal.defaults["motor_lower"] == math.radians(-40)
    assert nominal.defaults["motor_upper"] == math.radians(80)
    assert nominal.kind("motor_lower") == "angle" and nominal.limits == ["motor_lower", "motor_upper"]
    # the motor range does not move the geometry
    q = np.radians([20.0, 30.0, 40.0])
    assert np.allclose(robot.fk(q), deltatol.load("delta_revolute").fk(q), rtol=0, atol=1e-12)
    prismatic = deltatol.load("delta_prismatic", slider_lower="-20mm", slider_upper="350mm")
    assert np.allclose(prismatic.lower, -0.02) and np.allclose(prismatic.upper, 0.35)
    assert deltatol.describe("delta_prismatic").kind("slider_lower") == "offset"
    with pytest.raises(deltatol.UnitError):
        deltatol.load("delta_revolute", motor_lower="-30mm")
    with pytest.raises(deltatol.InvalidParameterError, match="is empty"):
        deltatol.load("delta_revolute", motor_lower="85deg")


def test_info_marks_followers_and_limits(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", "delta_revolute"]) == 0
    out = capsys.readouterr().out
    lines = {line.split()[0]: line for line in out.splitlines() if line.startswith("    ")}
    assert "sets default of: upper_arm_1, upper_arm_2, upper_arm_3" in lines["upper_arm"]
    assert "follows upper_arm" in lines["upper_arm_1"] and "independent" in lines["upper_arm_1"]
    assert "sets default of: lower_arm_1a, lower_arm_1b" in lines["lower_arm_1"]
    assert "follows lower_arm" in lines["lower_arm_1"]
    assert "joint range" in lines["motor_lower"] and "-40.0000 deg" in lines["motor_lower"]


@pytest.mark.slow
def test_user_xacro_includes_the_installed_leg_macros(tmp_path: Path) -> None:
    user = tmp_path / "elsewhere" / "my_delta.urdf.xacro"
    user.parent.mkdir()
    shutil.copy(DATA / "my_delta.urdf.xacro", user)
    mine = deltatol.load(user, upper_arm="0.41")
    bundled = deltatol.load("delta_revolute", upper_arm="0.41")
    assert mine.actuated == bundled.actuated
    assert np.array_equal(mine.lower, bundled.lower) and np.array_equal(mine.upper, bundled.upper)
    q = np.radians([[0.0, 0.0, 0.0], [80.0, 80.0, 80.0], [-20.0, 35.0, 60.0]])
    assert np.abs(mine.fk(q) - bundled.fk(q)).max() < 1e-12


def test_roles_are_read_from_the_xacro(tmp_path: Path) -> None:
    text = (DATA / "my_delta.urdf.xacro").read_text()
    assert deltatol.describe(DATA / "my_delta.urdf.xacro").limits == [
        "motor_lower",
        "motor_upper",
    ]
    bad = tmp_path / "bad_role.urdf.xacro"
    bad.write_text(text.replace('kind="angle" role="limit"', 'kind="angle" role="setting"', 1))
    with pytest.raises(deltatol.ModelError, match="role 'setting'; valid roles: geometry, limit"):
        deltatol.describe(bad)


def test_one_file_holds_the_tolerances_and_the_free_ranges(revolute: Description, tmp_path: Path) -> None:
    """One format: [defaults], [tolerances] and [free]; each reader takes its table and accepts the others."""
    from deltatol.folders.allocation import read_free

    both = tmp_path / "both.toml"
    both.write_text(
        '[defaults]\ndistribution = "uniform"\ncost = { a = 0, b = 2, k = 1 }\n'
        '[tolerances]\n"upper_arm_1" = "30um"\n'
        '[free]\n"lower_arm_1a" = "5um:100um"\n'
    )
    spec = ToleranceSpec.from_toml(both, revolute)
    assert [t.name for t in spec.tolerances] == ["upper_arm_1"]
    assert spec.tolerances[0].upper == pytest.approx(30e-6, rel=1e-12)
    free = read_free(both, revolute)
    assert [f.name for f in free] == ["lower_arm_1a"]
    assert free[0].cost.b == 2
    only_free = tmp_path / "free.toml"
    only_free.write_text('[free]\n"lower_arm_1a" = "5um:100um"\n')
    with pytest.raises(ToleranceFileError, match=r"\[tolerances\]"):
        ToleranceSpec.from_toml(only_free, revolute)
    other = tmp_path / "other.toml"
    other.write_text('[tolerances]\n"upper_arm_1" = "30um"\n[extra]\nx = 1\n')
    with pytest.raises(ToleranceFileError, match=r"\[defaults\], \[tolerances\], \[free\]"):
        ToleranceSpec.from_toml(other, revolute)
    with pytest.raises(ToleranceFileError, match=r"\[defaults\], \[tolerances\], \[free\]"):
        read_free(other, revolute)
