"""The equal-rod link of the rod-platform geometry: its three-sphere form and the closed form
(:class:`deltatol.kinematics.closed_form.DeltaGeometry`) of a Delta. SI units.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from deltatol.errors import ClosedFormError, ModelError
from deltatol.kinematics.closed_form import DeltaGeometry
from deltatol.kinematics.rod_platform.geometry import RodPlatform
from deltatol.kinematics.rod_platform.recognition import _UNVERIFIABLE, Mechanism, extract, why_not
from deltatol.kinematics.rod_platform.solve import _arms, _groups


@dataclass(frozen=True)
class Spheres:
    """The three-sphere form of a batch of geometries whose legs are parallelograms of equal
    rods: at a pose the platform keeps ``rotation0`` and its origin is at distance ``radius[a]``
    from ``W[a] + c U[a] + s V[a]`` (``c, s = cos q_a, sin q_a``, or ``q_a, 0`` when prismatic).

    Attributes:
        w, u, v: (B, 3, 3) per actuator [m].
        radius: (B, 3) rod length per actuator [m].
        tool: (B, 3) the tool offset from the platform origin, world [m].
    """

    w: np.ndarray
    u: np.ndarray
    v: np.ndarray
    radius: np.ndarray
    tool: np.ndarray


def spheres(geom: RodPlatform, tol: float = 1e-12) -> Spheres | None:
    """The three-sphere form of a batch (B) of geometries, or None where some leg is not a
    parallelogram of equal rods (each rod's ``E_k - R0 b_k`` and length the same as its
    actuator's other rods, to ``tol`` [m] per metre of the longest rod)."""
    groups = _groups(geom)
    if groups is None or len({g.size for g in groups}) != 1:
        return None
    arms = _arms(geom)
    rb = np.einsum("ij,bkj->bki", geom.rotation0, geom.platform_point)
    scale = tol * max(1.0, float(np.abs(geom.length).max()))
    parts = []
    for vec in (arms.w - rb, arms.u, arms.v, geom.length[..., None]):
        per_leg = np.stack([vec[:, g] for g in groups], axis=1)  # (B, 3, rods, d)
        if np.abs(per_leg - per_leg[:, :, :1]).max() > scale:
            return None
        parts.append(per_leg[:, :, 0])
    w, u, v, radius = parts
    tool = np.einsum("ij,bj->bi", geom.rotation0, geom.tool)
    return Spheres(w, u, v, radius[..., 0], tool)


def delta_geometry(geom: RodPlatform, tol: float = 1e-12) -> DeltaGeometry:
    """The equal-rod closed form (:class:`DeltaGeometry`) of a rod-platform geometry.

    Needs three actuators of one kind with two rods each, legs laid out as the closed form
    assumes (revolute: hip at ``R_i u_i`` in the base plane, axis along the leg's tangent,
    elbows at ``L_i`` along the arm, symmetric about it; prismatic: vertical rails at
    ``R_i u_i``), equal rods in each leg whose platform points are the elbows' offsets, and
    platform points in the tool's plane at ``r_i u_i`` from the tool point.

    Raises:
        ClosedFormError: the geometry has none (names why).
    """
    if geom.batch_shape:
        raise ModelError("delta_geometry() takes one geometry, not a batch")
    groups = _groups(geom)
    if groups is None or any(g.size != 2 for g in groups):
        raise ClosedFormError("the closed form needs three actuators with two rods each")
    kinds = set(geom.prismatic.tolist())
    if len(kinds) != 1:
        raise ClosedFormError("the closed form needs actuators of one kind")
    kind = "prismatic" if geom.prismatic[0] else "revolute"
    ez = np.array([0.0, 0.0, 1.0])
    base_r, plat_r, upper, lower, phis = [], [], [], [], []
    world_b = (geom.platform_point - geom.tool) @ geom.rotation0.T  # tool -> platform points, world
    for a, (ka, kb) in enumerate(groups):  # unequal rods first: they also tilt the home platform
        la, lb = geom.length[ka], geom.length[kb]
        if abs(la - lb) > tol:
            raise ClosedFormError(
                f"the closed form needs equal rods; rods {geom.rod_names[ka]} and {geom.rod_names[kb]} of "
                f"{geom.actuator_names[a]} are {la!r} and {lb!r} m"
            )
    for a, (ka, kb) in enumerate(groups):
        la = geom.length[ka]
        rot, hip = geom.base_rotation[a], geom.base_translation[a]
        mid = (geom.elbow[ka] + geom.elbow[kb]) / 2
        half = (geom.elbow[ka] - geom.elbow[kb]) / 2
        if kind == "revolute":
            phi = np.arctan2(hip[1], hip[0])
            u = np.array([np.cos(phi), np.sin(phi), 0.0])
            tangent = np.cross(ez, u)
            checks = {
                "hip off the base plane": abs(hip[2]),
                "hip axis not along the leg's tangent": np.abs(rot @ geom.axis[a] - tangent).max(),
                "arm not along the leg": np.abs(rot @ mid - np.linalg.norm(mid) * u).max(),
                "rods not spaced along the hip axis": np.abs(np.cross(rot @ half, tangent)).max(),
            }
            radius, arm = float(np.linalg.norm(hip[:2])), float(np.linalg.norm(mid))
        else:
            elbow0 = hip + rot @ mid
            phi = np.arctan2(elbow0[1], elbow0[0])
            u = np.array([np.cos(phi), np.sin(phi), 0.0])
            checks = {
                "elbow off the base plane at q = 0": abs(elbow0[2]),
                "rail not vertical": np.abs(rot @ geom.axis[a] - ez).max(),
            }
            radius, arm = float(np.linalg.norm(elbow0[:2])), 0.0
        pmid = (world_b[ka] + world_b[kb]) / 2
        checks["platform points off the tool's plane"] = abs(pmid[2])
        checks["platform point not along the leg"] = np.abs(pmid - np.dot(pmid, u) * u).max()
        checks["platform points not offset as the elbows"] = np.abs((world_b[ka] - world_b[kb]) / 2 - rot @ half).max()
        bad = [what for what, gap in checks.items() if gap > tol]
        if bad:
            raise ClosedFormError(f"leg of {geom.actuator_names[a]}: {', '.join(bad)}")
        base_r.append(radius)
        plat_r.append(float(np.dot(pmid, u)))
        upper.append(arm)
        lower.append(float(la))
        phis.append(phi)
    return DeltaGeometry(
        kind=kind,
        base_radius=np.array(base_r),
        platform_radius=np.array(plat_r),
        upper_arm=np.array(upper),
        lower_arm=np.array(lower),
        leg_angle=np.mod(np.array(phis), 2 * np.pi),
    )


def closed_form_of(robot: Mechanism) -> DeltaGeometry:
    """The closed-form geometry of a robot whose structure is a three-leg parallelogram Delta.

    The geometry is the verified one of :func:`extract`; when the only reason it has none is
    that Pinocchio's assembly sits on another branch at every check pose (far-from-nominal
    variants), the structural reading is used unverified: the closed form is a solver of its own.

    Raises:
        ClosedFormError: not a rod-platform model, or one without a closed form (names why).
    """
    geom = extract(robot)
    if geom is None and why_not(robot).startswith(_UNVERIFIABLE):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            geom = extract(robot, verify=False)
    if geom is None:
        raise ClosedFormError(f"{robot.name} is not a rod-platform (Delta-type) model: {why_not(robot)}")
    try:
        return delta_geometry(geom)
    except ClosedFormError as exc:
        raise ClosedFormError(f"{robot.name}: {exc.detail}") from None
