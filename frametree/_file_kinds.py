"""The kinds of foreign file, told by their names: one table for ``frametree import`` and a
scene file's ``include:``. It imports no reader, so the command line can ask it on every
start (the readers are ``frametree._formats._kinds``'s).
"""

from __future__ import annotations

import os

__all__ = ["SUFFIXES", "kind_of"]

#: File name endings and the kind of file they name (a folder is a bag; an ``.mcap`` file, Foxglove's
#: transforms or ROS 2's, is read by the mcap reader, a bag folder's ``.mcap`` by rosbags).
SUFFIXES = {".urdf": "urdf", ".gltf": "gltf", ".glb": "gltf", ".json": "tf-json", ".bag": "bag", ".db3": "bag",
            ".mcap": "mcap", ".rrd": "rrd"}


def kind_of(path: str) -> str | None:
    """The kind of foreign file ``path`` is by its name (``"bag"`` for a folder), ``None`` if unknown."""
    return "bag" if os.path.isdir(path) else SUFFIXES.get(os.path.splitext(path)[1].lower())
