"""Errors raised by deltatol: one base class, subclasses that carry the bad value."""

from __future__ import annotations

from collections.abc import Sequence


class DeltatolError(Exception):
    """Base class of every error deltatol raises on purpose."""


class UnknownRobotError(DeltatolError):
    """A robot name that is neither bundled nor an existing file."""

    def __init__(self, name: str, choices: Sequence[str]) -> None:
        self.name = name
        self.choices = list(choices)
        super().__init__(
            f"unknown robot {name!r}: not a bundled model and not an existing .urdf/.urdf.xacro "
            f"file; bundled models are {', '.join(self.choices)}"
        )


class UnknownParameterError(DeltatolError):
    """A parameter name the model does not have (or a glob pattern that matches none)."""

    def __init__(self, name: str, choices: Sequence[str], robot: str = "", pattern: bool = False) -> None:
        self.name = name
        self.choices = list(choices)
        where = f" of {robot}" if robot else ""
        what = f"pattern {name!r} matches no parameter" if pattern else f"unknown parameter {name!r}"
        super().__init__(f"{what}{where}; valid parameters are {', '.join(self.choices)}")


class InvalidParameterError(DeltatolError):
    """A parameter value that is not acceptable (NaN, non-positive length, ...)."""

    def __init__(self, name: str, value: object, reason: str) -> None:
        self.name = name
        self.value = value
        super().__init__(f"invalid value {value!r} for parameter {name!r}: {reason}")


class UnitError(InvalidParameterError):
    """A quantity with a unit that is unknown or of the wrong dimension (a length in degrees, an
    angle in micrometres, a bool for a number). Names the parameter (or column), its kind, the
    unit given and the accepted units; also an ``InvalidParameterError``."""

    def __init__(
        self,
        message: str,
        *,
        name: str = "",
        value: object = None,
        kind: str = "",
        unit: str = "",
        accepted: Sequence[str] = (),
    ) -> None:
        self.name = name
        self.value = value
        self.kind = kind
        self.unit = unit
        self.accepted = list(accepted)
        DeltatolError.__init__(self, message)


class ParameterConflictError(InvalidParameterError):
    """Parameters that cannot be toleranced together: one named twice, or one whose default
    follows another that is also toleranced. Names both (``names``) and the items or entries
    that gave them (``items``); also an ``InvalidParameterError``."""

    def __init__(self, names: Sequence[str], items: Sequence[str], reason: str) -> None:
        self.name = names[0]
        self.names = list(names)
        self.items = list(items)
        self.value = self.items
        DeltatolError.__init__(self, reason)


class ToleranceFileError(DeltatolError):
    """A tolerance file (TOML) that cannot be used: names the file, the entry (``[tolerances]
    "upper_arm_?"``) and what is valid there. ``cause`` is the underlying deltatol error, if any."""

    def __init__(self, path: object, entry: str, reason: str, cause: Exception | None = None) -> None:
        self.path = path
        self.entry = entry
        self.cause = cause
        where = f"{path}: {entry}: " if entry else f"{path}: "
        super().__init__(where + reason)


class ShapeError(DeltatolError):
    """An array argument of the wrong shape."""

    def __init__(self, what: str, shape: tuple[int, ...], expected: str) -> None:
        self.what = what
        self.shape = shape
        super().__init__(f"{what} has shape {shape}; expected {expected}")


class NonFiniteError(DeltatolError):
    """NaN or infinite entries in an input array."""

    def __init__(self, what: str, rows: Sequence[int]) -> None:
        self.what = what
        self.rows = list(rows)
        super().__init__(f"{what} has NaN or infinite values in rows {_short(self.rows)}")


class JointLimitError(DeltatolError):
    """Joint values outside the model's joint limits."""

    def __init__(
        self,
        rows: Sequence[int],
        joint: str,
        value: float,
        lower: float,
        upper: float,
    ) -> None:
        self.rows = list(rows)
        self.joint = joint
        self.value = value
        self.lower = lower
        self.upper = upper
        super().__init__(
            f"joint {joint!r} = {value:.6g} is outside its limits [{lower:.6g}, {upper:.6g}] "
            f"(SI units); rows out of limits: {_short(self.rows)}"
        )


class AssemblyError(DeltatolError):
    """The closed loops cannot be closed: the geometry does not assemble at these joints."""

    def __init__(self, rows: Sequence[int], detail: str) -> None:
        self.rows = list(rows)
        super().__init__(f"the mechanism does not assemble at rows {_short(self.rows)}: {detail}")


class UnreachableError(DeltatolError):
    """An inverse-kinematics target the robot cannot reach."""

    def __init__(self, rows: Sequence[int], detail: str) -> None:
        self.rows = list(rows)
        super().__init__(f"target not reachable at rows {_short(self.rows)}: {detail}")


class PackageNotFoundError(DeltatolError):
    """A ROS package (``package://NAME/...``) found in none of the search paths."""

    def __init__(self, name: str, searched: Sequence[object]) -> None:
        self.name = name
        self.searched = list(searched)
        where = ", ".join(str(p) for p in self.searched) or "no folders (give --package-path or set ROS_PACKAGE_PATH)"
        super().__init__(f"ROS package {name!r} not found; searched {where}")


class ModelError(DeltatolError):
    """A robot description deltatol cannot use (bad URDF, unsupported joint, bad closure)."""


class PackageReferenceError(ModelError):
    """A reference to a ROS package a description may not make: a name that is not a ROS package
    name (``$(find ../x)``, ``package:///etc``), or a path inside a package that leads out of it
    (``package://pkg/../../x``, a symlink). Names the reference (``reference``) and why."""

    def __init__(self, reference: str, reason: str) -> None:
        self.reference = reference
        self.reason = reason
        super().__init__(f"{reference!r}: {reason}")


def _short(rows: Sequence[object], most: int = 10) -> str:
    text = ", ".join(str(r) for r in rows[:most])
    return text + (f", ... ({len(rows)} in all)" if len(rows) > most else "")


class ToolFrameError(DeltatolError):
    """A tool frame the model does not have, or no tool frame given where no default exists."""

    def __init__(self, name: str | None, candidates: Sequence[str]) -> None:
        self.name = name
        self.candidates = list(candidates)
        shown = _short(self.candidates, 12)
        if name is None:
            text = (
                "the model has no frame 'tool0' and more than one end link: name the tool frame "
                f"(--tool FRAME, or load(..., tool_frame=...)); candidates, end links first: {shown}"
            )
        else:
            text = f"unknown tool frame {name!r}; candidates, end links first: {shown}"
        super().__init__(text)


class ClosedFormError(ModelError, InvalidParameterError):
    """A model without the equal-rod Delta closed form (not a Delta, unequal rods, another layout).

    Also an :class:`InvalidParameterError`: as-built parameters (unequal rods) are one reason.
    """

    def __init__(self, detail: str) -> None:
        self.detail = detail
        self.name = "closed form"
        self.value = detail
        DeltatolError.__init__(self, f"no closed form: {detail}")


def _brief(value: object, most: int = 80) -> str:
    """``repr(value)``, cut to ``most`` characters for messages."""
    text = repr(value)
    return text if len(text) <= most else text[: most - 3] + "..."


class NotNumbersError(ShapeError):
    """An array argument that is not real numbers (a string, complex values, bools, None, ragged
    rows); names the value and what was expected. Also a :class:`ShapeError`."""

    def __init__(self, what: str, value: object, reason: str, expected: str) -> None:
        self.what = what
        self.shape = ()
        self.value = value
        self.reason = reason
        DeltatolError.__init__(self, f"{what} = {_brief(value)} is {reason}; expected real numbers of shape {expected}")


class RotationError(DeltatolError):
    """A tool-pose target (4 x 4) whose rotation block is not a rotation matrix (not orthonormal,
    or a reflection with det -1), or whose last row is not ``0 0 0 1``; names the rows."""

    def __init__(self, what: str, rows: Sequence[int], detail: str) -> None:
        self.what = what
        self.rows = list(rows)
        super().__init__(f"{what} is not a rigid transform at rows {_short(self.rows)}: {detail}")


class TooLargeError(DeltatolError):
    """Work or output refused before it starts because its estimated size is over a limit
    (``deltatol.limits``). Carries the estimate and the limit, in ``unit`` (bytes, files, poses)."""

    def __init__(self, message: str, estimate: float, limit: float, unit: str) -> None:
        self.estimate = float(estimate)
        self.limit = float(limit)
        self.unit = unit
        super().__init__(message)


class IdentificationError(DeltatolError):
    """Calibration that cannot proceed: the measurements do not fit the model (the fit took a
    parameter to an impossible value) or the parameters to identify are unusable."""


class DeltatolWarning(UserWarning):
    """Input that is used but probably not what was meant (a duplicated row, say)."""


class UnsafeDescriptionError(ModelError):
    """A xacro that does what the restricted expansion refuses: an expression outside its
    whitelist (attribute access, arbitrary calls, lambdas, dunder names, ``str.format``), a
    file read outside the description's folder and the package folders, an environment
    variable. Names the expression or file (``what``), where it is (``where``) and why;
    ``--trust`` (``load(..., trusted=True)``) expands the file with xacro's own evaluator."""

    def __init__(self, what: str, where: object, reason: str) -> None:
        self.what = what
        self.where = where
        self.reason = reason
        super().__init__(
            f"{where}: {what}: {reason}; the restricted xacro evaluator refuses it: if you trust "
            "this description, pass --trust (deltatol.load(..., trusted=True)) to expand it with "
            "xacro's own evaluator and unrestricted reads"
        )


class ExpansionLimitError(ModelError):
    """A xacro expansion that outgrew a bound (nodes, characters, seconds, the size of one value):
    names the file (and the expression), the quantity, the amount reached and the limit, a
    ``deltatol.description.xacro_sandbox`` constant. The bounds hold in trusted mode too."""

    def __init__(self, where: object, quantity: str, reached: float, limit: float, constant: str) -> None:
        self.where = where
        self.quantity = quantity
        self.reached = reached
        self.limit = limit
        self.constant = constant
        super().__init__(
            f"{where}: {quantity} reached {_number(reached)}, more than the limit of {_number(limit)} "
            f"(deltatol.description.xacro_sandbox.{constant}): the expansion is refused"
        )


def _number(x: float) -> str:
    return f"{x:,.0f}" if float(x).is_integer() else f"{x:,.3g}"
