"""The frame graph: ``FrameTree`` and what it holds per frame.

``tree`` is the graph and its cached static queries; ``history`` the stamped samples of
a dynamic frame's edge; ``joints`` the joints whose positions move an edge; ``timed`` the queries at a time over paths with dynamic edges;
``check`` whether a pose can be answered (``can_transform``).
"""

from .check import TransformCheck
from .joint import JOINT_TYPES, Joint, Mimic
from .tree import FrameTree
from .covariance import UncertainPose, pose_fusion
from .velocity import Twist

__all__ = ["FrameTree", "TransformCheck", "Joint", "Mimic", "JOINT_TYPES", "Twist", "UncertainPose", "pose_fusion"]
