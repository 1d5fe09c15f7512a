"""frametree: named frames joined by rigid transforms stored as unit dual quaternions.

The public API lives here; the modules behind it are private. See the README for the
conventions: Hamilton quaternions scalar first (w, x, y, z), active rotations, and
parent-first composition ``tf_c_a = tf_c_b * tf_b_a``.
"""

from ._errors import (
    CycleError,
    DuplicateFrameError,
    FrameHasChildrenError,
    FrameTreeError,
    NoPathError,
    Problem,
    SceneError,
    TransformError,
    UnknownFrameError,
)
from ._transform import Transform
from ._tree import FrameTree

__version__ = "0.1.0"

__all__ = [
    "Transform",
    "FrameTree",
    "FrameTreeError",
    "TransformError",
    "UnknownFrameError",
    "DuplicateFrameError",
    "NoPathError",
    "CycleError",
    "FrameHasChildrenError",
    "SceneError",
    "Problem",
    "__version__",
]
