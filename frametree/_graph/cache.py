"""The cached root poses: each frame's pose in its anchor, kept fresh lazily.

A frame's cached pose is stamped with the tree version it was computed at and is valid
while no frame on its path to its anchor changed after that stamp (see ``tree``).
``world_of`` refreshes one path, O(depth); ``refresh_all`` every stale cache, level by
level with vectorised numpy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .. import _quaternion as q
from .common import _IDENTITY

if TYPE_CHECKING:
    from .store import FrameStore

__all__ = ["level_order", "refresh_all", "world_of"]


def world_of(tree: FrameStore, i: int) -> np.ndarray:
    """tf_anchor_i, refreshing stale caches on i's path to its anchor (O(depth))."""
    wstamp = tree._wstamp
    if wstamp[i] >= tree._version:
        return tree._world[i]
    parent, stamp, anchor = tree._parent, tree._stamp, tree._anchor
    chain = []  # i up to, not including, its anchor (whose cached pose is the identity)
    j = i
    while anchor[j] != j:
        chain.append(j)
        j = parent[j]
    newest = -1
    start = len(chain)  # chain[start:] have valid caches (start == len: compose from the anchor)
    for pos in range(len(chain) - 1, -1, -1):
        k = chain[pos]
        if stamp[k] > newest:
            newest = stamp[k]
        if wstamp[k] >= newest:
            start = pos
    world, local, version = tree._world, tree._local, tree._version
    for pos in range(start - 1, -1, -1):
        k = chain[pos]
        world[k] = q.dqmul(world[parent[k]], local[k])
        wstamp[k] = version
    for k in chain[start:]:
        wstamp[k] = version
    return world[i]


def level_order(tree: FrameStore) -> list[np.ndarray]:
    """The live frames' slots by depth (cached until the structure changes)."""
    if tree._levels is None:
        depth = tree._view(tree._depth)
        live = np.flatnonzero(depth >= 0)
        order = live[np.argsort(depth[live], kind="stable")]
        counts = np.bincount(depth[live])
        tree._levels = np.split(order, np.cumsum(counts)[:-1])
    return tree._levels


def refresh_all(tree: FrameStore) -> None:
    """Recompute every stale cached root pose, level by level (vectorised)."""
    levels = level_order(tree)
    parent = tree._view(tree._parent)
    world, local = tree._world, tree._local
    anchor = tree._view(tree._anchor)
    if levels:
        world[levels[0]] = _IDENTITY
    for ids in levels[1:]:
        world[ids] = q.dqmul(world[parent[ids]], local[ids])
        world[ids[anchor[ids] == ids]] = _IDENTITY  # dynamic frames anchor their subtrees
    tree._view(tree._wstamp)[:] = tree._version
