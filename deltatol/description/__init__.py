"""Robot descriptions: xacro expanded without running code, ROS packages, URDF checks, loop
closures.
"""
