"""What every part of ``FrameTree`` reads: ``FrameStore``, the frames' storage.

The tree's parts (``build``, ``cache``, ``check``, ``many``, ``timed``, ``walk``, ``velocity``)
are functions of this storage, typed against ``FrameStore``, so they import it and not the
tree: imports point one way, from ``tree`` to its parts to here.

Each frame has a *slot*, an integer index into parallel storage:

* ``_names[i]`` and ``_index[name]``, the slot's frame and back (a freed slot's name is
  ``None``; freed slots are reused from ``_free``);
* ``_parent``, ``_depth``, ``_root`` and ``_anchor`` (the nearest root or dynamic frame at
  or above), ``array("q")`` of slots;
* ``_local[i]``, the edge ``tf_parent_child`` as a dual quaternion, and ``_world[i]``, the
  frame's cached pose in its anchor's frame, valid from version ``_wstamp[i]`` while no
  frame above changed (``_stamp``, the version of each frame's last own change);
* ``_dynamic``, the ``EdgeHistory`` of each dynamic frame (a ``JointHistory`` for a moving
  joint), ``_joints``, the joints, and ``_covariances``, the covariances of edges and samples;
* ``_graph``, the ``Structure`` of children and metadata, the graph of record;
* ``_paths``, the moving edges between two frames, kept while the version is ``_paths_version``.
"""

from __future__ import annotations

import difflib
from array import array
from collections.abc import Iterable
from typing import Any

import numpy as np

from .._errors import UnknownFrameError
from .common import _seconds
from .history import EdgeHistory
from .covtable import CovarianceTable
from .joint import JointTable
from .jointhistory import JointHistory
from .structure import Structure

__all__ = ["FrameStore"]


class FrameStore:
    """The storage of a ``FrameTree``'s frames, and the slot and name look-ups over it."""

    def __init__(self, *, length_unit: str, history: float | None, extrapolation: float,
                 jump_back: float | None) -> None:
        self.length_unit = length_unit
        self.history = None if history is None else _seconds(history, "history")
        self.jump_back = None if jump_back is None else _seconds(jump_back, "jump_back")
        self.extrapolation = _seconds(extrapolation, "extrapolation")
        self._graph = Structure()
        self._index: dict[str, int] = {}
        self._names: list[str | None] = []
        self._parent = array("q")
        self._depth = array("q")
        self._root = array("q")
        self._anchor = array("q")  # the nearest root or dynamic frame at or above each frame
        self._dynamic: dict[int, EdgeHistory | JointHistory] = {}  # slot -> history, for dynamic frames and joints
        self._joints = JointTable()  # joints, their origins and names, for joint frames
        self._covariances = CovarianceTable()  # edges' and samples' covariances, where given
        self._stamp = array("q")  # version at which the frame's own record last changed
        self._wstamp = array("q")  # version at which its cached root pose was known good
        self._local = np.zeros((0, 8))
        self._world = np.zeros((0, 8))
        self._free: list[int] = []
        self._version = 0
        self._levels: list[np.ndarray] | None = None  # slots by depth, for refreshing every cache
        self._paths: dict[tuple[int, int], tuple[list[list[int]], list[int]]] = {}  # (frame, reference) -> timed.path_of
        self._paths_version = -1  # ... as they were at this version

    def _bump(self) -> int:
        self._version += 1
        return self._version

    def _slot(self) -> int:
        if self._free:
            return self._free.pop()
        i = len(self._names)
        if i == len(self._local):
            grow = max(16, i)
            self._local = np.concatenate([self._local, np.zeros((grow, 8))])
            self._world = np.concatenate([self._world, np.zeros((grow, 8))])
        self._names.append(None)
        for arr in (self._parent, self._depth, self._root, self._anchor, self._stamp, self._wstamp):
            arr.append(0)
        return i

    def _id(self, name: str) -> int:
        try:
            return self._index[name]
        except (KeyError, TypeError):
            raise self._unknown(name) from None

    def _unknown(self, name: Any) -> UnknownFrameError:
        """The error for a name the tree lacks, with the nearest name when there is one."""
        hint = ""
        if isinstance(name, str) and len(self._index) <= 10_000:  # difflib is O(frames)
            close = difflib.get_close_matches(name, self._index, n=1, cutoff=0.75)
            if close:
                hint = f" (did you mean {close[0]!r}?)"
        return UnknownFrameError(name, f"unknown frame {name!r}{hint}")

    def _ids(self, names: Iterable[str]) -> np.ndarray:
        index = self._index
        try:
            return np.fromiter((index[n] for n in names), dtype=np.int64)
        except (KeyError, TypeError):
            missing = next(n for n in names if not isinstance(n, str) or n not in index)
            raise self._unknown(missing) from None

    def _view(self, arr: array) -> np.ndarray:
        return np.frombuffer(arr, dtype=np.int64) if len(arr) else np.zeros(0, dtype=np.int64)
