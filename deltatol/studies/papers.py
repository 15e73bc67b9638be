"""Every value the three papers print that deltatol uses, in one place, each with its source.

The papers are in ``../shared/seeds/``:

- 000: "Position Error Estimation and Compensation of 3-DOF Delta Robot under the effect of link
  tolerances" (revolute Delta, link tolerances 10-100 um, Table 1).
- 001: the link-by-link tolerance survey of two 6-DOF arms, ABB IRB 2600-20 (12)/1.65 and KUKA
  KR6 (Tables 1-3, eq. (4)).
- 002: Mehrafrooz, Mohammadi, Tale Masouleh, "Kinematic Sensitivity Evaluation of Revolute and
  Prismatic 3-DOF Delta Robots", IcRoM 2017, pp. 225-231.

Values are as printed (mm, deg, um where the paper uses them); the studies convert them to SI.
A value deltatol chose itself (a plane's height, a reliability threshold) is not here: it
lives with the preset that uses it. Nothing here is computed.
"""

from __future__ import annotations

# --- paper 000: the revolute Delta under link tolerances ---------------------------------------

#: the Delta's geometry [mm]: base radius, platform radius, upper arm, lower arm (000, Section 2
#: "Case Study": "a delta robot with = 205 mm, = 50 mm, = 400 mm, = 1000 mm")
DELTA_GEOMETRY_MM = {"base_radius": 205.0, "platform_radius": 50.0, "upper_arm": 400.0, "lower_arm": 1000.0}
#: the motor range [deg] (000, Section 2: "the range of angles of the motors taken were from -40 to 80")
DELTA_MOTOR_RANGE_DEG = (-40.0, 80.0)
#: values per motor of the workspace grid (000, Section 2: "divided into 30 equal pieces. Each
#: range has 30 + 1 = 31 possible values")
DELTA_GRID_PER_MOTOR = 31
#: poses of that grid (000, Section 2: "31*31*31 = 29,791 distinct postures"; Fig. 3's caption)
DELTA_POSES = 29_791
#: the link tolerances studied [um] (000, Section 2: "from a range of 10-100 microns"; the ten
#: rows of Table 1)
DELTA_TOLERANCES_UM = (10, 20, 30, 40, 50, 60, 70, 80, 90, 100)
#: Table 1's "Input Angles" [deg], every row (000, Table 1)
TABLE1_INPUT_DEG = (80.0, 80.0, 80.0)
#: Table 1's "Desired Position" [mm], every row (000, Table 1)
TABLE1_DESIRED_MM = (0.0, 0.0, -1368.40)
#: Table 1's "Position (Under Tolerance)" [mm], by tolerance [um] (000, Table 1)
TABLE1_POSITION_MM = {
    10: (-0.05, -0.09, -1368.41),
    20: (0.22, 0.0, -1368.42),
    30: (-0.17, 0.29, -1368.42),
    40: (-0.22, -0.39, -1368.43),
    50: (0.57, 0.0, -1368.43),
    60: (0.68, 0.0, -1368.44),
    70: (-0.39, 0.69, -1368.45),
    80: (-0.45, -0.79, -1368.45),
    90: (1.02, 0.0, -1368.46),
    100: (-0.57, 0.98, -1368.47),
}
#: Table 1's "Input Angles (Under Tolerance)" [deg], by tolerance [um] (000, Table 1; the 10 um
#: row's 79.92 is a misprint: its own compensation column says 0.00, the computation 79.99)
TABLE1_ANGLES_UNDER_TOLERANCE_DEG = {
    10: (80.00, 80.00, 79.92),
    20: (79.98, 80.01, 80.01),
    30: (80.02, 79.97, 80.02),
    40: (80.02, 80.02, 79.97),
    50: (79.96, 80.03, 80.03),
    60: (79.95, 80.04, 80.04),
    70: (80.04, 79.95, 80.04),
    80: (80.05, 80.05, 79.94),
    90: (79.93, 80.06, 80.06),
    100: (80.07, 79.92, 80.07),
}
#: Table 1's "Error Compensation" [deg], by tolerance [um] (000, Table 1; the 70 um row prints
#: +0.04 for the second angle where -0.04 belongs)
TABLE1_COMPENSATION_DEG = {
    10: (0.00, 0.00, 0.00),
    20: (-0.01, 0.01, 0.01),
    30: (0.02, -0.02, 0.02),
    40: (0.02, 0.02, -0.02),
    50: (-0.03, 0.03, 0.03),
    60: (-0.04, 0.04, 0.04),
    70: (0.04, 0.04, 0.04),
    80: (0.05, 0.05, -0.05),
    90: (-0.06, 0.06, 0.06),
    100: (0.07, -0.07, 0.07),
}
#: decimals Table 1 prints (000, Table 1: positions and angles to 0.01)
TABLE1_DECIMALS = 2

# --- paper 001: two 6-DOF arms, link by link ----------------------------------------------------

#: the six link dimensions surveyed, in the order of Tables 1-3 (001, Table 1's columns)
SERIAL_LINKS = ("d1", "a1", "a2", "a3", "d4", "d6")
#: nominal link dimensions [mm] (001, Table 1)
SERIAL_TABLE1_MM = {
    "abb_irb2600": {"d1": 445.0, "a1": 150.0, "a2": 700.0, "a3": 115.0, "d4": 795.0, "d6": 85.0},
    "kuka_kr6": {"d1": 335.0, "a1": 75.0, "a2": 270.0, "a3": 90.0, "d4": 295.0, "d6": 80.0},
}
#: the link whose tolerance sets the others by eq. (4), delta d_j = delta d_i d_j / d_i (001, eq. (4))
SERIAL_REFERENCE_LINK = "d1"
#: link tolerances [mm] (001, Table 2; three decimals; its first column, delta d1, is the
#: reference of eq. (4))
SERIAL_TABLE2_MM = {
    "abb_irb2600": {"d1": 0.25, "a1": 0.084, "a2": 0.393, "a3": 0.065, "d4": 0.447, "d6": 0.048},
    "kuka_kr6": {"d1": 0.167, "a1": 0.037, "a2": 0.135, "a3": 0.045, "d4": 0.147, "d6": 0.04},
}
#: survey points per robot (001, Section 3: "the survey is conducted at 12 randomly selected points")
SERIAL_POINTS = 12
#: samples per link: the tolerance range in 10,000 segments (001, Section 3: "10,001 possible
#: end-effector positions")
SERIAL_SAMPLES = 10_001
#: rows per robot, 12 points x 6 links x 10,001 (001, Section 3: "the dataset for analysis
#: comprises 720,072 entries")
SERIAL_ROWS = 720_072
#: the links by influence, most influential first (001, Section 3, after Fig. 3 for the ABB
#: "d4, a2, d1, a1, a3, and d6"; after Fig. 4 for the KUKA "d1, d4, a2, a3, a1, and d6")
SERIAL_RANKING = {
    "abb_irb2600": ("d4", "a2", "d1", "a1", "a3", "d6"),
    "kuka_kr6": ("d1", "d4", "a2", "a3", "a1", "d6"),
}
#: Table 3's joint values q1..q6 [rad], every row (001, Table 3)
TABLE3_Q_RAD = (1.57, 1.34, 1.75, 0.87, 0.18, 2.15)
#: Table 3's Px, Py [mm], every row (001, Table 3)
TABLE3_PX_PY_MM = (-11.504, 159.7782)
#: Table 3's first ten rows (d1 [mm], Pz [mm], Deviation [mm]) (001, Table 3, ABB IRB 2600)
TABLE3_ROWS_MM = (
    (444.75, 635.3439, 0.25),
    (444.7501, 635.344, 0.24995),
    (444.7501, 635.344, 0.2499),
    (444.7502, 635.3441, 0.24985),
    (444.7502, 635.3441, 0.2498),
    (444.7503, 635.3442, 0.24975),
    (444.7503, 635.3442, 0.2497),
    (444.7504, 635.3443, 0.24965),
    (444.7504, 635.3443, 0.2496),
    (444.7505, 635.3444, 0.24955),
)
#: decimals of Table 3's Pz (001, Table 3: "635.3439")
TABLE3_PZ_DECIMALS = 4

# --- paper 002: kinematic sensitivity of the revolute and prismatic Deltas -----------------------

#: points per side of the plane's grid (002, p. 228, Section IV: "calculated in 40 x 40 equally
#: distributed points through the plane"; the plane's height is not given)
SENSITIVITY_GRID = 40
#: the design study's range of each link length, +-10 % (002, p. 229, Section V: "a +-10%
#: tolerance for the length of the two links")
DESIGN_SPAN = 0.10
#: the two links of the design study, by actuation (002, p. 229, Section V: the prismatic robot's
#: "BC -or L- and CE -or c-" (Fig. 5), the revolute robot's "AB -or a- and BC -or b-" (Fig. 6))
DESIGN_LINKS = {"revolute": ("upper_arm", "lower_arm"), "prismatic": ("lower_arm", "platform_radius")}
#: the maps' trends, the sign of each index's change from the plane's centre to its edges, by
#: actuation (002, p. 229, Section IV: "In the center of workspace, manipulability of prismatic
#: Delta is at its maximum value, while the maximum of the manipulability of the revolute Delta
#: is in the edges" (Fig. 4(a), (b)); "the sensitivity of the prismatic Delta is high at the
#: center and as the distance from the center is increasing the sensitivity is reducing, while
#: the sensitivity of the revolute Delta is low at the center" (Fig. 4(c), (d)); the prismatic
#: weighted sensitivity's "total trend is similar" (Fig. 4(e)); the revolute one is "totally
#: different from other sensitivity indices" (Fig. 4(f)), a claim without a sign)
TRENDS = {
    "prismatic": {"manipulability": -1, "kinematic_sensitivity": -1, "weighted_sensitivity": -1},
    "revolute": {"manipulability": +1, "kinematic_sensitivity": +1},
}
#: the design study's trends, the sign of the kinematic sensitivity's change as each link grows
#: (002, p. 229, Section V: "increasing a leads to an increment in kinematic sensitivity, while
#: this trend is vise versa for the b" (Fig. 6); "increasing the length of the link L increases
#: the kinematic sensitivity of the robot, while the link c have a contrariwise effect" (Fig. 5))
DESIGN_TRENDS = {
    "revolute": {"upper_arm": +1, "lower_arm": -1},
    "prismatic": {"lower_arm": +1, "platform_radius": -1},
}
#: which way the paper's own Jacobian maps, by actuation (002, p. 227 after eq. (10), prismatic:
#: "J = J^-1 K" with J p_dot = K rho_dot (eq. (8)), joint rates to platform velocity; p. 228 after
#: eq. (17), revolute: "J = J^-1 K" with J theta_dot = K p_dot (eq. (15)), platform velocity to
#: joint rates)
JACOBIAN_DIRECTION = {"prismatic": "forward", "revolute": "inverse"}
