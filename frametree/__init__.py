"""frametree: named frames joined by rigid transforms stored as unit dual quaternions.

The public API lives here; the modules behind it are private. See the documentation's
conventions page: Hamilton quaternions scalar first (w, x, y, z), active rotations, and
parent-first composition ``tf_c_a = tf_c_b * tf_b_a``.
"""

from typing import TYPE_CHECKING

from ._lazy import lazy_getattr, public_dir
from ._errors import (
    CycleError,
    DuplicateFrameError,
    ExtrapolationError,
    FrameHasChildrenError,
    FormatError,
    IncludedFrameError,
    FrameTreeError,
    MissingExtraError,
    NoPathError,
    Problem,
    SceneChangedError,
    SceneError,
    TransformError,
    TransformTimeoutError,
    UnknownFrameError,
)
from ._scene import SCENE_VERSION, load_scene, loads_scene
from ._names import MAX_NAME_LENGTH, name_problem as frame_name_problem
from ._report import pose_report, transform_report
from ._transform import Transform
from ._graph import JOINT_TYPES, FrameTree, Joint, Mimic, TransformCheck, Twist, UncertainPose, pose_fusion
from ._geometry import Geometry, GeometryWarning, Inertial, Material

__version__ = "0.1.0"

# The service and the client pull in FastAPI, uvicorn and httpx, plotting matplotlib, the
# formats their parsers (rosbags, an install extra); import them on first use so that
# ``import frametree`` and every CLI command stay quick, and a missing extra errors only
# when it is used. Saving, ``parse_frame`` and the schema need pydantic and ruamel, which
# a query on a plain scene file does not (``_scene._fast``).
_SCENE = ("SceneFile", "dumps_scene", "save_scene", "parse_frame", "parse_samples", "scene_json_schema")
_FORMATS = ("load_gltf", "save_gltf", "dumps_gltf", "TfSample", "read_tf_json", "load_tf_json",
            "dumps_tf_json", "save_tf_json", "load_tf_frames", "tree_from_tf", "read_rosbag", "load_rosbag",
            "load_urdf", "dumps_urdf", "save_urdf", "read_mcap", "load_mcap", "save_mcap",
            "read_rrd", "load_rrd", "save_rrd")
_LAZY = {"serve": "._service", "create_app": "._service", "Client": "._client", "Mirror": "._mirror",
         "AsyncClient": "._async_client", "MessageFilter": "._filter", "Stamped": "._filter",
         "Bus": "._bus", "BusMirror": "._busmirror", "Ros2Mirror": "._ros2", "Ros2Publisher": "._ros2",
         "plot_frames": "._plot",
         **dict.fromkeys(_FORMATS, "._formats"), **dict.fromkeys(_SCENE, "._scene")}


__getattr__ = lazy_getattr(__name__, _LAZY)

if TYPE_CHECKING:  # the names above, for type checkers and the API reference (never run)
    from ._async_client import AsyncClient
    from ._bus import Bus
    from ._busmirror import BusMirror
    from ._client import Client
    from ._filter import MessageFilter, Stamped
    from ._formats import (TfSample, dumps_gltf, dumps_tf_json, dumps_urdf, load_gltf, load_mcap, load_rosbag,
                           load_rrd, load_tf_frames, load_tf_json, load_urdf, read_mcap, read_rosbag,
                           read_rrd, read_tf_json, save_gltf, save_mcap, save_rrd, save_tf_json, save_urdf,
                           tree_from_tf)
    from ._mirror import Mirror
    from ._plot import plot_frames
    from ._ros2 import Ros2Mirror, Ros2Publisher
    from ._scene._load import parse_frame
    from ._scene._models import scene_json_schema
    from ._scene._samples import parse_samples
    from ._scene._save import SceneFile, dumps_scene, save_scene
    from ._service import create_app, serve


__all__ = [
    "Transform",
    "FrameTree",
    "Joint",
    "Mimic",
    "TransformCheck",
    "JOINT_TYPES",
    "Twist",
    "UncertainPose",
    "pose_fusion",
    "Geometry",
    "GeometryWarning",
    "Inertial",
    "Material",
    "FrameTreeError",
    "TransformError",
    "UnknownFrameError",
    "DuplicateFrameError",
    "NoPathError",
    "CycleError",
    "FrameHasChildrenError",
    "ExtrapolationError",
    "TransformTimeoutError",
    "SceneChangedError",
    "SceneError",
    "FormatError",
    "IncludedFrameError",
    "MissingExtraError",
    "Problem",
    "load_scene",
    "loads_scene",
    "save_scene",
    "dumps_scene",
    "SceneFile",
    "parse_frame",
    "parse_samples",
    "scene_json_schema",
    "SCENE_VERSION",
    "MAX_NAME_LENGTH",
    "frame_name_problem",
    "pose_report",
    "transform_report",
    "serve",
    "create_app",
    "Client",
    "AsyncClient",
    "MessageFilter",
    "Stamped",
    "Mirror",
    "Bus",
    "BusMirror",
    "Ros2Mirror",
    "Ros2Publisher",
    "plot_frames",
    "load_gltf",
    "save_gltf",
    "dumps_gltf",
    "TfSample",
    "read_tf_json",
    "load_tf_json",
    "dumps_tf_json",
    "save_tf_json",
    "load_tf_frames",
    "tree_from_tf",
    "read_rosbag",
    "load_rosbag",
    "load_urdf",
    "dumps_urdf",
    "save_urdf",
    "read_mcap",
    "load_mcap",
    "save_mcap",
    "read_rrd",
    "load_rrd",
    "save_rrd",
    "__version__",
]

__dir__ = public_dir(__all__)
