"""``compensate --as-built`` with the URDF files ``deltatol variants`` writes, a deviation typed as
``+40um``, and ``calibrate``'s calibrated models (``calibrated.urdf`` loaded by plain Pinocchio,
``calibrated_kinematics.yaml`` read back)."""

from __future__ import annotations

import csv
import importlib.metadata
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import deltatol
from deltatol.cli import main
from deltatol.folders.as_built import read_as_built


def _text(values: object) -> list[str]:
    """Numbers in full precision, as CSV cells."""
    return [repr(float(v)) for v in np.asarray(values, dtype=float).ravel()]


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def _commands(folder: Path) -> np.ndarray:
    rows = _rows(folder / "compensation.csv")
    columns = [c for c in rows[0] if c.startswith("compensated_") or c.startswith("command")]
    assert columns, list(rows[0])
    return np.array([[float(r[c]) for c in columns] for r in rows])


@pytest.mark.slow
@pytest.mark.parametrize(
    ("robot", "tolerances"),
    [
        ("delta_revolute", ["upper_arm_?=30um", "lower_arm_1a=20um", "base_radius_2=20um"]),
        ("abb_irb2600", ["a2=50um", "d4=50um", "twist_2=0.01deg", "offset_3=0.01deg"]),
    ],
)
def test_compensate_with_a_variant_urdf_recovers_its_parameters(
    tmp_path: Path, robot: str, tolerances: list[str]
) -> None:
    variants = tmp_path / "variants"
    tol = [a for t in tolerances for a in ("--tol", t)]
    assert (
        main(
            [
                "variants",
                robot,
                *tol,
                "--mode",
                "monte-carlo",
                "--count",
                "2",
                "--seed",
                "7",
                "--out",
                str(variants),
                "--quiet",
            ]
        )
        == 0
    )
    index = _rows(variants / "index.csv")
    nominal = deltatol.load(robot)
    poses = tmp_path / "poses.csv"
    q = np.random.default_rng(2).uniform(nominal.lower, nominal.upper, size=(4, nominal.n_actuated)) * 0.5
    poses.write_text(
        ",".join(f"{j}_rad" for j in nominal.actuated) + "\n" + "\n".join(",".join(_text(r)) for r in q) + "\n"
    )
    for row in index:
        urdf = variants / row["file"]
        truth = {
            k.rsplit("_", 1)[0]: float(v)
            for k, v in row.items()
            if k.endswith(("_m", "_rad")) and "_deviation_" not in k
        }
        got = nominal.description.values({k: float(v) for k, v in read_as_built(str(urdf), nominal).items()})
        assert max(abs(got[k] - v) for k, v in truth.items()) < 1e-9
        untouched = [k for k in nominal.description.defaults if k not in truth and not nominal.description.leaders(k)]
        assert all(got[k] == nominal.parameters[k] for k in untouched if not nominal.description.followers(k))
        table = tmp_path / f"as_built_{row['variant']}.csv"  # the same values as a person's CSV
        table.write_text(
            "parameter,value\n"
            + "".join(f"{k},{v!r}{'rad' if k.startswith(('twist', 'offset')) else 'm'}\n" for k, v in truth.items())
        )
        out_urdf, out_csv = tmp_path / f"urdf_{row['variant']}", tmp_path / f"csv_{row['variant']}"
        common = [robot, "--poses", str(poses)]
        assert main(["compensate", *common, "--as-built", str(urdf), "--out", str(out_urdf)]) == 0
        assert main(["compensate", *common, "--as-built", str(table), "--out", str(out_csv)]) == 0
        assert np.allclose(_commands(out_urdf), _commands(out_csv), rtol=0, atol=2e-6)  # [deg], as printed


@pytest.mark.slow
def test_a_signed_as_built_value_is_a_deviation_from_the_nominal(tmp_path: Path) -> None:
    """``upper_arm_1=+40um`` is the nominal 400 mm + 40 um: the closed-form IK of a 400.04 mm arm."""
    from deltatol.kinematics import closed_form

    poses = tmp_path / "poses.csv"
    poses.write_text("motor_1_deg,motor_2_deg,motor_3_deg\n80,80,80\n10,20,30\n-30,40,50\n")
    runs = {}
    for label, item in (("deviation", "upper_arm_1=+40um"), ("absolute", "upper_arm_1=400.04mm")):
        runs[label] = tmp_path / label
        assert (
            main(
                [
                    "compensate",
                    "delta_revolute",
                    "--as-built-set",
                    item,
                    "--poses",
                    str(poses),
                    "--out",
                    str(runs[label]),
                ]
            )
            == 0
        )
    table = tmp_path / "as_built.csv"
    table.write_text("parameter,value\nupper_arm_1,+40um\nlower_arm_2,-30um\n")
    runs["csv"] = tmp_path / "csv"
    assert (
        main(
            ["compensate", "delta_revolute", "--as-built", str(table), "--poses", str(poses), "--out", str(runs["csv"])]
        )
        == 0
    )
    assert (runs["deviation"] / "compensation.csv").read_text() == (runs["absolute"] / "compensation.csv").read_text()
    built = deltatol.load("delta_revolute", upper_arm_1=0.40004, lower_arm_2=0.99997)  # the closed form's oracle
    nominal = deltatol.load("delta_revolute")
    desired = nominal.fk(np.radians([[80, 80, 80], [10, 20, 30], [-30, 40, 50]]))
    q_cf, ok = closed_form.inverse(built.closed_form(), desired)
    assert ok.all() and np.allclose(np.degrees(q_cf), _commands(runs["csv"]), rtol=0, atol=1e-5)


def _ur5() -> Path:
    robots = importlib.metadata.distribution("example-robot-data").locate_file(
        "cmeel.prefix/share/example-robot-data/robots"
    )
    return Path(str(robots)) / "ur_description" / "urdf" / "ur5_robot.urdf"


def _measure(robot: deltatol.Robot, true: deltatol.Robot, path: Path, count: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """Measurements of ``true`` at random poses with 5 um noise, written to ``path`` in full precision."""
    rng = np.random.default_rng(11)
    q = rng.uniform(np.maximum(robot.lower, -2.5), np.minimum(robot.upper, 2.5), size=(count, robot.n_actuated))
    p = true.fk(q) + rng.normal(0, 5e-6, size=(count, 3))
    header = [f"{j}_rad" for j in robot.actuated] + ["x_m", "y_m", "z_m"]
    path.write_text(
        ",".join(header) + "\n" + "".join(",".join(_text([*a, *b])) + "\n" for a, b in zip(q, p, strict=True))
    )
    return q, p


def _plain_residuals(urdf: str, joints: list[str], tool: str, q: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """Per pose, |FK - measured| [m] of a URDF text with plain Pinocchio (no deltatol)."""
    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    frame = model.getFrameId(tool)
    out = []
    for qi, pi in zip(q, measured, strict=True):
        full = pin.neutral(model)
        for name, value in zip(joints, qi, strict=True):
            full[model.joints[model.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(model, data, full)
        out.append(np.linalg.norm(data.oMf[frame].translation - pi))
    return np.array(out)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "truth", "parameters"),
    [
        ("abb_irb2600", {"a2": 0.70008, "d4": 0.79494, "a1": 0.15003}, None),
        ("ur5", {"elbow_joint.z": 0.42508, "wrist_1_joint.z": 0.39219, "shoulder_lift_joint.y": 0.13591},
         "elbow_joint.z,wrist_1_joint.z,shoulder_lift_joint.y,wrist_2_joint.y"),
    ],
)  # fmt: skip
def test_calibrate_writes_a_urdf_plain_pinocchio_fits_as_the_identified_model(
    tmp_path: Path, name: str, truth: dict[str, float], parameters: str | None
) -> None:
    from deltatol.analysis.calibration import default_parameters, identify

    source = str(_ur5()) if name == "ur5" else name
    robot = deltatol.load(source)
    q, measured = _measure(robot, robot.variant(**truth), tmp_path / "measured.csv")
    out = tmp_path / "cal"
    extra = ["--parameters", parameters] if parameters else []
    assert main(["calibrate", source, "--measurements", str(tmp_path / "measured.csv"), "--out", str(out), *extra]) == 0
    names = parameters.split(",") if parameters else default_parameters(robot)
    ident = identify(robot, q, measured, names)
    identified = robot.variant(**dict(zip(ident.names, ident.identified.tolist(), strict=True)))
    theirs = np.linalg.norm(identified.fk(q) - measured, axis=1)
    written = (out / "calibrated.urdf").read_text()
    plain = _plain_residuals(written, robot.actuated, robot.tool_name, q, measured)
    assert np.abs(plain - theirs).max() < 1e-9
    rms = json.loads((out / "identification.json").read_text())["rms_after_um"] * 1e-6
    assert abs(np.sqrt(np.mean(plain**2)) - rms) < 1e-9
    nominal_plain = _plain_residuals(robot.urdf, robot.actuated, robot.tool_name, q, measured)
    assert np.sqrt(np.mean(plain**2)) < 0.1 * np.sqrt(np.mean(nominal_plain**2))  # the calibration did something
    if name == "ur5":  # a Universal Robots arm: its kinematics yaml too, read back as the same parameters
        back = read_as_built(str(out / "calibrated_kinematics.yaml"), robot)
        want = {k: v for k, v in zip(ident.names, ident.identified.tolist(), strict=True) if v != robot.parameters[k]}
        assert set(back) == set(want) and all(abs(back[k] - v) < 1e-15 for k, v in want.items())  # type: ignore[operator]
    else:
        assert not (out / "calibrated_kinematics.yaml").exists()


@pytest.mark.slow
def test_a_closed_loop_calibrated_urdf_loads_in_plain_pinocchio(tmp_path: Path) -> None:
    robot = deltatol.load("delta_revolute")
    _measure(robot, robot.variant(upper_arm_2=0.40005), tmp_path / "measured.csv", count=20)
    assert (
        main(
            [
                "calibrate",
                "delta_revolute",
                "--measurements",
                str(tmp_path / "measured.csv"),
                "--out",
                str(tmp_path / "cal"),
            ]
        )
        == 0
    )
    model = pin.buildModelFromXML((tmp_path / "cal" / "calibrated.urdf").read_text())  # the open tree
    nominal = pin.buildModelFromXML(robot.urdf)
    assert model.njoints == nominal.njoints and [f.name for f in model.frames] == [f.name for f in nominal.frames]
    moved = [
        max(np.abs(a.translation - b.translation).max(), np.abs(a.rotation - b.rotation).max())
        for a, b in zip(model.jointPlacements, nominal.jointPlacements, strict=True)
    ]
    assert 1e-6 < max(moved) < 1e-3  # calibrated: some placements moved by about the identified deviations


def test_an_as_built_file_compensate_cannot_read_is_refused_with_what_it_takes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    poses = tmp_path / "poses.csv"
    poses.write_text("motor_1_deg,motor_2_deg,motor_3_deg\n10,20,30\n")
    (tmp_path / "built.urdf.xacro").write_text("<robot/>")
    (tmp_path / "other.urdf").write_text(
        '<robot name="o"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
        '<child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    for name, expected in (
        ("built.urdf.xacro", "a xacro is not an as-built robot"),
        ("missing.urdf", "cannot open it"),
        ("other.urdf", "not the same robot as delta_revolute"),
    ):
        command = ["compensate", "delta_revolute", "--as-built", str(tmp_path / name), "--poses", str(poses)]
        assert main([*command, "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert expected in err and "Traceback" not in err, err
    assert "more differences" in err and "joint 'motor_1' missing" in err  # a long list is cut
