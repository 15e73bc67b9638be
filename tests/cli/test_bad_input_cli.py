"""Bad input on the command line: exit code 2, one ``deltatol: error:`` line naming the bad value,
no traceback, and nothing written (the refusal comes before any work). In-process through
``deltatol.cli.main``; a few through ``python -m deltatol`` as a user runs it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.cli import main

SIX_JOINTS = (
    '<robot name="six"><link name="base_link"/>'
    + "".join(f'<link name="l{i}"/>' for i in range(1, 7))
    + "".join(
        f'<joint name="j{i}" type="revolute"><parent link="{"base_link" if i == 1 else f"l{i - 1}"}"/>'
        f'<child link="l{i}"/><origin xyz="0.1 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/>'
        '<limit lower="-3" upper="3" effort="0" velocity="1"/></joint>'
        for i in range(1, 7)
    )
    + "</robot>"
)
TWO_LINK = (
    '<robot name="two_link"><link name="base_link"/><link name="l1"/><link name="tool0"/>'
    '<joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/><axis xyz="0 0 1"/>'
    '<limit lower="-3" upper="3" effort="0" velocity="1"/></joint>'
    '<joint name="j2" type="revolute"><parent link="l1"/><child link="tool0"/><origin xyz="0.5 0 0"/>'
    '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint></robot>'
)
POSES = "motor_1_deg,motor_2_deg,motor_3_deg\n"
MEASURED = "motor_1_deg,motor_2_deg,motor_3_deg,x_mm,y_mm,z_mm\n"
FILES: dict[str, str | bytes] = {
    "six.urdf": SIX_JOINTS,
    "two_link.urdf": TWO_LINK,
    "nan_origin.urdf": TWO_LINK.replace('xyz="0.5 0 0"', 'xyz="nan 0 0"'),
    "ghost_parent.urdf": TWO_LINK.replace('<parent link="l1"/>', '<parent link="ghost"/>'),
    "empty.urdf": "",
    "user_file.txt": "my notes, not to be replaced",
    "tolerances_binary.toml": b"\x00\x01\xff",
    "tolerances_overlap.toml": '[tolerances]\n"upper_arm_1" = "30um"\n"upper_arm_?" = "40um"\n',
    "poses_binary.csv": bytes(range(256)) * 4,
    "poses_deg_and_rad.csv": "motor_1_deg,motor_1_rad,motor_2_deg,motor_3_deg\n10,0.1,20,30\n",
    "poses_decimal_comma.csv": POSES + "10,5,20,30\n",
    "measured_binary.csv": b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 8,
    "measured_deg_and_rad.csv": "motor_1_deg,motor_1_rad,motor_2_deg,motor_3_deg,x_mm,y_mm,z_mm\n1,0.1,2,3,0,0,-1200\n",
    "measured_x_deg.csv": "motor_1_deg,motor_2_deg,motor_3_deg,x_deg,y_mm,z_mm\n1,2,3,0,0,-1200\n",
    "measured_text.csv": MEASURED + "1,2,3,0,0,-1200\n4,5,6,0,zero,-1200\n",
    "measured_short.csv": MEASURED + "1,2,3,0,0\n",
    "as_built_identified_text.csv": "parameter,identified_m\nupper_arm_1,abc\n",
    "as_built_short_row.csv": "parameter,value\nupper_arm_1\n",
    "as_built_two_columns.csv": "parameter,value,identified_m\nupper_arm_1,0.4m,0.41\n",
    "as_built_limit.csv": "parameter,value\nmotor_upper,100deg\n",
    "as_built_no_name.csv": "parameter,value\n,0.4m\n",
    "as_built_ok.csv": "parameter,value\nupper_arm_1,400.05mm\n",
    "as_built_twice.csv": "parameter,value\n\nupper_arm_1,0.4m\n\nupper_arm_1,0.41m\n",
    "study_truncated/summary.json": '{"study": "delta-tol',
    "analysis_truncated/summary.json": '{"robot": "delta_revolute", "error_model": "rod-pl',
    "study_bad_npz/workspace.npz": b"PK\x03\x04truncated",
    "html_folder/keep.txt": "x",
}


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from deltatol.folders.studies import STUDY_FORMAT_VERSION

    folder = tmp_path_factory.mktemp("bad_cli")
    for name, content in FILES.items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
    (folder / "study_bad_npz" / "summary.json").write_text(
        f'{{"study": "delta-tolerance", "format_version": {STUDY_FORMAT_VERSION}}}'
    )
    return folder


TOL = ["--tol", "upper_arm_1=30um"]
#: 6 + 6 + 6 + 3 = 21 toleranced origin parameters of the six-joint chain
SIX_CORNERS = ["variants", "{f}/six.urdf", "--tol", "j?.x=1um", "--tol", "j?.y=1um", "--tol", "j?.z=1um"]
SIX_CORNERS += ["--tol", "j[123].roll=1urad"]
D = "delta_revolute"
#: (case id, argv with {f} for the files' folder and {out} for a fresh output folder, text the error names)
CASES = [
    # robots and descriptions
    ("unknown robot", ["info", "delta_revolutee"], "'delta_revolutee'"),
    ("empty urdf", ["info", "{f}/empty.urdf"], "not valid XML"),
    ("urdf nan origin", ["info", "{f}/nan_origin.urdf"], "xyz='nan 0 0'"),
    ("urdf unknown parent", ["info", "{f}/ghost_parent.urdf"], "'ghost'"),
    ("set without value", ["info", D, "--set", "upper_arm_1"], "'upper_arm_1'"),
    ("set twice", ["info", D, "--set", "upper_arm_1=0.4m", "--set", "upper_arm_1=0.41m"], "'upper_arm_1' is set twice"),
    ("set angle on a length", ["info", D, "--set", "upper_arm_1=10deg"], "'10deg'"),
    ("set infinite", ["info", D, "--set", "upper_arm_1=1e400mm"], "'1e400mm'"),
    ("set unknown", ["info", D, "--set", "ghost=1m"], "'ghost'"),
    ("set negative length", ["info", D, "--set", "upper_arm_1=-0.4m"], "'-0.4m'"),
    ("lock twice", ["info", "{f}/two_link.urdf", "--lock", "j1=0", "--lock", "j1=1deg"], "'j1' is locked twice"),
    ("lock outside limits", ["info", "{f}/two_link.urdf", "--lock", "j1=200deg"], "'200deg'"),
    ("lock length on revolute", ["info", "{f}/two_link.urdf", "--lock", "j1=10mm"], "'10mm'"),
    ("tool unknown", ["info", D, "--tool", "ghost"], "'ghost'"),
    # variants: sizes, seeds, distributions
    (
        "corners of 21 parameters",
        [*SIX_CORNERS, "--mode", "corners", "--out", "{out}"],
        "2,097,152 files",
    ),
    (
        "monte carlo 1e9",
        ["variants", D, *TOL, "--mode", "monte-carlo", "--count", "1000000000", "--out", "{out}"],
        "--count 1000000000",
    ),
    (
        "sweep 1e9",
        ["variants", D, *TOL, "--mode", "sweep", "--count", "1000000000", "--out", "{out}"],
        "1,000,000,000 files",
    ),
    (
        "sobol 1e9",
        ["variants", D, *TOL, "--mode", "sobol", "--count", "1000000000", "--out", "{out}"],
        "4,000,000,000 files",
    ),
    (
        "variants seed -1",
        ["variants", D, *TOL, "--mode", "monte-carlo", "--count", "3", "--seed", "-1", "--out", "{out}"],
        "-1",
    ),
    ("variants n 0", ["variants", D, *TOL, "--mode", "monte-carlo", "--count", "0", "--out", "{out}"], "0"),
    (
        "sobol zero width",
        ["variants", D, "--tol", "upper_arm_1=0um:0um", "--mode", "sobol", "--count", "4", "--out", "{out}"],
        "upper_arm_1",
    ),
    (
        "truncnormal zero width",
        [
            "variants",
            D,
            "--tol",
            "upper_arm_1=0um:0um@truncnormal",
            "--mode",
            "monte-carlo",
            "--count",
            "4",
            "--out",
            "{out}",
        ],
        "upper_arm_1",
    ),
    ("tol twice", ["variants", D, *TOL, *TOL, "--out", "{out}"], "'upper_arm_1=30um'"),
    (
        "tol file binary",
        ["variants", D, "--tol-file", "{f}/tolerances_binary.toml", "--out", "{out}"],
        "tolerances_binary.toml",
    ),
    (
        "tol file overlap",
        ["variants", D, "--tol-file", "{f}/tolerances_overlap.toml", "--out", "{out}"],
        '"upper_arm_?"',
    ),
    ("sigma text", ["variants", D, *TOL, "--distribution", "normal", "--sigma", "abc", "--out", "{out}"], "'abc'"),
    ("no tolerances", ["variants", D, "--out", "{out}"], "--tol"),
    # analyze: sizes, workspace, requirement
    ("grid 100000", ["analyze", D, *TOL, "--grid", "100000", "--out", "{out}"], "2.4e+16 bytes"),
    ("grid 0", ["analyze", D, *TOL, "--grid", "0", "--out", "{out}"], "0"),
    (
        "grid 20 on a 6-joint arm",
        ["analyze", "abb_irb2600", "--tol", "d1=30um", "--grid", "20", "--out", "{out}"],
        "64,000,000 poses",
    ),
    (
        "samples 1e9",
        [
            "analyze",
            D,
            *TOL,
            "--grid",
            "3",
            "--require",
            "0.1mm",
            "--samples",
            "1000000000",
            "--quiet",
            "--out",
            "{out}",
        ],
        "1,000,000,000 samples",
    ),
    (
        "samples without requirement",
        ["analyze", D, *TOL, "--grid", "3", "--samples", "10", "--quiet", "--out", "{out}"],
        "--require",
    ),
    ("analyze seed -1", ["analyze", D, *TOL, "--grid", "3", "--seed", "-1", "--out", "{out}"], "-1"),
    ("require negative", ["analyze", D, *TOL, "--grid", "3", "--require", "-0.1mm", "--out", "{out}"], "-0.0001"),
    ("require in degrees", ["analyze", D, *TOL, "--grid", "3", "--require", "0.1deg", "--out", "{out}"], "'0.1deg'"),
    ("require text", ["analyze", D, *TOL, "--grid", "3", "--require", "abc", "--out", "{out}"], "'abc'"),
    ("require infinite", ["analyze", D, *TOL, "--grid", "3", "--require", "1e400mm", "--out", "{out}"], "inf"),
    ("poses binary", ["analyze", D, *TOL, "--poses", "{f}/poses_binary.csv", "--out", "{out}"], "poses_binary.csv"),
    (
        "poses deg and rad",
        ["analyze", D, *TOL, "--poses", "{f}/poses_deg_and_rad.csv", "--out", "{out}"],
        "'motor_1_rad'",
    ),
    (
        "poses decimal comma",
        ["analyze", D, *TOL, "--poses", "{f}/poses_decimal_comma.csv", "--out", "{out}"],
        "row 2 has 4 cells",
    ),
    ("poses missing", ["analyze", D, *TOL, "--poses", "{f}/none.csv", "--out", "{out}"], "none.csv"),
    ("box of two ranges", ["analyze", D, *TOL, "--box", "0:1,0:1", "--out", "{out}"], "'0:1,0:1'"),
    (
        "box counts huge",
        ["analyze", D, *TOL, "--box", "0m:0.1m,0m:0.1m,-1.2m:-1.0m", "--counts", "100000", "--out", "{out}"],
        "poses",
    ),
    ("plane below zero without xy", ["analyze", D, *TOL, "--plane", "-1200mm", "--out", "{out}"], "'-1200mm'"),
    ("xy without plane", ["analyze", D, *TOL, "--xy", "0:0.1,0:0.1", "--out", "{out}"], "'0:0.1,0:0.1'"),
    ("counts on a joint grid", ["analyze", D, *TOL, "--grid", "3", "--counts", "5", "--out", "{out}"], "'5'"),
    ("workspace samples on a delta", ["analyze", D, *TOL, "--workspace-samples", "50", "--out", "{out}"], "50"),
    (
        "workspace samples 1e9",
        ["analyze", "abb_irb2600", "--tol", "d1=30um", "--workspace-samples", "1000000000", "--out", "{out}"],
        "1000000000",
    ),
    ("joint range unknown", ["analyze", D, *TOL, "--joint-range", "ghost=0deg:10deg", "--out", "{out}"], "'ghost'"),
    (
        "joint range twice",
        [
            "analyze",
            D,
            *TOL,
            "--joint-range",
            "motor_1=0deg:5deg",
            "--joint-range",
            "motor_1=0deg:10deg",
            "--out",
            "{out}",
        ],
        "'motor_1'",
    ),
    (
        "truncnormal zero width analyze",
        ["analyze", D, "--tol", "upper_arm_1=0um:0um@truncnormal", "--grid", "3", "--out", "{out}"],
        "upper_arm_1",
    ),
    # compensate
    (
        "as-built identified text",
        ["compensate", D, "--as-built", "{f}/as_built_identified_text.csv", "--grid", "3", "--out", "{out}"],
        "'abc'",
    ),
    (
        "as-built short row",
        ["compensate", D, "--as-built", "{f}/as_built_short_row.csv", "--grid", "3", "--out", "{out}"],
        "row 2",
    ),
    (
        "as-built two columns",
        ["compensate", D, "--as-built", "{f}/as_built_two_columns.csv", "--grid", "3", "--out", "{out}"],
        "identified_m",
    ),
    (
        "as-built limit",
        ["compensate", D, "--as-built", "{f}/as_built_limit.csv", "--grid", "3", "--out", "{out}"],
        "'motor_upper'",
    ),
    (
        "as-built no name",
        ["compensate", D, "--as-built", "{f}/as_built_no_name.csv", "--grid", "3", "--out", "{out}"],
        "row 2",
    ),
    (
        "as-built set twice",
        [
            "compensate",
            D,
            "--as-built-set",
            "upper_arm_1=0.4m",
            "--as-built-set",
            "upper_arm_1=0.41m",
            "--grid",
            "3",
            "--out",
            "{out}",
        ],
        "upper_arm_1=0.41m",
    ),
    (
        "as-built file and set",
        [
            "compensate",
            D,
            "--as-built",
            "{f}/as_built_ok.csv",
            "--as-built-set",
            "upper_arm_1=0.41m",
            "--grid",
            "3",
            "--out",
            "{out}",
        ],
        "as_built_ok.csv",
    ),
    (
        "compensate seed -1",
        ["compensate", D, "--as-built-set", "upper_arm_1=0.4001m", "--grid", "3", "--seed", "-1", "--out", "{out}"],
        "-1",
    ),
    # studies on the wrong robot or with options they do not read
    ("serial-links on a delta", ["study", "serial-links", D, "--out", "{out}"], "'delta_revolute'"),
    ("sensitivity on an arm", ["study", "sensitivity", "abb_irb2600", "--out", "{out}"], "'abb_irb2600'"),
    ("calibration with a robot", ["study", "calibration", "kuka_kr6", "--out", "{out}"], "ROBOT"),
    ("delta-tolerance with points", ["study", "delta-tolerance", "--points", "3", "--out", "{out}"], "--points"),
    (
        "serial-links with grid",
        ["study", "serial-links", "kuka_kr6", "--grid", "5", "--out", "{out}"],
        "--grid",
    ),
    ("delta-tolerance grid huge", ["study", "delta-tolerance", "--grid", "100000", "--out", "{out}"], "--grid 100000"),
    (
        "sensitivity grid 0",
        ["study", "sensitivity", D, "--grid-plane", "0", "--out", "{out}"],
        "--grid-plane",
    ),
    (
        "sensitivity grid huge",
        ["study", "sensitivity", D, "--grid-plane", "1000000", "--out", "{out}"],
        "1,000,000,000,000 poses",
    ),
    (
        "serial samples huge",
        [
            "study",
            "serial-links",
            "kuka_kr6",
            "--link-samples",
            "1000000000",
            "--points",
            "1000",
            "--out",
            "{out}",
        ],
        "--link-samples 1000000000",
    ),
    ("serial seed -1", ["study", "serial-links", "kuka_kr6", "--seed", "-1", "--out", "{out}"], "-1"),
    # calibrate
    (
        "calibrate unknown parameter",
        ["calibrate", D, "--measurements", "{f}/measured_text.csv", "--parameters", "ghost", "--out", "{out}"],
        "'ghost'",
    ),
    (
        "calibrate parameter twice",
        [
            "calibrate",
            D,
            "--measurements",
            "{f}/measured_text.csv",
            "--parameters",
            "upper_arm_1,upper_arm_1",
            "--out",
            "{out}",
        ],
        "'upper_arm_1' is listed twice",
    ),
    (
        "calibrate empty name",
        ["calibrate", D, "--measurements", "{f}/measured_text.csv", "--parameters", "upper_arm_1,", "--out", "{out}"],
        "'upper_arm_1,'",
    ),
    (
        "calibrate limit",
        ["calibrate", D, "--measurements", "{f}/measured_text.csv", "--parameters", "motor_upper", "--out", "{out}"],
        "'motor_upper'",
    ),
    (
        "calibrate leader and follower",
        [
            "calibrate",
            D,
            "--measurements",
            "{f}/measured_text.csv",
            "--parameters",
            "upper_arm,upper_arm_1",
            "--out",
            "{out}",
        ],
        "'upper_arm_1'",
    ),
    (
        "measurements binary",
        ["calibrate", D, "--measurements", "{f}/measured_binary.csv", "--out", "{out}"],
        "measured_binary.csv",
    ),
    (
        "measurements deg and rad",
        ["calibrate", D, "--measurements", "{f}/measured_deg_and_rad.csv", "--out", "{out}"],
        "'motor_1_rad'",
    ),
    (
        "measurements x in degrees",
        ["calibrate", D, "--measurements", "{f}/measured_x_deg.csv", "--out", "{out}"],
        "'x_deg'",
    ),
    (
        "measurements text cell",
        ["calibrate", D, "--measurements", "{f}/measured_text.csv", "--out", "{out}"],
        "row 3, column 'y_mm': 'zero'",
    ),
    (
        "measurements short row",
        ["calibrate", D, "--measurements", "{f}/measured_short.csv", "--out", "{out}"],
        "'z_mm'",
    ),
    # view
    ("view q count", ["view", D, "--q", "10deg,20deg", "--html", "{out}.html"], "'10deg,20deg'"),
    ("view q text", ["view", D, "--q", "a,b,c", "--html", "{out}.html"], "'a'"),
    ("view q outside limits", ["view", D, "--q", "100deg,0deg,0deg", "--html", "{out}.html"], "1.74533"),
    ("view q negative in mm", ["view", D, "--q", "-1mm,0deg,0deg", "--html", "{out}.html"], "'-1mm'"),
    ("view truncated summary", ["view", D, "--study", "{f}/study_truncated", "--html", "{out}.html"], "summary.json"),
    (
        "view truncated analysis",
        ["view", D, "--study", "{f}/analysis_truncated", "--html", "{out}.html"],
        "summary.json",
    ),
    ("view truncated npz", ["view", D, "--study", "{f}/study_bad_npz", "--html", "{out}.html"], "workspace.npz"),
    ("view study missing", ["view", D, "--study", "{f}/none", "--html", "{out}.html"], "none"),
    ("view html is a folder", ["view", D, "--html", "{f}/html_folder"], "html_folder"),
    ("view html folder missing", ["view", D, "--html", "{f}/none/scene.html"], "scene.html"),
]


@pytest.mark.slow
@pytest.mark.parametrize(("argv", "named"), [pytest.param(c[1], c[2], id=c[0]) for c in CASES])
def test_bad_cli_input_is_one_error_line(
    files: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], named: str
) -> None:
    out = tmp_path / "out"
    args = [a.format(f=files, out=out) for a in argv]
    code = main(args)
    captured = capsys.readouterr()
    assert code == 2, captured.out + captured.err
    assert "Traceback" not in captured.err
    assert "deltatol: error: " in captured.err
    assert named in captured.err, captured.err
    assert not out.exists() and not (tmp_path / "out.html").exists()  # refused before anything was written


@pytest.mark.parametrize("command", ["analyze", "study", "variants", "calibrate", "reproduce"])
def test_an_output_folder_that_is_a_file_is_refused_and_kept(
    files: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    target = tmp_path / "notes.txt"
    target.write_text("my notes")
    argv = {
        "analyze": ["analyze", D, *TOL, "--grid", "3"],
        "study": ["study", "calibration"],
        "variants": ["variants", D, *TOL],
        "calibrate": ["calibrate", D, "--measurements", str(files / "measured_text.csv")],
        "reproduce": ["reproduce", "--quick"],
    }[command]
    assert main([*argv, "--out", str(target)]) == 2
    err = capsys.readouterr().err
    assert "notes.txt" in err and "existing file" in err and "Traceback" not in err
    assert target.read_text() == "my notes"  # the user's file is not replaced by a folder


def test_duplicated_rows_are_warned_about(files: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robot = deltatol.load(D)
    q_deg = np.array(
        [[10.0, 20.0, 30.0], [40.0, 10.0, 5.0], [10.0, 20.0, 30.0], [60.0, 30.0, 10.0], [20.0, 70.0, 40.0]]
    )
    points = robot.fk(np.radians(q_deg)) * 1e3
    rows = "".join(",".join(f"{v:.12g}" for v in [*a, *b]) + "\n" for a, b in zip(q_deg, points, strict=True))
    measured = tmp_path / "measured.csv"
    measured.write_text(MEASURED + rows)
    code = main(
        ["calibrate", D, "--measurements", str(measured), "--parameters", "upper_arm_1", "--out", str(tmp_path / "c")]
    )
    err = capsys.readouterr().err
    assert code == 0, err
    assert "deltatol: warning: " in err and "rows 2 and 4" in err and "Traceback" not in err


def test_a_package_path_that_is_not_a_folder_is_warned_about(files: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", D, "--package-path", str(files / "no_such_folder")]) == 0
    err = capsys.readouterr().err
    assert "deltatol: warning: --package-path" in err and "no_such_folder" in err


@pytest.mark.slow
def test_negative_values_reach_their_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # argparse alone reads "-1200mm" as an option ("expected one argument"); deltatol joins it to --plane
    poses = tmp_path / "out"
    code = main(
        [
            "analyze",
            D,
            *TOL,
            "--plane",
            "-1200mm",
            "--xy",
            "-10mm:10mm,-10mm:10mm",
            "--counts",
            "2",
            "--out",
            str(poses),
        ]
    )
    assert code == 0, capsys.readouterr().err
    assert (poses / "summary.json").is_file()


@pytest.mark.parametrize(
    ("argv", "named"),
    [(["analyze", D, *TOL, "--grid", "abc", "--out", "x"], "'abc'"), (["variants", D, "--mode", "all"], "'all'")],
    ids=["grid not a number", "unknown mode"],
)
def test_usage_errors_name_the_value(capsys: pytest.CaptureFixture[str], argv: list[str], named: str) -> None:
    with pytest.raises(SystemExit) as info:  # argparse's own refusal: usage and one error line
        main(argv)
    err = capsys.readouterr().err
    assert info.value.code == 2 and named in err and "Traceback" not in err


def _run(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-P", "-m", "deltatol", *argv], capture_output=True, text=True, timeout=120)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["analyze", D, *TOL, "--grid", "100000", "--out", "{out}"], "1,000,000,000,000,000 poses"),
        (["calibrate", D, "--measurements", "{f}/measured_binary.csv", "--out", "{out}"], "measured_binary.csv"),
        (["view", D, "--study", "{f}/study_truncated", "--html", "{out}.html"], "summary.json"),
    ],
    ids=["grid too large", "binary measurements", "truncated study"],
)
def test_as_a_user_runs_it(files: Path, tmp_path: Path, argv: list[str], named: str) -> None:
    done = _run(*(a.format(f=files, out=tmp_path / "out") for a in argv))
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert named in done.stderr and done.stderr.startswith("deltatol: error: ")
    assert not (tmp_path / "out").exists()
