"""Random frame trees, and the same tree built in frametree and in pytransform3d.

A random tree of ``n`` frames: frame 0 is the root and frame ``i``'s parent is drawn
uniformly from frames ``0 .. i-1`` (so the expected depth grows like ``ln n``). Every
edge has a random translation (uniform in a 2 m cube) and a uniformly random rotation.
The data is generated once with numpy and handed to both libraries in their own form:
frametree ``Transform`` values and pytransform3d 4×4 matrices of the same edges.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

import frametree

__all__ = ["RandomTree", "random_tree", "random_pairs", "build_with_add_frame",
           "build_with_from_frames", "build_pytransform3d", "pytransform3d_available"]


@dataclass(frozen=True)
class RandomTree:
    """Names, parent indices (``-1`` for the root) and edge transforms of a random tree."""

    names: list[str]
    parents: np.ndarray
    edges: frametree.Transform  # stack; row 0 (the root) is the identity

    def __len__(self) -> int:
        return len(self.names)

    @cached_property
    def parent_names(self) -> list[str | None]:
        return [None if p < 0 else self.names[p] for p in self.parents.tolist()]

    @cached_property
    def edge_list(self) -> list[frametree.Transform | None]:
        """One single ``Transform`` per frame (``None`` for the root), as a caller holds them."""
        return [None, *self.edges[1:]]

    @cached_property
    def matrices(self) -> np.ndarray:
        """The edges as ``(n, 4, 4)`` homogeneous matrices ``tf_parent_child``."""
        return self.edges.as_matrix()


def random_tree(n: int, seed: int = 0) -> RandomTree:
    """A random tree of ``n`` frames (see the module docstring); reproducible by ``seed``."""
    rng = np.random.default_rng(seed)
    parents = np.empty(n, dtype=np.int64)
    parents[0] = -1
    parents[1:] = np.floor(rng.random(n - 1) * np.arange(1, n)).astype(np.int64)
    rotations = rng.normal(size=(n, 4))  # normalised by Transform: uniform on SO(3)
    translations = rng.uniform(-1.0, 1.0, size=(n, 3))
    rotations[0] = (1.0, 0.0, 0.0, 0.0)
    translations[0] = 0.0
    edges = frametree.Transform.from_components(translation=translations, rotation=rotations)
    return RandomTree([f"frame{i}" for i in range(n)], parents, edges)


def random_pairs(tree: RandomTree, count: int, seed: int = 1) -> list[tuple[str, str]]:
    """``count`` random ``(frame, reference)`` name pairs, each drawn uniformly."""
    rng = np.random.default_rng(seed)
    ids = rng.integers(0, len(tree), size=(count, 2)).tolist()
    return [(tree.names[a], tree.names[b]) for a, b in ids]


def build_with_add_frame(tree: RandomTree) -> frametree.FrameTree:
    """The tree built one ``add_frame`` call at a time, in order."""
    ft = frametree.FrameTree()
    add = ft.add_frame
    for name, parent, edge in zip(tree.names, tree.parent_names, tree.edge_list):
        add(name, parent, edge)
    return ft


def build_with_from_frames(tree: RandomTree) -> frametree.FrameTree:
    """The tree built in one ``FrameTree.from_frames`` call."""
    return frametree.FrameTree.from_frames(tree.names, tree.parent_names, tree.edges)


def pytransform3d_available() -> bool:
    try:
        import pytransform3d.transform_manager  # noqa: F401
    except ImportError:
        return False
    return True


def build_pytransform3d(tree: RandomTree):
    """The tree in a ``TransformManager(check=False)``: one ``add_transform`` per edge.

    pytransform3d names an edge ``(from_frame, to_frame)`` with the matrix mapping
    ``from`` coordinates to ``to`` coordinates, which is ``tf_parent_child``.
    """
    from pytransform3d.transform_manager import TransformManager

    tm = TransformManager(check=False)
    matrices = tree.matrices
    for i, (name, parent) in enumerate(zip(tree.names, tree.parent_names)):
        if parent is not None:
            tm.add_transform(name, parent, matrices[i])
    return tm
