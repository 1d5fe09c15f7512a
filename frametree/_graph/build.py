"""``FrameTree.from_frames``: a whole tree from parallel lists, in O(N)."""

from __future__ import annotations

from array import array
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from .._errors import CycleError, DuplicateFrameError, FrameTreeError, TransformError, UnknownFrameError
from .._transform import Transform
from .structure import Structure
from .common import _ALWAYS, _IDENTITY, _ROOT, _clean_metadata, _single

if TYPE_CHECKING:
    from .store import FrameStore

__all__ = ["from_frames"]

T = TypeVar("T", bound="FrameStore")


def from_frames(cls: Callable[..., T], names: Sequence[str], parents: Sequence[str | None],
                transforms: Transform | Sequence[Transform | None] | None,
                metadata: Sequence[Mapping[str, Any] | None] | None, length_unit: str) -> T:
    """The tree ``cls.from_frames`` documents; ``names`` are checked names already."""
    n = len(names)
    if len(parents) != n:
        raise FrameTreeError(f"from_frames: expected {n} parents, got {len(parents)}")
    tree = cls(length_unit=length_unit)
    index = dict(zip(names, range(n)))
    if len(index) != n:
        seen: set[str] = set()
        raise DuplicateFrameError(next(name for name in names if name in seen or seen.add(name)))
    index[None] = _ROOT  # type: ignore[index]  # (for the look-up below only)
    try:
        pids = list(map(index.__getitem__, parents))
    except KeyError:
        del index[None]  # type: ignore[arg-type]
        bad = next(i for i, p in enumerate(parents) if p is not None and p not in index)
        raise UnknownFrameError(parents[bad], f"frame {names[bad]!r}: unknown parent {parents[bad]!r}") from None
    del index[None]  # type: ignore[arg-type]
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
    parent = np.array(pids, dtype=np.int64)
    roots = np.flatnonzero(parent == _ROOT)
    at_roots = local[roots]
    moved = roots[~((at_roots == _IDENTITY).all(axis=1) | (at_roots == -_IDENTITY).all(axis=1))]
    if len(moved):
        raise FrameTreeError(f"frame {names[moved[0]]!r}: a root (no parent) has no pose; give it a parent")
    depth, root = _depths(parent, roots, names, pids)
    tree._index = index
    tree._names = list(names)
    tree._parent = array("q", parent.tobytes())
    tree._depth = array("q", depth.tobytes())
    tree._root = array("q", root.tobytes())
    tree._anchor = array("q", root.tobytes())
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
    tree._graph = Structure.build(tree._names, parent, [_clean_metadata(m, name) if m else None
                                                        for name, m in zip(names, meta)])
    return tree


def _depths(parent: np.ndarray, roots: np.ndarray, names: Sequence[str], pids: list[int]
            ) -> tuple[np.ndarray, np.ndarray]:
    """Each frame's depth and root, by pointer jumping (O(N log depth), in numpy).

    A frame whose chain of parents never reaches a root is on or below a cycle: the
    cycle is then found by walking, to name it.
    """
    n = len(parent)
    up = parent.copy()
    up[roots] = roots
    depth = np.ones(n, dtype=np.int64)
    depth[roots] = 0
    for _ in range(max(1, n.bit_length()) + 1):
        above = up[up]
        if np.array_equal(above, up):
            break
        depth += depth[up]
        up = above
    if not (parent[up] == _ROOT).all():
        _raise_cycle(names, pids)
    return depth, up


def _raise_cycle(names: Sequence[str], pids: list[int]) -> None:
    state = [0] * len(pids)  # 1 on the current walk, 2 done
    for i in range(len(pids)):
        chain = []
        j = i
        while j != _ROOT and state[j] == 0:
            state[j] = 1
            chain.append(j)
            j = pids[j]
        if j != _ROOT and state[j] == 1:
            loop = chain[chain.index(j):]
            raise CycleError(names[loop[0]], names[pids[loop[0]]])
        for k in chain:
            state[k] = 2
    raise AssertionError("no cycle found")
