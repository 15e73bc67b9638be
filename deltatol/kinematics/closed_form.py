"""Closed-form kinematics of a Delta robot with equal rods in each parallelogram.

Independent of Pinocchio: the platform keeps its orientation, so its centre ``p`` satisfies
``|B_i(q_i) - (p + r_i u_i)| = l_i`` for the three legs, the intersection of three spheres.
Leg ``i`` lies at angle ``phi_i`` about z, ``u_i = (cos phi_i, sin phi_i, 0)``:

- revolute input (hip angle ``theta_i`` downward from the base plane):
  ``B_i = R_i u_i + L_i (cos theta_i u_i - sin theta_i e_z)``;
- prismatic input (vertical slider height ``rho_i``): ``B_i = R_i u_i + rho_i e_z``.

Everything is vectorised over poses: ``q`` is (N, 3), results (N, 3) or (N, 3, 3). Units SI.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from deltatol.arrays import check_batch, real_array
from deltatol.errors import InvalidParameterError, ShapeError
from deltatol.limits import FLOAT

KINDS = ("revolute", "prismatic")
#: floats per row each function's arrays take at their peak, for the size rule: an upper estimate
#: of numpy's results and temporaries (as traced by ``tracemalloc`` over many rows)
_ROW_FLOATS = {
    "elbows": 40,
    "forward": 48,
    "inverse": 48,
    "jacobian": 72,
    "inverse_jacobian": 56,
    "parameter_jacobian": 144,
    "perturbed": 24,
}


@dataclass(frozen=True)
class DeltaGeometry:
    """Per-leg geometry [m, rad] of a Delta robot.

    Attributes:
        kind: ``revolute`` or ``prismatic`` input.
        base_radius: (3,) base centre to hip axis (or rail) [m].
        platform_radius: (3,) platform centre to the leg's attachment [m].
        upper_arm: (3,) hip to elbow [m] (unused for prismatic input).
        lower_arm: (3,) rod length [m].
        leg_angle: (3,) leg direction about z [rad].
    """

    kind: str
    base_radius: np.ndarray
    platform_radius: np.ndarray
    upper_arm: np.ndarray
    lower_arm: np.ndarray
    leg_angle: np.ndarray

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in KINDS:
            raise InvalidParameterError("kind", self.kind, f"valid kinds are {', '.join(KINDS)}")
        rows = set()
        for name in (*LEG_PARAMETERS, "leg_angle"):
            # (3,) per leg, or (M, 3) for M geometries at once (``perturbed``); finite numbers
            value = real_array(getattr(self, name), f"DeltaGeometry.{name}", "(3,) or (M, 3)")
            if value.ndim not in (1, 2) or value.shape[-1] != 3 or value.size == 0:
                raise ShapeError(f"DeltaGeometry.{name}", value.shape, "(3,) (one value per leg) or (M, 3)")
            if not np.isfinite(value).all():
                raise InvalidParameterError(f"DeltaGeometry.{name}", value.tolist(), "finite numbers [m or rad]")
            if value.ndim == 2:
                rows.add(value.shape[0])
            object.__setattr__(self, name, value)
        if len(rows) > 1:
            raise InvalidParameterError(
                "DeltaGeometry", sorted(rows), "one number of geometries M for every (M, 3) field"
            )

    @classmethod
    def from_parameters(cls, kind: str, values: Mapping[str, float]) -> DeltaGeometry:
        """Geometry from a bundled Delta's parameter values (both rods of a leg equal)."""
        if not isinstance(kind, str) or kind not in KINDS:
            raise InvalidParameterError("kind", kind, f"valid kinds are {', '.join(KINDS)}")
        if not isinstance(values, Mapping):
            raise InvalidParameterError(
                "values", values, "a mapping of parameter -> value [m or rad] (robot.parameters)"
            )
        radius_key = "base_radius" if kind == "revolute" else "rail_radius"
        legs = range(1, 4)
        needed = [
            name
            for i in legs
            for name in (f"{radius_key}_{i}", f"platform_radius_{i}", f"lower_arm_{i}a", f"lower_arm_{i}b")
        ]
        missing = [n for n in needed if n not in values]
        if missing:
            raise InvalidParameterError(
                "values",
                ", ".join(missing),
                f"the {kind} Delta's closed form needs these parameters (robot.parameters)",
            )
        for i in legs:
            a, b = values[f"lower_arm_{i}a"], values[f"lower_arm_{i}b"]
            if a != b:
                raise InvalidParameterError(
                    f"lower_arm_{i}a", a, f"the closed form needs equal rods; lower_arm_{i}b = {b}"
                )
        return cls(
            kind=kind,
            base_radius=np.array([values[f"{radius_key}_{i}"] for i in legs]),
            platform_radius=np.array([values[f"platform_radius_{i}"] for i in legs]),
            upper_arm=np.array([values.get(f"upper_arm_{i}", 0.0) for i in legs]),
            lower_arm=np.array([values[f"lower_arm_{i}a"] for i in legs]),
            leg_angle=np.radians([0.0, 120.0, 240.0]),
        )

    @property
    def directions(self) -> np.ndarray:
        """(3, 3) unit vectors u_i of the legs, one per row."""
        return np.stack([np.cos(self.leg_angle), np.sin(self.leg_angle), np.zeros(3)], axis=1)


def _batch(geom: DeltaGeometry, values: object, what: str, function: str) -> np.ndarray:
    """``values`` as (N, 3) floats, its size checked (``arrays.check_batch``) before any work:
    ``function``'s arrays over N rows (or the geometry's rows, when more) must fit the limits."""
    if not isinstance(geom, DeltaGeometry):
        raise InvalidParameterError(
            "geom", type(geom).__name__, "a closed_form.DeltaGeometry (robot.closed_form() gives one)"
        )
    arr = real_array(values, what, "(3,) or (N, 3)")
    if arr.ndim not in (1, 2) or arr.shape[-1] != 3 or arr.size == 0:
        raise ShapeError(
            f"closed_form.{function}'s {what}", arr.shape, "(3,) or (N, 3) with N >= 1, one column per leg"
        )
    arr = np.atleast_2d(arr)
    geometries = np.shape(geom.base_radius)[0] if np.ndim(geom.base_radius) == 2 else 1
    if geometries > 1 and arr.shape[0] not in (1, geometries):
        raise ShapeError(f"closed_form.{function}'s {what}", arr.shape, f"1 or {geometries} rows (the geometry's rows)")
    rows = max(arr.shape[0], geometries)
    check_batch(rows, 3, f"closed_form.{function}'s {what}", FLOAT * _ROW_FLOATS[function])
    return arr


def _points(geom: DeltaGeometry, p: object, q: np.ndarray, function: str) -> np.ndarray:
    """Platform centres ``p`` given with poses ``q`` (N, 3): (N, 3) finite-shaped floats, one per pose."""
    points = _batch(geom, p, "p", function)
    if points.shape[0] != q.shape[0]:
        raise ShapeError(f"closed_form.{function}'s p", points.shape, f"({q.shape[0]}, 3): one point per pose of q")
    return points


def elbows(geom: DeltaGeometry, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Elbow points B (N, 3, 3) [m] and their derivatives dB_i/dq_i (N, 3, 3)."""
    q = _batch(geom, q, "q", "elbows")
    u = geom.directions[None]  # (1, 3, 3)
    ez = np.array([0.0, 0.0, 1.0])
    hip = geom.base_radius[..., None] * u
    if geom.kind == "revolute":
        c, s = np.cos(q)[..., None], np.sin(q)[..., None]
        arm = geom.upper_arm[..., None]
        b = hip + arm * (c * u - s * ez)
        db = arm * (-s * u - c * ez)
    else:
        b = hip + q[..., None] * ez
        db = np.broadcast_to(ez, b.shape).copy()
    return b, db


def sphere_centres(geom: DeltaGeometry, q: np.ndarray) -> np.ndarray:
    """Centres (N, 3, 3) of the three spheres the platform centre lies on [m]."""
    b, _ = elbows(geom, q)
    out: np.ndarray = b - geom.platform_radius[..., None] * geom.directions[None]
    return out


def forward(geom: DeltaGeometry, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Platform centre (N, 3) [m] and a mask (N,) of poses that assemble.

    Of the two intersections of the spheres the lower one (platform below the elbows) is
    returned; rows that do not assemble are NaN in the position and False in the mask.
    """
    q = _batch(geom, q, "q", "forward")
    c = sphere_centres(geom, q)
    rad = geom.lower_arm
    c1, c2, c3 = c[:, 0], c[:, 1], c[:, 2]
    ex = c2 - c1
    d = np.linalg.norm(ex, axis=1)
    ex = ex / d[:, None]
    v = c3 - c1
    i = np.einsum("ij,ij->i", ex, v)
    ey = v - i[:, None] * ex
    j = np.linalg.norm(ey, axis=1)
    ey = ey / j[:, None]
    ez = np.cross(ex, ey)
    r1, r2, r3 = rad[..., 0], rad[..., 1], rad[..., 2]
    x = (r1**2 - r2**2 + d**2) / (2 * d)
    y = (r1**2 - r3**2 + i**2 + j**2 - 2 * i * x) / (2 * j)
    z2 = r1**2 - x**2 - y**2
    ok = z2 >= 0.0
    z = np.sqrt(np.where(ok, z2, np.nan))
    # ez points up or down depending on the legs' order; take the lower solution
    sign = np.where(ez[:, 2] > 0, -1.0, 1.0)
    p = c1 + x[:, None] * ex + y[:, None] * ey + (sign * z)[:, None] * ez
    return p, ok


def inverse(geom: DeltaGeometry, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Actuated joints (N, 3) [rad or m] that put the platform centre at ``p`` (N, 3), and a mask.

    Revolute input: the elbow-out branch ``theta = atan2(b, a) - acos(K / hypot(a, b))``;
    prismatic input: the carriage above the platform.
    """
    p = _batch(geom, p, "p", "inverse")
    u = geom.directions[None]
    d = p[:, None, :] + ((geom.platform_radius - geom.base_radius)[..., None] * u)  # C_i - hip_i
    if geom.kind == "revolute":
        arm = geom.upper_arm
        a = np.einsum("nij,nij->ni", d, np.broadcast_to(u, d.shape))
        b = -d[..., 2]
        k = (arm**2 + np.einsum("nij,nij->ni", d, d) - geom.lower_arm**2) / (2 * arm)
        rho = np.hypot(a, b)
        ratio = k / rho
        ok = np.abs(ratio) <= 1.0
        q = np.arctan2(b, a) - np.arccos(np.where(ok, ratio, np.nan))
    else:
        horizontal = d[..., 0] ** 2 + d[..., 1] ** 2
        h2 = geom.lower_arm**2 - horizontal
        ok = h2 >= 0.0
        q = d[..., 2] + np.sqrt(np.where(ok, h2, np.nan))
    return q, ok.all(axis=1)


def jacobian(geom: DeltaGeometry, q: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
    """d(platform centre)/d(actuated joints) (N, 3, 3) at poses ``q`` (N, 3).

    From the loop equations ``F_i = |B_i - C_i|^2 - l_i^2 = 0``: with ``A`` the rows
    ``(B_i - C_i)^T`` and ``D = diag((B_i - C_i) . dB_i/dq_i)``, ``dp/dq = A^-1 D``.
    """
    q = _batch(geom, q, "q", "jacobian")
    p = forward(geom, q)[0] if p is None else _points(geom, p, q, "jacobian")
    b, db = elbows(geom, q)
    cpts = p[:, None, :] + geom.platform_radius[..., None] * geom.directions[None]
    a = b - cpts
    diag = np.einsum("nij,nij->ni", a, db)
    return np.linalg.solve(a, diag[..., None] * np.eye(3)[None])


def inverse_jacobian(geom: DeltaGeometry, q: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
    """d(actuated joints)/d(platform centre) (N, 3, 3) at poses ``q`` (N, 3): ``D^-1 A``, the
    inverse of :func:`jacobian` without a matrix inversion (row ``i`` is ``(B_i - C_i)^T`` over
    ``(B_i - C_i) . dB_i/dq_i``); [rad/m] for revolute input, [m/m] for prismatic. Infinite where
    a leg's actuator cannot move the platform (a singular pose)."""
    q = _batch(geom, q, "q", "inverse_jacobian")
    p = forward(geom, q)[0] if p is None else _points(geom, p, q, "inverse_jacobian")
    b, db = elbows(geom, q)
    a = b - (p[:, None, :] + geom.platform_radius[..., None] * geom.directions[None])
    diag = np.einsum("nij,nij->ni", a, db)
    with np.errstate(divide="ignore", invalid="ignore"):
        out: np.ndarray = a / diag[..., None]
        return out


#: per-leg parameters of the closed form, in the column order of :func:`parameter_jacobian`
LEG_PARAMETERS = ("base_radius", "platform_radius", "upper_arm", "lower_arm")


def parameter_jacobian(geom: DeltaGeometry, q: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
    """d(platform centre)/d(per-leg geometry) (N, 3, 4, 3) at poses ``q``, actuators held.

    Axis 2 follows :data:`LEG_PARAMETERS`, axis 3 the legs. From
    ``a_i . dp = a_i . (u_i dR_i + w_i dL_i - u_i dr_i) - l_i dl_i`` with ``a_i = B_i - C_i``
    and ``w_i = dB_i / dL_i`` (zero for prismatic input).
    """
    q = _batch(geom, q, "q", "parameter_jacobian")
    p = forward(geom, q)[0] if p is None else _points(geom, p, q, "parameter_jacobian")
    b, _ = elbows(geom, q)
    u = geom.directions[None]
    a = b - (p[:, None, :] + geom.platform_radius[..., None] * u)  # (N, 3 legs, 3)
    au = np.einsum("nij,nij->ni", a, np.broadcast_to(u, a.shape))
    if geom.kind == "revolute":
        w = np.cos(q)[..., None] * u - np.sin(q)[..., None] * np.array([0.0, 0.0, 1.0])
        aw = np.einsum("nij,nij->ni", a, w)
    else:
        aw = np.zeros_like(au)
    lower = np.broadcast_to(geom.lower_arm, au.shape)
    rhs = np.stack([au, -au, aw, -lower], axis=1)  # (N, 4 params, 3 legs): leg i's equation only
    eye = np.eye(3)
    # column (param, leg j) has right-hand side rhs[:, param, j] in row j only
    full = rhs[:, :, None, :] * eye[None, None, :, :]  # (N, 4, 3 rows, 3 legs)
    sol = np.linalg.solve(a[:, None], full)  # (N, 4, 3 xyz, 3 legs)
    return sol.transpose(0, 2, 1, 3)


def leg_columns(kind: str, name: str) -> list[tuple[str, int]]:
    """Closed-form fields and legs a bundled Delta parameter sets: ``upper_arm_2`` -> [("upper_arm", 1)].

    Shared names set all three legs (``lower_arm`` -> three columns); per-rod names
    (``lower_arm_1a``) have no closed form and raise.
    """
    if not isinstance(name, str):
        raise InvalidParameterError("name", name, "a parameter name (str), such as 'upper_arm_2'")
    radius = "base_radius" if kind == "revolute" else "rail_radius"
    fields = {
        radius: "base_radius",
        "platform_radius": "platform_radius",
        "upper_arm": "upper_arm",
        "lower_arm": "lower_arm",
    }
    stem, _, leg = name.rpartition("_")
    if name in fields:
        return [(fields[name], i) for i in range(3)]
    if stem in fields and leg in ("1", "2", "3"):
        return [(fields[stem], int(leg) - 1)]
    raise InvalidParameterError(
        name,
        name,
        f"no closed-form column; closed-form parameters: {', '.join(fields)} and their per-leg forms _1, _2, _3",
    )


def perturbed(geom: DeltaGeometry, names: list[str], deviations: np.ndarray) -> DeltaGeometry:
    """Geometries (M rows of (M, 3) arrays) with ``deviations`` (M, k) [m] added to the named parameters."""
    if isinstance(names, str) or not isinstance(names, list | tuple):
        raise InvalidParameterError("names", names, "a list of parameter names, such as ['upper_arm_1']")
    deviations = np.atleast_2d(real_array(deviations, "deviations", f"(M, {len(names)})"))
    if deviations.ndim != 2 or deviations.shape[1] != len(names):
        raise ShapeError(
            "closed_form.perturbed's deviations", deviations.shape, f"(M, {len(names)}): one column per name"
        )
    m = deviations.shape[0]
    width = deviations.shape[1]
    check_batch(m, width, "closed_form.perturbed's deviations", FLOAT * (_ROW_FLOATS["perturbed"] + width))
    arrays = {f: np.tile(getattr(geom, f), (m, 1)).astype(float) for f in LEG_PARAMETERS}
    for col, name in enumerate(names):
        for field_name, leg in leg_columns(geom.kind, name):
            arrays[field_name][:, leg] += deviations[:, col]
    return DeltaGeometry(geom.kind, leg_angle=geom.leg_angle, **arrays)


def parameter_columns(geom: DeltaGeometry, names: list[str], g: np.ndarray) -> np.ndarray:
    """(N, 3, k) columns of :func:`parameter_jacobian`'s (N, 3, 4, 3) output for the named parameters."""
    if isinstance(names, str) or not isinstance(names, list | tuple):
        raise InvalidParameterError("names", names, "a list of parameter names, such as ['upper_arm_1']")
    g = real_array(g, "g", "(N, 3, 4, 3)")
    if g.ndim != 4 or g.shape[1:] != (3, len(LEG_PARAMETERS), 3):
        raise ShapeError("closed_form.parameter_columns's g", g.shape, "(N, 3, 4, 3), parameter_jacobian's output")
    out = np.zeros((g.shape[0], 3, len(names)))
    for col, name in enumerate(names):
        for field_name, leg in leg_columns(geom.kind, name):
            out[:, :, col] += g[:, :, LEG_PARAMETERS.index(field_name), leg]
    return out
