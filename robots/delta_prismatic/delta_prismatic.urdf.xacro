<?xml version="1.0"?>
<!--
  Prismatic-input (linear) 3-DOF Delta robot of the sensitivity paper (deltatol).
  Three vertical actuated sliders at 0, 120, 240 degrees about z. The paper gives no
  dimensions; the defaults are the Kossel Mini delta printer's, as in Marlin's example
  configuration: diagonal rod 215 mm, smooth-rod offset 145 mm minus carriage offset
  19.5 mm = rail radius 125.5 mm, effector offset (platform radius) 19.9 mm.
  Slider travel 0 to 0.4 m along z. Every argument is a length in metres; the slider travel
  `slider_lower`, `slider_upper` (signed positions along the rails, kind "offset") sets the
  limits of all three sliders and is not geometry (deltatol refuses to tolerance it).
-->
<robot name="delta_prismatic" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="../common/delta_legs.xacro"/>

  <xacro:arg name="rail_radius" default="0.1255"/>
  <xacro:arg name="platform_radius" default="0.0199"/>
  <xacro:arg name="lower_arm" default="0.215"/>
  <xacro:arg name="rod_spacing" default="0.05"/>
  <xacro:arg name="rail_radius_1" default="$(arg rail_radius)"/>
  <xacro:arg name="rail_radius_2" default="$(arg rail_radius)"/>
  <xacro:arg name="rail_radius_3" default="$(arg rail_radius)"/>
  <xacro:arg name="platform_radius_1" default="$(arg platform_radius)"/>
  <xacro:arg name="platform_radius_2" default="$(arg platform_radius)"/>
  <xacro:arg name="platform_radius_3" default="$(arg platform_radius)"/>
  <xacro:arg name="lower_arm_1" default="$(arg lower_arm)"/>
  <xacro:arg name="lower_arm_2" default="$(arg lower_arm)"/>
  <xacro:arg name="lower_arm_3" default="$(arg lower_arm)"/>
  <xacro:arg name="lower_arm_1a" default="$(arg lower_arm_1)"/>
  <xacro:arg name="lower_arm_1b" default="$(arg lower_arm_1)"/>
  <xacro:arg name="lower_arm_2a" default="$(arg lower_arm_2)"/>
  <xacro:arg name="lower_arm_2b" default="$(arg lower_arm_2)"/>
  <xacro:arg name="lower_arm_3a" default="$(arg lower_arm_3)"/>
  <xacro:arg name="lower_arm_3b" default="$(arg lower_arm_3)"/>
  <!-- slider travel along the rails [m] -->
  <xacro:arg name="slider_lower" default="0.0"/>
  <xacro:arg name="slider_upper" default="0.4"/>
  <deltatol_parameter name="slider_lower" kind="offset" role="limit"/>
  <deltatol_parameter name="slider_upper" kind="offset" role="limit"/>

  <xacro:property name="spacing" value="$(arg rod_spacing)"/>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="${$(arg rail_radius) * 1.2}" length="0.01"/></geometry>
      <material name="deltatol_blue"/>
    </visual>
  </link>

  <xacro:macro name="prismatic_leg" params="i phi radius rod_a rod_b">
    <link name="rail_${i}">
      <visual>
        <origin xyz="0.012 0 0.2" rpy="0 0 0"/>
        <geometry><box size="0.01 0.02 0.4"/></geometry>
        <material name="deltatol_dark"/>
      </visual>
    </link>
    <joint name="rail_${i}_fixed" type="fixed">
      <parent link="base_link"/>
      <child link="rail_${i}"/>
      <origin xyz="${radius * cos(phi)} ${radius * sin(phi)} 0" rpy="0 0 ${phi}"/>
    </joint>
    <joint name="slider_${i}" type="prismatic">
      <parent link="rail_${i}"/>
      <child link="carriage_${i}"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <axis xyz="0 0 1"/>
      <limit lower="$(arg slider_lower)" upper="$(arg slider_upper)" effort="100" velocity="1"/>
    </joint>
    <link name="carriage_${i}">
      <visual>
        <origin xyz="0 0 0" rpy="0 0 0"/>
        <geometry><box size="0.015 ${spacing} 0.03"/></geometry>
        <material name="deltatol_orange"/>
      </visual>
    </link>
    <xacro:parallelogram i="${i}" parent="carriage_${i}" elbow_x="0" spacing="${spacing}"
                         length_a="${rod_a}" length_b="${rod_b}"/>
    <xacro:actuator_transmission joint="slider_${i}"/>
  </xacro:macro>

  <xacro:prismatic_leg i="1" phi="0" radius="$(arg rail_radius_1)"
                       rod_a="$(arg lower_arm_1a)" rod_b="$(arg lower_arm_1b)"/>
  <xacro:prismatic_leg i="2" phi="${2 * pi / 3}" radius="$(arg rail_radius_2)"
                       rod_a="$(arg lower_arm_2a)" rod_b="$(arg lower_arm_2b)"/>
  <xacro:prismatic_leg i="3" phi="${4 * pi / 3}" radius="$(arg rail_radius_3)"
                       rod_a="$(arg lower_arm_3a)" rod_b="$(arg lower_arm_3b)"/>

  <xacro:platform radius_1="$(arg platform_radius_1)" spacing="${spacing}" radius_visual="$(arg platform_radius)"/>
  <xacro:closure n="1" rod="rod_1b" platform_xyz="$(arg platform_radius_1) ${-spacing / 2} 0"/>
  <xacro:leg_closures i="2" phi="${2 * pi / 3}" radius="$(arg platform_radius_2)" spacing="${spacing}" n_a="2" n_b="3"/>
  <xacro:leg_closures i="3" phi="${4 * pi / 3}" radius="$(arg platform_radius_3)" spacing="${spacing}" n_a="4" n_b="5"/>
</robot>
