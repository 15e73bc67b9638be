"""The restricted xacro expansion (deltatol.description.xacro_sandbox): what a description may not do, and
that every description that did nothing wrong expands exactly as xacro itself expands it.

Each payload below is live: expanded with ``trusted=True`` (xacro's own evaluator, as deltatol
did before) it runs its code, leaks its file or hangs; the default expansion refuses it with an
``UnsafeDescriptionError`` (or ``ExpansionLimitError``) naming the expression or file.
"""

from __future__ import annotations

import ast
import contextlib
import importlib.metadata
import math
import subprocess
import sys
import time
import xml.dom.minidom
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import xacro
from xacro import substitution_args

import deltatol
from deltatol.cli import build_parser, main
from deltatol.description import models as description
from deltatol.description import xacro_eval, xacro_sandbox
from deltatol.description.packages import search_paths
from deltatol.errors import ExpansionLimitError, ModelError, UnsafeDescriptionError

NS = "http://www.ros.org/wiki/xacro"
#: one revolute joint 0.25 m along x from the base: a robot deltatol loads
ARM = (
    '<link name="base_link"/><link name="tool0"/>'
    '<joint name="j1" type="revolute"><parent link="base_link"/><child link="tool0"/>'
    '<origin xyz="${reach} 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="0" velocity="1"/></joint>'
)


def _write(path: Path, body: str, reach: str = "0.25") -> Path:
    """A loadable one-joint robot at ``path`` with ``body`` (the payload) inside it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        f'<robot name="arm" xmlns:xacro="{NS}"><xacro:property name="reach" value="{reach}"/>{body}{ARM}</robot>'
    )
    return path


def _expand(path: Path, trusted: bool) -> str:
    return description.expand(path, {}, search_paths(), trusted=trusted)


def _greedy(expression: str) -> str:
    """A property evaluated where it stands (``lazy_eval="false"``), used nowhere."""
    return f'<xacro:property name="payload" lazy_eval="false" value="{expression}"/>'


def _generator_frame_escape(marker: Path) -> str:
    """A generator's frame walks back to xacro's ``safe_eval`` and its module's ``os`` (no dunder)."""
    return "${[*(g := (g.gi_frame.f_back.f_back.f_globals['os'].system('touch " + str(marker) + "') for _ in [1]))]}"


# --- code execution: refused, and nothing ran ----------------------------------------------


@pytest.mark.parametrize(
    ("payload", "named"),
    [
        (_generator_frame_escape, "gi_frame"),
        (lambda m: "${__import__('os').system('touch " + str(m) + "')}", "__import__"),
    ],
    ids=["generator-frame-escape", "__import__"],
)
def test_code_execution_is_refused_and_does_not_run(payload: Callable[[Path], str], named: str, tmp_path: Path) -> None:
    marker = tmp_path / "marker"
    path = _write(tmp_path / "robot" / "arm.urdf.xacro", _greedy(payload(marker)))
    with pytest.raises(UnsafeDescriptionError, match="--trust") as info:
        deltatol.load(path)
    assert named in str(info.value) and str(path) in str(info.value)
    assert not marker.exists()


def test_the_generator_frame_escape_is_live_under_xacros_own_evaluator(tmp_path: Path) -> None:
    """The payload the default refuses does run ``os.system`` when trusted (what deltatol did)."""
    marker = tmp_path / "marker"
    path = _write(tmp_path / "robot" / "arm.urdf.xacro", _greedy(_generator_frame_escape(marker)))
    _expand(path, trusted=True)
    assert marker.exists()


# --- leaks of interpreter internals and files ----------------------------------------------

FORMAT = '<xacro:property name="f" value="{0.__class__.__mro__}"/>'


@pytest.mark.parametrize(
    ("body", "named"),
    [
        ('<material name="${(x for x in [1]).gi_frame.f_back}"/>', "generator expression"),
        ('<material name="${math.pi.real}"/>', "'.real' on a float"),
        ('<material name="${xacro.arg.gi_frame}"/>', "'.gi_frame' on a function"),
        (FORMAT + '<material name="${f.format(1)}"/>', "str.format"),
        (FORMAT + '<material name="${python.str.format(f, 1)}"/>', "str.format"),
        ('<material name="${().__class__.__bases__[0].__subclasses__()}"/>', "dunder"),
        ('<material name="${python.vars(math)}"/>', "python.vars"),
        ('<material name="${python.type(1)}"/>', "python.type"),
        ('<material name="${math.sin}"/>', "'math.sin' is a function"),
        ('<material name="${python}"/>', "is a namespace"),
        ('<material name="${(lambda: 1)()}"/>', "lambda"),
        ('<material name="${[c for c in python.range(3)]}"/>', "comprehension"),
        ('<material name="${python.sorted(k for k in [1])}"/>', "generator expression"),
        ("<material name=\"$(eval f'{pi}')\"/>", "f-string"),
        ('<material name="${(n := 1)}"/>', ":="),
        ('<material name="${open}"/>', "built-in 'open'"),
        ("<material name=\"${'%999999999d' % 1}\"/>", "printf width"),
        ('<material name="$(eval [c for c in [1]])"/>', "$(eval [c for c in [1]])"),
        ('<material name="$(env HOME)"/>', "$(env HOME)"),
        ('<material name="$(optenv HOME nobody)"/>', "$(optenv HOME)"),
    ],
    ids=lambda v: v if len(v) < 30 else None,
)
def test_expressions_outside_the_whitelist_are_refused(body: str, named: str, tmp_path: Path) -> None:
    path = _write(tmp_path / "robot" / "arm.urdf.xacro", body)
    with pytest.raises(UnsafeDescriptionError, match="--trust") as info:
        _expand(path, trusted=False)
    assert named in str(info.value), str(info.value)
    assert str(path) in str(info.value)


def test_str_format_traversal_is_live_under_xacros_own_evaluator(tmp_path: Path) -> None:
    path = _write(tmp_path / "robot" / "arm.urdf.xacro", FORMAT + '<material name="${f.format(1)}"/>')
    assert "&lt;class 'int'&gt;, &lt;class 'object'&gt;" in _expand(path, trusted=True)


@pytest.fixture
def outside(tmp_path: Path) -> Path:
    """A folder beside the description's, holding a macro file and a secret."""
    folder = tmp_path / "outside"
    folder.mkdir()
    (folder / "part.xacro").write_text(
        f'<robot xmlns:xacro="{NS}"><xacro:property name="secret" value="s3cr3t"/></robot>'
    )
    (folder / "secret.yaml").write_text("password: s3cr3t\n")
    return folder


@pytest.mark.parametrize(
    ("body", "named"),
    [
        ('<material name="${xacro.load_yaml(\'/etc/passwd\')}"/>', "xacro.load_yaml('/etc/passwd')"),
        ('<material name="${load_yaml(\'/etc/passwd\')}"/>', "xacro.load_yaml('/etc/passwd')"),
        ('<material name="${xacro.load_yaml(\'../outside/secret.yaml\')}"/>', "'../outside/secret.yaml'"),
        ('<xacro:include filename="OUTSIDE/part.xacro"/>', "xacro:include filename='OUTSIDE/part.xacro'"),
        ('<xacro:include filename="../outside/part.xacro"/>', "xacro:include filename='../outside/part.xacro'"),
        ('<xacro:include filename="sub/../../outside/part.xacro"/>', "'sub/../../outside/part.xacro'"),
        ('<xacro:include filename="link.xacro"/>', "xacro:include filename='link.xacro'"),
        ('<xacro:include filename="linked/part.xacro"/>', "xacro:include filename='linked/part.xacro'"),
        ('<xacro:include filename="OUTSIDE/*.xacro"/>', "xacro:include filename='OUTSIDE/*.xacro'"),
    ],
    ids=["load_yaml-etc-passwd", "deprecated-load_yaml", "load_yaml-dotdot", "include-absolute",
         "include-dotdot", "include-dotdot-twice", "symlinked-file", "symlinked-folder", "include-glob"],
)  # fmt: skip
def test_reads_outside_the_description_are_refused(body: str, named: str, tmp_path: Path, outside: Path) -> None:
    robot = tmp_path / "robot"
    (robot / "sub").mkdir(parents=True)
    (robot / "link.xacro").symlink_to(outside / "part.xacro")
    (robot / "linked").symlink_to(outside, target_is_directory=True)
    body, named = body.replace("OUTSIDE", str(outside)), named.replace("OUTSIDE", str(outside))
    path = _write(robot / "arm.urdf.xacro", body + '<material name="${secret}"/>' * ("include" in body))
    with pytest.raises(UnsafeDescriptionError, match="--trust") as info:
        deltatol.load(path)
    text = str(info.value)
    assert named in text and f"outside the description's folder {robot.resolve()}" in text, text
    if "passwd" not in body:
        assert str(outside.resolve()) in text  # the file it resolves to, symlinks followed
        assert "s3cr3t" in _expand(path, trusted=True)  # what the read would have copied into the model


def test_reads_inside_the_tree_and_the_package_folders_are_allowed(tmp_path: Path, outside: Path) -> None:
    """A sub-folder of the description's, a package found by --package-path, and the ROS
    package holding the description (a package.xml up to three folders up) may be read."""
    pkg = tmp_path / "ws" / "my_pkg"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "config").mkdir()
    (pkg / "package.xml").write_text("<package><name>my_pkg</name></package>")
    (pkg / "config" / "arm.yaml").write_text("reach: 0.3\n")
    (pkg / "urdf" / "sub").mkdir()
    (pkg / "urdf" / "sub" / "part.xacro").write_text(
        f'<robot xmlns:xacro="{NS}"><xacro:property name="scale" value="1"/></robot>'
    )
    body = (
        '<xacro:include filename="sub/part.xacro"/>'
        '<xacro:property name="cfg" value="${xacro.load_yaml(\'../config/arm.yaml\')}"/>'
    )
    path = _write(pkg / "urdf" / "arm.urdf.xacro", body, reach="${cfg['reach'] * scale}")
    assert deltatol.load(path).parameters["j1.x"] == 0.3
    # the same description outside any package may not reach ../config
    (pkg / "package.xml").unlink()
    with pytest.raises(UnsafeDescriptionError, match=r"\.\./config/arm\.yaml"):
        _expand(path, trusted=False)
    # a package folder given to deltatol may be read through $(find) (a package holds a package.xml)
    (pkg / "package.xml").write_text("<package><name>my_pkg</name></package>")
    elsewhere = _write(
        tmp_path / "mine" / "arm.urdf.xacro",
        '<xacro:property name="cfg" value="${xacro.load_yaml(\'$(find my_pkg)/config/arm.yaml\')}"/>',
        reach="${cfg.reach}",
    )
    assert deltatol.load(elsewhere, package_paths=[tmp_path / "ws"]).parameters["j1.x"] == 0.3


# --- bounds ------------------------------------------------------------------------------


def _doubling_bomb(levels: int) -> str:
    """``levels`` macros, each calling the previous one twice: 2**levels links."""
    macros = ['<xacro:macro name="m0"><link name="l"/></xacro:macro>']
    macros += [
        f'<xacro:macro name="m{k}"><xacro:m{k - 1}/><xacro:m{k - 1}/></xacro:macro>' for k in range(1, levels + 1)
    ]
    return "".join(macros) + f"<xacro:m{levels}/>"


@pytest.mark.slow
@pytest.mark.parametrize("trusted", [False, True], ids=["default", "trusted"])
def test_a_doubling_macro_bomb_is_refused_quickly(trusted: bool, tmp_path: Path) -> None:
    path = _write(tmp_path / "robot" / "bomb.urdf.xacro", _doubling_bomb(30))
    start = time.perf_counter()
    with pytest.raises(ExpansionLimitError, match="MAX_NODES") as info:
        _expand(path, trusted=trusted)
    seconds = time.perf_counter() - start
    print(f"30 doubling macros ({'trusted' if trusted else 'default'}): refused after {seconds:.2f} s: {info.value}")
    assert str(path) in str(info.value) and f"{xacro_sandbox.MAX_NODES:,}" in str(info.value)
    assert seconds < xacro_sandbox.TIME_BUDGET  # the node bound, long before the clock


def test_the_time_budget_refuses_a_slow_expansion(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(xacro_sandbox, "TIME_BUDGET", 0.2)
    path = _write(tmp_path / "robot" / "bomb.urdf.xacro", _doubling_bomb(13))  # 150,000 nodes: a second or more
    with pytest.raises(ExpansionLimitError, match=r"the time taken \[s\].*TIME_BUDGET"):
        _expand(path, trusted=False)


@pytest.mark.parametrize(
    ("body", "constant"),
    [
        ('<material name="${10**10**10}"/>', "MAX_INT_BITS"),
        ('<material name="${2 &lt;&lt; 10**9}"/>', "MAX_INT_BITS"),
        ("<material name=\"${'a' * 10**9}\"/>", "MAX_VALUE_SIZE"),
        ('<material name="${[[0] * 1000] * 10**6}"/>', "MAX_VALUE_SIZE"),
        ('<material name="${math.factorial(10**7)}"/>', "MAX_FACTORIAL"),
        ('<material name="${python.len(python.range(10**12))}"/>', "MAX_VALUE_SIZE"),
        (
            '<xacro:property name="s0" value="abcdefghij"/>'
            + "".join(f'<xacro:property name="s{k}" value="${{s{k - 1}}}${{s{k - 1}}}"/>' for k in range(1, 40))
            + '<material name="${s39}"/>',
            "MAX_CHARACTERS",
        ),
    ],
    ids=["power", "shift", "string-times", "nested-lists", "factorial", "range", "string-doubling"],
)
def test_values_too_large_are_refused_before_they_are_built(body: str, constant: str, tmp_path: Path) -> None:
    path = _write(tmp_path / "robot" / "big.urdf.xacro", body)
    start = time.perf_counter()
    with pytest.raises(ExpansionLimitError, match=constant) as info:
        _expand(path, trusted=False)
    assert str(path) in str(info.value)
    assert time.perf_counter() - start < 20.0


def test_the_evaluated_text_and_the_document_are_bounded(tmp_path: Path) -> None:
    """A 1 MB property used 60 times: each value is small enough, their text (60 MB) is not; a
    1 MB comment in a macro called 60 times: nothing is evaluated, the document (60 MB) is refused."""
    body = '<xacro:property name="big" value="${\'a\' * 10**6}"/>' + '<material name="${big}"/>' * 60
    path = _write(tmp_path / "robot" / "wide.urdf.xacro", body)
    with pytest.raises(ExpansionLimitError, match="the characters the expressions and substitutions evaluate to"):
        _expand(path, trusted=False)
    body = f'<xacro:macro name="c" params="i"><!-- {"x" * 10**6} --><material name="m${{i}}"/></xacro:macro>'
    body += "".join(f'<xacro:c i="{i}"/>' for i in range(60))
    path = _write(tmp_path / "robot" / "comments.urdf.xacro", body)
    with pytest.raises(ExpansionLimitError, match=r"the characters of the document reached .*MAX_CHARACTERS"):
        _expand(path, trusted=True)
    assert len(_plain_xacro(path, {})) > 60 * 10**6  # what xacro alone writes


# --- the command line -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("body", "named", "limit"),
    [
        (_greedy("MARKER"), "gi_frame", False),
        ("<material name=\"${xacro.load_yaml('/etc/passwd')}\"/>", "xacro.load_yaml('/etc/passwd')", False),
        ('<xacro:include filename="../outside/part.xacro"/>', "xacro:include filename='../outside/part.xacro'", False),
        (_doubling_bomb(30), "MAX_NODES", True),
    ],
    ids=["generator-frame-escape", "load_yaml", "include", "doubling-bomb"],
)
def test_the_cli_refuses_with_exit_code_2_and_no_traceback(
    body: str, named: str, limit: bool, tmp_path: Path, outside: Path
) -> None:
    marker = tmp_path / "marker"
    path = _write(tmp_path / "robot" / "arm.urdf.xacro", body.replace("MARKER", _generator_frame_escape(marker)))
    result = subprocess.run(
        [sys.executable, "-P", "-m", "deltatol.cli", "info", str(path)], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith("deltatol: error: ") and named in result.stderr, result.stderr
    assert "Traceback" not in result.stderr and result.stdout == ""
    assert ("--trust" in result.stderr) != limit  # a limit is no matter of trust
    assert not marker.exists()


def test_every_command_that_reads_a_robot_takes_trust() -> None:
    parser = build_parser()
    commands = next(a for a in parser._actions if a.dest == "command").choices
    assert isinstance(commands, dict)
    readers = [  # study's ROBOT is one of its presets' bundled names (choices), no description to read
        name
        for name, sub in commands.items()
        if any(a.dest == "robot" and not a.option_strings and a.choices is None for a in sub._actions)
    ]
    assert set(readers) == {"info", "variants", "analyze", "allocate", "compensate", "calibrate", "view"}
    for name in readers:
        assert any("--trust" in a.option_strings for a in commands[name]._actions), name


# --- trusted mode, for a legitimate file that needs it ------------------------------------


def test_trusted_mode_expands_what_the_default_refuses(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A comprehension (beside a string method, which the default allows): legitimate, refused by
    default, expanded with trust."""
    body = (
        '<xacro:property name="side" value="left"/>'
        '<xacro:property name="reaches" value="${[0.1 * k for k in python.range(1, 4)]}"/>'
    )
    reach = "${python.sum(reaches) if side.upper() == 'LEFT' else 0.0}"
    path = _write(tmp_path / "robot" / "arm.urdf.xacro", body, reach=reach)
    with pytest.raises(UnsafeDescriptionError, match="a comprehension is not allowed"):
        deltatol.load(path)
    robot = deltatol.load(path, trusted=True)
    assert robot.description.trusted
    assert math.isclose(robot.parameters["j1.x"], 0.1 + 0.2 + 0.3, rel_tol=0, abs_tol=1e-15)
    assert np.allclose(robot.variant(**{"j1.x": 0.5}).fk([0.0]), [0.5, 0.0, 0.0])  # variants stay trusted
    with pytest.raises(UnsafeDescriptionError):  # the cached trusted expansion is not the default's
        deltatol.describe(path)
    assert main(["info", str(path), "--trust"]) == 0
    assert "j1.x" in capsys.readouterr().out


# --- legitimate descriptions: the same text as xacro's own evaluator ------------------------


@pytest.fixture
def legit(tmp_path: Path) -> Path:
    """A description using what ROS descriptions use: properties, math, conditionals, lists and
    subscripts, a yaml file in the tree (subscripts, dotted keys, !degrees), an include with a
    namespace, macros with defaults and blocks, $(arg), $(eval), xacro.arg."""
    root = tmp_path / "legit"
    (root / "config").mkdir(parents=True)
    (root / "config" / "kinematics.yaml").write_text(
        "shoulder: {x: 0.05, z: 0.4, tilt: !degrees 30}\nlinks: [0.35, 0.3, 0.08]\nname: demo\n"
    )
    (root / "macros.xacro").write_text(
        f'<robot xmlns:xacro="{NS}"><xacro:property name="scale" value="2"/>'
        '<xacro:macro name="link" params="name size:=0.1 *origin"><link name="${name}"><visual>'
        '<xacro:insert_block name="origin"/><geometry><box size="${size} ${size / 2} ${size * scale}"/>'
        "</geometry></visual></link></xacro:macro></robot>"
    )
    body = """
  <xacro:arg name="upper" default="0.4"/>
  <deltatol_parameter name="upper" kind="length"/>
  <xacro:include filename="macros.xacro" ns="m"/>
  <xacro:property name="cfg" value="${xacro.load_yaml('config/kinematics.yaml')}"/>
  <xacro:property name="lengths" value="${[$(arg upper), cfg['links'][1], cfg.links[2]]}"/>
  <xacro:property name="half" value="${lengths[0] / 2}"/>
  <xacro:property name="mode" value="fast"/>
  <xacro:m.link name="link_a" size="${max(lengths) - min(lengths)}"><origin xyz="0 0 ${half}"/></xacro:m.link>
  <xacro:m.link name="link_b"><origin rpy="${radians(90)} 0 ${-pi / 4}"/></xacro:m.link>
  <xacro:if value="${mode == 'fast' and len(lengths) == 3}"><link name="fast_${cfg.name}"/></xacro:if>
  <xacro:unless value="${python.abs(half - 0.2) &lt; 1e-12}"><link name="never"/></xacro:unless>
  <material name="${'%s_%d' % (cfg['name'], 3)}"/>
  <material name="${python.sorted(cfg['shoulder'])} ${python.list(python.zip(lengths, python.range(3)))}"/>
  <material name="${m.scale ** 3} ${7 // 2} ${-7 % 3} ${2 ** -1} ${1 if None is None else 0} ${[1, 2][-1:]}"/>
  <material name="${math.atan2(1, 2)}"/>
  <material name="${xacro.arg('upper')} $(eval 2 * upper + pi) ${python.round(sqrt(2), 3)} ${e} ${tau}"/>
  <material name="${fabs(-1.5) + floor(2.7) + ceil(0.2) + hypot(3, 4) + log(e) + exp(0) + degrees(pi)}"/>
  <material name="${python.sum(lengths)} ${python.any([0, 1])} ${python.all([])} ${python.int('12') + 1}"/>
  <material name="${'a' in 'abc'} ${1 &lt; 2 &lt;= 2} ${not 0} ${(1, 2)} ${dict(k=cfg.shoulder.x)}"/>
"""
    reach = "${cfg['shoulder']['x'] + lengths[0] * cos(cfg.shoulder.tilt) if mode == 'fast' else 0}"
    return _write(root / "legit.urdf.xacro", body, reach=reach)


def _plain_xacro(path: Path, arguments: dict[str, float]) -> str:
    """xacro alone, no deltatol hook but ``$(find deltatol)``: the reference expansion."""
    original = substitution_args._eval_find
    substitution_args._eval_find = lambda package: str(description.robots_dir())
    try:
        with description._XACRO_LOCK:
            return str(xacro.process_file(str(path), mappings={k: repr(v) for k, v in arguments.items()}).toxml())
    finally:
        substitution_args._eval_find = original


def test_a_legitimate_description_expands_as_xacro_expands_it(legit: Path) -> None:
    default = _expand(legit, trusted=False)
    assert default == _expand(legit, trusted=True) == _plain_xacro(legit, {})
    # and the numbers are the ones computed here, independently
    assert deltatol.describe(legit).defaults == {"upper": 0.4}
    doc = xml.dom.minidom.parseString(default)
    origin = doc.getElementsByTagName("joint")[0].getElementsByTagName("origin")[0]
    reach = 0.05 + 0.4 * math.cos(math.radians(30))
    assert math.isclose(float(origin.getAttribute("xyz").split()[0]), reach, rel_tol=0, abs_tol=1e-15)
    sizes = {link.getAttribute("name"): link for link in doc.getElementsByTagName("link")}
    assert "fast_demo" in sizes and "never" not in sizes
    box = sizes["link_a"].getElementsByTagName("box")[0].getAttribute("size").split()
    assert np.allclose([float(v) for v in box], [0.4 - 0.08, (0.4 - 0.08) / 2, (0.4 - 0.08) * 2], rtol=0, atol=1e-15)
    names = [m.getAttribute("name") for m in doc.getElementsByTagName("material")]
    assert names[0] == "demo_3" and names[4].split()[1] == repr(2 * 0.4 + math.pi)
    # an override reaches the expansion the same way
    assert _expand(legit, trusted=False) != description.expand(legit, {"upper": 0.5}, search_paths())
    assert description.expand(legit, {"upper": 0.5}, search_paths()) == _plain_xacro(legit, {"upper": 0.5})


EXPRESSIONS = [
    "1 + 2 * 3 - 4 / 5",
    "7 // 2 + 7 % 3 - 2 ** 10 + 2 ** -2 + (-3) ** 3",
    "0.1 + 0.2",
    "-x + +y - ~3",
    "x if y > 1 else -x",
    "x and y or 0",
    "0 or '' or 5",
    "not x",
    "1 < x <= 2 < y",
    "x == 1.5 != y",
    "sin(x) * cos(y) + tan(0.3) + asin(0.5) + acos(0.5) + atan(1) + atan2(y, x)",
    "sqrt(2) + pow(2, 0.5) + exp(1) + log(10) + log10(10) + log(8, 2) + fabs(-x)",
    "radians(90) + degrees(pi / 4) + pi + e + tau + inf - inf if False else 1",
    "math.pi / 2 + math.cos(math.radians(30))",
    "floor(x) + ceil(x) + trunc(-x) + copysign(1, -0.0) + hypot(3, 4) + fmod(7, 3)",
    "abs(-2) if False else python.abs(-2) + round(2.675, 2) + min(1, 2) + max([3, 4]) + len('abc')",
    "int('42') + float('1e-3') + int(2.9) + bool(0)",
    "str(1.5) == '1.5'",
    "str(1.5) + '_' + str(2)",
    "'%s_%03d %.3f' % ('link', 7, x)",
    "lst[0] + lst[-1] + lst[1:3][0] + len(lst[::2])",
    "props['key'] * 2 + props['nested']['deep']",
    "[1, 2, *lst]",
    "(1, 'a', None, True)",
    "{'a': 1, **props}",
    "{1, 2, 2}",
    "python.sorted([3, 1, 2], reverse=True)",
    "python.list(python.range(2, 10, 3)) + python.list(python.reversed(lst))",
    "python.dict(python.zip(['a', 'b'], lst)) == {'a': 1, 'b': 2}",
    "python.list(python.enumerate(lst, 1))",
    "python.sum(lst) + python.sum(lst, 0.5) + math.fsum([0.1] * 10) + math.prod(lst)",
    "python.divmod(7, 2) + python.tuple(lst)",
    "python.ord('a') + python.any([0, 0]) + python.all([1, 1])",
    "python.repr('x') + python.str(python.complex(1, 2))",
    "python.set([1, 2]) | python.frozenset([3])",
    "xacro.tokenize('a, b;c d')",
    "xacro.tokenize('a|b', '|')",
    "xacro.arg('upper')",
    "math.factorial(10) + math.comb(10, 3) + math.perm(5, 2) + math.gcd(12, 18) + math.lcm(4, 6)",
    "'abc' in 'xabcx' and 2 not in lst and None is None and x is not None",
    "2 ** 100 * 3 << 5 >> 2 & 0xFFFF | 1 ^ 2",
    "1e308 * 10",
    "[0] * 3 + [1] * 2",
]


@pytest.mark.parametrize("expression", EXPRESSIONS)
def test_legitimate_expressions_give_what_xacros_evaluator_gives(expression: str) -> None:
    """Each expression, in a table with properties, against xacro's own ``safe_eval``: the same
    value and type (both in a fresh table)."""

    def table() -> xacro.Table:
        symbols = xacro.Table(xacro._global_symbols)
        for key, value in {"x": 1.5, "y": 2, "lst": [1, 2, 3], "props": {"key": 0.25, "nested": {"deep": 3}}}.items():
            symbols._setitem(key, value, unevaluated=False)
        return symbols

    xacro.substitution_args_context["arg"] = {"upper": "0.4"}
    try:
        expected = xacro.safe_eval(expression, table())
        got = xacro_eval.evaluate(expression, table(), xacro_eval.offered_functions())
    finally:
        xacro.substitution_args_context["arg"] = {}
    assert type(got) is type(expected) and repr(got) == repr(expected)
    assert ast.parse(expression, mode="eval")  # the list holds Python, nothing else


def test_hooks_are_removed_after_every_expansion(tmp_path: Path) -> None:
    originals = (xacro.safe_eval, xacro.parse, xacro.eval_all, xacro.eval_text, xacro.replace_node)
    sub = (substitution_args._eval, substitution_args._eval_find, substitution_args._eval_env)
    ok = _write(tmp_path / "ok.urdf.xacro", "")
    bad = _write(tmp_path / "bad.urdf.xacro", '<material name="${math.pi.real}"/>')
    for path in (ok, bad):
        for trusted in (False, True):
            with contextlib.suppress(ModelError):
                _expand(path, trusted=trusted)
            assert (xacro.safe_eval, xacro.parse, xacro.eval_all, xacro.eval_text, xacro.replace_node) == originals
            assert (substitution_args._eval, substitution_args._eval_find, substitution_args._eval_env) == sub


# --- every description deltatol knows: the same URDF in both modes ------------------------


def _corpus() -> list[Path]:
    bundled = [description.resolve(name) for name in description.bundled_robots()]
    # the test fixtures at the top of tests/data; the ROS packages vendored below it expand with
    # their arguments and package folder in tests/project/test_ros_descriptions.py
    data = sorted((Path(__file__).parents[1] / "data").glob("*.xacro"))
    dist = importlib.metadata.distribution("example-robot-data")
    share = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    return bundled + data + sorted(share.rglob("*.xacro"))


CORPUS = _corpus()


def test_the_corpus_is_what_we_think() -> None:
    names = [p.name for p in CORPUS]
    assert len(CORPUS) == len(description.bundled_robots()) + 3, names  # my_delta and hector's two
    assert "quadrotor_base.urdf.xacro" in names and "my_delta.urdf.xacro" in names


@pytest.mark.parametrize("path", CORPUS, ids=[p.name for p in CORPUS])
def test_every_known_xacro_expands_the_same_in_both_modes(path: Path) -> None:
    """Every bundled model, test fixture and example-robot-data xacro: the default expansion is
    the trusted one and xacro's alone, with the defaults and with an argument changed. (hector's
    quadrotor_base.xacro includes a ``package://`` file name, which xacro cannot open: the same
    error in both modes.)"""
    outcomes = []
    for trusted in (False, True, None):
        try:
            outcomes.append(_plain_xacro(path, {}) if trusted is None else _expand(path, trusted))
        except ModelError as exc:
            outcomes.append(f"error: {str(exc).split(': ', 1)[1]}")
        except Exception as exc:  # xacro alone raises its own exceptions
            outcomes.append(f"error: {exc}")
    if path.name == "quadrotor_base.xacro":
        assert all(o.startswith("error: ") and "package:" in o for o in outcomes), outcomes
        return
    assert outcomes[0] == outcomes[1] == outcomes[2]
    assert "<robot" in outcomes[0]
    try:
        described = deltatol.describe(path)
    except ModelError:  # hector's quadrotor_base.urdf.xacro: a macro nobody calls, so no joints
        return
    parameters = described.defaults
    if not described.origins:
        name = next(iter(parameters))
        changed = {name: parameters[name] * 1.01}
        assert description.expand(path, changed, search_paths()) == _plain_xacro(path, changed)


def test_the_expansion_takes_about_as_long_as_xacros(capsys: pytest.CaptureFixture[str]) -> None:
    """Restricted vs trusted expansion time on the bundled models (printed; not a pass/fail figure
    on a shared machine beyond a factor of 3)."""
    times = {}
    for trusted in (False, True):
        start = time.perf_counter()
        for _ in range(3):
            for name in description.bundled_robots():
                _expand(description.resolve(name), trusted)
        times[trusted] = (time.perf_counter() - start) / 3
    print(f"bundled models, one expansion each: default {times[False]:.3f} s, trusted {times[True]:.3f} s")
    assert times[False] < 3 * times[True]


def _drive(lexer_class: type, text: str) -> tuple[list[tuple[int, str]], str | None]:
    """The tokens eval_text's loop would see from ``lexer_class(xacro.LEXER)``, and the error
    that stops it (None if none), in the order the loop meets them."""
    seen: list[tuple[int, str]] = []
    try:
        lex = lexer_class(xacro.LEXER)
        lex.lex(text)
        while lex.peek():
            seen.append(lex.next())
    except xacro.XacroException as exc:
        return seen, str(exc)
    return seen, None


@pytest.mark.parametrize(
    "text",
    [
        "",
        "plain text",
        "${a * 2}",
        "0 0 ${-length / 2}",
        "$(arg x) and ${y}",
        "$${literal} $$(also)",
        "trailing $",
        "cost $5 and ${x}",
        "${unclosed",
        "ok ${a} then ${broken",
        "$(find pkg)/urdf/${name}.xacro",
    ],
)
def test_the_cached_lexer_gives_xacros_tokens_and_errors(text: str) -> None:
    """Token for token and error for error, at the same step, as xacro's own QuickLexer; and
    again from the cache (the second time the text is lexed)."""
    expected = _drive(xacro.QuickLexer, text)
    assert _drive(xacro_sandbox._CachedLexer, text) == expected
    assert _drive(xacro_sandbox._CachedLexer, text) == expected  # from the cache


def test_the_cached_lexer_leaves_expansions_unchanged(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every bundled xacro expands to the same text with xacro's own lexer."""
    from deltatol.description.bundled import bundled_robots

    cached = {name: deltatol.load(name).description.urdf({}) for name in bundled_robots()}
    monkeypatch.setattr(xacro_sandbox, "_CachedLexer", xacro.QuickLexer)
    for name in bundled_robots():
        fresh = description.describe(description.resolve(name), [])
        assert fresh.urdf({}) == cached[name], name


# --- the data methods real descriptions call (franka_description: xyz.split(' ')) -------------


def _method_table() -> xacro.Table:
    """Properties as xacro holds them: strings, a list, a dict, and load_yaml's wrapped data."""
    symbols = xacro.Table(xacro._global_symbols)
    yaml_data = xacro.YamlDictWrapper({"joint1": {"x": 0.1, "rpy": "0 0 1"}, "items": 3, "names": ["a", "b"]})
    values = {"xyz": "0.1 0.2 0.3", "name": "fr3_link0", "lst": [1, 2, 3], "d": {"k": 1}, "kin": yaml_data}
    for key, value in values.items():
        symbols._setitem(key, value, unevaluated=False)
    return symbols


METHOD_EXPRESSIONS = [
    "xyz.split(' ')[0]",
    "float(xyz.split()[2]) * 2",
    "xyz.rsplit(' ', 1) + list(xyz.partition(' ')) + list(xyz.rpartition(' '))",
    "name.startswith('fr3') and name.endswith('0') and not name.startswith(('ur', 'kuka'))",
    "name.replace('_', '-') + name.replace('x', 'y', 1) + ''.replace('', '-')",
    "'/'.join(['a', name, 'b']) + ','.join(kin.names) + '-'.join('abc')",
    "name.upper() + name.lower() + name.title() + name.capitalize() + ' a '.strip() + 'xa'.lstrip('x')",
    "name.find('link') + name.rfind('x') + name.index('_') + name.count('l') + 'a\\nb'.splitlines()[0].count('a')",
    "name.isidentifier() and '12'.isdigit() and not 'a1'.isalpha() and ' '.isspace()",
    "name.removeprefix('fr3_') + name.removesuffix('0')",
    "d.get('k') + d.get('missing', 5) + len(d.keys()) + sorted(d.values())[0] + len(list(d.items()))",
    "kin.joint1.x + kin.get('items') + len(kin.keys()) + kin.joint1.rpy.split()[2].count('1')",
    "sorted(kin.keys()) + [k for k in ['x']] if False else sorted(kin.keys())",
    "'items' in kin and 3 in kin.values() and len(kin.items) if False else 'joint1' in kin.keys()",
    "lst.index(2) + lst.count(3) + (1, 2, 2).count(2) + (4, 5).index(5)",
    "[*d.keys(), *d.values()]",
]


@pytest.mark.parametrize("expression", METHOD_EXPRESSIONS)
def test_data_methods_give_what_xacros_evaluator_gives(expression: str) -> None:
    """Each method call against xacro's own ``safe_eval``: the same value, of the same type."""
    if "for k in" in expression:  # a comprehension is refused whatever else the expression does
        with pytest.raises(xacro_eval.RefusedError, match="comprehension"):
            xacro_eval.evaluate(expression, _method_table(), xacro_eval.offered_functions())
        return
    expected = xacro.safe_eval(expression, _method_table())
    got = xacro_eval.evaluate(expression, _method_table(), xacro_eval.offered_functions())
    assert type(got) is type(expected) and repr(got) == repr(expected)


def test_a_description_with_data_methods_expands_as_xacro_expands_it(tmp_path: Path) -> None:
    """franka_description's pattern: an origin's ``xyz`` text split into numbers, and keys of a
    load_yaml dictionary read by ``.get`` and ``.keys()``: the three expansions agree."""
    (tmp_path / "robot" / "kinematics.yaml").parent.mkdir(parents=True)
    (tmp_path / "robot" / "kinematics.yaml").write_text("joint1: {xyz: '0.25 0 0.333', effort: 87}\n")
    body = (
        '<xacro:property name="kin" value="${xacro.load_yaml(\'kinematics.yaml\')}"/>'
        '<xacro:property name="xyz" value="${kin.joint1.xyz}"/>'
        "<material name=\"${xyz.split(' ')[0]}_${'-'.join(sorted(kin.joint1.keys()))}_"
        "${kin.joint1.get('effort', 1)}\"/>"
    )
    path = _write(tmp_path / "robot" / "arm.urdf.xacro", body, reach="${float(xyz.split(' ')[2]) / 2}")
    default = _expand(path, trusted=False)
    assert default == _expand(path, trusted=True) == _plain_xacro(path, {})
    assert '<material name="0.25_effort-xyz_87"/>' in default and 'xyz="0.1665 0 0"' in default


@pytest.mark.parametrize(
    ("expression", "refusal"),
    [
        ("xyz.split.__self__", "dunder attribute"),  # the method's owner or globals: never reached
        ("xyz.split", "a method, not a value"),  # a method is only ever called
        ("len(xyz.split)", "a method, not a value"),
        ("xyz.split.function", "on a method"),  # the implementation behind the method object
        ("xyz.split.owner", "on a method"),
        ("xyz.format(1)", "str.format"),
        ("xyz.encode()", "str.encode is not offered"),
        ("xyz.center(1000000000)", "str.center is not offered"),  # a wide text from a short one
        ("xyz.zfill(1000000000)", "str.zfill is not offered"),
        ("xyz.maketrans('a', 'b')", "str.maketrans is not offered"),
        ("lst.append(4)", "list.append is not offered"),  # no method mutates a property
        ("lst.pop()", "list.pop is not offered"),
        ("d.update({'k': 2})", "dict.update is not offered"),
        ("d.setdefault('k', 2)", "dict.setdefault is not offered"),
        ("kin.pop('items')", "dict.pop is not offered"),  # a load_yaml dict: dict's own attribute
        ("kin.copy()", "dict.copy is not offered"),
        ("(1.5).real", "on a float object"),
        ("xacro.arg.__globals__", "dunder attribute"),
    ],
)
def test_data_methods_open_no_hole(expression: str, refusal: str) -> None:
    """What the method whitelist must not let through: the method objects themselves, their
    internals, formatting, mutation of properties, dict's own attributes on yaml data."""
    before = repr(_method_table()["lst"]), repr(_method_table()["d"])
    with pytest.raises(xacro_eval.RefusedError, match=refusal):
        xacro_eval.evaluate(expression, _method_table(), xacro_eval.offered_functions())
    assert (repr(_method_table()["lst"]), repr(_method_table()["d"])) == before


@pytest.mark.parametrize(
    "expression",
    [
        "('x' * 9000000).replace('x', 'xy')",  # 18 M characters
        "('ab' * 4000000).replace('', '--')",  # an empty pattern matches between all characters
        "('x' * 9000000).join(['', '', ''])",
        "('x' * 4000000).join('abcd')",  # the separator three times: 12 M characters
    ],
)
def test_replace_and_join_are_bounded_before_they_build(expression: str) -> None:
    """A short expression whose result would be past MAX_VALUE_SIZE: refused from the lengths,
    before the text is built (fast, no memory spike)."""
    start = time.perf_counter()
    with pytest.raises(xacro_eval.TooLargeError):
        xacro_eval.evaluate(expression, _method_table(), xacro_eval.offered_functions())
    assert time.perf_counter() - start < 1.0


def test_a_hostile_method_call_in_a_description_is_refused_and_nothing_runs(tmp_path: Path) -> None:
    """In a file: a method call reaching for the method's owner's class; the default expansion
    refuses it naming the expression (trusted, xacro refuses the dunder too: no code ran)."""
    marker = tmp_path / "marker"
    payload = "${name.split.__self__.__class__}" + "${xacro.arg.__globals__['os'].system('touch " + str(marker) + "')}"
    path = _write(tmp_path / "robot" / "arm.urdf.xacro", '<xacro:property name="name" value="a"/>' + _greedy(payload))
    with pytest.raises(UnsafeDescriptionError, match="dunder attribute"):
        _expand(path, trusted=False)
    assert not marker.exists()
