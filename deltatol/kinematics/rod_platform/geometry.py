"""The geometry of a rod-platform (Delta-type) mechanism and its geometry vector.

:class:`RodPlatform` holds the numbers (batched or not); :func:`geometry_vector` and
:func:`displaced` map it to and from the flat vector the error models differentiate against.
Pure numpy; SI units (m, rad).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from deltatol.errors import ModelError

N_RODS = 6
#: blocks of the geometry vector, in order (base rotations as world rotation increments)
GEOMETRY_BLOCKS = ("elbow", "platform_point", "length", "base_translation", "base_rotation", "tool")


@dataclass(frozen=True)
class RodPlatform:
    """Geometry of a rod-platform mechanism [m, rad]; float arrays may carry leading batch axes.

    Attributes:
        base_rotation: (..., A, 3, 3) rotation of each actuator's joint frame at q = 0 (world).
        base_translation: (..., A, 3) origin of each actuator's joint frame (world) [m].
        axis: (A, 3) actuator axis in its joint frame (unit).
        prismatic: (A,) True for a prismatic actuator (else revolute about ``axis`` through the origin).
        rod_actuator: (6,) actuator index of each rod.
        elbow: (..., 6, 3) each rod's elbow point in its actuator's joint (child) frame [m].
        platform_point: (..., 6, 3) each rod's far end in the platform frame [m].
        length: (..., 6) rod lengths, elbow to far end [m].
        tool: (..., 3) the tool point in the platform frame [m].
        rotation0: (3, 3) nominal platform rotation at home (world).
        branch: +1 or -1: side of the plane of the three actuators' sphere centres the platform
            lies on at home (used for the start guess and to reject the mirror assembly).
        rod_names: which closure (or ``platform``) each rod is.
        actuator_names: the actuated joints, in ``q``'s column order.
    """

    base_rotation: np.ndarray
    base_translation: np.ndarray
    axis: np.ndarray
    prismatic: np.ndarray
    rod_actuator: np.ndarray
    elbow: np.ndarray
    platform_point: np.ndarray
    length: np.ndarray
    tool: np.ndarray
    rotation0: np.ndarray
    branch: float = -1.0
    rod_names: tuple[str, ...] = ()
    actuator_names: tuple[str, ...] = ()

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Leading batch axes of the geometry arrays (``()`` for one geometry)."""
        return tuple(self.length.shape[:-1])

    @property
    def n_actuated(self) -> int:
        return int(self.axis.shape[0])

    @property
    def size(self) -> int:
        """Length of the geometry vector (:func:`geometry_vector`)."""
        return sum(int(np.prod(s)) for s in _block_shapes(self).values())

    def __getitem__(self, index: object) -> RodPlatform:
        """One geometry (or a sub-batch) of a batch."""
        if not self.batch_shape:
            raise IndexError("not a batch of geometries")
        return replace(self, **{f: getattr(self, f)[index] for f in _BATCHED})


_BATCHED = ("base_rotation", "base_translation", "elbow", "platform_point", "length", "tool")


def block_rows(geom: RodPlatform, block: str) -> slice:
    """The rows of :func:`geometry_vector` that hold ``block`` (one of ``GEOMETRY_BLOCKS``)."""
    start = 0
    for name, shape in _block_shapes(geom).items():
        size = int(np.prod(shape))
        if name == block:
            return slice(start, start + size)
        start += size
    raise ModelError(f"unknown geometry block {block!r}; the blocks are {', '.join(GEOMETRY_BLOCKS)}")


def _block_shapes(geom: RodPlatform) -> dict[str, tuple[int, ...]]:
    a = geom.n_actuated
    return {
        "elbow": (N_RODS, 3),
        "platform_point": (N_RODS, 3),
        "length": (N_RODS,),
        "base_translation": (a, 3),
        "base_rotation": (a, 3),
        "tool": (3,),
    }


def geometry_names(geom: RodPlatform) -> list[str]:
    """Names of the geometry vector's entries, e.g. ``elbow[2].x``, ``base_rotation[0].z``."""
    names = []
    for block, shape in _block_shapes(geom).items():
        if len(shape) == 1 and block != "tool":
            names += [f"{block}[{i}]" for i in range(shape[0])]
        elif block == "tool":
            names += [f"tool.{c}" for c in "xyz"]
        else:
            names += [f"{block}[{i}].{c}" for i in range(shape[0]) for c in "xyz"]
    return names


def _rodrigues(w: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of rotation vectors ``w`` (..., 3)."""
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    k = _skew(w)
    out: np.ndarray = np.eye(3) + a * k + b * (k @ k)
    return out


def _skew(w: np.ndarray) -> np.ndarray:
    out = np.zeros((*w.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -w[..., 2], w[..., 1]
    out[..., 1, 0], out[..., 1, 2] = w[..., 2], -w[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -w[..., 1], w[..., 0]
    return out


def _rotation_angle(r: np.ndarray) -> np.ndarray:
    out: np.ndarray = np.arccos(np.clip((np.trace(r, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0))
    return out


def _as_batch(geom: RodPlatform) -> tuple[RodPlatform, tuple[int, ...]]:
    shape = geom.batch_shape
    flat = {f: getattr(geom, f).reshape(-1, *getattr(geom, f).shape[len(shape) :]) for f in _BATCHED}
    return replace(geom, **flat), shape


def geometry_vector(geom: RodPlatform) -> np.ndarray:
    """(S..., m) the geometry's numbers (base rotations as zero increments), :func:`geometry_names` order."""
    shape = geom.batch_shape
    parts = []
    for block in GEOMETRY_BLOCKS:
        if block == "base_rotation":
            parts.append(np.zeros((*shape, 3 * geom.n_actuated)))
        else:
            parts.append(getattr(geom, block).reshape(*shape, -1))
    return np.concatenate(parts, axis=-1)


def displaced(geom: RodPlatform, delta: np.ndarray) -> RodPlatform:
    """Geometries (M batch) with geometry-vector changes ``delta`` (M, m) applied to one geometry."""
    if geom.batch_shape:
        raise ModelError("displaced() takes one geometry, not a batch")
    delta = np.atleast_2d(delta)
    m = delta.shape[0]
    out: dict[str, Any] = {}
    col = 0
    for block, shape in _block_shapes(geom).items():
        size = int(np.prod(shape))
        part = delta[:, col : col + size].reshape(m, *shape)
        col += size
        if block == "base_rotation":
            out[block] = _rodrigues(part) @ geom.base_rotation[None]
        else:
            out[block] = getattr(geom, block)[None] + part
    return replace(geom, **out)
