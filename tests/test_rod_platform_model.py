"""analyze on Deltas: the rod-platform error model against brute force on Pinocchio and the closed form."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import deltatol
from deltatol import closed_form
from deltatol.analysis.engine import analyze
from deltatol.analysis.rod_platform_model import RodPlatformErrorModel
from deltatol.tolerance import ToleranceSpec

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
