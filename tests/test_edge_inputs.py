"""The last input and message edges (issue 20): API arguments of the wrong type or shape, study
folders read back, options that took a wrong value silently, messages that did not name the cause,
environment variables that break libraries. Each refusal is a ``DeltatolError`` naming the value."""

from __future__ import annotations

from pathlib import Path

import pytest

import deltatol
from deltatol.cli import main
from deltatol.errors import ModelError

#: a planar 2R arm (j1 about z at the base, j2 0.3 m out, tool0 0.2 m further)
ARM = (
    '<robot name="arm"><link name="base_link"/><link name="link1"/><link name="link2"/><link name="tool0"/>'
    '<joint name="j1" type="revolute"><parent link="base_link"/><child link="link1"/>'
    '<origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
    '<joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>'
    '<origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
    '<joint name="tool_joint" type="fixed"><parent link="link2"/><child link="tool0"/><origin xyz="0.2 0 0"/>'
    "</joint></robot>"
)
_J2_LIMIT = '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint><joint name="tool_joint"'


# --- descriptions: deltatol's own line names what urdfdom reports only on its stderr ----------


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (ARM.replace('<link name="tool0"/>', '<link name="tool0"/><link name="link2"/>'), r"'link2'.*unique"),
        (ARM.replace(_J2_LIMIT, '</joint><joint name="tool_joint"'), r"joint 'j2' is revolute but has no <limit>"),
        (
            ARM.replace('j2" type="revolute"', 'j2" type="prismatic"').replace(
                _J2_LIMIT, '</joint><joint name="tool_joint"'
            ),
            r"joint 'j2' is prismatic but has no <limit>",
        ),
        (
            ARM.replace(
                ' effort="1" velocity="1"/></joint><joint name="tool', ' velocity="1"/></joint><joint name="tool'
            ),
            r"'j2'.*no effort",
        ),
        (
            ARM.replace('effort="1" velocity="1"/></joint><joint name="tool', 'effort="1"/></joint><joint name="tool'),
            r"'j2'.*no velocity",
        ),
        (ARM.replace("<robot ", "<robo ").replace("</robot>", "</robo>"), r"root element is <robo>, not <robot>"),
        (ARM.replace('xyz="0.3 0 0"', 'xyz="0_3 0 0"'), r"joint 'j2'.*'0_3 0 0'.*three numbers"),
        (
            ARM.replace(
                'lower="-3" upper="3" effort="1" velocity="1"/></joint><joint name="tool',
                'lower="-3" upper="3_0" effort="1" velocity="1"/></joint><joint name="tool',
            ),
            r"'j2'.*upper='3_0'.*not a number",
        ),
    ],
    ids=[
        "link-twice",
        "revolute-no-limit",
        "prismatic-no-limit",
        "no-effort",
        "no-velocity",
        "root",
        "origin-underscore",
        "limit-underscore",
    ],
)
def test_description_defects_named_before_pinocchio(tmp_path: Path, text: str, expected: str) -> None:
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    with pytest.raises(ModelError, match=expected) as info:
        deltatol.load(path)
    assert "valid URDF model" not in str(info.value)
    assert main(["info", str(path)]) == 2


def test_description_checks_keep_valid_forms(tmp_path: Path) -> None:
    """What urdfdom accepts stays accepted: a continuous joint without <limit>; +.3 and 0. as numbers."""
    text = ARM.replace('j1" type="revolute"', 'j1" type="continuous"').replace(
        '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint><joint name="j2"', '</joint><joint name="j2"'
    )
    text = text.replace('xyz="0.3 0 0"', 'xyz="+.3 0 0."')
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    robot = deltatol.load(path)
    assert robot.model.njoints == 3
