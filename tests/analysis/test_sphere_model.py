"""The equal-rod (three-sphere) error model against the six-rod model and the closed form."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import deltatol
from deltatol.analysis.engine import analyze, error_model
from deltatol.analysis.rod_platform_model import RodPlatformErrorModel
from deltatol.analysis.sphere_model import SphereErrorModel
from deltatol.kinematics import closed_form, rod_platform
from deltatol.tolerance import workspace
from deltatol.tolerance.spec import ToleranceSpec

ARMS = [f"upper_arm_{i}" for i in (1, 2, 3)] + [f"lower_arm_{i}" for i in (1, 2, 3)]


def _models(robot: deltatol.Robot, names: list[str]) -> tuple[SphereErrorModel, RodPlatformErrorModel]:
    geometry = robot.rod_platform
    assert geometry is not None
    rates = rod_platform.parameter_rates(robot, names)
    spheres = SphereErrorModel.from_geometry(robot, names, geometry, rates)
    assert spheres is not None
    return spheres, RodPlatformErrorModel(robot, names, geometry, rates)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "overrides", "names"),
    [
        ("delta_revolute", {}, ARMS),
        # a geometry far from the bundled one: small base, long rods, another motor range
        (
            "delta_revolute",
            {"base_radius": 0.12, "platform_radius": 0.03, "upper_arm": 0.25, "lower_arm": 0.9, "motor_upper": "75deg"},
            [*ARMS, "base_radius_2", "platform_radius_3"],
        ),
        ("delta_prismatic", {}, [f"lower_arm_{i}" for i in (1, 2, 3)]),
    ],
)
def test_sphere_model_equals_the_six_rod_model(name: str, overrides: dict[str, object], names: list[str]) -> None:
    """Tool points, first and second derivatives, remainders and exact errors of random
    variants equal those of the six-rod model (Newton on six rod constraints, an independent
    implementation) wherever both solve, and both solve the same rows."""
    robot = deltatol.load(name, **overrides)  # type: ignore[arg-type]
    spheres, rods = _models(robot, names)
    q = workspace.joint_grid(robot, counts=[6, 6, 6]).q
    ok = rods.tool_points(q)
    assert np.array_equal(np.isnan(spheres.tool_points(q)), np.isnan(ok))
    assert np.nanmax(np.abs(spheres.tool_points(q) - ok)) < 1e-12
    scale = np.nanmax(np.abs(rods.linear(q)))
    assert np.nanmax(np.abs(spheres.linear(q) - rods.linear(q))) < 1e-9 * scale
    hessian = rods.hessian(q)
    assert np.nanmax(np.abs(spheres.hessian(q) - hessian)) < 1e-9 * np.nanmax(np.abs(hessian))
    half = np.full(len(names), 50e-6)
    assert np.allclose(
        spheres.remainder(q, 0 * half, half), rods.remainder(q, 0 * half, half), rtol=1e-9, atol=0, equal_nan=True
    )
    dev = np.random.default_rng(3).uniform(-100e-6, 100e-6, size=(len(q), 12, len(names)))
    exact_s, ok_s = spheres.exact(q, dev)
    exact_r, ok_r = rods.exact(q, dev)
    assert np.array_equal(ok_s, ok_r) and ok_s.mean() > 0.5
    assert np.abs(exact_s[ok_s] - exact_r[ok_r]).max() < 1e-12


def test_exact_errors_equal_the_closed_form_of_the_as_built_robot() -> None:
    """Every corner of the six arm lengths: trilateration equals closed_form.forward of the as-built robot."""
    robot = deltatol.load("delta_revolute")
    spheres, _ = _models(robot, ARMS)
    q = np.radians(np.random.default_rng(0).uniform(-40, 80, size=(30, 3)))
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=6))) * 100e-6
    errors, ok = spheres.exact(q, np.broadcast_to(corners, (30, 64, 6)))
    assert ok.all()
    geom = robot.closed_form()
    p0, _ = closed_form.forward(geom, q)
    for j, c in enumerate(corners):
        p, _ = closed_form.forward(closed_form.perturbed(geom, ARMS, c), q)
        assert np.abs(errors[:, j] - (p - p0)).max() < 1e-12


@pytest.mark.slow
def test_second_derivatives_equal_central_differences() -> None:
    """The closed-form Hessian against central differences of the closed-form Jacobian."""
    robot = deltatol.load("delta_revolute")
    spheres, _ = _models(robot, ARMS)
    q = np.radians([[10.0, 40.0, 70.0], [60.0, 60.0, 60.0]])
    hessian = spheres.hessian(q)[:, :3]
    step = 1e-6
    for j in range(len(ARMS)):
        e = np.zeros(len(ARMS))
        e[j] = step
        grad = []
        for sign in (1.0, -1.0):
            values = {n: robot.parameters[n] + sign * e[i] for i, n in enumerate(ARMS)}
            built = deltatol.load("delta_revolute", **values)
            grad.append(_models(built, ARMS)[0].linear(q)[:, :3])
        fd = (grad[0] - grad[1]) / (2 * step)
        assert np.abs(hessian[:, :, :, j] - fd).max() < 1e-5 * np.abs(hessian).max()


@pytest.mark.slow
def test_the_structure_chooses_the_model_not_the_name() -> None:
    """Tolerances that keep each leg a parallelogram of equal rods take the closed form; one
    rod alone, or a base turned, takes the six-rod model; a renamed copy is chosen alike."""
    robot = deltatol.load("delta_revolute")
    assert isinstance(error_model(robot, ARMS)[0], SphereErrorModel)
    assert isinstance(error_model(robot, ["lower_arm_1a"])[0], RodPlatformErrorModel)
    assert isinstance(error_model(robot, ["platform_radius_1"])[0], SphereErrorModel)
    unequal = deltatol.load("delta_revolute", lower_arm_2b=1.0005)
    assert isinstance(error_model(unequal, ARMS)[0], RodPlatformErrorModel)


def test_analyze_gives_the_six_rod_numbers() -> None:
    """analyze's proven worst case on the closed form equals the six-rod model's over the same box."""
    robot = deltatol.load("delta_revolute")
    spec = ToleranceSpec.symmetric({n: 100e-6 for n in ARMS})
    q = workspace.joint_grid(robot, counts=[5, 5, 5]).q
    result = analyze(robot, spec, q)
    assert result.method["error_model"] == "rod-platform, equal-rod closed form"
    _, rods = _models(robot, ARMS)
    from deltatol.analysis.worst_case import worst_case

    reference = worst_case(rods, q, spec.lower, spec.upper)
    assert result.worst.proven.all() and reference.proven.all()
    assert np.abs(result.worst.error - reference.error).max() < 1e-12


@pytest.mark.parametrize(("name", "names"), [("delta_revolute", ARMS), ("delta_prismatic", ARMS[3:])])
def test_numpy_origins_equal_the_kernel_and_the_closed_form(name: str, names: list[str]) -> None:
    """A small job's numpy path (sphere_kernels.nominal_numpy) gives the compiled kernel's
    platform origins, NaN and not ok at the same poses (spheres that miss), and the closed form's."""
    from deltatol.analysis import sphere_kernels

    robot = deltatol.load(name)
    spheres, _ = _models(robot, names)
    f = spheres.form
    inside = workspace.joint_grid(robot, counts=5).q
    q = np.ascontiguousarray(np.vstack([inside, inside * 3.0]))  # some beyond the joint ranges
    for radius in (f.radius, f.radius * np.array([1.0, 0.3, 1.0])):  # rods too short: spheres that miss
        args = (f.w, f.u, f.v, radius, spheres._prismatic, spheres.geometry.branch)
        p, ok = sphere_kernels.nominal_numpy(q, *args)
        p_kernel, ok_kernel = sphere_kernels.nominal(q, *args)
        assert (ok == ok_kernel).all()
        assert np.isnan(p[~ok]).all() and not np.isnan(p[ok]).any()
        assert np.abs(p[ok] - p_kernel[ok]).max(initial=0.0) < 1e-14
    assert not ok.all()  # the short rods missed somewhere
    p, ok = sphere_kernels.origins(inside, f.w, f.u, f.v, f.radius, spheres._prismatic, spheres.geometry.branch)
    tool, solved = closed_form.forward(robot.closed_form(), inside)
    assert (ok == solved).all() and ok.mean() > 0.5  # a prismatic grid's corners are out of reach
    assert np.abs(p[ok] + f.tool - tool[ok]).max() < 1e-12
