"""Many frames' poses at once: the batched path of ``FrameTree.poses``.

Static paths come from the cached root poses (``cache``), refreshed level by level
with vectorised numpy when many are stale; paths with dynamic edges go through ``timed``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import _quaternion as q
from .._errors import NoPathError
from .._transform import Transform
from . import cache, timed

if TYPE_CHECKING:
    from .store import FrameStore

__all__ = ["poses"]


def poses(tree: FrameStore, frames: Iterable[str] | None, relative_to: str, at: Any) -> Transform | list[Transform]:
    """``FrameTree.poses``: ``tf_ref_frame`` for many frames at once."""
    if frames is None:
        names = list(tree._index)
        ids = np.fromiter(tree._index.values(), dtype=np.int64, count=len(names))
    else:
        names = list(frames)
        ids = tree._ids(names)
    r = tree._id(relative_to)
    if len(ids) == 0:
        many = at is not None and not timed.times_of(at)[1]
        return [] if many else Transform._wrap(np.zeros((0, 8)))
    roots = tree._view(tree._root)[ids]
    if np.any(roots != tree._root[r]):
        bad = int(np.flatnonzero(roots != tree._root[r])[0])
        raise NoPathError(names[bad], relative_to,
                          (tree._names[roots[bad]], tree._names[tree._root[r]]))
    anchors = tree._view(tree._anchor)[ids]
    if at is not None or np.any(anchors != tree._anchor[r]):
        return timed.poses(tree, ids.tolist(), names, r, relative_to, at)
    if 16 * len(ids) < len(tree._index):  # few frames: walk their paths alone
        world = np.array([cache.world_of(tree, int(i)) for i in ids])
    else:
        if np.any(tree._view(tree._wstamp)[ids] < tree._version):
            cache.refresh_all(tree)
        world = tree._world[ids]
    return Transform._wrap(q.dqmul_conj_first(cache.world_of(tree, r), world))
