"""frametree: named frames joined by rigid transforms stored as unit dual quaternions.

The public API lives here; the modules behind it are private. See the README for the
conventions: Hamilton quaternions scalar first (w, x, y, z), active rotations, and
parent-first composition ``tf_c_a = tf_c_b * tf_b_a``.
"""

from ._lazy import lazy_getattr
from ._errors import (
    CycleError,
    DuplicateFrameError,
    ExtrapolationError,
    FrameHasChildrenError,
    FormatError,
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
from ._graph import JOINT_TYPES, FrameTree, Joint, Mimic, TransformCheck

__version__ = "0.1.0"

# The service and the client pull in FastAPI, uvicorn and httpx, plotting matplotlib, the
# formats their parsers (rosbags, an install extra); import them on first use so that
# ``import frametree`` and every CLI command stay quick, and a missing extra errors only
# when it is used. Saving, ``parse_frame`` and the schema need pydantic and ruamel, which
# a query on a plain scene file does not (``_scene._fast``).
_SCENE = ("SceneFile", "dumps_scene", "save_scene", "parse_frame", "parse_samples", "scene_json_schema")
_FORMATS = ("load_gltf", "save_gltf", "dumps_gltf", "TfSample", "read_tf_json", "load_tf_json",
            "dumps_tf_json", "save_tf_json", "load_tf_frames", "tree_from_tf", "read_rosbag", "load_rosbag",
            "load_urdf", "dumps_urdf", "save_urdf")
_LAZY = {"serve": "._service", "create_app": "._service", "Client": "._client", "Mirror": "._mirror",
         "AsyncClient": "._async_client", "MessageFilter": "._filter", "Stamped": "._filter",
         "Bus": "._bus", "BusMirror": "._bus",
         "plot_frames": "._plot",
         **dict.fromkeys(_FORMATS, "._formats"), **dict.fromkeys(_SCENE, "._scene")}


__getattr__ = lazy_getattr(__name__, _LAZY)


__all__ = [
    "Transform",
    "FrameTree",
    "Joint",
    "Mimic",
    "TransformCheck",
    "JOINT_TYPES",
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
    "plot_frames",
    *_FORMATS,
    "__version__",
]
