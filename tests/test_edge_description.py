"""Robot descriptions as untrusted input (issue 20): reads stay inside the allowed tree, API
arguments are checked at the edge, description files that would crash or hang are refused, silent
wrong values and misleading messages are replaced by a line that names the cause."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import deltatol
from deltatol import packages
from deltatol.cli import main
from deltatol.description import describe, expand
from deltatol.errors import (
    DeltatolError,
    InvalidParameterError,
    PackageNotFoundError,
    PackageReferenceError,
    UnknownRobotError,
)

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
