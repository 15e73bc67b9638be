"""The calibration experiment's folder, and an identification from a measurement file."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from deltatol.errors import InvalidParameterError
from deltatol.folders.studies.common import UM
from deltatol.io.output import FIGURE_DPI, atomic_dir, save_figure, write_csv, write_json, write_text
from deltatol.view import plots

if TYPE_CHECKING:
    from deltatol.analysis.calibration import Identification
    from deltatol.kinematics.robot import Robot
    from deltatol.studies.calibration import CalibrationResult


def write_calibration(result: CalibrationResult, out_dir: str | Path, dpi: int = FIGURE_DPI) -> Path:
    """The calibration experiment's files in ``out_dir`` (its figure at ``dpi`` [dots per inch]),
    written whole; returns the folder."""
    with atomic_dir(out_dir, "calibration_summary.json") as out:
        _calibration_files(result, out, dpi)
    return Path(out_dir)


def _calibration_files(result: CalibrationResult, out: Path, dpi: int) -> None:
    preset = result.preset
    before_um = float(result.before.max() * UM)
    rows = [
        [
            m,
            sigma,
            preset.repeats,
            before_um,
            float(result.max_after[a, b] * UM),
            float(result.mean_after[a, b] * UM),
            int(result.rank[a, b]),
            float(result.fit_rms[a, b] * UM),
        ]
        for a, m in enumerate(preset.counts)
        for b, sigma in enumerate(preset.noise_um)
    ]
    write_csv(
        out / "calibration.csv",
        [
            "measured_poses",
            "noise_um",
            "repeats",
            "max_error_before_um",
            "max_error_after_um",
            "mean_error_after_um",
            "rank",
            "fit_rms_um",
        ],
        rows,
    )
    save_figure(
        plots.calibration(list(preset.counts), list(preset.noise_um), result.max_after * UM, before_um),
        out / "calibration.png",
        dpi,
    )
    write_json(out / "calibration_summary.json", calibration_summary(result))


def calibration_summary(result: CalibrationResult) -> dict[str, object]:
    preset = result.preset
    return {
        "true_deviation_um": dict(zip(preset.names, (result.true_deviation * UM).tolist(), strict=True)),
        "tolerance_um": preset.tolerance * UM,
        "test_poses": preset.test_poses,
        "max_error_before_um": float(result.before.max() * UM),
        "rank": int(result.rank[-1, -1]),
        "noise": "Gaussian, independent per coordinate, standard deviation noise_um",
        "max_error_after_um": "mean over the repeats of the largest error on the test poses",
        "unidentifiable": "each hip radius with the platform radius of its leg (only R_i - r_i enters)",
    }


def calibrate(
    robot: Robot, measurements: str | Path, out_dir: str | Path, names: Sequence[str] | None = None
) -> tuple[Identification, int]:
    """Identify a robot's as-built parameters from a measurement file; write them with uncertainty
    (``identified_parameters.csv``, ``identification.json``) and the calibrated model
    (``calibrated.urdf``; ``calibrated_kinematics.yaml`` for a Universal Robots arm) in
    ``out_dir``. Returns the identification and the number of measured poses."""
    from deltatol.analysis.calibration import default_parameters, identify
    from deltatol.io.measurements import read_measurements
    from deltatol.units import joint_kinds

    q, measured = read_measurements(measurements, robot.actuated, joint_kinds(robot.solver.prismatic))
    chosen = list(names) if names else default_parameters(robot)
    ident = identify(robot, q, measured, chosen)
    write_identification(ident, robot, len(q), out_dir)
    return ident, len(q)


def write_identification(ident: Identification, robot: Robot, poses: int, out_dir: str | Path) -> Path:
    """``identified_parameters.csv``, ``identification.json`` and the calibrated model
    (:func:`calibrated_files`) of an identification, in ``out_dir`` written whole; returns the folder."""
    with atomic_dir(out_dir, "identification.json") as out:
        _identification_files(ident, robot, poses, out)
    return Path(out_dir)


def calibrated_files(ident: Identification, robot: Robot) -> dict[str, str]:
    """The calibrated robot as files another tool loads: ``calibrated.urdf`` (the description
    expanded with the identified values [m or rad]; a closed-loop model's open tree with its
    loop-closure elements) and, for a robot with the six Universal Robots joints,
    ``calibrated_kinematics.yaml`` in ``ur_calibration``'s format. File name -> text."""
    from deltatol.description.as_built import joint_origins
    from deltatol.description.ur_kinematics import kinematics_text, ur_prefix

    values = {**robot.overrides, **{n: float(v) for n, v in zip(ident.names, ident.identified, strict=True)}}
    urdf = robot.description.urdf(values)
    files = {"calibrated.urdf": urdf}
    origins = joint_origins(urdf)
    try:
        prefix = ur_prefix(origins)
    except InvalidParameterError:  # two UR arms: which one a kinematics file is for is not known
        prefix = None
    if prefix is not None:
        files["calibrated_kinematics.yaml"] = kinematics_text(origins, prefix)
    return files


def _identification_files(ident: Identification, robot: Robot, poses: int, out: Path) -> None:
    names = ident.names
    for name, text in calibrated_files(ident, robot).items():
        write_text(out / name, text)
    write_csv(
        out / "identified_parameters.csv",
        ["parameter", "nominal_m", "identified_m", "deviation_um", "std_um", "identifiable"],
        [
            [
                n,
                ident.nominal[i],
                ident.identified[i],
                (ident.identified[i] - ident.nominal[i]) * UM,
                ident.std[i] * UM,
                bool(ident.identifiable[i]),
            ]
            for i, n in enumerate(names)
        ],
    )
    write_json(
        out / "identification.json",
        {
            "robot": robot.name,
            "poses": poses,
            "parameters": names,
            "rank": ident.rank,
            "rms_before_um": ident.rms_before * UM,
            "rms_after_um": ident.rms_after * UM,
            "singular_values": ident.singular_values.tolist(),
            "unobservable_combinations": [
                dict(zip(names, v.round(6).tolist(), strict=True)) for v in ident.null_space.T
            ],
        },
    )
