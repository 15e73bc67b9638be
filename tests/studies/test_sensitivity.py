"""Kinematic sensitivity indices, their maps, Sobol weights and the design study."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.kinematics import closed_form
from deltatol.kinematics import indices as sensitivity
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


@pytest.mark.slow
def test_design_sweep_and_redesign() -> None:
    robot = deltatol.load("delta_prismatic")
    sweep = ss.design_sweep(robot, steps=3, n=8)
    assert sweep.factors.tolist() == pytest.approx([0.9, 1.0, 1.1])
    # the middle of the sweep is the nominal design
    nominal = ss.sensitivity_map(robot, n=8, base_samples=256)
    assert sweep.curve("lower_arm", "kinematic_sensitivity")[1] == pytest.approx(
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


@pytest.fixture(scope="module")
def revolute_study() -> ss.SensitivityResult:
    """The revolute preset on small grids (a 10 x 10 plane, short design sweep and redesign)."""
    preset = replace(
        ss.PRESETS["delta_revolute"], grid=10, design_steps=3, design_grid=6, redesign_grid=5, redesign_evaluations=5
    )
    return ss.run(preset)


@pytest.mark.slow
def test_sensitivity_study_files(tmp_path: Path, revolute_study: ss.SensitivityResult) -> None:
    from deltatol.folders import studies as study_files

    result = revolute_study
    study_files.write_sensitivity(result, tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    header = (tmp_path / "sensitivity_map.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["x_mm", "y_mm", "z_mm"] and "kinematic_sensitivity_normalised" in header
    assert len((tmp_path / "sensitivity_map.csv").read_text().splitlines()) == 101
    for png in ("index_maps.png", "tolerance_maps.png", "design_sweep.png"):
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG"
    assert summary["paper_forms_vs_closed_form_jacobian"] < 1e-9 and result.paper_gap < 1e-9


# --- both Jacobian directions and several plane heights ------------------------------------------


def _fd_forward(geom: closed_form.DeltaGeometry, q: np.ndarray, h: float = 1e-7) -> np.ndarray:
    """dp/dq (N, 3, 3) by central differences of the closed-form FK (no Jacobian code)."""
    cols = []
    for k in range(3):
        dq = np.zeros(3)
        dq[k] = h
        cols.append((closed_form.forward(geom, q + dq)[0] - closed_form.forward(geom, q - dq)[0]) / (2 * h))
    return np.stack(cols, axis=2)


def _fd_inverse(geom: closed_form.DeltaGeometry, p: np.ndarray, h: float = 1e-7) -> np.ndarray:
    """dq/dp (N, 3, 3) by central differences of the closed-form IK."""
    cols = []
    for k in range(3):
        dp = np.zeros(3)
        dp[k] = h
        cols.append((closed_form.inverse(geom, p + dp)[0] - closed_form.inverse(geom, p - dp)[0]) / (2 * h))
    return np.stack(cols, axis=2)


@pytest.fixture(scope="module", params=["delta_revolute", "delta_prismatic"])
def both_directions(request: pytest.FixtureRequest) -> tuple[deltatol.Robot, ss.SensitivityMap, ss.SensitivityMap]:
    robot = deltatol.load(request.param)
    forward = ss.sensitivity_map(robot, n=5, base_samples=256)
    inverse = ss.sensitivity_map(robot, n=5, base_samples=256, direction="inverse")
    return robot, forward, inverse


def test_inverse_jacobians_are_the_derivative_of_the_inverse_kinematics(
    both_directions: tuple[deltatol.Robot, ss.SensitivityMap, ss.SensitivityMap],
) -> None:
    """The closed form's D^-1 A and the paper's own inverse forms (J_q^-1 K after eq. (17); K^-1 J_x
    for the prismatic robot) are dq/dp: central differences of the IK, at every plane point."""
    robot, forward, _ = both_directions
    geom = robot.closed_form()
    q, p = forward.q[forward.ok], forward.points[forward.ok]
    fd = _fd_inverse(geom, p)
    scale = np.abs(fd).max()
    assert np.abs(closed_form.inverse_jacobian(geom, q, p) - fd).max() < 1e-6 * scale
    assert np.abs(ss.paper_jacobian(geom, q, p, "inverse") - fd).max() < 1e-6 * scale
    # and each direction inverts the other: (dq/dp) (dp/dq) = I
    assert np.allclose(fd @ _fd_forward(geom, q), np.eye(3), atol=1e-6)


def test_manipulability_of_the_inverse_is_the_reciprocal_and_dexterity_the_same(
    both_directions: tuple[deltatol.Robot, ss.SensitivityMap, ss.SensitivityMap],
) -> None:
    """det(A^-1) = 1 / det(A) and cond(A^-1) = cond(A): checked against finite-difference Jacobians."""
    robot, forward, inverse = both_directions
    geom = robot.closed_form()
    ok = forward.ok
    assert np.array_equal(ok, inverse.ok)
    fd_f = _fd_forward(geom, forward.q[ok])
    fd_i = _fd_inverse(geom, forward.points[ok])
    assert np.allclose(forward.values["manipulability"][ok], np.abs(np.linalg.det(fd_f)), rtol=1e-6)
    assert np.allclose(inverse.values["manipulability"][ok], np.abs(np.linalg.det(fd_i)), rtol=1e-6)
    assert np.allclose(inverse.values["manipulability"][ok] * forward.values["manipulability"][ok], 1.0, rtol=1e-6)
    assert np.allclose(inverse.values["manipulability_det"][ok], np.linalg.det(fd_i) ** 2, rtol=1e-6)
    assert np.allclose(inverse.values["dexterity"][ok], 1 / np.linalg.cond(fd_f), rtol=1e-6)
    assert np.allclose(forward.values["dexterity"][ok], 1 / np.linalg.cond(fd_i), rtol=1e-6)


def test_inverse_kinematic_sensitivity_by_brute_force_and_its_bounds(
    both_directions: tuple[deltatol.Robot, ss.SensitivityMap, ss.SensitivityMap],
) -> None:
    """max |J^-1 v| over the cube |v_i| <= 1 is at a vertex, and lies between 1 / sigma_min(J) (the
    cube holds the unit ball) and sqrt(3) / sigma_min(J) (the ball of radius sqrt(3) holds the cube)."""
    robot, forward, inverse = both_directions
    geom = robot.closed_form()
    ok = forward.ok
    fd_i = _fd_inverse(geom, forward.points[ok])
    vertices = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    brute = np.linalg.norm(np.einsum("nij,vj->nvi", fd_i, vertices), axis=2).max(axis=1)
    got = inverse.values["kinematic_sensitivity"][ok]
    assert np.allclose(got, brute, rtol=1e-6)
    smallest = np.linalg.svd(_fd_forward(geom, forward.q[ok]), compute_uv=False)[:, -1]
    assert np.all(got >= (1 - 1e-6) / smallest) and np.all(got <= np.sqrt(3) * (1 + 1e-6) / smallest)


def test_inverse_weights_are_sobol_indices_of_platform_errors(
    both_directions: tuple[deltatol.Robot, ss.SensitivityMap, ss.SensitivityMap],
) -> None:
    """The inverse direction's weights: SALib's total-effect indices of |dq| = |J^-1 dp| for platform
    coordinates uniform in +-10 um, normalised by their largest (at the plane's centre)."""
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    robot, forward, inverse = both_directions
    i = len(forward.points) // 2  # the centre of the 5 x 5 plane
    fd_i = _fd_inverse(robot.closed_form(), forward.points[i : i + 1])[0]
    problem = {"num_vars": 3, "names": ["x", "y", "z"], "bounds": [[-1e-5, 1e-5]] * 3}
    x = sobol_sample.sample(problem, 256, calc_second_order=False, seed=0)
    st = sobol_analyze.analyze(problem, np.linalg.norm(x @ fd_i.T, axis=1), calc_second_order=False, seed=0)["ST"]
    assert np.allclose(inverse.weights[i], st / st.max(), rtol=1e-4, atol=1e-6)


def test_spearman_trend_of_a_reciprocal_is_the_opposite() -> None:
    """Spearman's rho depends on ranks only: the inverse direction's manipulability (the reciprocal)
    has the opposite trend, so that claim holds in exactly one direction at every height. (Points
    mirrored by the robot's symmetry tie in value; rounding orders a tie and its reciprocal
    independently, hence the 1e-3.)"""
    from scipy.stats import spearmanr

    robot = deltatol.load("delta_revolute")
    for z in (-0.9, -1.1):
        forward = ss.sensitivity_map(robot, n=9, z=z, weighted=False)
        inverse = ss.sensitivity_map(robot, n=9, z=z, weighted=False, direction="inverse")
        r = np.hypot(forward.points[:, 0], forward.points[:, 1])
        ok = forward.ok
        rho = spearmanr(r[ok], forward.values["manipulability"][ok]).statistic
        assert ss.radial_trend(forward.points, forward.values["manipulability"]) == pytest.approx(rho, abs=1e-12)
        assert ss.radial_trend(inverse.points, inverse.values["manipulability"]) == pytest.approx(-rho, abs=1e-3)
        assert np.allclose(inverse.values["manipulability"][ok] * forward.values["manipulability"][ok], 1.0)


def test_prismatic_maps_do_not_depend_on_the_height() -> None:
    """Vertical rails: lifting the plane by dz lifts every slider by dz (closed-form IK) and leaves the
    geometry of every leg, hence every index in both directions, as it was."""
    robot = deltatol.load("delta_prismatic")
    geom = robot.closed_form()
    pts = ss.plane(0.0, 0.07, 5)
    q0, _ = closed_form.inverse(geom, pts)
    q1, _ = closed_form.inverse(geom, pts + np.array([0.0, 0.0, 0.05]))
    assert np.allclose(q1 - q0, 0.05, atol=1e-12)
    for direction in ss.DIRECTIONS:
        a = ss.sensitivity_map(robot, n=5, z=0.0, base_samples=128, direction=direction)
        b = ss.sensitivity_map(robot, n=5, z=0.05, base_samples=128, direction=direction)
        assert a.ok.all() and b.ok.all()
        for idx in ss.INDICES:
            assert np.allclose(a.values[idx], b.values[idx], rtol=1e-9), (direction, idx)


def test_revolute_preset_heights_and_their_usable_planes() -> None:
    """The whole +-350 mm square is usable (motors within -40..80 deg) from z = -0.8 to -1.0 m and
    only partly below -1.1 m: the presets' heights span both."""
    robot = deltatol.load("delta_revolute")
    preset = ss.PRESETS["delta_revolute"]
    usable = {z: ss.sensitivity_map(robot, n=20, z=z, weighted=False).ok.mean() for z in preset.heights}
    assert [usable[z] for z in (-0.8, -0.9, -1.0)] == [1.0, 1.0, 1.0]
    assert usable[-1.2] < 1.0 and usable[-1.3] < 0.5
    assert preset.z in preset.heights


@pytest.mark.slow
def test_claim_table_by_direction_and_height(tmp_path: Path, revolute_study: ss.SensitivityResult) -> None:
    result = revolute_study
    preset = result.preset
    claims = result.claims
    assert claims.values.shape == (4, 2, len(preset.heights)) and claims.paper_direction == "inverse"
    # on the main plane, forward: the same numbers as the study's trends and design claims
    for c, (kind, subject) in enumerate(zip(claims.kinds, claims.subjects, strict=True)):
        if kind == "trend":
            assert claims.value(c, "forward", preset.z) == result.trends[subject]
        else:
            assert np.sign(claims.value(c, "forward", preset.z)) == result.design_claims()[subject][0]
    # the manipulability claim holds in exactly one direction wherever the plane is usable
    m = claims.claims.index("manipulability grows to the edges")
    assert np.all(claims.holds[m, 0] != claims.holds[m, 1])
    from deltatol.folders import studies as study_files

    study_files.write_sensitivity(result, tmp_path)
    rows = (tmp_path / "claims_by_direction_height.csv").read_text().splitlines()
    assert rows[0].split(",") == study_files.CLAIMS_HEADER and len(rows) == 1 + 4 * 2 * len(preset.heights)
    saved = json.loads((tmp_path / "claims_by_direction_height.json").read_text())
    assert [r["claim"] for r in saved] == list(claims.claims)
    for png in ("claims.png", "maps_manipulability.png", "maps_kinematic_sensitivity.png"):
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG"
