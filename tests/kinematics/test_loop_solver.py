"""LoopSolver.assemble_near: an as-built variant at a pose from the nominal model's assembly there."""

from __future__ import annotations

import numpy as np

import deltatol
from deltatol.tolerance import workspace


def test_variant_from_the_nominal_assembly_is_the_continued_one() -> None:
    nominal = deltatol.load("delta_revolute")
    variant = nominal.variant(**{n: nominal.parameters[n] * 1.001 for n in ("upper_arm_1", "lower_arm_2a")})
    q = workspace.joint_grid(nominal, counts=5).q
    q = q[np.random.default_rng(0).permutation(len(q))][:40]  # random order: no help from the last pose
    start = nominal.solve_fk(q)
    q, configs = q[start.ok], start.configuration[start.ok]
    reference = variant.solve_fk(q)  # continuation from home or the last pose (an independent path)
    assert reference.ok.all() and len(q) >= 30
    solver = variant.solver
    for qa, config, point in zip(q, configs, reference.value, strict=True):
        config = config.copy()
        config[solver.actuated_idx] = qa  # the nominal's continuation rounds them (1 ulp)
        full, report = solver.assemble_near(config)
        assert report.ok, report.reason
        assert np.array_equal(full[solver.actuated_idx], qa)
        assert np.linalg.norm(solver.closure(full)[0]) < 1e-12
        assert np.allclose(solver.tool(full), point, atol=1e-12, rtol=0)
        assert np.linalg.norm(point - nominal.solver.tool(config)) > 1e-5  # the variant's point, not the start's


def test_a_far_start_is_refused() -> None:
    robot = deltatol.load("delta_revolute")
    q = np.radians([[10.0, 20.0, 30.0], [60.0, -10.0, 5.0]])
    configs = robot.configurations(q)
    far = configs[1].copy()
    far[robot.solver.actuated_idx] = q[0]  # the passive joints of another pose
    full, report = robot.solver.assemble_near(far)
    moved = np.max(np.abs(full[robot.solver.passive_idx] - far[robot.solver.passive_idx]))
    assert not report.ok and moved > 0.05 and "moved a passive joint" in report.reason
    near, ok = robot.solver.assemble_near(configs[0])
    assert ok.ok and np.allclose(near, configs[0], atol=1e-12, rtol=0)  # an assembled start stays


def test_solve_fk_near_the_nominal_assembly_equals_the_continuation() -> None:
    """``Robot.solve_fk(q, near=...)``: the same points and flags as the usual continuation,
    from the nominal's configurations, and from wrong ones (shuffled: refused, solved the usual
    way); NaN rows of ``near`` fall back too."""
    nominal = deltatol.load("delta_revolute")
    variant = nominal.variant(**{n: nominal.parameters[n] * 1.002 for n in ("upper_arm_2", "lower_arm_1b")})
    q = workspace.joint_grid(nominal, counts=5).q
    q = q[np.random.default_rng(1).permutation(len(q))][:40]
    start = nominal.solve_fk(q)
    reference = variant.solve_fk(q)
    near = start.configuration.copy()
    near[::7] = np.nan
    for guess in (near, start.configuration[::-1]):
        found = variant.solve_fk(q, near=guess)
        assert np.array_equal(found.ok, reference.ok)
        assert np.allclose(found.value[found.ok], reference.value[reference.ok], atol=1e-12, rtol=0)


def test_stacked_closure_jacobian_is_the_per_closure_one() -> None:
    """One getConstraintsJacobian call over every closure (the fast path, taken for both
    bundled Deltas) gives the residuals and Jacobian of one call per closure, bit for bit, at
    random unassembled configurations (not only where the loops close)."""
    rng = np.random.default_rng(6)
    for name in ("delta_revolute", "delta_prismatic"):
        solver = deltatol.load(name).solver
        assert solver._stacked is not None
        for _ in range(5):
            q = rng.uniform(-1.0, 1.0, solver.model.nq)
            solver._closure_cache = (b"", None)
            fast = solver.closure(q)
            stacked, solver._stacked = solver._stacked, None
            try:
                solver._closure_cache = (b"", None)
                plain = solver.closure(q)
            finally:
                solver._stacked = stacked
            assert np.abs(plain[0]).max() > 1e-3  # open loops: residuals that can differ
            assert np.array_equal(fast[0], plain[0]) and np.array_equal(fast[1], plain[1])
