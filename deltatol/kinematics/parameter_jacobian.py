"""First-order effect of geometric parameters on the tool frame, on Pinocchio.

A parameter moves placements of the model: joint placements (the URDF joint origins, with
fixed joints merged in) and frame placements (tool frame, loop-closure frames). Their
derivatives are taken once per parameter by differences of the expanded model (exact for
the lengths of these xacros, which enter placements affinely). At an assembled
configuration, a placement change of joint ``j`` by ``(dt, dw)`` in its parent's frame moves
every point ``x`` carried by ``j`` by ``oR_parent dt + (oR_parent dw) x (x - o_j)``; the loop
closures then move the passive joints by ``-Jc_p^-1 dr``. Pure math, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from deltatol.description.structure import build_model
from deltatol.errors import ModelError, UnknownParameterError
from deltatol.kinematics.robot import Robot

_STEP = {"length": 1e-6, "offset": 1e-6, "angle": 1e-5}  # [m], [m], [rad] difference steps
#: a placement difference below this many machine epsilons (of 1 + the coordinates [m], or [rad])
#: is rounding, not a rate: a step of 1e-6 m moves a placement by ~1e9 of them
_ULPS = 64 * float(np.finfo(float).eps)


@dataclass(frozen=True)
class PlacementRates:
    """Derivatives of one parameter's placements: index -> (dt (3,), dw (3,)) per unit."""

    joints: dict[int, tuple[np.ndarray, np.ndarray]]
    frames: dict[int, tuple[np.ndarray, np.ndarray]]


class ParameterJacobian:
    """d(tool pose)/d(parameters) of a robot at its assembled configurations.

    Args:
        robot: the model (its parameter values are the linearisation point).
        names: parameters to differentiate (default: all of the robot's).
    """

    def __init__(self, robot: Robot, names: list[str] | None = None, rates: list[PlacementRates] | None = None) -> None:
        valid = list(robot.parameters)
        self.names = list(names) if names is not None else valid
        for name in self.names:
            if name not in valid:
                raise UnknownParameterError(name, valid, robot.name)
        for closure in robot.closures:
            if closure.kind != "point":
                raise ModelError(f"parameter Jacobians support point closures only, not {closure.name!r}")
        self.robot = robot
        self.rates = rates if rates is not None else [self._rates(name) for name in self.names]
        model = robot.model
        self._tool = robot.solver.tool_frame
        self._tool_joint = model.frames[self._tool].parentJoint
        self._closure_frames = [(model.getFrameId(c.frame_a), model.getFrameId(c.frame_b)) for c in robot.closures]

    def off_chain(self) -> list[str]:
        """The parameters that move no placement the tool depends on: no joint placement on the
        chain from the base to the tool frame (nor, with loop closures, to a closure frame) and
        neither the tool frame's nor a closure frame's placement. They cannot move the tool at
        any pose (a joint origin on another branch, a gripper finger when the tool is the flange)."""
        model = self.robot.model
        frames = {self._tool, *(f for pair in self._closure_frames for f in pair)}
        joints = {j for f in frames for j in model.supports[model.frames[f].parentJoint] if j != 0}
        return [
            name
            for name, rates in zip(self.names, self.rates, strict=True)
            if not (joints & set(rates.joints) or frames & set(rates.frames))
        ]

    def rebind(self, robot: Robot) -> ParameterJacobian:
        """The same parameters on another variant of the model, reusing the placement rates.

        Exact for parameters that enter placements affinely (the bundled lengths); a
        first-order approximation of the rates otherwise.
        """
        return ParameterJacobian(robot, self.names, self.rates)

    def _rates(self, name: str) -> PlacementRates:
        """Placement derivatives of one parameter: a forward difference for lengths and offsets
        (they enter placements affinely in URDF origins, so it is exact up to rounding; the
        studies verify every worst case by an exact re-solve), a central one for angles."""
        robot = self.robot
        kind = robot.description.kind(name)
        step = _STEP[kind]
        value = robot.parameters[name]
        plus = build_model(robot.description.urdf({**robot.overrides, name: value + step}), robot.lock).model
        if kind == "angle":
            minus = build_model(robot.description.urdf({**robot.overrides, name: value - step}), robot.lock).model
            span = 2 * step
        else:
            minus, span = robot.model, step
        if plus.njoints != robot.model.njoints or plus.nframes != robot.model.nframes:
            raise ModelError(f"parameter {name!r} changes the model's structure, not only its geometry")

        def rate(a: pin.SE3, b: pin.SE3) -> tuple[np.ndarray, np.ndarray] | None:
            # a placement the step did not move differs by rounding only (log3 of R R^T of an
            # oblique frame is ~1e-17 rad, which divided by the step would pass as a rate): the
            # test is on the differences, against a few ulps of the coordinates, before dividing
            moved = a.translation - b.translation
            turned = pin.log3(a.rotation @ b.rotation.T)
            scale = 1.0 + max(np.abs(a.translation).max(), np.abs(b.translation).max())
            if np.abs(moved).max() <= _ULPS * scale and np.abs(turned).max() <= _ULPS:
                return None
            return moved / span, turned / span

        joints = {}
        for j in range(1, robot.model.njoints):
            r = rate(plus.jointPlacements[j], minus.jointPlacements[j])
            if r is not None:
                joints[j] = r
        frames = {}
        for f in range(robot.model.nframes):
            r = rate(plus.frames[f].placement, minus.frames[f].placement)
            if r is not None:
                frames[f] = r
        return PlacementRates(joints, frames)

    def direct(self, q: np.ndarray, frame: int) -> tuple[np.ndarray, np.ndarray]:
        """Point and rotation rates (3, k), (3, k) of ``frame`` with all joints held."""
        model, data = self.robot.model, self.robot.data
        pin.forwardKinematics(model, data, q)
        placement = pin.updateFramePlacement(model, data, frame)
        point = placement.translation
        parent_joint = model.frames[frame].parentJoint
        support = set(model.supports[parent_joint])
        dp = np.zeros((3, len(self.names)))
        dr = np.zeros((3, len(self.names)))
        for k, rates in enumerate(self.rates):
            for j, (dt, dw) in rates.joints.items():
                if j not in support:
                    continue
                o_parent = data.oMi[model.parents[j]]
                origin = o_parent.act(model.jointPlacements[j].translation)
                w = o_parent.rotation @ dw
                dp[:, k] += o_parent.rotation @ dt + np.cross(w, point - origin)
                dr[:, k] += w
            if frame in rates.frames:
                dt, dw = rates.frames[frame]
                rot = data.oMi[parent_joint].rotation
                dp[:, k] += rot @ dt
                dr[:, k] += rot @ dw
        return dp, dr

    def at(self, q: np.ndarray) -> np.ndarray:
        """(6, k) rates of the tool frame at an assembled full configuration ``q``.

        Rows 0-2: tool point [m per parameter unit]; rows 3-5: tool rotation (world-aligned)
        [rad per parameter unit]; actuated joints held, loops kept closed.
        """
        dp, dr = self.direct(q, self._tool)
        out = np.vstack([dp, dr])
        solver = self.robot.solver
        if not solver.constraints:
            return out
        rows = []
        for (fa, fb), cm in zip(self._closure_frames, solver.constraints, strict=True):
            pa, _ = self.direct(q, fa)
            pb, _ = self.direct(q, fb)
            rot_a = self.robot.data.oMf[fa].rotation
            rows.append(rot_a.T @ (pb - pa))
            del cm
        dres = np.vstack(rows)
        _, jc = solver.closure(q)
        pin.computeJointJacobians(self.robot.model, self.robot.data, q)
        _, jf = solver._tool_after_fk()
        dq_p = -np.linalg.solve(jc[:, solver.passive_idx], dres)
        total: np.ndarray = out + jf[:, solver.passive_idx] @ dq_p
        return total
