"""What every ``report.html`` shares: the style, tables, figures inlined as data URIs, poses named
by their joint values, and the robot's settings at the top of the page (its description, geometry
with the ``--set`` values marked, xacro arguments, base, locked joints, packages, tool frame), so
that a user's robot is told from a bundled one at a glance."""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence

import numpy as np

from deltatol.description.bundled import robots_dir
from deltatol.io.output import GENERATOR_META
from deltatol.kinematics.robot import Robot

UM = 1e6
MM = 1e3

STYLE = (
    "body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em;color:#222}"
    "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;padding:3px 8px;font-size:13px}"
    "td.n{text-align:right;font-variant-numeric:tabular-nums}th{background:#f3f4f6}"
    "dl.head{display:grid;grid-template-columns:max-content auto;gap:4px 16px;font-size:15px}"
    "dl.head dt{font-weight:bold}dl.head dd{margin:0}figure{margin:1em 0}figcaption{font-size:13px;color:#555}"
    ".bad{color:#b91c1c}.ok{color:#15803d}p.note{font-size:13px;color:#444}"
    "div.pair{display:flex;flex-wrap:wrap;gap:1em;align-items:flex-start}div.pair>div{flex:1 1 460px;min-width:0}"
    "tr.changed td{background:#fef3c7;font-weight:bold}span.changed{background:#fde68a;padding:0 4px}"
    "div.robot{border:2px solid #94a3b8;border-radius:6px;padding:0.5em 1em;margin:0.5em 0 1em 0;background:#f8fafc}"
    "div.robot.own{border-color:#d97706;background:#fffbeb}div.robot h2{margin:0.2em 0}"
)

#: geometry rows shown before the rest are folded away (every changed one is always shown)
GEOMETRY_SHOWN = 12


def e(value: object) -> str:
    """``value`` as HTML text."""
    return html.escape(str(value))


def table(
    header: Sequence[str],
    rows: Sequence[Sequence[object]],
    numeric: Sequence[bool],
    marked: Sequence[bool] | None = None,
) -> str:
    """An HTML table; ``numeric`` columns right-aligned, ``marked`` rows highlighted (class ``changed``)."""
    head = "".join(f"<th>{e(h)}</th>" for h in header)
    marks = marked if marked is not None else [False] * len(rows)
    body = "".join(
        ("<tr class='changed'>" if m else "<tr>")
        + "".join(f"<td class='n'>{e(v)}</td>" if n else f"<td>{e(v)}</td>" for v, n in zip(r, numeric, strict=True))
        + "</tr>"
        for r, m in zip(rows, marks, strict=True)
    )
    return f"<table><tr>{head}</tr>{body}</table>"


def figure(name: str, png: bytes, caption: str) -> str:
    """One PNG inlined as a data URI, with its caption and the file it was written to."""
    uri = "data:image/png;base64," + base64.b64encode(png).decode("ascii")
    return (
        f"<figure><img src='{uri}' alt='{e(caption)}' data-file='{e(name)}' style='max-width:100%'>"
        f"<figcaption>{e(caption)} ({e(name)} in this folder)</figcaption></figure>"
    )


def pair(left: str, right: str) -> str:
    """A table (or text) with its figure beside it; the figure goes below on a narrow page."""
    if not right:
        return left
    return f"<div class='pair'><div>{left}</div><div>{right}</div></div>"


def page(title: str, body: Sequence[str]) -> str:
    """The whole document: ``title`` and the ``body`` parts, self-contained."""
    return (
        f"<!doctype html><html><head><meta charset='utf-8'>{GENERATOR_META}<title>{e(title)}</title>"
        f"<style>{STYLE}</style></head><body>{''.join(body)}</body></html>\n"
    )


def joint_value(value: float, prismatic: bool) -> str:
    """A joint value [rad or m] in deg or mm."""
    return f"{value * MM:.1f} mm" if prismatic else f"{np.degrees(value):.1f} deg"


def pose_name(robot: Robot, q: np.ndarray) -> str:
    """A pose named by its joint values [rad or m]: ``motor_1 = 40.0 deg, motor_2 = ...``."""
    return ", ".join(
        f"{n} = {joint_value(float(v), bool(p))}"
        for n, v, p in zip(robot.actuated, q, robot.solver.prismatic, strict=True)
    )


def _value(value: float, kind: str) -> str:
    """A parameter's value [m or rad] in mm or deg."""
    return f"{np.degrees(value):.6g} deg" if kind == "angle" else f"{value * MM:.6g} mm"


def is_bundled(robot: Robot) -> bool:
    """True for a description shipped with deltatol."""
    try:
        robot.description.path.resolve().relative_to(robots_dir().resolve())
    except ValueError:
        return False
    return True


def geometry_rows(robot: Robot) -> tuple[list[list[object]], list[bool]]:
    """The parameters' values (mm or deg), the description's defaults, and which were changed
    (by ``--set`` or by following a parameter that was)."""
    description = robot.description
    defaults = description.values({})
    rows: list[list[object]] = []
    changed: list[bool] = []
    for name, value in robot.parameters.items():
        kind = description.kind(name)
        moved = abs(value - defaults[name]) > 1e-15
        how = ""
        if name in robot.overrides:
            how = "--set"
        elif moved:
            how = f"follows {next((k for k in description.leaders(name) if k in robot.overrides), '')}"
        rows.append(
            [name, kind, _value(value, kind), _value(defaults[name], kind), f"changed ({how})" if moved else ""]
        )
        changed.append(moved)
    return rows, changed


def robot_block(robot: Robot) -> str:
    """The robot at the top of a page: which description, how it was chosen, its geometry with
    every changed value marked; framed in amber for a user's robot or a changed geometry."""
    description = robot.description
    bundled = is_bundled(robot)
    rows, changed = geometry_rows(robot)
    n_changed = sum(changed)
    origin = "bundled with deltatol" if bundled else "your description"
    geometry = f"{n_changed} value{'s' if n_changed != 1 else ''} changed"
    if not n_changed:
        geometry = "nominal geometry, as the description gives it"
    settings = [
        ["description", f"{description.path} ({origin})"],
        ["xacro arguments", ", ".join(f"{k}:={v}" for k, v in description.xacro_args) or "none"],
        ["base link", description.base or "the description's root"],
        ["locked joints", ", ".join(f"{k} = {v}" for k, v in robot.lock.items()) or "none"],
        ["package folders", ", ".join(map(str, description.package_paths)) or "none given"],
        ["tool frame", robot.tool_name],
        [
            "actuated joints",
            ", ".join(
                f"{n} ({'prismatic' if p else 'revolute'})"
                for n, p in zip(robot.actuated, robot.solver.prismatic, strict=True)
            ),
        ],
    ]
    if robot.overrides:
        settings.insert(
            1,
            [
                "--set",
                ", ".join(f"{k}={_value(v, description.kind(k))}" for k, v in robot.overrides.items()),
            ],
        )
    css = "robot own" if (not bundled or n_changed or description.xacro_args) else "robot"
    parts = [
        f"<div class='{css}'><h2>Robot: {e(robot.name)} ({e(origin)}; {e(geometry)})</h2>",
        table(["setting", "value"], settings, [False, False], [s[0] == "--set" for s in settings]),
    ]
    header = ["parameter", "kind", "value", "description's default", "changed"]
    numeric = [False, False, True, True, False]
    order = sorted(range(len(rows)), key=lambda i: not changed[i]) if len(rows) > GEOMETRY_SHOWN else range(len(rows))
    shown = [i for i in order][: max(GEOMETRY_SHOWN, n_changed)]
    rest = [i for i in order if i not in set(shown)]
    parts.append(f"<h3>Geometry ({len(rows)} parameters)</h3>")
    parts.append(table(header, [rows[i] for i in shown], numeric, [changed[i] for i in shown]))
    if rest:
        parts.append(
            f"<details><summary>{len(rest)} more parameters, at their defaults</summary>"
            + table(header, [rows[i] for i in rest], numeric)
            + "</details>"
        )
    parts.append("</div>")
    return "".join(parts)


def workspace_kind(q: np.ndarray, failed: int = 0) -> str:
    """What poses ``q`` (N, n) look like: a grid of joint values (``failed`` more given, not
    solved), or poses sampled or given."""
    counts = [len(np.unique(np.round(q[:, j], 9))) for j in range(q.shape[1])]
    if len(q) > 1 and all(c > 1 for c in counts) and int(np.prod(counts)) <= 2 * len(q) + failed:
        return f"a grid of joint values ({' x '.join(map(str, counts))}, the reachable ones)"
    return "poses sampled or given (not a grid)"


def joint_ranges(robot: Robot, q: np.ndarray) -> str:
    """The table of each actuated joint's lowest and highest value over poses ``q`` [rad or m]."""
    rows: list[list[object]] = []
    for j, (name, prismatic) in enumerate(zip(robot.actuated, robot.solver.prismatic, strict=True)):
        v = q[:, j] * (MM if prismatic else np.degrees(1.0))
        unit = "mm" if prismatic else "deg"
        rows.append([name, f"{v.min():.2f} {unit}", f"{v.max():.2f} {unit}", len(np.unique(np.round(v, 9)))])
    return table(["joint", "lowest", "highest", "distinct values"], rows, [False, True, True, True])


def settings_table(rows: Mapping[str, str]) -> str:
    """A two-column table of a command's settings."""
    return table(["setting", "value"], [[k, v] for k, v in rows.items()], [False, False])
