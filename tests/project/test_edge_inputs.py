"""The last input and message edges (issue 20): API arguments of the wrong type or shape, study
folders read back, options that took a wrong value silently, messages that did not name the cause,
environment variables that break libraries. Each refusal is a ``DeltatolError`` naming the value."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import deltatol
from deltatol.cli import main
from deltatol.errors import DeltatolError, ModelError

#: a planar 2R arm (j1 about z at the base, j2 0.3 m out, tool0 0.2 m further)
ARM = (
    '<robot name="arm"><link name="base_link"/><link name="link1"/><link name="link2"/><link name="tool0"/>'
    '<joint name="j1" type="revolute"><parent link="base_link"/><child link="link1"/>'
    '<origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
    '<joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>'
    '<origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
    '<joint name="tool_joint" type="fixed"><parent link="link2"/><child link="tool0"/><origin xyz="0.2 0 0"/>'
    "</joint></robot>"
)
_J2_LIMIT = '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint><joint name="tool_joint"'


# --- descriptions: deltatol's own line names what urdfdom reports only on its stderr ----------


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (ARM.replace('<link name="tool0"/>', '<link name="tool0"/><link name="link2"/>'), r"'link2'.*unique"),
        (ARM.replace(_J2_LIMIT, '</joint><joint name="tool_joint"'), r"joint 'j2' is revolute but has no <limit>"),
        (
            ARM.replace('j2" type="revolute"', 'j2" type="prismatic"').replace(
                _J2_LIMIT, '</joint><joint name="tool_joint"'
            ),
            r"joint 'j2' is prismatic but has no <limit>",
        ),
        (
            ARM.replace(
                ' effort="1" velocity="1"/></joint><joint name="tool', ' velocity="1"/></joint><joint name="tool'
            ),
            r"'j2'.*no effort",
        ),
        (
            ARM.replace('effort="1" velocity="1"/></joint><joint name="tool', 'effort="1"/></joint><joint name="tool'),
            r"'j2'.*no velocity",
        ),
        (ARM.replace("<robot ", "<robo ").replace("</robot>", "</robo>"), r"root element is <robo>, not <robot>"),
        (ARM.replace('<link name="link2"/>', '<link name="link2"/><link/>'), r"<link> number 4 has no name attribute"),
        (ARM.replace('xyz="0.3 0 0"', 'xyz="0_3 0 0"'), r"joint 'j2'.*'0_3 0 0'.*three numbers"),
        (
            ARM.replace(
                'lower="-3" upper="3" effort="1" velocity="1"/></joint><joint name="tool',
                'lower="-3" upper="3_0" effort="1" velocity="1"/></joint><joint name="tool',
            ),
            r"'j2'.*upper='3_0'.*not a number",
        ),
    ],
    ids=[
        "link-twice",
        "revolute-no-limit",
        "prismatic-no-limit",
        "no-effort",
        "no-velocity",
        "root",
        "unnamed-link",
        "origin-underscore",
        "limit-underscore",
    ],
)
def test_description_defects_named_before_pinocchio(tmp_path: Path, text: str, expected: str) -> None:
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    with pytest.raises(ModelError, match=expected) as info:
        deltatol.load(path)
    assert "valid URDF model" not in str(info.value)
    assert main(["info", str(path)]) == 2


def test_description_checks_keep_valid_forms(tmp_path: Path) -> None:
    """What urdfdom accepts stays accepted: a continuous joint without <limit>; +.3 and 0. as numbers."""
    text = ARM.replace('j1" type="revolute"', 'j1" type="continuous"').replace(
        '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint><joint name="j2"', '</joint><joint name="j2"'
    )
    text = text.replace('xyz="0.3 0 0"', 'xyz="+.3 0 0."')
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    robot = deltatol.load(path)
    assert robot.model.njoints == 3


# --- options that took a wrong value silently ---------------------------------------------------


_ALLOCATE = ["allocate", "delta_revolute", "--grid", "2", "--free", "upper_arm_?=5um:100um", "--require", "0.1mm"]


@pytest.mark.parametrize("along", ["+-z", "-+x", "++y", "", "zz", "w"])
def test_along_is_one_axis_with_one_sign_at_most(
    tmp_path: Path, along: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*_ALLOCATE, f"--along={along}", "--out", str(tmp_path / "a"), "--in-process"]) == 2
    err = capsys.readouterr().err
    assert f"'{along}'" in err and "--along" in err and "+z, -z" in err
    assert not (tmp_path / "a").exists()


@pytest.mark.parametrize("option", ["--as-built-set", "--as-built"])
def test_as_built_refuses_a_joint_range_parameter_by_either_option(
    tmp_path: Path, option: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """A joint limit is no manufactured dimension: the typed item and the CSV row are refused alike."""
    value = "motor_upper=70deg"
    if option == "--as-built":
        path = tmp_path / "built.csv"
        path.write_text("parameter,value\nmotor_upper,70deg\n")
        value = str(path)
    assert main(["compensate", "delta_revolute", option, value, "--grid", "2", "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert "'motor_upper' is a joint-range (limit) parameter" in err and option in err


@pytest.mark.parametrize(
    ("argv", "option", "text"),
    [
        (["--grid", "\uff13"], "--grid", "\uff13"),  # a fullwidth 3: int() takes it
        (["--grid", "1_0"], "--grid", "1_0"),  # int() takes it as 10
        (["--grid", "2", "--samples", "\uff11\uff10"], "--samples", "\uff11\uff10"),
        (["--grid", "2", "--seed", "1_0"], "--seed", "1_0"),
        (["--grid", "2", "--cost-k", "1_0"], "--cost-k", "1_0"),  # float() takes it as 10.0
        (["--grid", "2", "--probability", "\uff10.9"], "--probability", "\uff10.9"),
        (["--grid", "2", "--probability", "nan"], "--probability", "nan"),
    ],
)
def test_typed_numbers_follow_the_one_ascii_grammar(
    tmp_path: Path, argv: list[str], option: str, text: str, capsys: pytest.CaptureFixture[str]
) -> None:
    base = [a for a in _ALLOCATE if a not in ("--grid", "2")]
    with pytest.raises(SystemExit) as info:
        main([*base, *argv, "--out", str(tmp_path / "a"), "--in-process"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {option}: {text!r} is not a" in err


def test_typed_counts_follow_the_one_ascii_grammar(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    box = ["--box", "0:10mm,0:10mm,-1200mm:-1190mm", "--counts", "1_0"]
    argv = ["analyze", "delta_revolute", *box, "--tol", "upper_arm_?=30um", "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    assert "'1_0' for parameter '--counts'" in capsys.readouterr().err


def test_typed_number_types_keep_ascii_numbers() -> None:
    from deltatol._arguments import real, whole

    assert whole(" 21 ") == 21 and whole("-3") == -3
    assert real("1.5e-3") == 1.5e-3 and real("-.5") == -0.5 and real("3.") == 3.0


def test_a_pose_file_whose_rows_all_fail_names_them(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    poses = tmp_path / "p.csv"
    poses.write_text("motor_1_deg,motor_2_deg,motor_3_deg\n1e308,20,30\n10,20,400\n")
    argv = [
        "analyze",
        "delta_revolute",
        "--poses",
        str(poses),
        "--tol",
        "upper_arm_?=30um",
        "--out",
        str(tmp_path / "o"),
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "no pose of the workspace can be used" in err
    assert "row 2: joint limit: motor_1" in err and "row 3: joint limit: motor_3" in err


# --- API types and shapes at the edge ----------------------------------------------------------


@pytest.fixture(scope="module")
def delta() -> deltatol.Robot:
    return deltatol.load("delta_revolute")


def _api_calls(robot: deltatol.Robot) -> dict[str, tuple[object, str]]:
    """Calls of the public API with one argument of a wrong type or shape: (call, the words the
    message must hold)."""
    import numpy as np

    from deltatol.kinematics import closed_form
    from deltatol.tolerance import workspace
    from deltatol.tolerance.spec import Tolerance, ToleranceSpec

    g = robot.closed_form()
    return {
        "parse-str-description": (
            lambda: ToleranceSpec.parse(["upper_arm_1=30um"], "delta_revolute"),  # type: ignore[arg-type]
            "'description'.*Description is expected.*not a str",
        ),
        "parse-robot-description": (
            lambda: ToleranceSpec.parse(["upper_arm_1=30um"], robot),  # type: ignore[arg-type]
            "'description'.*not a Robot",
        ),
        "toml-int-path": (
            lambda: ToleranceSpec.from_toml(5, robot.description),  # type: ignore[arg-type]
            "value 5 for parameter 'path'.*file path",
        ),
        "check-str": (
            lambda: ToleranceSpec.symmetric({"upper_arm_1": 1e-5}).check("x", {}),  # type: ignore[arg-type]
            "'description'",
        ),
        "symmetric-list": (
            lambda: ToleranceSpec.symmetric([("upper_arm_1", 1e-5)]),  # type: ignore[arg-type]
            "'values'.*mapping",
        ),
        "forward-shape": (lambda: closed_form.forward(g, np.zeros((2, 5))), r"forward's q.*\(2, 5\).*\(N, 3\)"),
        "inverse-3d": (lambda: closed_form.inverse(g, np.zeros((2, 3, 1))), r"inverse's p.*\(2, 3, 1\)"),
        "forward-empty": (lambda: closed_form.forward(g, np.zeros((0, 3))), r"\(0, 3\)"),
        "forward-geometry": (lambda: closed_form.forward("g", np.zeros((1, 3))), "'geom'.*DeltaGeometry"),  # type: ignore[arg-type]
        "geometry-rows": (
            lambda: closed_form.forward(closed_form.perturbed(g, ["upper_arm_1"], np.zeros((4, 1))), np.zeros((3, 3))),
            r"1 or 4 rows",
        ),
        "geometry-field": (
            lambda: closed_form.DeltaGeometry(
                "revolute", g.base_radius, g.platform_radius, np.array([0.4, 0.4]), g.lower_arm, g.leg_angle
            ),
            r"upper_arm has shape \(2,\)",
        ),
        "perturbed-str-names": (
            lambda: closed_form.perturbed(g, "upper_arm_1", np.zeros((2, 1))),  # type: ignore[arg-type]
            "'names'.*list",
        ),
        "perturbed-columns": (lambda: closed_form.perturbed(g, ["upper_arm_1"], np.zeros((2, 2))), r"\(M, 1\)"),
        "grid-str-robot": (lambda: workspace.joint_grid("delta_revolute", counts=3), "'robot'.*Robot is expected"),  # type: ignore[arg-type]
        "box-str-robot": (
            lambda: workspace.cartesian_grid("r", box=([0, 0, -1.2], [0.1, 0.1, -1.1])),  # type: ignore[arg-type]
            "'robot'",
        ),
        "csv-int-path": (lambda: workspace.from_csv(5, robot), "value 5 for parameter 'path'"),  # type: ignore[arg-type]
        "tolerance-name": (lambda: Tolerance(5, -1e-5, 1e-5), "value 5 for parameter 'name'"),  # type: ignore[arg-type]
        "spec-items": (lambda: ToleranceSpec((1, 2)), "each item is a deltatol.tolerance.spec.Tolerance, not a int"),  # type: ignore[arg-type]
        "proportional-str": (
            lambda: ToleranceSpec.proportional(robot.parameters, "upper_arm_1", "1e-5", ["upper_arm_2"]),  # type: ignore[arg-type]
            "'reference_tolerance'",
        ),
        "proportional-names": (
            lambda: ToleranceSpec.proportional(robot.parameters, "upper_arm_1", 1e-5, "upper_arm_2"),  # type: ignore[arg-type]
            "'names'.*list",
        ),
        "from-parameters-kind": (
            lambda: closed_form.DeltaGeometry.from_parameters("x", robot.parameters),
            "'x' for parameter 'kind'.*revolute, prismatic",
        ),
        "from-parameters-missing": (
            lambda: closed_form.DeltaGeometry.from_parameters("revolute", {}),
            "base_radius_1.*'values'.*needs these parameters",
        ),
        "jacobian-points": (
            lambda: closed_form.jacobian(g, np.zeros((2, 3)), np.zeros((3, 3))),
            r"\(2, 3\): one point",
        ),
        "parameter-columns": (
            lambda: closed_form.parameter_columns(g, ["upper_arm_1"], np.zeros((2, 3))),
            r"\(N, 3, 4, 3\)",
        ),
        "plane-numbers": (lambda: workspace.cartesian_grid(robot, plane=(0, 1, 2)), "'plane lo_xy'"),  # type: ignore[arg-type]
        "serpentine-str": (lambda: workspace.serpentine("abc"), "'shape'"),  # type: ignore[arg-type]
        "max-poses": (lambda: workspace.joint_grid(robot, counts=2, max_poses="x"), "'max_poses'"),  # type: ignore[arg-type]
    }


_CALLS = [
    "parse-str-description", "parse-robot-description", "toml-int-path", "check-str", "symmetric-list",
    "forward-shape", "inverse-3d", "forward-empty", "forward-geometry", "geometry-rows", "geometry-field",
    "perturbed-str-names", "perturbed-columns", "grid-str-robot", "box-str-robot", "csv-int-path",
    "tolerance-name", "spec-items", "proportional-str", "proportional-names", "from-parameters-kind",
    "from-parameters-missing", "jacobian-points", "parameter-columns", "plane-numbers", "serpentine-str",
    "max-poses",
]  # fmt: skip


@pytest.mark.parametrize("case", _CALLS)
def test_api_arguments_of_a_wrong_type_or_shape_are_refused(delta: deltatol.Robot, case: str) -> None:
    call, words = _api_calls(delta)[case]
    with pytest.raises(DeltatolError, match=words):
        call()  # type: ignore[operator]


def test_closed_form_keeps_good_batches(delta: deltatol.Robot) -> None:
    """(3,) and (N, 3) poses, and M geometries over 1 or M poses, as before: the platform centre
    from an independent sphere intersection (Newton on |B_i - C_i(p)| = l_i)."""
    import numpy as np

    from deltatol.kinematics import closed_form

    g = delta.closed_form()
    q = np.radians([20.0, 30.0, 40.0])
    p, ok = closed_form.forward(g, q)
    assert p.shape == (1, 3) and ok.all()
    centres = closed_form.sphere_centres(g, q)[0]
    x = np.array([0.0, 0.0, -1.0])
    for _ in range(50):  # Newton on the three sphere equations, below the base
        f = np.sum((x - centres) ** 2, axis=1) - g.lower_arm**2
        x = x - np.linalg.solve(2 * (x - centres), f)
    assert np.allclose(p[0], x, atol=1e-12)
    batch = closed_form.perturbed(g, ["upper_arm_1"], np.zeros((4, 1)))
    assert closed_form.forward(batch, q)[0].shape == (4, 3)
    assert np.allclose(closed_form.forward(batch, np.tile(q, (4, 1)))[0], x, atol=1e-12)


# --- study and analysis folders read back by view --study ------------------------------------


@pytest.fixture(scope="module")
def analysis_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An analyze folder of the revolute Delta on a 2^3 grid (8 poses)."""
    out = tmp_path_factory.mktemp("analysis") / "o"
    argv = ["analyze", "delta_revolute", "--grid", "2", "--tol", "upper_arm_?=30um", "--out", str(out), "--quiet"]
    assert main([*argv, "--in-process"]) == 0
    return out


def _copy(folder: Path, to: Path) -> Path:
    import shutil

    shutil.copytree(folder, to, symlinks=True)
    return to


def _cell(text: str, column: str, value: str, row: int = 2) -> str:
    """``text`` (a CSV table) with the cell of ``column`` in ``row`` (the header is row 1) replaced by ``value``."""
    lines = text.splitlines(keepends=True)
    cells = lines[row - 1].rstrip("\n").split(",")
    cells[lines[0].rstrip("\n").split(",").index(column)] = value
    lines[row - 1] = ",".join(cells) + "\n"
    return "".join(lines)


def _view(folder: Path, tmp_path: Path) -> int:
    return main(["view", "delta_revolute", "--study", str(folder), "--html", str(tmp_path / "s.html")])


@pytest.mark.slow
@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (lambda text: text[:300], r"worst_case.csv has \d pose rows, summary.json says 8 poses"),
        (lambda text: text.rstrip("\n")[:-3] + "\n", r"worst_case.csv row 9 has \d+ cells"),
        (lambda text: _cell(text, "error_um", "nan"), r"row 2, column 'error_um': 'nan'"),
        (lambda text: _cell(text, "x_mm", "1_0"), r"row 2, column 'x_mm': '1_0'"),
        (lambda text: text.replace("error_um", "err", 1), r"no column error_um"),
    ],
    ids=["cut-rows", "cut-cell", "nan", "underscore", "header"],
)
def test_view_validates_an_analysis_table(
    analysis_dir: Path, tmp_path: Path, edit: object, expected: str, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _copy(analysis_dir, tmp_path / "o")
    table = folder / "worst_case.csv"
    table.write_text(edit(table.read_text()))  # type: ignore[operator]
    assert _view(folder, tmp_path) == 2
    err = capsys.readouterr().err
    assert re.search(expected, err), err
    assert err.count("\n") == 1 and not (tmp_path / "s.html").exists()


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"poses": "8"}, r"entry 'poses' is '8', not a whole number"),
        ({"poses": True}, r"entry 'poses' is True"),
        ({"robot": None}, r"entry 'robot' is None, not a robot's name"),
        ({"parameters": {"upper_arm_1": "0.4"}}, r"entry 'parameters'"),
        ({"worst_pose_joints": {"motor_1": 0.1}}, r"'worst_pose_joints' names motor_1, not the robot's actuated"),
    ],
)
def test_view_validates_an_analysis_summary(
    analysis_dir: Path, tmp_path: Path, change: dict[str, object], expected: str, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    folder = _copy(analysis_dir, tmp_path / "o")
    summary = folder / "summary.json"
    summary.write_text(json.dumps({**json.loads(summary.read_text()), **change}))
    assert _view(folder, tmp_path) == 2
    err = capsys.readouterr().err
    assert "summary.json" in err and re.search(expected, err), err


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('{"robot": NaN}', r"summary.json is not standard JSON \(NaN is not a JSON number\)"),
        ('{"study": "delta-tolerance", "poses": Infinity}', r"not standard JSON \(Infinity"),
        ('{"format_version": 1}', r"summary.json has no entry 'study'"),
        ('{"study": 5}', r"entry 'study' is 5, not a study's name"),
    ],
)
def test_view_validates_a_study_summary(
    tmp_path: Path, text: str, expected: str, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "st"
    folder.mkdir()
    (folder / "summary.json").write_text(text)
    (folder / "worst_case.csv").write_text("x\n1\n")
    assert _view(folder, tmp_path) == 2
    err = capsys.readouterr().err
    assert re.search(expected, err), err


def test_view_validates_a_study_workspace(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    import numpy as np

    from deltatol.folders.studies import STUDY_FORMAT_VERSION

    folder = tmp_path / "st"
    folder.mkdir()
    summary = {"study": "delta-tolerance", "format_version": STUDY_FORMAT_VERSION, "poses": 4}
    (folder / "summary.json").write_text(json.dumps(summary))
    four = np.zeros((4, 3))
    np.savez(
        folder / "workspace.npz", q=four, nominal=four, tolerances=np.ones(2), deviated=four, errors=np.zeros((2, 5))
    )
    assert _view(folder, tmp_path) == 2
    assert re.search(r"workspace.npz: errors is float64 of shape \(2, 5\).*\(2, 4\)", capsys.readouterr().err)


# --- environment variables that break libraries ------------------------------------------------


def _run(argv: list[str], env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess[str]:
    """``python -m deltatol ARGV`` in a fresh process with ``env`` added (libraries read it when imported)."""
    full = {**os.environ, **env}
    return subprocess.run(
        [sys.executable, "-P", "-m", "deltatol", *argv],
        env=full,
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


_ANALYZE = ["analyze", "delta_revolute", "--grid", "2", "--tol", "upper_arm_?=30um", "--out", "o", "--quiet"]


@pytest.mark.parametrize("value", ["0", "-1", "abc", "\uff12"])
def test_a_bad_numba_thread_count_is_one_line_naming_it(tmp_path: Path, value: str) -> None:
    run = _run([*_ANALYZE, "--in-process"], {"NUMBA_NUM_THREADS": value}, tmp_path)
    assert run.returncode == 2, run.stderr
    assert run.stderr.count("\n") == 1 and "Traceback" not in run.stderr
    assert f"invalid value {value!r} for parameter 'NUMBA_NUM_THREADS (environment variable)'" in run.stderr


def test_a_numba_thread_count_check_keeps_good_values(monkeypatch: pytest.MonkeyPatch) -> None:
    from deltatol._environment import check_numba_threads

    for value in ("1", " 2 ", "64"):
        monkeypatch.setenv("NUMBA_NUM_THREADS", value)
        check_numba_threads()
    monkeypatch.delenv("NUMBA_NUM_THREADS")
    check_numba_threads()


@pytest.mark.slow
def test_mplbackend_does_not_matter_to_the_figures(tmp_path: Path) -> None:
    run = _run([*_ANALYZE, "--in-process"], {"MPLBACKEND": "nonsense"}, tmp_path)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "o" / "worst_case.png").read_bytes().startswith(b"\x89PNG")


@pytest.mark.slow
def test_pythonwarnings_error_does_not_break_a_scene(tmp_path: Path) -> None:
    """meshcat's import-time DeprecationWarning (pyzmq's old event loop) is no error of the user's;
    deltatol's own code still runs under the user's filter."""
    run = _run(["view", "delta_revolute", "--html", "s.html"], {"PYTHONWARNINGS": "error"}, tmp_path)
    assert run.returncode == 0, run.stderr
    assert "<html" in (tmp_path / "s.html").read_text().lower()


def test_a_dask_start_failure_names_the_dask_variables(monkeypatch: pytest.MonkeyPatch) -> None:
    from deltatol._environment import EnvironmentVariableError, dask_start_error

    for name in [n for n in os.environ if n.startswith("DASK_")]:
        monkeypatch.delenv(name)
    failure = RuntimeError("Nanny failed to start.")
    assert dask_start_error(failure) is failure  # nothing of the user's to name: Dask's own error
    monkeypatch.setenv("DASK_DISTRIBUTED__WORKER__MEMORY__TARGET", "banana")
    error = dask_start_error(failure)
    assert isinstance(error, EnvironmentVariableError)
    assert "DASK_DISTRIBUTED__WORKER__MEMORY__TARGET='banana'" in str(error) and "Nanny failed" in str(error)


@pytest.mark.slow
def test_a_bad_dask_variable_is_one_line_naming_it(tmp_path: Path) -> None:
    env = {"DASK_DISTRIBUTED__WORKER__MEMORY__TARGET": "banana"}
    run = _run([*_ANALYZE, "--workers", "1"], env, tmp_path)
    assert run.returncode == 2, run.stderr
    assert run.stderr.count("\n") == 1 and "DASK_DISTRIBUTED__WORKER__MEMORY__TARGET='banana'" in run.stderr
    assert not (tmp_path / "o").exists()


def test_view_takes_an_analysis_bound_without_a_finite_value(analysis_dir: Path, tmp_path: Path) -> None:
    """An empty bound_um cell (the CSV writer's NaN or infinity) is a bound not known: the error stands for it."""
    folder = _copy(analysis_dir, tmp_path / "o")
    table = folder / "worst_case.csv"
    table.write_text(_cell(_cell(table.read_text(), "bound_um", "inf"), "bound_um", "", row=3))
    assert _view(folder, tmp_path) == 0
    from deltatol.folders import scenes

    found = scenes.load_analysis(folder, deltatol.load("delta_revolute"))
    bound, error = found["bound_um"], found["error_um"]
    assert bound[0] == float("inf") and bound[1] == error[1]  # type: ignore[index]
