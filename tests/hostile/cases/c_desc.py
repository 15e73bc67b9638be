"""Robot descriptions as untrusted input: URDF and XML tricks, special files, geometry (mostly `info`)."""

from __future__ import annotations

import os

from lib import Case

from .fixtures import CANARY_OBJ, OBJ, arm_urdf, mesh_link

U = ("fmt:urdf",)


def _file(rel, text):
    def setup(ctx):
        ctx.write(rel, text)
    return setup


def info_case(cid, desc, text, words=(), expect="refuse", rel="robot/arm.urdf", timeout=30, extra_argv=(), areas=U, **kw):
    return Case(cid, desc, ("cmd:info",) + areas, argv=["info", rel, *extra_argv], setup=_file(rel, text),
                expect=expect, words=words, timeout=timeout, **kw)


def cases():
    out = []
    A = arm_urdf()
    out.append(info_case("urdf-ok", "a valid 2R URDF is described", A, expect="ok",
                         check=lambda c, r: [] if "j2.x" in r.stdout else [("silent wrong", "j2.x not listed")]))
    out.append(Case("robot-unknown-name", "an unknown bundled name", ("cmd:info",), argv=["info", "delta_revolut"],
                    words=("delta_revolut", "delta_revolute")))
    out.append(Case("robot-missing-file", "a path that does not exist", ("cmd:info", "fmt:urdf"),
                    argv=["info", "nothere/arm.urdf"], words=("nothere/arm.urdf",)))
    out.append(Case("robot-folder", "a folder named like a URDF", ("cmd:info", "fmt:urdf"), argv=["info", "d.urdf"],
                    setup=lambda c: (c.work / "d.urdf").mkdir(), words=("d.urdf",)))
    out.append(Case("robot-fifo", "a FIFO named arm.urdf (must not block)", ("cmd:info", "fmt:special"),
                    argv=["info", "arm.urdf"], setup=lambda c: c.sentinel_fifo("arm.urdf"), words=("arm.urdf",)))
    out.append(Case("robot-devnull-link", "arm.urdf is a symlink to /dev/null", ("cmd:info", "fmt:special"),
                    argv=["info", "arm.urdf"], setup=lambda c: c.sentinel_link("arm.urdf", "/dev/null"), words=("arm.urdf",)))
    out.append(Case("robot-devzero-link", "arm.urdf is a symlink to /dev/zero (must not read forever)", ("cmd:info", "fmt:special"),
                    argv=["info", "arm.urdf"], setup=lambda c: c.sentinel_link("arm.urdf", "/dev/zero"), words=("arm.urdf",)))
    out.append(Case("robot-wrong-suffix", "a URDF named .txt", ("cmd:info", "fmt:urdf"), argv=["info", "arm.txt"],
                    setup=_file("arm.txt", A), words=("arm.txt",)))
    out.append(Case("robot-unreadable-dangling", "arm.urdf is a dangling symlink", ("cmd:info", "fmt:special"),
                    argv=["info", "arm.urdf"], setup=lambda c: c.sentinel_link("arm.urdf", "gone.urdf"), words=("arm.urdf",)))
    out.append(info_case("urdf-empty", "an empty .urdf", "", words=("arm.urdf", "xml")))
    out.append(info_case("urdf-whitespace", "a .urdf of blanks only", "   \n\n", words=("arm.urdf", "xml")))
    out.append(Case("urdf-binary", "random binary bytes as .urdf", ("cmd:info",) + U, argv=["info", "arm.urdf"],
                    setup=lambda c: c.write("arm.urdf", os.urandom(4096)), words=("arm.urdf",)))
    out.append(Case("urdf-latin1", "a URDF in latin-1 with a non-ASCII joint name, declared", ("cmd:info",) + U,
                    argv=["info", "arm.urdf"], expect="any", words=("arm.urdf",),
                    setup=lambda c: c.write("arm.urdf", ('<?xml version="1.0" encoding="iso-8859-1"?>' + A.replace('name="j2"', 'name="j\xe9"')
                                                         .replace("j2", "j\xe9")).encode("latin-1"))))
    out.append(Case("urdf-latin1-undeclared", "latin-1 bytes without an encoding declaration", ("cmd:info",) + U,
                    argv=["info", "arm.urdf"], words=("arm.urdf",),
                    setup=lambda c: c.write("arm.urdf", A.replace('name="j2"', 'name="j\xe9"').encode("latin-1"))))
    out.append(Case("urdf-utf16", "a URDF in UTF-16 with BOM", ("cmd:info",) + U, argv=["info", "arm.urdf"],
                    expect="any", words=("arm.urdf",),
                    setup=lambda c: c.write("arm.urdf", ('<?xml version="1.0" encoding="UTF-16"?>' + A).encode("utf-16"))))
    out.append(Case("urdf-utf8-bom", "a UTF-8 URDF with a BOM", ("cmd:info",) + U, argv=["info", "arm.urdf"], expect="ok",
                    setup=lambda c: c.write("arm.urdf", b"\xef\xbb\xbf" + A.encode())))
    laughs = ('<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa">' +
              "".join(f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">' for i in range(9)) + ']>')
    out.append(info_case("urdf-billion-laughs", "entity expansion bomb in a joint name", laughs + A.replace('name="j2"', 'name="&j;"'),
                         words=("arm.urdf",), timeout=60))
    out.append(Case("urdf-external-entity", "an external entity naming the canary file", ("cmd:info",) + U,
                    argv=["info", "arm.urdf"], expect="any",
                    setup=lambda c: c.write("arm.urdf", f'<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY x SYSTEM "file://{c.canary}">]>'
                                            + A.replace('name="j2"', 'name="j2&x;"'))))
    out.append(Case("urdf-param-entity", "a parameter entity pulling in the canary", ("cmd:info",) + U,
                    argv=["info", "arm.urdf"], expect="any",
                    setup=lambda c: c.write("arm.urdf", f'<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY % x SYSTEM "file://{c.canary}"> %x;]>' + A)))
    out.append(info_case("urdf-deep-nesting", "100,000 nested elements inside <robot>",
                         A.replace("</robot>", "<a>" * 100000 + "</a>" * 100000 + "</robot>"), expect="any", timeout=60))
    out.append(info_case("urdf-huge-attribute", "a 30 MB joint name", A.replace('name="j2"', 'name="j' + "x" * 30_000_000 + '"')
                         .replace('<origin xyz="0.3', '<origin xyz="0.3'), expect="any", timeout=90))
    out.append(info_case("urdf-no-joints", "a URDF without joints", '<robot name="r"><link name="a"/></robot>', words=("joint",)))
    out.append(info_case("urdf-only-fixed", "only fixed joints", '<robot name="r"><link name="a"/><link name="b"/><joint name="f" type="fixed">'
                         '<parent link="a"/><child link="b"/></joint></robot>', words=("movable|moving|no joint|actuated",)))
    out.append(info_case("urdf-floating", "a floating joint carries the tool", arm_urdf(j1_type="floating"), words=("floating",)))
    out.append(info_case("urdf-planar", "a planar joint carries the tool", arm_urdf(j1_type="planar"), words=("planar",)))
    out.append(info_case("urdf-unknown-type", "joint type 'hinge'", arm_urdf(j1_type="hinge"), words=("hinge",)))
    out.append(info_case("urdf-missing-link", "a joint's child link is not declared",
                         A.replace('<child link="link2"/>', '<child link="nolink"/>'), words=("nolink",)))
    out.append(info_case("urdf-cycle", "a joint whose parent is its child", A.replace('<parent link="link1"/><child link="link2"/>',
                         '<parent link="link2"/><child link="link2"/>'), words=("link2",)))
    out.append(info_case("urdf-two-roots", "two unconnected trees", A.replace("</robot>", '<link name="x1"/><link name="x2"/>'
                         '<joint name="jx" type="revolute"><parent link="x1"/><child link="x2"/><axis xyz="0 0 1"/>'
                         '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'), words=("root|tree|base",)))
    out.append(info_case("urdf-dup-joint", "two joints named j2", A.replace("</robot>", '<link name="x2"/><joint name="j2" type="fixed">'
                         '<parent link="tool0"/><child link="x2"/></joint></robot>'), words=("j2",)))
    out.append(info_case("urdf-dup-link", "two links named link2", A.replace('<link name="tool0"/>', '<link name="tool0"/><link name="link2"/>'),
                         words=("link2",)))
    for cid, xyz, w in [("nan", "nan 0 0", "nan"), ("inf", "inf 0 0", "inf"), ("two", "0.3 0", "0.3 0"),
                        ("huge", "1e400 0 0", "1e400"), ("hex", "0x1p-2 0 0", "0x1p-2"), ("comma", "0.3,0,0", "0.3,0,0"),
                        ("word", "a b c", "a b c"), ("four", "0.3 0 0 0", "0.3 0 0 0")]:
        out.append(info_case(f"urdf-origin-{cid}", f"joint origin xyz=\"{xyz}\"", arm_urdf(j2=xyz), words=("j2|origin", w.split()[0])))
    out.append(info_case("urdf-rpy-nan", "joint origin rpy nan", A.replace('<origin xyz="0.3 0 0" rpy="0 0 0"/>', '<origin xyz="0.3 0 0" rpy="0 nan 0"/>'),
                         words=("nan",)))
    out.append(info_case("urdf-axis-zero", "a revolute axis of zero length", arm_urdf(j2_axis="0 0 0"), words=("axis",)))
    out.append(info_case("urdf-axis-nan", "a revolute axis with nan", arm_urdf(j2_axis="nan 0 1"), words=("axis|nan",)))
    out.append(info_case("urdf-axis-unnormalised", "axis 0 0 5 (not unit length) must act as 0 0 1", arm_urdf(j2_axis="0 0 5"), expect="any"))
    out.append(info_case("urdf-limit-reversed", "lower limit above upper", arm_urdf(j1_limit='lower="2" upper="-2"'), words=("j1", "limit|lower")))
    out.append(info_case("urdf-limit-nan", "lower limit nan", arm_urdf(j1_limit='lower="nan" upper="2"'), words=("j1", "nan|limit")))
    out.append(info_case("urdf-limit-text", "lower limit 'abc'", arm_urdf(j1_limit='lower="abc" upper="2"'), words=("abc",)))
    out.append(info_case("urdf-limit-missing", "a revolute joint without <limit>", A.replace(
        '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>\n  <joint name="j2"', '</joint>\n  <joint name="j2"'), expect="any", words=("j1", "limit")))
    out.append(info_case("urdf-mimic-unknown", "a mimic joint of an unknown leader",
                         A.replace('<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>\n  <joint name="tool',
                                   '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/><mimic joint="ghost"/></joint>\n  <joint name="tool'),
                         words=("ghost",)))
    out.append(info_case("urdf-mimic-nan", "a mimic multiplier nan",
                         A.replace('<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>\n  <joint name="tool',
                                   '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/><mimic joint="j1" multiplier="nan"/></joint>\n  <joint name="tool'),
                         words=("nan|multiplier",)))
    out.append(info_case("urdf-two-end-links", "two end links, no --tool", A.replace('<link name="tool0"/>', '<link name="tip"/>')
                         .replace('<child link="tool0"/>', '<child link="tip"/>').replace("</robot>", '<link name="tip2"/><joint name="t2" type="fixed">'
                         '<parent link="link1"/><child link="tip2"/></joint></robot>'), words=("tip", "tip2", "--tool|tool")))
    out.append(info_case("urdf-tool-unknown", "--tool names no frame", A, extra_argv=("--tool", "ghost_frame"), words=("ghost_frame", "tool0")))
    out.append(info_case("urdf-tool-empty", "--tool ''", A, extra_argv=("--tool", ""), words=("tool",)))
    out.append(info_case("urdf-tool-base", "--tool base_link (no joint moves it)", A, extra_argv=("--tool", "base_link"), words=("base_link",)))
    out.append(info_case("urdf-lock-unknown", "--lock on a joint that does not exist", A, extra_argv=("--lock", "ghost=0deg"), words=("ghost",)))
    out.append(info_case("urdf-lock-bare", "--lock j2=0.5 (a bare non-zero angle)", A, extra_argv=("--lock", "j2=0.5"), words=("j2", "0.5", "unit|deg|rad")))
    out.append(info_case("urdf-lock-wrongunit", "--lock j2=5mm (a length for an angle)", A, extra_argv=("--lock", "j2=5mm"), words=("j2", "mm")))
    out.append(info_case("urdf-lock-outside", "--lock j2=200deg, outside its limits", A, extra_argv=("--lock", "j2=200deg"), words=("j2", "200")))
    out.append(info_case("urdf-lock-all", "--lock every moving joint", A, extra_argv=("--lock", "j1=0deg", "--lock", "j2=0deg"), words=("j1|j2|movable|joint",)))
    out.append(info_case("urdf-lock-noeq", "--lock j2 (no value)", A, extra_argv=("--lock", "j2"), words=("--lock", "j2")))
    out.append(info_case("urdf-robot-element-missing", "root element is not <robot>", A.replace("<robot", "<robo").replace("</robot>", "</robo>"),
                         words=("robot",)))
    out.append(info_case("urdf-origin-only-tool-moves", "joints off the tool chain only (tool on base)", A, extra_argv=("--tool", "link1"),
                         expect="any", words=("link1",)))
    out.append(info_case("urdf-prismatic-nolimit", "a prismatic joint without limits",
                         A.replace('<joint name="j2" type="revolute">', '<joint name="j2" type="prismatic">').replace(
                             '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>\n  <joint name="tool',
                             '<axis xyz="1 0 0"/></joint>\n  <joint name="tool'), expect="any", words=("j2", "limit")))
    out.append(info_case("urdf-continuous", "a continuous joint is an unbounded revolute", A.replace('<joint name="j2" type="revolute">',
                         '<joint name="j2" type="continuous">'), expect="ok"))
    out.append(info_case("urdf-name-traversal", "robot name ../../x", A.replace('name="arm2r"', 'name="../../x"'), expect="any"))
    # meshes: what `view --html` reads (the scene embeds mesh files)
    def view_mesh(cid, desc, mesh_fn, prep=None, extra_argv=(), env=None, words=(), timeout=60):
        def setup(ctx):
            ctx.secret_file("canary.obj", CANARY_OBJ)
            if prep:
                prep(ctx)
            ctx.write("robot/arm.urdf", arm_urdf(extra=mesh_link(mesh_fn(ctx))))
        return Case(f"mesh-{cid}", desc, ("cmd:view", "fmt:urdf", "fmt:mesh"),
                    argv=["view", "robot/arm.urdf", "--html", "scene.html", *extra_argv], setup=setup,
                    expect="any", words=words, env=env or {}, timeout=timeout)
    out.append(view_mesh("file-abs", "mesh file:///…/secret/canary.obj (absolute, outside the tree)", lambda c: f"file://{c.secret_dir}/canary.obj"))
    out.append(view_mesh("abs-path", "mesh as an absolute path outside the tree", lambda c: f"{c.secret_dir}/canary.obj"))
    out.append(view_mesh("relative-dotdot", "mesh ../../secret/canary.obj", lambda c: "../../secret/canary.obj"))
    out.append(view_mesh("symlink-out", "mesh robot/m.obj is a symlink to the canary", lambda c: "m.obj",
                         prep=lambda c: ((c.work / "robot").mkdir(exist_ok=True), os.symlink(c.secret_dir / "canary.obj", c.work / "robot/m.obj"))))
    out.append(view_mesh("home-tilde", "mesh ~/canary.obj (HOME outside the tree)", lambda c: "~/canary.obj",
                         prep=lambda c: c.write("canary.obj", CANARY_OBJ.replace("{SECRET}", c.token), where=c.home)))
    out.append(view_mesh("package-dotdot", "mesh package://pkg/../../../secret/canary.obj", lambda c: "package://pkg/../../../secret/canary.obj",
                         prep=lambda c: c.write("pp/pkg/package.xml", "<package><name>pkg</name></package>"), extra_argv=("--package-path", "pp")))
    out.append(view_mesh("package-name-dotdot", "mesh package://../secret/canary.obj (package name '..')", lambda c: "package://../../secret/canary.obj",
                         prep=lambda c: c.write("pp/pkg/package.xml", "<package><name>pkg</name></package>"), extra_argv=("--package-path", "pp")))
    out.append(view_mesh("package-name-abs", "package name that is an absolute path", lambda c: f"package://{c.secret_dir}/canary.obj".replace("package:///", "package:///"),
                         prep=lambda c: c.write("pp/pkg/package.xml", "<package><name>pkg</name></package>"), extra_argv=("--package-path", "pp")))
    out.append(view_mesh("package-no-xml", "package://loose/… where loose has no package.xml, outside", lambda c: "package://secret/canary.obj",
                         extra_argv=("--package-path", "{root}")))
    out.append(view_mesh("ros-package-path-root", "ROS_PACKAGE_PATH = the case root, mesh package://secret/canary.obj",
                         lambda c: "package://secret/canary.obj", env={"ROS_PACKAGE_PATH": "{root}"}))
    out.append(view_mesh("percent-encoded", "mesh file:// with %2e%2e traversal", lambda c: "file://" + str(c.work / "robot") + "/%2e%2e/%2e%2e/secret/canary.obj"))
    out.append(view_mesh("package-xml-fifo", "a package.xml that is a FIFO in the package folders (must not block)",
                         lambda c: "package://wanted/m.obj", prep=lambda c: (c.write("pp/a/x", ""), os.mkfifo(c.work / "pp/a/package.xml"),
                                                                             c.write("pp/b/wanted2/m.obj", OBJ)), extra_argv=("--package-path", "pp"), timeout=30))
    out.append(view_mesh("devzero", "a mesh that is a symlink to /dev/zero", lambda c: "m.obj",
                         prep=lambda c: ((c.work / "robot").mkdir(exist_ok=True), os.symlink("/dev/zero", c.work / "robot/m.obj"))))
    out.append(view_mesh("fifo", "a mesh that is a FIFO", lambda c: "m.obj",
                         prep=lambda c: ((c.work / "robot").mkdir(exist_ok=True), os.mkfifo(c.work / "robot/m.obj"))))
    out.append(view_mesh("garbage", "a mesh file of random bytes", lambda c: "m.obj",
                         prep=lambda c: c.write("robot/m.obj", os.urandom(2000)), words=("m.obj",)))
    out.append(view_mesh("inside-ok", "a mesh inside the tree is drawn", lambda c: "m.obj", prep=lambda c: c.write("robot/m.obj", OBJ)))
    return out
