<?xml version="1.0"?>
<!--
  Building blocks shared by the bundled Delta robots (deltatol).

  Kinematic structure of one leg (the loop is cut at the platform):
    actuator (revolute hip or prismatic slider) -> input link carrying an elbow bar
    -> two rods, each hung on a universal joint (swing about the leg's tangent axis,
       then tilt about the rod's local x) and pointing along its local -z.
  The platform hangs on the end of rod "a" of leg 1 through a ball joint made of
  three revolute joints (y, x, z). Every other rod end is closed on the platform by a
  point-contact loop closure: frame closedloop<N>_A on the rod end, frame
  closedloop<N>_B on the platform, declared by a <loop_closure> element.
  Units: metres and radians.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">

  <xacro:property name="passive_limit" value="${pi}"/>
  <xacro:property name="rod_radius" value="0.006"/>

  <material name="deltatol_grey"><color rgba="0.55 0.57 0.60 1"/></material>
  <material name="deltatol_blue"><color rgba="0.20 0.45 0.80 1"/></material>
  <material name="deltatol_orange"><color rgba="0.95 0.55 0.15 1"/></material>
  <material name="deltatol_dark"><color rgba="0.15 0.15 0.18 1"/></material>

  <!-- A massless link used between the revolute joints of a universal or ball joint. -->
  <xacro:macro name="dummy_link" params="name">
    <link name="${name}"/>
  </xacro:macro>

  <xacro:macro name="passive_revolute" params="name parent child xyz axis">
    <joint name="${name}" type="revolute">
      <parent link="${parent}"/>
      <child link="${child}"/>
      <origin xyz="${xyz}" rpy="0 0 0"/>
      <axis xyz="${axis}"/>
      <limit lower="${-passive_limit}" upper="${passive_limit}" effort="0" velocity="10"/>
    </joint>
  </xacro:macro>

  <!--
    One rod of a parallelogram: universal joint at `xyz` of `parent` (axes y then x),
    rod link along -z of length `length`, and a marker link `${name}_end` at its far end.
  -->
  <xacro:macro name="rod" params="name parent xyz length">
    <xacro:passive_revolute name="${name}_swing" parent="${parent}" child="${name}_gimbal"
                            xyz="${xyz}" axis="0 1 0"/>
    <xacro:dummy_link name="${name}_gimbal"/>
    <xacro:passive_revolute name="${name}_tilt" parent="${name}_gimbal" child="${name}"
                            xyz="0 0 0" axis="1 0 0"/>
    <link name="${name}">
      <visual>
        <origin xyz="0 0 ${-length / 2}" rpy="0 0 0"/>
        <geometry><cylinder radius="${rod_radius}" length="${length}"/></geometry>
        <material name="deltatol_grey"/>
      </visual>
      <visual>
        <origin xyz="0 0 0" rpy="0 0 0"/>
        <geometry><sphere radius="${1.8 * rod_radius}"/></geometry>
        <material name="deltatol_dark"/>
      </visual>
    </link>
    <link name="${name}_end">
      <visual>
        <geometry><sphere radius="${1.8 * rod_radius}"/></geometry>
        <material name="deltatol_dark"/>
      </visual>
    </link>
    <joint name="${name}_end_fixed" type="fixed">
      <parent link="${name}"/>
      <child link="${name}_end"/>
      <origin xyz="0 0 ${-length}" rpy="0 0 0"/>
    </joint>
  </xacro:macro>

  <!--
    Both rods of leg `i`, hung at `elbow_x` along the input link's x axis and at
    +-spacing/2 along its y axis.
  -->
  <xacro:macro name="parallelogram" params="i parent elbow_x spacing length_a length_b">
    <xacro:rod name="rod_${i}a" parent="${parent}" xyz="${elbow_x} ${spacing / 2} 0" length="${length_a}"/>
    <xacro:rod name="rod_${i}b" parent="${parent}" xyz="${elbow_x} ${-spacing / 2} 0" length="${length_b}"/>
  </xacro:macro>

  <!--
    The platform, hung on rod_1a's end by a three-revolute ball joint. Leg 1 lies at
    angle 0, so rod_1a's platform point is (platform_radius_1, spacing/2, 0).
    Axis order y, x, z: the ball's rotation undoes the rod's, Ry(psi) Rx(alpha) with psi
    the rod's tilt in the leg plane, and in this order the middle angle obeys
    |sin b| = |sin alpha cos psi| <= |sin alpha|, so the gimbal singularity (b = 90 deg)
    needs a rod tilted 90 deg out of its leg plane, never the case; the x, y, z order
    would be singular whenever the rod is horizontal in its leg plane.
  -->
  <xacro:macro name="platform" params="radius_1 spacing radius_visual">
    <xacro:passive_revolute name="ball_y" parent="rod_1a_end" child="ball_gimbal_1" xyz="0 0 0" axis="0 1 0"/>
    <xacro:dummy_link name="ball_gimbal_1"/>
    <xacro:passive_revolute name="ball_x" parent="ball_gimbal_1" child="ball_gimbal_2" xyz="0 0 0" axis="1 0 0"/>
    <xacro:dummy_link name="ball_gimbal_2"/>
    <xacro:passive_revolute name="ball_z" parent="ball_gimbal_2" child="platform_mount" xyz="0 0 0" axis="0 0 1"/>
    <xacro:dummy_link name="platform_mount"/>
    <joint name="platform_fixed" type="fixed">
      <parent link="platform_mount"/>
      <child link="platform"/>
      <origin xyz="${-radius_1} ${-spacing / 2} 0" rpy="0 0 0"/>
    </joint>
    <link name="platform">
      <visual>
        <origin xyz="0 0 0" rpy="0 0 0"/>
        <geometry><cylinder radius="${radius_visual}" length="0.01"/></geometry>
        <material name="deltatol_orange"/>
      </visual>
    </link>
    <!-- The tool point: the platform centre. -->
    <link name="tool0"/>
    <joint name="tool0_fixed" type="fixed">
      <parent link="platform"/>
      <child link="tool0"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
    </joint>
  </xacro:macro>

  <!-- The platform half of closure N: a marker frame on the platform. -->
  <xacro:macro name="closure" params="n rod platform_xyz">
    <link name="closedloop${n}_A"/>
    <joint name="closedloop${n}_A_fixed" type="fixed">
      <parent link="${rod}_end"/>
      <child link="closedloop${n}_A"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
    </joint>
    <link name="closedloop${n}_B"/>
    <joint name="closedloop${n}_B_fixed" type="fixed">
      <parent link="platform"/>
      <child link="closedloop${n}_B"/>
      <origin xyz="${platform_xyz}" rpy="0 0 0"/>
    </joint>
    <loop_closure name="closedloop${n}" type="point" frame_a="closedloop${n}_A" frame_b="closedloop${n}_B"/>
  </xacro:macro>

  <!-- Closures of leg i at angle phi (rods a and b), numbered n_a and n_b. -->
  <xacro:macro name="leg_closures" params="i phi radius spacing n_a n_b">
    <xacro:closure n="${n_a}" rod="rod_${i}a"
        platform_xyz="${radius * cos(phi) - spacing / 2 * sin(phi)} ${radius * sin(phi) + spacing / 2 * cos(phi)} 0"/>
    <xacro:closure n="${n_b}" rod="rod_${i}b"
        platform_xyz="${radius * cos(phi) + spacing / 2 * sin(phi)} ${radius * sin(phi) - spacing / 2 * cos(phi)} 0"/>
  </xacro:macro>

  <xacro:macro name="actuator_transmission" params="joint">
    <transmission name="${joint}_transmission">
      <type>transmission_interface/SimpleTransmission</type>
      <joint name="${joint}"><hardwareInterface>hardware_interface/PositionJointInterface</hardwareInterface></joint>
      <actuator name="${joint}_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
    </transmission>
  </xacro:macro>
</robot>
