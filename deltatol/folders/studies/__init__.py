"""The studies' files: each study's result (a frozen dataclass of :mod:`deltatol.studies`) turned
into CSV tables, PNG figures and a JSON summary in a folder, each file written atomically.

This is the I/O edge of the studies (the study modules compute and return results; nothing
here computes beyond unit conversion and the tables' layout), one module per study. Also:
progress bars for the command line, and ``calibrate``, which reads a measurement file,
identifies and writes. Every ``write_*`` takes the figures' ``dpi`` [dots per inch].
"""

from __future__ import annotations

from deltatol.folders.studies.calibration import calibrate, calibration_summary, write_calibration, write_identification
from deltatol.folders.studies.common import STUDY_FORMAT_VERSION, progress_bar
from deltatol.folders.studies.delta_tolerance import (
    COMPENSATION_TABLE_HEADER,
    TABLE1_HEADER,
    compensation_rows,
    delta_tolerance_summary,
    write_delta_tolerance,
)
from deltatol.folders.studies.sensitivity import (
    CLAIMS_HEADER,
    claim_records,
    claim_rows,
    index_units,
    sensitivity_summary,
    write_sensitivity,
)
from deltatol.folders.studies.serial_links import serial_links_summary, write_serial_links

__all__ = [
    "CLAIMS_HEADER",
    "COMPENSATION_TABLE_HEADER",
    "STUDY_FORMAT_VERSION",
    "TABLE1_HEADER",
    "calibrate",
    "calibration_summary",
    "claim_records",
    "claim_rows",
    "compensation_rows",
    "delta_tolerance_summary",
    "index_units",
    "progress_bar",
    "sensitivity_summary",
    "serial_links_summary",
    "write_calibration",
    "write_delta_tolerance",
    "write_identification",
    "write_sensitivity",
    "write_serial_links",
]
