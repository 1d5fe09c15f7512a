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
(``encode_frames``/``decode_frames``).
"""

from __future__ import annotations

import base64
import json
import struct
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from ._errors import Problem, SceneError, TransformError
from ._inputs import ZERO_NORM, norms
from ._transform import Transform

__all__ = ["MEDIA_TYPE", "MAGIC", "pack", "split", "checked", "encode_frames", "decode_frames"]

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


def split(raw: bytes) -> tuple[Any, memoryview]:
    """The header (parsed JSON) and the payload of a packed body; ``PackedError`` if it is not one."""
    if len(raw) < _HEAD.size or raw[:4] != MAGIC:
        raise PackedError(f"expected a packed samples body starting with {MAGIC!r} and a header length, "
                          f"got {bytes(raw[:8])!r}")
    _, size = _HEAD.unpack_from(raw)
    if _HEAD.size + size > len(raw):
        raise PackedError(f"expected a header of {size} bytes after the first {_HEAD.size}, got a body of "
                          f"{len(raw)} bytes")
    try:
        header = json.loads(bytes(raw[_HEAD.size:_HEAD.size + size]).decode("utf-8"))
    except ValueError as exc:
        raise PackedError(f"header: expected UTF-8 JSON, got a header that is not ({exc})") from None
    return header, memoryview(raw)[_HEAD.size + size:]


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
    problems, names, stamps, dqs = [], [], [], []
    at = 0
    for i, (frame, n) in enumerate(entries):
        t, dq = numbers[at:at + n], numbers[at + n:at + 9 * n].reshape(n, 8)
        at += 9 * n
        bad = np.flatnonzero(~np.isfinite(t))
        if len(bad):
            problems.append(Problem(f"expected finite times in seconds, got {float(t[bad[0]])!r}",
                                    location=("samples", i, "stamps", int(bad[0]))))
            continue
        try:
            transforms = Transform.from_dual_quaternion(dq)
        except TransformError:
            j = _first_bad(dq)
            try:  # the library's own message, for the one row
                Transform.from_dual_quaternion(dq[j])
                message = "expected unit dual quaternions"
            except TransformError as exc:
                message = str(exc)
            problems.append(Problem(message, location=("samples", i, "dual_quaternions", j)))
            continue
        names += [frame] * n
        stamps.append(t)
        dqs.append(transforms.dual_quaternion.reshape(-1, 8))
    if problems:
        raise SceneError(problems)
    if not stamps:
        return [], np.empty(0), Transform.from_dual_quaternion(np.empty((0, 8)))
    return names, np.concatenate(stamps), Transform._wrap(np.concatenate(dqs))


def _first_bad(dq: np.ndarray) -> int:
    """The first row of ``dq`` ``Transform.from_dual_quaternion`` refuses (0 if none on its own)."""
    with np.errstate(invalid="ignore", over="ignore"):
        bad = ~np.all(np.isfinite(dq), axis=1) | ~(norms(dq[:, :4]) >= ZERO_NORM)
    if bad.any():
        return int(np.argmax(bad))
    for j in range(len(dq)):
        try:
            Transform.from_dual_quaternion(dq[j])
        except TransformError:
            return j
    return 0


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
