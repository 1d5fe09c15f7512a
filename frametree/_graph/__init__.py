"""The frame graph: ``FrameTree`` and what it holds per frame.

``tree`` is the graph and its cached static queries; ``history`` the stamped samples of
a dynamic frame's edge; ``joints`` the joints whose positions move an edge; ``timed`` the queries at a time over paths with dynamic edges.
"""

from .joints import JOINT_TYPES, Joint, Mimic
from .tree import FrameTree
from .covariance import UncertainPose, pose_fusion
from .velocity import Twist

__all__ = ["FrameTree", "Joint", "Mimic", "JOINT_TYPES", "Twist", "UncertainPose", "pose_fusion"]
