"""analyze on Deltas: the rod-platform error model against brute force on Pinocchio and the closed form."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import deltatol
from deltatol.analysis.engine import analyze
from deltatol.analysis.rod_platform_model import RodPlatformErrorModel
from deltatol.kinematics import closed_form, rod_platform
from deltatol.tolerance import workspace
from deltatol.tolerance.spec import ToleranceSpec

ARMS = [f"upper_arm_{i}" for i in (1, 2, 3)] + [f"lower_arm_{i}" for i in (1, 2, 3)]


def test_exact_errors_equal_the_closed_form_of_the_as_built_robot() -> None:
    """Six arm lengths (equal rods): every corner's exact error is the closed form's."""
    robot = deltatol.load("delta_revolute")
    model = RodPlatformErrorModel.for_robot(robot, ARMS)
    assert model is not None and model.exactness(np.zeros(6), np.zeros(6)) == []
    q = np.radians(np.random.default_rng(0).uniform(-40, 80, size=(30, 3)))
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=6))) * 100e-6
    errors, ok = model.exact(q, np.broadcast_to(corners, (30, 64, 6)))
    assert ok.all()
    geom = robot.closed_form()
    p0, _ = closed_form.forward(geom, q)
    for j, c in enumerate(corners):
        built = closed_form.perturbed(geom, ARMS, c)
        p, _ = closed_form.forward(built, q)
        assert np.abs(errors[:, j] - (p - p0)).max() < 1e-12


def test_paper_table1_worst_case_at_80_80_80() -> None:
    """The Delta paper's Table 1 at 100 um: the worst corner at (80, 80, 80) deg moves the
    platform centre 1142.85 um (an independent brute force over the 64 closed-form corners)."""
    robot = deltatol.load("delta_revolute")
    spec = ToleranceSpec.symmetric({n: 100e-6 for n in ARMS})
    q = np.radians([[80.0, 80.0, 80.0], [0.0, 10.0, 20.0]])
    result = analyze(robot, spec, q)
    geom = robot.closed_form()
    p0, _ = closed_form.forward(geom, q)
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=6))) * 100e-6
    brute = np.max(
        [np.linalg.norm(closed_form.forward(closed_form.perturbed(geom, ARMS, c), q)[0] - p0, axis=1) for c in corners],
        axis=0,
    )
    assert result.worst.proven.all()
    assert np.allclose(result.worst.error, brute, rtol=0, atol=1e-12)
    assert result.worst.error[0] * 1e6 == pytest.approx(1142.85, abs=0.01)


def test_all_fifteen_parameters_against_brute_force_on_pinocchio() -> None:
    """A user's Delta (the issue's geometry) with all 15 lengths at +-30 um: the proven worst
    corner equals the largest of all 2^15 corners solved by the rod-platform model at a few
    poses, and Pinocchio's closed-loop FK of the as-built robot at the worst corner agrees."""
    robot = deltatol.load(
        "delta_revolute",
        base_radius=0.2,
        platform_radius=0.045,
        upper_arm=0.35,
        lower_arm=0.8,
        motor_lower="-30deg",
        motor_upper="75deg",
    )
    names = (
        [f"base_radius_{i}" for i in (1, 2, 3)]
        + [f"platform_radius_{i}" for i in (1, 2, 3)]
        + [f"upper_arm_{i}" for i in (1, 2, 3)]
        + [f"lower_arm_{i}{r}" for i in (1, 2, 3) for r in "ab"]
    )
    spec = ToleranceSpec.symmetric({n: 30e-6 for n in names})
    q = np.radians([[75.0, 75.0, 75.0], [-30.0, 20.0, 60.0], [10.0, 10.0, 10.0]])
    result = analyze(robot, spec, q)
    assert result.worst.proven.all()
    model = RodPlatformErrorModel.for_robot(robot, names)
    assert model is not None
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=15))) * 30e-6
    errors, ok = model.exact(q, np.broadcast_to(corners, (3, len(corners), 15)))
    assert ok.all()
    brute = np.linalg.norm(errors, axis=2).max(axis=1)
    assert np.allclose(result.worst.error, brute, rtol=0, atol=1e-13)
    # the worst corner's as-built robot on Pinocchio (independent solver)
    worst = {n: robot.parameters[n] + 30e-6 * s for n, s in zip(names, result.worst.signs[0], strict=True)}
    built = robot.variant(**worst)
    assert np.linalg.norm(built.fk(q[0]) - robot.fk(q[0])) == pytest.approx(result.worst.error[0], abs=1e-10)
    print(f"\nuser Delta, 15 lengths at +-30 um, 75/75/75 deg: worst {result.worst.error[0] * 1e6:.4f} um")


# ----------------------------------------------------------------------------- compiled kernels
def _model_with_synthetic_rates(name: str, seed: int) -> tuple[RodPlatformErrorModel, np.ndarray]:
    """The model of a bundled Delta with 8 random parameters that move every block of the
    geometry vector (elbows, platform points, lengths, base translations, base rotations, tool),
    and poses of its workspace."""
    robot = deltatol.load(name)
    geometry = robot.rod_platform
    assert geometry is not None
    rng = np.random.default_rng(seed)
    k = 8
    matrix = rng.normal(size=(geometry.size, k)) * 0.3
    rates = rod_platform.ParameterRates(tuple(f"p{i}" for i in range(k)), matrix, np.ones(k, bool), np.zeros(k))
    q = workspace.joint_grid(robot, counts=5).q
    return RodPlatformErrorModel(robot, list(rates.names), geometry, rates), q


@pytest.mark.parametrize("name", ["delta_revolute", "delta_prismatic"])
def test_compiled_solves_equal_the_numpy_solver(name: str) -> None:
    """Exact errors of the kernels against rod_platform.forward of the perturbed geometries."""
    model, q = _model_with_synthetic_rates(name, 1)
    rng = np.random.default_rng(2)
    dev = rng.uniform(-1, 1, size=(len(q), 3, 8)) * 1e-4
    errors, ok = model.exact(q, dev)
    nominal, _, nominal_ok = rod_platform.forward(model.geometry, q)
    for i in range(len(q)):
        built = rod_platform.perturbed(model.geometry, model.rates, dev[i])
        points, _, built_ok = rod_platform.forward(built, q[i : i + 1])
        assert np.array_equal(ok[i], built_ok[:, 0] & nominal_ok[i])
        if ok[i].any():
            assert np.abs(errors[i][ok[i]] - (points[:, 0] - nominal[i])[ok[i]]).max() < 1e-12
    assert ok.mean() > 0.6  # the prismatic grid has unreachable corners (both solvers agree on them)


@pytest.mark.parametrize("name", ["delta_revolute", "delta_prismatic"])
def test_compiled_first_derivatives_equal_the_implicit_numpy_ones(name: str) -> None:
    model, q = _model_with_synthetic_rates(name, 3)
    expected = rod_platform.geometry_jacobian(model.geometry, q) @ model.rates.matrix
    got = model.linear(q)
    solved = np.isfinite(expected).all(axis=(1, 2))
    assert solved.mean() > 0.8
    assert np.abs(got[solved] - expected[solved]).max() < 1e-9


@pytest.mark.parametrize("name", ["delta_revolute", "delta_prismatic"])
def test_closed_form_second_derivatives_equal_finite_differences(name: str) -> None:
    """The Hessian (tool point and platform rotation) against Richardson-extrapolated central
    differences of the exact solves, every block of the geometry moved (base rotations too)."""
    model, q = _model_with_synthetic_rates(name, 4)
    q = q[::7]
    k = 8
    hessian = model.hessian(q)
    solved = np.isfinite(hessian).all(axis=(1, 2, 3))
    q, hessian = q[solved], hessian[solved]

    def central(h: float) -> np.ndarray:
        out = np.zeros((len(q), 3, k, k))
        for i in range(k):
            for j in range(k):
                d = np.zeros((4, k))
                d[0, i] += h
                d[0, j] += h
                d[1, i] += h
                d[1, j] -= h
                d[2, i] -= h
                d[2, j] += h
                d[3, i] -= h
                d[3, j] -= h
                e, _ = model.exact(q, np.broadcast_to(d, (len(q), 4, k)).copy())
                out[:, :, i, j] = (e[:, 0] - e[:, 1] - e[:, 2] + e[:, 3]) / (4 * h * h)
        return out

    fd = (4 * central(1e-5) - central(2e-5)) / 3
    inside = np.isfinite(fd).all(axis=(1, 2, 3))  # a pose at the edge of the reach may lose a step
    assert inside.sum() >= 10
    scale = np.abs(fd[inside]).max(axis=(1, 2, 3))
    relative = np.abs(hessian[inside, :3] - fd[inside]).max(axis=(1, 2, 3)) / scale
    # regular poses agree to the differences' rounding; near a singularity (second derivatives
    # of 10^4 per m) the differences' truncation is the larger part, and shrinks with the step
    assert np.median(relative) < 1e-6
    assert relative.max() < 2e-3


def test_remainder_bounds_the_exact_minus_linear_error() -> None:
    """Over random corners of a +-100 um box at many poses: |exact - linear| <= remainder."""
    robot = deltatol.load("delta_revolute")
    names = ["base_radius_1", "platform_radius_2", "upper_arm_3", "lower_arm_1a", "lower_arm_2b", "upper_arm_1"]
    model = RodPlatformErrorModel.for_robot(robot, names)
    assert model is not None
    q = workspace.joint_grid(robot, counts=9).q
    half = np.full(len(names), 100e-6)
    rho = model.remainder(q, np.zeros(len(names)), half)
    signs = np.random.default_rng(5).choice((-1.0, 1.0), size=(len(q), 16, len(names)))
    exact, ok = model.exact(q, signs * half)
    linear = np.einsum("ndk,nmk->nmd", model.linear(q)[:, :3], signs * half)
    gap = np.linalg.norm(exact - linear, axis=2)
    assert ok.mean() > 0.9
    assert np.all(gap[ok] <= np.broadcast_to(rho[:, None], gap.shape)[ok])
    assert np.nanmax(gap / rho[:, None]) > 0.05  # and the bound is not vacuous


class _SolveEverySample:
    """The same model without second derivatives: Monte Carlo then solves every sample."""

    def __init__(self, model: RodPlatformErrorModel) -> None:
        self._model = model
        self.names = model.names

    def linear(self, q: np.ndarray) -> np.ndarray:
        return self._model.linear(q)

    def exact(self, q: np.ndarray, deviations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self._model.exact(q, deviations)


def test_monte_carlo_decided_by_the_bound_equals_solving_every_sample() -> None:
    """15 lengths (uniform, normal and truncated normal), a requirement near the median error so
    that many samples sit close to it: the same verdict for every (pose, sample) as the exact
    solve of each, with far fewer solves."""
    from deltatol.analysis.statistics import probability

    robot = deltatol.load("delta_revolute")
    names = [n for n in robot.parameters if n[-1].isdigit() or n[-1] in "ab"]
    names = [n for n in names if not (n.startswith("lower_arm_") and n[-1].isdigit())][:15]
    items = [f"{n}=30um" for n in names[:5]] + [f"{n}=30um@normal(10um)" for n in names[5:10]]
    items += [f"{n}=30um@truncnormal(15um)" for n in names[10:]]
    spec = ToleranceSpec.parse(items, robot.description)
    model = RodPlatformErrorModel.for_robot(robot, spec.names)
    assert model is not None
    q = workspace.joint_grid(robot, counts=6).q
    fast = probability(model, q, spec, requirement=60e-6, samples=400, seed=3)
    slow = probability(_SolveEverySample(model), q, spec, requirement=60e-6, samples=400, seed=3)  # type: ignore[arg-type]
    assert np.array_equal(fast.p_within, slow.p_within)
    assert np.array_equal(fast.samples, slow.samples)
    assert 0.2 < np.median(fast.p_within) < 0.95  # the requirement is where verdicts are close
    assert np.allclose(fast.rms, slow.rms, rtol=1e-3)
    assert fast.solved.sum() < 0.05 * slow.solved.sum()
