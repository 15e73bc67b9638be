"""A description's nominal (default-parameter) closed-loop model assembled at home.

Variants of a closed-loop robot are assembled on the branch of their nominal model
(:mod:`deltatol.kinematics.branch`); the nominal model is built and assembled once per
description, tool frame and lock, in a bounded cache (:func:`nominal_assembly`).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from deltatol.description.models import Description
from deltatol.description.structure import (
    LoopClosure,
    actuated_joints,
    build_model,
    constraint_models,
    parse_closures,
    tool_frame_id,
)
from deltatol.errors import ModelError
from deltatol.kinematics.assembly import same_structure
from deltatol.kinematics.loop_solver import LoopSolver
from deltatol.rotations import angle_between

TRANSLATIONAL_TOL = 1e-9  # [rad per joint unit] angular closed-loop Jacobian taken as zero
#: nominal models kept built (one per description, tool frame and lock in use)
CACHE_SIZE = 32


@dataclass(frozen=True)
class Nominal:
    """A description's nominal (default-parameter) model assembled at home: the branch variants follow."""

    urdf: str
    model: pin.Model
    closures: list[LoopClosure]
    actuated: list[str]
    home: np.ndarray
    rotation: np.ndarray  # tool frame at home
    translational: bool  # the tool frame keeps its orientation (closed-loop Jacobian has no angular part)
    solver: LoopSolver | None = None  # on ``model``

    def matches(self, model: pin.Model, closures: list[LoopClosure], actuated: list[str]) -> bool:
        """True when ``model`` (with its ``closures`` and ``actuated`` joints) differs from this one in
        placements only."""
        return self.closures == closures and self.actuated == actuated and same_structure(self.model, model)


def nominal_assembly(description: Description, tool_frame: str, lock: Mapping[str, float | str]) -> Nominal | None:
    """The nominal model of ``description`` assembled at home (cached); None if it has no closures or fails."""
    return _build_nominal(description.urdf({}), tool_frame, tuple(sorted(lock.items())))


@functools.lru_cache(maxsize=CACHE_SIZE)
def _build_nominal(urdf: str, tool_frame: str, lock_items: tuple[tuple[str, float | str], ...]) -> Nominal | None:
    """The nominal model of ``urdf`` assembled at home, or None (a pure function of its arguments)."""
    lock = dict(lock_items)
    try:
        built = build_model(urdf, lock)
        model = built.model
        closures = parse_closures(urdf)
        tool = tool_frame_id(model, urdf, tool_frame)
        actuated = actuated_joints(built, urdf, tool, bool(closures))
        solver = LoopSolver(model, constraint_models(model, closures), actuated, tool)
    except (RuntimeError, ValueError, ModelError):
        return None
    if not closures:
        return None
    q = pin.neutral(model)
    q[solver.actuated_idx] = np.clip(0.0, solver.lower, solver.upper)
    home, report = solver.assemble_from_scratch(q)
    if not report.ok:
        return None
    rotation = solver.tool_pose(home).rotation.copy()
    # translational when the tool frame does not turn at home nor at a few poses around it
    translational = bool(np.abs(solver.loop_jacobian(home)[3:]).max() < TRANSLATIONAL_TOL)
    span = solver.upper - solver.lower
    for k in range(len(actuated)):
        if not translational:
            break
        qa = home[solver.actuated_idx].copy()
        qa[k] = np.clip(qa[k] + 0.25 * span[k], solver.lower[k], solver.upper[k])
        probe, probe_report = solver.move_actuators(home, qa)
        if probe_report.ok:
            turned = angle_between(rotation, solver.tool_pose(probe).rotation)
            translational = turned < 1e-9 and np.abs(solver.loop_jacobian(probe)[3:]).max() < TRANSLATIONAL_TOL
    return Nominal(urdf, model, closures, actuated, home, rotation, translational, solver)
