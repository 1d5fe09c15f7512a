"""Foreign formats: glTF 2.0 node hierarchies, ROS transforms (JSON, tf2 listings, bags)."""

from ._gltf import dumps_gltf, load_gltf, save_gltf

__all__ = ["dumps_gltf", "load_gltf", "save_gltf"]
