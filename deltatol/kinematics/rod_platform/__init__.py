"""Exact, vectorised kinematics of rod-platform (Delta-type) closed-loop models.

A Delta built of two-rod parallelograms is, kinematically, six distance constraints

    |p + R b_k - X_a(k)(q) e_k| = l_k,   k = 1..6,

between an elbow point ``e_k`` carried by actuator ``a(k)`` (a revolute hip or a prismatic
slider hung from the fixed base) and a point ``b_k`` of the platform, whose pose ``(p, R)``
is the unknown. With equal rods and equal spacings ``R`` stays the nominal rotation (the
closed form of :mod:`deltatol.kinematics.closed_form`); otherwise the platform tilts slightly.

The modules, by concept:

- :mod:`.geometry`: :class:`RodPlatform` and the geometry vector;
- :mod:`.recognition`: :func:`extract` reads the geometry from a Pinocchio model by its structure
  (never by the robot's name) and verifies it against Pinocchio's closed-loop FK;
- :mod:`.solve`: :func:`forward` solves the six constraints by Newton over a batch of poses and
  of as-built geometries at once;
- :mod:`.derivatives`: :func:`jacobian` and :func:`geometry_jacobian` differentiate the solution
  implicitly; :func:`pose_frames` for the compiled error models;
- :mod:`.equal_rods`: the equal-rod three-sphere form and the closed form (:func:`closed_form_of`);
- :mod:`.rates`: :func:`parameter_rates` and :func:`perturbed` map description parameters to
  geometries;
- :mod:`.kernels`: the compiled (numba) kernels the kinematics needs.

Pure numpy (Pinocchio only to read the model); SI units; no I/O.
"""

from __future__ import annotations

from deltatol.kinematics.rod_platform.derivatives import PoseFrames, geometry_jacobian, jacobian, pose_frames
from deltatol.kinematics.rod_platform.equal_rods import Spheres, closed_form_of, delta_geometry, spheres
from deltatol.kinematics.rod_platform.geometry import (
    GEOMETRY_BLOCKS,
    N_RODS,
    RodPlatform,
    block_rows,
    displaced,
    geometry_names,
    geometry_vector,
)
from deltatol.kinematics.rod_platform.rates import (
    SPARSE_FROM,
    SPARSE_PROBES,
    SPARSE_SUPPORT,
    ParameterRates,
    parameter_rates,
    perturbed,
    sparse_rows,
)
from deltatol.kinematics.rod_platform.recognition import (
    COINCIDE_TOL,
    VERIFY_TOL,
    Mechanism,
    extract,
    geometry_of,
    why_not,
)
from deltatol.kinematics.rod_platform.solve import MAX_NEWTON, MAX_TILT, RESIDUAL_TOL, forward

__all__ = [
    "COINCIDE_TOL",
    "GEOMETRY_BLOCKS",
    "MAX_NEWTON",
    "MAX_TILT",
    "N_RODS",
    "RESIDUAL_TOL",
    "SPARSE_FROM",
    "SPARSE_PROBES",
    "SPARSE_SUPPORT",
    "VERIFY_TOL",
    "Mechanism",
    "ParameterRates",
    "PoseFrames",
    "RodPlatform",
    "Spheres",
    "block_rows",
    "closed_form_of",
    "delta_geometry",
    "displaced",
    "extract",
    "forward",
    "geometry_jacobian",
    "geometry_names",
    "geometry_of",
    "geometry_vector",
    "jacobian",
    "parameter_rates",
    "perturbed",
    "pose_frames",
    "sparse_rows",
    "spheres",
    "why_not",
]
