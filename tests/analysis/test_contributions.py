"""Contributions: a ranking that does not follow which of several equal worst corners was found."""

from __future__ import annotations

import itertools

import numpy as np

import deltatol
from deltatol.analysis.engine import analyze
from deltatol.tolerance.spec import Tolerance, ToleranceSpec

ARMS = ["upper_arm_1", "upper_arm_2", "upper_arm_3"]


def _spec(bounds: dict[str, tuple[float, float]], order: list[str]) -> ToleranceSpec:
    return ToleranceSpec(tuple(Tolerance(n, *bounds[n]) for n in order))


def test_symmetric_pose_ranks_equal_arms_equally_in_any_parameter_order() -> None:
    """At a pose with the three motors equal, equal tolerances on the three upper arms give
    them equal contributions, whichever tied corner the search reports and in whatever order
    the parameters come."""
    robot = deltatol.load("delta_revolute")
    bounds = {n: (-50e-6, 50e-6) for n in ARMS} | {f"lower_arm_{i}": (-50e-6, 50e-6) for i in (1, 2, 3)}
    q = np.full((1, 3), 0.3)  # symmetric under the legs' 120 deg turns
    effects = []
    for order in (list(bounds), list(reversed(bounds)), [*list(bounds)[3:], ARMS[1], ARMS[2], ARMS[0]]):
        found = analyze(robot, _spec(bounds, order), q)
        c = found.contributions
        by_name = dict(zip(order, c.effect, strict=True))
        arms = np.array([by_name[n] for n in ARMS])
        assert arms.min() > 0 and np.ptp(arms) <= 1e-9 * arms.max()  # equal to 1 ppb
        # the tie is real: the part along the reported corner's error differs between the arms
        along = np.array([dict(zip(order, c.worst_case, strict=True))[n] for n in ARMS])
        assert np.ptp(along) > 0.1 * arms.max()
        effects.append(by_name)
        ranked = sorted(order, key=lambda n: c.rank[order.index(n)])
        arms_in_order = [n for n in order if n in ARMS]
        assert ranked[:3] == arms_in_order or ranked[3:] == arms_in_order  # side by side, in the given order
    for other in effects[1:]:
        assert all(abs(other[n] - effects[0][n]) <= 1e-12 * effects[0][n] for n in bounds)


def _tool(robot: deltatol.Robot, values: dict[str, float], q: np.ndarray) -> np.ndarray:
    """(N, 3) tool points [m] of the as-built robot with ``values`` added to its parameters."""
    built = robot.variant(**{n: robot.parameters[n] + v for n, v in values.items()})
    return np.asarray(built.fk(q), dtype=float).reshape(len(q), 3)


def test_effects_against_brute_force_on_an_asymmetric_case() -> None:
    """Off symmetry: the worst pose from every corner's as-built FK, each parameter's effect as
    the as-built FK of it alone at its worse bound there (first order: to 1e-3), and the rank."""
    robot = deltatol.load("delta_revolute")
    bounds = {"upper_arm_1": (-20e-6, 60e-6), "lower_arm_2": (-40e-6, 40e-6), "base_radius_3": (-10e-6, 30e-6)}
    names = list(bounds)
    q = np.array([[0.1, 0.4, 0.7], [0.6, 0.0, 0.2], [0.3, 0.5, -0.2], [0.9, 0.2, 0.4]])
    found = analyze(robot, _spec(bounds, names), q)
    nominal = np.asarray(robot.fk(q), dtype=float).reshape(len(q), 3)
    corners = itertools.product(*(bounds[n] for n in names))
    worst = np.max(
        [np.linalg.norm(_tool(robot, dict(zip(names, c, strict=True)), q) - nominal, axis=1) for c in corners], axis=0
    )
    pose = int(np.argmax(worst))
    assert found.contributions.pose == pose
    reference = np.array(
        [np.linalg.norm(_tool(robot, {n: max(bounds[n], key=abs)}, q[pose : pose + 1]) - nominal[pose]) for n in names]
    )
    assert np.allclose(found.contributions.effect, reference, rtol=1e-3)
    assert list(found.contributions.rank) == list(1 + np.argsort(np.argsort(-reference)))
