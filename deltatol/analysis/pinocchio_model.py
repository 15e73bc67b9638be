"""The error model of any serial robot on Pinocchio: as-built variants by edited placements.

A parameter moves placements of the model (joint placements, frame placements). Its rate
(``ParameterJacobian``'s placement derivatives) is turned into a twist ``xi`` in the parent
frame, and an as-built model's placement is ``exp6(d_1 xi_1) exp6(d_2 xi_2) ... M0``: exact
for parameters that move placements along one-parameter subgroups (a length along an axis,
an angle about an axis) composed in the description's order (for joint origins: the
translation, then yaw, pitch and roll, as URDF's ``Rz Ry Rx`` nests them). Whether that holds is checked once,
against the description expanded at the box's extremes (``exactness``); where it does not,
the results are labelled first-order geometry. No xacro expansion happens per variant.

The poses are swept by compiled kernels (``serial_kernels``) over the tool's chain: the
nominal joint placements, the joints' motions at the poses (closed form for revolute and
prismatic joints, Pinocchio's for any other joint) and the parameter twists. The as-built
errors are the forward kinematics of the edited placements, each tabulated once per call
where the deviations allow it (the same samples at every pose, or the corners of a box), and
the remainder bound is closed form (second-order terms bounded per component, the rest by
norms; see ``serial_kernels._remainder``). Nothing is cached between calls but the
check of a box's exactness and its mismatches, pure functions of the box.
Pure math, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from deltatol.analysis import serial_exact as as_built
from deltatol.analysis import serial_kernels as kernels
from deltatol.analysis.error_model import REMAINDER_FLOOR
from deltatol.description.structure import build_model, parse_joints
from deltatol.errors import ModelError
from deltatol.kinematics.parameter_jacobian import ParameterJacobian
from deltatol.kinematics.robot import Robot

#: an edited placement this close to the expanded model's counts as exact [m, rad]
EXACT_TOLERANCE = 1e-12
#: a placement whose parameters all take two values (a box's corners) is tabulated over the
#: 2^n combinations up to this many parameters; beyond, each variant is computed in turn
CORNER_TABLE_PARAMETERS = 12
#: variants of a pose computed side by side (vectorised) in the exact errors
LANES = 16
#: the inexactness bound expands the description at every combination of the bounds of the
#: parameters that share placements, up to this many parameters in one such group (2^n expansions)
INEXACT_GROUP_PARAMETERS = 6
#: a bound of the rotation vector's stretch by the log map at the tools' rotation errors
ROTATION_VECTOR_FACTOR = 1.01

#: Pinocchio joint models the kernels move in closed form: kind (see ``serial_kernels``), axis
_REVOLUTE = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}
_PRISMATIC = {"JointModelPX": 0, "JointModelPY": 1, "JointModelPZ": 2}


@dataclass(frozen=True)
class _Edit:
    """The twists (k, 6) of the parameters on one placement, and its nominal value."""

    index: int
    twists: np.ndarray
    nominal: pin.SE3


@dataclass(frozen=True)
class _Joint:
    """How a chain joint moves: ``revolute`` or ``prismatic`` along a unit ``axis`` (its
    frame), or ``other`` (Pinocchio's motion); ``column`` of the actuated joints, or -1 (held
    at ``home``)."""

    joint: int
    motion: str
    axis: np.ndarray
    kind: int
    column: int
    home: float


#: the chain arguments of the kernels: placements, poses, joint types, kinds, axes, columns,
#: home values and the given motions (see ``serial_kernels``)
_ChainArguments = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


class PinocchioErrorModel:
    """Tool-point error of as-built variants of a serial ``robot`` (no closed loops).

    Args:
        robot: the nominal model.
        names: the toleranced parameters.
    """

    def __init__(self, robot: Robot, names: list[str]) -> None:
        if robot.is_closed_loop:
            raise ModelError("the Pinocchio error model edits a serial chain; a closed loop needs the loop solver")
        self.robot = robot
        self.names = list(names)
        self.jacobian = ParameterJacobian(robot, self.names)
        model = robot.model
        self._model = model.copy()
        self._tool = robot.solver.tool_frame
        self._order = _composition_order(robot, self.names)
        self._joint_edits = self._edits(model.jointPlacements, "joints")
        self._frame_edits = self._edits([f.placement for f in model.frames], "frames")
        self._actuated = np.asarray(robot.solver.actuated_idx)
        self._home = robot.home.copy()
        self._exactness: dict[tuple[bytes, bytes], list[str]] = {}
        self._mismatches: dict[tuple[bytes, bytes], tuple[np.ndarray, np.ndarray]] = {}
        self._chain_arrays()

    def _edits(self, placements: object, kind: str) -> list[_Edit]:
        by_index: dict[int, np.ndarray] = {}
        for k, rates in enumerate(self.jacobian.rates):
            for index, (dt, dw) in getattr(rates, kind).items():
                nominal = placements[index]  # type: ignore[index]
                twist = by_index.setdefault(index, np.zeros((len(self.names), 6)))
                twist[k, :3] = dt - np.cross(dw, nominal.translation)  # linear part of the left twist
                twist[k, 3:] = dw
        return [_Edit(i, t, placements[i].copy()) for i, t in sorted(by_index.items())]  # type: ignore[index]

    def _chain_arrays(self) -> None:
        """The tool's chain as the kernels take it: placements, joints, terms, per-placement edits."""
        model = self.robot.model
        tool_joint = model.frames[self._tool].parentJoint
        chain = [j for j in model.supports[tool_joint] if j != 0]
        self._joints = [self._joint(j) for j in chain]
        self._placements = np.stack(
            [_row(model.jointPlacements[j]) for j in chain] + [_row(model.frames[self._tool].placement)]
        )
        types = {"revolute": kernels.REVOLUTE, "prismatic": kernels.PRISMATIC, "other": kernels.GIVEN}
        self._joint_type = np.array([types[j.motion] for j in self._joints], dtype=np.int64)
        self._kinds = np.array([j.kind for j in self._joints], dtype=np.int64)
        self._axis = np.array([j.axis for j in self._joints]).reshape(len(chain), 3)
        self._column = np.array([j.column for j in self._joints], dtype=np.int64)
        self._joint_home = np.array([j.home for j in self._joints])
        # each placement's parameters in composition order (leftmost first), with their twists
        edits: list[list[tuple[int, np.ndarray]]] = [[] for _ in range(len(chain) + 1)]
        where = {j: e for e, j in enumerate(chain)}
        for edit in self._joint_edits:
            if edit.index in where:
                edits[where[edit.index]] = [(k, edit.twists[k]) for k in self._order if edit.twists[k].any()]
        for edit in self._frame_edits:
            if edit.index == self._tool:
                edits[len(chain)] = [(k, edit.twists[k]) for k in self._order if edit.twists[k].any()]
        widest = max(1, max(len(e) for e in edits))
        self._count = np.array([len(e) for e in edits], dtype=np.int64)
        self._params = np.zeros((len(edits), widest), dtype=np.int64)
        self._twists = np.zeros((len(edits), widest, 6))
        for e, items in enumerate(edits):
            for i, (k, twist) in enumerate(items):
                self._params[e, i] = k
                self._twists[e, i] = twist
        terms = [(e, k, twist) for e, items in enumerate(edits) for k, twist in items]
        self._term_place = np.array([t[0] for t in terms], dtype=np.int64)
        self._term_param = np.array([t[1] for t in terms], dtype=np.int64)
        self._term_twist = np.array([t[2] for t in terms]).reshape(len(terms), 6)

    def _joint(self, j: int) -> _Joint:
        model = self.robot.model
        joint = model.joints[j]
        name = joint.shortname()
        columns = {int(i): c for c, i in enumerate(self._actuated)}
        column = columns.get(joint.idx_q, -1) if joint.nq == 1 else -1
        home = float(self._home[joint.idx_q]) if joint.nq == 1 else 0.0
        if joint.nq == 1 and joint.nv == 1 and name in _REVOLUTE:
            return _Joint(j, "revolute", np.eye(3)[_REVOLUTE[name]], _REVOLUTE[name], column, home)
        if joint.nq == 1 and joint.nv == 1 and name in _PRISMATIC:
            return _Joint(j, "prismatic", np.eye(3)[_PRISMATIC[name]], 3, column, home)
        if joint.nq == 1 and joint.nv == 1 and name in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
            axis = np.asarray(joint.extract().axis, dtype=float)
            motion = "revolute" if "Revolute" in name else "prismatic"
            return _Joint(j, motion, axis / np.linalg.norm(axis), 3, column, home)
        return _Joint(j, "other", np.zeros(3), 3, -1, 0.0)

    # ------------------------------------------------------------------ per pose
    def _chain(self, q: np.ndarray) -> _ChainArguments:
        """The kernels' chain arguments at poses ``q`` (N, n): placements, poses, joints."""
        q = np.ascontiguousarray(q, dtype=float).reshape(-1, len(self._actuated))
        given = np.zeros((1, len(self._joints), 12))
        others = [e for e, j in enumerate(self._joints) if j.motion == "other"]
        if others:  # any other joint: its motion from Pinocchio, pose by pose
            given = np.zeros((len(q), len(self._joints), 12))
            model, data = self.robot.model, self.robot.model.createData()
            full = self._home.copy()
            for i, qa in enumerate(q):
                full[self._actuated] = qa
                pin.forwardKinematics(model, data, full)
                for e in others:
                    j = self._joints[e].joint
                    given[i, e] = _row(model.jointPlacements[j].actInv(data.liMi[j]))
        return (
            self._placements,
            q,
            self._joint_type,
            self._kinds,
            self._axis,
            self._column,
            self._joint_home,
            given,
        )

    def linear(self, q: np.ndarray) -> np.ndarray:
        """(N, 6, k) d(tool point [m], tool rotation [rad]) / d parameters at poses ``q`` (N, n)."""
        return kernels.linear(self._chain(q), self._term_place, self._term_param, self._term_twist, len(self.names))

    def exact(self, q: np.ndarray, deviations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, M, 6) tool errors (point [m], rotation vector [rad]) of the variants ``deviations`` (N, M, k).

        Each as-built placement comes from a table built once per call where the deviations
        allow: the same M deviation vectors at every pose (a broadcast array, as Monte Carlo
        passes them: M placements each), or each parameter at one of two values (a box's
        corners: 2^n placements for n parameters on a placement); otherwise it is computed
        for each variant.
        """
        dev = np.asarray(deviations, dtype=float)
        n, m, k = dev.shape
        chain = self._chain(q)
        if n == 0 or m == 0:
            return np.zeros((n, m, 6)), np.ones((n, m), dtype=bool)
        places = len(self._count)
        lanes = min(LANES, m)
        mode = np.full(places, as_built.NOMINAL, dtype=np.int64)
        tables: list[np.ndarray] = []
        low = high = np.zeros(k)
        shared = n == 1 or dev.strides[0] == 0
        if not shared:
            dev = np.ascontiguousarray(dev)
            low, high, two = as_built.two_values(dev)
        for e in range(places):
            count = int(self._count[e])
            params, twists = self._params[e, :count], self._twists[e, :count]
            if count == 0:
                continue
            if shared:
                mode[e] = as_built.BY_SAMPLE
                padded = -(-m // lanes) * lanes  # whole groups of lanes: the last variant repeated
                values = dev[0][np.minimum(np.arange(padded), m - 1)][:, params]
            elif two[params].all() and count <= CORNER_TABLE_PARAMETERS:
                mode[e] = as_built.BY_CORNER
                tables.append(as_built.corner_table(self._placements[e], twists, low[params], high[params]))
                continue
            else:
                mode[e] = as_built.DIRECT
                continue
            tables.append(as_built.edited_table(self._placements[e], twists, np.ascontiguousarray(values)))
        sizes = [len(t) for t in tables]
        offset = np.zeros(places, dtype=np.int64)  # each tabulated placement's first row
        offset[np.isin(mode, (as_built.BY_SAMPLE, as_built.BY_CORNER))] = np.cumsum([0, *sizes[:-1]])
        rows = np.concatenate(tables) if tables else np.zeros((1, 12))
        errors = as_built.exact(
            chain,
            rows,
            np.ascontiguousarray(rows.T),
            offset,
            mode,
            self._params,
            self._twists,
            self._count,
            low,
            high,
            np.zeros((1, 1, k)) if shared else dev,
            samples=m,
            lanes=lanes,
        )
        return errors, np.ones((n, m), dtype=bool)

    def tool_points(self, q: np.ndarray) -> np.ndarray:
        """(N, 3) nominal tool points [m]."""
        return kernels.tool_poses(self._chain(q))[:, 3::4]

    def remainder(
        self, q: np.ndarray, centre: np.ndarray, half_width: np.ndarray, rotation: bool = False
    ) -> np.ndarray:
        """(N,) bound of ``|exact - linear|`` of the tool point over the box [m] (with
        ``rotation``: of the tool's rotation vector [rad]).

        The tool is ``prod_t exp(d_t zeta_t)`` applied to the nominal one, ``zeta_t`` the
        parameter twists in the world at the pose. The bound is rigorous, with no safety
        factor: the second-order terms (``w_t x u_s`` for the point, ``w_t x w_s`` for the
        rotation, ``w`` the turns and ``u`` the first-order moves of the tool point) bounded
        per component over the box's reach ``|centre| + half_width`` from nominal, the higher
        orders by norms (``serial_kernels._remainder``), plus the floor for rounding. Lengths
        alone (no turns) give the floor: the tool point is affine in them.
        """
        reach = np.abs(np.asarray(centre, dtype=float)) + np.asarray(half_width, dtype=float)
        bound = kernels.remainder(
            self._chain(q),
            self._term_place,
            self._term_param,
            self._term_twist,
            reach,
            rotation,
        )
        floored: np.ndarray = bound + REMAINDER_FLOOR
        return floored

    # ------------------------------------------------------------------ checks
    def _edited(self, edit: _Edit, deviation: np.ndarray) -> pin.SE3:
        placement = edit.nominal
        for k in reversed(self._order):  # the first in the order ends up leftmost
            if deviation[k] != 0.0 and edit.twists[k].any():
                placement = pin.exp6(pin.Motion(edit.twists[k] * deviation[k])) * placement
        return placement

    def _apply(self, deviation: np.ndarray) -> None:
        """Edit the private model copy's placements to the as-built variant ``deviation``."""
        for edit in self._joint_edits:
            self._model.jointPlacements[edit.index] = self._edited(edit, deviation)
        for edit in self._frame_edits:
            frame = self._model.frames[edit.index]
            frame.placement = self._edited(edit, deviation)
            self._model.frames[edit.index] = frame

    def _mismatch(self, deviation: np.ndarray) -> float:
        """Largest difference [m, rad] between the edited placements of ``deviation`` and the
        description expanded with it."""
        robot = self.robot
        nominal = robot.parameters
        values = {
            **robot.overrides,
            **{n: nominal[n] + float(v) for n, v in zip(self.names, deviation, strict=True) if v != 0.0},
        }
        expanded = build_model(robot.description.urdf(values), robot.lock).model
        self._apply(deviation)
        pairs = [(expanded.jointPlacements[e.index], self._model.jointPlacements[e.index]) for e in self._joint_edits]
        pairs += [
            (expanded.frames[e.index].placement, self._model.frames[e.index].placement) for e in self._frame_edits
        ]
        worst = max((_distance(a, b) for a, b in pairs), default=0.0)
        self._apply(np.zeros(len(self.names)))
        return worst

    def cannot_rotate(self) -> str | None:
        """Why the tool's rotation is unchanged by every toleranced parameter, or None.

        An as-built placement is ``exp6(d_1 xi_1) ... M0``: where every parameter twist on the
        tool's chain has a zero rotation part (its placement rates turn nothing, ``dw == 0``:
        lengths along an axis), each factor is a pure translation, so no joint frame on the
        chain turns and the tool's rotation error is exactly 0 at every pose and deviation.
        """
        if self._term_twist.size and np.any(self._term_twist[:, 3:]):
            return None
        return (
            "0 at every pose: no toleranced parameter turns a placement on the tool's chain "
            "(each placement rate's rotation part is 0, a translation only)"
        )

    def inert(self) -> list[str]:
        """The parameters off the chain from the base to the tool frame: they cannot move the tool."""
        return self.jacobian.off_chain()

    def exactness(self, lower: np.ndarray, upper: np.ndarray) -> list[str]:
        """Parameters whose edited placements differ from the expanded description.

        Each parameter alone at its lower and upper bound, and all at once at each, are
        expanded from the description and compared with the edits (``EXACT_TOLERANCE``).
        Parameters that move disjoint sets of placements are first expanded together (one
        description per set and bound: each placement then sees one of them alone); only
        where such a set differs is each of its parameters expanded alone.
        """
        key = (np.asarray(lower, dtype=float).tobytes(), np.asarray(upper, dtype=float).tobytes())
        if key not in self._exactness:  # a pure function of the box: the analysis asks twice
            self._exactness[key] = self._inexact(lower, upper)
        return list(self._exactness[key])

    def _inexact(self, lower: np.ndarray, upper: np.ndarray) -> list[str]:
        inexact: list[str] = []
        for group in self._disjoint_groups():
            for bound in (lower, upper):
                d = np.zeros(len(self.names))
                d[group] = bound[group]
                if not np.any(d) or self._mismatch(d) <= EXACT_TOLERANCE:
                    continue
                for k in group:
                    alone = np.zeros(len(self.names))
                    alone[k] = bound[k]
                    if self.names[k] not in inexact and np.any(alone) and self._mismatch(alone) > EXACT_TOLERANCE:
                        inexact.append(self.names[k])
        inexact.sort(key=self.names.index)
        for bound in (lower, upper):
            if (
                "all parameters at once" not in inexact
                and np.any(bound)
                and self._mismatch(np.array(bound, dtype=float)) > EXACT_TOLERANCE
            ):
                inexact.append("all parameters at once")
        return inexact

    def inexactness(self, lower: np.ndarray, upper: np.ndarray, rotation: bool = False) -> float | None:
        """A bound [m] of ``|this model's tool point - the description expanded there|`` at every
        corner of the box ``[lower, upper]`` and every pose (with ``rotation``: of the tool's
        rotation vector [rad]); 0 where the edits are exact (``exactness`` finds no difference);
        None where it cannot be bounded (a group of more than ``INEXACT_GROUP_PARAMETERS``
        parameters sharing placements, a joint moved by Pinocchio rather than the kernels).

        Each placement ``A_e`` on the tool's chain is compared with the expanded one at every
        combination of its parameters' bounds: ``A_true = A_e D_e``. Moving a point ``r`` (the
        tool point in the frame after ``A_e``) by ``D_e`` moves it by at most ``theta_e |r| +
        |t_e|`` (``|R - I| <= theta``), and ``|r|`` is at most the downstream placements'
        translations (nominal, plus each parameter's reach times its twist's linear part, plus
        their own mismatch) and prismatic travels. Swapping the true placements in one at a time,
        the tool point moves by at most ``sum_e max (theta_e R_e + |t_e|)``; the tool's rotation
        by at most ``sum_e max theta_e`` (the angle between rotations is a bi-invariant metric),
        its rotation vector by that times ``ROTATION_VECTOR_FACTOR`` (the log map's stretch at
        rotation errors under 0.3 rad: ``(phi/2) / sin(phi/2)`` < 1.004).
        """
        lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        if not self.exactness(lower, upper):
            return 0.0
        if any(j.motion == "other" for j in self._joints):
            return None
        chain = [("joint", j.joint) for j in self._joints] + [("frame", self._tool)]
        groups = self._sharing_groups(chain)
        if max(len(g) for g in groups) > INEXACT_GROUP_PARAMETERS:
            return None
        local = np.zeros(len(self.names), dtype=np.int64)
        for members in groups:
            local[members] = np.arange(len(members))
        key = (lower.tobytes(), upper.tobytes())
        if key not in self._mismatches:  # the point's and the rotation's bounds share the expansions
            theta = np.zeros(len(chain))
            moved = np.zeros(len(chain))
            for combination in range(2 ** max(len(g) for g in groups)):
                deviation = np.where((combination >> local) & 1, upper, lower)
                for e, (a, b) in enumerate(self._chain_pairs(deviation, chain)):
                    d = a.actInv(b)
                    theta[e] = max(theta[e], float(np.linalg.norm(pin.log3(d.rotation))))
                    moved[e] = max(moved[e], float(np.linalg.norm(d.translation)))
            self._mismatches[key] = (theta, moved)
        theta, moved = self._mismatches[key]
        if rotation:
            return float(np.sum(theta) * ROTATION_VECTOR_FACTOR + REMAINDER_FLOOR)
        reach = np.maximum(np.abs(lower), np.abs(upper))
        # each placement's translation bound, as built: |R_d t0 + V v d| <= |t0| + sum |d_k| |v_k|
        size = np.linalg.norm(self._placements[:, [3, 7, 11]], axis=1) + moved
        for e, k, twist in zip(self._term_place, self._term_param, self._term_twist, strict=True):
            size[e] += reach[k] * float(np.linalg.norm(twist[:3]))
        travel = np.zeros(len(chain))
        for e, j in enumerate(self._joints):
            if j.motion == "prismatic":
                column = self._actuated[j.column] if j.column >= 0 else None
                span = (
                    max(
                        abs(self.robot.model.lowerPositionLimit[column]),
                        abs(self.robot.model.upperPositionLimit[column]),
                    )
                    if column is not None
                    else abs(j.home)
                )
                travel[e] = float(span)
        # R_e: from the frame after placement e to the tool point (the tool frame's own: 0)
        radius = np.array([size[e + 1 :].sum() + travel[e:].sum() for e in range(len(chain))])
        radius[-1] = 0.0
        return float(np.sum(theta * radius + moved) * (1.0 + 1e-9) + REMAINDER_FLOOR)

    def _sharing_groups(self, chain: list[tuple[str, int]]) -> list[list[int]]:
        """The toleranced parameters in groups that share a placement of ``chain`` (connected)."""
        parent = list(range(len(self.names)))

        def root(k: int) -> int:
            while parent[k] != k:
                k = parent[k]
            return k

        for kind, index in chain:
            on = [k for k, r in enumerate(self.jacobian.rates) if index in (r.joints if kind == "joint" else r.frames)]
            for k in on[1:]:
                parent[root(k)] = root(on[0])
        groups: dict[int, list[int]] = {}
        for k in range(len(self.names)):
            groups.setdefault(root(k), []).append(k)
        return list(groups.values())

    def _chain_pairs(self, deviation: np.ndarray, chain: list[tuple[str, int]]) -> list[tuple[pin.SE3, pin.SE3]]:
        """(edited, expanded) placements of ``chain`` at ``deviation`` [m or rad]."""
        robot = self.robot
        values = {
            **robot.overrides,
            **{n: robot.parameters[n] + float(v) for n, v in zip(self.names, deviation, strict=True) if v != 0.0},
        }
        expanded = build_model(robot.description.urdf(values), robot.lock).model
        self._apply(deviation)
        pairs = [
            (self._model.jointPlacements[i].copy(), expanded.jointPlacements[i].copy())
            if kind == "joint"
            else (self._model.frames[i].placement.copy(), expanded.frames[i].placement.copy())
            for kind, i in chain
        ]
        self._apply(np.zeros(len(self.names)))
        return pairs

    def _disjoint_groups(self) -> list[list[int]]:
        """The parameters in groups whose members move disjoint sets of placements (first fit)."""
        groups: list[tuple[list[int], set[tuple[str, int]]]] = []
        for k, rates in enumerate(self.jacobian.rates):
            moved = {("joint", j) for j in rates.joints} | {("frame", f) for f in rates.frames}
            for members, used in groups:
                if not used & moved:
                    members.append(k)
                    used |= moved
                    break
            else:
                groups.append(([k], set(moved)))
        return [members for members, _ in groups]


_ORIGIN_RANK = {"x": 0, "y": 0, "z": 0, "yaw": 1, "pitch": 2, "roll": 3}


def _composition_order(robot: Robot, names: list[str]) -> list[int]:
    """Parameter indices in the order their placement edits compose (leftmost first).

    Joint origins: a joint nearer the root first (URDF joints that Pinocchio merges into one
    placement, fixed ones above a moving one, nest parent first), then the document's order;
    within one origin, the translation, yaw, pitch, roll.
    """
    declared = list(robot.description.defaults)
    if not robot.description.origins:
        return sorted(range(len(names)), key=lambda k: declared.index(names[k]))
    joints = parse_joints(robot.description.source_urdf())
    parent_joint = {j.child: j for j in joints}

    def depth(name: str) -> int:
        joint = next((j for j in joints if j.name == name), None)
        seen: set[str] = set()
        count = 0
        while joint is not None and joint.parent not in seen:
            seen.add(joint.parent)
            joint = parent_joint.get(joint.parent)
            count += 1
        return count

    def key(k: int) -> tuple[int, int, int]:
        joint, _, axis = names[k].rpartition(".")
        return depth(joint), declared.index(f"{joint}.x"), _ORIGIN_RANK[axis]

    return sorted(range(len(names)), key=key)


def _row(placement: pin.SE3) -> np.ndarray:
    """``[R | p]`` of a placement as a row of 12 (row-major 3 x 4)."""
    return np.hstack([placement.rotation, placement.translation[:, None]]).ravel()


def _distance(a: pin.SE3, b: pin.SE3) -> float:
    return float(np.abs(pin.log6(a.actInv(b)).vector).max())
