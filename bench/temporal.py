"""Moving frames: queries at a time along a chain of dynamic edges, and the static path.

The chain is ``f0 → f1 → … → fE``, every edge dynamic (a smooth random walk of
rotations and translations, one sample a millisecond). ``pose(fE, relative_to=f0, at=t)``
interpolates all E edges at ``t``. The peer is pytransform3d's
``TemporalTransformManager`` with one ``NumpyTimeseriesTransform`` per edge, which
interpolates by ScLERP; frametree is timed with ``"sclerp"`` and with ``"linear"``
(tf2's) against that same peer. One time at a time is timed at three shapes: one edge
of 100 samples, ten of 100 (the shape of tfl's benchmark of tf2, otamachan/tfl, where a
compiled BufferCore takes about 0.3 µs: a third-party figure, not measured here) and
``_EDGES`` of ``sizes.samples``.

The static-path row queries random pairs of static frames in a random tree in which
other frames are dynamic, against the same queries in the same tree with every frame
static (today's path): a tree that holds moving frames must not slow its static
queries down.
"""

from __future__ import annotations

import sys

import numpy as np

import frametree

from .report import Row, compare, section_main, skipped
from .sizes import Sizes
from .timing import measure
from .trees import build_with_from_frames, pytransform3d_available, random_pairs, random_tree

__all__ = ["rows", "ONE_TIME_GOAL", "ONE_TIME_SECONDS", "MANY_TIMES_GOAL", "STATIC_GOAL"]

ONE_TIME_GOAL = 200.0  # times faster than pytransform3d, through the long chain
ONE_TIME_SECONDS = {1: 10e-6, 10: 30e-6, 20: 50e-6}  # at most, one time through so many moving edges
MANY_TIMES_GOAL = 20.0  # times faster than pytransform3d
STATIC_GOAL = 1.1  # times the static query in a tree without dynamic frames
_EDGES = 20
_SHORT = 100  # samples an edge in the one- and ten-edge shapes
_DT = 1e-3  # seconds between samples


def _motion(edges: int, samples: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stamps ``(S,)``, rotations ``(E, S, 4)`` (w, x, y, z) and translations ``(E, S, 3)``."""
    rng = np.random.default_rng(seed)
    stamps = np.arange(samples) * _DT
    rotvecs = np.cumsum(rng.normal(scale=0.01, size=(edges, samples, 3)), axis=1)
    angle = np.linalg.norm(rotvecs, axis=-1, keepdims=True)
    axis = rotvecs / np.where(angle > 0, angle, 1.0)
    quats = np.concatenate([np.cos(angle / 2), np.sin(angle / 2) * axis], axis=-1)
    translations = np.cumsum(rng.normal(scale=0.01, size=(edges, samples, 3)), axis=1) + [0.0, 0.0, 0.1]
    return stamps, quats, translations


def _frametree_chain(stamps, quats, translations, interpolation: str) -> frametree.FrameTree:
    tree = frametree.FrameTree()
    tree.add_frame("f0")
    for k in range(len(quats)):
        edge = frametree.Transform.from_components(translation=translations[k], rotation=quats[k])
        tree.add_frame(f"f{k + 1}", f"f{k}", edge, stamp=stamps, interpolation=interpolation)
    return tree


def _pytransform3d_chain(stamps, quats, translations):
    from pytransform3d.transform_manager import NumpyTimeseriesTransform, TemporalTransformManager

    tm = TemporalTransformManager()
    for k in range(len(quats)):
        pqs = np.concatenate([translations[k], quats[k]], axis=-1)  # (x, y, z, qw, qx, qy, qz)
        tm.add_transform(f"f{k + 1}", f"f{k}", NumpyTimeseriesTransform(stamps, pqs))
    return tm


def _one_time(sizes: Sizes, edges: int, samples: int, seed: int) -> list[Row]:
    """One query at one time through ``edges`` moving edges of ``samples`` samples, linear and
    sclerp, each against pytransform3d (timed once: it interpolates one way) in the same run."""
    stamps, quats, translations = _motion(edges, samples, seed=seed)
    tm = _pytransform3d_chain(stamps, quats, translations)
    end = f"f{edges}"
    times = np.random.default_rng(seed + 1).uniform(stamps[0], stamps[-1], size=max(1, sizes.pairs // 16)).tolist()
    get = tm.get_transform_at_time

    def theirs() -> None:
        for t in times:
            get(end, "f0", t)

    base = measure(theirs, repeat=sizes.slow_repeat, min_time=sizes.min_time, per=len(times))
    limit = ONE_TIME_SECONDS[edges]
    shape = f"{edges} moving edge{'s' if edges > 1 else ''} × {samples:,} samples"
    if edges == 10:
        shape += " (tfl's shape; a compiled tf2 BufferCore: about 0.3 µs, third-party)"
    out = []
    for method in ("linear", "sclerp"):
        ft = _frametree_chain(stamps, quats, translations, method)
        if method == "sclerp":
            got = np.array([ft.pose(end, relative_to="f0", at=t).as_matrix() for t in times[:20]])
            if not np.allclose(got, tm.get_transform_at_time(end, "f0", np.array(times[:20])), atol=1e-8):
                raise AssertionError("frametree and pytransform3d disagree along the chain")
        pose = ft.pose

        def ours() -> None:
            for t in times:
                pose(end, relative_to="f0", at=t)

        timing = measure(ours, repeat=sizes.repeat, min_time=sizes.min_time, per=len(times))
        row = compare(f"one query at one time through {shape} ({method})", timing,
                      "pytransform3d `TemporalTransformManager.get_transform_at_time` (sclerp)", base,
                      kind="faster", profile=ours)
        row.goal = f"≤ {limit * 1e6:g} µs" + (f" and ≥ {ONE_TIME_GOAL:g}× faster" if edges == _EDGES else "")
        row.met = timing.best <= limit and (edges != _EDGES or base.best / timing.best >= ONE_TIME_GOAL)
        out.append(row)
    return out


def _many_times(sizes: Sizes) -> list[Row]:
    edges, samples, count = _EDGES, sizes.samples, sizes.times
    stamps, quats, translations = _motion(edges, samples, seed=60)
    ft = _frametree_chain(stamps, quats, translations, "sclerp")
    tm = _pytransform3d_chain(stamps, quats, translations)
    end = f"f{edges}"
    batch = np.random.default_rng(61).uniform(stamps[0], stamps[-1], size=count)
    got, want = ft.pose(end, relative_to="f0", at=batch[:50]).as_matrix(), tm.get_transform_at_time(end, "f0", batch[:50])
    if not np.allclose(got, want, atol=1e-8):
        raise AssertionError("frametree and pytransform3d disagree along the chain")

    def ours_many() -> None:
        ft.pose(end, relative_to="f0", at=batch)

    def theirs_many() -> None:
        tm.get_transform_at_time(end, "f0", batch)

    slow = dict(repeat=sizes.slow_repeat, min_time=sizes.min_time)
    rows = [compare(f"one query at {count:,} times at once, chain of {edges} moving edges × {samples:,} samples "
                    "(sclerp)", measure(ours_many, repeat=sizes.repeat, min_time=sizes.min_time),
                    "pytransform3d `get_transform_at_time` with an array of times",
                    measure(theirs_many, **slow), kind="faster", goal=MANY_TIMES_GOAL, profile=ours_many)]
    linear = _frametree_chain(stamps, quats, translations, "linear")

    def linear_many() -> None:
        linear.pose(end, relative_to="f0", at=batch)

    rows.append(compare(f"the same {count:,} times with `interpolation=\"linear\"` (tf2's)",
                        measure(linear_many, repeat=sizes.repeat, min_time=sizes.min_time),
                        "frametree with sclerp (row above)", measure(ours_many, repeat=sizes.repeat,
                                                                     min_time=sizes.min_time),
                        kind="info", profile=linear_many))
    return rows


def _temporal(sizes: Sizes) -> list[Row]:
    if not pytransform3d_available():
        why = "pytransform3d not installed"
        return [skipped("one query at one time through moving edges", why, f"≥ {ONE_TIME_GOAL:g}× faster"),
                skipped("one query at many times at once", why, f"≥ {MANY_TIMES_GOAL:g}× faster")]
    return [*_one_time(sizes, 1, _SHORT, seed=64), *_one_time(sizes, 10, _SHORT, seed=66),
            *_one_time(sizes, _EDGES, sizes.samples, seed=60), *_many_times(sizes)]


def _static(sizes: Sizes) -> Row:
    n = sizes.small
    tree = random_tree(n, seed=62)
    plain = build_with_from_frames(tree)
    mixed = build_with_from_frames(tree)
    leaves = sorted(set(range(1, n)) - set(tree.parents.tolist()))
    moving = leaves[::2]  # every other leaf moves; no queried path crosses one
    for k in moving:
        mixed.make_dynamic(tree.names[k], stamp=0.0)
    skip = set(moving)
    still = {name for k, name in enumerate(tree.names) if k not in skip}
    pairs = [(a, b) for a, b in random_pairs(tree, 4 * sizes.pairs, seed=63) if a in still and b in still]
    pairs = pairs[:sizes.pairs]

    def queries(ft: frametree.FrameTree):
        pose = ft.pose

        def run() -> None:
            for a, b in pairs:
                pose(a, relative_to=b)
        return run

    ours, base = queries(mixed), queries(plain)
    return compare(f"a static-path query in a {n:,}-frame tree with {len(moving)} dynamic leaves",
                   measure(ours, repeat=sizes.repeat, min_time=sizes.min_time, per=len(pairs)),
                   "the same queries with every frame static",
                   measure(base, repeat=sizes.repeat, min_time=sizes.min_time, per=len(pairs)),
                   kind="floor", goal=STATIC_GOAL, profile=ours)


def rows(sizes: Sizes) -> list[Row]:
    """The moving-frame rows."""
    return [*_temporal(sizes), _static(sizes)]


def main(argv: list[str] | None = None) -> int:
    """``python -m bench.temporal [--quick]``: this section alone, as a table."""
    return section_main("temporal", __doc__, rows, argv)


if __name__ == "__main__":
    sys.exit(main())
