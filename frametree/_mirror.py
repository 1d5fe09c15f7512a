"""``Mirror``: a local ``FrameTree`` kept up to date from a frametree service (tf2's
TransformListener).

A mirror reads ``GET /snapshot`` (every frame, live frames with their samples, and the
``seq`` of the last event it reflects), then follows ``GET /events`` from that event on
(both with ``samples=packed``: raw float64, nothing to parse),
in a background thread, applying each change to its own tree. Queries (``pose``,
``poses``, ``transform_points``, ``latest_time``) are the library's, on that tree, at
library speed: no network on the way.

Joints are replicated as joints (a moving joint from its stamped positions, so it swings
the way the service's does), and a static joint's event is applied as a joint change.
It reads the snapshot again whenever the stream cannot say what changed: a ``bulk`` or
``resync`` event, a gap in ``seq``, a change it cannot apply. A dropped connection is
resumed with ``Last-Event-ID`` (nothing lost or repeated); after a service restart the
service answers with ``resync`` and the mirror takes the new service's state (samples
are held in memory only, so those sent before the restart are gone there too).
"""

from __future__ import annotations

import dataclasses
import ssl
import threading
import time
from collections.abc import Iterable, Mapping
from typing import Any, Self

import httpx
import numpy as np

import frametree as ft

from . import _packed
from ._http import Event, EventStream, raise_for
from ._wait import Changes, Waiting
from ._wire import joint_of, positions_of

__all__ = ["Mirror"]

#: Longest pause between two tries to reach a service that is down.
MAX_BACKOFF = 1.0
#: Seconds without a byte (the service pings every 15 s) before the stream is taken as dead.
READ_TIMEOUT = 40.0


def _tree_of(snapshot: Mapping[str, Any]) -> ft.FrameTree:
    """The snapshot's tree (of either form: JSON or packed samples); its history window is
    set once every frame holds what the service holds, so a scene file's keyframes (never
    trimmed there) are kept whole.

    A joint frame is built as a joint (its origin, ``Joint``); a moving joint is made
    dynamic and given its stamped positions, so it swings as the service's does (the long
    way round if it went so), not the short way between edges. A joint that mimics
    another is given its joint once its leader is made (it then follows it, moving or not).
    """
    tree = ft.FrameTree(length_unit=snapshot["length_unit"])
    followers: list[tuple[str, ft.Joint, str]] = []  # (frame, joint, the joint it mimics)
    for item in snapshot["frames"]:
        name, parent, data = item["name"], item["parent"], item.get("joint")
        if data is not None:
            joint = joint_of(data)
            if joint.mimic is not None:
                tree.add_frame(name, parent, ft.Transform.from_dual_quaternion(data["origin"]))
                followers.append((name, joint, data["mimic"]["joint"]))
                continue
            tree.add_frame(name, parent, ft.Transform.from_dual_quaternion(data["origin"]), joint=joint)
            if "interpolation" in item:
                tree.make_dynamic(name, interpolation=item["interpolation"])
                stamps, positions = positions_of(item)
                if len(stamps):
                    tree.set_joint_positions({data["name"]: positions}, stamp=stamps)
        elif "interpolation" in item:
            tree.add_frame(name, parent)
            tree.make_dynamic(name, interpolation=item["interpolation"])
            stamps, dqs = (_packed.decode_frames(item["packed"])[name] if "packed" in item else
                           (np.asarray(item["stamps"], dtype=float), np.asarray(item["dual_quaternions"], dtype=float)))
            if len(stamps):
                tree.set_transform(name, ft.Transform.from_dual_quaternion(dqs), stamp=stamps)
        else:
            tree.add_frame(name, parent, ft.Transform.from_dual_quaternion(item["dual_quaternion"]))
    made = set(tree.joints())
    while followers:  # leaders first, to any depth
        ready = [f for f in followers if f[2] in made]
        if not ready:
            raise ft.FrameTreeError(f"joint {followers[0][1].name!r}: mimic: unknown joint {followers[0][2]!r}")
        for name, joint, _ in ready:
            tree.set_joint(name, joint)
            made.add(str(joint.name))
        followers = [f for f in followers if f not in ready]
    tree.history = snapshot["history"]
    return tree


class _Gap(Exception):
    """The stream cannot say what changed: read the snapshot again."""


class Mirror(Waiting):
    """A replica of a served tree, following its events; use ``with`` or ``close()``.

    Parameters
    ----------
    url : str
        The service.
    headers : mapping
        Sent with every request (the bearer token).
    timeout : float
        Seconds to wait for the first snapshot.
    verify : ssl.SSLContext or bool
        For ``https://``: how the service's certificate is checked (the client's, as
        ``Client(verify=)`` made it).
    """

    def __init__(self, url: str, headers: Mapping[str, str], *, timeout: float = 10.0,
                 verify: ssl.SSLContext | bool = True) -> None:
        self.url = url
        self._headers = dict(headers)
        self._verify = verify
        self._http = httpx.Client(base_url=url, headers=self._headers, timeout=timeout, verify=verify)
        self._lock = threading.Lock()
        self._changed = Changes(self._lock, lambda: self._tree)  # (wakes the waits too: _wait)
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

    def poses(self, frames: Iterable[str] | None = None, *, relative_to: str,
              at: Any = None) -> ft.Transform | list[ft.Transform]:
        """``FrameTree.poses`` on the mirrored tree."""
        with self._lock:
            return self._tree.poses(frames, relative_to=relative_to, at=at)

    def transform_points(self, points: Any, from_frame: str, to_frame: str, *, at: Any = None) -> np.ndarray:
        """``FrameTree.transform_points`` on the mirrored tree."""
        with self._lock:
            return self._tree.transform_points(points, from_frame, to_frame, at=at)

    def velocity(self, frame: str, *, relative_to: str, at: Any = None,
                 expressed_in: str | None = None) -> ft.Twist:
        """``FrameTree.velocity`` on the mirrored tree."""
        with self._lock:
            return self._tree.velocity(frame, relative_to=relative_to, at=at, expressed_in=expressed_in)

    def joint_velocities(self, *, at: Any = None) -> dict[str, Any]:
        """``FrameTree.joint_velocities`` on the mirrored tree."""
        with self._lock:
            return self._tree.joint_velocities(at=at)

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
        raise_for(response)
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
        with EventStream(self.url, self._headers, READ_TIMEOUT, last, packed=True, verify=self._verify) as stream:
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

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _change(tree: ft.FrameTree, event: Event, samples: dict[str, tuple[np.ndarray, ft.Transform]]) -> None:
    """Apply one event (with its ``samples``) to ``tree`` (``FrameTreeError`` if it does not fit).

    A frame event of a moving frame (a moving joint too) does not hold its samples: it is
    not applied (the snapshot is read again). A static joint's is applied as a joint
    change, then the edge it makes must be the event's (else the snapshot is read again:
    a follower whose leader's event comes later, say).
    """
    if event.kind == "samples":
        for item in event.data.get("declared", ()):
            tree.add_frame(item["frame"], item["parent"])
            tree.make_dynamic(item["frame"], interpolation=item["interpolation"])
        for name, (stamps, transforms) in samples.items():
            tree.set_transform(name, transforms, stamp=stamps)
    elif event.kind in ("created", "replaced") and "interpolation" in event.data:
        raise ft.FrameTreeError(f"frame {event.frame!r} moves: read the snapshot")
    elif event.kind in ("created", "replaced"):
        name, data = str(event.frame), event.data.get("joint")
        if event.kind == "created":
            joint = None if data is None else joint_of(data)
            tree.add_frame(name, event.parent, event.transform if data is None else ft.Transform.from_dual_quaternion(data["origin"]), joint=joint)
        else:
            if tree.is_dynamic(name):
                raise ft.FrameTreeError(f"frame {name!r} moves: read the snapshot")
            if tree.parent(name) != event.parent:
                tree.reparent(name, event.parent, keep="transform")
            _set_edge(tree, name, data, event.transform)
        if event.transform is None or not tree.transform(name).approx_equal(event.transform):
            raise ft.FrameTreeError(f"frame {name!r}: the replica's edge is not the service's: read the snapshot")
    elif event.kind == "deleted":
        tree.remove_frame(event.frame, children="reparent")
    elif event.kind == "cleared":
        for name in event.data["frames"]:
            tree.clear_samples(name)


def _set_edge(tree: ft.FrameTree, name: str, data: Mapping[str, Any] | None, transform: ft.Transform | None) -> None:
    """Make static ``name``'s edge ``transform``, or the joint of an event's ``data``: a new
    position of the same joint moves it (and the joints that mimic it); any other change
    gives the frame that joint; then its origin."""
    have = tree.joint(name)
    if data is None:
        if have is not None:
            tree.set_joint(name, None)
        tree.set_transform(name, transform)  # type: ignore[arg-type]
        return
    want = joint_of(data)
    if have != want:
        if want.mimic is None and have is not None and dataclasses.replace(have, position=want.position) == want:
            tree.set_joint_positions({str(want.name): want.position})
        else:
            tree.set_joint(name, want)
    origin = ft.Transform.from_dual_quaternion(data["origin"])
    if tree.joint_origin(name) != origin:
        tree.set_transform(name, origin)
