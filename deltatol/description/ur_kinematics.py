"""Universal Robots calibration files: the ``kinematics`` yaml that ``ur_calibration`` writes (the
ROS 2 ur_description's ``config/<ur_type>/default_kinematics.yaml`` format), read and written.

Each entry is the origin of one joint of ur_description's ``ur_macro.xacro`` (``x y z`` [m],
``roll pitch yaw`` [rad]); the joint names may carry a ``tf_prefix`` (``left_shoulder_pan_joint``).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from deltatol.description.as_built import JointOrigin
from deltatol.errors import InvalidParameterError

if TYPE_CHECKING:
    from deltatol.description.models import Description

#: yaml entry -> the joint of ur_macro.xacro whose origin it is
UR_JOINTS = {
    "shoulder": "shoulder_pan_joint",
    "upper_arm": "shoulder_lift_joint",
    "forearm": "elbow_joint",
    "wrist_1": "wrist_1_joint",
    "wrist_2": "wrist_2_joint",
    "wrist_3": "wrist_3_joint",
}
_KEYS = ("x", "y", "z", "roll", "pitch", "yaw")
#: a calibration file is a few hundred bytes; anything near this is not one
MAX_YAML_BYTES = 2**20
#: [m or rad] no UR joint origin is this far (a unit slip, mm written as m)
_LARGEST = 100.0


def ur_prefix(joints: Iterable[str]) -> str | None:
    """The ``tf_prefix`` of the six UR joints among ``joints`` (``""`` for none), or None when
    they are not all there with one prefix. InvalidParameterError for two arms (two prefixes)."""
    names = set(joints)
    stem = UR_JOINTS["shoulder"]
    prefixes = [n[: -len(stem)] for n in names if n.endswith(stem)]
    full = [p for p in prefixes if all(p + j in names for j in UR_JOINTS.values())]
    if len(full) > 1:
        raise InvalidParameterError(
            "--as-built", ", ".join(sorted(full)), "more than one Universal Robots arm (tf_prefix); which is meant?"
        )
    return full[0] if full else None


def missing_ur_joints(joints: Iterable[str]) -> list[str]:
    """The UR joints a robot lacks (with the prefix of its shoulder_pan_joint, if any)."""
    names = set(joints)
    stem = UR_JOINTS["shoulder"]
    prefixes = [n[: -len(stem)] for n in names if n.endswith(stem)] or [""]
    return [prefixes[0] + j for j in UR_JOINTS.values() if prefixes[0] + j not in names]


def read_kinematics(path: str | Path) -> dict[str, dict[str, object]]:
    """The six entries of a ``ur_calibration`` kinematics yaml (entry -> ``x`` ... ``yaw``, each a
    number [m or rad] or, as everywhere a person writes an as-built value, text with a unit).
    Read with ``yaml.safe_load`` from a regular file of at most ``MAX_YAML_BYTES``;
    InvalidParameterError naming the file and what is wrong."""
    import yaml

    from deltatol.io.user_files import InputFileError, read_text
    from deltatol.units import reason

    where = str(path)
    try:
        text = read_text(path, "--as-built", MAX_YAML_BYTES)
    except InputFileError as exc:
        raise InvalidParameterError("--as-built", where, f"cannot read it ({reason(exc)})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise InvalidParameterError("--as-built", where, f"not valid YAML ({exc})".replace("\n", " ")) from None
    if not isinstance(data, dict) or not isinstance(data.get("kinematics"), dict):
        raise InvalidParameterError(
            "--as-built", where, "a Universal Robots kinematics file has a mapping 'kinematics:' (ur_calibration)"
        )
    entries = data["kinematics"]
    unknown = [str(k) for k in entries if k not in UR_JOINTS and k != "hash"]
    missing = [k for k in UR_JOINTS if k not in entries]
    if unknown or missing:
        raise InvalidParameterError(
            "--as-built",
            where,
            "kinematics: "
            + "; ".join(
                ([f"unknown entries {', '.join(unknown)}"] if unknown else [])
                + ([f"missing entries {', '.join(missing)}"] if missing else [])
            )
            + f" (entries: {', '.join(UR_JOINTS)}, hash)",
        )
    out: dict[str, dict[str, object]] = {}
    for entry in UR_JOINTS:
        values = entries[entry]
        if not isinstance(values, dict) or sorted(map(str, values)) != sorted(_KEYS):
            raise InvalidParameterError(
                "--as-built", f"{where}: kinematics.{entry}", f"a mapping of exactly {', '.join(_KEYS)}"
            )
        out[entry] = {str(k): _value(v, f"{where}: kinematics.{entry}.{k}") for k, v in values.items()}
    return out


def _value(value: object, where: str) -> object:
    """A yaml value checked: a number [m or rad], or text with a unit. YAML 1.1 reads ``3e-05``
    (no decimal point) as text: a plain number written so is a number."""
    from deltatol.units import parse_number

    if isinstance(value, str):
        try:
            value = parse_number(value, where)
        except InvalidParameterError:
            return value  # a value with a unit, read by the as-built rule
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidParameterError(where, value, "a number [m or rad] or a value with a unit")
    if not math.isfinite(value) or abs(value) > _LARGEST:
        raise InvalidParameterError(where, value, f"a finite number of at most {_LARGEST:g} [m or rad]")
    return float(value)


def _yaml_float(value: float) -> str:
    """``value`` in full precision as a YAML 1.1 float: ``1e-05`` (no point) would be read as text
    by PyYAML, and so by xacro's ``load_yaml``; ``1.0e-05`` is a float everywhere."""
    text = repr(float(value))
    mantissa, e, exponent = text.partition("e")
    return f"{mantissa}.0e{exponent}" if e and "." not in mantissa else text


def kinematics_text(origins: Mapping[str, JointOrigin], prefix: str = "") -> str:
    """A ``ur_calibration`` kinematics yaml of the six UR joints' ``origins`` (joint name with
    ``prefix`` -> origin), every number in full precision (``repr``). Its ``hash`` is deltatol's
    (of the numbers), not the controller's: the ROS driver warns that it does not match."""
    lines = ["kinematics:"]
    numbers: list[str] = []
    for entry, joint in UR_JOINTS.items():
        origin = origins[prefix + joint]
        values = dict(zip(_KEYS, (*origin.xyz, *origin.rpy), strict=True))
        numbers += [_yaml_float(v) for v in values.values()]
        lines.append(f"  {entry}:")
        lines += [f"    {k}: {_yaml_float(v)}" for k, v in values.items()]
    digest = hashlib.sha256(" ".join(numbers).encode()).hexdigest()[:32]
    lines.append(f"  hash: calib_deltatol_{digest}")
    return "\n".join(lines) + "\n"


def read_as_built_yaml(path: str | Path, description: Description, overrides: Mapping[str, float]) -> dict[str, float]:
    """The parameter values [m or rad] of ``description`` (nominal: with ``overrides``) that a
    ``ur_calibration`` kinematics yaml gives, those differing from the nominal. Numbers are SI and
    absolute, as ROS writes them; text follows the as-built rule (``+40um`` a deviation,
    ``0.1626m`` absolute). InvalidParameterError naming the UR joints the robot lacks."""
    from deltatol.description.as_built import as_built_value, joint_origins, origins_to_parameters

    where = str(path)
    entries = read_kinematics(path)
    nominal = joint_origins(description.urdf(dict(overrides)))
    prefix = ur_prefix(nominal)
    if prefix is None:
        raise InvalidParameterError(
            "--as-built",
            where,
            f"a Universal Robots kinematics file (the origins of {', '.join(UR_JOINTS.values())}), and "
            f"{description.name} lacks the joints {', '.join(missing_ur_joints(nominal))}",
        )
    targets: dict[str, JointOrigin] = {}
    for entry, joint in UR_JOINTS.items():
        here = nominal[prefix + joint]
        got = [
            as_built_value(
                entries[entry][key], "offset" if i < 3 else "angle", old, f"{where}: kinematics.{entry}.{key}", key
            )
            for i, (key, old) in enumerate(zip(_KEYS, (*here.xyz, *here.rpy), strict=True))
        ]
        targets[prefix + joint] = JointOrigin((got[0], got[1], got[2]), (got[3], got[4], got[5]))
    return origins_to_parameters(description, overrides, targets, where)
