"""Tolerance files: the TOML a person writes, read whole and bounded, each entry checked and named
in its error (:class:`~deltatol.errors.ToleranceFileError`).

One format for every command: ``[defaults]`` (``distribution``, ``sigma``, ``cost``), ``[tolerances]``
(the bounds an analysis takes) and ``[free]`` (the ranges an allocation may choose from). A command
reads the tables it needs, requires its own, and accepts the others, so one file can serve
``analyze --tol-file`` and ``allocate --free-file``."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from deltatol.errors import DeltatolError, InvalidParameterError, ToleranceFileError
from deltatol.io.user_files import MAX_TEXT_BYTES, InputFileError, read_text
from deltatol.tolerance.items import Entry, Value, check_distribution, split_distribution
from deltatol.units import is_number, reason

#: the tables of a tolerance file, and the keys of its [defaults]
TABLES = ("defaults", "tolerances", "free")
DEFAULT_KEYS = ("distribution", "sigma", "cost")
_ENTRY_KEYS = ("bound", "lower", "upper", "distribution", "sigma")
_DEFAULTS_EXAMPLE = '[defaults] distribution = "uniform"'
_FILE_EXAMPLE = (
    '[tolerances]\n"upper_arm_?" = "30um"\n"lower_arm_1a" = { lower = "-20um", upper = "40um", '
    'distribution = "truncnormal", sigma = "10um" }'
)


def file_entries(file: Path) -> list[Entry]:
    """The entries of the tolerance file ``file`` (``ToleranceSpec.from_toml``), each checked."""
    doc = read_toml(file)
    for key in doc:
        if key not in TABLES:
            raise ToleranceFileError(
                file, f"[{key}]", f"unknown table or key; valid ones are {', '.join(f'[{k}]' for k in TABLES)}"
            )
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise ToleranceFileError(file, "defaults", f"must be a table, e.g. {_DEFAULTS_EXAMPLE}")
    for key in defaults:
        if key not in DEFAULT_KEYS:
            raise ToleranceFileError(
                file, f"[defaults] {key!r}", f"unknown key; valid keys are {', '.join(DEFAULT_KEYS)}"
            )
    distribution = defaults.get("distribution", "uniform")
    try:
        check_distribution(distribution, "distribution")
        sigma = defaults.get("sigma")
        if sigma is not None:
            _check_value_type(sigma, "sigma")
    except DeltatolError as exc:
        raise ToleranceFileError(file, "[defaults]", str(exc), exc) from None
    table = doc.get("tolerances")
    if table is None:
        raise ToleranceFileError(file, "", f"no [tolerances] table; write e.g.\n{_FILE_EXAMPLE}")
    if not isinstance(table, dict) or not table:
        raise ToleranceFileError(
            file, "[tolerances]", f"must be a table with at least one entry, e.g.\n{_FILE_EXAMPLE}"
        )
    entries = []
    for key, value in table.items():
        label = f"[tolerances] {json.dumps(key)}"
        try:
            entries.append(_toml_entry(key, value, label, distribution, sigma))
        except DeltatolError as exc:
            raise ToleranceFileError(file, label, str(exc), exc) from None
    return entries


def _check_value_type(value: object, label: str) -> None:
    if isinstance(value, bool) or not (isinstance(value, str) or is_number(value)):
        raise InvalidParameterError(
            label,
            value,
            'write a quantity as a string with a unit ("30um", "0.01deg"), not a number in SI: only 0 may be bare',
        )


def read_toml(file: Path, what: str = "tolerance file") -> dict[str, object]:
    """The TOML document of the file a person gave, read through ``user_files.read_text`` (a regular
    file of at most ``MAX_TEXT_BYTES``: a FIFO, a device or a huge file is refused before reading)."""
    try:
        text = read_text(file, what, MAX_TEXT_BYTES)
    except InputFileError as exc:
        why = reason(exc)
        if "text" in why:  # read_text's refusals of the content (NUL bytes, not UTF-8), not of the file
            raise ToleranceFileError(
                file, "", f"not a text file ({why}); a {what} is TOML, e.g.\n{_FILE_EXAMPLE}"
            ) from None
        raise ToleranceFileError(file, "", f"cannot read the {what}: {why}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        twice = " (a key given twice?)" if "overwrite" in str(exc) else ""
        raise ToleranceFileError(
            file, "", f"not valid TOML ({exc}){twice}; a tolerance file looks like\n{_FILE_EXAMPLE}"
        ) from None


def _toml_entry(key: str, value: object, label: str, distribution: str, sigma: Value | None) -> Entry:
    """One ``[tolerances]`` entry; its values need units (a person wrote them), each named by its
    field (``bound``, ``lower``, ``upper``, ``sigma``, or ``[defaults] sigma`` when inherited)."""
    inherited = "[defaults] sigma"
    if isinstance(value, str):
        bound, dist, item_sigma = split_distribution(value, label)
        own = item_sigma is not None
        return Entry(
            label, key, bound, dist or distribution, item_sigma if own else sigma,
            ("bound",) * len(bound), "bound" if own else inherited,
        )  # fmt: skip
    if is_number(value):
        return Entry(label, key, (value,), distribution, sigma, ("bound",), inherited)  # type: ignore[arg-type]
    if not isinstance(value, dict):
        raise InvalidParameterError(
            key,
            value,
            'write a string with units ("30um", "-20um:40um", "30um@normal(10um)") or a table '
            '{ lower = "-20um", upper = "40um", distribution = "truncnormal", sigma = "10um" }',
        )
    for field_name in value:
        if field_name not in _ENTRY_KEYS:
            hint = ' (a dotted bare key is a nested table in TOML: quote parameter names, "j2.x")'
            raise InvalidParameterError(
                key,
                field_name,
                f"unknown key {field_name!r}; valid keys are {', '.join(_ENTRY_KEYS)}"
                + (hint if isinstance(value[field_name], (str, dict)) else ""),
            )
    for field_name in ("bound", "lower", "upper", "sigma"):
        if field_name in value:
            _check_value_type(value[field_name], f"{key}: {field_name}")
    dist = value.get("distribution", distribution)
    check_distribution(dist, f"{key}: distribution")
    if "sigma" in value and dist == "uniform":
        raise InvalidParameterError(
            key, value["sigma"], "a uniform distribution takes no sigma (normal, truncnormal do)"
        )
    item_sigma = value.get("sigma", sigma)
    sigma_where = "sigma" if "sigma" in value else inherited
    if "bound" in value:
        if "lower" in value or "upper" in value:
            raise InvalidParameterError(key, value, "give either bound or lower and upper, not both")
        raw = value["bound"]
        if isinstance(raw, str):
            if "@" in raw:
                raise InvalidParameterError(key, raw, "in a table, give the distribution as its own key")
            bound, _, _ = split_distribution(raw, label)
        else:
            bound = (raw,)
        return Entry(label, key, bound, dist, item_sigma, ("bound",) * len(bound), sigma_where)
    if "lower" not in value or "upper" not in value:
        missing = "upper" if "lower" in value else "lower"
        raise InvalidParameterError(key, value, f"no {missing!r}: give lower and upper, or bound")
    return Entry(label, key, (value["lower"], value["upper"]), dist, item_sigma, ("lower", "upper"), sigma_where)
