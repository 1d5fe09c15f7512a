"""The service on a zenoh bus (``frametree serve --zenoh``): a bridge both ways.

* **Service to bus.** It follows the broker like any ``/events`` stream: the samples
  of each accepted ``POST /samples`` batch go out on the bus (one message per frame,
  ``frametree/<scene>/samples/<frame>``, the stacked payload), and the scene file's
  frames as ``frametree/<scene>/static/<frame>``, or ``.../keyframes/<frame>`` with all
  their keyframes for keyframed ones (at start, then whenever one is created, replaced
  or deleted; all again after a ``bulk``, a ``resync`` or a reload of the file); a
  static live frame (a robot's ``/tf_static`` through ``serve --ros2``) as a static frame. A joint
  frame goes out as a joint (``Bus.publish_joint``: its joint as ``GET /snapshot`` has it,
  a moving joint with its stamped positions), so followers swing it the way it went.
* **Bus to service.** Samples other processes publish enter the service as a batch of
  live frames, as ``POST /samples`` would take them (the frame declared on first
  sight, below its ``parent``, which must be a frame of the service); their event's
  ``source`` is ``"bus"``. Static and keyframed frames from the bus do not enter the
  service: the file holds those.
* **Live frames deleted and cleared.** A live frame's ``deleted`` event goes out as a
  zenoh delete on its samples key, a ``cleared`` event as a ``clear`` message per frame
  (before the samples that follow a jump back); both ways: another session's delete or
  ``clear`` of a live frame of the service deletes it (with the live frames below it)
  or drops its samples there, with the same events as ``DELETE /frames`` and
  ``DELETE /samples``.
* **Late followers.** A zenoh ``get`` on ``frametree/<scene>/samples/*`` is answered
  with the live frames' samples the service holds (``Bus.mirror()`` asks at start).

**Who may publish.** With ``accept`` (``serve --zenoh-accept PREFIX``, repeatable), only
samples, deletes and ``clear`` messages of frames whose names start with one of the
prefixes enter the service; the others are dropped, and the log says so once per frame.
At start the bridge warns, in one line on ``frametree.bus``, when its session reaches
beyond loopback without TLS (a ``tcp``/``udp``/``ws`` endpoint on another address, or
multicast scouting): anyone who can reach it may publish frames to the service and read
them. Zenoh's own TLS (``tls/`` endpoints, with mutual TLS for who may connect) is set
up through ``--zenoh-config``.

No echo: what came from the bus is not sent back to it (its event's ``source`` says
so), and the bridge's subscriber takes only other sessions' messages. A message the
service cannot take (bad payload, unknown parent, a frame of the file, more bytes or
samples than ``POST /samples`` takes) is logged on ``frametree.bus`` and dropped, as
``POST /samples`` refuses it: an empty message for a
frame that is not live yet too (it declares nothing), and one with a sample the history
window would drop at once (older than the window before the frame's newest sample,
held or in the message).
"""

from __future__ import annotations

import asyncio
import logging
from typing import Any

import numpy as np
from starlette.concurrency import run_in_threadpool

import frametree as ft

from .auth import is_loopback
from .errors import HTTPProblem
from .events import RAW_FRAMES, Follower, joint_data
from .routes import Context
from .live import Batch, LiveFrames
from .samples import MAX_SAMPLES, SAMPLE_BODY_BYTES, _joint_positions

__all__ = ["Bridge", "plain_endpoints"]

log = logging.getLogger("frametree.bus")

#: Seconds a late follower's query waits for the event loop to read the live frames.
ANSWER_SECONDS = 5.0
#: Most frames outside ``accept`` the log names (once each).
MAX_REFUSED = 10_000
#: Zenoh transports that encrypt (``quic`` is TLS too), and those that never leave the machine.
_SECURE = ("tls", "quic")
_LOCAL = ("unixsock-stream", "unixpipe", "vsock")


def plain_endpoints(endpoints: dict[str, Any]) -> list[str]:
    """The endpoints of ``Bus.endpoints()`` that reach beyond loopback without TLS (and
    ``multicast scouting`` when it is on)."""
    plain = []
    for endpoint in [*endpoints["listen"], *endpoints["connect"]]:
        proto, _, address = endpoint.partition("/")
        host = address.split("#")[0].split("?")[0].rpartition(":")[0] or address
        if proto.lower() not in (*_SECURE, *_LOCAL) and not is_loopback(host.strip("[]")):
            plain.append(endpoint)
    return plain + (["multicast scouting"] if endpoints["multicast"] else [])


class Bridge:
    """Bridge the service behind ``ctx`` and ``live`` to ``bus`` (``start`` and ``stop`` on the
    event loop)."""

    def __init__(self, bus: ft.Bus, ctx: Context, live: LiveFrames, accept: tuple[str, ...] = ()) -> None:
        self.bus, self.ctx, self.live = bus, ctx, live
        self.accept = accept
        self._refused: set[str] = set()  # frames outside accept the log has named
        self._published: dict[str, str] = {}  # file frames published: name -> "static" or "keyframes"

    async def start(self) -> None:
        plain = plain_endpoints(self.bus.endpoints())
        if plain:
            log.warning("the zenoh bridge reaches beyond loopback without TLS (%s): anyone who can reach it may "
                        "publish frames to this service and read them; use tls/ endpoints (--zenoh-config) and "
                        "--zenoh-accept PREFIX", ", ".join(plain))
        self._loop = asyncio.get_running_loop()
        self._follower = Follower(self.ctx.broker, self._forward, name="frametree-bus", what="publish on the bus",
                                  log=log)
        self._follower.start()
        self._publish_file()
        self._subscriber = self.bus.subscribe(self._received, remote_only=True)
        self._queryable = self.bus.session.declare_queryable(self.bus.keys("samples"), self._answer)

    async def stop(self) -> None:
        for entity in (self._subscriber, self._queryable):
            try:
                entity.undeclare()
            except self.bus.zenoh.ZError:  # the session is closed already
                pass
        await self._follower.stop()

    # ------------------------------------------------------------------ service to bus
    async def _forward(self, event: dict[str, Any]) -> None:
        """One event of the service, to the bus (what came from the bus is not sent back)."""
        kind = event["kind"]
        echo = event.get("source") == "bus"
        if kind == "samples":
            if not echo:  # JSON work off the loop
                await run_in_threadpool(self._send_samples, event[RAW_FRAMES].frames, dict(self.live.frames))
        elif kind == "cleared":
            for name in [] if echo else event["frames"]:
                self.bus.clear_samples(name)
        elif kind == "deleted" and event.get("live") and event["frame"] not in self._published:
            if not echo:
                self.bus.remove_live(event["frame"])
        elif kind in ("created", "replaced", "deleted"):
            self._publish_file([event["frame"]])
        elif kind in ("bulk", "resync", "reloaded"):
            if kind == "resync":
                log.warning("the bus bridge fell behind the service: some samples were not published")
            self._publish_file()

    def _send_samples(self, frames: dict[str, tuple[np.ndarray, np.ndarray]],
                      live: dict[str, tuple[str, str]]) -> None:
        """One ``samples`` event's frames (stamps, dual quaternions), one message each (a worker thread)."""
        for name, (stamps, dq) in frames.items():
            if name in live:
                payload = self.bus.samples_payload(*live[name], stamps, ft.Transform.from_dual_quaternion(dq))
                self.bus.put_samples(name, payload)

    def _publish_file(self, names: list[str] | None = None) -> None:
        """Publish the file frames ``names`` (all by default), static or keyframed, and the static
        live frames (as static frames); remove those gone. A frame that changed kind is published
        as its new kind before its old key is deleted."""
        tree = self.ctx.live().tree
        for name in names if names is not None else list(dict.fromkeys([*tree, *self._published])):
            was = self._published.pop(name, None)
            if name in tree and (name not in self.live.frames or self.live.is_static(name)):
                parent = tree.parent(name)
                joint = joint_data(tree, name)
                if joint is not None:
                    moving = tree.is_dynamic(name)
                    positions = _joint_positions(*tree.joint_samples(name), False) \
                        if moving and joint["mimic"] is None else {}
                    self.bus.publish_joint(name, joint, parent=parent,  # type: ignore[arg-type]
                                           interpolation=tree.interpolation(name), **positions)
                    self._published[name] = "keyframes" if moving else "static"
                elif tree.is_dynamic(name):
                    stamps, keyframes = tree.samples(name)
                    self.bus.publish_keyframes(name, keyframes, stamps, parent=parent,
                                               interpolation=tree.interpolation(name))
                    self._published[name] = "keyframes"
                else:
                    pose = ft.Transform.identity() if parent is None else tree.pose(name, relative_to=parent)
                    self.bus.publish_static(name, pose, parent=parent)
                    self._published[name] = "static"
            if was is not None and was != self._published.get(name):
                (self.bus.remove_keyframes if was == "keyframes" else self.bus.remove_static)(name)

    def _answer(self, query: Any) -> None:
        """A late follower's query for samples (a zenoh thread): the live frames', read on the loop."""
        try:
            answers = asyncio.run_coroutine_threadsafe(self._held(), self._loop).result(ANSWER_SECONDS)
        except Exception as exc:  # the service is stopping, or too busy to answer in time
            log.warning("did not answer a bus query for samples: %s", exc)
            return
        for name, payload in answers:
            name_key = self.bus.key("samples", name)
            if query.key_expr.intersects(name_key):
                query.reply(name_key, payload)

    async def _held(self) -> list[tuple[str, bytes]]:
        tree = self.ctx.live().tree
        held = [(name, parent, interpolation, *tree.samples(name))
                for name, (parent, interpolation) in self.live.moving().items() if name in tree]
        return [(name, self.bus.samples_payload(parent, interpolation, stamps, samples))
                for name, parent, interpolation, stamps, samples in held if len(stamps)]

    # ------------------------------------------------------------------ bus to service
    def _received(self, kind: str, frame: str, payload: bytes | None) -> None:
        """A message from another session (a zenoh thread): samples, a live frame's delete or
        ``clear`` go to the event loop, samples within ``POST /samples``'s limits (a bigger
        message is logged and dropped unread: parsing it would hold the GIL, and with it the
        event loop, for seconds); a frame outside ``accept`` is dropped (logged once)."""
        if kind in ("samples", "clear") and self.accept and not frame.startswith(self.accept):
            if frame not in self._refused and len(self._refused) < MAX_REFUSED:
                self._refused.add(frame)
                log.warning("ignored bus %s of %r: expected a frame under --zenoh-accept %s (said once a frame)",
                            kind if kind == "clear" else "samples" if payload is not None else "delete", frame,
                            ", ".join(self.accept))
            return
        if kind == "clear" or kind == "samples" and payload is None:
            self._loop.call_soon_threadsafe(self._live_change, kind, frame)
            return
        if kind != "samples" or payload is None:
            return
        if len(payload) > SAMPLE_BODY_BYTES:
            log.warning("ignored bus samples of %r: expected a message of at most %d bytes (as POST /samples), "
                        "got %d; publish fewer samples a message", frame, SAMPLE_BODY_BYTES, len(payload))
            return
        try:
            parent, interpolation, stamps, transforms = self.bus.decode_samples(frame, payload)
        except ft.FrameTreeError as exc:
            log.warning("ignored a bus message: %s", exc)
            return
        if len(stamps) > MAX_SAMPLES:
            log.warning("ignored bus samples of %r: expected at most %d samples a message (as POST /samples), "
                        "got %d", frame, MAX_SAMPLES, len(stamps))
            return
        batch = Batch.of([(frame, parent, interpolation)], [frame] * len(stamps), stamps, transforms)
        self._loop.call_soon_threadsafe(self._ingest, frame, batch)

    def _ingest(self, frame: str, batch: Batch) -> None:
        """Bus samples into the service, as ``POST /samples`` adds them (on the loop); a message
        with no samples declares nothing (it changes nothing for a live frame)."""
        if not len(batch.stamps) and frame not in self.live.frames:
            log.warning("ignored bus samples of %r: none, and it is not a live frame (an empty message "
                        "declares nothing)", frame)
            return
        try:
            events = self.live.ingest(self.ctx.live().tree, batch)
        except (ft.FrameTreeError, HTTPProblem) as exc:
            log.warning("ignored bus samples of %r: %s", frame, exc)
            return
        for event in events:
            event["source"] = "bus"
        self.ctx.broker.publish(events)

    def _live_change(self, kind: str, frame: str) -> None:
        """A live frame's delete (with the live frames below it) or ``clear`` from the bus (on
        the loop); ignored for a frame that is not live here."""
        if frame not in self.live.frames:
            return
        tree = self.ctx.live().tree
        events = (self.live.clear(tree, [frame], source="bus") if kind == "clear"
                  else self.live.remove(tree, frame, "delete", source="bus"))
        self.ctx.broker.publish(events)
