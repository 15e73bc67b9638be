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
  <xacro:dh_arm d="${[$(arg d1), 0, 0, $(arg d4), 0, $(arg d6)]}"
                a="${[$(arg a1), $(arg a2), $(arg a3), 0, 0, 0]}"
                alpha="${[-pi / 2, 0, -pi / 2, pi / 2, -pi / 2, 0]}"
                lower="${[radians(-170), radians(-190), radians(-210), radians(-185), radians(-120), radians(-170)]}"
                upper="${[radians(170), radians(45), radians(66), radians(185), radians(120), radians(530)]}"
                radius="0.035"/>
</robot>
