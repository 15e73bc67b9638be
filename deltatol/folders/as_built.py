"""An as-built robot's parameter values (``deltatol compensate --as-built``): from a URDF of the
same robot, a Universal Robots kinematics yaml, or a CSV (``parameter,value`` with units, or the
``identified_parameters.csv`` that ``deltatol calibrate`` writes). Typed values follow one rule
(``deltatol.description.as_built.as_built_value``): ``+40um`` / ``-30um`` are deviations from
the nominal, ``0.40004m`` is absolute."""

from __future__ import annotations

from deltatol.errors import InvalidParameterError
from deltatol.kinematics.robot import Robot


def check_built_name(name: str, robot: Robot, option: str, where: str) -> None:
    """Refuse a joint-range (limit) parameter as an as-built value (a file's row or a typed item): a
    limit says where a joint may go, not what was made, and compensation keeps the nominal's."""
    if name in robot.description.limits:
        raise InvalidParameterError(
            option, where, f"{name!r} is a joint-range (limit) parameter, not a manufactured dimension"
        )


#: file name endings read as an as-built URDF, and as a Universal Robots kinematics yaml
URDF_SUFFIXES = (".urdf", ".xml")
YAML_SUFFIXES = (".yaml", ".yml")


def read_as_built(path: str, robot: Robot) -> dict[str, float | str]:
    """As-built parameter values [m or rad] of ``robot`` (the nominal) from ``path``: a URDF of
    the same robot (``.urdf``, ``.xml``), a ``ur_calibration`` kinematics yaml (``.yaml``) or a
    CSV (:func:`read_as_built_csv`)."""
    suffix = path.lower()
    if suffix.endswith(".xacro"):
        raise InvalidParameterError(
            "--as-built",
            path,
            "a xacro is not an as-built robot: give its expansion (a .urdf) or its values (--as-built-set NAME=VALUE)",
        )
    if suffix.endswith(URDF_SUFFIXES):
        from deltatol.description.as_built import read_as_built_urdf

        return dict(read_as_built_urdf(path, robot.description, robot.overrides))
    if suffix.endswith(YAML_SUFFIXES):
        from deltatol.description.ur_kinematics import read_as_built_yaml

        return dict(read_as_built_yaml(path, robot.description, robot.overrides))
    return read_as_built_csv(path, robot)


def read_as_built_csv(path: str, robot: Robot) -> dict[str, float | str]:
    """As-built parameter values [m or rad] from a CSV: ``parameter,value`` (values with units;
    with a sign a deviation from the nominal, without one absolute: ``as_built_value``) or the
    ``identified_parameters.csv`` that ``deltatol calibrate`` writes (``identified_m``: absolute,
    the header gives the unit). Read through ``user_files.read_text``."""
    import csv
    import io

    from deltatol.description.as_built import as_built_value
    from deltatol.io.user_files import MAX_TABLE_BYTES, InputFileError, read_text
    from deltatol.units import parse_number, reason

    try:
        reader = csv.DictReader(io.StringIO(read_text(path, "--as-built", MAX_TABLE_BYTES), newline=""))
        numbered = [(reader.line_num, row) for row in reader]  # row numbers as a spreadsheet shows them
    except InputFileError as exc:
        raise InvalidParameterError("--as-built", path, f"cannot read it as a CSV file ({reason(exc)})") from None
    except csv.Error as exc:
        raise InvalidParameterError("--as-built", path, f"cannot read it as a CSV file ({exc})") from None
    rows = [row for _, row in numbered]
    if not rows or "parameter" not in rows[0] or not ({"value", "identified_m"} & set(rows[0])):
        raise InvalidParameterError(
            "--as-built", path, "a CSV with columns parameter,value (with units) or parameter,identified_m"
        )
    if {"value", "identified_m"} <= set(rows[0]):
        raise InvalidParameterError(
            "--as-built", path, "columns value and identified_m both give the as-built values; keep one of them"
        )
    column = "value" if "value" in rows[0] else "identified_m"
    kinds = {name: robot.description.kind(name) for name in robot.description.defaults}
    nominal = robot.parameters
    values: dict[str, float | str] = {}
    for number, row in numbered:
        where = f"{path} row {number}"
        name = (row.get("parameter") or "").strip()
        cell = row.get(column)
        if None in row or cell is None:
            raise InvalidParameterError("--as-built", where, "the row's cells do not match the header's columns")
        if not name:
            raise InvalidParameterError("--as-built", where, "no parameter name in column 'parameter'")
        if name in values:
            raise InvalidParameterError("--as-built", where, f"parameter {name!r} is listed twice")
        check_built_name(name, robot, "--as-built", where)
        if name not in kinds:
            values[name] = cell.strip()  # refused by the model with its parameters listed
        elif column == "value":
            values[name] = as_built_value(
                cell.strip(), kinds[name], nominal[name], f"--as-built {where}, {name} (column 'value')", name
            )
        else:
            try:
                values[name] = parse_number(cell, where)
            except InvalidParameterError:
                raise InvalidParameterError(
                    "--as-built", where, f"{name}: identified_m = {cell!r} is not a number [m or rad]"
                ) from None
    return values
