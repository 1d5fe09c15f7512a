"""Building trees: frametree ``add_frame`` against pytransform3d, and the bulk constructor.

pytransform3d's ``add_transform`` reruns a shortest-path search over the whole graph
for every new edge; frametree's ``add_frame`` appends one record. The inputs (edge
transforms, 4×4 matrices, name lists) are prepared before timing, so only the building
is timed, with the garbage collector on as in real use.
"""

from __future__ import annotations

from .report import Row, compare, skipped
from .sizes import Sizes
from .timing import measure
from .trees import (build_pytransform3d, build_with_add_frame, build_with_from_frames,
                    pytransform3d_available, random_tree)

__all__ = ["rows"]

BUILD_GOAL = 100.0  # times faster than pytransform3d, for the 500-frame tree


def _vs_pytransform3d(sizes: Sizes) -> Row:
    what = f"build a random {sizes.small:,}-frame tree (`add_frame` × {sizes.small:,})"
    if not pytransform3d_available():
        return skipped(what, "pytransform3d not installed", f"≥ {BUILD_GOAL:g}× faster")
    tree = random_tree(sizes.small, seed=10)
    tree.edge_list, tree.matrices  # prepared outside the timing
    ours = measure(lambda: build_with_add_frame(tree), repeat=sizes.repeat,
                   min_time=sizes.min_time, collect=True)
    base = measure(lambda: build_pytransform3d(tree), repeat=sizes.slow_repeat, number=1, collect=True)
    return compare(what, ours, f"pytransform3d `add_transform` × {sizes.small - 1:,}", base,
                   kind="faster", goal=BUILD_GOAL, profile=lambda: build_with_add_frame(tree))


def _bulk(sizes: Sizes) -> Row:
    n = sizes.large
    tree = random_tree(n, seed=11)
    tree.edge_list, tree.parent_names
    ours = measure(lambda: build_with_from_frames(tree), repeat=sizes.slow_repeat, number=1, collect=True)
    base = measure(lambda: build_with_add_frame(tree), repeat=sizes.slow_repeat, number=1, collect=True)
    return compare(f"build {n:,} frames with `FrameTree.from_frames`", ours,
                   f"frametree `add_frame` × {n:,}", base, kind="faster",
                   profile=lambda: build_with_from_frames(tree))


def rows(sizes: Sizes) -> list[Row]:
    """The build rows."""
    return [_vs_pytransform3d(sizes), _bulk(sizes)]
