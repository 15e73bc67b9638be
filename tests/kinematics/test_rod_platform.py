"""The rod-platform fast path: geometry read from the model's structure, exact FK against Pinocchio."""

from __future__ import annotations

import itertools
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import TWO_LINK_URDF

import deltatol
from deltatol.kinematics import closed_form, rod_platform
from deltatol.kinematics.rod_platform import rates as rate_module
from deltatol.kinematics.rod_platform import recognition
from deltatol.studies import delta_tolerance as dt

ROBOTS = deltatol.description.models.robots_dir()  # the installed robots folder (a wheel or the repository)
#: per-leg length parameters of each bundled Delta (rods of a leg kept equal)
LEG_PARAMETERS = {
    "delta_revolute": ["base_radius", "platform_radius", "upper_arm", "lower_arm"],
    "delta_prismatic": ["rail_radius", "platform_radius", "lower_arm"],
}


DATA = Path(__file__).parents[1] / "data"


def _poses(robot: deltatol.Robot, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(robot.lower, robot.upper, size=(n, robot.n_actuated))


def _platform_rotations(robot: deltatol.Robot, configs: np.ndarray) -> np.ndarray:
    joint = robot.model.frames[robot.solver.tool_frame].parentJoint
    out = []
    for c in configs:
        pin.forwardKinematics(robot.model, robot.data, c)
        out.append(robot.data.oMi[joint].rotation.copy())
    return np.array(out)


def _compare_with_pinocchio(robot: deltatol.Robot, q: np.ndarray) -> tuple[float, float, int, int]:
    """Max point and rotation gaps against Pinocchio's closed-loop FK where Pinocchio assembles
    with its platform near the nominal rotation; (gaps, rows compared, rows skipped).

    The geometry is taken unverified (this compares it with Pinocchio itself): far-from-nominal
    variants can make Pinocchio's assembly land on another branch (platform flipped), where
    extract() then refuses the fast path for want of a verification.
    """
    geom = rod_platform.extract(robot, verify=False)
    assert geom is not None
    points, rotations, ok = rod_platform.forward(geom, q)
    sol = robot.solve_fk(q)
    usable = sol.ok.copy()
    rot_pin = np.full((len(q), 3, 3), np.nan)
    rot_pin[usable] = _platform_rotations(robot, sol.configuration[usable])
    tilt = np.full(len(q), np.inf)
    tilt[usable] = [np.linalg.norm(pin.log3(r @ geom.rotation0.T)) for r in rot_pin[usable]]
    # a wrong-branch Pinocchio assembly (platform flipped) is not compared: see the report
    usable &= tilt < np.radians(5.0)
    assert ok[usable].all(), f"rod-platform solve failed where Pinocchio assembles: rows {np.flatnonzero(usable & ~ok)}"
    gap = float(np.abs(points[usable] - sol.value[usable]).max(initial=0.0))
    rot_gap = float(np.abs(rotations[usable] - rot_pin[usable]).max(initial=0.0))
    return gap, rot_gap, int(usable.sum()), int(len(q) - usable.sum())


def test_extraction_by_structure(
    delta_revolute: deltatol.Robot, delta_prismatic: deltatol.Robot, tmp_path: Path
) -> None:
    """Both bundled Deltas give a rod-platform geometry; a 6-DOF arm and a serial URDF give None."""
    for robot, kind in ((delta_revolute, False), (delta_prismatic, True)):
        geom = robot.rod_platform
        assert geom is not None, rod_platform.why_not(robot)
        assert rod_platform.why_not(robot) == ""
        assert geom.prismatic.tolist() == [kind] * 3
        assert sorted(np.bincount(geom.rod_actuator).tolist()) == [2, 2, 2]
        assert geom.rod_names[0] == "platform" and len(geom.rod_names) == 6
        assert robot.rod_platform is geom  # computed once
    nominal = delta_revolute.parameters
    assert np.allclose(delta_revolute.rod_platform.length, nominal["lower_arm"], atol=1e-15)  # type: ignore[union-attr]
    assert deltatol.load("abb_irb2600").rod_platform is None
    path = tmp_path / "two_link.urdf"
    path.write_text(TWO_LINK_URDF)
    serial = deltatol.load(path)
    assert serial.rod_platform is None
    assert "serial" in rod_platform.why_not(serial)
    with pytest.raises(deltatol.ModelError, match="not a rod-platform"):
        serial.closed_form()


@pytest.mark.parametrize("name", ["delta_revolute", "delta_prismatic"])
def test_forward_matches_pinocchio_bundled(name: str) -> None:
    """Bundled Deltas: forward() equals Pinocchio's closed-loop FK at 40 in-limit poses (1e-9 m)."""
    robot = deltatol.load(name)
    gap, rot_gap, used, skipped = _compare_with_pinocchio(robot, _poses(robot, 40, 1))
    print(f"{name}: max |point gap| {gap:.2e} m, rotation {rot_gap:.2e} on {used} poses ({skipped} skipped)")
    assert used >= 30
    assert gap < 1e-9
    assert rot_gap < 1e-9


@pytest.mark.parametrize("name", ["delta_revolute", "delta_prismatic"])
def test_forward_matches_pinocchio_random_geometries(name: str) -> None:
    """Every per-leg length and the rod spacing within +-20 %: forward() equals Pinocchio (1e-9 m)."""
    rng = np.random.default_rng(7)
    defaults = deltatol.describe(name).defaults
    worst, used_all, skipped_all, verified, cf_worst = 0.0, 0, 0, 0, 0.0
    for _ in range(4):
        values = {f"{p}_{i}": defaults[f"{p}_{i}"] * rng.uniform(0.8, 1.2) for p in LEG_PARAMETERS[name] for i in "123"}
        values["rod_spacing"] = defaults["rod_spacing"] * rng.uniform(0.8, 1.2)
        robot = deltatol.load(name, **values)
        q = _poses(robot, 24, 2)
        gap, rot_gap, used, skipped = _compare_with_pinocchio(robot, q)
        assert gap < 1e-9 and rot_gap < 1e-9
        worst, used_all, skipped_all = max(worst, gap), used_all + used, skipped_all + skipped
        verified += robot.rod_platform is not None
        # equal rods in each leg: the closed form (sphere intersection) is a second, independent solver
        geom = rod_platform.extract(robot, verify=False)
        assert geom is not None
        points, _, ok = rod_platform.forward(geom, q)
        p_cf, ok_cf = closed_form.forward(rod_platform.delta_geometry(geom), q)
        np.testing.assert_array_equal(ok, ok_cf)
        cf_worst = max(cf_worst, float(np.abs(points[ok] - p_cf[ok]).max()))
        # Robot.closed_form() works whether or not Pinocchio could verify, and matches the parameters
        kind = "prismatic" if geom.prismatic[0] else "revolute"
        legacy = closed_form.DeltaGeometry.from_parameters(kind, robot.parameters)
        structural = robot.closed_form()
        for field in closed_form.LEG_PARAMETERS:
            assert np.abs(getattr(structural, field) - getattr(legacy, field)).max() < 1e-15
    print(
        f"{name} random geometries: max gap {worst:.2e} m on {used_all} poses ({skipped_all} skipped: Pinocchio "
        f"failed or on another branch); {verified} of 4 verified by extract(); closed form gap {cf_worst:.2e} m"
    )
    assert used_all >= 24
    assert cf_worst < 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("name", ["delta_revolute", "delta_prismatic"])
def test_forward_matches_pinocchio_unequal_rods(name: str) -> None:
    """Rods of each parallelogram unequal by up to 1 mm (the platform tilts): forward() equals Pinocchio."""
    rng = np.random.default_rng(11)
    defaults = deltatol.describe(name).defaults
    worst, tilt_max, used_all = 0.0, 0.0, 0
    for _ in range(3):
        values = {f"lower_arm_{i}{s}": defaults["lower_arm"] + rng.uniform(-1e-3, 1e-3) for i in "123" for s in "ab"}
        robot = deltatol.load(name, **values)
        q = _poses(robot, 24, 3)
        gap, rot_gap, used, _ = _compare_with_pinocchio(robot, q)
        assert gap < 1e-9 and rot_gap < 1e-9
        geom = robot.rod_platform
        assert geom is not None
        _, rot, ok = rod_platform.forward(geom, q)
        tilt_max = max(tilt_max, max(np.linalg.norm(pin.log3(r)) for r in rot[ok]))
        worst, used_all = max(worst, gap), used_all + used
        with pytest.raises(deltatol.ModelError, match="equal rods"):
            robot.closed_form()
    print(f"{name} unequal rods: max gap {worst:.2e} m on {used_all} poses, platform tilt up to {tilt_max:.2e} rad")
    assert tilt_max > 1e-3  # the platform really tilts
    assert used_all >= 40


def _central(fun: object, x: np.ndarray, h: float) -> np.ndarray:
    cols = []
    for j in range(x.shape[-1]):
        dx = np.zeros(x.shape[-1])
        dx[j] = h
        cols.append((fun(x + dx) - fun(x - dx)) / (2 * h))  # type: ignore[operator]
    return np.stack(cols, axis=-1)


def _unequal_geometry() -> tuple[deltatol.Robot, rod_platform.RodPlatform]:
    robot = deltatol.load("delta_revolute", lower_arm_1a=1.0008, lower_arm_3b=0.9994, platform_radius_2=0.053)
    geom = robot.rod_platform
    assert geom is not None
    return robot, geom


def test_jacobian_against_finite_differences() -> None:
    """jacobian() (implicit differentiation) equals central differences of forward() (rel 1e-6)."""
    robot, geom = _unequal_geometry()
    q = _poses(robot, 8, 4)
    jac = rod_platform.jacobian(geom, q)
    fd = np.stack([_central(lambda x: rod_platform.forward(geom, x[None])[0][0], qi, 1e-6) for qi in q])
    rel = np.abs(jac - fd).max() / np.abs(fd).max()
    print(f"jacobian vs central differences: rel {rel:.2e}")
    assert rel < 1e-6
    # and against Pinocchio's closed-loop Jacobian
    assert np.abs(jac - robot.jacobian(q)).max() < 1e-9


def test_geometry_jacobian_against_finite_differences() -> None:
    """geometry_jacobian() equals central differences of forward() over every geometry number (rel 1e-6)."""
    _, geom = _unequal_geometry()
    q = _poses(deltatol.load("delta_revolute"), 4, 5)
    g = rod_platform.geometry_jacobian(geom, q)
    m = geom.size
    assert g.shape == (4, 6, m) and len(rod_platform.geometry_names(geom)) == m
    h = 1e-6
    eye = np.eye(m) * h
    plus, minus = rod_platform.displaced(geom, eye), rod_platform.displaced(geom, -eye)
    tp, rp_, okp = rod_platform.forward(plus, q)
    tm, rm, okm = rod_platform.forward(minus, q)
    assert okp.all() and okm.all()
    dpoint = (tp - tm) / (2 * h)  # (m, N, 3)
    drot = np.array([[pin.log3(a @ b.T) for a, b in zip(ra, rb, strict=True)] for ra, rb in zip(rp_, rm, strict=True)])
    fd = np.concatenate([dpoint, drot / (2 * h)], axis=-1).transpose(1, 2, 0)  # (N, 6, m)
    rel = np.abs(g - fd).max() / np.abs(fd).max()
    print(f"geometry_jacobian vs central differences: rel {rel:.2e} over {m} numbers")
    assert rel < 1e-6


def test_parameter_rates_exact_for_lengths() -> None:
    """parameter_rates x deviation equals the geometry re-extracted from the perturbed model (1e-12 m)."""
    robot = deltatol.load("delta_revolute")
    geom = robot.rod_platform
    assert geom is not None
    names = ["base_radius_2", "platform_radius_1", "upper_arm_3", "lower_arm_1a", "lower_arm_2b", "rod_spacing"]
    names.append("lower_arm")
    rates = rod_platform.parameter_rates(robot, names)
    assert rates.affine.all(), rates.curvature
    q = _poses(robot, 12, 6)
    worst = 0.0
    for k, name in enumerate(names):
        dev = 4e-4 * (1 if k % 2 else -1)
        built = rod_platform.perturbed(geom, rates, np.eye(len(names))[k] * dev)
        exact = deltatol.load("delta_revolute", **{name: robot.parameters[name] + dev}).rod_platform
        assert exact is not None
        p_rates, _, ok1 = rod_platform.forward(built, q)
        p_exact, _, ok2 = rod_platform.forward(exact, q)
        assert ok1.all() and ok2.all()
        worst = max(worst, float(np.abs(p_rates[0] - p_exact).max()))
    print(f"parameter rates: affine {rates.affine_names}; max gap to re-extracted geometry {worst:.2e} m")
    assert worst < 1e-12


def test_parameter_rates_carry_no_rounding() -> None:
    """The bundled Delta's lengths do not turn any actuator's frame (its xacro sets their rpy
    from the leg angle alone), so their base-rotation rates are exactly zero, not the 1e-14
    rad/m of the expansions' rounding that switched on the kernels' base-rotation terms; and
    no rate lies between 0 and 1e-9 (a real rate of these models is >= 0.1)."""
    robot = deltatol.load("delta_revolute")
    legs = [f"{n}_{i}" for n in ("base_radius", "platform_radius", "upper_arm") for i in (1, 2, 3)]
    names = legs + [f"lower_arm_{i}{r}" for i in (1, 2, 3) for r in "ab"]  # the 15 independent lengths
    rates = rod_platform.parameter_rates(robot, names)
    geom = robot.rod_platform
    assert geom is not None
    labels = rod_platform.geometry_names(geom)
    turns = [i for i, label in enumerate(labels) if label.startswith("base_rotation")]
    assert turns and not np.any(rates.matrix[turns])
    magnitudes = np.abs(rates.matrix[rates.matrix != 0])
    print(f"{len(names)} lengths: smallest nonzero rate {magnitudes.min():.3g}")
    assert magnitudes.min() > 1e-9


FIFTEEN = [f"{n}_{i}" for n in ("base_radius", "platform_radius", "upper_arm") for i in (1, 2, 3)] + [
    f"lower_arm_{i}{r}" for i in (1, 2, 3) for r in "ab"
]


def test_sparse_rates_equal_forward_differences_and_the_expanded_geometry() -> None:
    """The 15 independent lengths: the sparse recovery from 5 all-parameter probes (6
    expansions) gives the forward differences' rates (16 expansions) and their pattern, and
    the rates times combined deviations give the geometry re-extracted from the expanded,
    perturbed description."""
    robot = deltatol.load("delta_revolute")
    geom = robot.rod_platform
    assert geom is not None
    sparse = rate_module._sparse_rates(robot, geom, FIFTEEN)
    forward = rate_module._affine_rates(robot, geom, FIFTEEN)
    assert sparse is not None and forward is not None
    a = np.array([sparse[n][0] for n in FIFTEEN]).T
    b = np.array([forward[n][0] for n in FIFTEEN]).T
    assert np.array_equal(a != 0, b != 0)
    assert np.abs(a - b).max() < 1e-11 * np.abs(b).max()
    rates = rod_platform.parameter_rates(robot, FIFTEEN)
    rng = np.random.default_rng(9)
    for _ in range(2):
        dev = rng.uniform(-3e-4, 3e-4, len(FIFTEEN))
        changed = {n: robot.parameters[n] + d for n, d in zip(FIFTEEN, dev, strict=True)}
        exact = deltatol.load("delta_revolute", **changed).rod_platform
        assert exact is not None
        built = rod_platform.perturbed(geom, rates, dev)
        np.testing.assert_allclose(
            rod_platform.geometry_vector(built)[0], rod_platform.geometry_vector(exact), rtol=0, atol=1e-12
        )


def test_sparse_rows_recovers_sparse_rows_and_refuses_dense_ones() -> None:
    """Rows of up to 2 nonzeros among 12 parameters from 5 random probes, exactly; a row of 3
    nonzeros, or too few probes to tell two fits apart, gives None."""
    rng = np.random.default_rng(4)
    k, m = 12, 30
    g = np.zeros((m, k))
    for i in range(m):
        cols = rng.choice(k, size=i % 3, replace=False)  # 0, 1 or 2 nonzeros
        g[i, cols] = rng.uniform(-2.0, 2.0, len(cols))
    deltas = rng.uniform(-1.0, 1.0, (5, k))
    found = rod_platform.sparse_rows(deltas, g @ deltas.T, 2, 1e-12)
    assert found is not None and np.array_equal(found != 0, g != 0)
    assert np.abs(found - g).max() < 1e-13
    dense = g.copy()
    dense[0, :3] = (1.0, 2.0, 3.0)
    assert rod_platform.sparse_rows(deltas, dense @ deltas.T, 2, 1e-12) is None
    two = rng.uniform(-1.0, 1.0, (2, k))  # 2 probes cannot tell a 1-entry row from another
    assert rod_platform.sparse_rows(two, g @ two.T, 1, 1e-12) is None


def test_rates_fall_back_when_the_recovery_refuses(monkeypatch: pytest.MonkeyPatch) -> None:
    """With no support allowed the sparse recovery refuses, and parameter_rates takes the
    forward differences: the same rates."""
    robot = deltatol.load("delta_revolute")
    sparse = rod_platform.parameter_rates(robot, FIFTEEN).matrix
    robot.rod_platform_cache.pop("parameter_rates")
    monkeypatch.setattr(rate_module, "SPARSE_SUPPORT", 0)
    calls = []
    forward = rate_module._affine_rates

    def counted(*args: object) -> object:
        calls.append(1)
        return forward(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(rate_module, "_affine_rates", counted)
    fallback = rod_platform.parameter_rates(robot, FIFTEEN).matrix
    assert calls == [1]
    assert np.abs(fallback - sparse).max() < 1e-11


def test_renamed_copy_has_the_same_closed_form(tmp_path: Path, delta_revolute: deltatol.Robot) -> None:
    """The closed form comes from the structure: a renamed copy of delta_revolute gives the same numbers."""
    text = (ROBOTS / "delta_revolute" / "delta_revolute.urdf.xacro").read_text()
    legs = (ROBOTS / "common" / "delta_legs.xacro").resolve()
    text = text.replace('filename="../common/delta_legs.xacro"', f'filename="{legs}"')
    text = text.replace('robot name="delta_revolute"', 'robot name="my_parallel_robot"')
    path = tmp_path / "my_parallel_robot.urdf.xacro"
    path.write_text(text)
    copy = deltatol.load(path)
    assert copy.name != delta_revolute.name
    a, b = copy.closed_form(), delta_revolute.closed_form()
    assert a.kind == b.kind == "revolute"
    for field in (*closed_form.LEG_PARAMETERS, "leg_angle"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    q = _poses(delta_revolute, 30, 8)
    p_copy, ok = closed_form.forward(a, q)
    assert ok.all() and np.array_equal(p_copy, closed_form.forward(b, q)[0])
    geom_copy, geom = copy.rod_platform, delta_revolute.rod_platform
    assert geom_copy is not None and geom is not None
    np.testing.assert_array_equal(rod_platform.forward(geom_copy, q)[0], rod_platform.forward(geom, q)[0])
    # and the structure-derived closed form agrees with the rod-platform solve
    assert np.abs(p_copy - rod_platform.forward(geom, q)[0]).max() < 1e-12
    # the bundled parameter mapping agrees with the structure
    legacy = closed_form.DeltaGeometry.from_parameters("revolute", delta_revolute.parameters)
    for field in (*closed_form.LEG_PARAMETERS, "leg_angle"):
        assert np.abs(getattr(b, field) - getattr(legacy, field)).max() < 1e-15


def test_batch_of_geometries_broadcasts_and_bad_rows_are_flagged(delta_prismatic: deltatol.Robot) -> None:
    """A batch of M geometries x N poses equals M separate solves; unassemblable poses are not ok (NaN)."""
    geom = delta_prismatic.rod_platform
    assert geom is not None
    rates = rod_platform.parameter_rates(delta_prismatic, ["lower_arm_1a", "rail_radius_2"])
    dev = np.array([[0.0, 0.0], [2e-4, 0.0], [-3e-4, 5e-4]])
    batch = rod_platform.perturbed(geom, rates, dev)
    q = np.vstack([_poses(delta_prismatic, 10, 9), [[0.0, 0.4, 0.4]]])
    points, rotations, ok = rod_platform.forward(batch, q)
    assert points.shape == (3, 11, 3) and rotations.shape == (3, 11, 3, 3) and ok.shape == (3, 11)
    for m in range(3):
        single, _, ok_single = rod_platform.forward(batch[m], q)
        np.testing.assert_array_equal(ok_single, ok[m])
        assert np.nanmax(np.abs(single - points[m])) < 1e-15
    assert not ok[:, -1].any() and np.isnan(points[:, -1]).all()
    assert not delta_prismatic.solve_fk(q[-1:]).ok[0]  # Pinocchio agrees it does not assemble
    jac = rod_platform.jacobian(batch, q[:4])
    assert jac.shape == (3, 4, 3, 3)


def test_speed_of_the_revolute_corners() -> None:
    """forward() on the 31^3 motor grid x the 64 corners of the six arm lengths (printed, not asserted)."""
    robot = deltatol.load("delta_revolute")
    geom = robot.rod_platform
    assert geom is not None
    q = dt.motor_grid(robot, 31)
    rates = rod_platform.parameter_rates(robot, list(dt.ARM_LENGTHS))
    corners = np.array(list(itertools.product([-1.0, 1.0], repeat=6))) * 50e-6
    batch = rod_platform.perturbed(geom, rates, corners)
    started = time.perf_counter()
    points, _, ok = rod_platform.forward(batch, q)
    seconds = time.perf_counter() - started
    print(f"forward(): {len(corners)} variants x {len(q)} poses in {seconds:.2f} s")
    assert ok.all()
    # the corners of equal-rod leg lengths: the closed form of each corner agrees
    built = closed_form.perturbed(robot.closed_form(), list(dt.ARM_LENGTHS), corners[:4])
    for m in range(4):
        single = closed_form.DeltaGeometry(
            "revolute", leg_angle=built.leg_angle, **{f: getattr(built, f)[m] for f in closed_form.LEG_PARAMETERS}
        )
        assert np.abs(closed_form.forward(single, q[::97])[0] - points[m, ::97]).max() < 1e-12


def test_start_and_verification(delta_revolute: deltatol.Robot) -> None:
    """Newton from a given start (the nominal solution) gives the same answer; a misread geometry
    (rods 1 um long) fails extract()'s check against Pinocchio."""
    from dataclasses import replace

    geom = delta_revolute.rod_platform
    assert geom is not None
    q = _poses(delta_revolute, 20, 12)
    nominal, rot, ok = rod_platform.forward(geom, q)
    rates = rod_platform.parameter_rates(delta_revolute, ["lower_arm_1a", "lower_arm_3b"])
    built = rod_platform.perturbed(geom, rates, [[3e-4, -2e-4]])
    guessed, _, ok1 = rod_platform.forward(built, q)
    started, _, ok2 = rod_platform.forward(built, q, start=(nominal, rot))
    assert ok.all() and ok1.all() and ok2.all()
    assert np.abs(guessed - started).max() < 1e-13
    bad = replace(geom, length=geom.length + 1e-6)
    assert "differs from Pinocchio" in recognition._verify(delta_revolute, bad)


def test_parameter_rates_see_a_parameter_that_is_not_affine(tmp_path: Path) -> None:
    """A description where a parameter enters squared: the all-at-once probe misses the affine
    prediction, so each parameter gets central differences, and only that one is not affine
    (its rate equals the derivative of the square, 2 x 20 x r)."""
    text = (DATA / "my_delta.urdf.xacro").read_text()
    text = text.replace(
        '<xacro:arg name="platform_radius_1" default="$(arg platform_radius)"/>',
        '<xacro:arg name="platform_radius_1" default="$(arg platform_radius)"/>\n'
        '  <xacro:arg name="squared" default="0.05"/>',
    ).replace(
        'platform_xyz="$(arg platform_radius_1) ${-spacing / 2} 0"',
        'platform_xyz="${20 * $(arg squared) ** 2} ${-spacing / 2} 0"',
    )
    path = tmp_path / "squared_delta.urdf.xacro"
    path.write_text(text)
    robot = deltatol.load(path)
    rates = rod_platform.parameter_rates(robot, ["upper_arm_1", "squared"])
    assert rates.affine.tolist() == [True, False]
    geom = robot.rod_platform
    assert geom is not None
    column = rates.matrix[:, 1]
    assert np.abs(column).max() == pytest.approx(2 * 20 * 0.05, rel=1e-6)
