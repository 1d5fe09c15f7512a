"""``Ros2Bridge``: a frametree service and a ROS 2 domain, both ways (``frametree serve --ros2``),
through the service's public HTTP API (``Client``, its ``Mirror``) and the ROS 2 mirror and publisher.

* **ROS to service.** Every frame the robot sends becomes a live frame of the service, of the
  kind its first message makes it (tf2's rule, as ``Ros2Mirror``'s): one first heard on
  ``/tf`` a moving live frame, each transform a sample; one first heard on ``/tf_static`` a
  static live frame (one pose at every time, no window, the newest message's replacing it:
  a robot restarted with a new calibration, say), held in memory, never written to the scene
  file. A frame is declared on first sight below its parent, which must be a frame of the
  service already (a scene file's frame or a frame the robot sent before); translations are
  converted from metres to the scene's length unit. A frame of the scene file is left alone
  (the file holds it); one whose parent the service does not know yet waits (its newest
  transform), and goes in once the parent is there. A robot's frame deleted in the service
  comes back with the robot's next message of it. One whose parent changes (tf2 allows it)
  is deleted and declared again below its new parent, the robot's frames below it with it.
* **Service to ROS.** The scene's static frames go out on ``/tf_static`` (again whenever the
  service's tree changes), and the samples of its moving frames (live frames posted to it,
  keyframes of the file) on ``/tf``, each sample once.
* **No echo.** What the bridge's own publisher sends is not taken back (its GIDs are ignored),
  and frames that came from the robot are not sent back to it.
"""

from __future__ import annotations

import logging
import threading
from typing import Any

import numpy as np

from .._client import Client
from .._errors import FrameTreeError
from .._formats._edges import metres_per_unit, scaled
from .._formats._ros import TfSample, seconds
from .._graph import FrameTree
from .._transform import Transform
from .mirror import Ros2Mirror, namespace_prefixes
from .publisher import Ros2Publisher

__all__ = ["Ros2Bridge", "bridge_when_ready"]

log = logging.getLogger("frametree.ros2")


class _Forwarding(Ros2Mirror):
    """A ``Ros2Mirror`` that also hands each transform it takes to ``sink``."""

    sink: Any = None

    def _take(self, sample: TfSample) -> None:
        super()._take(sample)
        if self.sink is not None:
            self.sink(sample)


class Ros2Bridge:
    """Bridge the frametree service at ``url`` and a ROS 2 domain both ways, every ``period``
    seconds, in a thread; ``close()`` stops it. ``ros2`` holds ``Ros2Mirror``'s and
    ``Ros2Publisher``'s connection arguments (``connect``, ``domain``, ``namespace``, ``mode``,
    ``config``, ``distro``): the robot's frames come from every namespace ``namespace`` names
    (with its prefix), the service's go out on the first."""

    def __init__(self, url: str, *, token: str | None = None, period: float = 0.1, **ros2: Any) -> None:
        self._client = Client(url, token)
        self._service = self._client.mirror()
        first = next(iter(namespace_prefixes(ros2.get("namespace", ""))))
        self._publisher = Ros2Publisher(**{**ros2, "namespace": first}, node="frametree_bridge")
        self._ros = _Forwarding(**ros2, node=None)
        self._ros._ignored = set(self._publisher._gids.values())
        self._pending: list[TfSample] = []
        self._lock = threading.Lock()
        self._from_ros: dict[str, tuple[str, bool]] = {}  # the robot's frames declared: -> (parent, static)
        self._sent: dict[str, float] = {}  # moving frame -> newest stamp sent on /tf
        self._statics_held: list[tuple[str, str, bytes]] = []
        self._parked: dict[str, TfSample] = {}  # frames whose parent is not in the service yet: their newest
        self._stop = threading.Event()
        self._period = period
        self._ros.sink = self._queue
        self._thread = threading.Thread(target=self._run, name="frametree-ros2-bridge", daemon=True)
        self._thread.start()

    def _queue(self, sample: TfSample) -> None:
        with self._lock:
            self._pending.append(sample)

    def _run(self) -> None:
        while not self._stop.wait(self._period):
            try:
                tree = self._service.tree()
                self._to_service(tree)
                self._to_ros(tree)
            except Exception as exc:  # a service away, a session closed under us: the next round tries again
                log.warning("ros2 bridge: %s: %s", type(exc).__name__, exc)

    def _to_service(self, tree: FrameTree) -> None:
        with self._lock:
            pending, self._pending = [*self._parked.values(), *self._pending], []
        self._parked = {}
        factor = 1.0 / metres_per_unit(tree, "ROS")
        declare: dict[str, dict[str, Any]] = {}
        frames: dict[str, dict[float, np.ndarray]] = {}
        gone: set[str] = set()  # the robot's frames deleted in the service this round, to be declared again
        for sample in pending:
            child = sample.child
            if child in tree and child not in self._from_ros and child not in gone:
                continue  # a frame of the scene file: the file holds it
            if child not in tree:  # (deleted in the service, or not in its mirror yet: declared again, harmless)
                self._from_ros.pop(child, None)
            elif child in self._from_ros and self._from_ros[child][0] != sample.parent:
                self._move(tree, child, gone)
            if child not in self._from_ros and child not in declare:
                if (sample.parent not in tree or sample.parent in gone) and sample.parent not in frames:
                    if child not in self._parked:
                        log.debug("ros2 bridge: %r waits for its parent %r in the service", child, sample.parent)
                    self._parked[child] = sample  # (its newest, offered again next round)
                    continue
                declare[child] = {"frame": child, "parent": sample.parent,
                                  **({"static": True} if sample.static else {"interpolation": "linear"})}
            held = frames.setdefault(child, {})
            if self._from_ros[child][1] if child in self._from_ros else "static" in declare[child]:
                held.clear()  # a static live frame: the newest message's transform is its pose
            held[seconds(sample.stamp_ns)] = scaled(sample.transform.dual_quaternion, factor)
        for child, by_stamp in frames.items():  # one batch a frame: a refused one holds up no other
            stamps = sorted(by_stamp)
            stack = Transform.from_dual_quaternion(np.array([by_stamp[t] for t in stamps]))
            try:
                self._client.add_samples(Client.sample_list(child, stack, stamps),
                                         declare=[declare[child]] if child in declare else [])
            except FrameTreeError as exc:  # (a sample older than the service's window, say)
                log.warning("ros2 bridge: frame %r: %s", child, exc)
                continue
            if child in declare:
                self._from_ros[child] = (declare[child]["parent"], "static" in declare[child])

    def _move(self, tree: FrameTree, child: str, gone: set[str]) -> None:
        """The robot's frame ``child`` has a new parent: delete it in the service, with the live
        frames below it, to be declared again (``child`` below its new parent at once, the robot's
        moving frames below it with their next message, its static ones from this bridge's tree of
        the robot's frames now)."""
        below = [child]
        for name in below:  # (grows as it goes: every descendant)
            below += tree.children(name)
        log.info("ros2 bridge: frame %r moves below %r: declared again there", child, self._ros.tree().parent(child))
        try:
            self._client.remove_frame(child, children="delete")
        except FrameTreeError as exc:  # (gone already)
            log.debug("ros2 bridge: frame %r: %s", child, exc)
        ros = self._ros.tree()
        for name in below:
            known = self._from_ros.pop(name, None)
            gone.add(name)
            parent = ros.parent(name) if name in ros else None
            if name != child and known is not None and known[1] and parent is not None:
                self._queue(TfSample(0, parent, name, ros.transform(name), True))

    def _to_ros(self, tree: FrameTree) -> None:
        statics = self._publisher.static_samples(tree, skip=self._from_ros)
        held = sorted((s.child, s.parent, s.transform.dual_quaternion.tobytes()) for s in statics)
        if statics and held != self._statics_held:  # (again only when they changed)
            self._publisher.send_statics(statics)
            self._statics_held = held
        for name in tree:
            if name not in self._from_ros:
                moving = self._publisher.moving_samples(tree, name, after=self._sent.get(name, -np.inf))
                if moving:
                    self._publisher.put("tf", moving)
                    self._sent[name] = (tree.time_range(name) or (0.0, 0.0))[1]

    def close(self) -> None:
        """Stop bridging; close the sessions and the service's mirror."""
        self._stop.set()
        self._thread.join(5.0)
        self._ros.close()
        self._publisher.close()
        self._service.close()
        self._client.close()


class _Deferred:
    """A ``Ros2Bridge`` made once the service answers (``frametree serve --ros2`` starts it before
    the service listens); ``close()`` stops waiting, or closes the bridge."""

    def __init__(self, url: str, token: str | None, ros2: dict[str, Any]) -> None:
        self._stop = threading.Event()
        self.bridge: Ros2Bridge | None = None
        self._thread = threading.Thread(target=self._start, args=(url, token, ros2), name="frametree-ros2-start",
                                        daemon=True)
        self._thread.start()

    def _start(self, url: str, token: str | None, ros2: dict[str, Any]) -> None:
        with Client(url, token, timeout=2.0) as client:
            while not self._stop.is_set():
                try:
                    client.health()
                    break
                except FrameTreeError:
                    self._stop.wait(0.1)
        if not self._stop.is_set():
            try:
                self.bridge = Ros2Bridge(url, token=token, **ros2)
            except FrameTreeError as exc:
                log.error("ros2 bridge: could not start: %s", exc)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(30.0)
        if self.bridge is not None:
            self.bridge.close()


def bridge_when_ready(url: str, token: str | None = None, **ros2: Any) -> _Deferred:
    """Bridge the service at ``url`` to ROS 2 as soon as it answers; ``close()`` the result."""
    return _Deferred(url, token, ros2)
