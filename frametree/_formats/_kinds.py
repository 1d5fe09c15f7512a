"""Which reader takes a file, told by its name: one table for ``frametree import`` and for a
scene file's ``include:``; and the ``prefix=`` every loader takes.
"""

from __future__ import annotations

import os
from collections.abc import Callable

from .._errors import FrameTreeError
from .._graph import FrameTree
from .._graph.graft import prefix_problem, prefixed

__all__ = ["READERS", "SUFFIXES", "kind_of", "read_foreign", "with_prefix"]

#: File name endings and the kind of file they name (a folder is a bag).
SUFFIXES = {".urdf": "urdf", ".gltf": "gltf", ".glb": "gltf", ".json": "tf-json", ".bag": "bag", ".db3": "bag",
            ".mcap": "bag"}


def kind_of(path: str) -> str | None:
    """The kind of foreign file ``path`` is by its name (``"bag"`` for a folder), ``None`` if unknown."""
    return "bag" if os.path.isdir(path) else SUFFIXES.get(os.path.splitext(path)[1].lower())


def _readers() -> dict[str, Callable[..., FrameTree]]:
    from . import load_gltf, load_rosbag, load_tf_frames, load_tf_json, load_urdf

    return {"gltf": load_gltf, "tf-json": load_tf_json, "tf-frames": load_tf_frames, "bag": load_rosbag,
            "urdf": load_urdf}


#: The kinds of foreign file there are readers for.
READERS = ("gltf", "tf-json", "tf-frames", "bag", "urdf")


def read_foreign(path: str, kind: str, **options: object) -> FrameTree:
    """The tree of the foreign file ``path`` of ``kind`` (one of ``READERS``), read with ``options``."""
    return _readers()[kind](path, **options)


def with_prefix(tree_of: Callable[[], FrameTree], prefix: str) -> FrameTree:
    """``tree_of()`` with every frame and joint name prefixed; the prefix is checked first.

    Raises ``FrameTreeError`` for a prefix that breaks the frame-name rule, or a prefixed
    name that does (too long).
    """
    problem = prefix_problem(prefix)
    if problem is not None:
        raise FrameTreeError(problem)
    return prefixed(tree_of(), prefix)
