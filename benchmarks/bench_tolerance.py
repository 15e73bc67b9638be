"""Speed of the two tolerance studies against per-variant Pinocchio solves (run by hand).

    python benchmarks/bench_tolerance.py

1. Delta study: 29,791 poses x 10 tolerance levels x all 64 corners of the six arm lengths,
   each level one run of the general engine (every corner solved exactly on the rod-platform
   solver). Baseline: the Pinocchio closed-loop solver on every (variant, pose) of a subset,
   against this method on the same subset.
2. Serial survey: the 720,072 rows of one arm, from one parameter Jacobian per survey point.
   Baseline: one Pinocchio forward kinematics call per row (placement changed in place).
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

import deltatol
from deltatol.analysis.corners import zonotope as worst_case
from deltatol.kinematics.parameter_jacobian import ParameterJacobian
from deltatol.studies import delta_tolerance as dt
from deltatol.studies import serial_links as sl


def bench_delta(subset_poses: int = 40) -> None:
    robot = deltatol.load("delta_revolute")
    q = dt.motor_grid(robot)
    start = time.perf_counter()
    study = dt.worst_over_workspace(robot, q)
    full = time.perf_counter() - start
    cases = len(q) * len(study.levels) * 64
    print(
        f"Delta study: {len(q)} poses x {len(study.levels)} levels x 64 corners = {cases:,} cases "
        f"in {full:.2f} s ({full / cases * 1e9:.1f} ns per case)"
    )

    sub = q[:: len(q) // subset_poses][:subset_poses]
    corners = worst_case.all_corners(6) * 100e-6
    variants = [
        robot.variant(**{n: robot.parameters[n] + d for n, d in zip(dt.ARM_LENGTHS, c, strict=True)}) for c in corners
    ]
    start = time.perf_counter()
    worst_pin = np.zeros(len(sub))
    nominal = robot.fk(sub)
    for v in variants:
        worst_pin = np.maximum(worst_pin, np.linalg.norm(v.fk(sub) - nominal, axis=1))
    t_pin = time.perf_counter() - start
    start = time.perf_counter()
    ours = dt.worst_over_workspace(robot, sub, tolerances=[100e-6]).levels[0]
    t_ours = time.perf_counter() - start
    per_pin = t_pin / (len(sub) * 64)
    per_ours = t_ours / (len(sub) * 64)
    per_full = full / cases
    print(
        f"  subset {len(sub)} poses x 64 corners at 100 um: Pinocchio {per_pin * 1e6:.1f} us per (pose, variant), "
        f"this method {per_ours * 1e6:.2f} us -> {per_pin / per_ours:.0f}x; "
        f"full-run cost {per_full * 1e9:.1f} ns -> {per_pin / per_full:.0f}x"
    )
    print(f"  agreement on the subset: {np.abs(worst_pin - ours.error).max():.2e} m")


def bench_serial(name: str, baseline_rows: int = 20000) -> None:
    robot = deltatol.load(name)
    spec = sl.PRESETS[name].spec(robot)
    q = sl.survey_points(robot)
    start = time.perf_counter()
    result = sl.sweep(robot, q, spec)
    setup = time.perf_counter() - start
    start = time.perf_counter()
    positions = result.positions()
    norms = result.deviation_norms()
    rows = time.perf_counter() - start
    # baseline: one Pinocchio FK per row, the row's length change applied to the joint placement in place
    model = robot.model.copy()
    data = model.createData()
    pj = ParameterJacobian(robot, sl.LINKS)
    tool = robot.solver.tool_frame
    dev = result.deviations()
    rng = np.random.default_rng(0)
    picks = rng.integers(0, result.n_rows, baseline_rows)
    start = time.perf_counter()
    out = np.zeros((baseline_rows, 3))
    for i, r in enumerate(picks):
        j, rem = divmod(int(r), 6 * result.samples)
        k, s = divmod(rem, result.samples)
        rates = pj.rates[k]
        saved = []
        for index, (dt_rate, _) in rates.joints.items():
            saved.append((index, model.jointPlacements[index].copy()))
            m = model.jointPlacements[index]
            m.translation = m.translation + dt_rate * dev[j, k, s]
            model.jointPlacements[index] = m
        frame_saved = None
        if tool in rates.frames:
            frame_saved = model.frames[tool].placement.copy()
            f = model.frames[tool]
            f.placement = pin.SE3(f.placement.rotation, f.placement.translation + rates.frames[tool][0] * dev[j, k, s])
            model.frames[tool] = f
        pin.framesForwardKinematics(model, data, q[j])
        out[i] = data.oMf[tool].translation
        for index, m in saved:
            model.jointPlacements[index] = m
        if frame_saved is not None:
            f = model.frames[tool]
            f.placement = frame_saved
            model.frames[tool] = f
    per_row_pin = (time.perf_counter() - start) / baseline_rows
    flat = positions.reshape(-1, 3)[picks]
    print(
        f"{name}: {result.n_rows:,} rows in {rows * 1e3:.1f} ms (+ {setup * 1e3:.0f} ms one-time parameter "
        f"Jacobians); one Pinocchio FK per row: {per_row_pin * 1e6:.2f} us -> "
        f"{per_row_pin * result.n_rows:.2f} s for all rows; ratio {per_row_pin * result.n_rows / rows:.0f}x "
        f"(rows only), {per_row_pin * result.n_rows / (rows + setup):.0f}x (with setup); "
        f"agreement {np.abs(out - flat).max():.1e} m; max deviation {norms.max() * 1e3:.4f} mm"
    )


if __name__ == "__main__":
    bench_delta()
    for arm in ("abb_irb2600", "kuka_kr6"):
        bench_serial(arm)
