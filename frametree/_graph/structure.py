"""The tree's structure of record: each frame's children, in the order they were attached,
its metadata, and its geometry (``_geometry``) where it has some.

Plain dicts and lists, so that building or loading a tree never imports networkx (about
half a second) nor pays a networkx node per frame. ``FrameTree.graph`` builds a
networkx ``DiGraph`` view from this on demand (``to_networkx``).
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Iterator
from typing import Any

import numpy as np

from .._geometry import Geometry, Inertial

__all__ = ["Shapes", "Structure"]

#: A frame's geometries and its inertial.
Shapes = tuple[tuple[Geometry, ...], Inertial | None]


class Structure:
    """Children and metadata by frame name; the frames themselves are the tree's index."""

    __slots__ = ("_built", "_children", "_meta", "_shapes")

    def __init__(self) -> None:
        self._children: dict[str, list[str]] = {}  # only frames that have children
        self._meta: dict[str, dict[str, Any]] = {}  # only frames that have metadata
        self._shapes: dict[str, Shapes] = {}  # only frames that have geometry or an inertial
        self._built: tuple[list[str], np.ndarray] | None = None  # children still to list

    @classmethod
    def build(cls, names: list[str], parent: np.ndarray, metadata: Iterable[dict[str, Any] | None]) -> Structure:
        """From a whole tree (checked already): ``names`` and each one's parent index (-1:
        none). Children are listed on first use, in the order of ``names``; until then the
        tree's ``names`` stay as they are (every change goes through this object first)."""
        out = cls()
        out._built = (names, parent.copy())
        out._meta = {name: m for name, m in zip(names, metadata) if m}
        return out

    @property
    def _kids(self) -> dict[str, list[str]]:
        if self._built is not None:
            names, parent = self._built
            order = np.argsort(parent, kind="stable")
            order = order[parent[order] >= 0]
            owners = parent[order]
            cuts = np.flatnonzero(np.diff(owners)) + 1
            children = [names[c] for c in order.tolist()]
            starts = [0, *cuts.tolist()]
            ends = [*cuts.tolist(), len(order)]
            self._children = {names[p]: children[a:b] for p, a, b in zip(owners[starts].tolist(), starts, ends)} \
                if len(order) else {}
            self._built = None
        return self._children

    def add_node(self, name: str, metadata: dict[str, Any] | None = None) -> None:
        if metadata:
            self._meta[name] = metadata

    def add_edge(self, parent: str, child: str) -> None:
        self._kids.setdefault(parent, []).append(child)

    def remove_edge(self, parent: str, child: str) -> None:
        group = self._kids[parent]
        group.remove(child)
        if not group:
            del self._kids[parent]

    def successors(self, name: str) -> Iterator[str]:
        """``name``'s children, in the order they were attached."""
        return iter(self._kids.get(name, ()))

    def descendants(self, name: str) -> list[str]:
        """Every frame below ``name`` (not ``name`` itself)."""
        out: list[str] = []
        stack = list(self._kids.get(name, ()))
        while stack:
            n = stack.pop()
            out.append(n)
            stack.extend(self._kids.get(n, ()))
        return out

    def remove_subtree(self, top: str, parent: str | None, below: Iterable[str]) -> None:
        """Drop ``top`` (a child of ``parent``, or a root) and the frames ``below`` it."""
        if parent is not None:
            self.remove_edge(parent, top)
        for name in (top, *below):
            self._kids.pop(name, None)
            self._meta.pop(name, None)
            self._shapes.pop(name, None)

    def metadata(self, name: str) -> dict[str, Any] | None:
        """``name``'s metadata as held (not a copy), or ``None``."""
        return self._meta.get(name)

    def set_metadata(self, name: str, metadata: dict[str, Any] | None) -> None:
        if metadata:
            self._meta[name] = metadata
        else:
            self._meta.pop(name, None)

    def shapes(self, name: str) -> Shapes | None:
        """``name``'s geometries and inertial, or ``None``."""
        return self._shapes.get(name)

    def set_shapes(self, name: str, shapes: Shapes) -> None:
        if shapes[0] or shapes[1] is not None:
            self._shapes[name] = shapes
        else:
            self._shapes.pop(name, None)

    def copy(self) -> Structure:
        """An independent copy (metadata copied deeply; geometry is immutable, so shared)."""
        out = Structure()
        out._children = {p: list(group) for p, group in self._kids.items()}
        out._meta = copy.deepcopy(self._meta)
        out._shapes = dict(self._shapes)
        return out

    def to_networkx(self, names: Iterable[str]) -> Any:
        """A frozen networkx ``DiGraph``: ``names`` as nodes (with ``metadata`` where there is
        some), an edge from each parent to each child."""
        import networkx as nx

        graph = nx.DiGraph()
        for name in names:
            if name in self._meta:
                graph.add_node(name, metadata=self._meta[name])
            else:
                graph.add_node(name)
        graph.add_edges_from((p, c) for p, group in self._kids.items() for c in group)
        return nx.freeze(graph)
