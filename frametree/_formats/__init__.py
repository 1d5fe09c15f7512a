"""Foreign formats: URDF robots, glTF 2.0 node hierarchies, ROS transforms (JSON, tf2 listings, bags),
Foxglove's MCAP files, rerun recordings.

Each module holds one format and uses only the public tree and transform types; none is
imported by ``import frametree`` until one of its functions is first used.
"""

from ._bag import load_rosbag, read_rosbag
from ._gltf import dumps_gltf, load_gltf, save_gltf
from ._mcap import load_mcap, read_mcap, save_mcap
from ._rerun import load_rrd, read_rrd, save_rrd
from ._urdf import dumps_urdf, load_urdf, save_urdf
from ._ros import TfSample, dumps_tf_json, load_tf_frames, load_tf_json, read_tf_json, save_tf_json, tree_from_tf

__all__ = ["load_gltf", "save_gltf", "dumps_gltf", "TfSample", "read_tf_json", "load_tf_json", "dumps_tf_json",
           "save_tf_json", "load_tf_frames", "tree_from_tf", "read_rosbag", "load_rosbag", "load_urdf",
           "dumps_urdf", "save_urdf", "read_mcap", "load_mcap", "save_mcap", "read_rrd",
           "load_rrd", "save_rrd"]
