"""One transform at a time: construct, compose, invert, apply to a point, to a matrix.

Each row loops over ``sizes.pairs`` prepared random values (never one fixed value) and
divides frametree's time per operation by the floor: one 4×4 float64 numpy matmul
``a @ b`` per item, looped the same way. Each row's floor is measured beside it, its
repeats taking turns with the row's (floor, row, floor, row, ...), and the ratio is the
median of the ratios of those pairs: on a machine whose load changes during the run
(other jobs on the same cores), each pair ran under the same load, where the best
times of the two sides may come from different moments. Inputs are what a caller
holds: translations as 3 Python floats, quaternions ``(w, x, y, z)`` as 4 (not unit:
the constructors normalise and check them as always), points as 3 floats.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable

import numpy as np

import frametree

from .report import Row
from .sizes import Sizes
from .timing import Timing, format_seconds, matmul_floor, measure

__all__ = ["rows", "SINGLE_GOAL"]

SINGLE_GOAL = 5.0  # times one 4×4 matmul


def _values(count: int, seed: int) -> tuple[list[list[float]], list[list[float]], list[list[float]]]:
    """``count`` translations, quaternions and points, as lists of floats."""
    rng = np.random.default_rng(seed)
    return (rng.uniform(-1, 1, size=(count, 3)).tolist(), rng.normal(size=(count, 4)).tolist(),
            rng.uniform(-1, 1, size=(count, 3)).tolist())


def rows(sizes: Sizes) -> list[Row]:
    """The one-value rows."""
    n = sizes.pairs
    T = frametree.Transform
    ts, qs, ps = _values(n, seed=50)
    tfs = [T.from_components(t, q) for t, q in zip(ts, qs)]
    pairs = list(zip(tfs, tfs[1:] + tfs[:1]))
    points = list(zip(tfs, ps))
    components = list(zip(ts, qs))

    def from_components() -> None:
        for t, q in components:
            T.from_components(t, q)

    def from_translation() -> None:
        for t in ts:
            T.from_translation(t)

    def from_quaternion() -> None:
        for t, q in components:
            T.from_quaternion(q, translation=t)

    def compose() -> None:
        for a, b in pairs:
            a * b

    def invert() -> None:
        for a in tfs:
            a.inv()

    def apply() -> None:
        for a, p in points:
            a.apply(p)

    def as_matrix() -> None:
        for a in tfs:
            a.as_matrix()

    cases = [
        ("one `Transform.from_components(t, q)`", from_components),
        ("one `Transform.from_translation(t)`", from_translation),
        ("one `Transform.from_quaternion(q, translation=t)`", from_quaternion),
        ("one composition `a * b`", compose),
        ("one inverse `a.inv()`", invert),
        ("one point `a.apply(p)`", apply),
        ("one `a.as_matrix()`", as_matrix),
    ]
    out = []
    for what, fn in cases:
        ours, floor, ratio = _in_turns(fn, n, sizes)
        out.append(Row(what, format_seconds(ours.best), "one 4×4 numpy matmul `a @ b`", format_seconds(floor.best),
                       f"{ratio:,.2f}× the baseline", f"≤ {SINGLE_GOAL:g}×", ratio <= SINGLE_GOAL,
                       f"ratio: median of {ours.repeat} back-to-back pairs of repeats; frametree {ours.describe()}; "
                       f"baseline {floor.describe()}", fn))
    return out


def _in_turns(fn: Callable[[], object], n: int, sizes: Sizes) -> tuple[Timing, Timing, float]:
    """``fn`` (``n`` operations a call) and the matmul floor, their repeats taking turns; and the
    median ratio of the pairs."""
    ours, floor = [], []
    for _ in range(sizes.repeat):
        floor.append(matmul_floor(n, repeat=1, min_time=sizes.min_time))
        ours.append(measure(fn, repeat=1, min_time=sizes.min_time, per=n))
    ratio = statistics.median(a.best / b.best for a, b in zip(ours, floor))
    return _pooled(ours), _pooled(floor), ratio


def _pooled(timings: list[Timing]) -> Timing:
    """One timing of several single-repeat ones: the best, and the median of them."""
    return Timing(best=min(t.best for t in timings), median=statistics.median(t.best for t in timings),
                  repeat=len(timings), number=timings[0].number, per=timings[0].per)
