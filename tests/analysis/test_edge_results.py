"""Edge results: poses that fail never turn a result into NaN, Wilson bounds at the edges, parameters
that cannot move the tool, degenerate but legal input.

Oracles: the closed-form Delta (three-sphere intersection, no analysis engine) for which poses
assemble and for the worst corner by brute force; the same analysis run on the solved poses alone;
the Wilson interval's exact ends (1 at p = 1, 0 at p = 0); the URDF's own tree for which joints are
on the tool's chain.
"""

from __future__ import annotations

import itertools
import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.analysis import allocation as al
from deltatol.analysis.compensation import compensate
from deltatol.analysis.engine import analyze
from deltatol.analysis.statistics import wilson
from deltatol.cli import main
from deltatol.errors import AssemblyError, DeltatolWarning
from deltatol.folders import analysis as analysis_files
from deltatol.kinematics import closed_form
from deltatol.tolerance.spec import ToleranceSpec
from deltatol.view import analysis_plots

ARMS = ["upper_arm_1", "upper_arm_2", "upper_arm_3"]
#: joint poses [deg] of a Delta whose motor range is widened to 170 deg: the ones with a motor at
#: 170 deg do not assemble (the closed form says which)
POSES_DEG = [[0, 0, 0], [30, 30, 30], [0, 0, 170], [60, 20, 10], [170, 0, 0], [10, 40, 20]]
#: ``deltatol analyze`` of that Delta, in this process
WIDE_CLI = ["analyze", "delta_revolute", "--set", "motor_upper=170deg", "--tol", "upper_arm_?=30um", "--in-process"]


@pytest.fixture(scope="module")
def wide() -> deltatol.Robot:
    """The bundled revolute Delta with its motor range widened to 170 deg (a legal setting)."""
    return deltatol.load("delta_revolute", motor_upper=math.radians(170.0))


def assembles(robot: deltatol.Robot, q: np.ndarray) -> np.ndarray:
    """(N,) True where the closed form finds the platform (an oracle apart from the engine)."""
    return closed_form.forward(robot.closed_form(), q)[1]


def brute_worst(robot: deltatol.Robot, names: list[str], half: float, q: np.ndarray) -> np.ndarray:
    """(N,) the exact worst error over every corner of ``+-half`` by the closed form [m]."""
    geom = robot.closed_form()
    p0, ok0 = closed_form.forward(geom, q)
    assert ok0.all()
    worst = np.zeros(len(q))
    for signs in itertools.product((-1.0, 1.0), repeat=len(names)):
        built = closed_form.perturbed(geom, names, half * np.array(signs)[None, :])
        one = closed_form.DeltaGeometry(
            built.kind, **{f: getattr(built, f)[0] for f in closed_form.LEG_PARAMETERS}, leg_angle=built.leg_angle
        )
        p, ok = closed_form.forward(one, q)
        assert ok.all()
        worst = np.maximum(worst, np.linalg.norm(p - p0, axis=1))
    return worst


# ----------------------------------------------------------------------------- failed poses


def test_failed_poses_are_left_out_of_every_aggregate_of_an_analysis(wide: deltatol.Robot) -> None:
    q = np.radians(POSES_DEG)
    ok = assembles(wide, q)
    assert ok.sum() == 4  # the two poses with a motor at 170 deg do not assemble
    spec = ToleranceSpec.parse(["upper_arm_?=30um"], wide.description)
    found = analyze(wide, spec, q, requirement=1e-4, samples=200)
    alone = analyze(wide, spec, q[ok], requirement=1e-4, samples=200)
    assert found.failed_rows.tolist() == np.flatnonzero(~ok).tolist()
    assert np.array_equal(found.rows, np.flatnonzero(ok)) and np.array_equal(found.q, q[ok])
    assert np.array_equal(found.failed_q, q[~ok]) and len(found.failed_reasons) == 2
    for a, b in [
        (found.worst.error, alone.worst.error),
        (found.moments.rss, alone.moments.rss),
        (found.points, alone.points),
        (found.probability.p_within, alone.probability.p_within),  # type: ignore[union-attr]
        (found.contributions.worst_case, alone.contributions.worst_case),
        (found.contributions.percent_variance, alone.contributions.percent_variance),
    ]:
        assert np.isfinite(a).all() and np.allclose(a, b, rtol=1e-12, atol=0)
    # the worst case against the closed form's brute force over the 8 corners
    assert np.allclose(found.worst.error, brute_worst(wide, ARMS, 30e-6, q[ok]), rtol=1e-9, atol=1e-13)
    mine, theirs = analysis_files.summary(found), analysis_files.summary(alone)
    for key in ("worst_error_um", "largest_rss_um", "largest_upper_bound_um", "mean_probability"):
        assert math.isfinite(mine[key]) and mine[key] == pytest.approx(theirs[key], rel=1e-12)  # type: ignore[arg-type]
    assert mine["poses_meeting_requirement_worst_case"] == theirs["poses_meeting_requirement_worst_case"]
    assert mine["poses_not_solved"] == 2 and [f["pose"] for f in mine["not_solved"]] == [2, 4]  # type: ignore[attr-defined]
    text = found.failures()
    assert text.startswith("2 of 6 poses given were not solved") and "motor_3 = 170 deg" in text


@pytest.mark.slow
def test_cli_analyze_with_failing_poses_reports_them_and_no_nan(
    wide: deltatol.Robot, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    poses = tmp_path / "poses.csv"
    poses.write_text("motor_1_deg,motor_2_deg,motor_3_deg\n" + "".join(f"{a},{b},{c}\n" for a, b, c in POSES_DEG))
    out = tmp_path / "out"
    code = main(
        [*WIDE_CLI, "--poses", str(poses), "--require", "0.1mm", "--samples", "100", "--out", str(out), "--quiet"]
    )
    assert code in (0, None)
    printed = capsys.readouterr().out
    assert "nan" not in printed.lower() and "over 4 poses" in printed
    assert "2 of 6 poses given were not solved" in printed
    text = (out / "summary.json").read_text()
    assert "NaN" not in text and json.loads(text)["poses_not_solved"] == 2
    q = np.radians(POSES_DEG)
    ok = assembles(wide, q)
    worst = brute_worst(wide, ARMS, 30e-6, q[ok]).max()
    assert json.loads(text)["worst_error_um"] == pytest.approx(worst * 1e6, rel=1e-9)
    for name in ("worst_case.csv", "statistics.csv"):
        assert "nan" not in (out / name).read_text().lower()
    assert "not solved" in (out / "report.html").read_text()


def test_no_pose_solved_is_an_error(wide: deltatol.Robot, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    q = np.radians([[0, 0, 170], [170, 0, 0]])
    assert not assembles(wide, q).any()
    spec = ToleranceSpec.parse(["upper_arm_?=30um"], wide.description)
    with pytest.raises(AssemblyError, match="no pose of the 2 given"):
        analyze(wide, spec, q)
    with pytest.raises(AssemblyError, match="none of the 2 poses"):
        al.allocate(wide, [al.FreeParameter(n, 2e-6, 3e-4) for n in ARMS], q, al.Requirement(1e-4), compare=False)
    with pytest.raises(AssemblyError, match="none of the 2 poses"):
        compensate(wide, wide.variant(upper_arm_1=0.40005), q)
    poses = tmp_path / "poses.csv"
    poses.write_text("motor_1_deg,motor_2_deg,motor_3_deg\n0,0,170\n170,0,0\n")
    code = main([*WIDE_CLI, "--poses", str(poses), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("deltatol: error:") and "Traceback" not in err


@pytest.mark.slow
def test_failed_poses_are_left_out_of_an_allocation(wide: deltatol.Robot) -> None:
    q = np.radians(POSES_DEG)
    ok = assembles(wide, q)
    free = [al.FreeParameter(n, 2e-6, 3e-4) for n in ARMS]
    found = al.allocate(wide, free, q, al.Requirement(1e-4), compare=False)
    alone = al.allocate(wide, free, q[ok], al.Requirement(1e-4), compare=False)
    assert found.failed_rows.tolist() == np.flatnonzero(~ok).tolist() and np.array_equal(found.q, q[ok])
    assert np.allclose(found.design.upper, alone.design.upper, rtol=1e-12)
    cert = found.design.certificate
    assert math.isfinite(cert.worst) and cert.worst == pytest.approx(alone.design.certificate.worst, rel=1e-12)
    # the allocation meets the requirement at every solved pose, by the closed form
    t = found.design.upper
    geom = wide.closed_form()
    p0, _ = closed_form.forward(geom, q[ok])
    for signs in itertools.product((-1.0, 1.0), repeat=3):
        built = closed_form.perturbed(geom, ARMS, (np.array(signs) * t)[None, :])
        one = closed_form.DeltaGeometry(
            built.kind, **{f: getattr(built, f)[0] for f in closed_form.LEG_PARAMETERS}, leg_angle=built.leg_angle
        )
        assert np.linalg.norm(closed_form.forward(one, q[ok])[0] - p0, axis=1).max() <= 1e-4 * (1 + 1e-9)
    assert "2 of 6 poses given were not solved" in found.failures()


def test_failed_poses_are_reported_by_compensation(wide: deltatol.Robot) -> None:
    q = np.radians(POSES_DEG)
    ok = assembles(wide, q)
    built = wide.variant(upper_arm_1=0.40005, lower_arm_2=1.0001)
    found = compensate(wide, built, q)
    alone = compensate(wide, built, q[ok])
    assert not found.ok[~ok].any() and all("not solved" in found.reasons[i] for i in np.flatnonzero(~ok))
    assert np.array_equal(found.ok[ok], alone.ok)
    assert np.allclose(found.commands[ok], alone.commands, rtol=0, atol=1e-15)
    assert found.largest_residual == pytest.approx(alone.largest_residual, rel=1e-12)
    assert found.largest_error_before == pytest.approx(alone.largest_error_before, rel=1e-12)
    # the compensated commands are the as-built closed-form IK of the nominal points
    q_cf, ok_cf = closed_form.inverse(built.closed_form(), closed_form.forward(wide.closed_form(), q[ok])[0])
    assert ok_cf.all() and np.abs(q_cf - found.commands[ok]).max() < 1e-9


# ----------------------------------------------------------------------------- Wilson at the edges


@pytest.mark.parametrize("n", [1, 2, 10, 13, 25, 100, 4000, 10_001])
def test_wilson_ends_are_exact_at_the_edges_and_hold_p(n: int) -> None:
    low, high = wilson(np.array([n, 0.0]), np.array([n, n]))
    assert high[0] == 1.0 and low[1] == 0.0  # the interval's ends at p = 1 and p = 0, not 1 - 1e-16
    k = np.arange(n + 1, dtype=float)
    low, high = wilson(k, np.full(n + 1, n))
    p = k / n
    assert ((low >= 0.0) & (low <= p) & (p <= high) & (high <= 1.0)).all()


def test_wilson_of_no_trials_is_unknown() -> None:
    low, high = wilson(np.array([0.0]), np.array([0]))
    assert np.isnan(low).all() and np.isnan(high).all()


#: three poses of a six-joint arm [rad]
ARM_POSES = np.array(
    [[0.1, -1.2, 1.0, 0.3, 0.5, 0.2], [0.2, -1.0, 1.1, 0.1, 0.4, 0.0], [0.0, -0.8, 0.9, 0.0, 0.3, 0.1]]
)


@pytest.mark.slow
@pytest.mark.parametrize("requirement", [1.0, 1e-12])  # every sample inside, none inside
@pytest.mark.parametrize("robot_name", ["kuka_kr6", "delta_revolute"])
def test_probability_figure_and_files_at_the_edges(robot_name: str, requirement: float, tmp_path: Path) -> None:
    robot = deltatol.load(robot_name)
    if robot_name == "kuka_kr6":
        q, tol = ARM_POSES, [f"{list(robot.parameters)[1]}=30um"]
    else:
        q, tol = np.radians([[10, 20, 30], [0, 0, 0], [40, 10, 60]]), ["upper_arm_?=30um"]
    spec = ToleranceSpec.parse(tol, robot.description)
    found = analyze(robot, spec, q, requirement=requirement, samples=10)  # 10 samples: Wilson's end rounded below 1
    prob = found.probability
    assert prob is not None
    expected = 1.0 if requirement == 1.0 else 0.0
    assert (prob.p_within == expected).all()
    assert (prob.p_low <= prob.p_within).all() and (prob.p_within <= prob.p_high).all()
    assert (prob.p_high == 1.0).all() if expected == 1.0 else (prob.p_low == 0.0).all()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no matplotlib warning of a degenerate axis either
        assert analysis_plots.probability_figure(found) is not None
        analysis_files.write(found, tmp_path / "out", scene=False)
    assert (tmp_path / "out" / "probability.png").stat().st_size > 0


# ----------------------------------------------------------------------------- parameters off the chain

#: a serial arm with a branch: a camera on link 1 and a finger on link 2, off the chain to tool0
BRANCHED_URDF = """<robot name="branched"><link name="base_link"/><link name="l1"/><link name="l2"/>
<link name="tool0"/><link name="camera"/><link name="finger"/>
<joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/><origin xyz="0 0 0.3"/>
  <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.5 0 0"/>
  <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
<joint name="tool_joint" type="fixed"><parent link="l2"/><child link="tool0"/><origin xyz="0.4 0 0.05"/></joint>
<joint name="camera_joint" type="fixed"><parent link="l1"/><child link="camera"/>
  <origin xyz="0.1 0.2 0" rpy="0 0.3 0"/></joint>
<joint name="finger_joint" type="prismatic"><parent link="l2"/><child link="finger"/><origin xyz="0.3 0.02 0"/>
  <axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="0" velocity="1"/></joint>
</robot>"""


def toleranced(robot: deltatol.Robot, names: list[str]) -> ToleranceSpec:
    """Every parameter of ``names`` toleranced (lengths +-10 um, angles +-0.001 deg)."""
    d = robot.description
    return ToleranceSpec.parse([f"{n}={'0.001deg' if d.kind(n) == 'angle' else '10um'}" for n in names], d)


def inert_warnings(caught: list[warnings.WarningMessage]) -> list[str]:
    """The messages of the warnings about parameters that cannot move the tool."""
    ours = [str(w.message) for w in caught if issubclass(w.category, DeltatolWarning)]
    return [m for m in ours if "cannot move" in m]


def test_parameters_off_the_chain_are_named_once_per_analysis(tmp_path: Path) -> None:
    path = tmp_path / "branched.urdf"
    path.write_text(BRANCHED_URDF)
    robot = deltatol.load(str(path))
    names = [n for n in robot.parameters if robot.description.role(n) != "limit"]
    # the oracle: the URDF's tree; the chain to tool0 is j1, j2, tool_joint
    off = [n for n in names if n.split(".")[0] in ("camera_joint", "finger_joint")]
    assert len(off) == 12
    q = np.array([[0.1, 0.2], [0.5, -0.4], [1.0, 0.3], [-0.7, 0.9]])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        found = analyze(robot, toleranced(robot, names), q)
    messages = inert_warnings(caught)
    assert len(messages) == 1  # once, not once per pose
    assert set(found.inert) == set(off) and all(n in messages[0] for n in off)
    on_chain = [n for n in names if n not in off]
    assert not any(f"{n}," in messages[0] or f"{n} " in messages[0] for n in on_chain)
    k = {n: i for i, n in enumerate(found.spec.names)}
    assert np.abs(found.contributions.worst_case[[k[n] for n in off]]).max() == 0.0  # they do add 0 um
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        free = [al.FreeParameter(n, 1e-6, 1e-4) for n in ["j2.x", "tool_joint.x", "camera_joint.y"]]
        allocation = al.allocate(robot, free, q, al.Requirement(1e-4), compare=False)
    messages = inert_warnings(caught)
    assert len(messages) == 1 and "camera_joint.y" in messages[0] and "j2.x" not in messages[0]
    assert allocation.inert == ("camera_joint.y",)


@pytest.mark.slow
@pytest.mark.parametrize("robot_name", ["delta_revolute", "delta_prismatic", "abb_irb2600", "kuka_kr6"])
def test_bundled_parameters_all_move_the_tool(robot_name: str) -> None:
    robot = deltatol.load(robot_name)
    d = robot.description
    names = [n for n in robot.parameters if d.role(n) != "limit" and not d.followers(n)]
    q = np.array([(robot.lower + robot.upper) / 2])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        found = analyze(robot, toleranced(robot, names), q)
    assert inert_warnings(caught) == [] and found.inert == ()
