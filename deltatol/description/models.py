"""Robot descriptions: bundled models, xacro arguments and their expansion into URDF."""

from __future__ import annotations

import functools
import math
import os
import threading
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import xacro

# robots_dir and bundled_robots live in a module without xacro (the CLI help lists the names)
from deltatol import _arguments
from deltatol.arrays import three_numbers
from deltatol.description.bundled import bundled_robots as bundled_robots
from deltatol.description.bundled import robots_dir as robots_dir
from deltatol.description.packages import find_package, search_paths
from deltatol.description.urdf_checks import read_description
from deltatol.errors import DeltatolError, InvalidParameterError, ModelError, UnknownParameterError, UnknownRobotError

PARAMETER_KINDS = ("length", "offset", "angle")
#: what a parameter is: ``geometry`` (a dimension of a part: it can be toleranced) or ``limit``
#: (a joint range, e.g. a Delta's ``motor_lower``: a setting, not a manufactured dimension)
PARAMETER_ROLES = ("geometry", "limit")
#: the namespace URIs xacro files declare (ROS-Industrial uses all three)
XACRO_NAMESPACES = ("http://www.ros.org/wiki/xacro", "http://ros.org/wiki/xacro", "http://wiki.ros.org/xacro")
_ARG_REF = "$(arg "
#: ``$(find deltatol)`` in any xacro is the installed package's robots folder (``robots_dir()``),
#: so a user's description can include ``$(find deltatol)/common/delta_legs.xacro``
BUNDLED_PACKAGE = "deltatol"
_XACRO_LOCK = threading.Lock()  # xacro keeps its state in module globals


def resolve(name_or_path: str | os.PathLike[str]) -> Path:
    """Path of a bundled model by name, or of a user's ``.urdf`` / ``.xacro`` file."""
    text = os.fspath(name_or_path)
    if text in bundled_robots():
        return robots_dir() / text / f"{text}.urdf.xacro"
    path = Path(text).expanduser()
    # a FIFO or a device named like a description is found here, and refused with what it is
    # when read (``user_files.read_bytes``)
    if path.suffix in (".urdf", ".xacro") and path.exists() and not path.is_dir():
        real = path.resolve()
        if real.suffix not in (".urdf", ".xacro") and not real.is_file():  # a link to /dev/null: name the link too
            from deltatol.io.user_files import read_bytes

            read_bytes(real, f"robot description {text} (a link to {real})")
        return real
    raise UnknownRobotError(text, bundled_robots())


@dataclass(frozen=True)
class Description:
    """A robot description file and the numeric parameters it takes.

    Attributes:
        path: the ``.urdf`` or ``.urdf.xacro`` file.
        defaults: parameter name -> nominal value [m or rad], in declaration order.
        derived: parameter name -> the parameter its default follows (``$(arg other)``).
        kinds: parameter name -> ``length`` (a positive length [m]), ``offset`` (a signed
            position [m]) or ``angle`` [rad]. A xacro declares non-length arguments with a
            top-level ``<deltatol_parameter name="..." kind="angle"/>``; a plain URDF's
            parameters are its joint origins, ``<joint>.x|y|z`` (offset) and
            ``<joint>.roll|pitch|yaw`` (angle), and so are those of a xacro without numeric
            arguments (after expansion).
        roles: parameter name -> ``limit`` for the parameters that set joint ranges rather
            than geometry (``<deltatol_parameter name="motor_lower" kind="angle" role="limit"/>``);
            every other parameter is ``geometry``. Tolerance specifications refuse limits.
        package_paths: folders searched for ROS packages (``$(find pkg)``), besides
            ROS_PACKAGE_PATH and AMENT_PREFIX_PATH.
        origins: True when the parameters are joint origins (edited in the URDF text),
            False when they are xacro arguments (given to the expansion).
        trusted: expand with xacro's own evaluator and unrestricted reads (``--trust``);
            by default the expansion is restricted (``deltatol.description.xacro_sandbox``).
    """

    path: Path
    defaults: dict[str, float]
    derived: dict[str, str]
    kinds: dict[str, str] = field(default_factory=dict)
    package_paths: tuple[Path, ...] = ()
    origins: bool = False
    roles: dict[str, str] = field(default_factory=dict)
    trusted: bool = False

    def kind(self, name: str) -> str:
        return self.kinds.get(name, "length")

    def role(self, name: str) -> str:
        """``geometry`` or ``limit`` (a joint range parameter, not a manufactured dimension)."""
        return self.roles.get(name, "geometry")

    @property
    def limits(self) -> list[str]:
        """The parameters that set joint ranges (role ``limit``), in declaration order."""
        return [k for k in self.defaults if self.role(k) == "limit"]

    def followers(self, name: str, direct: bool = False) -> list[str]:
        """The parameters whose default follows ``name``, directly or through others (only
        directly with ``direct=True``), in declaration order (``upper_arm`` -> ``upper_arm_1,
        upper_arm_2, upper_arm_3``)."""
        if direct:
            return [k for k in self.defaults if self.derived.get(k) == name]
        out: list[str] = []
        for key in self.defaults:
            source = self.derived.get(key)
            while source is not None and source != name:
                source = self.derived.get(source)
            if source == name:
                out.append(key)
        return out

    def leaders(self, name: str) -> list[str]:
        """The chain of parameters ``name``'s default follows, nearest first
        (``lower_arm_1a`` -> ``lower_arm_1, lower_arm``); empty for an independent one."""
        chain: list[str] = []
        source = self.derived.get(name)
        while source is not None and source not in chain:
            chain.append(source)
            source = self.derived.get(source)
        return chain

    @property
    def name(self) -> str:
        return self.path.name.split(".")[0]

    def check_overrides(self, overrides: Mapping[str, float | str]) -> dict[str, float]:
        """Validate parameter overrides (numbers [m or rad], or strings with a unit of the
        parameter's dimension, ``"400mm"``, ``"0.01deg"``; not bools); return them as floats [SI]."""
        from deltatol.units import parse_quantity

        checked: dict[str, float] = {}
        for key, value in overrides.items():
            if key not in self.defaults:
                raise UnknownParameterError(key, list(self.defaults), self.name)
            number = parse_quantity(value, self.kind(key), name=key)
            if not math.isfinite(number):
                raise InvalidParameterError(key, value, "must be finite")
            if self.kind(key) == "length" and number <= 0.0:
                raise InvalidParameterError(key, value, "a length must be positive [m]")
            checked[key] = number
        return checked

    def values(self, overrides: dict[str, float]) -> dict[str, float]:
        """Every parameter's value [m] once ``overrides`` are applied (derived ones follow)."""
        values: dict[str, float] = {}
        for key, default in self.defaults.items():
            if key in overrides:
                values[key] = overrides[key]
            elif key in self.derived:
                values[key] = values[self.derived[key]]
            else:
                values[key] = default
        return values

    def urdf(self, overrides: dict[str, float]) -> str:
        """The URDF text of the model with ``overrides`` applied."""
        checked = self.check_overrides(overrides)
        self._check_ranges(checked)
        if self.origins:
            return _rewrite_origins(self.source_urdf(), checked) if checked else self.source_urdf()
        return self._expand(checked)

    def _check_ranges(self, overrides: dict[str, float]) -> None:
        """A range given by limit parameters ``<stem>_lower`` and ``<stem>_upper`` must not be empty."""
        limits = self.limits
        if not limits:
            return
        values = self.values(overrides)
        for low in limits:
            stem = low.removesuffix("_lower")
            high = f"{stem}_upper"
            if low != stem and high in limits and values[low] > values[high]:
                raise InvalidParameterError(
                    low, values[low], f"the range {low} .. {high} is empty: {high} = {values[high]!r} is below it"
                )

    def source_urdf(self) -> str:
        """The URDF as the file gives it (a xacro expanded with its default arguments)."""
        if self.path.suffix == ".urdf":
            stat = self.path.stat()  # each variant asks again: read and checked once per version
            return _read_urdf(str(self.path), stat.st_mtime_ns, stat.st_size)
        return self._expand({})

    def _expand(self, arguments: dict[str, float]) -> str:
        key = tuple(sorted(arguments.items()))
        paths = tuple(search_paths(self.package_paths))
        return _expand(str(self.path), self.path.stat().st_mtime_ns, key, paths, self.trusted)


def describe(name_or_path: str | Path, package_paths: Sequence[str | Path] = (), trusted: bool = False) -> Description:
    """Read a description's parameters.

    A xacro's parameters are its arguments with numeric defaults; a plain URDF's, and those
    of a xacro without numeric arguments, are its joint origins (``<joint>.x`` ...).
    ``package_paths`` are searched for ``$(find pkg)`` before ROS_PACKAGE_PATH and
    AMENT_PREFIX_PATH. A xacro is expanded by a restricted evaluator that runs no code and
    reads only inside the description's folder and the package folders; ``trusted=True``
    (``--trust``) uses xacro's own evaluator and unrestricted reads (``deltatol.description.xacro_sandbox``).
    """
    path = resolve(_description_name(name_or_path))
    paths = tuple(p.expanduser().resolve() for p in _arguments.path_list(package_paths))
    trusted = _arguments.flag(trusted, "trusted")
    try:
        root = ET.fromstring(read_description(path))
    except ET.ParseError as exc:
        raise ModelError(f"{path}: not valid XML ({exc})") from None
    if path.suffix == ".urdf":
        return _origin_parameters(path, root, paths, trusted)
    raw = {
        el.attrib["name"]: el.attrib.get("default", "")
        for el in root.iter()
        if _xacro_tag(el.tag) == "arg" and "name" in el.attrib
    }
    defaults: dict[str, float] = {}
    derived: dict[str, str] = {}
    for key, text in raw.items():
        text = text.strip()
        if text.startswith(_ARG_REF) and text.endswith(")"):
            source = text[len(_ARG_REF) : -1].strip()
            if source not in defaults:
                raise ModelError(f"{path}: argument {key!r} follows {source!r}, declared later")
            derived[key] = source
            defaults[key] = defaults[source]
            continue
        try:
            defaults[key] = float(text)
        except ValueError:
            continue  # a non-numeric argument is not a geometric parameter
    kinds = {
        el.attrib["name"]: el.attrib.get("kind", "length")
        for el in root.iter("deltatol_parameter")
        if el.attrib.get("name") in defaults
    }
    for key, kind in kinds.items():
        if kind not in PARAMETER_KINDS:
            raise ModelError(f"{path}: parameter {key!r} has kind {kind!r}; valid kinds: {', '.join(PARAMETER_KINDS)}")
    roles = {
        el.attrib["name"]: el.attrib["role"]
        for el in root.iter("deltatol_parameter")
        if el.attrib.get("name") in defaults and "role" in el.attrib
    }
    for key, role in roles.items():
        if role not in PARAMETER_ROLES:
            raise ModelError(f"{path}: parameter {key!r} has role {role!r}; valid roles: {', '.join(PARAMETER_ROLES)}")
    if not defaults:  # no numeric arguments: the expanded URDF's joint origins
        expanded = _expand(str(path), path.stat().st_mtime_ns, (), tuple(search_paths(paths)), trusted)
        return _origin_parameters(path, ET.fromstring(expanded), paths, trusted)
    return Description(path, defaults, derived, kinds, paths, roles=roles, trusted=trusted)


def _xacro_tag(tag: str) -> str | None:
    """The local name of a xacro element (any of the namespace spellings), else None."""
    if tag.startswith("{"):
        uri, _, local = tag[1:].partition("}")
        if uri.rstrip("/#") in XACRO_NAMESPACES:
            return local
    return None


_AXES = ("x", "y", "z", "roll", "pitch", "yaw")


def _origin_parameters(
    path: Path, root: ET.Element, package_paths: tuple[Path, ...], trusted: bool = False
) -> Description:
    """Joint origins as parameters ``<joint>.x`` ... ``<joint>.yaw`` (the ``<joint>`` children
    of ``<robot>`` only: the joints named in transmissions are not joints)."""
    defaults: dict[str, float] = {}
    kinds: dict[str, str] = {}
    for joint in root.findall("joint"):
        name = joint.attrib.get("name", "")
        origin = joint.find("origin")
        xyz = _floats(origin.attrib.get("xyz", "0 0 0") if origin is not None else "0 0 0")
        rpy = _floats(origin.attrib.get("rpy", "0 0 0") if origin is not None else "0 0 0")
        for axis, value in zip(_AXES, xyz + rpy, strict=True):
            defaults[f"{name}.{axis}"] = value
            kinds[f"{name}.{axis}"] = "offset" if axis in "xyz" else "angle"
    if not defaults:
        raise ModelError(f"{path}: no joints, so no parameters")
    return Description(path, defaults, {}, kinds, package_paths, origins=True, trusted=trusted)


def _floats(text: str) -> list[float]:
    return three_numbers(text, "an origin")


def _rewrite_origins(urdf: str, overrides: dict[str, float]) -> str:
    """``urdf`` with the overridden joint origins rewritten; nothing else changes."""
    root = ET.fromstring(urdf)
    for joint in root.findall("joint"):
        name = joint.attrib.get("name", "")
        if not any(f"{name}.{axis}" in overrides for axis in _AXES):
            continue
        origin = joint.find("origin")
        if origin is None:
            origin = ET.SubElement(joint, "origin")
        xyz = _floats(origin.attrib.get("xyz", "0 0 0"))
        rpy = _floats(origin.attrib.get("rpy", "0 0 0"))
        numbers = [repr(overrides.get(f"{name}.{axis}", v)) for axis, v in zip(_AXES, xyz + rpy, strict=True)]
        origin.attrib["xyz"] = " ".join(numbers[:3])
        origin.attrib["rpy"] = " ".join(numbers[3:])
    return ET.tostring(root, encoding="unicode")


@functools.lru_cache(maxsize=64)
def _read_urdf(path: str, mtime_ns: int, size: int) -> str:
    """A URDF file's text (``read_description``), cached by file, time stamp and size."""
    del mtime_ns, size  # part of the cache key only
    return read_description(path)


@functools.lru_cache(maxsize=256)
def _expand(
    path: str, mtime_ns: int, overrides: tuple[tuple[str, float], ...], paths: tuple[Path, ...], trusted: bool
) -> str:
    """A xacro's expansion, cached by file, time stamp, arguments, the package folders searched
    and the trust mode (restricted by default: ``deltatol.description.xacro_sandbox``)."""
    del mtime_ns  # part of the cache key only
    return expand(path, dict(overrides), paths, trusted=trusted)


def expand(
    path: str | Path,
    arguments: Mapping[str, float] | None = None,
    package_paths: Sequence[Path] = (),
    trusted: bool = False,
) -> str:
    """The URDF text of the xacro at ``path`` with ``arguments`` [m or rad], not cached.

    ``package_paths`` are the folders ``$(find pkg)`` searches (all of them: give
    ``search_paths(...)``). By default the expansion is restricted (``deltatol.description.xacro_sandbox``:
    whitelisted expressions, reads inside the description's folder, the bundled robots and
    ``package_paths``); ``trusted=True`` runs xacro's own evaluator with unrestricted reads. The
    size and time bounds hold in both modes. Raises UnsafeDescriptionError, ExpansionLimitError
    or ModelError naming the file.
    """
    from deltatol.description.xacro_sandbox import Sandbox

    mappings = {k: repr(v) for k, v in (arguments or {}).items()}
    paths = _arguments.path_list(package_paths)
    trusted = _arguments.flag(trusted, "trusted")

    def find(package: str) -> str:
        if package == BUNDLED_PACKAGE:  # the installed deltatol's robots folder, with common/
            return str(robots_dir())
        return str(find_package(package, paths))

    with _XACRO_LOCK, Sandbox(Path(path), [robots_dir()], find, trusted=trusted, package_folders=paths) as sandbox:
        try:
            document = xacro.process_file(str(path), mappings=mappings)
            text = sandbox.serialize(document)
        except Exception as exc:  # xacro raises a variety of exception types, and wraps ours
            if sandbox.failure is not None:
                raise sandbox.failure from None
            if isinstance(exc, DeltatolError):
                raise
            raise ModelError(f"xacro could not expand {path}: {exc}") from None
        if sandbox.failure is not None:  # refused, and the refusal swallowed on the way out
            raise sandbox.failure
        return text


def _description_name(value: object) -> str | os.PathLike[str]:
    """``value`` if it is a bundled model's name or a file path (``str`` or ``os.PathLike``),
    else UnknownRobotError naming it and the bundled models."""
    if not isinstance(value, str | os.PathLike) or isinstance(value, bytes):
        raise UnknownRobotError(str(_arguments.brief(value)), bundled_robots())
    return value
