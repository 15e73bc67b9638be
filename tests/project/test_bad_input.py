"""Bad input gets a specific DeltatolError that names the bad value and the valid choices."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.kinematics import closed_form
from deltatol.tolerance.workspace import WorkspaceError


def test_unknown_robot_lists_bundled() -> None:
    with pytest.raises(deltatol.UnknownRobotError) as info:
        deltatol.load("delta_revolutee")
    assert "delta_revolute" in str(info.value) and "kuka_kr6" in str(info.value)
    assert info.value.name == "delta_revolutee"


def test_unknown_parameter_lists_valid() -> None:
    with pytest.raises(deltatol.UnknownParameterError) as info:
        deltatol.load("abb_irb2600", d2=0.1)
    assert info.value.name == "d2"
    assert {"d1", "a1", "a2", "a3", "d4", "d6"} <= set(info.value.choices)
    assert "d1" in str(info.value)


@pytest.mark.parametrize("value", [0.0, -0.1, float("nan"), float("inf"), "abc", True, "0.4deg", None])
def test_bad_lengths(value: object) -> None:
    with pytest.raises(deltatol.InvalidParameterError) as info:
        deltatol.load("delta_revolute", upper_arm_1=value)  # type: ignore[arg-type]
    assert info.value.name == "upper_arm_1"


def test_geometry_that_cannot_assemble() -> None:
    # rods far too short to reach the platform from the elbows
    with pytest.raises(deltatol.AssemblyError, match="cannot assemble"):
        deltatol.load("delta_revolute", lower_arm=0.05)


@pytest.mark.parametrize("q", [[0.1, 0.2], [[0.1, 0.2, 0.3, 0.4]], [[[0.1, 0.2, 0.3]]], []])
def test_q_of_the_wrong_shape(delta_revolute: deltatol.Robot, q: object) -> None:
    with pytest.raises(deltatol.ShapeError, match=r"\(3,\) or \(N, 3\)"):
        delta_revolute.fk(q)


def test_q_with_nan_names_the_rows(delta_revolute: deltatol.Robot) -> None:
    q = np.zeros((4, 3))
    q[2, 1] = np.nan
    with pytest.raises(deltatol.NonFiniteError) as info:
        delta_revolute.fk(q)
    assert info.value.rows == [2]


def test_q_outside_limits(delta_revolute: deltatol.Robot) -> None:
    q = np.radians([[10.0, 10.0, 10.0], [10.0, 95.0, 10.0]])
    with pytest.raises(deltatol.JointLimitError) as info:
        delta_revolute.fk(q)
    err = info.value
    assert err.rows == [1] and err.joint == "motor_2"
    assert err.upper == pytest.approx(np.radians(80.0))
    assert "motor_2" in str(err)


def test_unreachable_target(delta_revolute: deltatol.Robot) -> None:
    targets = np.array([[0.0, 0.0, -1.2], [0.0, 0.0, -3.0], [0.05, 0.0, -1.1]])
    sol = delta_revolute.solve_ik(targets)
    assert sol.ok.tolist() == [True, False, True] and sol.reasons[1]
    with pytest.raises(deltatol.UnreachableError) as info:
        delta_revolute.ik(targets)
    assert info.value.rows == [1]


def test_target_reachable_only_outside_the_limits(delta_revolute: deltatol.Robot) -> None:
    # high above: the closed form says the arms would have to point up beyond -40 deg
    target = np.array([[0.0, 0.0, -0.58]])
    q_cf, ok = closed_form.inverse(delta_revolute.closed_form(), target)
    assert ok[0] and np.all(q_cf < np.radians(-40.0))
    sol = delta_revolute.solve_ik(target)
    assert not sol.ok[0] and "limits" in sol.reasons[0]


def test_every_error_is_a_deltatol_error() -> None:
    for cls in (
        deltatol.UnknownRobotError,
        deltatol.UnknownParameterError,
        deltatol.InvalidParameterError,
        deltatol.ShapeError,
        deltatol.NonFiniteError,
        deltatol.JointLimitError,
        deltatol.AssemblyError,
        deltatol.UnreachableError,
        deltatol.ModelError,
        deltatol.UnitError,
    ):
        assert issubclass(cls, deltatol.DeltatolError)


def test_study_sizes_must_be_sensible(delta_revolute: deltatol.Robot) -> None:
    from deltatol.studies import delta_tolerance as dt
    from deltatol.studies import serial_links as sl
    from deltatol.tolerance.spec import ToleranceSpec

    with pytest.raises(deltatol.InvalidParameterError, match=">= 2"):
        dt.motor_grid(delta_revolute, 0)
    arm = deltatol.load("kuka_kr6")
    with pytest.raises(deltatol.InvalidParameterError, match="points"):
        sl.survey_points(arm, 0)
    spec = ToleranceSpec.symmetric({"d1": 1e-4})
    with pytest.raises(deltatol.InvalidParameterError, match="samples"):
        sl.sweep(arm, sl.survey_points(arm, 2), spec, samples=0)


# ----------------------------------------------------------------------------- the bad-input suite
# Every case: a bad input to a public function, the DeltatolError subclass it must raise, and a
# piece of text the message must contain: the bad value itself (or its row, column, joint).

A_URDF = """<robot name="two_link"><link name="base_link"/><link name="l1"/><link name="tool0"/>
<joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/>
  <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
<joint name="j2" type="revolute"><parent link="l1"/><child link="tool0"/>
  <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
</robot>"""
POSES = "motor_1_deg,motor_2_deg,motor_3_deg\n"
MEASURED = "motor_1_deg,motor_2_deg,motor_3_deg,x_mm,y_mm,z_mm\n"

#: file name -> contents (bytes for binary files); written once per session
FILES: dict[str, str | bytes] = {
    "empty.urdf": "",
    "not_xml.urdf": "a robot, but not in XML",
    "binary.urdf": bytes(range(256)) * 4,
    "no_joints.urdf": '<robot name="r"><link name="a"/></robot>',
    "ghost_parent.urdf": A_URDF.replace('<parent link="l1"/>', '<parent link="ghost"/>'),
    "nan_origin.urdf": A_URDF.replace('xyz="0.5 0 0"', 'xyz="nan 0 0"'),
    "huge_origin.urdf": A_URDF.replace('xyz="0.5 0 0"', 'xyz="1e300 0 0"'),
    "inf_origin.urdf": A_URDF.replace('xyz="0.5 0 0"', 'xyz="1e400 0 0"'),
    "unit_origin.urdf": A_URDF.replace('xyz="0.5 0 0"', 'xyz="1e400mm 0 0"'),
    "reversed_limit.urdf": A_URDF.replace('lower="-3" upper="3"', 'lower="3" upper="-3"', 1),
    "nan_limit.urdf": A_URDF.replace('lower="-3" upper="3"', 'lower="nan" upper="3"', 1),
    "zero_axis.urdf": A_URDF.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', 1),
    "twice_named.urdf": A_URDF.replace('name="j2"', 'name="j1"'),
    "cycle.urdf": A_URDF.replace('<parent link="base_link"/>', '<parent link="tool0"/>'),
    "two_parents.urdf": A_URDF.replace('<child link="tool0"/>', '<child link="l1"/>'),
    "good.urdf": A_URDF,
    "nan.toml": '[tolerances]\n"upper_arm_1" = nan\n',
    "huge.toml": '[tolerances]\n"upper_arm_1" = "1e400um"\n',
    "twice.toml": '[tolerances]\n"upper_arm_1" = "30um"\n"upper_arm_1" = "40um"\n',
    "overlap.toml": '[tolerances]\n"upper_arm_1" = "30um"\n"upper_arm_?" = "40um"\n',
    "flat_trunc.toml": '[tolerances]\n"upper_arm_1" = { lower = "0um", upper = "0um", distribution = "truncnormal" }\n',
    "binary.toml": b"\x00\x01\x02\xff",
    "poses_long_row.csv": POSES + "10,5,20,30\n",
    "poses_short_row.csv": POSES + "10,20\n",
    "poses_blank_lines.csv": POSES + "\n10,20,30\n\n40,x,60\n",
    "poses_deg_and_rad.csv": "motor_1_deg,motor_1_rad,motor_2_deg,motor_3_deg\n10,0.1,20,30\n",
    "poses_huge.csv": POSES + "1e400,20,30\n",
    "poses_binary.csv": bytes(range(256)) * 4,
    "measured_deg_and_rad.csv": "motor_1_deg,motor_1_rad,motor_2_deg,motor_3_deg,x_mm,y_mm,z_mm\n1,0.1,2,3,0,0,-1200\n",
    "measured_binary.csv": b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 8,
    "measured_x_deg.csv": "motor_1_deg,motor_2_deg,motor_3_deg,x_deg,y_mm,z_mm\n1,2,3,0,0,-1200\n",
    "measured_text.csv": MEASURED + "1,2,3,0,0,-1200\n4,5,6,0,zero,-1200\n",
}


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    folder = tmp_path_factory.mktemp("bad_input")
    out = {}
    for name, content in FILES.items():
        path = folder / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
        out[name] = str(path)
    return out


@pytest.fixture(scope="module")
def arm() -> deltatol.Robot:
    return deltatol.load("abb_irb2600")


class Ctx:
    """What the cases act on: the revolute Delta, a serial arm, the files and a tolerance spec."""

    def __init__(self, delta: deltatol.Robot, arm: deltatol.Robot, files: dict[str, str]) -> None:
        from deltatol.tolerance.spec import ToleranceSpec

        self.delta, self.arm, self.files = delta, arm, files
        self.spec = ToleranceSpec.parse(["upper_arm_1=30um"], delta.description)
        self.q = np.radians([[10.0, 20.0, 30.0], [40.0, 50.0, 60.0]])


@pytest.fixture(scope="module")
def ctx(delta_revolute: deltatol.Robot, arm: deltatol.Robot, files: dict[str, str]) -> Ctx:
    return Ctx(delta_revolute, arm, files)


def _spec(ctx: Ctx, *items: str) -> object:
    from deltatol.tolerance.spec import ToleranceSpec

    return ToleranceSpec.parse(list(items), ctx.delta.description)


def _tol(*args: object) -> object:
    from deltatol.tolerance.spec import Tolerance

    return Tolerance(*args)  # type: ignore[arg-type]


def _analyze(ctx: Ctx, q: object = None, spec: object = None, **kwargs: object) -> object:
    from deltatol.analysis.engine import analyze

    return analyze(ctx.delta, ctx.spec if spec is None else spec, ctx.q if q is None else q, **kwargs)  # type: ignore[arg-type]


def _identify(ctx: Ctx, names: object, measured: object = None) -> object:
    from deltatol.analysis.calibration import identify

    q = np.radians([[10.0, 20.0, 30.0], [40.0, 10.0, 5.0], [0.0, 0.0, 0.0], [60.0, 30.0, 10.0]])
    points = ctx.delta.fk(q) if measured is None else measured
    return identify(ctx.delta, q, points, names)  # type: ignore[arg-type]


def _variants(mode: str, spec: object, n: int = 4, seed: int = 0) -> object:
    from deltatol.tolerance import variants

    return variants.generate(spec, mode, n, seed)  # type: ignore[arg-type]


def _flat(distribution: str) -> object:
    from deltatol.tolerance.spec import Tolerance, ToleranceSpec

    return ToleranceSpec((Tolerance("upper_arm_1", 0.0, 0.0, distribution),))


def _toml(ctx: Ctx, name: str) -> object:
    from deltatol.tolerance.spec import ToleranceSpec

    return ToleranceSpec.from_toml(ctx.files[name], ctx.delta.description)


def _ws() -> object:
    from deltatol.tolerance import workspace

    return workspace


def _parse(ctx: Ctx, items: object) -> object:
    from deltatol.tolerance.spec import ToleranceSpec

    return ToleranceSpec.parse(items, ctx.delta.description)  # type: ignore[arg-type]


def _measured(ctx: Ctx, name: str) -> object:
    from deltatol.io.measurements import read_measurements

    return read_measurements(ctx.files[name], ctx.delta.actuated, ["angle"] * 3)


E = deltatol.errors
IDENTITY = np.eye(4)
LAST_ROW = np.eye(4)
LAST_ROW[3, 0] = 1.0  # a last row of 1 0 0 1: not a homogeneous transform
CASES = [
    # robot files: (case id, action, error class, text the message names)
    ("urdf empty", lambda c: deltatol.load(c.files["empty.urdf"]), E.ModelError, "not valid XML"),
    ("urdf not xml", lambda c: deltatol.load(c.files["not_xml.urdf"]), E.ModelError, "not valid XML"),
    ("urdf binary", lambda c: deltatol.load(c.files["binary.urdf"]), E.ModelError, "binary.urdf"),
    ("urdf no joints", lambda c: deltatol.load(c.files["no_joints.urdf"]), E.ModelError, "no joints"),
    ("urdf unknown parent", lambda c: deltatol.load(c.files["ghost_parent.urdf"]), E.ModelError, "'ghost'"),
    ("urdf nan origin", lambda c: deltatol.load(c.files["nan_origin.urdf"]), E.ModelError, "xyz='nan 0 0'"),
    ("urdf huge origin", lambda c: deltatol.load(c.files["huge_origin.urdf"]), E.ModelError, "xyz='1e300 0 0'"),
    ("urdf inf origin", lambda c: deltatol.load(c.files["inf_origin.urdf"]), E.ModelError, "xyz='1e400 0 0'"),
    ("urdf unit in origin", lambda c: deltatol.load(c.files["unit_origin.urdf"]), E.ModelError, "'1e400mm 0 0'"),
    ("urdf reversed limit", lambda c: deltatol.load(c.files["reversed_limit.urdf"]), E.ModelError, "lower='3'"),
    ("urdf nan limit", lambda c: deltatol.load(c.files["nan_limit.urdf"]), E.ModelError, "lower='nan'"),
    ("urdf zero axis", lambda c: deltatol.load(c.files["zero_axis.urdf"]), E.ModelError, "xyz='0 0 0'"),
    ("urdf joint named twice", lambda c: deltatol.load(c.files["twice_named.urdf"]), E.ModelError, "'j1'"),
    ("urdf cycle", lambda c: deltatol.load(c.files["cycle.urdf"]), E.ModelError, "cycle"),
    ("urdf two parents", lambda c: deltatol.load(c.files["two_parents.urdf"]), E.ModelError, "'l1'"),
    ("robot name none", lambda c: deltatol.load(None), E.UnknownRobotError, "'None'"),  # type: ignore[arg-type]
    # parameters, locks, tool
    (
        "override 1e400mm",
        lambda c: deltatol.load("delta_revolute", upper_arm_1="1e400mm"),
        E.InvalidParameterError,
        "1e400mm",
    ),
    ("override 1e300 m", lambda c: c.delta.variant(upper_arm_1=1e300), E.InvalidParameterError, "1e+300"),
    ("override complex", lambda c: c.delta.variant(upper_arm_1=0.4j), E.InvalidParameterError, "0.4j"),  # type: ignore[arg-type]
    ("override huge angle", lambda c: c.arm.variant(twist_2=1e10), E.InvalidParameterError, "twist_2"),
    (
        "override origin 1e300",
        lambda c: deltatol.load(c.files["good.urdf"], **{"j2.x": 1e300}),
        E.InvalidParameterError,
        "j2.x",
    ),
    (
        "lock nan",
        lambda c: deltatol.load(c.files["good.urdf"], lock={"j1": float("nan")}),
        E.InvalidParameterError,
        "nan",
    ),
    (
        "lock outside limits",
        lambda c: deltatol.load(c.files["good.urdf"], lock={"j1": 10.0}),
        E.InvalidParameterError,
        "10",
    ),
    ("lock text", lambda c: deltatol.load(c.files["good.urdf"], lock={"j1": "abc"}), E.InvalidParameterError, "'abc'"),
    ("lock unknown joint", lambda c: deltatol.load(c.files["good.urdf"], lock={"ghost": 0.0}), E.ModelError, "'ghost'"),
    ("tool frame unknown", lambda c: deltatol.load("delta_revolute", tool_frame="ghost"), E.ToolFrameError, "'ghost'"),
    # joint values and targets
    ("fk string", lambda c: c.delta.fk("abc"), E.NotNumbersError, "'abc'"),
    ("fk complex", lambda c: c.delta.fk([1j, 0, 0]), E.NotNumbersError, "1j"),
    ("fk bools", lambda c: c.delta.fk([True, False, True]), E.NotNumbersError, "True"),
    ("fk number strings", lambda c: c.delta.fk(["0.1", "0.2", "0.3"]), E.NotNumbersError, "'0.1'"),
    ("fk none", lambda c: c.delta.fk(None), E.NotNumbersError, "None"),
    ("fk ragged", lambda c: c.delta.fk([[1, 2, 3], [4, 5]]), E.NotNumbersError, "[4, 5]"),
    ("fk dates", lambda c: c.delta.fk(np.array(["2020-01-01"] * 3, dtype="datetime64[D]")), E.NotNumbersError, "2020"),
    ("jacobian complex", lambda c: c.arm.jacobian([1j, 0, 0, 0, 0, 0]), E.NotNumbersError, "1j"),
    ("ik string", lambda c: c.delta.ik("x"), E.NotNumbersError, "'x'"),
    ("ik nan target", lambda c: c.delta.ik([np.nan, 0.0, -1.2]), E.NonFiniteError, "rows 0"),
    ("pose string", lambda c: c.arm.pose("abcdef"), E.NotNumbersError, "'abcdef'"),
    ("ik_pose nan", lambda c: c.arm.solve_ik_pose(np.full((4, 4), np.nan), np.zeros(6)), E.NonFiniteError, "rows 0"),
    (
        "ik_pose not orthonormal",
        lambda c: c.arm.solve_ik_pose(np.diag([2.0, 1, 1, 1]), np.zeros(6)),
        E.RotationError,
        "not orthonormal",
    ),
    ("ik_pose det -1", lambda c: c.arm.solve_ik_pose(np.diag([-1.0, 1, 1, 1]), np.zeros(6)), E.RotationError, "det -1"),
    ("ik_pose last row", lambda c: c.arm.solve_ik_pose(LAST_ROW, np.zeros(6)), E.RotationError, "[1.0, 0.0, 0.0, 1.0]"),
    (
        "ik_pose second row bad",
        lambda c: c.arm.solve_ik_pose(np.stack([IDENTITY, np.diag([1.0, 1, -1, 1])]), np.zeros((2, 6))),
        E.RotationError,
        "rows 1",
    ),
    ("ik_pose string", lambda c: c.arm.solve_ik_pose("abc", np.zeros(6)), E.NotNumbersError, "'abc'"),
    # tolerances
    (
        "tol twice",
        lambda c: _spec(c, "upper_arm_1=30um", "upper_arm_1=40um"),
        E.ParameterConflictError,
        "'upper_arm_1=40um'",
    ),
    (
        "tol glob overlap",
        lambda c: _spec(c, "upper_arm_1=30um", "upper_arm_?=40um"),
        E.ParameterConflictError,
        "'upper_arm_?=40um'",
    ),
    (
        "tol leader and follower",
        lambda c: _spec(c, "upper_arm=30um", "upper_arm_1=30um"),
        E.ParameterConflictError,
        "'upper_arm_1'",
    ),
    ("tol infinite", lambda c: _spec(c, "upper_arm_1=1e400mm"), E.InvalidParameterError, "1e400mm"),
    ("tol infinite lower", lambda c: _spec(c, "upper_arm_1=-1e400mm:1um"), E.InvalidParameterError, "-1e400mm"),
    ("tol two colons", lambda c: _spec(c, "upper_arm_1=1um:2um:3um"), E.InvalidParameterError, "1um:2um:3um"),
    (
        "tol flat truncnormal",
        lambda c: _spec(c, "upper_arm_1=0um:0um@truncnormal"),
        E.InvalidParameterError,
        "upper_arm_1",
    ),
    (
        "tol flat normal no sigma",
        lambda c: _spec(c, "upper_arm_1=5um:5um@normal"),
        E.InvalidParameterError,
        "upper_arm_1",
    ),
    ("tol items none", lambda c: _parse(c, None), E.InvalidParameterError, "None"),
    ("tol unknown distribution", lambda c: _spec(c, "upper_arm_1=30um@gauss"), E.InvalidParameterError, "'gauss'"),
    ("tolerance object flat trunc", lambda c: _tol("x", 0.0, 0.0, "truncnormal"), E.InvalidParameterError, "'x'"),
    ("toml nan", lambda c: _toml(c, "nan.toml"), E.ToleranceFileError, "nan"),
    ("toml infinite", lambda c: _toml(c, "huge.toml"), E.ToleranceFileError, "1e400um"),
    ("toml key twice", lambda c: _toml(c, "twice.toml"), E.ToleranceFileError, "line 3"),
    ("toml overlap", lambda c: _toml(c, "overlap.toml"), E.ParameterConflictError, '"upper_arm_?"'),
    ("toml flat truncnormal", lambda c: _toml(c, "flat_trunc.toml"), E.ToleranceFileError, '"upper_arm_1"'),
    ("toml binary", lambda c: _toml(c, "binary.toml"), E.ToleranceFileError, "binary.toml"),
    # variants
    ("sobol flat", lambda c: _variants("sobol", _flat("uniform")), E.InvalidParameterError, "upper_arm_1"),
    ("monte carlo seed -1", lambda c: _variants("monte-carlo", c.spec, seed=-1), E.InvalidParameterError, "-1"),
    ("monte carlo 1e11", lambda c: _variants("monte-carlo", c.spec, n=10**11), E.TooLargeError, "100,000,000,000"),
    ("sweep 1e11", lambda c: _variants("sweep", c.spec, n=10**11), E.TooLargeError, "100,000,000,000"),
    # workspaces
    ("grid 100000", lambda c: _ws().joint_grid(c.delta, counts=100000), E.TooLargeError, "1,000,000,000,000,000 poses"),
    ("grid float count", lambda c: _ws().joint_grid(c.delta, counts=1.5), E.InvalidParameterError, "1.5"),
    ("grid bool count", lambda c: _ws().joint_grid(c.delta, counts=True), E.InvalidParameterError, "True"),
    (
        "grid range scalar",
        lambda c: _ws().joint_grid(c.delta, ranges={"motor_1": 0.1}, counts=3),
        E.InvalidParameterError,
        "0.1",
    ),
    ("sample seed -1", lambda c: _ws().joint_grid(c.arm, samples=10, seed=-1), E.InvalidParameterError, "-1"),
    ("sample seed 1.5", lambda c: _ws().joint_grid(c.arm, samples=10, seed=1.5), E.InvalidParameterError, "1.5"),
    (
        "box counts huge",
        lambda c: _ws().cartesian_grid(c.delta, box=((0, 0, -1.2), (0.1, 0.1, -1.0)), counts=10**6),
        E.TooLargeError,
        "poses",
    ),
    ("xy without plane", lambda c: _ws().parse_workspace(c.delta, xy="0:1,0:1"), E.InvalidParameterError, "'0:1,0:1'"),
    (
        "counts without box",
        lambda c: _ws().parse_workspace(c.delta, grid=3, counts="5"),
        E.InvalidParameterError,
        "'5'",
    ),
    (
        "pose row too long",
        lambda c: _ws().from_csv(c.files["poses_long_row.csv"], c.delta),
        WorkspaceError,
        "row 2 has 4 cells",
    ),
    (
        "pose row too short",
        lambda c: _ws().from_csv(c.files["poses_short_row.csv"], c.delta),
        WorkspaceError,
        "'motor_3_deg'",
    ),
    (
        "pose row after blank lines",
        lambda c: _ws().from_csv(c.files["poses_blank_lines.csv"], c.delta),
        WorkspaceError,
        "row 5, column 'motor_2_deg': 'x'",
    ),
    (
        "pose deg and rad",
        lambda c: _ws().from_csv(c.files["poses_deg_and_rad.csv"], c.delta),
        WorkspaceError,
        "'motor_1_rad'",
    ),
    ("pose 1e400", lambda c: _ws().from_csv(c.files["poses_huge.csv"], c.delta), WorkspaceError, "'1e400'"),
    (
        "pose binary",
        lambda c: _ws().from_csv(c.files["poses_binary.csv"], c.delta),
        WorkspaceError,
        "not a CSV text file",
    ),
    # analyze
    ("analyze nan pose", lambda c: _analyze(c, q=np.array([[np.nan, 0.0, 0.0]])), E.NonFiniteError, "rows 0"),
    ("analyze no poses", lambda c: _analyze(c, q=np.zeros((0, 3))), E.ShapeError, "(0, 3)"),
    ("analyze wrong width", lambda c: _analyze(c, q=np.zeros((2, 6))), E.ShapeError, "(2, 6)"),
    ("analyze q string", lambda c: _analyze(c, q="abc"), E.NotNumbersError, "'abc'"),
    ("analyze requirement text", lambda c: _analyze(c, requirement="0.1mm"), E.InvalidParameterError, "'0.1mm'"),
    ("analyze samples 2.5", lambda c: _analyze(c, requirement=1e-4, samples=2.5), E.InvalidParameterError, "2.5"),
    ("analyze samples -5", lambda c: _analyze(c, requirement=1e-4, samples=-5), E.InvalidParameterError, "-5"),
    ("analyze seed -1", lambda c: _analyze(c, requirement=1e-4, samples=10, seed=-1), E.InvalidParameterError, "-1"),
    (
        "analyze samples 1e12",
        lambda c: _analyze(c, requirement=1e-4, samples=10**12),
        E.TooLargeError,
        "1,000,000,000,000 samples",
    ),
    ("analyze not a spec", lambda c: _analyze(c, spec={"upper_arm_1": 3e-5}), E.InvalidParameterError, "'upper_arm_1'"),
    (
        "analyze flat truncnormal",
        lambda c: _analyze(c, spec=_flat("truncnormal"), requirement=1e-4, samples=10),
        E.InvalidParameterError,
        "upper_arm_1",
    ),
    # calibration
    ("identify unknown", lambda c: _identify(c, ["ghost"]), E.UnknownParameterError, "'ghost'"),
    (
        "identify twice",
        lambda c: _identify(c, ["upper_arm_1", "upper_arm_1"]),
        E.ParameterConflictError,
        "'upper_arm_1'",
    ),
    ("identify none", lambda c: _identify(c, []), E.IdentificationError, "[]"),
    ("identify limit", lambda c: _identify(c, ["motor_upper"]), E.InvalidParameterError, "'motor_upper'"),
    (
        "identify leader follower",
        lambda c: _identify(c, ["upper_arm", "upper_arm_1"]),
        E.ParameterConflictError,
        "'upper_arm_1'",
    ),
    (
        "identify nan",
        lambda c: _identify(c, ["upper_arm_1"], np.full((4, 3), np.nan)),
        E.NonFiniteError,
        "rows 0, 1, 2, 3",
    ),
    (
        "identify far points",
        lambda c: _identify(c, ["upper_arm_1"], np.tile([0.0, 0.0, -5.0], (4, 1))),
        E.IdentificationError,
        "diverged",
    ),
    ("measurements deg and rad", lambda c: _measured(c, "measured_deg_and_rad.csv"), E.DeltatolError, "'motor_1_rad'"),
    ("measurements binary", lambda c: _measured(c, "measured_binary.csv"), E.DeltatolError, "not a CSV text file"),
    ("measurements x_deg", lambda c: _measured(c, "measured_x_deg.csv"), E.UnitError, "'x_deg'"),
    (
        "measurements text cell",
        lambda c: _measured(c, "measured_text.csv"),
        E.DeltatolError,
        "row 3, column 'y_mm': 'zero'",
    ),
]


@pytest.mark.parametrize(("action", "error", "named"), [pytest.param(*c[1:], id=c[0]) for c in CASES])
def test_bad_input_is_refused_naming_the_value(ctx: Ctx, action: object, error: type[Exception], named: str) -> None:
    with pytest.raises(error) as info:
        action(ctx)  # type: ignore[operator]
    assert isinstance(info.value, deltatol.DeltatolError)
    assert named in str(info.value), str(info.value)


def test_size_limits_state_the_estimate_and_the_limit(
    delta_revolute: deltatol.Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    from deltatol import limits
    from deltatol.tolerance import variants, workspace
    from deltatol.tolerance.spec import ToleranceSpec

    # a grid is refused by its pose count, with the bytes of its joint values: 1e15 poses x 3 joints x 8 bytes
    with pytest.raises(deltatol.errors.TooLargeError) as grid:
        workspace.joint_grid(delta_revolute, counts=100_000)
    assert grid.value.estimate == 1e15 and grid.value.limit == workspace.MAX_POSES and grid.value.unit == "poses"
    assert "2.4e+16 bytes" in str(grid.value) and isinstance(grid.value, workspace.WorkspaceError)
    # memory limits are half of what is available: with 2 GB free, 5e7 samples of one parameter
    # (3 copies x 8 bytes x 5e7 = 1.2 GB) are refused and 1e6 (24 MB) are drawn
    monkeypatch.setattr(limits, "available_memory", lambda: 2_000_000_000)
    spec = ToleranceSpec.parse(["upper_arm_1=30um"], delta_revolute.description)
    with pytest.raises(deltatol.errors.TooLargeError) as big:
        variants.monte_carlo(spec, 50_000_000)
    assert big.value.estimate == 3 * 8 * 50_000_000 and big.value.limit == 1_000_000_000
    assert "1.2e+09 bytes" in str(big.value) and "1e+09 bytes" in str(big.value)
    assert variants.monte_carlo(spec, 1_000_000).shape == (1_000_000, 1)


def test_duplicated_pose_and_measurement_rows_are_warned_about(delta_revolute: deltatol.Robot, tmp_path: Path) -> None:
    from deltatol.io.measurements import read_measurements
    from deltatol.tolerance.workspace import from_csv

    poses = tmp_path / "poses.csv"
    poses.write_text("motor_1_deg,motor_2_deg,motor_3_deg\n10,20,30\n40,50,60\n10,20,30\n")
    with pytest.warns(deltatol.errors.DeltatolWarning, match="rows 2 and 4 give the same pose"):
        ws = from_csv(poses, delta_revolute)
    assert len(ws) == 3 and ws.ok.all()  # used as given (each row is one pose), never dropped
    measured = tmp_path / "measured.csv"
    measured.write_text("motor_1_deg,motor_2_deg,motor_3_deg,x_mm,y_mm,z_mm\n1,2,3,0,0,-1200\n1,2,3,0,0,-1200\n")
    with pytest.warns(deltatol.errors.DeltatolWarning, match="rows 2 and 3 are the same measurement"):
        q, _ = read_measurements(measured, delta_revolute.actuated, ["angle"] * 3)
    assert q.shape == (2, 3)
