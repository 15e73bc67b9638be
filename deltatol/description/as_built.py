"""As-built robots as descriptions: the one rule for a typed as-built value, and an as-built URDF
(a calibrated or varied URDF of the same robot) mapped onto a description's parameters.

A typed as-built value with an explicit sign is a deviation from the nominal (``+40um``,
``-30um``, ``+0.01deg``); one without a sign is absolute (``0.40004m``, ``400.04mm``), and
``abs:`` makes a signed value absolute (``abs:-0.4251m``, for an offset or an angle below zero).
A number (not text: a program's file, the API, a ROS yaml) is absolute and SI [m or rad].

An as-built URDF must have the nominal's structure (links, joints, their parents, children,
types, axes, limits, mimics, loop closures); only the joint origins may differ. For a
description whose parameters are joint origins they are read as they stand; for a xacro whose
parameters are arguments, the values whose expansion reproduces the as-built origins are found
by Gauss-Newton on finite-difference rates of the origins, from the nominal.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from deltatol.errors import InvalidParameterError, ModelError

if TYPE_CHECKING:
    from deltatol.description.models import Description

#: the prefix that makes a signed typed value absolute (``abs:-0.4251m``)
ABSOLUTE_PREFIX = "abs:"
#: [m] and [rad]: the largest misfit of a joint origin an as-built URDF may keep
FIT_POSITION = 1e-9
FIT_ANGLE = 1e-9
#: axes, limits and mimic factors equal within this (absolute for axes, positions and angles;
#: relative for efforts and velocities)
STRUCTURE_TOLERANCE = 1e-9
_STEP = 1e-6  # [m or rad] the finite-difference step of the origins' rates
_ITERATIONS = 30
_CONVERGED = 1e-14  # [m or rad] rounding: the values are as close as the expansion's numbers allow
_AXES = ("x", "y", "z", "roll", "pitch", "yaw")
_SHOWN = 40  # structural differences named in a refusal


def as_built_value(value: object, kind: str, nominal: float, where: str, name: str) -> float:
    """An as-built value [m or rad] as given: text with a sign is a deviation from ``nominal``
    [m or rad], text without one (or after ``abs:``) is absolute; both carry units
    (``units.typed_quantity``). A number is absolute and SI. ``where`` names the option or the
    file and row in messages."""
    from deltatol.units import is_number, typed_quantity

    if is_number(value) and not isinstance(value, bool):
        return float(value)  # type: ignore[arg-type]
    if not isinstance(value, str):
        raise InvalidParameterError(where, value, "write a value with a unit, e.g. +40um (a deviation) or 0.40004m")
    text = value.strip()
    if text.startswith(ABSOLUTE_PREFIX):
        return typed_quantity(text[len(ABSOLUTE_PREFIX) :].strip(), kind, where, name)
    if text[:1] in ("+", "-"):
        return nominal + typed_quantity(text, kind, where, name)
    return typed_quantity(text, kind, where, name)


@dataclass(frozen=True)
class JointOrigin:
    """A joint's origin: ``xyz`` [m] and ``rpy`` [rad] as the URDF writes them."""

    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]

    def rotation(self) -> np.ndarray:
        """The rotation matrix of ``rpy`` (URDF: fixed axes x, then y, then z)."""
        from scipy.spatial.transform import Rotation

        matrix: np.ndarray = Rotation.from_euler("xyz", self.rpy).as_matrix()
        return matrix


def joint_origins(urdf: str | ET.Element) -> dict[str, JointOrigin]:
    """Each joint's origin (``<joint>`` children of ``<robot>``), in document order."""
    from deltatol.arrays import three_numbers

    root = ET.fromstring(urdf) if isinstance(urdf, str) else urdf
    out: dict[str, JointOrigin] = {}
    for joint in root.findall("joint"):
        origin = joint.find("origin")
        xyz = three_numbers(origin.attrib.get("xyz", "0 0 0") if origin is not None else "0 0 0", "an origin")
        rpy = three_numbers(origin.attrib.get("rpy", "0 0 0") if origin is not None else "0 0 0", "an origin")
        out[joint.attrib.get("name", "")] = JointOrigin(
            (xyz[0], xyz[1], xyz[2]),
            (rpy[0], rpy[1], rpy[2]),
        )
    return out


def structural_differences(nominal: str, built: str) -> list[str]:
    """Every difference between two URDF texts other than their joint origins: links or joints
    missing or extra, another parent, child or type, an axis, a limit or a mimic differing beyond
    ``STRUCTURE_TOLERANCE``, other loop closures. Empty for the same robot."""
    a, b = ET.fromstring(nominal), ET.fromstring(built)
    out: list[str] = []
    links_a = [el.attrib.get("name", "") for el in a.findall("link")]
    links_b = [el.attrib.get("name", "") for el in b.findall("link")]
    out += [f"link {n!r} missing" for n in links_a if n not in links_b]
    out += [f"link {n!r} extra (not in the nominal)" for n in links_b if n not in links_a]
    joints_a = {el.attrib.get("name", ""): el for el in a.findall("joint")}
    joints_b = {el.attrib.get("name", ""): el for el in b.findall("joint")}
    out += [f"joint {n!r} missing" for n in joints_a if n not in joints_b]
    out += [f"joint {n!r} extra (not in the nominal)" for n in joints_b if n not in joints_a]
    for name, ja in joints_a.items():
        if name in joints_b:
            out += [f"joint {name!r}: {d}" for d in _joint_differences(ja, joints_b[name])]
    closures_a, closures_b = _closures(a), _closures(b)
    out += [f"loop closure {c} missing" for c in closures_a if c not in closures_b]
    out += [f"loop closure {c} extra (not in the nominal)" for c in closures_b if c not in closures_a]
    return out


def _closures(root: ET.Element) -> list[str]:
    return [
        " ".join(f"{k}={el.attrib.get(k, '')!r}" for k in ("name", "type", "frame_a", "frame_b"))
        for el in root.iter("loop_closure")
    ]


def _joint_differences(a: ET.Element, b: ET.Element) -> list[str]:
    out: list[str] = []
    if a.attrib.get("type") != b.attrib.get("type"):
        out.append(f"type {b.attrib.get('type')!r}, nominal {a.attrib.get('type')!r}")
    for tag in ("parent", "child"):
        la, lb = _attr(a, tag, "link"), _attr(b, tag, "link")
        if la != lb:
            out.append(f"{tag} {lb!r}, nominal {la!r}")
    axis_a, axis_b = _vector(a, "axis", "xyz", "1 0 0"), _vector(b, "axis", "xyz", "1 0 0")
    if not _close(axis_a, axis_b, STRUCTURE_TOLERANCE):
        out.append(f"axis {_text(axis_b)}, nominal {_text(axis_a)}")
    for key, relative in (("lower", False), ("upper", False), ("effort", True), ("velocity", True)):
        va, vb = _attr(a, "limit", key), _attr(b, "limit", key)
        if not _same_number(va, vb, relative):
            out.append(f"limit {key} {vb!r}, nominal {va!r}")
    if (a.find("mimic") is None) != (b.find("mimic") is None) or _attr(a, "mimic", "joint") != _attr(
        b, "mimic", "joint"
    ):
        out.append(f"mimic {_attr(b, 'mimic', 'joint')!r}, nominal {_attr(a, 'mimic', 'joint')!r}")
    else:
        for key in ("multiplier", "offset"):
            va, vb = _attr(a, "mimic", key), _attr(b, "mimic", key)
            if not _same_number(va, vb, False):
                out.append(f"mimic {key} {vb!r}, nominal {va!r}")
    return out


def _attr(joint: ET.Element, tag: str, key: str) -> str | None:
    el = joint.find(tag)
    return el.attrib.get(key) if el is not None else None


def _vector(joint: ET.Element, tag: str, key: str, default: str) -> np.ndarray:
    text = _attr(joint, tag, key) or default
    try:
        v = np.array([float(t) for t in text.split()])
    except ValueError:
        raise ModelError(f"<{tag} {key}={text!r}> is not three numbers") from None
    norm = float(np.linalg.norm(v)) if v.size == 3 else 0.0
    return v / norm if norm > 0 else v


def _close(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= tol))


def _text(v: np.ndarray) -> str:
    return " ".join(f"{x:.12g}" for x in v)


def _same_number(a: str | None, b: str | None, relative: bool) -> bool:
    if a is None or b is None:
        return a == b
    try:
        fa, fb = float(a), float(b)
    except ValueError:
        return a.strip() == b.strip()
    scale = max(abs(fa), abs(fb), 1.0) if relative else 1.0
    return abs(fa - fb) <= STRUCTURE_TOLERANCE * scale


def read_as_built_urdf(path: str | Path, description: Description, overrides: Mapping[str, float]) -> dict[str, float]:
    """The parameter values [m or rad] of the as-built URDF at ``path`` of the robot
    ``description`` with ``overrides`` (the nominal): every parameter whose value differs.

    Raises InvalidParameterError naming every structural difference, or the joints whose origins
    no parameter values reproduce to ``FIT_POSITION`` / ``FIT_ANGLE``.
    """
    from deltatol.description.urdf_checks import read_description

    where = str(path)
    text = read_description(path, "--as-built URDF")
    nominal = description.urdf(dict(overrides))
    try:
        differences = structural_differences(nominal, text)
        built = joint_origins(text)
    except ET.ParseError as exc:
        raise InvalidParameterError("--as-built", where, f"not valid XML ({exc})") from None
    except ModelError as exc:
        raise InvalidParameterError("--as-built", where, str(exc)) from None
    if differences:
        shown = differences[:_SHOWN]  # a different robot altogether differs in hundreds of places
        more = f"; and {len(differences) - _SHOWN} more differences" if len(differences) > _SHOWN else ""
        raise InvalidParameterError(
            "--as-built",
            where,
            f"not the same robot as {description.name} (only joint origins may differ): " + "; ".join(shown) + more,
        )
    return origins_to_parameters(description, overrides, built, where)


def origins_to_parameters(
    description: Description, overrides: Mapping[str, float], targets: Mapping[str, JointOrigin], where: str
) -> dict[str, float]:
    """The parameter values [m or rad] (those differing from the nominal, ``description`` with
    ``overrides``) whose URDF has the joint origins ``targets`` (joint name -> origin); read
    directly where the targets' origins are parameters (``<joint>.x`` ...), else fitted on the
    description's arguments. InvalidParameterError naming the joints that do not fit."""
    values = description.values(dict(overrides))
    keys = [
        (f"{joint}.{axis}", value)
        for joint, o in targets.items()
        for axis, value in zip(_AXES, (*o.xyz, *o.rpy), strict=True)
    ]
    if all(key in values for key, _ in keys):  # the origins are parameters: read as they stand
        return {key: value for key, value in keys if value != values[key]}
    if description.origins:
        missing = [key for key, _ in keys if key not in values]
        raise InvalidParameterError("--as-built", where, f"{description.name} has no parameters {', '.join(missing)}")
    return _fit(description, values, targets, where)


def _misfit(urdf: str, targets: Mapping[str, JointOrigin]) -> np.ndarray:
    """(J, 6): each target joint's position error [m] and rotation error (rotation vector) [rad]."""
    from scipy.spatial.transform import Rotation

    now = joint_origins(urdf)
    rows = []
    for joint, target in targets.items():
        here = now[joint]
        turn = Rotation.from_matrix(here.rotation().T @ target.rotation()).as_rotvec()
        rows.append([*(np.subtract(target.xyz, here.xyz)), *turn])
    return np.array(rows, dtype=float).reshape(len(targets), 6)


def _fit(
    description: Description, start: dict[str, float], targets: Mapping[str, JointOrigin], where: str
) -> dict[str, float]:
    """Gauss-Newton from the nominal ``start`` (every parameter's value, given explicitly so that a
    follower does not move with its leader) on the geometry parameters."""
    missing = [j for j in targets if j not in joint_origins(description.urdf(start))]
    if missing:
        raise InvalidParameterError("--as-built", where, f"{description.name} has no joints {', '.join(missing)}")
    names = [n for n in description.defaults if description.role(n) == "geometry"]
    current = dict(start)

    def misfit(values: dict[str, float]) -> np.ndarray | None:
        try:
            return _misfit(description.urdf(values), targets)
        except (InvalidParameterError, ModelError):  # a value the description refuses: no step there
            return None

    residual = misfit(current)
    if residual is None:
        raise InvalidParameterError("--as-built", where, f"the nominal {description.name} cannot be expanded")
    rates: np.ndarray | None = None
    for _ in range(_ITERATIONS):
        size = float(np.abs(residual).max())
        if size <= _CONVERGED:
            break
        fresh = rates is None
        if rates is None:  # the rates are kept while the steps converge fast (origins nearly linear)
            rates = np.zeros((residual.size, len(names)))
            for i, name in enumerate(names):
                moved = misfit({**current, name: current[name] + _STEP})
                if moved is not None:
                    rates[:, i] = (residual - moved).ravel() / _STEP  # d(origin)/d(parameter)
        step = np.linalg.lstsq(rates, residual.ravel(), rcond=1e-10)[0]
        trial = {**current, **{n: current[n] + float(s) for n, s in zip(names, step, strict=True)}}
        after = misfit(trial)
        if after is not None and np.abs(after).max() < size:
            current, residual = trial, after
            if np.abs(after).max() > 0.1 * size:
                rates = None  # slow: new rates where the values are now
        elif fresh:
            break  # no progress even with fresh rates: what is left is no parameter's
        else:
            rates = None
    if not _fits(residual):
        bad = [
            f"{joint} ({np.linalg.norm(r[:3]) * 1e9:.3g} nm, {np.linalg.norm(r[3:]) * 1e9:.3g} nrad)"
            for joint, r in zip(targets, residual, strict=True)
            if np.linalg.norm(r[:3]) > FIT_POSITION or np.linalg.norm(r[3:]) > FIT_ANGLE
        ]
        raise InvalidParameterError(
            "--as-built",
            where,
            f"no values of {description.name}'s parameters give these joint origins (left over beyond "
            f"{FIT_POSITION * 1e9:g} nm / {FIT_ANGLE * 1e9:g} nrad): " + ", ".join(bad),
        )
    # a step's rounding (1e-30 on an argument no origin moved with) is no deviation: the nominal's
    # value where dropping it still fits
    clean = {n: (start[n] if abs(v - start[n]) <= _CONVERGED else v) for n, v in current.items()}
    cleaned = misfit(clean)
    if cleaned is not None and _fits(cleaned):
        current = clean
    return {n: v for n, v in current.items() if v != start[n]}


def _fits(residual: np.ndarray) -> bool:
    return bool(
        np.all(np.linalg.norm(residual[:, :3], axis=1) <= FIT_POSITION)
        and np.all(np.linalg.norm(residual[:, 3:], axis=1) <= FIT_ANGLE)
    )
