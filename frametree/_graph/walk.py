"""Walking a path edge by edge at stacks of times: what velocities and covariances share.

``timed`` composes poses anchor by anchor from cached stretches; a twist or a covariance
needs every edge on its own, so these walk the path frame by frame instead.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .timed import _edges, _times

if TYPE_CHECKING:
    from .store import FrameStore

__all__ = ["edge_at", "sides", "times_on"]


def sides(tree: FrameStore, i: int, r: int) -> tuple[int, list[int], list[int]]:
    """``(c, below_i, below_r)``: the lowest common ancestor of ``i`` and ``r`` (same root) and
    the frames below it down to each, top-down (each the child of the one before)."""
    up, down = [i], [r]
    depth, parent = tree._depth, tree._parent
    while depth[up[-1]] > depth[down[-1]]:
        up.append(parent[up[-1]])
    while depth[down[-1]] > depth[up[-1]]:
        down.append(parent[down[-1]])
    while up[-1] != down[-1]:
        up.append(parent[up[-1]])
        down.append(parent[down[-1]])
    return up[-1], up[-2::-1], down[-2::-1]


def times_on(tree: FrameStore, i: int, r: int, at: Any) -> tuple[list[int], list[int], np.ndarray, bool]:
    """The two sides of the path from ``r`` to ``i`` (``sides``), the times ``at`` asks for and
    whether that was one time, checked as ``pose`` checks them (``NoPathError``,
    ``ExtrapolationError``; ``None``: the latest common time; one arbitrary time on a static path)."""
    names = tree._names
    _edges(tree, [i], r, [names[i]], names[r])  # no path: NoPathError, as pose raises it
    _, side_i, side_r = sides(tree, i, r)
    moving = [d for d in (*side_i, *side_r) if d in tree._dynamic]
    times, single = _times(tree, moving, at, "at")
    return side_i, side_r, np.zeros(1) if times is None else times, single


def edge_at(tree: FrameStore, x: int, times: np.ndarray) -> np.ndarray:
    """Frame ``x``'s edge ``tf_parent_x`` at each of ``times`` (checked), ``(N, 8)``."""
    history = tree._dynamic.get(x)
    if history is None:
        return np.broadcast_to(tree._local[x], (len(times), 8))
    return np.ascontiguousarray(history.values(times).T)
