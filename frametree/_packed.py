"""Packed samples: stacks of stamps and dual quaternions as raw little-endian float64.

JSON spends about half a microsecond parsing each number, nine numbers a sample; this
form costs nothing to parse (``numpy.frombuffer``) and is what ``Client.add_samples``
sends for stacks. A ``POST /samples`` body with ``Content-Type:
application/x-frametree-samples`` is::

    b"FTS1" | header length H (uint32, little-endian) | header (H bytes, UTF-8 JSON) | payload

where the header is ``{"declare": [...], "samples": [{"frame": NAME, "count": N}, ...]}``
(``declare`` as in the JSON form) and the payload holds, for each entry of ``samples``
in order, its N stamps and then its N dual quaternions (N x 8 numbers: real w, x, y, z,
then dual w, x, y, z), all float64 little-endian: exactly 72 bytes a sample, nothing
after. It is checked exactly as the JSON stack ``{"frame", "stamps",
"dual_quaternions"}`` is (``checked``), errors located the same way
(``samples[i].dual_quaternions[j]``).

Events and snapshots asked for with ``?samples=packed`` carry samples the same way:
``{"frames": [[NAME, N], ...], "float64": BASE64}``, the payload above per frame
(``encode_frames``/``decode_frames``); a moving joint's stamped positions in a packed
snapshot are ``{"count": N, "float64": BASE64}``, its N stamps then its N positions
(``encode_positions``/``decode_positions``).
"""

from __future__ import annotations

import base64
import json
import struct
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from ._errors import Problem, SceneError, TransformError
from ._transform import Transform, first_refused

__all__ = ["MEDIA_TYPE", "MAGIC", "pack", "split", "checked", "encode_frames", "decode_frames",
           "encode_positions", "decode_positions"]

#: ``Content-Type`` of a packed ``POST /samples`` body.
MEDIA_TYPE = "application/x-frametree-samples"
#: The first four bytes of a packed body.
MAGIC = b"FTS1"
_F8 = np.dtype("<f8")
_HEAD = struct.Struct("<4sI")

Stack = tuple[np.ndarray, np.ndarray]  # stamps (N,), dual quaternions (N, 8)


class PackedError(ValueError):
    """A body that is not in the packed form at all (its framing, not its numbers)."""


def pack(stacks: Iterable[tuple[str, Any, Any]], declare: Iterable[Mapping[str, Any]] = ()) -> bytes:
    """A packed ``POST /samples`` body: ``stacks`` of ``(frame, stamps (N,), dual quaternions (N, 8))``."""
    entries, blocks = [], []
    for frame, stamps, dqs in stacks:
        t = np.ascontiguousarray(stamps, dtype=_F8).reshape(-1)
        dq = np.ascontiguousarray(dqs, dtype=_F8).reshape(-1, 8)
        if len(t) != len(dq):
            raise TransformError(f"frame {frame!r}: expected one stamp per transform, got {len(t)} stamps "
                                 f"and {len(dq)} transforms")
        entries.append({"frame": frame, "count": len(t)})
        blocks += [t.tobytes(), dq.tobytes()]
    header = json.dumps({"declare": list(declare), "samples": entries}, separators=(",", ":")).encode()
    return b"".join([_HEAD.pack(MAGIC, len(header)), header, *blocks])


def split(raw: bytes) -> tuple[bytes, memoryview]:
    """The header (its bytes, JSON to parse as any request body is) and the payload of a packed
    body; ``PackedError`` if it is not one."""
    if len(raw) < _HEAD.size or raw[:4] != MAGIC:
        raise PackedError(f"expected a packed samples body starting with {MAGIC!r} and a header length, "
                          f"got {bytes(raw[:8])!r}")
    _, size = _HEAD.unpack_from(raw)
    if _HEAD.size + size > len(raw):
        raise PackedError(f"expected a header of {size} bytes after the first {_HEAD.size}, got a body of "
                          f"{len(raw)} bytes")
    return bytes(raw[_HEAD.size:_HEAD.size + size]), memoryview(raw)[_HEAD.size + size:]


def checked(entries: list[tuple[str, int]], payload: memoryview) -> tuple[list[str], np.ndarray, Transform]:
    """The samples of a packed payload: ``(frame of each, stamps (N,), transforms)``, checked in full.

    ``entries`` are the header's ``(frame, count)``. The same checks as a JSON stack
    (finite stamps, finite dual quaternions with a non-zero real part, normalised as
    ``Transform.from_dual_quaternion`` does); ``SceneError`` naming the first bad number
    of each entry (``("samples", i, "dual_quaternions", j)``), or the payload's length.
    """
    total = sum(n for _, n in entries)
    if len(payload) != 72 * total:
        raise SceneError(Problem(f"expected {72 * total} bytes of float64 payload after the header (72 a "
                                 f"sample: a stamp and 8 numbers, for {total} samples), got {len(payload)}",
                                 location=("samples",)))
    numbers = np.frombuffer(payload, dtype=_F8)
    names: list[str] = []
    stamps, dqs, spans = [], [], []
    at = 0
    for frame, n in entries:
        stamps.append(numbers[at:at + n])
        dqs.append(numbers[at + n:at + 9 * n].reshape(n, 8))
        spans.append((len(names), n))
        names += [frame] * n
        at += 9 * n
    t = np.concatenate(stamps) if stamps else np.empty(0)
    dq = np.concatenate(dqs) if dqs else np.empty((0, 8))
    if not np.all(np.isfinite(t)):
        raise SceneError([Problem(f"expected finite times in seconds, got {float(t[start + j])!r}",
                                  location=("samples", i, "stamps", j))
                          for i, (start, n) in enumerate(spans) for j in _first(~np.isfinite(t[start:start + n]))])
    try:
        return names, t, Transform.from_dual_quaternion(dq)
    except TransformError:
        pass
    problems = [Problem(refused[1], location=("samples", i, "dual_quaternions", refused[0]))
                for i, (start, n) in enumerate(spans) if (refused := first_refused(dq[start:start + n]))]
    raise SceneError(problems or [Problem("expected unit dual quaternions", location=("samples",))])


def _first(bad: np.ndarray) -> list[int]:
    """``[index of the first true]`` of ``bad``, or ``[]``."""
    return [int(np.argmax(bad))] if bad.any() else []


def encode_frames(frames: Mapping[str, Stack]) -> dict[str, Any]:
    """``{"frames": [[name, N], ...], "float64": BASE64}``: each frame's stamps then dual quaternions."""
    blocks = [b for t, dq in frames.values() for b in (np.asarray(t, _F8).tobytes(), np.asarray(dq, _F8).tobytes())]
    return {"frames": [[name, len(t)] for name, (t, _) in frames.items()],
            "float64": base64.b64encode(b"".join(blocks)).decode("ascii")}


def decode_frames(packed: Mapping[str, Any]) -> dict[str, Stack]:
    """The inverse of ``encode_frames``: each frame's stamps ``(N,)`` and dual quaternions ``(N, 8)``."""
    numbers = np.frombuffer(base64.b64decode(packed["float64"]), dtype=_F8)
    out, at = {}, 0
    for name, n in packed["frames"]:
        out[name] = (numbers[at:at + n], numbers[at + n:at + 9 * n].reshape(n, 8))
        at += 9 * n
    if at != len(numbers):
        raise ValueError(f"packed samples: expected {at} numbers, got {len(numbers)}")
    return out


def encode_positions(stamps: Any, positions: Any) -> dict[str, Any]:
    """``{"count": N, "float64": BASE64}``: a moving joint's N stamps, then its N positions."""
    t, p = np.asarray(stamps, _F8).reshape(-1), np.asarray(positions, _F8).reshape(-1)
    return {"count": len(t), "float64": base64.b64encode(t.tobytes() + p.tobytes()).decode("ascii")}


def decode_positions(packed: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The inverse of ``encode_positions``: stamps ``(N,)`` and positions ``(N,)``."""
    numbers = np.frombuffer(base64.b64decode(packed["float64"]), dtype=_F8)
    n = packed["count"]
    if len(numbers) != 2 * n:
        raise ValueError(f"packed joint positions: expected {2 * n} numbers, got {len(numbers)}")
    return numbers[:n], numbers[n:]
