"""``POST /poses``: its body checked (``poses_request``), before ``samples``' route answers it.

The body is ``{"frames": [A, ...], "relative_to": B, "at": T or [T, ...]}``, with
``"velocity": true`` (and ``"expressed_in": C``) for each pose's twist, as ``GET /velocity``
gives it, and ``"covariance": true`` (``"first"``, ``"fourth"``) for its covariance, as
``FrameTree.pose(..., covariance=)`` gives it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import HTTPProblem
from .routes import _object, _string, check_name, parse_json

__all__ = ["MAX_POSES", "PosesRequest", "poses_request"]

#: Most poses (frames times times) one ``POST /poses`` answers (413 beyond).
MAX_POSES = 100_000


def _times(value: Any) -> Any:
    if value is None:
        return None
    arr = np.asarray(value) if isinstance(value, list) else value
    if isinstance(arr, np.ndarray):
        if arr.dtype.kind not in "if" or arr.ndim != 1 or not np.all(np.isfinite(arr)):
            raise HTTPProblem(422, "invalid_request", f"at: expected a time or a list of times, got "
                              f"{json.dumps(value)[:80]}")
        return arr.astype(float)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise HTTPProblem(422, "invalid_request", f"at: expected a finite time in seconds, got {json.dumps(value)[:80]}")
    return float(value)


@dataclass
class PosesRequest:
    """One ``POST /poses`` body, checked: the frames, the frame they are in, the time(s), whether
    each pose comes with its velocity (``GET /velocity``'s twist) in ``expressed_in``'s axes, and
    with its covariance (``pose(..., covariance=)``: ``False``, ``True``, ``"first"`` or ``"fourth"``)."""

    frames: list[str]
    relative_to: str
    at: Any
    velocity: bool
    expressed_in: str | None
    covariance: bool | str = False


def poses_request(raw: bytes) -> PosesRequest:
    body = _object(parse_json(raw, lambda m, loc: HTTPProblem(422, "invalid_request", m)), "poses body")
    extra = set(body) - {"frames", "relative_to", "at", "velocity", "expressed_in", "covariance"}
    if extra:
        raise HTTPProblem(422, "invalid_request", f"unknown key(s) {sorted(extra)} (expected frames, relative_to, at, "
                          "velocity, expressed_in, covariance)")
    frames = body.get("frames")
    if not isinstance(frames, list) or not all(isinstance(f, str) and f for f in frames):
        raise HTTPProblem(422, "invalid_request", f"frames: expected a list of frame names, got "
                          f"{json.dumps(frames)[:80]}")
    at = _times(body.get("at"))
    count = len(frames) * (len(at) if isinstance(at, np.ndarray) else 1)
    if count > MAX_POSES:
        raise HTTPProblem(413, "too_large", f"poses: expected at most {MAX_POSES} frames times times, got {count}")
    velocity = body.get("velocity", False)
    if not isinstance(velocity, bool):
        raise HTTPProblem(422, "invalid_request", f"velocity: expected true or false, got {json.dumps(velocity)[:80]}")
    expressed_in = body.get("expressed_in")
    if expressed_in is not None:
        if not velocity:
            raise HTTPProblem(422, "invalid_request", "expressed_in: expected it only beside \"velocity\": true "
                              "(it names the axes the velocities are written in)")
        expressed_in = check_name(_string(body, "expressed_in"))
    covariance = body.get("covariance", False)
    if not (isinstance(covariance, bool) or covariance in ("first", "fourth")):
        raise HTTPProblem(422, "invalid_request", f"covariance: expected true, false, \"first\" or \"fourth\", got "
                          f"{json.dumps(covariance)[:80]}")
    return PosesRequest(frames, _string(body, "relative_to"), at, velocity, expressed_in, covariance)
