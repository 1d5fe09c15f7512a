"""``Ros2Publisher``: a tree's frames on a ROS 2 domain's ``/tf_static`` and ``/tf`` over rmw_zenoh,
as tf2's broadcasters send them (the ``ros2`` extra; no ROS installed).

* ``/tf_static`` goes out as tf2's ``StaticTransformBroadcaster`` sends it: one ``TFMessage``
  holding every static transform sent so far (a new one for a frame replaces the old), from a
  zenoh-ext advanced publisher configured as rmw_zenoh configures a reliable transient-local
  publisher of depth 1: a cache of the last message (late joiners get it), publisher detection,
  sample-miss detection with a 0.5 s sporadic heartbeat.
* ``/tf`` carries samples of moving frames, from a plain reliable publisher (depth 100 and
  volatile, as tf2's ``TransformBroadcaster``).
* Every message has rmw_zenoh's 33-byte attachment: the publisher's sequence number (from 1),
  the source time now (ns since the epoch) and the publisher's GID.
* Liveliness tokens make the publisher a ROS node (``node``, default ``frametree``) with a
  publisher on each topic, as ``ros2 node list`` and ``ros2 topic info`` show them.

Translations go out in metres (ROS's unit): a tree's are converted from its length unit.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Collection, Iterable
from typing import Any, Self

import numpy as np

from .._errors import FrameTreeError
from .._formats._edges import metres_per_unit, pose_samples, scaled
from .._formats._ros import TfSample, frame_id, nanoseconds
from .._formats._json import Checker
from .._graph import FrameTree
from .._transform import Transform
from . import keys
from .codec import encode_tf, pack_attachment
from .session import DEFAULT_ROUTER, Graph, open_session, require

__all__ = ["Ros2Publisher"]

#: rmw_zenoh's sample-miss heartbeat of a reliable transient-local publisher, in seconds.
HEARTBEAT = 0.5


class Ros2Publisher:
    """Publishes frames on ``/tf_static`` and ``/tf`` of a ROS 2 domain; use ``with`` or ``close()``.

    Parameters are ``Ros2Mirror``'s (``connect``, ``domain``, ``namespace``, ``mode``, ``config``,
    ``distro``, ``node``).

    Raises
    ------
    MissingExtraError
        ``eclipse-zenoh`` (1.5 or later) or ``rosbags`` is not installed.
    FrameTreeError
        A bad domain, namespace or mode, or zenoh could not open the session.
    """

    def __init__(self, connect: str | Iterable[str] | None = DEFAULT_ROUTER, *, domain: int = 0,
                 namespace: str = "", mode: str = "client", config: str | os.PathLike[str] | None = None,
                 distro: str = "jazzy",
                 node: str | None = "frametree") -> None:
        zenoh, ext = require()
        topics = {name: keys.topic_name(name, namespace) for name in keys.TOPICS}
        self._hash = keys.type_hash(distro)
        self.domain, self.namespace = domain, namespace
        self._session = open_session(zenoh, connect, mode, config)
        self._sequence = {"tf": 0, "tf_static": 0}
        self._statics: dict[str, TfSample] = {}
        self._lock = threading.Lock()
        try:
            self._declare(zenoh, ext, domain, namespace, node, topics)
        except BaseException:
            self._session.close()
            raise

    def _declare(self, zenoh: Any, ext: Any, domain: int, namespace: str, node: str | None,
                 topics: dict[str, str]) -> None:
        """Declare the publishers and the graph's tokens."""
        self._graph = Graph(self._session, domain, namespace, node, self._hash)
        options = {"reliability": zenoh.Reliability.RELIABLE, "congestion_control": zenoh.CongestionControl.DROP}
        tf, tf_static = (keys.data_key(domain, topics[name], type_hash=self._hash) for name in keys.TOPICS)
        self._publishers = {
            "tf": self._session.declare_publisher(tf, **options),
            "tf_static": ext.declare_advanced_publisher(
                self._session, tf_static, cache=ext.CacheConfig(max_samples=1),
                sample_miss_detection=ext.MissDetectionConfig(sporadic_heartbeat=HEARTBEAT),
                publisher_detection=True, **options)}
        self._gids = {
            "tf": keys.gid(self._graph.entity("MP", topics["tf"], keys.qos_text(depth=100, transient_local=False))),
            "tf_static": keys.gid(self._graph.entity("MP", topics["tf_static"],
                                                     keys.qos_text(depth=1, transient_local=True)))}

    # ------------------------------------------------------------------ sending
    def send_static(self, frame: str, transform: Transform, *, parent: str, stamp: float | None = None) -> None:
        """Send ``tf_parent_frame`` (metres) on ``/tf_static``, with every static sent before;
        ``stamp`` in seconds (now by default)."""
        self.send_statics([self._sample(frame, parent, transform, stamp, static=True)])

    def publish_static(self, tree: FrameTree, *, stamp: float | None = None) -> int:
        """Send every static edge of ``tree`` (each non-root frame that does not move) on
        ``/tf_static``, with every static sent before; how many the message holds."""
        return self.send_statics(self.static_samples(tree, stamp))

    def publish(self, frame: str, transforms: Transform, *, parent: str, stamp: Any) -> None:
        """Send samples of moving ``frame`` on ``/tf``: ``tf_parent_frame`` (metres; one, or a
        stack of N) at ``stamp`` seconds (one, or N), in one message."""
        stamps = np.atleast_1d(np.asarray(stamp, dtype=float))
        stack = transforms.dual_quaternion.reshape(-1, 8)
        if stamps.ndim != 1 or len(stamps) != len(stack) or not np.all(np.isfinite(stamps)):
            raise FrameTreeError(f"stamp: expected {len(stack)} finite time(s) in seconds, one per transform, "
                                 f"got {np.asarray(stamp).tolist()!r}"[:200])
        self.put("tf", [self._sample(frame, parent, Transform.from_dual_quaternion(dq), float(t), static=False)
                        for dq, t in zip(stack, stamps.tolist())])

    def publish_tree(self, tree: FrameTree, *, stamp: float | None = None) -> int:
        """Send ``tree``: its static edges on ``/tf_static`` (``publish_static``), and every moving
        frame's samples on ``/tf`` (one message); how many transforms went out."""
        count = self.publish_static(tree, stamp=stamp)
        moving = [one for name in tree for one in self.moving_samples(tree, name)]
        if moving:
            self.put("tf", moving)
        return count + len(moving)

    # ------------------------------------------------------------------ for the bridge
    def static_samples(self, tree: FrameTree, stamp: float | None = None,
                       skip: Collection[str] = ()) -> list[TfSample]:
        """The static edges of ``tree`` (but ``skip``'s), in metres, stamped ``stamp`` (now by default)."""
        metres = metres_per_unit(tree, "ROS")
        return [self._sample(name, str(tree.parent(name)), _in_metres(tree.transform(name), metres), stamp,
                             static=True)
                for name in tree if tree.parent(name) is not None and not tree.is_dynamic(name) and name not in skip]

    def moving_samples(self, tree: FrameTree, name: str, after: float = -np.inf) -> list[TfSample]:
        """Moving frame ``name``'s samples stamped after ``after``, in metres (none for a static frame or a root)."""
        if not tree.is_dynamic(name) or tree.parent(name) is None:
            return []
        metres = metres_per_unit(tree, "ROS")
        stamps, samples = pose_samples(tree, name)
        return [self._sample(name, str(tree.parent(name)), _in_metres(samples[k], metres), t, static=False)
                for k, t in enumerate(stamps.tolist()) if t > after]

    def _sample(self, frame: str, parent: str, transform: Transform, stamp: float | None, *,
                static: bool) -> TfSample:
        c = Checker("")
        for name, what in ((frame, "frame"), (parent, "parent")):
            if frame_id(name, what, c) != name:
                raise FrameTreeError(f"{what}: expected a frame name that is a ROS frame id as it is (tf2 drops a "
                                     f"leading '/'), got {name!r}")
        if frame == parent:
            raise FrameTreeError(f"frame {frame!r}: expected a parent other than itself")
        if not isinstance(transform, Transform) or not transform.single:
            raise FrameTreeError(f"frame {frame!r}: expected one frametree.Transform, got {transform!r}"[:160])
        stamp_ns = time.time_ns() if stamp is None else nanoseconds(float(stamp))
        return TfSample(stamp_ns, parent, frame, transform, static)

    def send_statics(self, samples: list[TfSample]) -> int:
        """Send ``samples`` on ``/tf_static`` with every static sent before (a frame's new one
        replacing its old); how many the message holds."""
        with self._lock:
            held = {**self._statics, **{s.child: s for s in samples}}
            self._put_locked("tf_static", list(held.values()))  # (refuses before anything is sent)
            self._statics = held
        return len(held)

    def put(self, topic: str, samples: list[TfSample]) -> None:
        """Send one message of ``samples`` on ``topic`` (``tf`` or ``tf_static``) as it is."""
        with self._lock:
            self._put_locked(topic, samples)

    def _put_locked(self, topic: str, samples: list[TfSample]) -> None:
        payload = encode_tf(samples)
        self._sequence[topic] += 1
        attachment = pack_attachment(self._sequence[topic], time.time_ns(), self._gids[topic])
        self._publishers[topic].put(payload, attachment=attachment)

    # ------------------------------------------------------------------ closing
    def close(self) -> None:
        """Undeclare the publishers and tokens and close the session."""
        if not self._session.is_closed():
            self._graph.close()
            for publisher in self._publishers.values():
                publisher.undeclare()
            self._session.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Ros2Publisher(domain={self.domain}, namespace={self.namespace!r}, statics={len(self._statics)})"


def _in_metres(transform: Transform, metres: float) -> Transform:
    return transform if metres == 1.0 else Transform.from_dual_quaternion(scaled(transform.dual_quaternion, metres))
