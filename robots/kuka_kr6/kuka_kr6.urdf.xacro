<?xml version="1.0"?>
<!--
  The serial-robot paper's "KUKA KR6" (deltatol); its dimensions are those of the
  KUKA KR 5 sixx R650 (see README.md here). Standard DH: alpha = (-90, 0, -90, 90, -90, 0)
  deg, a = (a1, a2, a3, 0, 0, 0), d = (d1, 0, 0, d4, 0, d6), zero joint offsets.
  Arguments are lengths in metres. Joint limits: the KR AGILUS sixx family's, as in the
  ROS-Industrial kr6r700sixx description, mapped to this DH convention by
  q_kuka = s * q_dh + o, s = (-1, 1, 1, -1, 1, -1), o = (0, 0, 90, 0, 0, 180) deg.
-->
<robot name="kuka_kr6" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="../common/serial_dh.xacro"/>
  <xacro:arg name="d1" default="0.335"/>
  <xacro:arg name="a1" default="0.075"/>
  <xacro:arg name="a2" default="0.270"/>
  <xacro:arg name="a3" default="0.090"/>
  <xacro:arg name="d4" default="0.295"/>
  <xacro:arg name="d6" default="0.080"/>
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
                lower="${[radians(-170), radians(-190), radians(-210), radians(-185), radians(-120), radians(-170)]}"
                upper="${[radians(170), radians(45), radians(66), radians(185), radians(120), radians(530)]}"
                radius="0.035"/>
</robot>
