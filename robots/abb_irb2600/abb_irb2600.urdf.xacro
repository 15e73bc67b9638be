<?xml version="1.0"?>
<!--
  ABB IRB 2600-20/1.65 as modelled in the serial-robot paper (deltatol); see README.md here.
  Standard DH: alpha = (-90, 0, -90, 90, -90, 0) deg, a = (a1, a2, a3, 0, 0, 0),
  d = (d1, 0, 0, d4, 0, d6), zero joint offsets. Arguments are lengths in metres.
  Joint limits: the ROS-Industrial description (abb_irb2600_support), mapped to this DH
  convention by q_dh = q_ros - (0, 90, 0, 0, 0, -180) deg.
-->
<robot name="abb_irb2600" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="../common/serial_dh.xacro"/>
  <xacro:arg name="d1" default="0.445"/>
  <xacro:arg name="a1" default="0.150"/>
  <xacro:arg name="a2" default="0.700"/>
  <xacro:arg name="a3" default="0.115"/>
  <xacro:arg name="d4" default="0.795"/>
  <xacro:arg name="d6" default="0.085"/>
  <xacro:dh_arm d="${[$(arg d1), 0, 0, $(arg d4), 0, $(arg d6)]}"
                a="${[$(arg a1), $(arg a2), $(arg a3), 0, 0, 0]}"
                alpha="${[-pi / 2, 0, -pi / 2, pi / 2, -pi / 2, 0]}"
                lower="${[-3.14159, -2.705 - pi / 2, -2.705, -6.981, -2.094, -6.981 + pi]}"
                upper="${[3.14159, 1.658 - pi / 2, 1.309, 6.981, 2.094, 6.981 + pi]}"
                radius="0.06"/>
</robot>
