"""One study: its preset with the options given, run, and written to its folder.

``deltatol study`` runs one study; ``deltatol reproduce`` (:mod:`deltatol.folders.reproduce`)
runs them all. The presets are the studies' own (:mod:`deltatol.studies`); the folders are
written by :mod:`deltatol.folders.studies`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from deltatol._choices import STUDIES
from deltatol.errors import InvalidParameterError
from deltatol.folders import studies as study_files
from deltatol.io.output import FIGURE_DPI
from deltatol.kinematics.robot import load
from deltatol.studies import calibration
from deltatol.studies import delta_tolerance as dt
from deltatol.studies import sensitivity as ss
from deltatol.studies import serial_links as sl

if TYPE_CHECKING:
    from deltatol.studies._progress import Bar

#: the studies that take a robot, and the robots each offers by name
ROBOTS = {"serial-links": tuple(sl.PRESETS), "sensitivity": tuple(ss.PRESETS)}

Result = dt.DeltaToleranceResult | sl.SerialLinksResult | calibration.CalibrationResult | ss.SensitivityResult


@dataclass(frozen=True)
class Where:
    """Where the sensitivity study's design sweeps run (``distributed.cluster``'s choices);
    the default: in this process."""

    workers: int | None = None
    in_process: bool = True
    scheduler: str | None = None


def preset(name: str, robot: str | None = None, **changes: Any) -> Any:
    """The preset of study ``name`` (for ``robot``, where the study takes one) with ``changes``
    (its fields) applied; a robot the study cannot run is an ``InvalidParameterError``."""
    if name not in STUDIES:
        raise InvalidParameterError("study", name, f"one of {', '.join(STUDIES)}")
    if name in ROBOTS:
        if robot is None:
            raise InvalidParameterError("ROBOT", None, f"{name} needs a robot: {' or '.join(ROBOTS[name])}")
        if name == "serial-links" and robot not in sl.PRESETS:
            raise InvalidParameterError("ROBOT", robot, "serial-links needs ROBOT abb_irb2600 or kuka_kr6")
    elif robot is not None:
        raise InvalidParameterError("ROBOT", robot, f"{name} takes no robot")
    if name == "delta-tolerance":
        base: Any = dt.PRESET
    elif name == "calibration":
        base = calibration.PRESET
    elif name == "serial-links":
        base = sl.PRESETS[str(robot)]
    else:
        base = ss.PRESETS.get(str(robot)) or ss.preset_for(load(str(robot)))  # refuses a non-Delta
    return replace(base, **changes)


def run(name: str, chosen: Any, bar: Bar, where: Where = Where()) -> Result:
    """Run study ``name`` with its preset ``chosen``; ``bar`` makes its progress bars."""
    if name == "sensitivity":
        from deltatol.analysis import distributed

        robot = load(chosen.robot)
        seconds = ss.sweep_seconds(robot, chosen)
        with distributed.cluster(robot, None, seconds, where.workers, where.in_process, where.scheduler) as chunks:
            return ss.run(chosen, bar, map_chunks=chunks)
    runs: dict[str, Callable[[Any, Bar], Result]] = {
        "delta-tolerance": dt.run,
        "serial-links": sl.run,
        "calibration": calibration.run,
    }
    return runs[name](chosen, bar)


def write(
    name: str, result: Result, out: str | Path, xlsx: bool = True, progress: bool = False, dpi: int = FIGURE_DPI
) -> Path:
    """Study ``name``'s folder ``out``, written whole; ``xlsx``: serial-links' workbook too; ``dpi``:
    the figures' resolution [dots per inch]."""
    if isinstance(result, dt.DeltaToleranceResult):
        return study_files.write_delta_tolerance(result, out, dpi=dpi)
    if isinstance(result, sl.SerialLinksResult):
        return study_files.write_serial_links(result, out, xlsx=xlsx, progress=progress, dpi=dpi)
    if isinstance(result, ss.SensitivityResult):
        return study_files.write_sensitivity(result, out, dpi=dpi)
    return study_files.write_calibration(result, out, dpi=dpi)


def run_study(
    name: str,
    chosen: Any,
    out: str | Path,
    progress: bool = True,
    xlsx: bool = True,
    where: Where = Where(),
    before_write: Callable[[], None] | None = None,
    dpi: int = FIGURE_DPI,
) -> Result:
    """Run study ``name`` with preset ``chosen`` and write its folder ``out``; ``before_write`` runs
    between the two (``reproduce`` retires its report there); ``dpi``: the figures' [dots per inch];
    returns the result."""
    result = run(name, chosen, study_files.progress_bar(progress), where)
    if before_write is not None:
        before_write()
    write(name, result, out, xlsx=xlsx, progress=progress, dpi=dpi)
    return result


def summary(result: Result, out: str | Path) -> str:
    """The one line ``deltatol study`` prints about ``result``, written to ``out``."""
    if isinstance(result, ss.SensitivityResult):
        hold = result.claims
        combos = [f"{d} z={z * 1e3:g} mm" for d in hold.directions for z in hold.heights if hold.all_hold(d, float(z))]
        return (
            f"sensitivity {result.preset.robot}: {int(result.map.ok.sum())} usable points; every paper claim holds "
            f"for {', '.join(combos) or 'no direction and height'}; files in {out}"
        )
    if isinstance(result, calibration.CalibrationResult):
        return f"calibration: error before {result.before.max() * 1e6:.1f} um; see {out}/calibration.csv"
    if isinstance(result, dt.DeltaToleranceResult):
        table = max(r.difference_mm for r in result.table1)
        return (
            f"delta-tolerance: {len(result.study.q)} poses; max error at "
            f"{result.tolerances_um[-1]:g} um: {result.study.levels[-1].max_error * 1e6:.1f} um; Table 1 "
            f"reproduced within {table:.4f} mm; files in {out}"
        )
    ranking = ", ".join(n for n, *_ in result.ranking)
    paper = ", ".join(result.preset.paper_ranking)
    return (
        f"serial-links {result.preset.robot}: {result.sweep.n_rows} rows; ranking {ranking} (paper: {paper}); "
        f"files in {out}"
    )
