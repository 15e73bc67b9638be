"""Robot descriptions as untrusted input (issue 20): reads stay inside the allowed tree, API
arguments are checked at the edge, description files that would crash or hang are refused, silent
wrong values and misleading messages are replaced by a line that names the cause."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

import deltatol
from deltatol.cli import main
from deltatol.description import packages
from deltatol.description.models import describe, expand
from deltatol.description.urdf_checks import MAX_JOINTS, MAX_MOVABLE_JOINTS
from deltatol.errors import (
    DeltatolError,
    DeltatolWarning,
    ExpansionLimitError,
    InvalidParameterError,
    ModelError,
    PackageNotFoundError,
    PackageReferenceError,
    TooLargeError,
    UnknownRobotError,
    UnsafeDescriptionError,
)
from deltatol.io.user_files import InputFileError

#: the content of a file outside every allowed tree: it must never reach output or errors
CANARY = "CANARY_b7e1c94d"

TWO_LINK = (
    '<robot name="two_link"><link name="base_link"/><link name="l1"/><link name="tool0"/>'
    '<joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/><axis xyz="0 0 1"/>'
    '<limit lower="-3" upper="3" effort="0" velocity="1"/></joint>'
    '<joint name="j2" type="revolute"><parent link="l1"/><child link="tool0"/><origin xyz="0.5 0 0"/>'
    '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint></robot>'
)


def _xacro_reading(spec: str) -> str:
    """A two-link xacro whose first origin is a value ``load_yaml(spec)`` gives."""
    return (
        '<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro">'
        f'<xacro:property name="d" value="${{xacro.load_yaml(\'{spec}\')}}"/>'
        '<link name="base_link"/><link name="tool0"/>'
        '<joint name="j1" type="revolute"><parent link="base_link"/><child link="tool0"/>'
        f'<origin xyz="${{d[\'{CANARY}\']}} 0 0"/><axis xyz="0 0 1"/>'
        '<limit lower="-3" upper="3" effort="0" velocity="1"/></joint></robot>'
    )


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    """tmp/pkgs/good (a package), tmp/pkgs/bare (a folder without package.xml, holding a copy of
    the canary), tmp/secret/data.yaml (the canary, outside every allowed tree), tmp/desc/."""
    good = tmp_path / "pkgs" / "good"
    (good / "meshes").mkdir(parents=True)
    (good / "package.xml").write_text("<package><name>good</name></package>")
    (good / "meshes" / "part.stl").write_text("solid part\nendsolid part\n")
    secret = tmp_path / "secret"
    secret.mkdir()
    (secret / "data.yaml").write_text(f"{CANARY}: 0.25\n")
    bare = tmp_path / "pkgs" / "bare"
    bare.mkdir()
    (bare / "data.yaml").write_text(f"{CANARY}: 0.25\n")
    (tmp_path / "desc").mkdir()
    return tmp_path


# --- 1. reads outside the allowed tree ------------------------------------------------------

_ESCAPES = [
    "$(find ../secret)/data.yaml",
    "$(find ../../secret)/data.yaml",
    "$(find {root}/secret)/data.yaml",
    "$(find good/../../secret)/data.yaml",
    "$(find ..)/secret/data.yaml",
    "$(find .)/../secret/data.yaml",
    "$(find ~)/data.yaml",
    "$(find bare)/data.yaml",  # a folder without package.xml is no package
    "$(find good)/../../secret/data.yaml",
]


@pytest.mark.parametrize("trusted", [False, True])
@pytest.mark.parametrize("spec", _ESCAPES)
def test_find_reads_nothing_outside_the_packages(
    tree: Path, spec: str, trusted: bool, capsys: pytest.CaptureFixture[str]
) -> None:
    """``$(find NAME)`` takes only a ROS package name, and a package is a folder with a
    package.xml: the canary is never read, whatever the package folders and the trust mode
    (trusted mode reads freely, but a package is still found by its name only)."""
    if trusted and spec.startswith("$(find good)"):
        pytest.skip("a trusted description may read any file by path")
    path = tree / "desc" / "r.urdf.xacro"
    path.write_text(_xacro_reading(spec.format(root=tree)))
    with pytest.raises(DeltatolError) as info:
        deltatol.load(path, package_paths=[tree / "pkgs"], trusted=trusted)
    assert CANARY not in str(info.value)
    assert CANARY not in "".join(capsys.readouterr())


@pytest.mark.parametrize("spec", _ESCAPES[:4])
def test_find_names_the_bad_package_name(tree: Path, spec: str) -> None:
    path = tree / "desc" / "r.urdf.xacro"
    path.write_text(_xacro_reading(spec.format(root=tree)))
    with pytest.raises(PackageReferenceError, match="not a ROS package name") as info:
        deltatol.load(path, package_paths=[tree / "pkgs"])
    assert "$(find " in str(info.value) and str(path) in str(info.value)


def test_find_escapes_are_refused_with_the_environment_package_paths(
    tree: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The normal state of a ROS shell: ROS_PACKAGE_PATH and AMENT_PREFIX_PATH set; on the CLI,
    ``info`` exits 2 with one line and the canary nowhere."""
    (tree / "install" / "share").mkdir(parents=True)
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tree / "pkgs"))
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tree / "install"))
    path = tree / "desc" / "r.urdf.xacro"
    for spec in ("$(find ../secret)/data.yaml", "$(find ../../secret)/data.yaml", f"$(find {tree}/secret)/data.yaml"):
        path.write_text(_xacro_reading(spec))
        assert main(["info", str(path)]) == 2
        out, err = capsys.readouterr()
        assert CANARY not in out + err
        assert err.startswith("deltatol: error: ") and err.count("\n") == 1, err


def test_a_real_package_is_still_found(tree: Path) -> None:
    """The rule keeps the legitimate use: a package by its name, a file inside it."""
    (tree / "pkgs" / "good" / "config.yaml").write_text(f"{CANARY}: 0.25\n")
    path = tree / "desc" / "r.urdf.xacro"
    path.write_text(_xacro_reading("$(find good)/config.yaml"))
    assert deltatol.load(path, package_paths=[tree / "pkgs"]).parameters == {"j1.x": 0.25, **_ZEROS}


_ZEROS = {"j1.y": 0.0, "j1.z": 0.0, "j1.roll": 0.0, "j1.pitch": 0.0, "j1.yaw": 0.0}


@pytest.mark.parametrize("name", ["..", ".", "/", "../secret", "a/b", "", "~", "1pkg", "pkg name", "pkg\x00"])
def test_package_names_are_ros_package_names(tree: Path, name: str) -> None:
    with pytest.raises(PackageReferenceError, match="not a ROS package name"):
        packages.find_package(name, [tree / "pkgs"])


def test_a_folder_without_package_xml_is_not_a_package(tree: Path) -> None:
    with pytest.raises(PackageNotFoundError, match="'bare'"):
        packages.find_package("bare", [tree / "pkgs"])
    assert packages.find_package("good", [tree / "pkgs"]) == tree / "pkgs" / "good"


@pytest.mark.parametrize(
    "uri",
    [
        "package://good/../../secret/data.yaml",
        "package://good/meshes/../../../secret/data.yaml",
        "package://good/%2e%2e/%2e%2e/secret/data.yaml",
        "package://good/link/data.yaml",
        "package://../secret/data.yaml",
        "package:///{root}/secret/data.yaml",
    ],
)
def test_package_uris_stay_inside_their_package(tree: Path, uri: str) -> None:
    """``package://NAME/REL``: NAME a package name, REL inside the package after symlinks."""
    (tree / "pkgs" / "good" / "link").symlink_to(tree / "secret")
    with pytest.raises(PackageReferenceError) as info:
        packages.resolve_uri(uri.format(root=tree), tree / "desc", [tree / "pkgs"])
    assert CANARY not in str(info.value)


def test_package_uris_inside_their_package_resolve(tree: Path) -> None:
    got = packages.resolve_uri("package://good/meshes/part.stl", tree / "desc", [tree / "pkgs"])
    assert got is not None and os.path.samefile(got, tree / "pkgs" / "good" / "meshes" / "part.stl")
    assert packages.resolve_uri("package://good/meshes/none.stl", tree / "desc", [tree / "pkgs"]) is None


@pytest.mark.parametrize("uri", ["file://{root}/secret/data.yaml", "{root}/secret/data.yaml", "../secret/data.yaml"])
def test_mesh_files_stay_inside_the_allowed_trees(tree: Path, uri: str) -> None:
    """A mesh named by path or file:// is read only inside the description's folder (or its
    package), the real packages under the package folders and the bundled robots, as the xacro
    sandbox reads."""
    with pytest.raises(PackageReferenceError, match="outside the description's folder") as info:
        packages.resolve_uri(uri.format(root=tree), tree / "desc", [tree / "pkgs"])
    assert CANARY not in str(info.value)
    # its folder given as a package folder is where packages are looked for: a loose file there is no package's
    with pytest.raises(PackageReferenceError, match="outside the description's folder") as info:
        packages.resolve_uri(uri.format(root=tree), tree / "desc", [tree / "secret"])
    assert CANARY not in str(info.value)
    # the same file once its folder is a ROS package there
    (tree / "secret" / "package.xml").write_text("<package><name>secret</name></package>")
    assert packages.resolve_uri(uri.format(root=tree), tree / "desc", [tree / "secret"]) is not None
    assert packages.resolve_uri(uri.format(root=tree), tree / "desc", [tree]) is not None


def test_mesh_files_inside_the_allowed_trees_resolve(tree: Path) -> None:
    (tree / "desc" / "part.stl").write_text("solid part\nendsolid part\n")
    part = tree / "pkgs" / "good" / "meshes" / "part.stl"
    for uri in ("part.stl", f"file://{tree}/desc/part.stl", f"file://{part}", str(part)):
        assert packages.resolve_uri(uri, tree / "desc", [tree / "pkgs"]) is not None, uri
    # the ROS package holding the description is its tree: a mesh beside its urdf/ folder
    (tree / "pkgs" / "good" / "urdf").mkdir()
    assert packages.resolve_uri("../meshes/part.stl", tree / "pkgs" / "good" / "urdf", []) is not None


# --- 2. API arguments of the wrong type -----------------------------------------------------


@pytest.mark.parametrize(
    ("arguments", "named"),
    [
        ({"package_paths": "/tmp"}, "package_paths"),
        ({"package_paths": b"/tmp"}, "package_paths"),
        ({"package_paths": Path("/tmp")}, "package_paths"),
        ({"package_paths": 3}, "package_paths"),
        ({"package_paths": [b"/tmp"]}, "package_paths"),
        ({"package_paths": [None]}, "package_paths"),
        ({"package_paths": [""]}, "package_paths"),
        ({"trusted": "false"}, "trusted"),
        ({"trusted": 0}, "trusted"),
        ({"trusted": None}, "trusted"),
        ({"tool_frame": 3}, "tool_frame"),
        ({"tool_frame": b"tool0"}, "tool_frame"),
        ({"lock": ["j1"]}, "lock"),
        ({"lock": "j1=0"}, "lock"),
        ({"lock": {1: 0.0}}, "lock"),
        ({"lock": {"j1": True}}, "j1"),
        ({"lock": {"j1": None}}, "j1"),
    ],
)
def test_load_checks_its_argument_types(tmp_path: Path, arguments: dict[str, object], named: str) -> None:
    """A wrong type is refused at the edge with the argument named, not taken literally."""
    path = tmp_path / "two_link.urdf"
    path.write_text(TWO_LINK)
    with pytest.raises(InvalidParameterError, match=f"parameter '{named}'"):
        deltatol.load(path, **arguments)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", [b"delta", 3, None, ["delta"]])
def test_load_checks_the_description_type(name: object) -> None:
    with pytest.raises(UnknownRobotError, match="bundled models are"):
        deltatol.load(name)  # type: ignore[arg-type]


def test_package_paths_as_a_string_never_makes_root_a_package_folder(tree: Path) -> None:
    """The breach of a per-character iteration: '/' would become a package folder."""
    path = tree / "desc" / "r.urdf.xacro"
    path.write_text(_xacro_reading(f"{tree}/secret/data.yaml"))
    for entry in (describe, deltatol.load):
        with pytest.raises(InvalidParameterError, match="package_paths") as info:
            entry(path, package_paths=str(tree / "pkgs"))  # type: ignore[operator]
        assert CANARY not in str(info.value)


def test_trusted_must_be_a_bool_before_any_expansion(tree: Path) -> None:
    """``trusted="false"`` would run xacro's own evaluator: refused by describe and expand."""
    path = tree / "desc" / "r.urdf.xacro"
    path.write_text(_xacro_reading(f"{tree}/secret/data.yaml"))
    with pytest.raises(InvalidParameterError, match="trusted"):
        describe(path, trusted="false")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="trusted"):
        expand(path, trusted="false")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="package_paths"):
        expand(path, package_paths="/")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="package_paths"):
        packages.search_paths("/")  # type: ignore[arg-type]


def test_right_types_still_load(tmp_path: Path) -> None:
    path = tmp_path / "two_link.urdf"
    path.write_text(TWO_LINK)
    robot = deltatol.load(str(path), tool_frame="tool0", lock={"j2": 0.5}, package_paths=(tmp_path,), trusted=False)
    assert robot.actuated == ["j1"]
    assert deltatol.load(path, lock={"j2": "30deg"}, package_paths=[str(tmp_path)]).n_actuated == 1


# --- 3. description files that crash or hang ------------------------------------------------

_XACRO_NS = 'xmlns:xacro="http://www.ros.org/wiki/xacro"'
#: the two-link arm with a non-ASCII robot name (so that a wrong decoding would show)
_ACCENTED = TWO_LINK.replace('name="two_link"', 'name="bras_\u00e9l\u00e9gant"')


def _reference(tmp_path: Path) -> deltatol.Robot:
    """The same model written in UTF-8: the independent reference for the other encodings."""
    path = tmp_path / "reference.urdf"
    path.write_text(_ACCENTED, encoding="utf-8")
    return deltatol.load(path)


@pytest.mark.parametrize(
    ("encoding", "declared"),
    [
        ("utf-16", "UTF-16"),  # with a byte-order mark
        ("utf-16-le", "UTF-16"),  # without one: found from '<?' as XML parsers do
        ("utf-16-be", "UTF-16"),
        ("utf-8-sig", "UTF-8"),
        ("latin-1", "ISO-8859-1"),
        ("cp1252", "windows-1252"),
        ("utf-32", "UTF-32"),
    ],
)
@pytest.mark.parametrize("suffix", [".urdf", ".urdf.xacro"])
def test_declared_encodings_load(tmp_path: Path, encoding: str, declared: str, suffix: str) -> None:
    """A description in another encoding, as its XML declaration or byte-order mark says, gives
    the same model as its UTF-8 copy."""
    text = _ACCENTED if suffix == ".urdf" else _ACCENTED.replace("<robot ", f"<robot {_XACRO_NS} ")
    path = tmp_path / f"arm{suffix}"
    path.write_bytes(f'<?xml version="1.0" encoding="{declared}"?>\n{text}'.encode(encoding))
    robot = deltatol.load(path)
    reference = _reference(tmp_path)
    assert robot.parameters == reference.parameters
    q = [[0.3, -0.7]]
    assert robot.fk(q).tolist() == reference.fk(q).tolist()


def test_an_include_in_another_encoding_loads(tmp_path: Path) -> None:
    part = f'<?xml version="1.0" encoding="UTF-16"?><robot {_XACRO_NS}><xacro:property name="r" value="0.5"/></robot>'
    (tmp_path / "part.xacro").write_bytes(part.encode("utf-16"))
    path = tmp_path / "arm.urdf.xacro"
    body = TWO_LINK.replace("<robot ", f"<robot {_XACRO_NS} ").replace('xyz="0.5 0 0"', 'xyz="${r} 0 0"')
    body = body.replace("<link ", '<xacro:include filename="part.xacro"/><!-- d\u00e9mo --><link ', 1)
    path.write_bytes(('<?xml version="1.0" encoding="ISO-8859-1"?>' + body).encode("latin-1"))
    assert deltatol.load(path).parameters["j2.x"] == 0.5


@pytest.mark.parametrize(
    ("data", "named"),
    [
        (f'<?xml version="1.0" encoding="klingon"?>{TWO_LINK}'.encode(), "'klingon'"),
        (f'<?xml version="1.0" encoding="rot13"?>{TWO_LINK}'.encode(), "'rot13'"),
        (f'<?xml version="1.0" encoding="UTF-16"?>{TWO_LINK}'.encode(), "'UTF-16'"),  # a false declaration
        (_ACCENTED.encode("latin-1"), "utf-8"),  # undeclared, not UTF-8
        (f'<?xml version="1.0" encoding="ascii"?>{_ACCENTED}'.encode(), "ascii"),
    ],
)
@pytest.mark.parametrize("suffix", [".urdf", ".urdf.xacro"])
def test_undecodable_descriptions_are_refused_clearly(
    tmp_path: Path, data: bytes, named: str, suffix: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / f"arm{suffix}"
    path.write_bytes(data)
    with pytest.raises(ModelError, match=named) as info:
        deltatol.load(path)
    assert str(path) in str(info.value)
    assert main(["info", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("deltatol: error: ") and err.count("\n") == 1 and named in err, err


def test_an_oversized_description_is_refused_by_size_before_any_parse(tmp_path: Path) -> None:
    """A 200 MB (sparse) xacro and a 200 MB include: refused from their size, not parsed."""
    big = tmp_path / "big.urdf.xacro"
    with big.open("wb") as f:
        f.truncate(200 * 2**20)
    with pytest.raises(InputFileError, match=r"200\.0 MiB, more than the 8\.0 MiB"):
        deltatol.load(big)
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(f'<robot {_XACRO_NS} name="a"><xacro:include filename="big.urdf.xacro"/></robot>')
    with pytest.raises(InputFileError, match=r"200\.0 MiB"):
        deltatol.load(path)


_NO_HANG = """
import os, sys
from pathlib import Path
import deltatol
folder = Path(sys.argv[1])
os.mkfifo(folder / "fifo.urdf")
os.mkfifo(folder / "fifo.xacro")
os.mkfifo(folder / "fifo.yaml")
ns = 'xmlns:xacro="http://www.ros.org/wiki/xacro"'
(folder / "inc.urdf.xacro").write_text(f'<robot {ns} name="a"><xacro:include filename="fifo.xacro"/></robot>')
(folder / "yaml.urdf.xacro").write_text(sys.argv[2])
(folder / "dev.urdf").symlink_to("/dev/zero")
for name, trusted in [(n, False) for n in ("fifo.urdf", "inc.urdf.xacro", "yaml.urdf.xacro", "dev.urdf")] + [
    ("inc.urdf.xacro", True),
    ("yaml.urdf.xacro", True),
]:
    try:
        deltatol.load(folder / name, trusted=trusted)
    except deltatol.DeltatolError as exc:
        print(type(exc).__name__, exc)
"""


@pytest.mark.slow
def test_fifos_and_devices_are_refused_without_blocking(tmp_path: Path) -> None:
    """A FIFO as the description, as an include and as a YAML file (trusted mode too), a device:
    refused, never read (a read would block until a writer comes)."""
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-P", "-c", _NO_HANG, str(tmp_path), _xacro_reading("fifo.yaml")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == 6, done.stdout
    assert all(line.startswith("InputFileError") for line in lines), done.stdout
    assert sum("FIFO" in line for line in lines) == 5 and "a device" in lines[3], done.stdout


def _chain(n: int, kind: str = "revolute") -> str:
    links = "".join(f'<link name="l{i}"/>' for i in range(n + 1))
    joints = "".join(
        f'<joint name="j{i}" type="{kind}"><parent link="l{i}"/><child link="l{i + 1}"/>'
        '<origin xyz="0.01 0 0.01"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>'
        for i in range(n)
    )
    return f'<robot name="chain">{links}{joints}</robot>'


@pytest.mark.parametrize("n", [MAX_MOVABLE_JOINTS + 1, 1000, 3000])
def test_long_chains_are_refused_up_front(tmp_path: Path, n: int) -> None:
    """Pinocchio's Data grows as nv^3 (1,000 joints took 22 GB): refused before it is built."""
    import time

    path = tmp_path / "chain.urdf"
    path.write_text(_chain(n))
    start = time.monotonic()
    with pytest.raises(TooLargeError, match=f"{n:,} movable joints, more than the {MAX_MOVABLE_JOINTS}") as info:
        deltatol.load(path)
    assert time.monotonic() - start < 20.0
    assert info.value.estimate == n and info.value.limit == MAX_MOVABLE_JOINTS


@pytest.mark.slow
def test_too_many_joints_of_any_type_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "chain.urdf"
    path.write_text(_chain(MAX_JOINTS + 1, "fixed"))
    with pytest.raises(TooLargeError, match=f"{MAX_JOINTS + 1:,} joints"):
        deltatol.load(path)


def test_a_chain_at_the_limit_loads(tmp_path: Path) -> None:
    path = tmp_path / "chain.urdf"
    path.write_text(_chain(MAX_MOVABLE_JOINTS))
    assert deltatol.load(path).n_actuated == MAX_MOVABLE_JOINTS


# --- 4. silent wrong values from a description ----------------------------------------------


@pytest.mark.parametrize(
    ("axis", "way"),
    [
        ("1e-320 0 0", "underflows"),  # a subnormal: its square is 0, the direction NaN
        ("1e-160 1e-160 0", "underflows"),  # a subnormal squared length: a rounded direction
        ("1e308 1e308 0", "overflows"),  # squares overflow: the normalised axis would be 0
        ("0 1e200 0", "overflows"),
    ],
)
@pytest.mark.parametrize("kind", ["revolute", "prismatic", "continuous"])
def test_axes_that_cannot_be_normalised_are_refused(tmp_path: Path, axis: str, way: str, kind: str) -> None:
    text = TWO_LINK.replace('<axis xyz="0 0 1"/>', f'<axis xyz="{axis}"/>', 1)
    path = tmp_path / "arm.urdf"
    path.write_text(text.replace('type="revolute"', f'type="{kind}"', 1))
    with pytest.raises(ModelError, match=f"joint 'j1': <axis xyz='{axis}'> cannot be normalised.*{way}"):
        deltatol.load(path)


@pytest.mark.parametrize("axis", ["1e-150 0 0", "1e150 0 0", "0 0 2.5", "1e-3 1e-3 0"])
def test_axes_that_normalise_exactly_still_load(tmp_path: Path, axis: str) -> None:
    """The rule refuses only what cannot be normalised: the tool points are those of the same arm
    with the unit axis written out."""
    unit = [float(v) for v in axis.split()]
    norm = sum(v * v for v in unit) ** 0.5
    path = tmp_path / "arm.urdf"
    path.write_text(TWO_LINK.replace('<axis xyz="0 0 1"/>', f'<axis xyz="{axis}"/>'))
    robot = deltatol.load(path)
    reference = tmp_path / "unit.urdf"
    reference.write_text(
        TWO_LINK.replace('<axis xyz="0 0 1"/>', f'<axis xyz="{" ".join(repr(v / norm) for v in unit)}"/>')
    )
    q = [[0.4, -1.1]]
    assert robot.fk(q) == pytest.approx(deltatol.load(reference).fk(q), abs=1e-12)


@pytest.mark.parametrize(
    ("kind", "lower", "upper", "shown"),
    [
        ("revolute", "-1e300", "1e300", "lower='-1e300'"),
        ("revolute", "0", "1e300", "upper='1e300'"),
        ("revolute", "-3", "2e16", "upper='2e16'"),
        ("prismatic", "-1e300", "0.1", "lower='-1e300'"),
        ("prismatic", "0", "1e17", "upper='1e17'"),
    ],
)
def test_joint_limits_beyond_any_range_are_refused(
    tmp_path: Path, kind: str, lower: str, upper: str, shown: str
) -> None:
    text = TWO_LINK.replace('lower="-3" upper="3"', f'lower="{lower}" upper="{upper}"', 1)
    path = tmp_path / "arm.urdf"
    path.write_text(text.replace('type="revolute"', f'type="{kind}"', 1))
    with pytest.raises(ModelError, match=f"joint 'j1': <limit {shown}> is beyond.*MAX_LIMIT"):
        deltatol.load(path)


def test_the_exporters_unbounded_placeholder_still_loads(tmp_path: Path) -> None:
    """+-1e16, what Gazebo exports write for an unbounded joint (example-robot-data's iris)."""
    path = tmp_path / "arm.urdf"
    path.write_text(TWO_LINK.replace('lower="-3" upper="3"', 'lower="-1e16" upper="1e16"', 1))
    assert deltatol.load(path).lower[0] == -1e16


_GAZEBO_LOOP = (
    '<gazebo><joint name="loop_a" type="revolute"><parent>tool0</parent><child>base_link</child>'
    "<axis><xyz>0 0 1</xyz></axis></joint></gazebo>"
    '<gazebo reference="l1"><plugin name="m"><joint>j1</joint></plugin></gazebo>'
    '<gazebo><physics><joint name="loop_b" type="ball"><parent>l1</parent><child>tool0</child></joint>'
    "</physics></gazebo>"
)


def test_loop_joints_in_gazebo_blocks_are_named_as_ignored(tmp_path: Path) -> None:
    """The model is still the open chain, but the user is told which joints were left out (a
    plugin's joint reference is not a joint and is not named)."""
    path = tmp_path / "arm.urdf"
    path.write_text(TWO_LINK.replace("</robot>", _GAZEBO_LOOP + "</robot>"))
    with pytest.warns(DeltatolWarning, match=r"'loop_a', 'loop_b' inside <gazebo> blocks are ignored") as record:
        robot = deltatol.load(path)
    assert not robot.is_closed_loop and robot.actuated == ["j1", "j2"]
    assert not any("'j1'" in str(w.message) for w in record)


def test_no_gazebo_warning_without_gazebo_joints(tmp_path: Path) -> None:
    import warnings

    path = tmp_path / "arm.urdf"
    path.write_text(TWO_LINK.replace("</robot>", '<gazebo reference="l1"><material>Red</material></gazebo></robot>'))
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeltatolWarning)
        deltatol.load(path)


# --- 5. deltatol's own line names the cause -------------------------------------------------

_LIMIT = '<limit lower="-3" upper="3" effort="0" velocity="1"/>'


def _with_mimic(attributes: str) -> str:
    """The two-link arm with j2 a mimic joint with ``attributes``."""
    return TWO_LINK.replace(f"{_LIMIT}</joint></robot>", f"{_LIMIT}<mimic {attributes}/></joint></robot>")


def _three_link(mimic_2: str, mimic_3: str) -> str:
    def joint(name: str, parent: str, child: str, mimic: str) -> str:
        return (
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>{_LIMIT}{mimic}</joint>'
        )

    return (
        '<robot name="m"><link name="b"/><link name="l1"/><link name="l2"/><link name="tool0"/>'
        + joint("j1", "b", "l1", "")
        + joint("j2", "l1", "l2", mimic_2)
        + joint("j3", "l2", "tool0", mimic_3)
        + "</robot>"
    )


_MISLEADING = {
    "a second root link": (
        TWO_LINK.replace("</robot>", '<link name="stray"/></robot>'),
        r"2 links are no joint's child \('base_link', 'stray'\); a URDF is one tree with one root link",
    ),
    "entity in an origin": (
        '<!DOCTYPE robot [<!ENTITY len "0.5">]>' + TWO_LINK.replace('xyz="0.5 0 0"', 'xyz="&len; 0 0"'),
        r"declares XML entities 'len'; deltatol does not expand entities",
    ),
    "entity bomb": (
        '<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">'
        '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">]>' + TWO_LINK.replace('name="two_link"', 'name="&c;"'),
        r"entities 'a', 'b', 'c'",
    ),
    "parameter entity": (
        '<!DOCTYPE robot [<!ENTITY % p "x">]>' + TWO_LINK,
        r"entities 'p'",
    ),
    "external DTD": (
        '<!DOCTYPE robot SYSTEM "file:///etc/robot.dtd">' + TWO_LINK.replace('xyz="0.5 0 0"', 'xyz="&len; 0 0"'),
        r"external DTD 'file:///etc/robot.dtd', which deltatol does not read",
    ),
    "undeclared entity": (TWO_LINK.replace('xyz="0.5 0 0"', 'xyz="&len; 0 0"'), r"not valid XML \(undefined entity"),
    "mimics itself": (_with_mimic('joint="j2"'), r"joint 'j2' <mimic joint='j2'> mimics itself"),
    "mimics a missing joint": (
        _with_mimic('joint="ghost"'),
        r"joint 'j2' <mimic joint='ghost'> names a joint the model does not have",
    ),
    "mimic without a joint": (_with_mimic(""), r"joint 'j2': <mimic> names no joint"),
    "mimic of a fixed joint": (
        _with_mimic('joint="j1"').replace('type="revolute"', 'type="fixed"', 1),
        r"joint 'j2' <mimic joint='j1'> names a fixed joint, which does not move",
    ),
    "mimic of a mimic": (
        _three_link('<mimic joint="j1"/>', '<mimic joint="j2"/>'),
        r"joint 'j3' <mimic joint='j2'> names a mimic joint \(of 'j1'\)",
    ),
    "mimic cycle": (
        _three_link('<mimic joint="j3"/>', '<mimic joint="j2"/>'),
        r"joint 'j2' <mimic joint='j3'> names a mimic joint \(of 'j2'\)",
    ),
    "NaN mimic multiplier": (_with_mimic('joint="j1" multiplier="nan"'), r"<mimic multiplier='nan'> is not a finite"),
    "infinite mimic offset": (_with_mimic('joint="j1" offset="-inf"'), r"<mimic offset='-inf'> is not a finite"),
    "text mimic multiplier": (_with_mimic('joint="j1" multiplier="two"'), r"<mimic multiplier='two'> is not a number"),
    "deep nesting": (
        TWO_LINK.replace("</robot>", "<a>" * 5000 + "</a>" * 5000 + "</robot>"),
        r"<a> is nested more than 100 elements deep",
    ),
    "missing joint type": (TWO_LINK.replace(' type="revolute"', "", 1), r"joint 'j1' has no type attribute; valid"),
    "unknown joint type": (
        TWO_LINK.replace(' type="revolute"', ' type="revolve"', 1),
        r"joint 'j1' has type 'revolve'; valid joint types: revolute, continuous, prismatic, fixed",
    ),
}


@pytest.mark.parametrize("case", list(_MISLEADING))
@pytest.mark.parametrize("suffix", [".urdf", ".urdf.xacro"])
def test_messages_name_the_cause(tmp_path: Path, case: str, suffix: str, capfd: pytest.CaptureFixture[str]) -> None:
    """One ``deltatol: error:`` line naming the cause (the joint, the attribute, the entity), on
    the CLI and in the API's error, for a URDF and the same text as a xacro."""
    text, expected = _MISLEADING[case]
    if suffix != ".urdf":
        text = text.replace("<robot ", f"<robot {_XACRO_NS} ", 1)
    path = tmp_path / f"arm{suffix}"
    path.write_text(text)
    with pytest.raises(ModelError, match=expected) as info:
        deltatol.load(path)
    assert "does not contain a valid URDF" not in str(info.value)
    assert main(["info", str(path)]) == 2
    err = capfd.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("deltatol: error: ")]
    assert len(lines) == 1 and re.search(expected, lines[0]), err


def test_a_mimic_off_the_tool_chain_does_not_matter(tmp_path: Path) -> None:
    """A mimic joint naming a missing leader, away from the tool (as in example-robot-data's
    alex_psyonic_hands), leaves the model usable: it is a plain joint the study holds."""
    text = _three_link("", "").replace("</robot>", '<link name="f"/>')
    text += '<joint name="finger" type="revolute"><parent link="l1"/><child link="f"/><axis xyz="0 0 1"/>'
    text += f'{_LIMIT}<mimic joint="ghost"/></joint></robot>'
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    assert deltatol.load(path, tool_frame="tool0").actuated == ["j1", "j2", "j3"]


def test_an_entity_in_an_include_is_named_with_the_include(tmp_path: Path) -> None:
    part = tmp_path / "part.xacro"
    part.write_text(
        f'<!DOCTYPE robot [<!ENTITY r "0.5">]><robot {_XACRO_NS}><xacro:property name="r" value="&r;"/></robot>'
    )
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(
        TWO_LINK.replace("<robot ", f"<robot {_XACRO_NS} ").replace(
            "<link ", '<xacro:include filename="part.xacro"/><link ', 1
        )
    )
    with pytest.raises(ModelError, match=f"{part}: line 1: the DOCTYPE declares XML entities 'r'"):
        deltatol.load(path)


def test_nesting_made_by_a_recursive_macro_is_refused(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    """Nesting made by the expansion (a macro calling itself inside an element) is bounded before
    Python's RecursionError ("maximum recursion depth exceeded" named no cause), in both modes."""
    macro = (
        '<xacro:macro name="nest" params="n"><a><xacro:if value="${n > 0}"><xacro:nest n="${n - 1}"/>'
        "</xacro:if></a></xacro:macro>"
    )
    body = TWO_LINK.replace("<robot ", f"<robot {_XACRO_NS} ").replace(
        "</robot>", f'{macro}<xacro:nest n="400"/></robot>'
    )
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(body)
    for trusted in (False, True):
        with pytest.raises(ExpansionLimitError, match=r"nesting of elements, blocks and macro calls.*MAX_NESTING"):
            deltatol.load(path, trusted=trusted)
    assert main(["info", str(path)]) == 2
    assert "MAX_NESTING" in capfd.readouterr().err


def test_nesting_within_the_bounds_expands(tmp_path: Path) -> None:
    macro = (
        '<xacro:macro name="nest" params="n"><a><xacro:if value="${n > 0}"><xacro:nest n="${n - 1}"/>'
        "</xacro:if></a></xacro:macro>"
    )
    body = TWO_LINK.replace("<robot ", f"<robot {_XACRO_NS} ").replace(
        "</robot>", f'{macro}<xacro:nest n="30"/></robot>'
    )
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(body)
    text = expand(path)
    assert text.count("<a>") + text.count("<a/>") == 31


def test_a_plain_doctype_and_the_predefined_entities_still_load(tmp_path: Path) -> None:
    path = tmp_path / "arm.urdf"
    path.write_text("<!DOCTYPE robot>" + TWO_LINK.replace('name="two_link"', 'name="a&amp;b &#233;"'))
    assert deltatol.load(path).parameters["j2.x"] == 0.5


@pytest.mark.parametrize("where", ["package-path", "ROS_PACKAGE_PATH", "ROS_PACKAGE_PATH=/", "AMENT_PREFIX_PATH"])
def test_a_package_folder_is_no_read_root(tmp_path: Path, where: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """A folder packages are looked for in lets a xacro read the real packages under it (folders
    with a package.xml), never its loose files, whichever way it is given."""
    secret = tmp_path / "secret"
    (secret / "share").mkdir(parents=True)
    for folder in (secret, secret / "share"):
        (folder / "canary.xacro").write_text(f'<robot {_XACRO_NS}><link name="{CANARY}"/></robot>')
    target = secret / ("share" if where == "AMENT_PREFIX_PATH" else "") / "canary.xacro"
    desc = tmp_path / "desc" / "arm.urdf.xacro"
    desc.parent.mkdir()
    desc.write_text(
        TWO_LINK.replace("<robot ", f"<robot {_XACRO_NS} ", 1).replace(
            "</robot>", f'<xacro:include filename="{target}"/></robot>'
        )
    )
    paths: list[Path] = []
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    if where == "package-path":
        paths = [secret]
    elif where == "ROS_PACKAGE_PATH":
        monkeypatch.setenv("ROS_PACKAGE_PATH", str(secret))
    elif where == "ROS_PACKAGE_PATH=/":
        monkeypatch.setenv("ROS_PACKAGE_PATH", "/")
    else:
        monkeypatch.setenv("AMENT_PREFIX_PATH", str(secret))
    with pytest.raises(UnsafeDescriptionError, match="outside the description's folder") as info:
        deltatol.load(desc, package_paths=paths)
    assert CANARY not in str(info.value)
    (target.parent / "package.xml").write_text("<package><name>secret</name></package>")
    # a real package now: its file is read (and the two-link model stays loadable)
    with pytest.raises(DeltatolError) as info:
        deltatol.load(desc, package_paths=paths)
    assert "outside the description's folder" not in str(info.value)


@pytest.mark.parametrize("device", ["/dev/null", "/dev/zero"])
def test_a_description_that_is_a_link_to_a_device_names_the_link(tmp_path: Path, device: str) -> None:
    """``arm.urdf -> /dev/null``: refused at once, naming the file the user gave as well as the device."""
    link = tmp_path / "arm.urdf"
    link.symlink_to(device)
    with pytest.raises(InputFileError, match=r"arm\.urdf \(a link to /dev/(null|zero)\).*it is a device"):
        deltatol.load(link)
