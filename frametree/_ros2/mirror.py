"""``Ros2Mirror``: a local ``FrameTree`` following a ROS 2 domain's ``/tf`` and ``/tf_static``
over rmw_zenoh, as a tf2 buffer does (the ``ros2`` extra; no ROS installed).

tf2's rules, as ``tf2::BufferCore`` applies them:

* A frame is static or moving from its first message on: a frame first heard on ``/tf_static``
  is static (a later ``/tf`` message replaces its one transform), one first heard on ``/tf``
  moves (a later ``/tf_static`` message adds a sample at its stamp).
* A moving frame keeps ``history`` seconds of samples before its newest (10 s, tf2's cache
  time), interpolated linearly; samples may arrive out of order; one older than the window is
  dropped (counted in ``rejected``, as tf2 warns ``TF_OLD_DATA``).
* ``pose(..., at=None)`` is at the latest time every moving edge on the path has data (tf2's
  ``Time(0)``: the latest common time).
* A clock that jumps back (a looping bag, a simulator reset): with ``jump_back=s``, a sample
  more than ``s`` seconds older than its frame's newest clears that frame's samples first
  (``FrameTree``'s ``jump_back``, as ``BusMirror``'s; tf2_ros clears its buffer when ROS time
  jumps back); without, it is taken as tf2 takes it (out of order, or too old).
* A frame whose parent is not known yet hangs below a root of that name until the parent's
  own transform arrives. A frame id's leading ``/`` is dropped (tf2's rule); a transform
  that is not one (a rotation whose squared norm is more than 0.01 from 1, a frame that is
  its own parent, one that would close a cycle) is left out, logged on ``frametree.ros2``
  and counted in ``rejected``. A frame whose parent changes is moved below its new parent
  and its samples start again (tf2 keeps the old parent for older times; a frametree frame
  has one parent).

Several namespaces may be followed at once (``namespace=["", "/robot1"]``), into one tree;
``namespace={"/robot1": "robot1/", "/robot2": "robot2/"}`` puts each namespace's prefix
before every frame name its messages bring, parents too (``frametree import --prefix``'s
rule), so two robots that name their links alike do not collide: ``robot1/base_link``.

``/tf_static`` is read with zenoh-ext's advanced subscriber (history of every publisher,
late-publisher detection, heartbeat recovery), as rmw_zenoh reads a transient-local topic,
so statics published before the mirror started arrive; ``/tf`` with a plain subscriber.
"""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import Iterable, Mapping
from typing import Any, TypeAlias, cast

from .._busmirror import BusMirror
from .._errors import FrameTreeError
from .._formats._ros import TfSample, seconds
from .._graph import FrameTree
from .._graph.graft import prefix_problem
from .._mirror import Mirror
from .._transform import Transform
from . import keys
from .codec import decode_tf, unpack_attachment
from .session import DEFAULT_ROUTER, Graph, open_session, require

__all__ = ["Ros2Mirror", "Namespaces", "namespace_prefixes"]

log = logging.getLogger("frametree.ros2")
_IDENTITY = Transform.identity()

#: What ``namespace=`` takes: one namespace, several, or each mapped to the prefix of its frames.
Namespaces: TypeAlias = str | Iterable[str] | Mapping[str, str]


def namespace_prefixes(namespace: Namespaces) -> dict[str, str]:
    """``namespace`` as ``{namespace: prefix}`` (each namespace written ``""`` or ``/robot1``):
    a name or names (no prefix), or a mapping of each to the prefix of its frames.

    Raises
    ------
    FrameTreeError
        A namespace that is not a ROS name, a prefix that breaks the frame-name rule, none at all.
    """
    if isinstance(namespace, str):
        items: list[tuple[Any, Any]] = [(namespace, "")]
    elif isinstance(namespace, Mapping):
        items = list(namespace.items())
    elif isinstance(namespace, Iterable):
        items = [(name, "") for name in namespace]
    else:
        raise FrameTreeError(f"namespace: expected a ROS name such as '/robot1', names, or a mapping of each to "
                             f"a prefix, got {type(namespace).__name__}")
    if not items:
        raise FrameTreeError("namespace: expected at least one namespace ('' for /tf), got none")
    out: dict[str, str] = {}
    for name, prefix in items:
        problem = prefix_problem(prefix)
        if problem is not None:
            raise FrameTreeError(f"namespace {name!r}: {problem}")
        out[keys.topic_name("tf", name).removesuffix("/tf")] = prefix
    return out


class Ros2Mirror(Mirror):
    """A local ``FrameTree`` following ``/tf`` and ``/tf_static`` of a ROS 2 domain (rmw_zenoh,
    Jazzy and later), with tf2's semantics (see the module's rules); use ``with`` or ``close()``.

    Queries are a ``Mirror``'s: ``pose(..., at=)``, ``poses``, ``transform_points``,
    ``latest_time``, ``time_range``, ``tree()``, ``wait_for(frame, stamp)``. Lengths are
    metres, as ROS's. ``seq`` counts the messages applied, ``rejected`` the messages and
    transforms left out.

    Parameters
    ----------
    connect : str or iterable of str
        The zenoh endpoint(s) of the robot's ``rmw_zenohd`` router (``tcp/<robot>:7447``).
    domain : int
        The ``ROS_DOMAIN_ID``.
    namespace : str, iterable of str, or mapping of str to str
        Follow ``/<namespace>/tf`` and ``/<namespace>/tf_static`` (``""``: ``/tf``); several
        namespaces at once; or each namespace mapped to a prefix that goes before every frame
        name its messages bring (``{"/robot1": "robot1/"}``: ``robot1/base_link``).
    mode : {"client", "peer"}
        A zenoh client of the router (from another machine), or a peer as ROS nodes are.
    config : path, optional
        A zenoh configuration file instead (``connect`` and ``mode`` override it where given).
    distro : {"jazzy", "kilted", "rolling", "humble"}
        The robot's ROS 2 distribution: Jazzy and later put the type hash in their keys;
        Humble's rmw_zenoh writes ``TypeHashNotSupported`` there (0.1.2 and later, whose
        attachment is the 33-byte one; not tested against a Humble node).
    history : float
        Seconds of samples kept before each moving frame's newest (tf2's cache time).
    jump_back : float, optional
        Clear a moving frame's samples when one arrives this many seconds before its
        newest (off by default; ``FrameTree``'s ``jump_back``).
    node : str or None
        The ROS node name frametree appears as in the ROS graph (``None``: no liveliness tokens).
    timeout : float
        Seconds ``wait_for`` waits by default.

    Raises
    ------
    MissingExtraError
        ``eclipse-zenoh`` (1.5 or later) or ``rosbags`` is not installed.
    FrameTreeError
        A bad domain, namespace or mode, or zenoh could not open the session.
    """

    def __init__(self, connect: str | Iterable[str] | None = DEFAULT_ROUTER, *, domain: int = 0,
                 namespace: Namespaces = "", mode: str = "client", config: str | os.PathLike[str] | None = None,
                 distro: str = "jazzy",
                 history: float = 10.0, jump_back: float | None = None, node: str | None = "frametree_mirror",
                 timeout: float = 10.0) -> None:
        zenoh, ext = require()
        self.namespaces = namespace_prefixes(namespace)
        self._hash = keys.type_hash(distro)
        first = next(iter(self.namespaces))
        self.url = keys.data_key(domain, keys.topic_name("tf", first), type_hash=self._hash)
        self.domain, self.namespace, self.timeout = domain, first, timeout
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)
        self._serial = threading.Lock()  # one message at a time (zenoh calls back from its threads)
        self._tree = FrameTree(history=history, jump_back=jump_back)
        self._static: set[str] = set()  # frames first heard on /tf_static
        self._standing_in: set[str] = set()  # roots made for parents not heard of yet
        self.instance, self.seq, self.snapshots, self.rejected = "ros2", 0, 0, 0
        self._ignored: set[bytes] = set()  # publisher GIDs whose messages are not taken
        self._session = open_session(zenoh, connect, mode, config)
        try:
            self._subscribe(ext, domain, node)
        except BaseException:
            self._session.close()
            raise

    def _subscribe(self, ext: Any, domain: int, node: str | None) -> None:
        """Declare the subscribers of each namespace and the graph's tokens (the node in the first namespace)."""
        self._graph = Graph(self._session, domain, self.namespace, node, self._hash)
        self._subscribers = []
        for namespace, prefix in self.namespaces.items():
            tf, tf_static = (keys.topic_name(name, namespace) for name in keys.TOPICS)
            self._subscribers += [
                self._session.declare_subscriber(keys.data_key(domain, tf, type_hash=self._hash),
                                                 lambda sample, p=prefix: self._receive(sample, False, p)),
                ext.declare_advanced_subscriber(
                    self._session, keys.data_key(domain, tf_static, type_hash=self._hash),
                    lambda sample, p=prefix: self._receive(sample, True, p),
                    history=ext.HistoryConfig(detect_late_publishers=True, max_samples=100),
                    recovery=ext.RecoveryConfig(heartbeat=True), subscriber_detection=True)]
            self._graph.entity("MS", tf, keys.qos_text(depth=100, transient_local=False))
            self._graph.entity("MS", tf_static, keys.qos_text(depth=100, transient_local=True))

    def wait_for(self, frame: str, stamp: float | None = None, timeout: float | None = None) -> bool:
        """Wait until the mirror holds ``frame`` (with a sample at ``stamp`` or later, if given),
        at most ``timeout`` seconds (the mirror's ``timeout`` by default); whether it does."""
        return BusMirror.wait_for(cast(BusMirror, self), frame, stamp, self.timeout if timeout is None else timeout)

    # ------------------------------------------------------------------ receiving
    def _receive(self, sample: Any, static: bool, prefix: str = "") -> None:
        where = f"{'/tf_static' if static else '/tf'} message on {sample.key_expr}"
        try:
            if sample.attachment is None:
                raise FrameTreeError(f"{where}: no attachment (every rmw_zenoh publisher sends one)")
            if unpack_attachment(sample.attachment.to_bytes()).gid in self._ignored:
                return  # (a publisher of this process that asked not to be heard: a bridge's own)
            samples, problems = decode_tf(sample.payload.to_bytes(), where, static=static)
            if prefix:
                samples = [one._replace(parent=prefix + one.parent, child=prefix + one.child) for one in samples]
        except FrameTreeError as exc:
            self._reject(str(exc))
            return
        except Exception as exc:  # a follower never stops for one message
            self._reject(f"{where}: {type(exc).__name__}: {exc}")
            return
        for problem in problems:
            self._reject(problem)
        with self._serial:
            for one in samples:
                try:
                    with self._changed:
                        self._take(one)
                except FrameTreeError as exc:
                    self._reject(f"{where}: frame {one.child!r}: {exc}")
            with self._changed:
                self.seq += 1
                self._changed.notify_all()

    def _reject(self, why: str) -> None:
        with self._lock:
            self.rejected += 1
        log.warning("left out: %s", why)

    def _take(self, sample: TfSample) -> None:
        """Apply one transform (``_changed`` held); ``FrameTreeError`` if it does not fit."""
        tree, child, parent = self._tree, sample.child, sample.parent
        self._check_hang(child, parent)
        if parent not in tree:
            tree.add_frame(parent)
            self._standing_in.add(parent)
        if child not in tree:
            if sample.static:
                tree.add_frame(child, parent, sample.transform)
                self._static.add(child)
            else:
                tree.add_frame(child, parent, sample.transform, stamp=seconds(sample.stamp_ns))
            return
        if child in self._standing_in:  # the frame it stood for: where it hangs, and what kind it is
            self._standing_in.discard(child)
            tree.reparent(child, parent, keep="transform")
            if sample.static:
                tree.set_transform(child, sample.transform)
                self._static.add(child)
            else:
                tree.make_dynamic(child)
                tree.set_transform(child, sample.transform, stamp=seconds(sample.stamp_ns))
            return
        moving = tree.is_dynamic(child)
        if tree.parent(child) != parent:  # a new parent: its samples start again there
            log.info("frame %r moves from below %r to below %r", child, tree.parent(child), parent)
            if moving:
                tree.make_static(child, _IDENTITY)
            tree.reparent(child, parent, keep="transform")
            if moving:
                tree.make_dynamic(child)
        if not moving:
            tree.set_transform(child, sample.transform)
            return
        tree.set_transform(child, sample.transform, stamp=seconds(sample.stamp_ns))

    def _check_hang(self, child: str, parent: str) -> None:
        """``FrameTreeError`` if ``child`` below ``parent`` would close a cycle."""
        above: str | None = parent
        while above is not None and above in self._tree:
            if above == child:
                raise FrameTreeError(f"cannot hang below {parent!r}: {parent!r} hangs below it (a cycle)")
            above = self._tree.parent(above)

    def close(self) -> None:
        """Stop following and close the session (the mirrored tree stays readable)."""
        if not self._session.is_closed():
            self._graph.close()
            for subscriber in self._subscribers:
                subscriber.undeclare()
            self._session.close()

    def __repr__(self) -> str:
        return (f"Ros2Mirror(domain={self.domain}, namespace={self.namespace!r}, frames={len(self._tree)}, "
                f"rejected={self.rejected})")
