"""Samples and edges in bulk: one Transform call for many, not one per frame.

Building or reading a ``Transform`` costs microseconds of checks each time; a file with
100 000 frames makes them all at once instead.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from .._errors import FormatError, Problem, TransformError
from .._transform import Transform
from .._graph import FrameTree

__all__ = ["MAX_JOINT_STEP", "Edge", "edges_of", "edges_of_samples", "from_xyzw", "in_bulk", "pose_samples", "scaled"]

#: The largest turn of a moving joint between two samples written for formats that
#: interpolate poses (glTF's LINEAR, tf2's lookup), which turn the short way.
MAX_JOINT_STEP = math.pi / 2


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


def scaled(dq: np.ndarray, factor: float) -> np.ndarray:
    """Dual quaternions ``(..., 8)`` with their translations times ``factor`` (a copy; d = ½ t r
    is linear in t, so only the dual part scales)."""
    out = np.array(dq, dtype=float)
    if factor != 1.0:
        out[..., 4:] *= factor
    return out


def from_xyzw(translations: np.ndarray, rotations_xyzw: np.ndarray) -> Transform:
    """Transforms from translations and rotations ``(x, y, z, w)``."""
    return Transform.from_quaternion(rotations_xyzw, order="xyzw", translation=translations)
