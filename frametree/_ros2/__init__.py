"""ROS 2 over rmw_zenoh, with no ROS installed (the ``ros2`` extra: eclipse-zenoh 1.5 or later and
rosbags): ``Ros2Mirror`` follows a domain's ``/tf`` and ``/tf_static``, ``Ros2Publisher`` sends
frames on them. ``keys`` and ``codec`` hold the wire contract as pure functions.
"""

from .mirror import Ros2Mirror
from .publisher import Ros2Publisher

__all__ = ["Ros2Mirror", "Ros2Publisher"]
