"""The rotation worst case is not computed where no toleranced parameter can turn the tool."""

from __future__ import annotations

import numpy as np

import deltatol
from deltatol.analysis.engine import analyze
from deltatol.tolerance.spec import ToleranceSpec

LENGTHS = ["d1", "a1", "a2", "a3", "d4", "d6"]


def test_lengths_give_zero_rotation_with_the_reason_and_the_as_built_fk_agrees() -> None:
    robot = deltatol.load("abb_irb2600")
    q = np.random.default_rng(3).uniform(robot.lower, robot.upper, size=(6, 6))
    found = analyze(robot, ToleranceSpec.parse([f"{n}=50um" for n in LENGTHS], robot.description), q)
    turn = found.worst_rotation
    assert turn is not None and (turn.error == 0).all() and turn.proven.all() and (turn.upper_bound == 0).all()
    assert "0 at every pose" in str(found.method["rotation_zero"])
    # independent: the as-built description's FK at corners of the box turns the tool by rounding only
    nominal = [robot.solver.tool_pose(c).rotation for c in robot.solve_fk(q).configuration]
    for signs in np.random.default_rng(4).choice([-1.0, 1.0], size=(4, len(LENGTHS))):
        built = robot.variant(**{n: robot.parameters[n] + 50e-6 * s for n, s in zip(LENGTHS, signs, strict=True)})
        for r0, c in zip(nominal, built.solve_fk(q).configuration, strict=True):
            r = built.solver.tool_pose(c).rotation
            assert np.abs(r - r0).max() < 1e-12


def test_an_angle_keeps_the_rotation_worst_case() -> None:
    robot = deltatol.load("abb_irb2600")
    q = np.random.default_rng(5).uniform(robot.lower, robot.upper, size=(4, 6))
    found = analyze(robot, ToleranceSpec.parse(["a2=50um", "twist_2=0.01deg"], robot.description), q)
    assert found.method["rotation_zero"] is None
    assert found.worst_rotation is not None and (found.worst_rotation.error > 0).all()
