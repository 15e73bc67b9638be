<?xml version="1.0"?>
<!--
  A 6-DOF serial arm from standard Denavit-Hartenberg parameters (deltatol).
  Link k's transform is Rz(q_k + o_k) Tz(d_k) Tx(a_k) Rx(alpha_k) with joint offset o_k;
  in the URDF the fixed part Rz(o_k) Tz(d_k) Tx(a_k) Rx(alpha_k) becomes the origin of
  joint k+1 (or of the tool frame for k = 6), so the joint values are the DH joint
  variables q_k (zero offsets nominally).
  Lengths in metres, angles in radians.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <material name="deltatol_arm"><color rgba="0.95 0.55 0.15 1"/></material>
  <material name="deltatol_joint"><color rgba="0.15 0.15 0.18 1"/></material>

  <!-- Visual of a link whose next frame sits at (a, 0, d): a post along z and a beam along x. -->
  <xacro:macro name="dh_link" params="name a d radius">
    <link name="${name}">
      <visual>
        <geometry><sphere radius="${1.4 * radius}"/></geometry>
        <material name="deltatol_joint"/>
      </visual>
      <xacro:if value="${fabs(d) > 1e-9}">
        <visual>
          <origin xyz="0 0 ${d / 2}" rpy="0 0 0"/>
          <geometry><cylinder radius="${radius}" length="${fabs(d)}"/></geometry>
          <material name="deltatol_arm"/>
        </visual>
      </xacro:if>
      <xacro:if value="${fabs(a) > 1e-9}">
        <visual>
          <origin xyz="${a / 2} 0 ${d}" rpy="0 ${pi / 2} 0"/>
          <geometry><cylinder radius="${radius}" length="${fabs(a)}"/></geometry>
          <material name="deltatol_arm"/>
        </visual>
      </xacro:if>
    </link>
  </xacro:macro>

  <xacro:macro name="dh_joint" params="k parent a_prev d_prev alpha_prev offset_prev lower upper">
    <joint name="joint_${k}" type="revolute">
      <parent link="${parent}"/>
      <child link="link_${k}"/>
      <origin xyz="${a_prev * cos(offset_prev)} ${a_prev * sin(offset_prev)} ${d_prev}" rpy="${alpha_prev} 0 ${offset_prev}"/>
      <axis xyz="0 0 1"/>
      <limit lower="${lower}" upper="${upper}" effort="0" velocity="3"/>
    </joint>
  </xacro:macro>

  <!--
    The whole arm. `d`, `a`, `alpha`, `offset` are lists of six DH values; `lower`/`upper` are lists
    of six joint limits in the DH convention [rad]; `radius` sets the drawn link radius.
  -->
  <xacro:macro name="dh_arm" params="d a alpha offset lower upper radius">
    <link name="base_link">
      <visual>
        <origin xyz="0 0 0.01" rpy="0 0 0"/>
        <geometry><cylinder radius="${2.5 * radius}" length="0.02"/></geometry>
        <material name="deltatol_joint"/>
      </visual>
    </link>
    <joint name="joint_1" type="revolute">
      <parent link="base_link"/>
      <child link="link_1"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <axis xyz="0 0 1"/>
      <limit lower="${lower[0]}" upper="${upper[0]}" effort="0" velocity="3"/>
    </joint>
    <xacro:dh_link name="link_1" a="${a[0]}" d="${d[0]}" radius="${radius}"/>
    <xacro:dh_joint k="2" parent="link_1" a_prev="${a[0]}" d_prev="${d[0]}" alpha_prev="${alpha[0]}" offset_prev="${offset[0]}" lower="${lower[1]}" upper="${upper[1]}"/>
    <xacro:dh_link name="link_2" a="${a[1]}" d="${d[1]}" radius="${radius}"/>
    <xacro:dh_joint k="3" parent="link_2" a_prev="${a[1]}" d_prev="${d[1]}" alpha_prev="${alpha[1]}" offset_prev="${offset[1]}" lower="${lower[2]}" upper="${upper[2]}"/>
    <xacro:dh_link name="link_3" a="${a[2]}" d="${d[2]}" radius="${radius}"/>
    <xacro:dh_joint k="4" parent="link_3" a_prev="${a[2]}" d_prev="${d[2]}" alpha_prev="${alpha[2]}" offset_prev="${offset[2]}" lower="${lower[3]}" upper="${upper[3]}"/>
    <xacro:dh_link name="link_4" a="${a[3]}" d="${d[3]}" radius="${radius}"/>
    <xacro:dh_joint k="5" parent="link_4" a_prev="${a[3]}" d_prev="${d[3]}" alpha_prev="${alpha[3]}" offset_prev="${offset[3]}" lower="${lower[4]}" upper="${upper[4]}"/>
    <xacro:dh_link name="link_5" a="${a[4]}" d="${d[4]}" radius="${radius}"/>
    <xacro:dh_joint k="6" parent="link_5" a_prev="${a[4]}" d_prev="${d[4]}" alpha_prev="${alpha[4]}" offset_prev="${offset[4]}" lower="${lower[5]}" upper="${upper[5]}"/>
    <xacro:dh_link name="link_6" a="${a[5]}" d="${d[5]}" radius="${0.6 * radius}"/>
    <!-- The flange: DH frame 6. -->
    <link name="tool0"/>
    <joint name="tool0_fixed" type="fixed">
      <parent link="link_6"/>
      <child link="tool0"/>
      <origin xyz="${a[5] * cos(offset[5])} ${a[5] * sin(offset[5])} ${d[5]}" rpy="${alpha[5]} 0 ${offset[5]}"/>
    </joint>
  </xacro:macro>
</robot>
