"""Samples and edges in bulk: one Transform call for many, not one per frame.

Building or reading a ``Transform`` costs microseconds of checks each time; a file with
100 000 frames makes them all at once instead.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from .._errors import FormatError, FrameTreeError, Problem, TransformError
from .._transform import Transform
from .._graph import FrameTree

__all__ = ["LENGTH_UNITS", "MAX_JOINT_STEP", "Edge", "edges_of", "edges_of_samples", "from_xyzw", "in_bulk", "metres_per_unit", "pose_samples", "scale_lengths", "scaled"]

#: The largest turn of a moving joint between two samples written for formats that
#: interpolate poses (glTF's LINEAR, tf2's lookup), which turn the short way.
MAX_JOINT_STEP = math.pi / 2

#: Metres per unit, for the length units frametree converts to and from the formats whose
#: lengths are metres (glTF, URDF, ROS messages: REP 103).
LENGTH_UNITS = {"m": 1.0, "km": 1000.0, "dm": 0.1, "cm": 0.01, "mm": 0.001, "um": 1e-6, "µm": 1e-6, "nm": 1e-9,
                "in": 0.0254, "ft": 0.3048, "yd": 0.9144}


def metres_per_unit(tree: FrameTree, fmt: str) -> float:
    """Metres per length unit of ``tree``, for writing ``fmt`` (whose lengths are metres).

    Raises
    ------
    FrameTreeError
        ``tree``'s unit is not one of ``LENGTH_UNITS``: it is named, with the units that convert.
    """
    factor = LENGTH_UNITS.get(tree.length_unit)
    if factor is None:
        raise FrameTreeError(f"length unit: {fmt} lengths are metres, expected a tree in a unit frametree converts "
                             f"({', '.join(LENGTH_UNITS)}), got {tree.length_unit!r}")
    return factor


class Edge(NamedTuple):
    """A frame's edge as plain numbers: ``tf_parent_child``, its rotation ``(x, y, z, w)``."""

    parent: str
    child: str
    translation: list[float]
    rotation_xyzw: list[float]


def edges_of(tree: FrameTree) -> list[Edge]:
    """Every non-root frame's edge, in the tree's order (a moving frame's newest sample)."""
    frames = [name for name in tree if tree.parent(name) is not None]
    if not frames:
        return []
    stack = Transform.concatenate([tree.transform(name) for name in frames])
    return [Edge(tree.parent(name), name, t, r)  # type: ignore[arg-type]  # not a root
            for name, (t, r) in zip(frames, _numbers(stack))]


def edges_of_samples(parent: str, child: str, samples: Transform) -> list[Edge]:
    """One edge ``parent -> child`` for each transform of the stack ``samples``."""
    return [Edge(parent, child, t, r) for t, r in _numbers(samples)]


def pose_samples(tree: FrameTree, name: str) -> tuple[np.ndarray, Transform]:
    """Moving frame ``name``'s stamps and edges, for a format that interpolates poses.

    Its samples, and, for a moving revolute or continuous joint interpolated linearly
    in joint space, samples in between wherever it turns more than ``MAX_JOINT_STEP``
    from one to the next: interpolating the poses then follows the joint, the long way
    round where it went that way (a turn about one axis, slerped, is the joint's angle
    interpolated), where the samples alone would turn the short way.
    """
    stamps, samples = tree.samples(name)
    joint = tree.joint(name)
    if (joint is None or joint.type not in ("revolute", "continuous") or tree.interpolation(name) != "linear"
            or len(stamps) < 2):
        return stamps, samples
    steps = np.ceil(np.abs(np.diff(tree.joint_samples(name)[1])) / MAX_JOINT_STEP).astype(np.int64)
    if (steps <= 1).all():
        return stamps, samples
    times = np.concatenate([np.linspace(a, b, max(k, 1), endpoint=False)
                            for a, b, k in zip(stamps[:-1].tolist(), stamps[1:].tolist(), steps.tolist())]
                           + [stamps[-1:]])
    return times, tree.pose(name, relative_to=tree.parent(name), at=times)  # type: ignore[arg-type]


def _numbers(stack: Transform) -> zip[tuple[list[float], list[float]]]:
    """Each transform of ``stack`` as (translation, rotation ``(x, y, z, w)``) lists."""
    return zip(stack.translation.tolist(), stack.as_quaternion(order="xyzw").tolist())


def in_bulk(make: Callable[..., Transform], columns: Sequence[Any], places: Sequence[str],
            file: str | None) -> Transform:
    """``make(*columns)``: one stack from stacked arguments, in one call. If it refuses, a
    ``FormatError`` names each row it refuses (a translation beyond ±1e150, a sheared
    matrix) by its place."""
    arrays = [np.asarray(column, dtype=float) for column in columns]
    try:
        return make(*arrays)
    except TransformError as exc:
        problems = []
        for i, place in enumerate(places):
            try:
                make(*(array[i] for array in arrays))
            except TransformError as one:
                problems.append(Problem(f"{place}: {one}", file=file))
        raise FormatError(problems or [Problem(str(exc), file=file)], file=file) from None


def scale_lengths(values: Any, factor: float) -> Any:
    """Lengths ``values`` (a number or an array) times ``factor``, as exactly as floats allow.

    A factor that is one over a whole number (0.01 for centimetres to metres) divides by
    that number instead, so 100 cm is 1.0 m, not 0.9999999999999999.
    """
    if factor == 1.0:
        return values
    inverse = 1.0 / factor
    whole = round(inverse)
    if factor < 1.0 and abs(inverse - whole) <= 1e-9 * whole:
        return values / whole
    return values * factor


def scaled(dq: np.ndarray, factor: float) -> np.ndarray:
    """Dual quaternions ``(..., 8)`` with their translations times ``factor`` (a copy; d = ½ t r
    is linear in t, so only the dual part scales)."""
    out = np.array(dq, dtype=float)
    out[..., 4:] = scale_lengths(out[..., 4:], factor)
    return out


def from_xyzw(translations: np.ndarray, rotations_xyzw: np.ndarray) -> Transform:
    """Transforms from translations and rotations ``(x, y, z, w)``."""
    return Transform.from_quaternion(rotations_xyzw, order="xyzw", translation=translations)
