"""Building trees: frametree ``add_frame`` against pytransform3d, and the bulk constructor.

pytransform3d's ``add_transform`` reruns a shortest-path search over the whole graph
for every new edge; frametree's ``add_frame`` appends one record. The inputs (edge
transforms, 4×4 matrices, name lists) are prepared before timing, so only the building
is timed, with the garbage collector on as in real use.
"""

from __future__ import annotations

import frametree

from .report import Row, compare, skipped
from .sizes import Sizes
from .timing import measure
from .trees import (build_pytransform3d, build_with_add_frame, build_with_from_frames,
                    pytransform3d_available, random_tree)

__all__ = ["rows"]

BUILD_GOAL = 100.0  # times faster than pytransform3d, for the 500-frame tree
BUILD_FROM_COMPONENTS_GOAL = 200.0  # the same, constructing every transform inside the timing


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


def _from_components_vs_pytransform3d(sizes: Sizes) -> Row:
    """Both sides get translations and quaternions ``(w, x, y, z)`` as floats and build from them."""
    n = sizes.small
    what = f"build a random {n:,}-frame tree from translations and quaternions (`from_components` in the timing)"
    if not pytransform3d_available():
        return skipped(what, "pytransform3d not installed", f"≥ {BUILD_FROM_COMPONENTS_GOAL:g}× faster")
    from pytransform3d.transformations import transform_from_pq
    from pytransform3d.transform_manager import TransformManager

    tree = random_tree(n, seed=12)
    edges = list(zip(tree.names, tree.parent_names, tree.edges.translation.tolist(), tree.edges.rotation.tolist()))
    from_components = frametree.Transform.from_components

    def ours() -> frametree.FrameTree:
        ft = frametree.FrameTree()
        add = ft.add_frame
        for name, parent, t, q in edges:
            add(name, parent, None if parent is None else from_components(t, q))
        return ft

    def theirs() -> TransformManager:
        tm = TransformManager(check=False)
        for name, parent, t, q in edges[1:]:
            tm.add_transform(name, parent, transform_from_pq((*t, *q)))
        return tm

    if not ours().pose(tree.names[-1], relative_to=tree.names[0]).approx_equal(
            frametree.Transform.from_matrix(theirs().get_transform(tree.names[-1], tree.names[0])), atol=1e-9):
        raise AssertionError("frametree and pytransform3d built different trees")
    ours_t = measure(ours, repeat=sizes.repeat, min_time=sizes.min_time, collect=True)
    base = measure(theirs, repeat=sizes.slow_repeat, number=1, collect=True)
    return compare(what, ours_t, f"pytransform3d `transform_from_pq` + `add_transform` × {n - 1:,}", base,
                   kind="faster", goal=BUILD_FROM_COMPONENTS_GOAL, profile=ours)


def _bulk(sizes: Sizes) -> Row:
    n = sizes.large
    tree = random_tree(n, seed=11)
    tree.edge_list, tree.parent_names
    ours = measure(lambda: build_with_from_frames(tree), repeat=sizes.slow_repeat, number=1, collect=True)
    base = measure(lambda: build_with_add_frame(tree), repeat=sizes.slow_repeat, number=1, collect=True)
    return compare(f"build {n:,} frames with `FrameTree.from_frames`", ours,
                   f"frametree `add_frame` × {n:,}", base, kind="faster",
                   profile=lambda: build_with_from_frames(tree))


def _bulk_absolute(sizes: Sizes) -> Row:
    """``from_frames`` of ``sizes.memory`` frames (10⁶ in the full run): under 2 s; the same
    run's NumPy copy of its (N, 8) edge array beside it, as the machine's yardstick."""
    n = sizes.memory
    tree = random_tree(n, seed=13)
    tree.edge_list, tree.parent_names
    ours = measure(lambda: build_with_from_frames(tree), repeat=sizes.slow_repeat, number=1, collect=True)
    dq = tree.edges._dq
    copy = measure(dq.copy, repeat=sizes.repeat, min_time=sizes.min_time)
    goal = 2.0 * n / 1_000_000
    row = compare(f"build {n:,} frames with `FrameTree.from_frames` (time)", ours,
                  f"NumPy copy of the ({n:,}, 8) edge array", copy, kind="info",
                  profile=lambda: build_with_from_frames(tree))
    row.goal = f"< {goal:g} s"
    row.met = ours.best < goal
    return row


def rows(sizes: Sizes) -> list[Row]:
    """The build rows."""
    return [_vs_pytransform3d(sizes), _from_components_vs_pytransform3d(sizes), _bulk(sizes),
            _bulk_absolute(sizes)]
