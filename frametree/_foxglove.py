"""Foxglove's ``foxglove.FrameTransforms`` message: its JSON schema and its JSON form, for the MCAP
export (``_formats._mcap``) and the service's live Foxglove WebSocket server (``_service.foxglove``).

A ``foxglove.FrameTransform`` is ROS's ``TransformStamped`` under other names: the child's
pose in its parent (``tf_parent_child``), ``timestamp`` as ``sec``/``nsec``, rotation
``(x, y, z, w)``, translation in metres.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

__all__ = ["FRAME_TRANSFORM", "FRAME_TRANSFORMS_SCHEMA", "MANY", "ONE", "frame_transform"]

ONE, MANY = "foxglove.FrameTransform", "foxglove.FrameTransforms"


def _vector(title: str, keys: str) -> dict[str, Any]:
    return {"title": title, "type": "object", "properties": {k: {"type": "number"} for k in keys},
            "required": list(keys)}


#: The JSON schema of one ``foxglove.FrameTransform`` (Foxglove's published one, without descriptions).
FRAME_TRANSFORM: dict[str, Any] = {
    "title": ONE, "type": "object",
    "properties": {
        "timestamp": {"type": "object", "title": "time",
                      "properties": {"sec": {"type": "integer", "minimum": 0},
                                     "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}},
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": _vector("foxglove.Vector3", "xyz"),
        "rotation": _vector("foxglove.Quaternion", "xyzw"),
    },
    "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"],
}
#: The JSON schema of ``foxglove.FrameTransforms`` (Foxglove's, without descriptions).
FRAME_TRANSFORMS_SCHEMA: dict[str, Any] = {
    "title": MANY, "type": "object",
    "properties": {"transforms": {"type": "array", "items": FRAME_TRANSFORM}},
    "required": ["transforms"],
}


def frame_transform(stamp_ns: int, parent: str, child: str, translation: Iterable[float],
                    rotation_xyzw: Iterable[float]) -> dict[str, Any]:
    """One ``foxglove.FrameTransform`` in its JSON form (``stamp_ns`` >= 0, translation in metres)."""
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    return {"timestamp": {"sec": sec, "nsec": nsec}, "parent_frame_id": parent, "child_frame_id": child,
            "translation": dict(zip("xyz", map(float, translation))),
            "rotation": dict(zip("xyzw", map(float, rotation_xyzw)))}
