"""The reader of each kind of foreign file (``frametree import`` and a scene file's
``include:``; the kinds by file name are ``frametree._file_kinds``'s, which loads none of
them), and the ``prefix=`` every loader takes.
"""

from __future__ import annotations

from collections.abc import Callable

from .._errors import FrameTreeError
from .._file_kinds import SUFFIXES, kind_of
from .._graph import FrameTree
from .._graph.graft import prefix_problem, prefixed

__all__ = ["READERS", "SUFFIXES", "kind_of", "read_foreign", "with_prefix"]


def _readers() -> dict[str, Callable[..., FrameTree]]:
    from . import load_gltf, load_mcap, load_rosbag, load_rrd, load_tf_frames, load_tf_json, load_urdf

    return {"gltf": load_gltf, "tf-json": load_tf_json, "tf-frames": load_tf_frames, "bag": load_rosbag,
            "mcap": load_mcap, "rrd": load_rrd, "urdf": load_urdf}


#: The kinds of foreign file there are readers for.
READERS = ("gltf", "tf-json", "tf-frames", "bag", "mcap", "rrd", "urdf")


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
