"""The ROS 2 Universal Robots description (vendored in ``tests/data/ur_description``) and its own
``default_kinematics.yaml`` files as ``--as-built``: the defaults are the nominal, an edited file
gives the as-built robot whose joint placements (plain Pinocchio) are the file's numbers.

Skipped until both the vendored description and ``deltatol.load(..., xacro_args=...)`` (string
xacro arguments: ``ur_type``, ``name``) are on the branch."""

from __future__ import annotations

import inspect
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.folders.as_built import read_as_built

DATA = Path(__file__).parents[1] / "data"
UR = DATA / "ur_description"
pytestmark = pytest.mark.skipif(
    not (UR / "urdf" / "ur.urdf.xacro").is_file() or "xacro_args" not in inspect.signature(deltatol.load).parameters,
    reason="needs tests/data/ur_description and deltatol.load(xacro_args=)",
)
#: yaml entry -> ur_macro.xacro's joint
ENTRIES = {"shoulder": "shoulder_pan_joint", "upper_arm": "shoulder_lift_joint", "forearm": "elbow_joint",
           "wrist_1": "wrist_1_joint", "wrist_2": "wrist_2_joint", "wrist_3": "wrist_3_joint"}  # fmt: skip


def _load(ur_type: str) -> deltatol.Robot:
    load = deltatol.load  # xacro_args is not in this branch's signature: called by name
    return load(UR / "urdf" / "ur.urdf.xacro", package_paths=[DATA], xacro_args={"ur_type": ur_type, "name": "ur"})


@pytest.mark.slow
@pytest.mark.parametrize("ur_type", ["ur3e", "ur5e", "ur10e"])
def test_a_ur_description_and_its_kinematics_files(tmp_path: Path, ur_type: str) -> None:
    import pinocchio as pin
    import yaml
    from scipy.spatial.transform import Rotation

    robot = _load(ur_type)
    defaults = UR / "config" / ur_type / "default_kinematics.yaml"
    assert read_as_built(str(defaults), robot) == {}  # the description's own numbers: the nominal
    nominal_yaml = yaml.safe_load(defaults.read_text())
    data = yaml.safe_load(defaults.read_text())
    data["kinematics"]["forearm"]["x"] += 50e-6
    data["kinematics"]["wrist_1"]["z"] -= 30e-6
    data["kinematics"]["wrist_3"]["yaw"] += 1e-4
    edited = tmp_path / "calibration.yaml"
    edited.write_text(yaml.safe_dump(data))
    built = robot.variant(**read_as_built(str(edited), robot))
    model, nominal = pin.buildModelFromXML(built.urdf), pin.buildModelFromXML(robot.urdf)  # plain Pinocchio

    def origin(entry: dict[str, float]) -> pin.SE3:
        rotation = Rotation.from_euler("xyz", [entry["roll"], entry["pitch"], entry["yaw"]]).as_matrix()
        return pin.SE3(rotation, np.array([entry["x"], entry["y"], entry["z"]]))

    for entry, joint in ENTRIES.items():
        # a joint's placement in Pinocchio is the fixed joints before it (base_link_inertia's turn), then its origin
        before = (
            nominal.jointPlacements[nominal.getJointId(joint)] * origin(nominal_yaml["kinematics"][entry]).inverse()
        )
        expected = before * origin(data["kinematics"][entry])
        placement = model.jointPlacements[model.getJointId(joint)]
        assert np.allclose(placement.homogeneous, expected.homogeneous, rtol=0, atol=1e-12), joint
