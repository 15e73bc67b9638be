"""Robot descriptions: bundled models, xacro arguments and their expansion into URDF."""

from __future__ import annotations

import functools
import math
import os
import re
import threading
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import xacro

# robots_dir and bundled_robots live in a module without xacro (the CLI help lists the names)
from deltatol import _arguments
from deltatol.arrays import three_numbers
from deltatol.description.bundled import bundled_robots as bundled_robots
from deltatol.description.bundled import robots_dir as robots_dir
from deltatol.description.packages import PACKAGE_NAME, find_package, search_paths
from deltatol.description.subtree import Cut, cut_at
from deltatol.description.urdf_checks import read_description
from deltatol.errors import (
    DeltatolError,
    InvalidParameterError,
    ModelError,
    PackageNotFoundError,
    PackageReferenceError,
    UnknownParameterError,
    UnknownRobotError,
)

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
#: xacro's message for an argument with no default that was not given
_UNDEFINED = re.compile(r"Undefined substitution argument (\S+)")
_XACRO_LOCK = threading.Lock()  # xacro keeps its state in module globals


#: file name endings read as URDF and as xacro (``robot.xml``, ``arm.urdf.xml``; ``arm.xml.xacro``)
URDF_SUFFIXES = (".urdf", ".xml")
XACRO_SUFFIXES = (".xacro",)


def description_format(path: str | os.PathLike[str]) -> str | None:
    """``"urdf"`` for a ``.urdf`` / ``.xml`` / ``.urdf.xml`` file, ``"xacro"`` for a ``.xacro``
    (``.urdf.xacro``, ``.xml.xacro``) file, else None: the one rule every reader asks."""
    suffix = Path(path).suffix.lower()
    if suffix in URDF_SUFFIXES:
        return "urdf"
    if suffix in XACRO_SUFFIXES:
        return "xacro"
    return None


class RobotNotFoundError(UnknownRobotError):
    """A robot that is no bundled model, no description file and no file of a ROS package; the
    message names what was tried (the file, the package folders searched)."""

    def __init__(self, name: str, tried: str) -> None:
        UnknownRobotError.__init__(self, name, bundled_robots())
        DeltatolError.__init__(
            self,
            f"unknown robot {name!r}: {tried}; a robot is a bundled model ({', '.join(bundled_robots())}), a "
            "description file (.urdf, .xml, .urdf.xml, .xacro, .urdf.xacro) or package://PKG/PATH (PKG/PATH) "
            "of a ROS package in the package folders (--package-path, ROS_PACKAGE_PATH, AMENT_PREFIX_PATH)",
        )


def resolve(name_or_path: str | os.PathLike[str], package_paths: Sequence[str | Path] = ()) -> Path:
    """Path of a bundled model by name, of a user's description file (``description_format``),
    or of a file in a ROS package: ``package://PKG/PATH``, or ``PKG/PATH`` when no such relative
    file exists and PKG is a package in the package folders (``package_paths`` first, then
    ROS_PACKAGE_PATH and AMENT_PREFIX_PATH). PATH must stay inside its package."""
    text = os.fspath(name_or_path)
    if text in bundled_robots():
        return robots_dir() / text / f"{text}.urdf.xacro"
    if "\x00" in text:
        raise RobotNotFoundError(text, "a path does not hold a NUL character")
    if text.startswith("package://"):
        return _package_file(text, text[len("package://") :], package_paths)
    path = Path(text).expanduser()
    # a FIFO or a device named like a description is found here, and refused with what it is
    # when read (``user_files.read_bytes``)
    if description_format(path) and path.exists() and not path.is_dir():
        real = path.resolve()
        if description_format(real) is None and not real.is_file():  # a link to /dev/null: name the link too
            from deltatol.io.user_files import read_bytes

            read_bytes(real, f"robot description {text} (a link to {real})")
        return real
    first = text.split("/", 1)[0]
    if "/" in text and not path.is_absolute() and PACKAGE_NAME.fullmatch(first) and not path.exists():
        try:
            return _package_file(text, text, package_paths)
        except PackageNotFoundError as exc:
            raise RobotNotFoundError(text, f"no such file, and {exc}") from None
    if path.exists() and description_format(path) is None:
        raise RobotNotFoundError(text, f"{path} is not a description file by its name")
    raise RobotNotFoundError(text, f"no such file {path}")


def _package_file(text: str, reference: str, package_paths: Sequence[str | Path]) -> Path:
    """The description file ``PKG/PATH`` names in ROS package PKG (``resolve``)."""
    from deltatol.description.packages import check_package_name, inside_package

    package, _, rel = reference.partition("/")
    try:
        check_package_name(package)
    except PackageReferenceError as exc:  # name the robot as given: '' alone says nothing of package:///etc
        raise PackageReferenceError(text, f"{package!r} is {exc.reason}") from None
    if not rel or description_format(rel) is None:
        raise RobotNotFoundError(
            text, f"{rel or '(nothing)'} in package {package} is not a description file by its name"
        )
    folders = search_paths(_arguments.path_list(package_paths))
    folder = find_package(package, folders)
    path = inside_package(folder, rel, text)
    if not path.is_file() and not path.exists():
        raise RobotNotFoundError(text, f"package {package} ({folder}) has no file {rel}")
    return path.resolve()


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
        xacro_args: xacro arguments given as text (``--arg ur_type:=ur5e``), passed to every
            expansion as they are, sorted by name.
        base: the link the model is cut at (``--base``): only the subtree below it is kept.
        settings: the numeric arguments of a third-party xacro (one without
            ``<deltatol_parameter>``): settings given with ``--arg``, not parameters.
    """

    path: Path
    defaults: dict[str, float]
    derived: dict[str, str]
    kinds: dict[str, str] = field(default_factory=dict)
    package_paths: tuple[Path, ...] = ()
    origins: bool = False
    roles: dict[str, str] = field(default_factory=dict)
    trusted: bool = False
    xacro_args: tuple[tuple[str, str], ...] = ()
    base: str | None = None
    settings: tuple[str, ...] = ()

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
                raise self.unknown(key)
            number = parse_quantity(value, self.kind(key), name=key)
            if not math.isfinite(number):
                raise InvalidParameterError(key, value, "must be finite")
            if self.kind(key) == "length" and number <= 0.0:
                raise InvalidParameterError(key, value, "a length must be positive [m]")
            checked[key] = number
        return checked

    def unknown(self, name: str) -> DeltatolError:
        """The error for a parameter name this description does not have: a numeric argument of a
        third-party xacro is named as a setting (``--arg``), anything else lists the parameters."""
        if name in self.settings:
            return InvalidParameterError(
                name,
                name,
                f"{name!r} is an argument of the xacro {self.path.name}, not a parameter: give it with --arg "
                f"{name}:=VALUE (xacro_args={{{name!r}: ...}}); its parameters are the joint origins "
                "(<joint>.x ... <joint>.yaw). To make its arguments parameters, declare them in the xacro with "
                f'<deltatol_parameter name="{name}" kind="length"/> (docs: Your own robot)',
            )
        return UnknownParameterError(name, list(self.defaults), self.name)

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
        return self._cut(self._expand(checked))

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
        """The URDF as the file gives it (a xacro expanded with its default parameters and the
        ``xacro_args``), cut at ``base`` if one is given."""
        if description_format(self.path) == "urdf":
            stat = self.path.stat()  # each variant asks again: read and checked once per version
            return self._cut(_read_urdf(str(self.path), stat.st_mtime_ns, stat.st_size))
        return self._cut(self._expand({}))

    def cut(self) -> Cut | None:
        """What cutting at ``base`` keeps and drops (None without a base)."""
        if self.base is None:
            return None
        if description_format(self.path) == "urdf":
            stat = self.path.stat()
            return _cut_at(_read_urdf(str(self.path), stat.st_mtime_ns, stat.st_size), self.base, str(self.path))
        return _cut_at(self._expand({}), self.base, str(self.path))

    def _cut(self, urdf: str) -> str:
        return urdf if self.base is None else _cut_at(urdf, self.base, str(self.path)).urdf

    def _expand(self, arguments: dict[str, float]) -> str:
        key = tuple(sorted(arguments.items()))
        paths = tuple(search_paths(self.package_paths))
        return _expand(str(self.path), self.path.stat().st_mtime_ns, key, self.xacro_args, paths, self.trusted)[0]


def describe(
    name_or_path: str | Path,
    package_paths: Sequence[str | Path] = (),
    trusted: bool = False,
    xacro_args: Mapping[str, str] | None = None,
    base: str | None = None,
) -> Description:
    """Read a description's parameters.

    A deltatol-authored xacro (one that declares a ``<deltatol_parameter>``) has its numeric
    arguments as parameters; any other xacro, and a plain URDF, has its joint origins
    (``<joint>.x`` ... ``<joint>.yaw``, of the expansion), and a third-party xacro's numeric
    arguments are settings given in ``xacro_args``. String arguments are never parameters.
    ``xacro_args`` (argument name -> text, xacro's ``NAME:=VALUE``) go to every expansion; a name
    the xacro does not declare, or a deltatol parameter, is refused. ``base`` cuts the model at
    that link (only its subtree is kept). ``package_paths`` are searched for ``$(find pkg)`` and
    ``package://PKG/PATH`` robots before ROS_PACKAGE_PATH and AMENT_PREFIX_PATH. A xacro is
    expanded by a restricted evaluator that runs no code and reads only inside the description's
    folder and the package folders; ``trusted=True`` (``--trust``) uses xacro's own evaluator and
    unrestricted reads (``deltatol.description.xacro_sandbox``).
    """
    paths = tuple(p.expanduser().resolve() for p in _arguments.path_list(package_paths))
    path = resolve(_description_name(name_or_path), paths)
    trusted = _arguments.flag(trusted, "trusted")
    given = _arguments.xacro_args(xacro_args)
    base = _arguments.link_name(base, "base")
    try:
        root = ET.fromstring(read_description(path))
    except ET.ParseError as exc:
        raise ModelError(f"{path}: not valid XML ({exc})") from None
    if root.tag != "robot":  # a package.xml or a launch file named .xml
        raise ModelError(f"{path}: not a robot description (its root element is <{root.tag}>, not <robot>)")
    if description_format(path) == "urdf":
        if given:
            raise InvalidParameterError(
                "--arg",
                " ".join(f"{k}:={v}" for k, v in given),
                f"{path.name} is a plain URDF: it takes no xacro arguments",
            )
        if base is not None:
            root = ET.fromstring(_cut_at(read_description(path), base, str(path)).urdf)
        return _origin_parameters(path, root, paths, trusted, base=base)
    raw = {
        el.attrib["name"]: el.attrib.get("default", "")
        for el in root.iter()
        if _xacro_tag(el.tag) == "arg" and "name" in el.attrib
    }
    declares = any(True for _ in root.iter("deltatol_parameter"))
    defaults, derived = _numeric_arguments(path, raw, strict=declares)
    # deltatol-authored (a <deltatol_parameter> declared, and numeric arguments): they are its parameters
    authored = declares and bool(defaults)
    _check_given(path, given, raw, defaults if authored else {}, paths, trusted)
    if not authored:  # a third-party xacro: the expansion's joint origins; numeric arguments are settings
        expanded = _expand(str(path), path.stat().st_mtime_ns, (), given, tuple(search_paths(paths)), trusted)[0]
        if base is not None:
            expanded = _cut_at(expanded, base, str(path)).urdf
        origins = _origin_parameters(path, ET.fromstring(expanded), paths, trusted, given, base)
        return replace(origins, settings=tuple(defaults))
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
    description = Description(path, defaults, derived, kinds, paths, roles=roles, trusted=trusted, xacro_args=given)
    if base is not None:
        description = replace(description, base=base)
        description.cut()  # an unknown link is refused here, not at the first variant
    return description


def _numeric_arguments(path: Path, raw: dict[str, str], strict: bool) -> tuple[dict[str, float], dict[str, str]]:
    """The arguments with numeric defaults [m or rad], and those whose default is another's
    (``$(arg other)``: name -> other), in declaration order. ``strict`` (a deltatol-authored
    xacro): a default following an argument declared later is refused; else that one is skipped
    (xacro expands it if the other is given)."""
    defaults: dict[str, float] = {}
    derived: dict[str, str] = {}
    names = list(raw)
    for index, (key, text) in enumerate(raw.items()):
        text = text.strip()
        if text.startswith(_ARG_REF) and text.endswith(")"):
            source = text[len(_ARG_REF) : -1].strip()
            if source not in names[:index] and strict:
                raise ModelError(f"{path}: argument {key!r} follows {source!r}, declared later")
            if source in defaults:  # a string argument's follower is a string too
                derived[key] = source
                defaults[key] = defaults[source]
            continue
        try:
            defaults[key] = float(text)
        except ValueError:
            continue  # a non-numeric argument is not a geometric parameter
    return defaults, derived


def _check_given(
    path: Path,
    given: tuple[tuple[str, str], ...],
    raw: dict[str, str],
    parameters: dict[str, float],
    paths: tuple[Path, ...],
    trusted: bool,
) -> None:
    """Refuse a given xacro argument that is a deltatol parameter, or that the xacro (with its
    includes) does not declare; the names declared are listed."""
    for name, value in given:
        if name in parameters:
            raise InvalidParameterError(
                "--arg",
                f"{name}:={value}",
                f"{name!r} is a parameter of {path.name}: use --set {name}=VALUE with a unit "
                f"(load(..., {name}='0.35m'))",
            )
    unknown = [name for name, _ in given if name not in raw]
    if not unknown:
        return
    declared = set(raw)
    shown = f"{unknown[0]}:={dict(given)[unknown[0]]}"
    try:  # an argument may be declared in an included file: the expansion asks for every one
        declared |= _expand(str(path), path.stat().st_mtime_ns, (), given, tuple(search_paths(paths)), trusted)[1]
    except DeltatolError as exc:
        raise InvalidParameterError(
            "--arg",
            shown,
            f"{path.name} declares no argument {unknown[0]!r} (its arguments are {', '.join(raw) or 'none'}); "
            f"and expanding it with the arguments given failed: {exc}",
        ) from None
    missing = [name for name in unknown if name not in declared]
    if missing:
        raise InvalidParameterError(
            "--arg",
            f"{missing[0]}:={dict(given)[missing[0]]}",
            f"{path.name} declares no argument {missing[0]!r}; its arguments are "
            + (", ".join(sorted(declared)) or "none"),
        )


def _xacro_tag(tag: str) -> str | None:
    """The local name of a xacro element (any of the namespace spellings), else None."""
    if tag.startswith("{"):
        uri, _, local = tag[1:].partition("}")
        if uri.rstrip("/#") in XACRO_NAMESPACES:
            return local
    return None


_AXES = ("x", "y", "z", "roll", "pitch", "yaw")


def _origin_parameters(
    path: Path,
    root: ET.Element,
    package_paths: tuple[Path, ...],
    trusted: bool = False,
    xacro_args: tuple[tuple[str, str], ...] = (),
    base: str | None = None,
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
    return Description(
        path, defaults, {}, kinds, package_paths, origins=True, trusted=trusted, xacro_args=xacro_args, base=base
    )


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


@functools.lru_cache(maxsize=64)
def _cut_at(urdf: str, base: str, where: str) -> Cut:
    """``subtree.cut_at``, cached by text and link (each variant of a cut robot asks)."""
    return cut_at(urdf, base, where)


@functools.lru_cache(maxsize=256)
def _expand(
    path: str,
    mtime_ns: int,
    overrides: tuple[tuple[str, float], ...],
    xacro_args: tuple[tuple[str, str], ...],
    paths: tuple[Path, ...],
    trusted: bool,
) -> tuple[str, frozenset[str]]:
    """A xacro's expansion and the argument names it asked for, cached by file, time stamp,
    parameters, xacro arguments, the package folders searched and the trust mode (restricted by
    default: ``deltatol.description.xacro_sandbox``)."""
    del mtime_ns  # part of the cache key only
    return _run_xacro(Path(path), {**dict(xacro_args), **{k: repr(v) for k, v in overrides}}, paths, trusted)


def expand(
    path: str | Path,
    arguments: Mapping[str, float] | None = None,
    package_paths: Sequence[Path] = (),
    trusted: bool = False,
    xacro_args: Mapping[str, str] | None = None,
) -> str:
    """The URDF text of the xacro at ``path`` with ``arguments`` [m or rad] and ``xacro_args``
    (name -> text, as ``NAME:=VALUE`` on xacro's command line), not cached.

    ``package_paths`` are the folders ``$(find pkg)`` searches (all of them: give
    ``search_paths(...)``). By default the expansion is restricted (``deltatol.description.xacro_sandbox``:
    whitelisted expressions, reads inside the description's folder, the bundled robots and
    ``package_paths``); ``trusted=True`` runs xacro's own evaluator with unrestricted reads. The
    size and time bounds hold in both modes. Raises UnsafeDescriptionError, ExpansionLimitError
    or ModelError naming the file.
    """
    given = _arguments.xacro_args(xacro_args)
    mappings = {**dict(given), **{k: repr(v) for k, v in (arguments or {}).items()}}
    paths = _arguments.path_list(package_paths)
    trusted = _arguments.flag(trusted, "trusted")
    return _run_xacro(Path(path), mappings, paths, trusted)[0]


class _Arguments(dict[str, str]):
    """xacro's argument table (``NAME:=VALUE`` mappings) that records the names xacro asks for:
    each ``<xacro:arg>`` it reads asks whether its name was given, each ``$(arg NAME)`` looks its
    name up, so these are the arguments the files declare or use."""

    def __init__(self, items: Mapping[str, str]) -> None:
        super().__init__(items)
        self.asked: set[str] = set()

    def __contains__(self, key: object) -> bool:
        if isinstance(key, str):
            self.asked.add(key)
        return super().__contains__(key)

    def __getitem__(self, key: str) -> str:  # ``$(arg NAME)`` of an argument used, not declared
        self.asked.add(key)
        return super().__getitem__(key)


def _run_xacro(
    path: Path, arguments: Mapping[str, str], paths: Sequence[Path], trusted: bool
) -> tuple[str, frozenset[str]]:
    """The expansion of the xacro at ``path`` with ``arguments`` (text), and the argument names
    its files declare."""
    from deltatol.description.xacro_sandbox import Sandbox

    mappings = _Arguments(arguments)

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
            undefined = _UNDEFINED.search(str(exc))
            hint = f" (give it with --arg {undefined.group(1)}:=VALUE, xacro_args=)" if undefined else ""
            raise ModelError(f"xacro could not expand {path}: {exc}{hint}") from None
        if sandbox.failure is not None:  # refused, and the refusal swallowed on the way out
            raise sandbox.failure
    try:  # an argument's text lands in names and attributes: a control character makes no XML
        ET.fromstring(text)
    except ET.ParseError as exc:
        given = f" with xacro arguments {', '.join(sorted(mappings))}" if mappings else ""
        raise ModelError(f"the expansion of {path}{given} is not well-formed XML ({exc})") from None
    return text, frozenset(mappings.asked)


def _description_name(value: object) -> str | os.PathLike[str]:
    """``value`` if it is a bundled model's name or a file path (``str`` or ``os.PathLike``),
    else UnknownRobotError naming it and the bundled models."""
    if not isinstance(value, str | os.PathLike) or isinstance(value, bytes):
        raise UnknownRobotError(str(_arguments.brief(value)), bundled_robots())
    return value
