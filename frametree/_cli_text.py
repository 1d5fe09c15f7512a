"""How the ``frametree`` command prints numbers and poses (one place for every command)."""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from typing import Any

import frametree as ft

__all__ = ["json_lines", "num", "pose_lines", "short_pose", "short_poses", "vec", "write_utf8"]


def num(x: float, digits: int = 6) -> str:
    """A number rounded for reading: 6 significant digits, no ``-0``, no ``1e-16`` noise."""
    if abs(x) < 5e-13:
        x = 0.0
    text = f"{x:.{digits}g}"
    return "0" if text in ("-0", "0") else text


def vec(values: Sequence[float]) -> str:
    """``(x, y, z)`` with each number as ``num`` writes it."""
    return "(" + ", ".join(num(v) for v in values) + ")"


def pose_lines(tf: ft.Transform, unit: str) -> list[str]:
    """``where``'s text: translation, quaternion, axis-angle, roll/pitch/yaw and the matrix."""
    axis, angle = tf.as_axis_angle(degrees=True)
    roll, pitch, yaw = tf.as_rpy(degrees=True)
    w, x, y, z = tf.rotation
    m = tf.as_matrix()
    width = max(len(num(v)) for v in m.ravel())
    rows = ["[" + "  ".join(num(v).rjust(width) for v in row) + "]" for row in m]
    labels = ["translation", "rotation", "axis-angle", "roll/pitch/yaw", "matrix"]
    pad = max(map(len, labels)) + 2
    return [
        f"{'translation':<{pad}}{vec(tf.translation)} {unit}",
        f"{'rotation':<{pad}}w={num(w)} x={num(x)} y={num(y)} z={num(z)}  (quaternion w, x, y, z)",
        f"{'axis-angle':<{pad}}{num(float(angle))} deg about {vec(axis)}",
        f"{'roll/pitch/yaw':<{pad}}{num(roll)}, {num(pitch)}, {num(yaw)} deg  (fixed axes x, y, z)",
        f"{'matrix':<{pad}}" + rows[0],
        *(" " * pad + row for row in rows[1:]),
    ]


def json_lines(report: dict[str, Any]) -> str:
    """JSON with one key a line and the matrix one row a line: full precision, easy to read."""
    lines = []
    for key, value in report.items():
        if key == "matrix":
            rows = ",\n    ".join(json.dumps(row) for row in value)
            text = f"[\n    {rows}\n  ]"
        else:
            text = json.dumps(value)
        lines.append(f"  {json.dumps(key)}: {text}")
    return "{\n" + ",\n".join(lines) + "\n}"


def short_poses(tfs: ft.Transform) -> list[str]:
    """``t=(x, y, z)`` and, when it turns, ``A deg about (ax, ay, az)`` for each of a stack."""
    axes, angles = tfs.as_axis_angle(degrees=True)
    return [f"t={vec(t)}" + ("" if angle < 5e-10 else f"  {num(angle)} deg about {vec(axis)}")
            for t, axis, angle in zip(tfs.translation.tolist(), axes.tolist(), angles.tolist())]


def short_pose(tf: ft.Transform) -> str:
    """``short_poses`` of one transform."""
    return short_poses(ft.Transform.concatenate([tf]))[0]


def write_utf8(text: str) -> None:
    """Write ``text`` to stdout as UTF-8, whatever the locale says."""
    sys.stdout.flush()
    out = getattr(sys.stdout, "buffer", None)
    if out is None:
        sys.stdout.write(text)
    else:
        out.write(text.encode("utf-8", "surrogateescape"))
        out.flush()
