"""Whole-scene answers: ``tree.poses(None, relative_to=root)`` against N batched matmuls.

The floor is ``A @ B`` with ``A`` and ``B`` of shape ``(N, 4, 4)``: one matrix product
per frame, the least work any library must do to give every frame's pose. ``poses``
is timed twice: with every cached pose valid (a repeated call), and right after one
``set_transform``, which makes it recompute the poses level by level.
"""

from __future__ import annotations

import itertools

import numpy as np

from .report import Row, compare
from .sizes import Sizes
from .timing import measure
from .trees import build_with_from_frames, random_tree

__all__ = ["rows", "POSES_GOAL"]

POSES_GOAL = 50.0  # times N batched 4×4 matmuls


def rows(sizes: Sizes) -> list[Row]:
    """The batch-pose rows."""
    n = sizes.large
    tree = random_tree(n, seed=40)
    ft = build_with_from_frames(tree)
    root = tree.names[0]
    rng = np.random.default_rng(41)
    a, b = rng.normal(size=(2, n, 4, 4))
    floor = measure(lambda: a @ b, repeat=sizes.repeat, min_time=sizes.min_time)
    floor_name = f"{n:,} batched 4×4 matmuls `A @ B`"

    def cached() -> None:
        ft.poses(None, relative_to=root)

    warm = compare(f"`poses` of all {n:,} frames relative to the root (cached)",
                   measure(cached, repeat=sizes.repeat, min_time=sizes.min_time),
                   floor_name, floor, kind="floor", goal=POSES_GOAL, profile=cached)

    new = random_tree(257, seed=42).edges[1:]
    edits = itertools.cycle(list(zip(rng.integers(1, n, size=256).tolist(), new)))

    def after_edit() -> None:
        frame, edge = next(edits)
        ft.set_transform(tree.names[frame], edge)
        ft.poses(None, relative_to=root)

    cold = compare(f"`set_transform` then `poses` of all {n:,} frames (recomputed)",
                   measure(after_edit, repeat=sizes.repeat, min_time=sizes.min_time),
                   floor_name, floor, kind="floor", goal=POSES_GOAL, profile=after_edit)
    return [warm, cold]
