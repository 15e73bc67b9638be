"""Kinematic sensitivity indices, their maps, Sobol weights and the design study."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol import closed_form, sensitivity
from deltatol.studies import sensitivity as ss


def test_indices_on_known_matrices() -> None:
    jac = np.stack([np.diag([1.0, 2.0, 3.0]), np.eye(3) * 0.5])
    assert np.allclose(sensitivity.manipulability(jac), [6.0, 0.125])
    assert np.allclose(sensitivity.manipulability_determinant(jac), [36.0, 0.125**2])
    assert np.allclose(sensitivity.dexterity(jac), [1 / 3, 1.0])
    # max ||J v|| over the unit cube: the vertex (1, 1, 1)
    assert np.allclose(sensitivity.box_sensitivity(jac), [np.sqrt(14.0), 0.5 * np.sqrt(3.0)])
    # weights shrink the box: |v_i| <= w_i
    assert np.allclose(
        sensitivity.box_sensitivity(jac, np.array([1.0, 0.0, 0.5])), [np.sqrt(1 + 2.25), 0.5 * np.sqrt(1.25)]
    )
    assert sensitivity.singular(np.array([[[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1e-12]]]))[0]


def test_box_sensitivity_against_random_search() -> None:
    jac = np.random.default_rng(0).normal(size=(20, 3, 3))
    # random points of the cube's surface (where a convex function peaks), never above the vertex value
    v = np.random.default_rng(1).uniform(-1, 1, size=(20000, 3))
    v[np.arange(20000), np.random.default_rng(2).integers(0, 3, 20000)] = np.sign(v[:, 0])
    v = np.clip(v * 1.6, -1, 1)
    sampled = np.linalg.norm(np.einsum("ndk,sk->nsd", jac, v), axis=2).max(axis=1)
    exact = sensitivity.box_sensitivity(jac)
    assert np.all(exact >= sampled - 1e-12) and np.all(exact - sampled < 0.02 * exact)


@pytest.mark.parametrize("name", ["delta_revolute", "delta_prismatic"])
def test_paper_analytic_jacobians_match(name: str) -> None:
    robot = deltatol.load(name)
    m = ss.sensitivity_map(robot, n=6, base_samples=64)
    geom = robot.closed_form()
    paper = ss.paper_jacobian(geom, m.q[m.ok], m.points[m.ok])
    assert np.abs(paper - robot.jacobian(m.q[m.ok])).max() < 1e-9  # against Pinocchio's closed loop


def test_sobol_weights_against_salib() -> None:
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    jac = np.array([[[0.4, 0.1, 0.0], [0.0, 0.2, 0.1], [0.1, 0.0, 0.05]]])
    u = np.array([1e-4, 1e-4, 1e-4])
    ours = ss.sobol_weights(jac, u, base_samples=2048, seed=3)[0]
    problem = {"num_vars": 3, "names": ["a", "b", "c"], "bounds": [[-1e-4, 1e-4]] * 3}
    x = sobol_sample.sample(problem, 2048, calc_second_order=False, seed=3)
    y = np.linalg.norm(x @ jac[0].T, axis=1)
    ref = sobol_analyze.analyze(problem, y, calc_second_order=False, num_resamples=10, seed=3)["ST"]
    assert np.allclose(ours, ref, rtol=1e-9)


def test_map_marks_unusable_points() -> None:
    robot = deltatol.load("delta_revolute")
    m = ss.sensitivity_map(robot, n=8, z=-0.62, half=0.9, base_samples=64)
    assert 0 < m.ok.sum() < 64
    assert {r for r in m.reasons if r} <= {"not reachable", "outside the joint limits", "singular Jacobian"}
    assert np.all(np.isnan(m.values["kinematic_sensitivity"][~m.ok]))
    with pytest.raises(deltatol.InvalidParameterError, match="1 x 1"):
        ss.sensitivity_map(robot, n=0)


def test_design_sweep_and_redesign() -> None:
    robot = deltatol.load("delta_prismatic")
    sweep = ss.design_sweep(robot, steps=3, n=8)
    assert sweep["factor"].tolist() == pytest.approx([0.9, 1.0, 1.1])
    # the middle of the sweep is the nominal design
    nominal = ss.sensitivity_map(robot, n=8, base_samples=256)
    assert sweep["lower_arm:kinematic_sensitivity"][1] == pytest.approx(
        np.nanstd(nominal.values["kinematic_sensitivity"])
    )
    red = ss.redesign(robot, n=8)
    assert red.objective_after <= red.objective_before and red.reachable_after == 1.0
    for k, v in red.after.items():
        assert 0.8 * red.before[k] - 1e-12 <= v <= 1.2 * red.before[k] + 1e-12


def test_tolerance_rate_maps_match_finite_differences() -> None:
    robot = deltatol.load("delta_revolute")
    m = ss.sensitivity_map(robot, n=3, base_samples=64)
    i = 4  # the plane's centre
    h = 1e-7
    geom = robot.closed_form()
    plus = closed_form.perturbed(geom, ["upper_arm_2"], np.array([[h]]))
    p_plus, _ = closed_form.forward(plus, m.q[i : i + 1])
    rate = np.linalg.norm(p_plus[0] - m.points[i]) / h
    assert m.parameter_rates["upper_arm_2"][i] == pytest.approx(rate, rel=1e-5)


def test_sensitivity_study_files(tmp_path: Path) -> None:
    from deltatol import study_io

    summary = study_io.sensitivity(tmp_path, "delta_revolute", grid=10, progress=False)
    header = (tmp_path / "sensitivity_map.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["x_mm", "y_mm", "z_mm"] and "kinematic_sensitivity_normalised" in header
    assert len((tmp_path / "sensitivity_map.csv").read_text().splitlines()) == 101
    for png in ("index_maps.png", "tolerance_maps.png", "design_sweep.png"):
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG"
    assert summary["paper_forms_vs_closed_form_jacobian"] < 1e-9  # type: ignore[operator]
