"""Single queries: ``pose(a, relative_to=b)`` on random pairs, fresh and right after edits.

Each timed loop walks ``sizes.pairs`` random pairs (never one fixed pair), so the time
per query is an average over depths and over cache states. In the steady state every
frame's pose in its root is cached; an edit (``set_transform``) makes the next query walk
its path to the root again, which the "after an edit" rows measure.

Baselines: pytransform3d's ``get_transform`` on the same pairs of the same tree, and the
numpy floor, one 4×4 matrix product ``a @ b`` per query (walked the same way, so loop
overhead is paid on both sides).
"""

from __future__ import annotations

import numpy as np

import frametree

from .report import Row, compare, skipped
from .sizes import Sizes
from .timing import matmul_floor, measure
from .trees import (RandomTree, build_pytransform3d, build_with_from_frames, pytransform3d_available,
                    random_pairs, random_tree)

__all__ = ["rows"]

SMALL_QUERY_GOAL = 10.0  # times faster than pytransform3d
LARGE_QUERY_GOAL = 30.0  # times one 4×4 matmul


def _edits(tree: RandomTree, count: int, seed: int) -> list[tuple[str, str, frametree.Transform, np.ndarray]]:
    """``count`` random edits ``(frame, parent, new edge, its matrix)`` of non-root frames."""
    rng = np.random.default_rng(seed)
    new = random_tree(count + 1, seed=seed).edges[1:]
    frames = rng.integers(1, len(tree), size=count).tolist()
    matrices = new.as_matrix()
    return [(tree.names[f], tree.parent_names[f], new[k], matrices[k]) for k, f in enumerate(frames)]


def _check_agreement(ft: frametree.FrameTree, tm, pairs: list[tuple[str, str]]) -> None:
    """Refuse to time two libraries that disagree about the tree."""
    for a, b in pairs[:20]:
        ours = ft.pose(a, relative_to=b).as_matrix()
        theirs = tm.get_transform(a, b)
        if not np.allclose(ours, theirs, atol=1e-9):
            raise AssertionError(f"frametree and pytransform3d disagree on pose({a!r}, relative_to={b!r})")


def _queries(ft: frametree.FrameTree, pairs: list[tuple[str, str]]):
    """A loop of ``pose`` over ``pairs``."""
    pose = ft.pose

    def queries() -> None:
        for a, b in pairs:
            pose(a, relative_to=b)
    return queries


def _edits_then_queries(ft: frametree.FrameTree, edits: list, pairs: list[tuple[str, str]]):
    """A loop of ``set_transform`` (one of ``edits``) then ``pose`` (one of ``pairs``)."""
    pose, set_transform = ft.pose, ft.set_transform
    steps = [(frame, edge, a, b) for (frame, _, edge, _), (a, b) in zip(edits, pairs)]

    def edit_and_query() -> None:
        for frame, edge, a, b in steps:
            set_transform(frame, edge)
            pose(a, relative_to=b)
    return edit_and_query


def _small(sizes: Sizes) -> list[Row]:
    n = sizes.small
    what = f"one query in the {n:,}-frame tree"
    edit_what = f"`set_transform` then query, {n:,}-frame tree"
    if not pytransform3d_available():
        why = "pytransform3d not installed"
        return [skipped(what, why, f"≥ {SMALL_QUERY_GOAL:g}× faster"), skipped(edit_what, why)]
    tree = random_tree(n, seed=20)
    ft, tm = build_with_from_frames(tree), build_pytransform3d(tree)
    pairs = random_pairs(tree, sizes.pairs, seed=21)
    _check_agreement(ft, tm, pairs)
    get = tm.get_transform
    ours = _queries(ft, pairs)

    def theirs() -> None:
        for a, b in pairs:
            get(a, b)

    query = compare(what, measure(ours, repeat=sizes.repeat, min_time=sizes.min_time, per=len(pairs)),
                    "pytransform3d `get_transform`",
                    measure(theirs, repeat=sizes.repeat, min_time=sizes.min_time, per=len(pairs)),
                    kind="faster", goal=SMALL_QUERY_GOAL, profile=ours)

    edits = _edits(tree, len(pairs), seed=22)
    ours_edit = _edits_then_queries(ft, edits, pairs)
    add_transform = tm.add_transform

    def theirs_edit() -> None:
        for (frame, parent, _, matrix), (a, b) in zip(edits, pairs):
            add_transform(frame, parent, matrix)  # an existing edge: replaced, no path search
            get(a, b)

    edited = compare(edit_what, measure(ours_edit, repeat=sizes.repeat, min_time=sizes.min_time, per=len(edits)),
                     "pytransform3d `add_transform` (existing edge) then `get_transform`",
                     measure(theirs_edit, repeat=sizes.repeat, min_time=sizes.min_time, per=len(edits)),
                     kind="faster", profile=ours_edit)
    _check_agreement(ft, tm, pairs)
    return [query, edited]


def _large(sizes: Sizes) -> list[Row]:
    n = sizes.large
    tree = random_tree(n, seed=30)
    ft = build_with_from_frames(tree)
    pairs = random_pairs(tree, sizes.pairs, seed=31)
    floor = matmul_floor(len(pairs), repeat=sizes.repeat, min_time=sizes.min_time)
    ours = _queries(ft, pairs)

    query = compare(f"one query in a random {n:,}-frame tree (cached poses)",
                    measure(ours, repeat=sizes.repeat, min_time=sizes.min_time, per=len(pairs)),
                    "one 4×4 numpy matmul `a @ b`", floor, kind="floor", goal=LARGE_QUERY_GOAL, profile=ours)

    ours_edit = _edits_then_queries(ft, _edits(tree, len(pairs), seed=32), pairs)

    edited = compare(f"`set_transform` then query, {n:,}-frame tree",
                     measure(ours_edit, repeat=sizes.repeat, min_time=sizes.min_time, per=len(pairs)),
                     "one 4×4 numpy matmul `a @ b`", floor, kind="info", profile=ours_edit)
    return [query, edited]


def rows(sizes: Sizes) -> list[Row]:
    """The single-query rows."""
    return [*_small(sizes), *_large(sizes)]
