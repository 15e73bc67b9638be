"""The CSV files of ``analyze`` and ``allocate`` read back as the run's own floats, and a
``worst_case.csv`` is a pose file: FK of its joints gives its tool points to 1 nm."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import deltatol
from deltatol.analysis import allocation as al
from deltatol.analysis.engine import Analysis, analyze
from deltatol.errors import DeltatolWarning
from deltatol.folders import allocation as allocation_files
from deltatol.folders import analysis as analysis_files
from deltatol.tolerance.spec import Tolerance, ToleranceSpec
from deltatol.tolerance.workspace import from_csv

UM, MM = 1e6, 1e3


def _table(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        return list(reader.fieldnames or []), list(reader)


def _column(rows: list[dict[str, str]], name: str) -> np.ndarray:
    return np.array([float(r[name]) if r[name] else math.nan for r in rows])


def _same(got: np.ndarray, expected: np.ndarray) -> bool:
    """np.float64 equality, NaN (an empty cell) matching NaN."""
    expected = np.asarray(expected, dtype=np.float64)
    return bool(np.array_equal(got, expected, equal_nan=True))


def _abb_analysis() -> Analysis:
    robot = deltatol.load("abb_irb2600")
    spec = ToleranceSpec(
        (Tolerance("a2", -50e-6, 50e-6), Tolerance("d4", -20e-6, 60e-6), Tolerance("twist_2", -1e-4, 1e-4))
    )
    q = np.random.default_rng(7).uniform(robot.lower, robot.upper, size=(9, 6))
    return analyze(robot, spec, q, requirement=100e-6, samples=50, seed=1)


def _delta_analysis() -> Analysis:
    robot = deltatol.load("delta_revolute")
    spec = ToleranceSpec(tuple(Tolerance(f"upper_arm_{i}", -30e-6, 30e-6) for i in (1, 2, 3)))
    q = np.random.default_rng(3).uniform(robot.lower, robot.upper, size=(7, 3))
    return analyze(robot, spec, q)


@pytest.fixture(scope="module", params=["abb_irb2600", "delta_revolute"])
def written(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> tuple[Analysis, Path]:
    result = _abb_analysis() if request.param == "abb_irb2600" else _delta_analysis()
    out = analysis_files.write(result, tmp_path_factory.mktemp(request.param) / "run", figures=False)
    return result, out


def _joints(result: Analysis, rows: list[dict[str, str]]) -> np.ndarray:
    """The joints of a table's rows [rad or m], read with the units of their column names."""
    robot = result.robot
    cols = [f"{n}_{'mm' if p else 'deg'}" for n, p in zip(robot.actuated, robot.solver.prismatic, strict=True)]
    scale = np.where(robot.solver.prismatic, 1e-3, math.pi / 180)
    return np.column_stack([_column(rows, c) for c in cols]) * scale


def test_worst_case_joints_reproduce_its_points(written: tuple[Analysis, Path]) -> None:
    result, out = written
    _, rows = _table(out / "worst_case.csv")
    q = _joints(result, rows)
    points = np.column_stack([_column(rows, f"{a}_mm") for a in "xyz"]) * 1e-3
    assert np.abs(result.robot.fk(q) - points).max() <= 1e-9  # 1 nm
    if not result.robot.is_closed_loop:  # plain Pinocchio on the same expansion, an independent FK
        model = pin.buildModelFromXML(result.robot.urdf)
        data = model.createData()
        frame = model.getFrameId(result.robot.tool_name)
        names = list(model.names)
        for qa, point in zip(q, points, strict=True):
            full = pin.neutral(model)
            for name, value in zip(result.robot.actuated, qa, strict=True):
                full[model.joints[names.index(name)].idx_q] = value
            pin.framesForwardKinematics(model, data, full)
            assert np.abs(data.oMf[frame].translation - point).max() <= 1e-9


def test_analysis_csvs_read_back_as_the_runs_floats(written: tuple[Analysis, Path]) -> None:
    result, out = written
    header, rows = _table(out / "worst_case.csv")
    joints, values = analysis_files.joint_columns(result)
    assert header[: len(joints)] == joints  # the column names other tools read are unchanged
    for j, name in enumerate(joints):
        assert _same(_column(rows, name), values[:, j])
    for k, axis in enumerate("xyz"):
        assert _same(_column(rows, f"{axis}_mm"), result.points[:, k] * MM)
    assert _same(_column(rows, "error_um"), result.worst.error * UM)
    assert _same(_column(rows, "bound_um"), result.worst.upper_bound * UM)
    if result.worst_rotation is not None:
        assert _same(_column(rows, "rotation_deg"), np.degrees(result.worst_rotation.error))
        assert _same(_column(rows, "rotation_bound_deg"), np.degrees(result.worst_rotation.upper_bound))
    _, stats = _table(out / "statistics.csv")
    assert _same(_column(stats, "rss_um"), result.moments.rss * UM)
    if result.probability is not None:
        for name in ("p_within", "p_low", "p_high"):
            assert _same(_column(stats, name), getattr(result.probability, name))
    _, contributions = _table(out / "contributions.csv")
    c = result.contributions
    order = sorted(range(len(result.spec.names)), key=lambda k: c.rank[k])
    assert _same(_column(contributions, "worst_case_um"), c.worst_case[order] * UM)
    assert _same(_column(contributions, "percent_variance"), c.percent_variance[order])


def test_analyze_reads_its_own_worst_case_file_as_poses(written: tuple[Analysis, Path]) -> None:
    result, out = written
    with pytest.warns(DeltatolWarning, match=r"tool-point columns \(x_mm, y_mm, z_mm\) are not read"):
        space = from_csv(out / "worst_case.csv", result.robot)
    assert space.ok.all() and space.points is None
    assert np.abs(space.q - result.q).max() <= 1e-15


@pytest.fixture(scope="module")
def allocation_folder(tmp_path_factory: pytest.TempPathFactory) -> tuple[al.Allocation, Path]:
    robot = deltatol.load("delta_revolute")
    free = [al.FreeParameter(f"upper_arm_{i}", 5e-6, 100e-6) for i in (1, 2, 3)]
    q = np.random.default_rng(5).uniform(robot.lower, robot.upper, size=(30, 3))
    result = al.allocate(robot, free, q, al.Requirement(150e-6))
    out = allocation_files.write(result, tmp_path_factory.mktemp("alloc") / "run", figures=False)
    return result, out


def test_allocation_csvs_read_back_as_the_runs_floats(allocation_folder: tuple[al.Allocation, Path]) -> None:
    result, out = allocation_folder
    design = result.design
    _, rows = _table(out / "allocation.csv")
    assert [r["parameter"] for r in rows] == result.names
    assert _same(_column(rows, "tolerance_um"), design.upper * UM)
    assert _same(_column(rows, "cost"), design.cost)
    assert _same(_column(rows, "tightest_um"), [p.tightest * UM for p in result.parameters])
    _, comparison = _table(out / "comparison.csv")
    allocated = [r for r in comparison if r["rule"] == "allocated" and r["parameter"] != "total"]
    assert _same(_column(allocated, "tolerance_um"), design.half_width * UM)
    total = next(r for r in comparison if r["rule"] == "allocated" and r["parameter"] == "total")
    assert float(total["cost"]) == design.total_cost
    _, poses = _table(out / "poses.csv")
    robot = result.robot
    scale = np.degrees(1.0)
    for j, name in enumerate(robot.actuated):
        assert _same(_column(poses, f"{name}_deg"), result.q[:, j] * scale)
    for k, axis in enumerate("xyz"):
        assert _same(_column(poses, f"{axis}_mm"), result.points[:, k] * MM)
    cert = design.certificate
    assert _same(_column(poses, "bound_um"), cert.bound * UM)
    exact = np.where(cert.exact, cert.error * UM, math.nan)
    assert _same(_column(poses, "error_um"), exact)
    q = np.column_stack([_column(poses, f"{n}_deg") for n in robot.actuated]) * (math.pi / 180)
    points = np.column_stack([_column(poses, f"{a}_mm") for a in "xyz"]) * 1e-3
    assert np.abs(robot.fk(q) - points).max() <= 1e-9
