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
  <xacro:arg name="twist_1" default="-1.5707963267948966"/>
  <xacro:arg name="twist_2" default="0.0"/>
  <xacro:arg name="twist_3" default="-1.5707963267948966"/>
  <xacro:arg name="twist_4" default="1.5707963267948966"/>
  <xacro:arg name="twist_5" default="-1.5707963267948966"/>
  <xacro:arg name="twist_6" default="0.0"/>
  <xacro:arg name="offset_1" default="0.0"/>
  <xacro:arg name="offset_2" default="0.0"/>
  <xacro:arg name="offset_3" default="0.0"/>
  <xacro:arg name="offset_4" default="0.0"/>
  <xacro:arg name="offset_5" default="0.0"/>
  <xacro:arg name="offset_6" default="0.0"/>
  <!-- twist angles and joint offsets [rad]: the serial-robot paper's "future work" errors -->
  <deltatol_parameter name="twist_1" kind="angle"/>
  <deltatol_parameter name="twist_2" kind="angle"/>
  <deltatol_parameter name="twist_3" kind="angle"/>
  <deltatol_parameter name="twist_4" kind="angle"/>
  <deltatol_parameter name="twist_5" kind="angle"/>
  <deltatol_parameter name="twist_6" kind="angle"/>
  <deltatol_parameter name="offset_1" kind="angle"/>
  <deltatol_parameter name="offset_2" kind="angle"/>
  <deltatol_parameter name="offset_3" kind="angle"/>
  <deltatol_parameter name="offset_4" kind="angle"/>
  <deltatol_parameter name="offset_5" kind="angle"/>
  <deltatol_parameter name="offset_6" kind="angle"/>
  <xacro:dh_arm d="${[$(arg d1), 0, 0, $(arg d4), 0, $(arg d6)]}"
                a="${[$(arg a1), $(arg a2), $(arg a3), 0, 0, 0]}"
                alpha="${[$(arg twist_1), $(arg twist_2), $(arg twist_3), $(arg twist_4), $(arg twist_5), $(arg twist_6)]}"
                offset="${[$(arg offset_1), $(arg offset_2), $(arg offset_3), $(arg offset_4), $(arg offset_5), $(arg offset_6)]}"
                lower="${[-3.14159, -2.705 - pi / 2, -2.705, -6.981, -2.094, -6.981 + pi]}"
                upper="${[3.14159, 1.658 - pi / 2, 1.309, 6.981, 2.094, 6.981 + pi]}"
                radius="0.06"/>
</robot>
