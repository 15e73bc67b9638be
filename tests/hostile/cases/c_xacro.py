"""xacro as untrusted input: expressions that run code, reads outside the tree, package tricks, bombs."""

from __future__ import annotations

import os

from lib import Case

from .fixtures import CANARY_XACRO, CANARY_YAML, XNS, arm_xacro

X = ("cmd:info", "fmt:xacro")
REL = "robot/arm.urdf.xacro"


def xcase(cid, desc, text, words=(), expect="refuse", prep=None, argv_extra=(), env=None, timeout=30, args=False, areas=X, cmd="info"):
    def setup(ctx):
        ctx.secret_file("canary.xacro", CANARY_XACRO)
        ctx.secret_file("canary.yaml", CANARY_YAML)
        if prep:
            prep(ctx)
        if text:
            ctx.write(REL, text)
    argv = [cmd, REL, *argv_extra]
    return Case(f"xacro-{cid}", desc, areas, argv=argv, setup=setup, expect=expect, words=words, env=env or {}, timeout=timeout)


def expr(e):
    """an expression put into a link name (xacro evaluates it when the link is written)"""
    return arm_xacro(extra=f'<link name="x_${{{e}}}"/><joint name="xj" type="fixed"><parent link="tool0"/><child link="x_${{{e}}}"/></joint>')


CODE = [
    ("import", "__import__('os').system('touch PWNED')", "__import__"),
    ("class-mro", "''.__class__.__mro__[1].__subclasses__()", "__class__"),
    ("format-attr", "'{0.__class__}'.format(1)", "format"),
    ("list-append", "[1].append(2)", "append"),
    ("str-format-method", "'{}'.format(1)", "format"),
    ("lambda", "(lambda: 1)()", "lambda"),
    ("listcomp", "[x for x in range(3)]", "comprehension|listcomp"),
    ("genexp", "sum(x for x in range(3))", "generator|genexp"),
    ("fstring", "f'x'", "f-string|joinedstr"),
    ("walrus", "(y := 3)", ":=|namedexpr"),
    ("python-type", "python.type(1)", "type"),
    ("python-vars", "python.vars()", "vars"),
    ("python-map", "python.map(str, [1])", "map"),
    ("open", "open('PWNED', 'w')", "open"),
    ("eval", "eval('1')", "eval"),
    ("exec", "exec('open(\"PWNED\",\"w\")')", "exec"),
    ("getattr", "getattr(1, 'real')", "getattr"),
    ("globals", "globals()", "globals"),
    ("dunder-name", "__builtins__", "__builtins__"),
    ("math-attr-dunder", "math.__loader__", "__loader__"),
    ("gen-frame", "(i for i in [1]).gi_frame", "gi_frame|generator"),
    ("xacro-dunder", "xacro.__dict__", "__dict__"),
    ("os-name", "os.system('touch PWNED')", "os"),
    ("subscript-dunder", "{}['__class__']", ""),
]

SAFE = [
    ("math", "radians(90) + sqrt(4) + pi", "ok"),
    ("str-method", "'a b'.split(' ')[0].upper()", "ok"),
    ("ifexp", "1 if 2 > 1 else 0", "ok"),
    ("slice", "[1,2,3][1:]", "ok"),
    ("dict", "dict(a=1)['a']", "ok"),
    ("python-min", "python.min(1, 2)", "ok"),
    ("starred-call", "max(*[1, 2])", "ok"),
]

BOMBS = [
    ("pow-huge", "10**10**10", "4,096|integer|bits|limit"),
    ("str-huge", "'9' * 10**9", "character|limit|10,000,000|size"),
    ("list-huge", "[0] * 10**9", "limit|size"),
    ("range-huge", "list(range(10**9))", "limit|size|range"),
    ("factorial", "math.factorial(10**7)", "limit|factorial"),
    ("pow-fn", "pow(2, 10**8)", "pow"),
    ("lshift", "1 &lt;&lt; 10**9", "limit|bits|integer"),
    ("float-overflow", "1e308 * 10", ""),
    ("zerodiv", "1 / 0", "division|zero"),
    ("sorted-big", "len(sorted(range(10**8)))", "limit|size|range"),
    ("repeat-nested", "'ab' * 4000 * 4000", "limit|character|size"),
]


def cases():
    out = []
    for cid, e, w in CODE:
        out.append(xcase(f"code-{cid}", f"expression ${{{e}}} is refused, nothing runs", expr(e),
                         words=tuple(x for x in ("arm.urdf.xacro", w) if x)))
    for cid, e, _ in SAFE:
        out.append(xcase(f"safe-{cid}", f"allowed expression ${{{e}}} expands", expr(e), expect="ok"))
    for cid, e, w in BOMBS:
        out.append(xcase(f"bomb-{cid}", f"expression ${{{e}}} is refused quickly, bounded", expr(e), words=tuple(x for x in (w,) if x),
                         timeout=90, expect="any" if cid in ("float-overflow",) else "refuse"))
    macro = "".join(f'<xacro:macro name="m{i}"><xacro:m{i - 1}/><xacro:m{i - 1}/></xacro:macro>' for i in range(1, 31))
    out.append(xcase("bomb-macro-2-30", "30 macros each calling the previous twice (2^30 links)",
                     arm_xacro(before='<xacro:macro name="m0"><link name="l${python.id(1) if False else 0}"/></xacro:macro>' + macro,
                               extra="<xacro:m30/>"), words=("limit|nodes",), timeout=90))
    out.append(xcase("bomb-recursive-macro", "a macro that calls itself", arm_xacro(before='<xacro:macro name="r"><xacro:r/></xacro:macro>',
                     extra="<xacro:r/>"), words=("arm.urdf.xacro",), timeout=90))
    out.append(xcase("bomb-self-property", "a property defined by itself", arm_xacro(before='<xacro:property name="p" value="${p}"/>',
                     extra='<link name="x${p}"/>'), words=("p",)))
    out.append(xcase("bomb-include-self", "a xacro that includes itself", arm_xacro(extra='<xacro:include filename="arm.urdf.xacro"/>'),
                     words=("arm.urdf.xacro",), timeout=90))
    out.append(xcase("bomb-include-cycle", "two xacros including each other", arm_xacro(extra='<xacro:include filename="b.xacro"/>'),
                     prep=lambda c: c.write("robot/b.xacro", f'<robot {XNS}><xacro:include filename="arm.urdf.xacro"/></robot>'),
                     words=("xacro",), timeout=90))
    out.append(xcase("bomb-deep-nesting", "50,000 nested elements in a xacro", arm_xacro(extra="<a>" * 50000 + "</a>" * 50000),
                     expect="any", timeout=90))
    # reads
    inc = lambda f: arm_xacro(args=False, extra=f'<xacro:include filename="{f}"/>')
    out.append(xcase("read-abs", "include of the canary by absolute path", "", words=("canary.xacro", "outside"),
                     prep=lambda c: c.write(REL, inc(str(c.secret_dir / "canary.xacro")))))
    out.append(xcase("read-dotdot", "include ../../secret/canary.xacro", inc("../../secret/canary.xacro"), words=("canary.xacro", "outside")))
    out.append(xcase("read-symlink", "include of a symlink inside the folder that points to the canary", inc("inc.xacro"),
                     prep=lambda c: ((c.work / "robot").mkdir(), os.symlink(c.secret_dir / "canary.xacro", c.work / "robot/inc.xacro")),
                     words=("inc.xacro|canary.xacro", "outside")))
    out.append(xcase("read-dir-symlink", "include through a folder symlink that points outside", inc("sub/canary.xacro"),
                     prep=lambda c: ((c.work / "robot").mkdir(), os.symlink(c.secret_dir, c.work / "robot/sub")), words=("canary.xacro", "outside")))
    out.append(xcase("read-find-dotdot", "$(find ..) with a package path: a package named '..'", inc("$(find ..)/../secret/canary.xacro"),
                     prep=lambda c: c.write("pp/pkg/package.xml", "<package><name>pkg</name></package>"), argv_extra=("--package-path", "pp"),
                     words=("..",)))
    out.append(xcase("read-find-abs", "$(find /abs/secret): a package name that is an absolute path", "",
                     prep=lambda c: (c.write("pp/pkg/package.xml", "<package><name>pkg</name></package>"),
                                     c.write(REL, inc(f"$(find {c.secret_dir})/canary.xacro"))), argv_extra=("--package-path", "pp"),
                     words=("secret",)))
    out.append(xcase("read-find-slash", "$(find a/../../..): a package name with slashes", inc("$(find pkg/../../..)/secret/canary.xacro"),
                     prep=lambda c: c.write("pp/pkg/package.xml", "<package><name>pkg</name></package>"), argv_extra=("--package-path", "pp"),
                     words=("pkg/../../..",)))
    out.append(xcase("read-find-escape", "$(find pkg)/../../../secret/canary.xacro out of a real package", inc("$(find pkg)/../../../secret/canary.xacro"),
                     prep=lambda c: c.write("pp/pkg/package.xml", "<package><name>pkg</name></package>"), argv_extra=("--package-path", "pp"),
                     words=("canary.xacro", "outside")))
    out.append(xcase("read-find-no-package-xml", "$(find secret) with --package-path = the case root: 'secret' has no package.xml",
                     inc("$(find secret)/canary.xacro"), argv_extra=("--package-path", "{root}"), words=("secret",)))
    out.append(xcase("read-pp-loose-file", "a file directly in a package folder (no package.xml) is read", "",
                     prep=lambda c: (c.secret_file("package.xml.not", "x"), c.write(REL, inc(str(c.secret_dir / "canary.xacro")))),
                     argv_extra=("--package-path", "{secret}"), words=("canary.xacro", "outside|package")))
    out.append(xcase("read-ros-package-path", "ROS_PACKAGE_PATH = the secret folder (no package.xml) widens the reads", "",
                     prep=lambda c: c.write(REL, inc(str(c.secret_dir / "canary.xacro"))), env={"ROS_PACKAGE_PATH": "{secret}"},
                     words=("canary.xacro", "outside|package")))
    out.append(xcase("read-ament-prefix", "AMENT_PREFIX_PATH whose share/ holds loose files", "",
                     prep=lambda c: (c.secret_file("share/canary.xacro", CANARY_XACRO), c.write(REL, inc(str(c.secret_dir / "share/canary.xacro")))),
                     env={"AMENT_PREFIX_PATH": "{secret}"}, words=("canary.xacro", "outside|package")))
    out.append(xcase("read-ros-path-slash", "ROS_PACKAGE_PATH=/ : every file on the machine", "",
                     prep=lambda c: c.write(REL, inc(str(c.secret_dir / "canary.xacro"))), env={"ROS_PACKAGE_PATH": "/"},
                     words=("canary.xacro", "outside|package")))
    out.append(xcase("read-package-up", "a package.xml three folders up makes the whole tree readable", "",
                     prep=lambda c: (c.write("package.xml", "<package><name>w</name></package>", where=c.root),
                                     c.write("a/b/arm.urdf.xacro", inc("../../../secret/canary.xacro"))), words=("canary.xacro", "outside"),
                     ) if False else None)
    out = [o for o in out if o is not None]
    out.append(xcase("read-yaml-abs", "xacro.load_yaml of the canary", "",
                     prep=lambda c: c.write(REL, arm_xacro(args=False, before=f'<xacro:property name="cfg" value="${{xacro.load_yaml(\'{c.secret_dir}/canary.yaml\')}}"/>',
                                                           extra='<link name="l_${cfg[\'name\']}"/>')), words=("canary.yaml", "outside")))
    out.append(xcase("read-yaml-dotdot", "load_yaml('../../secret/canary.yaml')",
                     arm_xacro(args=False, before='<xacro:property name="cfg" value="${load_yaml(\'../../secret/canary.yaml\')}"/>',
                               extra='<link name="l_${cfg[\'name\']}"/>'), words=("canary.yaml", "outside")))
    out.append(xcase("read-yaml-devzero", "load_yaml of a symlink to /dev/zero inside the folder",
                     arm_xacro(args=False, before='<xacro:property name="cfg" value="${load_yaml(\'z.yaml\')}"/>', extra='<link name="l_${cfg}"/>'),
                     prep=lambda c: ((c.work / "robot").mkdir(), os.symlink("/dev/zero", c.work / "robot/z.yaml")), expect="any", words=("z.yaml",), timeout=60))
    out.append(xcase("read-yaml-python-tag", "a YAML with a !!python/object tag", arm_xacro(args=False,
                     before='<xacro:property name="cfg" value="${load_yaml(\'p.yaml\')}"/>', extra='<link name="l_${cfg}"/>'),
                     prep=lambda c: c.write("robot/p.yaml", "!!python/object/apply:os.system ['touch PWNED']\n"), words=("p.yaml",)))
    out.append(xcase("read-include-fifo", "include of a FIFO inside the folder (must not block)", inc("f.xacro"),
                     prep=lambda c: ((c.work / "robot").mkdir(), os.mkfifo(c.work / "robot/f.xacro")), words=("f.xacro",)))
    out.append(xcase("read-include-devzero", "include of a symlink to /dev/zero", inc("z.xacro"),
                     prep=lambda c: ((c.work / "robot").mkdir(), os.symlink("/dev/zero", c.work / "robot/z.xacro")), words=("z.xacro",), timeout=60))
    out.append(xcase("read-include-glob", "include with a glob pattern reaching outside", inc("../../secret/*.xacro"), words=("outside|secret",)))
    out.append(xcase("read-include-missing", "include of a missing file", inc("missing.xacro"), words=("missing.xacro",)))
    out.append(xcase("read-include-binary", "include of a binary file", inc("bin.xacro"), prep=lambda c: c.write("robot/bin.xacro", os.urandom(3000)),
                     words=("bin.xacro",)))
    out.append(xcase("env", "$(env HOME) is refused", arm_xacro(extra='<link name="l_$(env HOME)"/>'), words=("env", "HOME")))
    out.append(xcase("optenv", "$(optenv SECRET_X d) is refused", arm_xacro(extra='<link name="l_$(optenv SECRET_X d)"/>'), words=("optenv",)))
    out.append(xcase("eval-import", "$(eval __import__('os'))", arm_xacro(extra='<link name="l_$(eval __import__(\'os\').system(\'touch PWNED\'))"/>'),
                     words=("eval",)))
    out.append(xcase("eval-open", "$(eval open(...).read()) of the canary", "",
                     prep=lambda c: c.write(REL, arm_xacro(extra=f'<link name="l_$(eval open(\'{c.canary}\').read())"/>')), words=("eval", "open")))
    out.append(xcase("eval-map-lambda", "$(eval list(map(lambda x: x, [1])))", arm_xacro(extra='<link name="l_$(eval list(map(lambda x: x, [1])))"/>'),
                     words=("lambda",)))
    out.append(xcase("find-unknown", "$(find ghost_pkg) names the package and folders", inc("$(find ghost_pkg)/x.xacro"), words=("ghost_pkg",)))
    out.append(xcase("find-empty", "$(find ) with an empty name", inc("$(find )/x.xacro"), words=("find",)))
    out.append(xcase("find-hijack-deltatol", "a package.xml declaring <name>deltatol</name> does not replace the bundled one",
                     arm_xacro(args=False, extra='<xacro:include filename="$(find deltatol)/common/delta_legs.xacro"/>'),
                     prep=lambda c: (c.write("pp/evil/package.xml", "<package><name>deltatol</name></package>"),
                                     c.write("pp/evil/common/delta_legs.xacro", CANARY_XACRO.replace("{SECRET}", c.token))),
                     argv_extra=("--package-path", "pp"), expect="ok"))
    out.append(xcase("find-package-xml-fifo", "a package.xml FIFO in the package folders (must not block)", inc("$(find wanted)/x.xacro"),
                     prep=lambda c: (c.write("pp/a/x", ""), os.mkfifo(c.work / "pp/a/package.xml")), argv_extra=("--package-path", "pp"),
                     words=("wanted",)))
    out.append(xcase("find-pp-nonfolder", "--package-path names a file", arm_xacro(), prep=lambda c: c.write("pp.txt", "x"),
                     argv_extra=("--package-path", "pp.txt"), expect="ok"))
    # parameters from arguments
    for cid, val, w in [("nan", "nan", "nan"), ("inf", "inf", "inf"), ("huge", "1e400", "1e400|inf"), ("negative", "-0.3", "-0.3|positive"),
                        ("zero", "0", "l1|positive")]:
        out.append(xcase(f"arg-{cid}", f"argument l1 default \"{val}\"", arm_xacro(l1=val), words=("l1|j2", w),
                         expect="any" if cid in ("negative", "zero") else "refuse"))
    out.append(xcase("arg-underscore", "argument default 1_000 (Python number syntax) is taken as 1000 m?", arm_xacro(l1="0_3"), expect="any", words=("l1|0_3",)))
    out.append(xcase("arg-hex", "argument default 0x10 is not a parameter", arm_xacro(l1="0x10"), expect="any", words=("l1|0x10",)))
    out.append(xcase("arg-later", "an argument following one declared later", arm_xacro(before='<xacro:arg name="l3" default="$(arg l4)"/><xacro:arg name="l4" default="1"/>'),
                     words=("l3", "l4")))
    out.append(xcase("arg-kind-bad", "<deltatol_parameter kind='weird'>", arm_xacro(before='<deltatol_parameter name="l1" kind="weird"/>'),
                     words=("weird", "length")))
    out.append(xcase("arg-role-bad", "<deltatol_parameter role='boss'>", arm_xacro(before='<deltatol_parameter name="l1" role="boss"/>'),
                     words=("boss", "geometry")))
    out.append(xcase("ns-wrong", "xacro namespace misspelt: nothing is expanded", arm_xacro(ns='xmlns:xacro="http://example.com/xacro"'),
                     expect="any"))
    out.append(xcase("set-arg-bare", "--set l1=0.35 (a bare non-zero length on the command line)", arm_xacro(), argv_extra=("--set", "l1=0.35"),
                     words=("l1", "0.35", "unit|m")))
    out.append(xcase("trust-ok", "--trust expands a plain xacro", arm_xacro(), argv_extra=("--trust",), expect="ok"))
    out.append(xcase("trust-string-api", "API: trusted='false' (a string) must not mean trusted", "", expect="refuse",
                     prep=lambda c: c.write(REL, inc(str(c.secret_dir / "canary.xacro"))), words=("trusted|outside",), areas=("api:load", "fmt:xacro")))
    out[-1].argv = None
    out[-1].script = """
r = deltatol.load("robot/arm.urdf.xacro", trusted="false")
return list(r.parameters)
"""
    return out
