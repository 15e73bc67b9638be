"""Tolerance allocation: every claim checked against an independent computation.

Oracles: brute force over every corner of the allocated box with the closed-form Delta
(three-sphere intersection, no analysis engine), with all 2^15 corners on the exact model at
the binding poses, or with Pinocchio FK of as-built arms; the one-parameter closed form; an
own Monte Carlo with the closed form; random directions against the covering angle.
"""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from scipy import optimize

import deltatol
from deltatol.analysis import allocation as al
from deltatol.analysis.corners.support import Directions
from deltatol.analysis.corners.zonotope import near_corners
from deltatol.analysis.engine import error_model
from deltatol.cli import main
from deltatol.errors import InvalidParameterError, ToleranceFileError
from deltatol.folders import allocation as allocation_files
from deltatol.kinematics import closed_form
from deltatol.tolerance import workspace

ARMS = [f"upper_arm_{i}" for i in (1, 2, 3)] + [f"lower_arm_{i}" for i in (1, 2, 3)]
LENGTHS = (
    [f"base_radius_{i}" for i in (1, 2, 3)]
    + [f"platform_radius_{i}" for i in (1, 2, 3)]
    + [f"upper_arm_{i}" for i in (1, 2, 3)]
    + [f"lower_arm_{i}{r}" for i in (1, 2, 3) for r in "ab"]
)
R = 100e-6  # the requirement [m]


@pytest.fixture(scope="module")
def delta() -> deltatol.Robot:
    return deltatol.load("delta_revolute")


@pytest.fixture(scope="module")
def grid(delta: deltatol.Robot) -> np.ndarray:
    space = workspace.joint_grid(delta, counts=[5, 5, 5])
    return space.q[space.ok]


def corners(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(2^k, k) every corner of the box."""
    return np.array([np.where(s, upper, lower) for s in itertools.product((False, True), repeat=len(lower))])


def closed_form_errors(robot: deltatol.Robot, names: list[str], deviations: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(M, N, 3) tool-point errors of as-built geometries (closed form, equal rods) at poses q."""
    geom = robot.closed_form()
    p0, ok0 = closed_form.forward(geom, q)
    assert ok0.all()
    out = np.empty((len(deviations), len(q), 3))
    for m, d in enumerate(deviations):
        built = closed_form.perturbed(geom, names, d[None, :])
        single = closed_form.DeltaGeometry(
            built.kind, **{f: getattr(built, f)[0] for f in closed_form.LEG_PARAMETERS}, leg_angle=built.leg_angle
        )
        p, ok = closed_form.forward(single, q)
        assert ok.all()
        out[m] = p - p0
    return out


def free(names: list[str], tightest: float = 2e-6, loosest: float = 300e-6, **cost: float) -> list[al.FreeParameter]:
    return [al.FreeParameter(n, tightest, loosest, al.CostModel(**cost)) for n in names]


# ----------------------------------------------------------------------------- the pieces


@pytest.mark.slow
def test_direction_sets_cover_the_sphere_within_their_angle() -> None:
    v = np.random.default_rng(1).normal(size=(40_000, 3))
    v /= np.linalg.norm(v, axis=1)[:, None]
    for level in (al.COARSE_LEVEL, al.FINE_LEVEL):
        d = Directions.build(level)
        nearest = np.abs(v @ d.u.T).max(axis=1)  # the direction or its opposite
        assert nearest.min() >= d.cos_theta
        assert d.cos_theta > (0.98 if level == al.COARSE_LEVEL else 0.9995)


def test_first_order_worst_and_bound_bracket_every_corner() -> None:
    rng = np.random.default_rng(2)
    g = rng.normal(size=(60, 3, 8))
    t = rng.uniform(0.5, 2.0, size=8)
    signs = corners(-np.ones(8), np.ones(8))
    brute = np.linalg.norm(np.einsum("njk,ck->ncj", g * t, signs), axis=2).max(axis=1)
    low = al.first_order_worst(g, t)
    high = al.first_order_bound(g, t)
    assert np.all(low <= brute * (1 + 1e-12))
    assert np.all(low >= 0.99 * brute)  # a local maximum at worst, the global one at most poses
    assert np.mean(np.isclose(low, brute, rtol=1e-12)) >= 0.9
    assert np.all(high >= brute * (1 - 1e-12))
    assert np.all(high <= brute / Directions.build(al.FINE_LEVEL).cos_theta * (1 + 1e-12))


def test_near_corners_lists_every_corner_within_the_margin() -> None:
    rng = np.random.default_rng(3)
    a = rng.normal(size=9)
    margin = 1.3
    found, complete = near_corners(a, margin)
    every = corners(-np.ones(9), np.ones(9))
    value = every @ a
    expected = {tuple(s) for s in every[value >= value.max() - margin]}
    assert complete
    assert {tuple(s) for s in found} == expected
    assert tuple(found[0]) == tuple(every[np.argmax(value)])


def test_cost_model_is_the_reciprocal_power() -> None:
    c = al.CostModel(a=0.5, b=2.0, k=1.5)
    assert c(4e-6) == pytest.approx(0.5 + 2.0 / 4**1.5)
    with pytest.raises(InvalidParameterError, match="positive"):
        al.CostModel(k=0.0)


# ----------------------------------------------------------------------------- worst case


@pytest.fixture(scope="module")
def arms_allocation(delta: deltatol.Robot, grid: np.ndarray) -> al.Allocation:
    return al.allocate(delta, free(ARMS), grid, al.Requirement(R))


@pytest.mark.slow
def test_allocation_meets_the_requirement_by_brute_force_at_every_pose(
    delta: deltatol.Robot, grid: np.ndarray, arms_allocation: al.Allocation
) -> None:
    design = arms_allocation.design
    errors = closed_form_errors(delta, ARMS, corners(design.lower, design.upper), grid)
    worst = np.linalg.norm(errors, axis=2).max(axis=0)  # per pose, over all 64 corners
    assert worst.max() <= R
    assert worst.max() >= 0.99 * R  # tight: the worst pose within 1 % of the requirement
    assert design.certificate.worst == pytest.approx(worst.max(), rel=1e-9)
    assert int(np.argmax(worst)) == design.certificate.pose
    assert design.certificate.proven and design.certificate.meets(arms_allocation.requirement)
    # the binding poses are those the brute force puts within 1 % of the requirement
    assert set(arms_allocation.binding) == set(np.flatnonzero(worst >= 0.99 * R))


def test_allocation_costs_no_more_than_the_uniform_and_proportional_rules(
    delta: deltatol.Robot, grid: np.ndarray, arms_allocation: al.Allocation
) -> None:
    total = arms_allocation.design.total_cost
    for rule in ("uniform", "proportional"):
        other = arms_allocation.comparison[rule]
        assert other is not None
        assert total <= other.total_cost
        errors = closed_form_errors(delta, ARMS, corners(other.lower, other.upper), grid)
        worst = np.linalg.norm(errors, axis=2).max()
        assert 0.99 * R <= worst <= R  # each rule's design meets the same requirement, tightly
    uniform = arms_allocation.comparison["uniform"]
    assert np.ptp(uniform.half_width) == 0.0  # type: ignore[union-attr]
    ratio = arms_allocation.comparison["proportional"].half_width / np.array(  # type: ignore[union-attr]
        [delta.parameters[n] for n in ARMS]
    )
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-12)  # eq. (4): tolerance / nominal length constant


@pytest.mark.slow
def test_allocation_is_the_convex_programs_optimum(arms_allocation: al.Allocation) -> None:
    """No feasible move along a random direction lowers the cost (checked on the exact certificate's
    first-order model): a local, hence global, optimum of the convex program."""
    t = arms_allocation.design.half_width
    model, _ = error_model(arms_allocation.robot, ARMS)
    g = model.linear(arms_allocation.q)[:, :3]
    limit = al.first_order_worst(g, t).max()
    cost = al.CostModel()
    base = cost(t).sum()
    rng = np.random.default_rng(4)
    for _ in range(200):
        step = t * (1 + 0.02 * rng.normal(size=len(t)))
        step *= limit / al.first_order_bound(g, step).max()  # back onto the feasible side
        assert cost(step).sum() >= base * (1 - 1e-6)


def test_fifteen_lengths_every_corner_at_the_binding_poses(delta: deltatol.Robot) -> None:
    space = workspace.joint_grid(delta, counts=[4, 4, 4])
    q = space.q[space.ok]
    model, _ = error_model(delta, LENGTHS)
    result = al.allocate(delta, free(LENGTHS), q, al.Requirement(R), model=model, compare=False)
    design = result.design
    poses = result.binding[:2]
    assert len(poses)
    every = corners(design.lower, design.upper)
    errors, ok = model.exact(q[poses], np.broadcast_to(every, (len(poses), *every.shape)))
    assert ok.all()
    worst = np.linalg.norm(errors, axis=2).max(axis=1)
    assert worst.max() <= R
    assert worst.max() >= 0.99 * R
    assert worst[0] == pytest.approx(design.certificate.worst, rel=1e-9)


def test_one_free_parameter_equals_the_closed_form(delta: deltatol.Robot, grid: np.ndarray) -> None:
    name = ["upper_arm_1"]

    def exact_worst(t: float) -> float:
        return float(np.linalg.norm(closed_form_errors(delta, name, np.array([[-t], [t]]), grid), axis=2).max())

    # first order: t = r / |g| at the worst pose, with g by central differences of the closed form
    h = 1e-7
    g = (
        closed_form_errors(delta, name, np.array([[h]]), grid)[0]
        - closed_form_errors(delta, name, np.array([[-h]]), grid)[0]
    ) / (2 * h)
    first = R / np.linalg.norm(g, axis=1).max()
    exact = optimize.brentq(lambda t: exact_worst(t) - R, 0.5 * first, 1.5 * first, xtol=1e-15)
    result = al.allocate(delta, free(name, 1e-6, 1e-3), grid, al.Requirement(R), compare=False)
    t = result.design.upper[0]
    assert t <= exact * (1 + 1e-9)
    assert t >= exact * (1 - al.TIGHTNESS)
    assert abs(first - exact) / exact < 0.01  # first order is close, and the allocation is the exact one


def test_one_free_parameter_on_an_arm_equals_the_requirement() -> None:
    """A DH length moves the tool by exactly its error at every pose: the answer is t = r."""
    arm = deltatol.load("abb_irb2600")
    q = np.random.default_rng(5).uniform(arm.lower, arm.upper, size=(200, 6))
    result = al.allocate(arm, free(["d4"], 1e-6, 1e-3), q, al.Requirement(R), compare=False)
    assert result.design.upper[0] == pytest.approx(R, rel=al.TIGHTNESS)
    assert result.design.upper[0] <= R * (1 + 1e-9)


def test_arm_allocation_meets_the_requirement_on_pinocchio_as_built_models() -> None:
    arm = deltatol.load("abb_irb2600")
    names = ["d1", "a2", "d4", "twist_2"]
    q = np.random.default_rng(6).uniform(arm.lower, arm.upper, size=(300, 6))
    params = [al.FreeParameter(n, 2e-6, 300e-6) for n in names[:3]] + [al.FreeParameter("twist_2", 1e-6, 1e-3)]
    result = al.allocate(arm, params, q, al.Requirement(R))
    design = result.design
    pose = result.binding[0]
    nominal = arm.fk(q[pose])
    worst = 0.0
    for d in corners(design.lower, design.upper):
        built = arm.variant(**{n: arm.parameters[n] + float(v) for n, v in zip(names, d, strict=True)})
        worst = max(worst, float(np.linalg.norm(built.fk(q[pose]) - nominal)))
    assert 0.99 * R <= worst <= R * (1 + 1e-9)
    assert design.total_cost <= min(c.total_cost for c in result.comparison.values() if c is not None)


def test_an_unreachable_requirement_names_the_tightest_bounds(delta: deltatol.Robot, grid: np.ndarray) -> None:
    with pytest.raises(InvalidParameterError, match="tightest"):
        al.allocate(delta, free(ARMS, 50e-6, 100e-6), grid, al.Requirement(10e-6))


def test_a_loose_requirement_leaves_every_tolerance_at_its_loosest(delta: deltatol.Robot, grid: np.ndarray) -> None:
    result = al.allocate(delta, free(ARMS, 1e-6, 5e-6), grid, al.Requirement(R), compare=False)
    assert np.allclose(result.design.upper, 5e-6)
    assert result.status == ["loosest"] * len(ARMS)


# ----------------------------------------------------------------------------- one-sided, statistical


def test_one_sided_requirement_puts_each_zone_on_the_harmless_side(delta: deltatol.Robot, grid: np.ndarray) -> None:
    down = np.array([[0.0, 0.0, -1.0]])  # the platform must not sink more than r
    result = al.allocate(delta, free(ARMS), grid, al.Requirement(R, directions=down))
    design = result.design
    errors = closed_form_errors(delta, ARMS, corners(design.lower, design.upper), grid)
    sink = (errors @ down[0]).max()
    assert 0.99 * R <= sink <= R
    assert design.certificate.worst == pytest.approx(sink, rel=1e-9)
    # a parameter whose first-order sink keeps one sign over the workspace has a one-sided zone
    model, _ = error_model(delta, ARMS)
    along = model.linear(grid)[:, 2, :] * -1.0
    for i in range(len(ARMS)):
        if (along[:, i] > 0).all():
            assert design.upper[i] == pytest.approx(0.0, abs=1e-12)
        elif (along[:, i] < 0).all():
            assert design.lower[i] == pytest.approx(0.0, abs=1e-12)
    symmetric = al.allocate(delta, free(ARMS), grid, al.Requirement(R), compare=False)
    assert design.total_cost < symmetric.design.total_cost  # a one-sided requirement costs less
    assert design.total_cost <= min(c.total_cost for c in result.comparison.values() if c is not None)


@pytest.mark.slow
def test_statistical_requirement_holds_by_an_independent_monte_carlo(delta: deltatol.Robot) -> None:
    space = workspace.joint_grid(delta, counts=[3, 3, 3])
    q = space.q[space.ok]
    req = al.Requirement(R, kind="statistical", probability=0.95, samples=2000)
    result = al.allocate(delta, free(ARMS), q, req)
    cert = result.design.certificate
    assert cert.meets(req) and cert.p_low.min() >= 0.95  # type: ignore[union-attr]
    pose = cert.lowest_probability
    t = result.design.upper
    draws = np.random.default_rng(99).uniform(-t, t, size=(4000, len(ARMS)))
    errors = closed_form_errors(delta, ARMS, draws, q[pose : pose + 1])[:, 0]
    p = float((np.linalg.norm(errors, axis=1) <= R).mean())
    assert p >= 0.95 - 3 * np.sqrt(0.05 * 0.95 / 4000)
    worst_case = al.allocate(delta, free(ARMS), q, al.Requirement(R), compare=False)
    assert result.design.total_cost < worst_case.design.total_cost  # the statistical one is looser
    assert result.design.total_cost <= min(c.total_cost for c in result.comparison.values() if c is not None)


# ----------------------------------------------------------------------------- files and CLI


def test_toml_file_sets_ranges_costs_and_distributions(tmp_path, delta: deltatol.Robot) -> None:
    path = tmp_path / "alloc.toml"
    path.write_text(
        '[defaults]\ncost = { k = 2 }\ndistribution = "normal"\n[free]\n"upper_arm_?" = "5um:100um"\n'
        '"lower_arm_1" = { tightest = "0.002mm", loosest = "50um", b = 3, distribution = "uniform" }\n'
    )
    found = {p.name: p for p in allocation_files.read_free(path, delta.description)}
    assert set(found) == {"upper_arm_1", "upper_arm_2", "upper_arm_3", "lower_arm_1"}
    assert found["upper_arm_2"].tightest == pytest.approx(5e-6) and found["upper_arm_2"].cost.k == 2
    assert found["upper_arm_2"].distribution == "normal"
    assert found["lower_arm_1"].tightest == pytest.approx(2e-6) and found["lower_arm_1"].cost.b == 3
    assert found["lower_arm_1"].cost.k == 2 and found["lower_arm_1"].distribution == "uniform"
    path.write_text('[free]\n"upper_arm_1" = { tightest = "5um", loosest = "100um", c = 1 }\n')
    with pytest.raises(ToleranceFileError, match="valid keys are range, tightest"):
        allocation_files.read_free(path, delta.description)
    with pytest.raises(InvalidParameterError, match="TIGHTEST"):
        allocation_files.parse_free(["upper_arm_1=100um:5um"], delta.description)


def test_allocate_command_writes_the_folder(tmp_path, capsys) -> None:
    out = tmp_path / "alloc"
    code = main(
        ["allocate", "delta_revolute", "--free", "upper_arm_?=2um:300um", "--free", "lower_arm_?=2um:300um",
         "--require", "0.1mm", "--grid", "4", "--along=-z", "--out", str(out), "--quiet"]
    )  # fmt: skip
    assert code == 0
    assert "the allocation saves" in capsys.readouterr().out
    header = (out / "allocation.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["parameter", "lower_um", "upper_um", "cost"]
    rows = (out / "comparison.csv").read_text().splitlines()
    assert rows[0].startswith("rule,parameter,tolerance_um")
    totals = [r.split(",") for r in rows if ",total," in r]
    assert [t[0] for t in totals] == ["allocated", "uniform", "proportional"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["certificate"]["meets_requirement"] is True
    assert 0.99 <= summary["certificate"]["tightness"] <= 1.0
    assert summary["comparison"]["uniform"]["saving_percent"] >= 0
    assert (out / "tolerances.png").stat().st_size > 0 and (out / "workspace.png").stat().st_size > 0
    assert len((out / "poses.csv").read_text().splitlines()) == 4**3 + 1


def test_allocate_command_refuses_bad_input(tmp_path, capsys) -> None:
    code = main(
        ["allocate", "delta_revolute", "--free", "upper_arm_1=5um", "--require", "0.1mm", "--out", str(tmp_path / "x")]
    )
    assert code == 2
    assert "TIGHTEST:LOOSEST" in capsys.readouterr().err
    code = main(
        ["allocate", "delta_revolute", "--free", "upper_arm_1=5um:9um", "--require", "0.1mm", "--along", "w",
         "--out", str(tmp_path / "x")]
    )  # fmt: skip
    assert code == 2
    assert "+z" in capsys.readouterr().err
