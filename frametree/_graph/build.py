"""``FrameTree.from_frames``: a whole tree from parallel lists, in O(N)."""

from __future__ import annotations

from array import array
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .._errors import CycleError, DuplicateFrameError, FrameTreeError, TransformError, UnknownFrameError
from .._transform import Transform
from .structure import Structure
from .common import _ALWAYS, _IDENTITY, _ROOT, _clean_metadata, _is_identity, _single

if TYPE_CHECKING:
    from .tree import FrameTree

__all__ = ["from_frames"]


def from_frames(cls: type[FrameTree], names: Sequence[str], parents: Sequence[str | None],
                transforms: Transform | Sequence[Transform | None] | None,
                metadata: Sequence[Mapping[str, Any] | None] | None, length_unit: str) -> FrameTree:
    """The tree ``cls.from_frames`` documents; ``names`` are checked names already."""
    n = len(names)
    if len(parents) != n:
        raise FrameTreeError(f"from_frames: expected {n} parents, got {len(parents)}")
    tree = cls(length_unit=length_unit)
    index: dict[str, int] = {}
    for i, name in enumerate(names):
        if name in index:
            raise DuplicateFrameError(name)
        index[name] = i
    try:
        pids = [_ROOT if p is None else index[p] for p in parents]
    except KeyError:
        bad = next(i for i, p in enumerate(parents) if p is not None and p not in index)
        raise UnknownFrameError(parents[bad], f"frame {names[bad]!r}: unknown parent {parents[bad]!r}") from None
    if transforms is None:
        local = np.tile(_IDENTITY, (n, 1))
    elif isinstance(transforms, Transform):
        local = np.atleast_2d(transforms._dq)
        if local.shape != (n, 8):
            raise TransformError(f"from_frames: expected a stack of {n} transforms, got shape {transforms._dq.shape}")
        local = local.copy()
    else:
        if len(transforms) != n:
            raise TransformError(f"from_frames: expected {n} transforms, got {len(transforms)}")
        local = np.array([_single(t, names[i]) for i, t in enumerate(transforms)]).reshape(n, 8)
    roots = [i for i, p in enumerate(pids) if p == _ROOT]
    moved = [i for i in roots if not _is_identity(local[i])]
    if moved:
        raise FrameTreeError(f"frame {names[moved[0]]!r}: a root (no parent) has no pose; give it a parent")
    depth = [-1] * n
    root = [-1] * n
    for i in roots:
        depth[i] = 0
        root[i] = i
    for i in range(n):
        if depth[i] >= 0:
            continue
        chain = []
        j = i
        while depth[j] < 0:
            if depth[j] == -2:  # met this walk again: a cycle
                loop = chain[chain.index(j):]
                raise CycleError(names[loop[0]], names[pids[loop[0]]])
            depth[j] = -2
            chain.append(j)
            j = pids[j]
        for k in reversed(chain):
            depth[k] = depth[pids[k]] + 1
            root[k] = root[pids[k]]
    tree._index = index
    tree._names = list(names)
    tree._parent = array("q", pids)
    tree._depth = array("q", depth)
    tree._root = array("q", root)
    tree._anchor = array("q", root)
    tree._version = 1
    tree._stamp = array("q", [1]) * n
    tree._wstamp = array("q", [-1]) * n
    tree._local = local
    tree._world = np.zeros((n, 8))
    tree._world[roots] = _IDENTITY
    tree._view(tree._wstamp)[roots] = _ALWAYS
    meta = metadata if metadata is not None else [None] * n
    if len(meta) != n:
        raise FrameTreeError(f"from_frames: expected {n} metadata entries, got {len(meta)}")
    tree._graph = Structure.build(names, parents, [_clean_metadata(m, name) if m else None
                                                   for name, m in zip(names, meta)])
    return tree
