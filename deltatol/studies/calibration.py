"""The calibration experiment: a simulated laser tracker on an as-built revolute Delta.

A preset: the bundled revolute Delta built within +-``tolerance`` on its 12 per-leg lengths
(seeded), tool points measured with Gaussian noise per coordinate at ``counts`` poses of an
11^3 motor grid, the parameters identified (:func:`deltatol.analysis.calibration.identify`), then the
desired points of ``test_poses`` other poses commanded through the identified model's
closed-form IK and their error measured on the true robot. Not in the papers: deltatol's
answer to the Delta paper's compensation when the as-built geometry is unknown. Pure
computation: ``deltatol.folders.studies`` writes the files.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from deltatol.analysis.calibration import identify
from deltatol.kinematics import closed_form
from deltatol.kinematics.robot import Robot, load
from deltatol.studies._progress import Bar, no_bar
from deltatol.studies.delta_tolerance import motor_grid

#: the identified parameters: each leg's hip radius, platform radius, upper arm and rod length
PARAMETERS = tuple(f"{p}_{i}" for p in ("base_radius", "platform_radius", "upper_arm", "lower_arm") for i in (1, 2, 3))


@dataclass(frozen=True)
class CalibrationPreset:
    """The experiment as data.

    Attributes:
        robot: bundled name (or path) of the Delta.
        names: the identified parameters.
        tolerance: the as-built robot's deviations, uniform in +-tolerance [m] (seeded).
        counts: measured poses per identification.
        noise_um: standard deviations of the measurement noise per coordinate [um].
        test_poses: poses whose error after compensation is measured.
        repeats: identifications per (count, noise), on disjoint pose sets where possible.
        seed: the seed of the as-built robot, the poses and the noise.
    """

    robot: str = "delta_revolute"
    names: tuple[str, ...] = PARAMETERS
    tolerance: float = 50e-6
    counts: tuple[int, ...] = (5, 10, 20, 50)
    noise_um: tuple[float, ...] = (0.0, 5.0, 20.0)
    test_poses: int = 500
    repeats: int = 3
    seed: int = 0


PRESET = CalibrationPreset()


@dataclass(frozen=True)
class CalibrationResult:
    """What the experiment found.

    Attributes:
        preset: what was run; robot: the nominal robot.
        true_deviation: (k,) the as-built robot's deviations [m].
        before: (T,) error of the nominal commands on the true robot at the test poses [m].
        max_after: (C, S) mean over the repeats of the largest error after compensation [m],
            per count (``preset.counts``) and noise (``preset.noise_um``).
        mean_after: (C, S) mean over the repeats of the mean error after compensation [m].
        fit_rms: (C, S) mean over the repeats of the identification's RMS residual [m].
        rank: (C, S) rank of the last repeat's identification.
        seconds: wall time [s].
    """

    preset: CalibrationPreset
    robot: Robot
    true_deviation: np.ndarray
    before: np.ndarray
    max_after: np.ndarray
    mean_after: np.ndarray
    fit_rms: np.ndarray
    rank: np.ndarray
    seconds: float


def run(preset: CalibrationPreset = PRESET, bar: Bar = no_bar) -> CalibrationResult:
    """Run the experiment of ``preset``; ``bar(description, total, unit)`` makes progress bars."""
    started = time.perf_counter()
    robot = load(preset.robot)
    names = list(preset.names)
    rng = np.random.default_rng(preset.seed)
    true_dev = rng.uniform(-preset.tolerance, preset.tolerance, len(names))
    true_geom = robot.variant(
        **{n: robot.parameters[n] + d for n, d in zip(names, true_dev, strict=True)}
    ).closed_form()
    # test: desired points of random interior poses; before: nominal commands on the true robot
    grid = motor_grid(robot, 11)
    test_q = grid[rng.choice(len(grid), preset.test_poses, replace=False)]
    desired, _ = closed_form.forward(robot.closed_form(), test_q)
    before = np.linalg.norm(closed_form.forward(true_geom, test_q)[0] - desired, axis=1)
    shape = (len(preset.counts), len(preset.noise_um))
    max_after, mean_after, fit_rms = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    rank = np.zeros(shape, dtype=int)
    pool = grid[rng.permutation(len(grid))]
    with bar("calibration", shape[0] * shape[1] * preset.repeats, "fit") as update:
        for a, m in enumerate(preset.counts):
            for b, sigma in enumerate(preset.noise_um):
                worst, mean, fit = [], [], []
                for r in range(preset.repeats):
                    q_meas = pool[r * m : (r + 1) * m] if (r + 1) * m <= len(pool) else pool[:m]
                    exact, _ = closed_form.forward(true_geom, q_meas)
                    measured = exact + rng.normal(0.0, sigma * 1e-6, exact.shape)
                    ident = identify(robot, q_meas, measured, names)
                    model = robot.variant(**ident.overrides()).closed_form()
                    q_cmd, ok = closed_form.inverse(model, desired)
                    after = np.linalg.norm(closed_form.forward(true_geom, q_cmd)[0] - desired, axis=1)
                    worst.append(float(np.nanmax(after[ok])))
                    mean.append(float(np.nanmean(after[ok])))
                    fit.append(ident.rms_after)
                    update(1)
                max_after[a, b] = float(np.mean(worst))
                mean_after[a, b] = float(np.mean(mean))
                fit_rms[a, b] = float(np.mean(fit))
                rank[a, b] = ident.rank
    return CalibrationResult(
        preset, robot, true_dev, before, max_after, mean_after, fit_rms, rank, time.perf_counter() - started
    )
