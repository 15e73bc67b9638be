"""The two tolerance studies: the papers' tables, exactness of the worst cases, the files written."""

from __future__ import annotations

import csv
import itertools
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from openpyxl import load_workbook

import deltatol
from deltatol.analysis.corners import zonotope as worst_case
from deltatol.folders import studies as study_files
from deltatol.kinematics import closed_form
from deltatol.studies import delta_tolerance as dt
from deltatol.studies import papers
from deltatol.studies import serial_links as sl


@pytest.fixture(scope="module")
def geom() -> closed_form.DeltaGeometry:
    return deltatol.load("delta_revolute").closed_form()


def test_table1_positions_under_tolerance(geom: closed_form.DeltaGeometry) -> None:
    """The worst corners at 80, 80, 80 deg give the paper's Table 1 within 0.01 mm."""
    for row in dt.table1(geom):
        assert row.difference_mm < 0.01, row
        assert row.ties == 3  # three mirror-image corners tie (legs permuted)


def test_worst_case_equals_brute_force_on_a_grid(geom: closed_form.DeltaGeometry) -> None:
    robot = deltatol.load("delta_revolute")
    q = dt.motor_grid(robot, 7)
    study = dt.worst_over_workspace(robot, q, tolerances=[30e-6, 100e-6])
    for level in study.levels:
        brute = dt.exact_all_corners(geom, q, dt.ARM_LENGTHS, level.tolerance)
        # two independent solvers: the closed form and Newton (stopped at 1e-14 m of rod residual)
        assert np.allclose(level.error, brute, rtol=0, atol=1e-13)
        assert np.abs(level.linear - level.error).max() < 1e-3 * level.error.max()


def test_worst_corner_matches_pinocchio_as_built(geom: closed_form.DeltaGeometry) -> None:
    """Independent of the closed form: the as-built Pinocchio model at the reported corner."""
    robot = deltatol.load("delta_revolute")
    q = np.radians([[60.0, 10.0, -20.0]])
    level = dt.worst_over_workspace(robot, q, tolerances=[100e-6]).levels[0]
    dev = dict(zip(dt.ARM_LENGTHS, 100e-6 * level.signs[0], strict=True))
    built = robot.variant(**{n: robot.parameters[n] + d for n, d in dev.items()})
    exact = np.linalg.norm(built.fk(q[0]) - robot.fk(q[0]))
    assert exact == pytest.approx(level.error[0], abs=1e-12)


def test_reliability_against_exact_monte_carlo(geom: closed_form.DeltaGeometry) -> None:
    q = np.radians([[80.0, 80.0, 80.0], [10.0, 20.0, 30.0]])
    rel = dt.reliability(geom, q, dt.ARM_LENGTHS, 50e-6, 0.2e-3, samples=4000, seed=5)
    # exact: as-built closed form of fresh samples, no linearisation
    rng = np.random.default_rng(99)
    dev = rng.uniform(-50e-6, 50e-6, size=(4000, 6))
    p0, _ = closed_form.forward(geom, q)
    for i in range(2):
        built = closed_form.perturbed(geom, dt.ARM_LENGTHS, dev)
        p, _ = closed_form.forward(built, np.repeat(q[i : i + 1], 4000, axis=0))
        exact = np.mean(np.linalg.norm(p - p0[i], axis=1) <= 0.2e-3)
        # two independent estimates of one probability: within 4 combined standard errors
        se = np.sqrt(2 * max(exact * (1 - exact), 1e-4) / 4000)
        assert abs(rel.probability[i] - exact) < 4 * se
        assert rel.low[i] <= rel.probability[i] <= rel.high[i]


@pytest.mark.slow
def test_delta_study_files(tmp_path: Path) -> None:
    result = dt.run(replace(dt.PRESET, grid=5, all_parameters_grid=3, reliability_samples=200))
    study_files.write_delta_tolerance(result, tmp_path)
    with open(tmp_path / "max_error_vs_tolerance.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [int(r["tolerance_um"]) for r in rows] == list(range(10, 101, 10))
    assert set(rows[0]) == {"tolerance_um", "max_error_um", "theta1_deg", "theta2_deg", "theta3_deg"}
    errors = [float(r["max_error_um"]) for r in rows]
    assert all(b > a for a, b in itertools.pairwise(errors))
    for name in (
        "workspace.png",
        "desired_vs_deviated.png",
        "tolerance_position_error_3d.png",
        "max_error_vs_tolerance.png",
        "all_parameters.png",
        "reliability.png",
    ):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["verification"]["missed_worst_m"] <= 1e-13  # two solvers: the closed form and Newton
    assert max(r.difference_mm for r in result.table1) < 0.01 and saved["table1_max_difference_mm"] < 0.01
    assert not list(tmp_path.glob(".*.tmp"))  # no half-written files left behind


@pytest.fixture(scope="module", params=["abb_irb2600", "kuka_kr6"])
def survey(request: pytest.FixtureRequest) -> tuple[deltatol.Robot, sl.Sweep]:
    robot = deltatol.load(request.param)
    spec = sl.PRESETS[request.param].spec(robot)
    return robot, sl.sweep(robot, sl.survey_points(robot), spec)


def test_sweep_has_the_papers_row_count_and_is_exact(survey: tuple[deltatol.Robot, sl.Sweep]) -> None:
    robot, result = survey
    assert result.n_rows == papers.SERIAL_ROWS
    assert sl.verify_sweep(robot, result) < 1e-12
    # one link's deviation is exactly its length error, at every pose
    assert np.allclose(result.deviation_norms(), np.abs(result.deviations()), atol=1e-12)


def test_ranking_against_the_paper(survey: tuple[deltatol.Robot, sl.Sweep]) -> None:
    robot, result = survey
    ours = [name for name, *_ in sl.ranking(result)]
    paper = list(papers.SERIAL_RANKING[robot.name])
    if robot.name == "abb_irb2600":
        assert ours == paper
    else:
        # the paper ranks a1 (0.0374 mm) above d6 (0.0399 mm); the deviations follow the tolerances
        assert ours == ["d1", "d4", "a2", "a3", "d6", "a1"] and paper[4:] == ["a1", "d6"]


@pytest.mark.slow
def test_all_links_at_once_is_the_brute_force_worst_corner(survey: tuple[deltatol.Robot, sl.Sweep]) -> None:
    robot, result = survey
    q = result.q[:2]
    got = sl.all_at_once(robot, q, result.spec)
    corners = result.spec.centre + worst_case.all_corners(6) * result.spec.half_width
    nominal = robot.fk(q)
    brute = np.zeros(2)
    for dev in corners:
        built = robot.variant(**{n: robot.parameters[n] + d for n, d in zip(sl.LINKS, dev, strict=True)})
        brute = np.maximum(brute, np.linalg.norm(built.fk(q, check_limits=False) - nominal, axis=1))
    assert np.allclose(got.exact_position, brute, atol=1e-12)
    assert np.allclose(got.linear_position, brute, atol=1e-12)  # lengths enter affinely


def test_serial_study_files(tmp_path: Path) -> None:
    result = sl.run(replace(sl.PRESETS["kuka_kr6"], points=2, samples=11))
    study_files.write_serial_links(result, tmp_path)
    with open(tmp_path / "deviations.csv") as handle:
        reader = csv.reader(handle)
        header = next(reader)
        rows = list(reader)
    assert header == [
        "No.",
        "d1_mm",
        "a1_mm",
        "a2_mm",
        "a3_mm",
        "d4_mm",
        "d6_mm",
        *(f"q{i}_rad" for i in range(1, 7)),
        "Px_mm",
        "Py_mm",
        "Pz_mm",
        "Deviation_mm",
    ]
    assert len(rows) == 2 * 6 * 11
    d1, delta_d1 = papers.SERIAL_TABLE1_MM["kuka_kr6"]["d1"], papers.SERIAL_TABLE2_MM["kuka_kr6"]["d1"]
    assert float(rows[0][1]) == pytest.approx(d1 - delta_d1) and float(rows[0][-1]) == pytest.approx(delta_d1)
    book = load_workbook(tmp_path / "deviations.xlsx", read_only=True)
    sheet_rows = list(book["deviations"].iter_rows(values_only=True))
    assert len(sheet_rows) == 1 + 2 * 6 * 11 and sheet_rows[0][0] == "No." and sheet_rows[1][0] == 1
    with open(tmp_path / "link_ranking.csv") as handle:
        ranking = list(csv.DictReader(handle))
    assert [r["link"] for r in ranking][:3] == ["d1", "d4", "a2"]
    assert json.loads((tmp_path / "summary.json").read_text())["all18_corners"] == 2**18
