"""Robot descriptions, files and independent computations the cases share (pure Python)."""

from __future__ import annotations

import math

XNS = 'xmlns:xacro="http://www.ros.org/wiki/xacro"'


def arm_urdf(j2="0.3 0 0", tool="0.2 0 0", extra="", name="arm2r", j1_limit='lower="-3" upper="3"',
             j2_axis="0 0 1", j1_type="revolute", header="") -> str:
    """A planar 2R arm: j1 at z=0.1 about z, j2 0.3 m out, tool0 0.2 m further."""
    return f"""{header}<robot name="{name}">
  <link name="base_link"/>
  <link name="link1"/>
  <link name="link2"/>
  <link name="tool0"/>
  <joint name="j1" type="{j1_type}"><parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/><limit {j1_limit} effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="{j2}" rpy="0 0 0"/><axis xyz="{j2_axis}"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="link2"/><child link="tool0"/><origin xyz="{tool}" rpy="0 0 0"/></joint>
  {extra}
</robot>
"""


def arm_xacro(extra="", before="", args=True, l1="0.3", l2="0.2", ns=XNS) -> str:
    """The 2R arm as a xacro with arguments l1, l2 (or, args=False, none: joint origins are the parameters)."""
    a = (f'<xacro:arg name="l1" default="{l1}"/>\n  <xacro:arg name="l2" default="{l2}"/>\n'
         '  <deltatol_parameter name="l1" kind="length"/><deltatol_parameter name="l2" kind="length"/>' if args else "")
    x1 = "$(arg l1)" if args else "0.3"
    x2 = "$(arg l2)" if args else "0.2"
    return f"""<?xml version="1.0"?>
<robot name="arm2x" {ns}>
  {a}
  {before}
  <link name="base_link"/>
  <link name="link1"/>
  <link name="link2"/>
  <link name="tool0"/>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="{x1} 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="link2"/><child link="tool0"/><origin xyz="{x2} 0 0" rpy="0 0 0"/></joint>
  {extra}
</robot>
"""


#: a xacro that, included, adds a joint named after the canary's secret (info lists joint origins)
CANARY_XACRO = f"""<?xml version="1.0"?>
<robot {XNS}>
  <link name="leak_link"/>
  <joint name="{{SECRET}}" type="fixed"><parent link="tool0"/><child link="leak_link"/><origin xyz="0 0 0"/></joint>
</robot>
"""

CANARY_OBJ = """# {SECRET}
o {SECRET}
v 0 0 0
v 0.01 0 0
v 0 0.01 0
f 1 2 3
"""

OBJ = """v 0 0 0
v 0.01 0 0
v 0 0.01 0
f 1 2 3
"""

CANARY_YAML = "name: {SECRET}\nx: 0.1\n"


def mesh_link(filename: str, parent="link2", name="mesh_link") -> str:
    return (f'<link name="{name}"><visual><geometry><mesh filename="{filename}"/></geometry></visual></link>'
            f'<joint name="{name}_joint" type="fixed"><parent link="{parent}"/><child link="{name}"/></joint>')


def arm_fk(q1: float, q2: float, l1=0.3, l2=0.2) -> tuple[float, float, float]:
    return (l1 * math.cos(q1) + l2 * math.cos(q1 + q2), l1 * math.sin(q1) + l2 * math.sin(q1 + q2), 0.1)


# --- the revolute Delta, closed form written here (intersection of three spheres) ---------

DELTA = {"R": 0.205, "r": 0.05, "a": 0.4, "b": 1.0}


def delta_fk(q, R=(0.205,) * 3, r=(0.05,) * 3, a=(0.4,) * 3, b=(1.0,) * 3):
    """Platform centre [m] of the bundled revolute Delta at motor angles q [rad] (legs at 0/120/240 deg,
    motor angle downward from the base plane): the lower intersection of three spheres."""
    cs = []
    for i in range(3):
        phi = 2 * math.pi * i / 3
        u = (math.cos(phi), math.sin(phi))
        rho = R[i] + a[i] * math.cos(q[i]) - r[i]
        cs.append((rho * u[0], rho * u[1], -a[i] * math.sin(q[i])))
    return _trilaterate(cs, b)


def _sub(p, q):
    return tuple(x - y for x, y in zip(p, q))


def _dot(p, q):
    return sum(x * y for x, y in zip(p, q))


def _cross(p, q):
    return (p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0])


def _scale(p, s):
    return tuple(x * s for x in p)


def _add(*ps):
    return tuple(sum(x) for x in zip(*ps))


def _trilaterate(c, b):
    p1, p2, p3 = c
    ex = _sub(p2, p1)
    d = math.sqrt(_dot(ex, ex))
    ex = _scale(ex, 1 / d)
    t = _sub(p3, p1)
    i = _dot(ex, t)
    ey = _sub(t, _scale(ex, i))
    ey = _scale(ey, 1 / math.sqrt(_dot(ey, ey)))
    ez = _cross(ex, ey)
    j = _dot(ey, t)
    x = (b[0] ** 2 - b[1] ** 2 + d * d) / (2 * d)
    y = (b[0] ** 2 - b[2] ** 2 + i * i + j * j) / (2 * j) - i * x / j
    z2 = b[0] ** 2 - x * x - y * y
    if z2 < 0:
        return None
    z = math.sqrt(z2)
    base = _add(p1, _scale(ex, x), _scale(ey, y))
    s1 = _add(base, _scale(ez, z))
    s2 = _add(base, _scale(ez, -z))
    return s1 if s1[2] < s2[2] else s2


def delta_worst_upper(qs, t):
    """Largest |error| [m] over the 8 corners of upper_arm_1..3 +- t at the poses qs (brute force)."""
    worst = 0.0
    for q in qs:
        p0 = delta_fk(q)
        for s in range(8):
            a = tuple(0.4 + (t if (s >> k) & 1 else -t) for k in range(3))
            p = delta_fk(q, a=a)
            worst = max(worst, math.dist(p, p0))
    return worst


def grid(lo, hi, n, dims):
    vals = [lo + (hi - lo) * k / (n - 1) for k in range(n)]
    out = [[]]
    for _ in range(dims):
        out = [o + [v] for o in out for v in vals]
    return out


MOTOR = (math.radians(-40), math.radians(80))


def delta_measurements(qs_deg, upper=(0.4, 0.4, 0.4)) -> str:
    lines = ["motor_1_deg,motor_2_deg,motor_3_deg,x_mm,y_mm,z_mm"]
    for q in qs_deg:
        p = delta_fk([math.radians(v) for v in q], a=upper)
        lines.append(",".join(f"{v:.12g}" for v in q) + "," + ",".join(f"{v * 1000:.12f}" for v in p))
    return "\n".join(lines) + "\n"


CAL_POSES = [(a, b, c) for a in (0, 30, 60) for b in (-10, 25, 70) for c in (5, 45)]
