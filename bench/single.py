"""One transform at a time: construct, compose, invert, apply to a point, to a matrix.

Each row loops over ``sizes.pairs`` prepared random values (never one fixed value) and
divides frametree's time per operation by the floor measured in the same run: one 4×4
float64 numpy matmul ``a @ b`` per item, looped the same way. Inputs are what a caller
holds: translations as 3 Python floats, quaternions ``(w, x, y, z)`` as 4 (not unit:
the constructors normalise and check them as always), points as 3 floats.
"""

from __future__ import annotations

import numpy as np

import frametree

from .report import Row, compare
from .sizes import Sizes
from .timing import matmul_floor, measure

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

    floor = matmul_floor(n, repeat=sizes.repeat, min_time=sizes.min_time)
    cases = [
        ("one `Transform.from_components(t, q)`", from_components),
        ("one `Transform.from_translation(t)`", from_translation),
        ("one `Transform.from_quaternion(q, translation=t)`", from_quaternion),
        ("one composition `a * b`", compose),
        ("one inverse `a.inv()`", invert),
        ("one point `a.apply(p)`", apply),
        ("one `a.as_matrix()`", as_matrix),
    ]
    return [compare(what, measure(fn, repeat=sizes.repeat, min_time=sizes.min_time, per=n),
                    "one 4×4 numpy matmul `a @ b`", floor, kind="floor", goal=SINGLE_GOAL, profile=fn)
            for what, fn in cases]
