"""``BusMirror``: a local ``FrameTree`` following every frame of a zenoh bus scene.

It takes the messages ``frametree._bus`` describes (keys and payloads) as the service
mirror takes events, applying each to its own tree; the queries are the library's.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
from typing import Any

import numpy as np

import frametree as ft

from ._bus import HELD, Bus, decode_joint, decode_samples, decode_static
from ._http import Event
from ._mirror import Mirror, _Gap
from ._wait import Changes

__all__ = ["BusMirror"]

log = logging.getLogger("frametree.bus")


class BusMirror(Mirror):
    """A ``Mirror`` that follows a bus instead of a service: a local ``FrameTree`` holding every
    frame published on the bus scene, with the same queries (``pose(..., at=)``, ``poses``,
    ``transform_points``, ``latest_time``, ``tree()``).

    Changes are applied as the service mirror applies events. A live frame whose parent
    is not known yet hangs below a root of that name until the parent's static frame
    arrives (or its samples, if it is a live frame). A keyframed frame (``keyframes``
    messages) is a moving frame holding exactly its last message's keyframes, however far
    apart in time (the ``history`` window trims live frames' samples only). ``seq`` counts
    the messages applied, ``rejected`` those ignored (logged). A ``clear`` message empties a
    live frame; with ``jump_back`` (seconds, ``FrameTree``'s), samples that go back further
    than that before a live frame's newest clear it first (a publisher whose clock restarted).
    """

    def __init__(self, bus: Bus, *, history: float = 10.0, timeout: float = 2.0,
                 jump_back: float | None = None) -> None:
        self.url = bus.key("*", "*")
        self._bus = bus
        self._lock = threading.Lock()
        self._changed = Changes(self._lock, lambda: self._tree)  # (wakes the waits too: _wait)
        self._serial = threading.Lock()  # one message at a time (zenoh calls back from its threads)
        self._tree = ft.FrameTree(history=history, jump_back=jump_back)
        self._standing_in: set[str] = set()  # roots made for parents not heard of yet
        self._keyframed: set[str] = set()  # frames heard of as keyframes
        self._waiting: dict[str, tuple[str, bytes]] = {}  # joints waiting for the joint they mimic: (kind, payload)
        self.instance, self.seq, self.snapshots, self.rejected = "bus", 0, 0, 0
        self._subscriber = bus.subscribe(self._receive)
        for kind in (*HELD, "samples"):  # what was published before this mirror started
            for frame, payload in bus.query(kind, timeout):
                self._receive(kind, frame, payload)

    def _receive(self, kind: str, frame: str, payload: bytes | None) -> None:
        with self._serial:
            self._take(kind, frame, payload)

    def _take(self, kind: str, frame: str, payload: bytes | None) -> None:
        self._waiting.pop(frame, None)
        try:
            joint = None if payload is None or kind in ("samples", "clear") or b'"joint"' not in payload \
                else decode_joint(frame, payload, kind)  # (no second parse of a frame that is no joint)
            if payload is None:
                self._removed(kind, frame)
            elif kind == "clear":
                self._cleared(frame)
            elif joint is not None:
                mimic = joint[2].mimic
                if mimic is not None and mimic.joint not in self._tree.joints():
                    self._waiting[frame] = (kind, payload)  # taken once its leader is here
                    return
                self._joint(frame, *joint)
            elif kind == "samples":
                self._samples(frame, *decode_samples(frame, payload))
            elif kind == "keyframes":
                self._keyframes(frame, *decode_samples(frame, payload, kind))
            else:
                self._static(frame, *decode_static(frame, payload))
        except ft.FrameTreeError as exc:
            with self._lock:
                self.rejected += 1
            log.warning("ignored a bus message: %s", exc)
            return
        known = self._tree.joints()
        for name, (held_kind, held) in list(self._waiting.items()):
            message = decode_joint(name, held, held_kind)
            if message is not None and message[2].mimic is not None and message[2].mimic.joint in known:
                self._take(held_kind, name, held)

    def _event(self, kind: str, frame: str | None, parent: str | None, transform: ft.Transform | None,
               data: dict[str, Any]) -> None:
        try:
            self._apply(Event(self.seq + 1, kind, frame, parent, transform, "bus", data))
        except _Gap:
            raise ft.FrameTreeError(f"frame {frame!r}: {kind} does not fit the mirrored tree") from None

    def _root(self, name: str) -> None:
        """A root standing in for ``name`` until its own message says where it hangs."""
        if name not in self:
            self._event("created", name, None, ft.Transform.identity(), {})
            self._standing_in.add(name)

    def _samples(self, frame: str, parent: str, interpolation: str, stamps: np.ndarray,
                 transforms: ft.Transform) -> None:
        declared: list[dict[str, str]] = []
        if frame in self._keyframed:
            raise ft.FrameTreeError(f"samples of {frame!r}: it is a keyframed frame (its keyframes come whole, "
                                    "on its keyframes key)")
        if frame in self._standing_in:  # a stand-in root becomes the live frame it stood for
            self._root(parent)
            with self._changed:
                self._tree.reparent(frame, parent, keep="transform")
                self._tree.make_dynamic(frame, interpolation=interpolation)
            self._standing_in.discard(frame)
        elif frame in self:
            with self._lock:
                known = (self._tree.parent(frame), self._tree.is_dynamic(frame)
                         and self._tree.interpolation(frame))
            if known != (parent, interpolation):
                raise ft.FrameTreeError(f"samples of {frame!r}: expected parent {known[0]!r} and "
                                        f"{known[1] or 'no'} interpolation as before, got {parent!r} and "
                                        f"{interpolation}")
        else:
            self._root(parent)
            declared = [{"frame": frame, "parent": parent, "interpolation": interpolation}]
        dq = transforms.dual_quaternion.reshape(-1, 8)
        self._event("samples", None, None, None, {"declared": declared, "frames": {
            frame: {"stamps": stamps, "dual_quaternions": dq}}})

    def _static(self, frame: str, parent: str | None, transform: ft.Transform,
                joint: dict[str, Any] | None = None) -> None:
        """A static frame (with ``joint``, as ``GET /snapshot`` carries it, a static joint), applied
        as the service mirror applies a frame event."""
        if parent is not None:
            self._root(parent)
        if frame in self._keyframed:  # it holds still from now on
            self._check_hang(frame, parent)
            with self._changed:
                self._still(frame)
                self._keyframed.discard(frame)
        self._event("replaced" if frame in self else "created", frame, parent, transform,
                    {} if joint is None else {"joint": joint})
        self._standing_in.discard(frame)

    def _still(self, frame: str) -> None:
        """Make ``frame`` static (``_changed`` held): a moving joint keeps its newest position."""
        tree = self._tree
        if tree.is_dynamic(frame):
            tree.make_static(frame, None if tree.joint(frame) is not None else ft.Transform.identity())

    def _joint(self, frame: str, parent: str, interpolation: str | None, joint: ft.Joint, origin: ft.Transform,
               stamps: np.ndarray, positions: np.ndarray, data: dict[str, Any]) -> None:
        """A joint frame: it hangs below ``parent`` with ``joint`` at ``origin``; a moving one
        (``interpolation``) holds exactly these stamped positions, a follower moves with its leader."""
        if interpolation is None:
            self._static(frame, parent, origin * joint.motion(), data)
            return
        self._before_keyframes(frame, parent)
        with self._changed:
            tree = self._tree
            have = tree.joint(frame) if frame in tree else None
            following = (have is not None and joint.mimic is not None and tree.is_dynamic(frame)
                         and dataclasses.replace(have, position=joint.position) == joint)
            if frame not in tree:
                tree.add_frame(frame, parent, origin, joint=joint)
            elif not following:  # (a follower that moves with its leader already stays as it is)
                self._still(frame)
                if tree.parent(frame) != parent:
                    tree.reparent(frame, parent, keep="transform")
                tree.set_joint(frame, joint)
            if tree.joint_origin(frame) != origin:
                tree.set_transform(frame, origin)
            if joint.mimic is None:
                tree.make_dynamic(frame, interpolation=interpolation)
                window, tree.history = tree.history, None
                try:
                    if len(stamps):
                        tree.set_joint_positions({joint.name or frame: positions}, stamp=stamps)
                finally:
                    tree.history = window
            self._keyframed.add(frame)
            self._standing_in.discard(frame)
            self._changed_one()

    def _keyframes(self, frame: str, parent: str, interpolation: str, stamps: np.ndarray,
                   transforms: ft.Transform) -> None:
        """Every keyframe of ``frame``: it hangs below ``parent`` and holds these, and only these
        (kept whole: the history window does not trim them)."""
        self._before_keyframes(frame, parent)
        with self._changed:
            tree = self._tree
            if frame not in tree:
                tree.add_frame(frame, parent)
            else:
                self._still(frame)  # (its old keyframes go)
            if tree.joint(frame) is not None:
                tree.set_joint(frame, None)
            if tree.parent(frame) != parent:
                tree.reparent(frame, parent, keep="transform")
            tree.make_dynamic(frame, interpolation=interpolation)
            window, tree.history = tree.history, None
            try:
                tree.set_transform(frame, transforms, stamp=stamps)
            finally:
                tree.history = window
            self._keyframed.add(frame)
            self._standing_in.discard(frame)
            self._changed_one()

    def _before_keyframes(self, frame: str, parent: str) -> None:
        """Refuse keyframes for a live frame; make ``parent`` (a stand-in root if unknown) and
        check that ``frame`` may hang below it."""
        if frame in self and frame not in self._keyframed | self._standing_in and self._tree.is_dynamic(frame):
            raise ft.FrameTreeError(f"keyframes of {frame!r}: it is a live frame (its samples come on its "
                                    "samples key)")
        self._root(parent)
        self._check_hang(frame, parent)

    def _check_hang(self, frame: str, parent: str | None) -> None:
        """``FrameTreeError`` if ``frame`` cannot hang below ``parent`` (a cycle), before any change."""
        with self._lock:
            above = parent
            while above is not None:
                if above == frame:
                    raise ft.FrameTreeError(f"frame {frame!r} cannot hang below {parent!r}: a cycle")
                above = self._tree.parent(above)

    def _changed_one(self) -> None:
        """Count one message applied and wake the waiters (``_changed`` held)."""
        self.seq += 1
        self._changed.notify_all()

    def _kind(self, frame: str) -> str:
        """What ``frame`` is on the bus: ``keyframes``, ``samples`` (a live frame) or ``static``."""
        return "keyframes" if frame in self._keyframed else "samples" if self._tree.is_dynamic(frame) else "static"

    def _cleared(self, frame: str) -> None:
        """A live frame's ``clear``: it drops its samples (ignored for any other frame)."""
        if frame in self._tree and self._kind(frame) == "samples":
            self._event("cleared", None, None, None, {"frames": [frame], "reason": "request"})

    def _removed(self, kind: str, frame: str) -> None:
        """A frame's delete: it goes, unless frames still hang below it: then it stays as a root
        standing in for it (their publishers still name it). A delete of a kind the frame is
        not (any more) is ignored."""
        with self._changed:
            if frame not in self._tree or self._kind(frame) != kind:
                return  # not (or no longer) a frame of that kind
            self._keyframed.discard(frame)
            if self._tree.children(frame):
                self._still(frame)
                if self._tree.joint(frame) is not None:
                    self._tree.set_joint(frame, None)
                self._tree.reparent(frame, None)
                self._standing_in.add(frame)
                self._changed_one()
                return
        self._event("deleted", frame, None, None, {})

    def wait_for(self, frame: str, stamp: float | None = None, timeout: float = 10.0) -> bool:
        """Wait until the mirror holds ``frame`` (with a sample at ``stamp`` or later, if given);
        whether it does."""
        def there() -> bool:
            if frame not in self._tree:
                return False
            if stamp is None:
                return True
            span = self._tree.time_range(frame) if self._tree.is_dynamic(frame) else None
            return span is not None and bool(span[1] >= stamp)

        with self._changed:
            return bool(self._changed.wait_for(there, timeout))

    def close(self) -> None:
        """Stop following (the mirrored tree stays readable; the bus stays open)."""
        try:
            self._subscriber.undeclare()
        except self._bus.zenoh.ZError:  # the session is closed already
            pass

    def __repr__(self) -> str:
        return f"BusMirror(scene={self._bus.scene!r}, frames={len(self._tree)})"
