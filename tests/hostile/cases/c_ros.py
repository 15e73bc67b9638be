"""ROS habits as untrusted input (issue 22): xacro arguments, robots by package, .xml files, base
links, SRDF groups, MoveIt joint-limits files and as-built URDF / UR kinematics files."""

from __future__ import annotations

from lib import Case

from .fixtures import CANARY_XACRO, XNS, arm_urdf, arm_xacro

XREL = "robot/arm.urdf.xacro"
UREL = "robot/arm.urdf"
BILLION = ('<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">' + "".join(
    f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">' for i in range(8)) + ']>\n')
SRDF = """<?xml version="1.0"?>
<robot name="arm2r">
  <group name="arm"><chain base_link="base_link" tip_link="tool0"/></group>
  <group name="loop"><group name="loop"/></group>
  <group name="nowhere"><chain base_link="base_link" tip_link="no_such_link"/></group>
</robot>
"""
LIMITS = "joint_limits:\n  j1:\n    has_position_limits: true\n    min_position: -1.0\n    max_position: 1.0\n"
UR_YAML = ("kinematics:\n" + "".join(f"  {k}: {{x: 0, y: 0, z: 0, roll: 0, pitch: 0, yaw: 0}}\n" for k in
           ("shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3")) + "  hash: calib_x\n")
ARGX = f"""<?xml version="1.0"?>
<robot name="argx" {XNS}>
  <xacro:arg name="inc" default="extra.xacro"/>
  <xacro:arg name="pkg" default="nothing"/>
  <xacro:arg name="prefix" default=""/>
  <xacro:include filename="$(arg inc)"/>
  <link name="$(arg prefix)base_link"/><link name="$(arg prefix)tool0"/>
  <joint name="$(arg prefix)j1" type="revolute"><parent link="$(arg prefix)base_link"/>
    <child link="$(arg prefix)tool0"/><origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>
"""
EXTRA = f'<?xml version="1.0"?>\n<robot {XNS}/>\n'


def case(cid, desc, argv, files, expect="refuse", words=(), areas=("cmd:info",), timeout=60, prep=None):
    def setup(ctx):
        ctx.secret_file("canary.xacro", CANARY_XACRO)
        for rel, text in files.items():
            ctx.write(rel, text)
        if prep:
            prep(ctx)
    return Case(f"ros-{cid}", desc, areas, argv=argv, setup=setup, expect=expect, words=words, timeout=timeout)


def cases():
    out = []
    A = ("cmd:info", "fmt:xacro", "opt:arg")
    xf = {XREL: ARGX, "robot/extra.xacro": EXTRA}
    info_x = ["info", XREL]
    ARGS = [
        ("ok", ["--arg", "prefix:=left_"], "ok", ()),
        ("no-sep", ["--arg", "prefix=left_"], "refuse", ("--arg", ":=")),
        ("unknown", ["--arg", "nope:=1"], "refuse", ("nope", "prefix")),
        ("twice", ["--arg", "prefix:=a", "--arg", "prefix:=b"], "refuse", ("prefix", "twice")),
        ("empty-name", ["--arg", ":=1"], "refuse", ("--arg",)),
        ("huge", ["--arg", "prefix:=" + "a" * 100000], "refuse", ("prefix",)),
        ("include-outside", ["--arg", "inc:={secret}/canary.xacro"], "refuse", ("canary.xacro", "outside")),
        ("include-dotdot", ["--arg", "inc:=../../secret/canary.xacro"], "refuse", ("canary.xacro", "outside")),
        ("expression", ["--arg", "prefix:=${{__import__('os').system('touch PWNED')}}"], "any", ()),
        ("nul", ["--arg", "prefix:=a\x01b"], "any", ()),
    ]
    for cid, extra, expect, words in ARGS:
        out.append(case(f"arg-{cid}", f"--arg {cid}", [*info_x, *extra], xf, expect, words, A))
    out.append(case("arg-on-urdf", "--arg on a plain URDF", ["info", UREL, "--arg", "a:=1"], {UREL: arm_urdf()},
                    "refuse", ("--arg", "xacro"), A))
    out.append(case("arg-parameter", "--arg naming a deltatol parameter", [*info_x[:1], XREL, "--arg", "l1:=0.5"],
                    {XREL: arm_xacro()}, "refuse", ("l1", "--set"), A))
    out.append(case("set-setting", "--set naming a third-party xacro's numeric argument",
                    ["info", XREL, "--set", "scale=2m"],
                    {XREL: arm_xacro(args=False, before='<xacro:arg name="scale" default="1"/>')},
                    "refuse", ("scale", "--arg"), A))
    # robots by package
    P = ("cmd:info", "fmt:package")
    pkg = {"pkgs/my_robot/package.xml": "<package><name>my_robot</name></package>\n", "pkgs/my_robot/urdf/arm.urdf": arm_urdf()}
    pp = ["--package-path", "pkgs"]
    PKG = [
        ("ok", "package://my_robot/urdf/arm.urdf", "ok", ()),
        ("bare-ok", "my_robot/urdf/arm.urdf", "ok", ()),
        ("dotdot", "package://my_robot/../../secret/canary.xacro", "refuse", ("my_robot",)),
        ("missing-package", "package://no_robot/urdf/arm.urdf", "refuse", ("no_robot", "pkgs")),
        ("bad-name", "package://My-Robot!/urdf/arm.urdf", "refuse", ("My-Robot!",)),
        ("missing-file", "package://my_robot/urdf/none.urdf", "refuse", ("none.urdf",)),
        ("package-xml", "package://my_robot/package.xml", "refuse", ("package.xml", "robot")),
        ("absolute", "package:///etc/passwd", "refuse", ("package://",)),
    ]
    for cid, robot, expect, words in PKG:
        out.append(case(f"pkg-{cid}", f"robot by package: {cid}", ["info", robot, *pp], pkg, expect, words, P))
    out.append(case("xml-ok", "a URDF named robot.xml", ["info", "robot/robot.xml"], {"robot/robot.xml": arm_urdf()}, "ok", (), P))
    out.append(case("urdf-xml-ok", "a URDF named arm.urdf.xml", ["info", "robot/arm.urdf.xml"], {"robot/arm.urdf.xml": arm_urdf()},
                    "ok", (), P))
    # base links and SRDF groups
    B = ("cmd:info", "opt:base")
    uf = {UREL: arm_urdf(), "robot/arm.srdf": SRDF}
    BASE = [
        ("ok", ["--base", "link1"], "ok", ()),
        ("unknown", ["--base", "lnk1"], "refuse", ("lnk1", "link1")),
        ("empty", ["--base", ""], "refuse", ("--base",)),
        ("tool-above", ["--base", "link2", "--tool", "link1"], "refuse", ("link1",)),
        ("srdf-ok", ["--srdf", "robot/arm.srdf", "--group", "arm"], "ok", ()),
        ("srdf-no-group", ["--srdf", "robot/arm.srdf"], "refuse", ("--group",)),
        ("group-no-srdf", ["--group", "arm"], "refuse", ("--srdf",)),
        ("group-missing", ["--srdf", "robot/arm.srdf", "--group", "arms"], "refuse", ("arms", "arm")),
        ("group-cycle", ["--srdf", "robot/arm.srdf", "--group", "loop"], "refuse", ("loop",)),
        ("group-unknown-link", ["--srdf", "robot/arm.srdf", "--group", "nowhere"], "refuse", ("no_such_link",)),
        ("srdf-missing", ["--srdf", "robot/none.srdf", "--group", "arm"], "refuse", ("none.srdf",)),
        ("srdf-not-xml", ["--srdf", "robot/bad.srdf", "--group", "arm"], "refuse", ("bad.srdf",)),
        ("srdf-entities", ["--srdf", "robot/bomb.srdf", "--group", "arm"], "refuse", ("bomb.srdf",)),
    ]
    bf = {**uf, "robot/bad.srdf": "<robot><group", "robot/bomb.srdf": BILLION + '<robot name="&i;"/>\n'}
    for cid, extra, expect, words in BASE:
        out.append(case(f"base-{cid}", f"base / SRDF: {cid}", ["info", UREL, *extra], bf, expect, words, B))
    out.append(case("srdf-fifo", "an SRDF that is a FIFO", ["info", UREL, "--srdf", "robot/f.srdf", "--group", "arm"], uf,
                    "refuse", ("f.srdf",), B, prep=lambda c: c.sentinel_fifo("robot/f.srdf")))
    # MoveIt joint-limits files
    J = ("cmd:analyze", "fmt:joint-limits")
    ana = ["analyze", UREL, "--tol", "j2.x=30um", "--grid", "3", "--out", "o", "--quiet", "--in-process", "--joint-limits", "l.yaml"]
    LIM = [
        ("ok", LIMITS, "ok", ()),
        ("min-above-max", LIMITS.replace("-1.0", "2.0"), "refuse", ("j1",)),
        ("unknown-joint", LIMITS.replace("j1:", "jx:"), "refuse", ("jx", "j1")),
        ("python-tag", "joint_limits: !!python/object/apply:os.system ['touch PWNED']\n", "refuse", ("l.yaml",)),
        ("bomb", "a: &a [x,x,x,x,x,x,x,x,x]\n" + "".join(f"{chr(98 + i)}: &{chr(98 + i)} [{','.join(['*' + chr(97 + i)] * 9)}]\n"
                                                        for i in range(8)), "refuse", ("l.yaml",)),
        ("not-mapping", "- 1\n- 2\n", "refuse", ("l.yaml",)),
        ("text-value", LIMITS.replace("-1.0", "minus one"), "refuse", ("j1",)),
        ("nan", LIMITS.replace("-1.0", ".nan"), "refuse", ("j1",)),
        ("binary", "\xff\xfe\x00junk", "refuse", ("l.yaml",)),
    ]
    for cid, text, expect, words in LIM:
        out.append(case(f"limits-{cid}", f"joint-limits file: {cid}", ana, {UREL: arm_urdf(), "l.yaml": text}, expect, words, J,
                        timeout=120))
    # as-built URDF and UR kinematics files
    C = ("cmd:compensate", "fmt:as-built")
    com = ["compensate", UREL, "--grid", "3", "--out", "c", "--quiet", "--as-built"]
    ASB = [
        ("urdf-ok", "b.urdf", arm_urdf(j2="0.30004 0 0"), "ok", ()),
        ("urdf-other-robot", "b.urdf", arm_urdf(extra='<link name="x"/><joint name="xj" type="fixed"><parent link="tool0"/>'
                                                      '<child link="x"/></joint>'), "refuse", ("xj",)),
        ("urdf-axis", "b.urdf", arm_urdf(j2_axis="0 1 0"), "refuse", ("j2", "axis")),
        ("urdf-entities", "b.urdf", BILLION + '<robot name="&i;"/>\n', "refuse", ("b.urdf",)),
        ("yaml-not-ur", "b.yaml", UR_YAML, "refuse", ("shoulder_pan_joint",)),
        ("yaml-python-tag", "b.yaml", "kinematics: !!python/object/apply:os.system ['touch PWNED']\n", "refuse", ("b.yaml",)),
        ("xacro", "b.urdf.xacro", arm_xacro(), "refuse", ("b.urdf.xacro",)),
    ]
    for cid, name, text, expect, words in ASB:
        out.append(case(f"asbuilt-{cid}", f"as-built file: {cid}", [*com, name], {UREL: arm_urdf(), name: text}, expect, words, C,
                        timeout=120))
    out.append(case("asbuilt-set-deviation", "--as-built-set j2.x=+40um is a deviation",
                    ["compensate", UREL, "--grid", "3", "--out", "c", "--quiet", "--as-built-set", "j2.x=+40um"],
                    {UREL: arm_urdf()}, "ok", (), C, timeout=120))
    return out
