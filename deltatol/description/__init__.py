"""Robot descriptions: xacro expanded without running code, ROS packages, URDF checks, loop
closures.
"""

from deltatol import _moved

__getattr__ = _moved.old_names(__name__, "models")  # the names of the 0.1 module, deprecated
