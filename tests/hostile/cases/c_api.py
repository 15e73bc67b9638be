"""The Python API with wrong types and bad numbers: a DeltatolError subclass, never a traceback or a silent NaN."""

from __future__ import annotations

from pathlib import Path

from lib import Case

from .fixtures import arm_urdf

HARNESS = str(Path(__file__).resolve().parents[1])  # this catalogue's folder, for the case scripts

L = "robot = deltatol.load('delta_revolute')\n"
ARM = "robot = deltatol.load('arm.urdf')\n"


def api(cid, area, desc, body, expect="refuse", words=(), setup=None, timeout=60, check=None):
    body = body.replace("__HARNESS__", repr(HARNESS))
    return Case(f"api-{cid}", desc, (f"api:{area}",), script=body, expect=expect, words=words, setup=setup, timeout=timeout, check=check)


def _arm(c):
    c.write("arm.urdf", arm_urdf())


def cases():
    out = []
    LOAD = [("int", "deltatol.load(123)", ("123",)), ("none", "deltatol.load(None)", ("none",)), ("bytes", "deltatol.load(b'delta_revolute')", ("delta_revolute",)),
            ("list", "deltatol.load(['delta_revolute'])", ("delta_revolute",)), ("bool-param", "deltatol.load('delta_revolute', upper_arm=True)", ("upper_arm", "bool")),
            ("nan-param", "deltatol.load('delta_revolute', upper_arm=float('nan'))", ("upper_arm", "nan|finite")),
            ("inf-param", "deltatol.load('delta_revolute', upper_arm=float('inf'))", ("upper_arm", "inf|finite")),
            ("list-param", "deltatol.load('delta_revolute', upper_arm=[0.4])", ("upper_arm",)),
            ("complex-param", "deltatol.load('delta_revolute', upper_arm=0.4+0j)", ("upper_arm",)),
            ("none-param", "deltatol.load('delta_revolute', upper_arm=None)", ("upper_arm",)),
            ("negative-param", "deltatol.load('delta_revolute', upper_arm=-0.4)", ("upper_arm", "positive")),
            ("unit-string-wrong", "deltatol.load('delta_revolute', upper_arm='0.4deg')", ("upper_arm", "deg")),
            ("tool-int", "deltatol.load('delta_revolute', tool_frame=5)", ("tool",)),
            ("lock-unknown", "deltatol.load('delta_revolute', lock={'ghost': 0.0})", ("ghost",)),
            ("lock-list", "deltatol.load('delta_revolute', lock=['motor_1'])", ("lock",)),
            ("package-paths-str", "deltatol.load('delta_revolute', package_paths='abc')", ("package_paths",)),
            ("unknown-kw", "deltatol.load('delta_revolute', uper_arm=0.4)", ("uper_arm",)),
            ("empty-name", "deltatol.load('')", ("delta_revolute",)),
            ("np-float-ok", "deltatol.load('delta_revolute', upper_arm=np.float32(0.4)); return 1", ()),
            ("trusted-int", "deltatol.load('delta_revolute', trusted=2)", ("trusted",))]
    for cid, body, w in LOAD:
        out.append(api(f"load-{cid}", "load", body, body if "return" in body else f"return str({body})",
                       "ok" if cid.endswith("-ok") else ("any" if cid == "trusted-int" else "refuse"), w))
    FK = [("short", "robot.fk([0.1, 0.2])", ("3",)), ("nan", "robot.fk([np.nan, 0.2, 0.3])", ("nan",)), ("inf", "robot.fk([np.inf, 0.2, 0.3])", ("inf",)),
          ("string", "robot.fk('0.1,0.2,0.3')", ("str|number",)), ("complex", "robot.fk([1j, 0, 0])", ("complex|number",)),
          ("none", "robot.fk(None)", ("none|number",)), ("ragged", "robot.fk([[0.1, 0.2, 0.3], [0.1]])", ("shape|ragged",)),
          ("3d", "robot.fk(np.zeros((2, 2, 3)))", ("shape",)), ("huge", "robot.fk([1e300, 0, 0])", ("limit|1e+300",)),
          ("outside", "robot.fk([2.0, 0.2, 0.3])", ("motor_1", "limit")), ("empty", "robot.fk(np.zeros((0, 3))).tolist()", ()),
          ("bool", "robot.fk([True, False, True])", ("bool|number",)), ("dict", "robot.fk({'motor_1': 0.1})", ("dict|number",)),
          ("object", "robot.fk(np.array([0.1, 0.2, object()], dtype=object))", ("number|object",)),
          ("degrees-mistake", "robot.fk([80, 80, 80])", ("limit",)), ("check-limits-str", "robot.fk([2.0, 0.2, 0.3], check_limits='no')", ("check_limits|limit",))]
    for cid, body, w in FK:
        e = "any" if cid == "empty" else "refuse"
        out.append(api(f"fk-{cid}", "fk", body, L + f"return {body}", e, w))
    out.append(api("fk-closed-form-match", "fk", "fk equals an independent closed form at random poses", L + """
rng = np.random.default_rng(1)
qs = rng.uniform(np.radians(-30), np.radians(70), size=(20, 3))
p = robot.fk(qs)
import sys; sys.path.insert(0, __HARNESS__); from cases.fixtures import delta_fk
ref = np.array([delta_fk(q) for q in qs])
return float(np.abs(p - ref).max())
""", "ok", check=lambda c, r: [] if r.result is not None and r.result < 1e-9 else [("silent wrong", f"fk differs from the closed form by {r.result}")]))
    JAC = [("nan", "robot.jacobian([np.nan, 0.2, 0.3])", ("nan",)), ("short", "robot.jacobian([0.1])", ("3",)),
           ("singular", "robot.jacobian([np.radians(-40)] * 3).tolist()", ())]
    for cid, body, w in JAC:
        out.append(api(f"jacobian-{cid}", "jacobian", body, L + f"return {body}", "any" if cid == "singular" else "refuse", w))
    IK = [("nan", "robot.ik([np.nan, 0, -1.2])", ("nan",)), ("unreachable", "robot.ik([5.0, 0, 0])", ("reach",)), ("short", "robot.ik([0.0, -1.2])", ("3",)),
          ("q0-bad", "robot.ik([0.0, 0.0, -1.2], q0=[np.nan, 0, 0])", ("nan|q0",)), ("string", "robot.ik('0,0,-1.2')", ("str|number",)),
          ("mm-mistake", "robot.ik([0.0, 0.0, -1200.0])", ("reach",))]
    for cid, body, w in IK:
        out.append(api(f"ik-{cid}", "ik", body, L + f"return {body}", "refuse", w))
    out.append(api("ik-roundtrip", "ik", "ik(fk(q)) equals q", L + "q = np.radians([20.0, 30.0, 40.0]); return float(np.abs(robot.ik(robot.fk(q)) - q).max())", "ok",
                   check=lambda c, r: [] if r.result is not None and r.result < 1e-8 else [("silent wrong", f"ik(fk(q)) - q = {r.result}")]))
    out.append(api("solve-fk-nan-row", "solve_fk", "solve_fk with one NaN row: per-row failure, others solved",
                   L + "s = robot.solve_fk(np.array([[0.1, 0.2, 0.3], [np.nan, 0.2, 0.3]])); return {'ok': s.ok.tolist(), 'failed': s.failed_rows}", "any", ("nan", "row")))
    out.append(api("solve-fk-outside-row", "solve_fk", "solve_fk with a row outside the limits", L +
                   "s = robot.solve_fk(np.array([[0.1, 0.2, 0.3], [2.0, 0.2, 0.3]])); return {'ok': s.ok.tolist(), 'failed': s.failed_rows, 'reasons': list(map(str, s.reasons))}", "any",
                   check=lambda c, r: [] if r.result is None or r.result["ok"] == [True, False] else [("silent wrong", f"ok mask {r.result['ok']}")]))
    out.append(api("solve-ik-unreachable-row", "solve_ik", "solve_ik with an unreachable row", L +
                   "s = robot.solve_ik(np.array([[0.0, 0.0, -1.2], [5.0, 0.0, 0.0]])); return {'ok': s.ok.tolist(), 'fields': sorted(k for k in vars(s) if not k.startswith('_'))}", "any",
                   check=lambda c, r: [] if r.result is None or r.result["ok"] == [True, False] else [("silent wrong", f"ok mask {r.result['ok']}")]))
    out.append(api("solve-fk-empty", "solve_fk", "solve_fk of zero rows", L + "s = robot.solve_fk(np.zeros((0, 3))); return len(s.ok)", "any"))
    VAR = [("unknown", "robot.variant(ghost=1.0)", ("ghost",)), ("bool", "robot.variant(upper_arm_1=False)", ("upper_arm_1", "bool")),
           ("nan", "robot.variant(upper_arm_1=np.nan)", ("upper_arm_1",)), ("limit-nan", "robot.variant(motor_upper=np.nan)", ("motor_upper",)),
           ("unassemblable", "robot.variant(lower_arm=0.1).fk([0.1, 0.2, 0.3])", ("assembl|reach|lower_arm",))]
    for cid, body, w in VAR:
        out.append(api(f"variant-{cid}", "variant", body, L + f"return str({body})", "refuse", w))
    TS = "from deltatol.tolerance.spec import ToleranceSpec\n" + L
    SPEC = [("string-not-list", "ToleranceSpec.parse('upper_arm_1=30um', robot.description)", ("upper_arm_1|list|string",)),
            ("bare", "ToleranceSpec.parse(['upper_arm_1=0.00003'], robot.description)", ("upper_arm_1",)),
            ("none", "ToleranceSpec.parse(None, robot.description)", ("none|tolerance",)),
            ("int-items", "ToleranceSpec.parse([30], robot.description)", ("30",)),
            ("wrong-description", "ToleranceSpec.parse(['upper_arm_1=30um'], 'delta_revolute')", ("description",)),
            ("empty-list", "ToleranceSpec.parse([], robot.description)", ("tolerance|empty",)),
            ("toml-missing", "ToleranceSpec.from_toml('none.toml', robot.description)", ("none.toml",)),
            ("toml-int-path", "ToleranceSpec.from_toml(5, robot.description)", ("5|path",)),
            ("symmetric-negative", "ToleranceSpec.symmetric({'upper_arm_1': -1e-5})", ("upper_arm_1",)),
            ("symmetric-nan", "ToleranceSpec.symmetric({'upper_arm_1': float('nan')})", ("upper_arm_1",))]
    for cid, body, w in SPEC:
        out.append(api(f"spec-{cid}", "tolerance", body, TS + f"return str({body})", "any" if cid in ("string-not-list", "bare") else "refuse", w))
    WS = "from deltatol.tolerance import workspace\n" + L
    WSC = [("counts-zero", "workspace.joint_grid(robot, counts=0)", ("0|count",)), ("counts-negative", "workspace.joint_grid(robot, counts=-3)", ("-3",)),
           ("counts-float", "workspace.joint_grid(robot, counts=2.5)", ("2.5",)), ("counts-str", "workspace.joint_grid(robot, counts='3')", ("3|count",)),
           ("counts-huge", "workspace.joint_grid(robot, counts=10**6)", ("poses|limit",)), ("counts-wrong-len", "workspace.joint_grid(robot, counts=[3, 3])", ("3|count",)),
           ("box-nan", "workspace.cartesian_grid(robot, box=([float('nan'), -0.1, -1.2], [0.1, 0.1, -1.1]), counts=2)", ("nan|box",)),
           ("box-reversed", "workspace.cartesian_grid(robot, box=([0.1, 0.1, -1.1], [-0.1, -0.1, -1.2]), counts=2)", ("box",)),
           ("csv-missing", "workspace.from_csv('none.csv', robot)", ("none.csv",))]
    for cid, body, w in WSC:
        out.append(api(f"workspace-{cid}", "workspace", body, WS + f"w = {body}; return len(w)", "refuse", w))
    AN = "from deltatol.tolerance.spec import ToleranceSpec\nfrom deltatol.analysis.engine import analyze\n" + L + \
        "spec = ToleranceSpec.parse(['upper_arm_?=30um'], robot.description)\nq = np.radians([[20.0, 30.0, 40.0], [50.0, 60.0, 70.0]])\n"
    ANC = [("nan-pose", "analyze(robot, spec, np.array([[0.1, 0.2, 0.3], [np.nan, 0.2, 0.3]]))", ("nan", "row|pose")),
           ("req-nan", "analyze(robot, spec, q, requirement=float('nan'))", ("requirement", "nan")),
           ("req-negative", "analyze(robot, spec, q, requirement=-1e-4)", ("requirement",)),
           ("req-str", "analyze(robot, spec, q, requirement='0.1mm')", ("requirement",)),
           ("samples-negative", "analyze(robot, spec, q, requirement=1e-4, samples=-5)", ("samples",)),
           ("samples-float", "analyze(robot, spec, q, requirement=1e-4, samples=2.5)", ("samples",)),
           ("seed-negative", "analyze(robot, spec, q, requirement=1e-4, samples=10, seed=-1)", ("seed",)),
           ("q-empty", "analyze(robot, spec, np.zeros((0, 3)))", ("pose|empty",)), ("q-shape", "analyze(robot, spec, np.zeros((4, 2)))", ("3|shape",)),
           ("q-outside", "analyze(robot, spec, np.array([[2.0, 0.2, 0.3]]))", ("limit|motor_1",)),
           ("spec-none", "analyze(robot, None, q)", ("spec|tolerance",)), ("samples-no-req", "analyze(robot, spec, q, samples=100)", ("requirement",))]
    for cid, body, w in ANC:
        out.append(api(f"analyze-{cid}", "analyze", body, AN + f"r = {body}; return {{'worst': r.worst.error.tolist()}}", "refuse", w))
    out.append(api("analyze-unreachable-pose", "analyze", "analyze with a pose that does not assemble: reported per pose, worst finite", AN +
                   "r = analyze(robot, spec, np.array([[0.1, 0.2, 0.3], [np.radians(-40)] * 3])); return {'worst': r.worst.error.tolist()}", "any", ("pose|row",)))
    AL = "from deltatol.analysis.allocation import CostModel, FreeParameter, Requirement, allocate\n"
    ALC = [("free-reversed", "FreeParameter('upper_arm_1', 3e-4, 2e-6)", ("upper_arm_1",)), ("free-negative", "FreeParameter('upper_arm_1', -1e-6, 2e-6)", ("upper_arm_1",)),
           ("free-nan", "FreeParameter('upper_arm_1', float('nan'), 2e-6)", ("upper_arm_1",)), ("cost-k-negative", "CostModel(a=0, b=1, k=-1)", ("k",)),
           ("cost-b-zero", "CostModel(a=0, b=0, k=1)", ("b",)), ("req-negative", "Requirement(-1e-4)", ("limit|requirement",)),
           ("req-nan", "Requirement(float('nan'))", ("limit|requirement|nan",)), ("req-prob-2", "Requirement(1e-4, kind='statistical', probability=2.0)", ("probability",)),
           ("req-kind", "Requirement(1e-4, kind='median')", ("median",))]
    for cid, body, w in ALC:
        out.append(api(f"alloc-{cid}", "allocation", body, AL + f"return str({body})", "refuse", w))
    out.append(api("alloc-unknown-param", "allocation", "allocate with a free parameter the robot lacks", AL + L +
                   "free = [FreeParameter('ghost', 2e-6, 3e-4, CostModel())]\nreturn str(allocate(robot, free, np.radians([[20.0, 30.0, 40.0]]), Requirement(1e-4)).design.upper)", "refuse", ("ghost",)))
    CO = "from deltatol.analysis.compensation import compensate\n" + L
    COC = [("nan-q", "compensate(robot, robot.variant(upper_arm_1=0.4001), np.array([[np.nan, 0.2, 0.3]]))", ("nan",)),
           ("other-robot", "compensate(robot, deltatol.load('kuka_kr6'), np.radians([[20.0, 30.0, 40.0]]))", ("kuka|robot|joint",)),
           ("q-shape", "compensate(robot, robot.variant(upper_arm_1=0.4001), np.zeros((2, 5)))", ("3|shape",))]
    for cid, body, w in COC:
        out.append(api(f"compensate-{cid}", "compensation", body, CO + f"r = {body}; return str(r.ok)", "refuse", w))
    CA = "from deltatol.analysis.calibration import identify\n" + L
    CAC = [("nan", "identify(robot, np.radians([[20.0, 30.0, 40.0]] * 5), np.full((5, 3), np.nan), ['upper_arm_1'])", ("nan",)),
           ("shape", "identify(robot, np.radians([[20.0, 30.0, 40.0]] * 5), np.zeros((4, 3)), ['upper_arm_1'])", ("measure|rows",)),
           ("too-few", "identify(robot, np.radians([[20.0, 30.0, 40.0]]), np.zeros((1, 3)))", ("measure|pose",)),
           ("unknown", "identify(robot, np.radians([[20.0, 30.0, 40.0]] * 5), np.zeros((5, 3)), ['ghost'])", ("ghost",)),
           ("same-pose", "identify(robot, np.radians([[20.0, 30.0, 40.0]] * 8), np.tile(robot.fk(np.radians([20.0, 30.0, 40.0])), (8, 1)), ['upper_arm_1', 'upper_arm_2', 'upper_arm_3'])", ())]
    for cid, body, w in CAC:
        out.append(api(f"calibrate-{cid}", "calibration", body, CA + f"r = {body}; return r.overrides", "any" if cid == "same-pose" else "refuse", w))
    CF = "from deltatol.kinematics import closed_form\n" + L + "g = robot.closed_form()\n"
    CFC = [("nan", "closed_form.forward(g, np.array([[np.nan, 0.2, 0.3]]))", "nan"), ("string", "closed_form.forward(g, 'abc')", "str|number"),
           ("shape", "closed_form.forward(g, np.zeros((2, 5)))", "3|shape"),
           ("unreachable", "closed_form.forward(closed_form.DeltaGeometry.from_parameters('revolute', {**robot.parameters, 'lower_arm': 0.05, "
                           "**{k: 0.05 for k in robot.parameters if k.startswith('lower_arm')}}), np.array([[0.1, 0.2, 0.3]]))", "")]
    for cid, body, w in CFC:
        e = "any" if cid in ("unreachable", "nan") else "refuse"
        out.append(api(f"closed-form-{cid}", "closed_form", f"closed_form.forward {cid}", CF + f"p, ok = {body}; return {{'p': np.where(np.isfinite(p), p, 0).tolist(), 'ok': ok.tolist(), 'nan_where_not_ok': bool(np.isnan(p[~ok]).all())}}",
                       e, (w,) if w else ()))
    out.append(api("closed-form-match", "closed_form", "closed_form.forward equals the independent closed form", CF + """
qs = np.radians([[20.0, 30.0, 40.0], [-30.0, 70.0, 10.0]])
p, ok = closed_form.forward(g, qs)
import sys; sys.path.insert(0, __HARNESS__); from cases.fixtures import delta_fk
return float(np.abs(p - np.array([delta_fk(q) for q in qs])).max())""", "ok",
                   check=lambda c, r: [] if r.result is not None and r.result < 1e-12 else [("silent wrong", f"differs by {r.result}")]))
    out.append(api("describe-int", "describe", "deltatol.describe(42)", "return str(deltatol.describe(42))", "refuse", ("42",)))
    out.append(api("arm-fk-match", "fk", "a 2R URDF's fk equals the hand formula", ARM + """
import sys; sys.path.insert(0, __HARNESS__); from cases.fixtures import arm_fk
qs = np.array([[0.3, -1.2], [2.0, 0.5], [-2.5, 2.9]])
return float(np.abs(robot.fk(qs) - np.array([arm_fk(*q) for q in qs])).max())""", "ok", setup=_arm,
                   check=lambda c, r: [] if r.result is not None and r.result < 1e-12 else [("silent wrong", f"differs by {r.result}")]))
    out.append(api("arm-variant-origin", "variant", "a variant j2.x=0.31 moves the tool as the hand formula says", ARM + """
import sys; sys.path.insert(0, __HARNESS__); from cases.fixtures import arm_fk
v = robot.variant(**{'j2.x': 0.31}); q = np.array([0.7, -0.4])
return float(np.abs(v.fk(q) - np.array(arm_fk(*q, l1=0.31))).max())""", "ok", setup=_arm,
                   check=lambda c, r: [] if r.result is not None and r.result < 1e-12 else [("silent wrong", f"differs by {r.result}")]))
    out.extend(moved_cases())
    return out


#: old module path (deltatol 0.1) -> new path, a sample of deltatol/_moved.py's map
MOVED = {"workspace": "tolerance.workspace", "robot": "kinematics.robot", "calibration": "analysis.calibration",
         "closed_form": "kinematics.closed_form", "variants": "tolerance.variants", "sensitivity": "kinematics.indices",
         "worst_case": "analysis.corners.zonotope", "analysis_files": "folders.analysis", "report": "folders.reproduce"}


def _moved_ok(c, r):
    res = r.result
    if not isinstance(res, dict):
        return [("silent wrong", f"no result: {res!r}")]
    bad = {k: v for k, v in res.items() if not (v["same"] and v["warnings"] == 1 and v["names_new"])}
    return [("misleading", f"old paths not the new module with one DeprecationWarning naming it: {bad}")] if bad else []


def moved_cases():
    out = []
    body = f"MOVED = {MOVED!r}\n" + """
import importlib, sys
out = {}
for old, new in MOVED.items():
    for form in ("import", "from"):
        sys.modules.pop(f"deltatol.{old}", None)
        vars(deltatol).pop(old, None)  # as in a fresh process
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            if form == "import":
                mod = importlib.import_module(f"deltatol.{old}")
            else:
                exec(f"from deltatol import {old} as mod", globals())
                mod = globals()["mod"]
        dep = [str(x.message) for x in w if issubclass(x.category, DeprecationWarning)]
        out[f"{form} {old}"] = {"same": mod is importlib.import_module(f"deltatol.{new}"), "warnings": len(dep),
                               "names_new": all(f"deltatol.{new}" in m for m in dep)}
return out
"""
    out.append(api("moved-modules", "moved", "old module paths (import deltatol.X, from deltatol import X) give the new module with one DeprecationWarning",
                   body, "ok", check=_moved_ok))
    out.append(api("moved-workspace-refuses", "moved", "the old path deltatol.workspace refuses counts=0 as the new one does",
                   "import deltatol.workspace as ws\n" + L + "return len(ws.joint_grid(robot, counts=0))", "refuse", ("0|count",)))
    out.append(api("moved-tolerance-names", "moved", "from deltatol.tolerance import ToleranceSpec (0.1's module, now a package) still works",
                   "from deltatol.tolerance import Tolerance, ToleranceSpec\n" + L +
                   "return str(ToleranceSpec.parse(['upper_arm_1=30um'], robot.description))", "ok"))
    out.append(api("moved-description-names", "moved", "from deltatol.description import describe (0.1's module, now a package) still works",
                   "from deltatol.description import Description, describe\nreturn describe('delta_revolute').path.name", "ok"))
    return out
