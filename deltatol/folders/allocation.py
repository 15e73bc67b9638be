"""Tolerance allocation at the edge: free parameters from CLI items or a TOML file, and the
result written to a folder (all or nothing).

Free parameters: ``PATTERN=TIGHTEST:LOOSEST`` items (``upper_arm_?=5um:100um``; a pattern as
in ``deltatol.tolerance.spec``, the values with units of the parameter's kind; a bare number is SI in
the Python API, refused from the command line: ``parse_free(..., typed=True)``), or a TOML file,
which a person writes (every value with its unit, ``units.typed_quantity``; only 0 may be bare)::

    [defaults]                       # optional
    distribution = "uniform"         # uniform | normal (statistical requirements)
    cost = { a = 0, b = 1, k = 1 }   # c(t) = a + b / t^k, t in um (lengths) or urad (angles)
    [free]
    "upper_arm_?" = "5um:100um"
    "lower_arm_?[ab]" = { tightest = "5um", loosest = "100um", b = 2, k = 1.5, distribution = "normal" }

Files: ``allocation.csv`` (per parameter: ``parameter``, ``tolerance_um`` for symmetric bounds
or ``lower_um``/``upper_um`` for asymmetric ones, ``cost``, ``status``, the range, ``unit``:
``um`` for lengths, ``urad`` for angles), ``comparison.csv`` (per rule and parameter:
``tolerance_um``, ``cost``; a ``total`` row per rule with its certified worst case and the
allocation's saving), ``poses.csv`` (per pose: joints, tool point, the certificate), and
``summary.json`` (the requirement, the cost model, the totals, the binding poses and
parameters, the certificate, timings); with figures ``tolerances.png`` and ``workspace.png``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from deltatol.analysis.allocation import STATISTICAL, UNIT_VARIANCE, Allocation, CostModel, Design, FreeParameter
from deltatol.description.models import Description
from deltatol.errors import DeltatolError, InvalidParameterError, ToleranceFileError
from deltatol.folders.analysis import robot_joint_columns
from deltatol.io.output import atomic_dir, save_figure, write_csv, write_json, write_text
from deltatol.tolerance.spec import expand_pattern, parse_quantity, read_toml
from deltatol.tolerance.toml_file import DEFAULT_KEYS, TABLES
from deltatol.units import is_number, typed_quantity

UM = 1e6
MM = 1e3
#: binding poses listed in summary.json
LISTED = 20
#: the cost model's sources, for summary.json and the docs
COST_SOURCE = (
    "reciprocal power c(t) = a + b / t^k (t in um or urad): Sutherland & Roth 1975, ASME J. Eng. Ind. "
    "97(1):283-286; Chase, Greenwood, Loosli & Hauglund 1990, Manufacturing Review 3(1):49-59; "
    "defaults a = 0, b = 1, k = 1 (the reciprocal rule)"
)

_ITEM = "PATTERN=TIGHTEST:LOOSEST, e.g. upper_arm_?=5um:100um"
_COST_KEYS = ("a", "b", "k")
_ENTRY_KEYS = ("range", "tightest", "loosest", "distribution", *_COST_KEYS)
_FILE_EXAMPLE = '[free]\n"upper_arm_?" = "5um:100um"\n"lower_arm_1a" = { tightest = "5um", loosest = "100um", b = 2 }'


def parse_free(
    items: Sequence[str],
    description: Description,
    distribution: str = "uniform",
    cost: CostModel | None = None,
    typed: bool = False,
) -> list[FreeParameter]:
    """Free parameters from ``PATTERN=TIGHTEST:LOOSEST`` items (half-widths [m or rad], or with
    units); ``typed``: a person typed them (``--free``), every value needs its unit."""
    out: list[FreeParameter] = []
    for item in items:
        pattern, sep, rest = item.partition("=")
        if not sep or ":" not in rest or not pattern.strip():
            raise InvalidParameterError("--free", item, f"write {_ITEM}")
        tightest, _, loosest = rest.partition(":")
        where = f"--free {item}" if typed else None
        out += _free(
            pattern.strip(), tightest.strip(), loosest.strip(), description, distribution, cost or CostModel(), where
        )
    return _unique(out, "--free")


def read_free(path: str | Path, description: Description) -> list[FreeParameter]:
    """Free parameters from a TOML file (see the module docstring; read through
    ``user_files.read_text``, its values with units); every unusable entry is a
    ``ToleranceFileError`` naming the file, the entry and the valid choices."""
    file = Path(path)
    doc = read_toml(file, "free-range file")
    for key in doc:
        if key not in TABLES:
            raise ToleranceFileError(
                file, f"[{key}]", f"unknown table; valid ones are {', '.join(f'[{k}]' for k in TABLES)}"
            )
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise ToleranceFileError(file, "[defaults]", 'must be a table, e.g. [defaults] distribution = "uniform"')
    for key in defaults:
        if key not in DEFAULT_KEYS:
            raise ToleranceFileError(
                file, f"[defaults] {key!r}", f"unknown key; valid keys are {', '.join(DEFAULT_KEYS)}"
            )
    try:
        distribution = _distribution(defaults.get("distribution", "uniform"))
        base = _cost(defaults.get("cost", {}), CostModel())
    except DeltatolError as exc:
        raise ToleranceFileError(file, "[defaults]", str(exc), exc) from None
    table = doc.get("free")
    if not isinstance(table, dict) or not table:
        raise ToleranceFileError(file, "[free]", f"a [free] table with at least one entry, e.g.\n{_FILE_EXAMPLE}")
    out: list[FreeParameter] = []
    for key, value in table.items():
        label = f"[free] {json.dumps(key)}"
        try:
            if isinstance(value, str):
                tightest, sep, loosest = value.partition(":")
                if not sep:
                    raise InvalidParameterError(key, value, 'write "TIGHTEST:LOOSEST", e.g. "5um:100um"')
                out += _free(key, tightest.strip(), loosest.strip(), description, distribution, base, "")
                continue
            if not isinstance(value, dict):
                raise InvalidParameterError(
                    key, value, 'write "TIGHTEST:LOOSEST" or a table { tightest = "5um", loosest = "100um", b = 2 }'
                )
            for name in value:
                if name not in _ENTRY_KEYS:
                    raise InvalidParameterError(key, name, f"unknown key; valid keys are {', '.join(_ENTRY_KEYS)}")
            if "range" in value:
                if "tightest" in value or "loosest" in value:
                    raise InvalidParameterError(key, value, "give range or tightest and loosest, not both")
                if not isinstance(value["range"], str):
                    raise InvalidParameterError(key, value["range"], 'write range = "TIGHTEST:LOOSEST" with units')
                tightest, sep, loosest = value["range"].partition(":")
                if not sep:
                    raise InvalidParameterError(key, value["range"], 'write range = "TIGHTEST:LOOSEST"')
                tightest, loosest = tightest.strip(), loosest.strip()
            elif "tightest" in value and "loosest" in value:
                tightest, loosest = value["tightest"], value["loosest"]
            else:
                raise InvalidParameterError(key, value, "give tightest and loosest (or range)")
            cost = _cost({c: value[c] for c in _COST_KEYS if c in value}, base)
            dist = _distribution(value.get("distribution", distribution))
            out += _free(key, tightest, loosest, description, dist, cost, "")
        except DeltatolError as exc:
            raise ToleranceFileError(file, label, str(exc), exc) from None
    return _unique(out, str(file))


def _free(
    pattern: str,
    tightest: str | float,
    loosest: str | float,
    description: Description,
    distribution: str,
    cost: CostModel,
    where: str | None = None,
) -> list[FreeParameter]:
    """The free parameters ``pattern`` names; ``where`` (the option, or "" in a file whose entry the
    error names): a person typed the values, they need units; None: SI numbers allowed (the API)."""
    out = []
    for name in expand_pattern(pattern, description):
        kind = description.kind(name)
        if where is None:
            low = parse_quantity(tightest, kind, name)
            high = parse_quantity(loosest, kind, name)
        else:
            low = typed_quantity(tightest, kind, where or "tightest", name)
            high = typed_quantity(loosest, kind, where or "loosest", name)
        if not (math.isfinite(low) and math.isfinite(high) and 0 < low <= high):
            raise InvalidParameterError(
                name, f"{tightest}:{loosest}", "TIGHTEST:LOOSEST are half-widths with 0 < TIGHTEST <= LOOSEST"
            )
        unit = 1e-6  # um for lengths, urad for angles
        out.append(FreeParameter(name, low, high, CostModel(cost.a, cost.b, cost.k, unit), distribution))
    return out


def _unique(found: list[FreeParameter], where: str) -> list[FreeParameter]:
    seen: set[str] = set()
    for p in found:
        if p.name in seen:
            raise InvalidParameterError(where, p.name, "a parameter is matched by two entries; narrow one pattern")
        seen.add(p.name)
    return found


def _distribution(value: object) -> str:
    if value not in UNIT_VARIANCE:
        raise InvalidParameterError("distribution", value, f"valid ones are {', '.join(UNIT_VARIANCE)}")
    return str(value)


def _cost(value: object, base: CostModel) -> CostModel:
    if not isinstance(value, dict):
        raise InvalidParameterError("cost", value, "a table { a = 0, b = 1, k = 1 }")
    for key, number in value.items():
        if key not in _COST_KEYS:
            raise InvalidParameterError("cost", key, f"unknown key; valid keys are {', '.join(_COST_KEYS)}")
        if not is_number(number):
            raise InvalidParameterError(f"cost {key}", number, "a number")
    merged = {"a": base.a, "b": base.b, "k": base.k, **{k: float(v) for k, v in value.items()}}
    return CostModel(merged["a"], merged["b"], merged["k"], base.unit)


# ----------------------------------------------------------------------------- writing


def _unit(allocation: Allocation, name: str) -> str:
    return "urad" if allocation.robot.description.kind(name) == "angle" else "um"


def _asymmetric(design: Design) -> bool:
    return not np.allclose(design.lower, -design.upper, rtol=0.0, atol=1e-15)


def summary(allocation: Allocation) -> dict[str, object]:
    """The figures a person reads first, JSON-ready (units in the keys)."""
    req = allocation.requirement
    design = allocation.design
    cert = design.certificate
    robot = allocation.robot
    joints = robot.actuated
    out: dict[str, object] = {
        "robot": robot.name,
        "description": str(robot.description.path),
        "tool_frame": robot.tool_name,
        "parameters": robot.parameters,
        "poses": len(allocation.q),
        "poses_not_solved": len(allocation.failed_rows),  # left out of the allocation and its certificate
        "not_solved": [
            {"pose": int(i), "joints": dict(zip(robot.actuated, qa.tolist(), strict=True)), "reason": reason}
            for i, qa, reason in zip(
                allocation.failed_rows[:50], allocation.failed_q[:50], allocation.failed_reasons[:50], strict=True
            )
        ],
        "requirement": {
            "kind": req.kind,
            "limit_um": req.limit * UM,
            "probability": req.probability,
            "directions": None if req.directions is None else req.directions.tolist(),
            "samples": req.samples if req.kind == STATISTICAL else None,
        },
        "cost_model": COST_SOURCE,
        "free": [
            {
                "parameter": p.name,
                "tightest": p.tightest,
                "loosest": p.loosest,
                "cost": {"a": p.cost.a, "b": p.cost.b, "k": p.cost.k},
                "distribution": p.distribution,
            }
            for p in allocation.parameters
        ],
        "allocation": {
            name: {"lower": float(lo), "upper": float(hi), "cost": float(c), "status": s}
            for name, lo, hi, c, s in zip(
                allocation.names, design.lower, design.upper, design.cost, allocation.status, strict=True
            )
        },
        "total_cost": design.total_cost,
        "comparison": {
            rule: None
            if other is None
            else {
                "total_cost": other.total_cost,
                "saving_percent": allocation.saving(rule),
                "scale": other.scale,
                "certified_worst": _worst(other, req.kind),
            }
            for rule, other in allocation.comparison.items()
        },
        "certificate": {
            "meets_requirement": cert.meets(req),
            "worst": _worst(design, req.kind),
            "pose": cert.pose,
            "pose_joints": dict(zip(joints, allocation.q[cert.pose].tolist(), strict=True)),
            "proven": cert.proven,
            "poses_solved_exactly": int(cert.exact.sum()),
            "tightness": cert.worst / req.limit if req.kind != STATISTICAL else None,
        },
        "binding_parameters": [n for n, s in zip(allocation.names, allocation.status, strict=True) if s != "loosest"],
        "binding_poses": [
            {"pose": int(p), "joints": dict(zip(joints, allocation.q[p].tolist(), strict=True))}
            for p in allocation.binding[:LISTED]
        ],
        "binding_pose_count": len(allocation.binding),
        "method": allocation.method,
        "timings_s": allocation.timings,
    }
    return out


def _worst(design: Design, kind: str) -> dict[str, float]:
    cert = design.certificate
    if kind == STATISTICAL:
        pose = cert.lowest_probability
        return {
            "p_within": float(cert.p_within[pose]),  # type: ignore[index]
            "p_low": float(cert.p_low[pose]),  # type: ignore[index]
            "p_high": float(cert.p_high[pose]),  # type: ignore[index]
            "pose": pose,
        }
    return {"worst_um": cert.worst * UM, "pose": cert.pose}


def write(allocation: Allocation, out_dir: str | Path, figures: bool = True) -> Path:
    """Write the allocation's folder whole (built beside, swapped in at the end); with ``figures``
    also ``tolerances.png``, ``workspace.png`` and ``report.html`` (one page, the figures inlined)."""
    design = allocation.design
    names = allocation.names
    asym = _asymmetric(design)
    req = allocation.requirement
    with atomic_dir(out_dir, "summary.json") as folder:
        bounds = ["lower_um", "upper_um"] if asym else ["tolerance_um"]
        write_csv(
            folder / "allocation.csv",
            ["parameter", *bounds, "cost", "status", "tightest_um", "loosest_um", "unit"],
            (
                [
                    n,
                    *([design.lower[i] * UM, design.upper[i] * UM] if asym else [design.upper[i] * UM]),
                    design.cost[i],
                    allocation.status[i],
                    p.tightest * UM,
                    p.loosest * UM,
                    _unit(allocation, n),
                ]
                for i, (n, p) in enumerate(zip(names, allocation.parameters, strict=True))
            ),
        )
        rows: list[list[object]] = []
        designs = {"allocated": design, **allocation.comparison}
        for rule, d in designs.items():
            if d is None:
                rows.append([rule, "total", "", "", "", "", "", "cannot meet the requirement within the ranges"])
                continue
            for i, n in enumerate(names):
                bounds_um = [d.half_width[i] * UM, d.lower[i] * UM, d.upper[i] * UM]
                rows.append([rule, n, *bounds_um, d.cost[i], "", ""])
            worst = _worst(d, req.kind)
            shown = f"p_low {worst['p_low']!r}" if req.kind == STATISTICAL else f"{worst['worst_um']!r} um"
            saving = allocation.saving(rule) if rule != "allocated" else None
            rows.append([rule, "total", "", "", "", d.total_cost, "" if saving is None else saving, shown])
        write_csv(
            folder / "comparison.csv",
            ["rule", "parameter", "tolerance_um", "lower_um", "upper_um", "cost", "saving_percent", "certified_worst"],
            rows,
        )
        _write_poses(allocation, folder)
        write_json(folder / "summary.json", summary(allocation))
        if figures:
            from deltatol.view import allocation_plots, allocation_report

            written = [save_figure(fig, folder / name) for name, fig in allocation_plots.figures(allocation).items()]
            pngs = {p.name: p.read_bytes() for p in written}
            write_text(folder / "report.html", allocation_report.report_html(allocation, pngs))
    return Path(out_dir)


def _write_poses(allocation: Allocation, folder: Path) -> None:
    robot = allocation.robot
    joints, values = robot_joint_columns(robot, allocation.q)
    cert = allocation.design.certificate
    binding = np.zeros(len(allocation.q), dtype=bool)
    binding[allocation.binding] = True
    stat = allocation.requirement.kind == STATISTICAL
    header = [*joints, "x_mm", "y_mm", "z_mm"] + (
        ["p_within", "p_low", "p_high"] if stat else ["error_um", "bound_um", "exact"]
    )
    write_csv(
        folder / "poses.csv",
        [*header, "binding"],
        (
            [*values[i], *(allocation.points[i] * MM)]
            + (
                [cert.p_within[i], cert.p_low[i], cert.p_high[i]]  # type: ignore[index]
                if stat
                else [cert.error[i] * UM if cert.exact[i] else "", cert.bound[i] * UM, bool(cert.exact[i])]
            )
            + [bool(binding[i])]
            for i in range(len(allocation.q))
        ),
    )
