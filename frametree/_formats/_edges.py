"""Samples and edges in bulk: one Transform call for many, not one per frame.

Building or reading a ``Transform`` costs microseconds of checks each time; a file with
100 000 frames makes them all at once instead.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

from .._transform import Transform
from .._tree import FrameTree

__all__ = ["Edge", "edges_of", "transforms_of"]


class Edge(NamedTuple):
    """A frame's edge as plain numbers: ``tf_parent_child``, its rotation ``(x, y, z, w)``."""

    parent: str
    child: str
    translation: list[float]
    rotation_xyzw: list[float]


def edges_of(tree: FrameTree) -> list[Edge]:
    """Every non-root frame's edge, in the tree's order."""
    frames = [name for name in tree if tree.parent(name) is not None]
    if not frames:
        return []
    stack = Transform.concatenate([tree.transform(name) for name in frames])
    return [Edge(tree.parent(name), name, t, r)  # type: ignore[arg-type]  # not a root
            for name, t, r in zip(frames, stack.translation.tolist(), stack.as_quaternion(order="xyzw").tolist())]


def transforms_of(translations: Sequence[Sequence[float]], rotations_xyzw: Sequence[Sequence[float]]) -> list[Transform]:
    """One ``Transform`` per (translation, rotation ``x, y, z, w``) pair, made in one call."""
    if not translations:
        return []
    return list(Transform.from_quaternion(rotations_xyzw, order="xyzw", translation=translations))
