"""``Mirror``: a local ``FrameTree`` kept up to date from a frametree service (tf2's
TransformListener).

A mirror reads ``GET /snapshot`` (every frame, live frames with their samples, and the
``seq`` of the last event it reflects), then follows ``GET /events`` from that event on
(both with ``samples=packed``: raw float64, nothing to parse),
in a background thread, applying each change to its own tree. Queries (``pose``,
``poses``, ``transform_points``, ``latest_time``) are the library's, on that tree, at
library speed: no network on the way.

It reads the snapshot again whenever the stream cannot say what changed: a ``bulk`` or
``resync`` event, a gap in ``seq``, a change it cannot apply. A dropped connection is
resumed with ``Last-Event-ID`` (nothing lost or repeated); after a service restart the
service answers with ``resync`` and the mirror takes the new service's state (samples
are held in memory only, so those sent before the restart are gone there too).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping
from typing import Any

import httpx
import numpy as np

import frametree as ft

from . import _packed
from ._client import Event, EventStream, _raise_for

__all__ = ["Mirror"]

#: Longest pause between two tries to reach a service that is down.
MAX_BACKOFF = 1.0
#: Seconds without a byte (the service pings every 15 s) before the stream is taken as dead.
READ_TIMEOUT = 40.0


def _tree_of(snapshot: Mapping[str, Any]) -> ft.FrameTree:
    """The snapshot's tree; its history window is set once every frame holds what the
    service holds, so a scene file's keyframes (never trimmed there) are kept whole."""
    tree = ft.FrameTree(length_unit=snapshot["length_unit"])
    for item in snapshot["frames"]:
        name, parent = item["name"], item["parent"]
        if "interpolation" in item:
            tree.add_frame(name, parent)
            tree.make_dynamic(name, interpolation=item["interpolation"])
            stamps, dqs = _packed.decode_frames(item["packed"])[name]
            if len(stamps):
                tree.set_transform(name, ft.Transform.from_dual_quaternion(dqs), stamp=stamps)
        else:
            tree.add_frame(name, parent, ft.Transform.from_dual_quaternion(item["dual_quaternion"]))
    tree.history = snapshot["history"]
    return tree


class _Gap(Exception):
    """The stream cannot say what changed: read the snapshot again."""


class Mirror:
    """A replica of a served tree, following its events; use ``with`` or ``close()``.

    Parameters
    ----------
    url : str
        The service.
    headers : mapping
        Sent with every request (the bearer token).
    timeout : float
        Seconds to wait for the first snapshot.
    """

    def __init__(self, url: str, headers: Mapping[str, str], *, timeout: float = 10.0) -> None:
        self.url = url
        self._headers = dict(headers)
        self._http = httpx.Client(base_url=url, headers=self._headers, timeout=timeout)
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)
        self._stop = threading.Event()
        self._stream: EventStream | None = None
        self.instance = ""
        self.seq = 0
        #: How many times the snapshot was read (1 at start).
        self.snapshots = 0
        self._tree = ft.FrameTree()
        self._load()
        self._thread = threading.Thread(target=self._run, name="frametree-mirror", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ queries (the library's)
    def pose(self, frame: str, *, relative_to: str, at: Any = None, source_at: Any = None,
             fixed: str | None = None) -> ft.Transform:
        """``FrameTree.pose`` on the mirrored tree."""
        with self._lock:
            return self._tree.pose(frame, relative_to=relative_to, at=at, source_at=source_at, fixed=fixed)

    def poses(self, frames: Any = None, *, relative_to: str, at: Any = None) -> ft.Transform:
        """``FrameTree.poses`` on the mirrored tree."""
        with self._lock:
            return self._tree.poses(frames, relative_to=relative_to, at=at)

    def transform_points(self, points: Any, from_frame: str, to_frame: str, *, at: Any = None) -> np.ndarray:
        """``FrameTree.transform_points`` on the mirrored tree."""
        with self._lock:
            return self._tree.transform_points(points, from_frame, to_frame, at=at)

    def latest_time(self, frame: str, *, relative_to: str) -> float | None:
        """``FrameTree.latest_time`` on the mirrored tree."""
        with self._lock:
            return self._tree.latest_time(frame, relative_to=relative_to)

    def time_range(self, name: str) -> tuple[float, float] | None:
        """``FrameTree.time_range`` on the mirrored tree."""
        with self._lock:
            return self._tree.time_range(name)

    def __contains__(self, name: object) -> bool:
        with self._lock:
            return name in self._tree

    def tree(self) -> ft.FrameTree:
        """A copy of the mirrored tree, as of now."""
        with self._lock:
            return self._tree.copy()

    def wait(self, seq: int, timeout: float = 10.0) -> bool:
        """Wait until the mirror reflects event ``seq`` (e.g. an ``add_samples`` reply's);
        whether it does."""
        deadline = time.monotonic() + timeout
        with self._changed:
            while self.seq < seq:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._changed.wait(left)
        return True

    # ------------------------------------------------------------------ following
    def _load(self) -> None:
        """Take the service's snapshot as the mirrored tree."""
        response = self._http.get("/snapshot", params={"samples": "packed"})
        _raise_for(response)
        snapshot = response.json()
        tree = _tree_of(snapshot)
        with self._changed:
            self._tree, self.seq, self.instance = tree, int(snapshot["seq"]), snapshot["instance"]
            self.snapshots += 1
            self._changed.notify_all()

    def _run(self) -> None:
        backoff = 0.05
        stale = False
        while not self._stop.is_set():
            try:
                if stale:
                    self._load()
                    stale = False
                self._follow()
                backoff = 0.05
            except _Gap:
                stale = True
            except (ft.FrameTreeError, TimeoutError, httpx.HTTPError, OSError, StopIteration):
                if self._stop.wait(backoff):  # the service is away: try again, resuming where we were
                    return
                backoff = min(2 * backoff, MAX_BACKOFF)
            except Exception:  # anything unexpected: start again from a snapshot
                stale = True
                if self._stop.wait(backoff):
                    return

    def _follow(self) -> None:
        last = f"{self.instance}-{self.seq}"
        with EventStream(self.url, self._headers, READ_TIMEOUT, last, packed=True) as stream:
            self._stream = stream
            if self._stop.is_set():
                return
            for event in stream:
                self._apply(event)
            if not self._stop.is_set():
                raise TimeoutError("the event stream ended")

    def _apply(self, event: Event) -> None:
        if event.kind in ("resync", "bulk"):
            raise _Gap
        if event.seq <= self.seq:
            return  # reflected in the snapshot already
        if event.seq != self.seq + 1:
            raise _Gap
        try:
            samples = event.samples()  # decoded and checked outside the lock
        except (ft.FrameTreeError, ValueError, KeyError):
            raise _Gap from None
        with self._changed:
            try:
                _change(self._tree, event, samples)
            except ft.FrameTreeError:
                raise _Gap from None
            self.seq = event.seq
            self._changed.notify_all()

    def close(self) -> None:
        """Stop following (the mirrored tree stays readable)."""
        self._stop.set()
        stream = self._stream
        if stream is not None:
            try:
                stream.close()
            except Exception:  # closing a stream another thread reads may complain; it is closed
                pass
        self._thread.join(5.0)
        self._http.close()

    def __enter__(self) -> Mirror:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _change(tree: ft.FrameTree, event: Event, samples: dict[str, tuple[np.ndarray, ft.Transform]]) -> None:
    """Apply one event (with its ``samples``) to ``tree`` (``FrameTreeError`` if it does not fit)."""
    if event.kind == "samples":
        for item in event.data.get("declared", ()):
            tree.add_frame(item["frame"], item["parent"])
            tree.make_dynamic(item["frame"], interpolation=item["interpolation"])
        for name, (stamps, transforms) in samples.items():
            tree.set_transform(name, transforms, stamp=stamps)
    elif event.kind in ("created", "replaced") and "interpolation" in event.data:
        raise ft.FrameTreeError(f"frame {event.frame!r} moves: read the snapshot")
    elif event.kind == "created":
        tree.add_frame(event.frame, event.parent, event.transform)
    elif event.kind == "replaced":
        if tree.is_dynamic(event.frame):
            raise ft.FrameTreeError(f"frame {event.frame!r} moves: read the snapshot")
        if tree.parent(event.frame) != event.parent:
            tree.reparent(event.frame, event.parent, keep="transform")
        tree.set_transform(event.frame, event.transform)
    elif event.kind == "deleted":
        tree.remove_frame(event.frame, children="reparent")
