"""Speed of the sensitivity maps (run by hand).

    python benchmarks/bench_sensitivity.py

One 40 x 40 map of every index per Delta (closed-form fast path), against the same
Jacobians from the Pinocchio closed-loop solver (IK + Jacobian per point) in the same run;
and the Sobol weights alone, against SALib's analyze called once per point.
"""

from __future__ import annotations

import time

import numpy as np
from SALib.analyze import sobol as sobol_analyze
from SALib.sample import sobol as sobol_sample

import deltatol
from deltatol.studies import sensitivity as ss


def main() -> None:
    for name in ("delta_revolute", "delta_prismatic"):
        robot = deltatol.load(name)
        ss.sensitivity_map(robot, n=4)  # imports
        start = time.perf_counter()
        m = ss.sensitivity_map(robot, n=40)
        t_map = time.perf_counter() - start
        sub = np.flatnonzero(m.ok)[::16]
        start = time.perf_counter()
        q_pin = robot.ik(m.points[sub])
        jac_pin = robot.jacobian(q_pin)
        t_pin = (time.perf_counter() - start) / len(sub) * m.ok.sum()
        from deltatol.kinematics import closed_form

        gap = np.abs(jac_pin - closed_form.jacobian(robot.closed_form(), m.q[sub])).max()
        jac = closed_form.jacobian(robot.closed_form(), m.q[m.ok])
        start = time.perf_counter()
        ss.sobol_weights(jac, np.full(3, 1e-4), base_samples=512)
        t_sobol = time.perf_counter() - start
        problem = {"num_vars": 3, "names": ["a", "b", "c"], "bounds": [[-1e-4, 1e-4]] * 3}
        x = sobol_sample.sample(problem, 512, calc_second_order=False, seed=0)
        start = time.perf_counter()
        for j in jac[:40]:
            sobol_analyze.analyze(problem, np.linalg.norm(x @ j.T, axis=1), calc_second_order=False, num_resamples=10)
        t_salib = (time.perf_counter() - start) / 40 * len(jac)
        print(
            f"{name}: 40 x 40 map of all indices {t_map:.2f} s (Pinocchio IK + Jacobian for the same points: "
            f"{t_pin:.1f} s, {t_pin / t_map:.0f}x; Jacobian gap {gap:.1e}); Sobol weights {t_sobol:.2f} s "
            f"(SALib analyze per point: {t_salib:.1f} s, {t_salib / t_sobol:.0f}x)"
        )


if __name__ == "__main__":
    main()
