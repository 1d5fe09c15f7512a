"""The service as a Foxglove WebSocket server (``frametree serve --foxglove PORT``).

Foxglove connects to ``ws://HOST:PORT`` (its "Foxglove WebSocket" data source) and its
3-D panel shows the service's frames, moving as they change. The server speaks the
published protocol ``foxglove.websocket.v1`` (JSON text messages, binary message data),
with ``websockets``, the ``foxglove`` install extra:

* on connecting, a client gets ``serverInfo`` and the ``advertise`` of three channels:
  ``/tf``, ``foxglove.FrameTransforms`` in JSON, and ``/scene`` and ``/scene/collision``,
  ``foxglove.SceneUpdate`` in JSON (the frames' visual and collision shapes, as the MCAP
  export writes them: ``_formats._mcap_scene``), each with its JSON schema;
* on ``subscribe`` to ``/tf``, every edge of the tree at once (each frame's pose in its
  parent, a moving frame's newest sample), stamped with the server's clock; then, as
  the service commits changes, a message per change: the frames an edit created or
  replaced (the whole tree again after a ``bulk``, ``resync`` or a reload of the file),
  and the samples of each ``POST /samples`` batch at their own stamps (live frames
  move in Foxglove as they do in the service). ``unsubscribe`` stops them;
* on ``subscribe`` to a scene topic, every frame's shapes on it at once (one entity per
  frame, locked to it, so it moves with the frame; mesh files relative to the scene file,
  embedded); then, when an edit changes a frame's shapes, its entity deleted and sent
  again (Foxglove deletes before it adds; a new pose alone sends nothing: entities are
  locked to their frames), a deleted frame's entity deleted, and after a ``bulk``,
  ``resync`` or reload every entity deleted and the whole scene sent again.

Message data is Foxglove's binary frame: opcode 1, the subscription id (uint32) and the
log time in nanoseconds (uint64), little-endian, then the JSON message. Translations are
metres, converted from the scene's length unit. Samples stamped before 0 (a time
Foxglove's timestamps cannot hold) are not sent. A client that does not offer the
``foxglove.websocket.v1`` subprotocol is closed with code 1002; a client that falls
behind by more than ``SEND_SECONDS`` is closed, so one slow viewer never holds up the
others or the service.

The protocol carries no credentials, so the server is refused with ``--token-reads``
(reads need a token); it listens on the service's ``--host``.
"""

from __future__ import annotations

import asyncio
import json
import logging
import os
import struct
import time
from typing import Any

import frametree as ft

from .._foxglove import FRAME_TRANSFORMS_SCHEMA, MANY, frame_transform
from .._formats._edges import metres_per_unit, scale_lengths
from .._formats._mcap_scene import SCENE_UPDATE, SCENE_UPDATE_SCHEMA, TOPICS, deletion, scene_entities, scene_update
from .._formats._ros import nanoseconds
from .._errors import MissingExtraError
from .._geometry import Geometry
from .events import RAW_FRAMES, Follower
from .routes import Context
from .live import LiveFrames

__all__ = ["SUBPROTOCOL", "FoxgloveServer", "require"]

log = logging.getLogger("frametree.foxglove")

SUBPROTOCOL = "foxglove.websocket.v1"
CHANNEL = 1  # /tf
#: The channel of each scene topic (``/scene``, ``/scene/collision``).
SCENES = {topic: CHANNEL + 1 + k for k, topic in enumerate(TOPICS.values())}
_TOPIC_OF = {channel: topic for topic, channel in SCENES.items()}
#: Seconds a client may take to accept one message before it is closed.
SEND_SECONDS = 5.0
_MESSAGE_DATA = 0x01


def require() -> Any:
    """``websockets``' asyncio server, or ``MissingExtraError`` naming the ``foxglove`` extra."""
    try:
        from websockets.asyncio.server import serve
    except ImportError:
        raise MissingExtraError("websockets", "serve --foxglove", extra="foxglove") from None
    return serve


class FoxgloveServer:
    """A Foxglove WebSocket server on ``host:port`` for the service behind ``ctx`` and ``live``
    (``start`` and ``stop`` on the event loop)."""

    def __init__(self, ctx: Context, live: LiveFrames, host: str, port: int) -> None:
        self.ctx, self.live, self.host, self.port = ctx, live, host, port
        self._clients: dict[Any, dict[int, int]] = {}  # connection -> its subscription ids -> their channel

    async def start(self) -> None:
        serve = require()
        self._shown = self._shapes()
        self._follower = Follower(self.ctx.broker, self._forward, name="frametree-foxglove",
                                  what="send to Foxglove", log=log)
        self._follower.start()
        self._server = await serve(self._serve_client, self.host, self.port, subprotocols=[SUBPROTOCOL])

    async def stop(self) -> None:
        await self._follower.stop()
        self._server.close()
        await self._server.wait_closed()

    # ------------------------------------------------------------------ clients
    async def _serve_client(self, ws: Any) -> None:
        if ws.subprotocol != SUBPROTOCOL:
            await ws.close(1002, f"expected the subprotocol {SUBPROTOCOL}")
            return
        await ws.send(json.dumps({"op": "serverInfo", "name": "frametree", "capabilities": [],
                                  "supportedEncodings": ["json"], "metadata": {}, "sessionId": str(id(self))}))
        scene = json.dumps(SCENE_UPDATE_SCHEMA)
        await ws.send(json.dumps({"op": "advertise", "channels": [
            {"id": CHANNEL, "topic": "/tf", "encoding": "json", "schemaName": MANY,
             "schema": json.dumps(FRAME_TRANSFORMS_SCHEMA), "schemaEncoding": "jsonschema"},
            *({"id": channel, "topic": topic, "encoding": "json", "schemaName": SCENE_UPDATE, "schema": scene,
               "schemaEncoding": "jsonschema"} for topic, channel in SCENES.items())]}))
        subscriptions = self._clients.setdefault(ws, {})
        try:
            async for text in ws:
                await self._request(ws, subscriptions, text)
        finally:
            self._clients.pop(ws, None)

    async def _request(self, ws: Any, subscriptions: dict[int, int], text: Any) -> None:
        """One client message: ``subscribe`` (sending the tree, or the scene, at once) or ``unsubscribe``;
        others ignored."""
        try:
            request = json.loads(text) if isinstance(text, str) else {}
        except ValueError:
            request = {}
        op = request.get("op") if isinstance(request, dict) else None
        if op == "subscribe":
            new = {s["id"]: s["channelId"] for s in request.get("subscriptions", [])
                   if isinstance(s, dict) and (s.get("channelId") == CHANNEL or s.get("channelId") in _TOPIC_OF)
                   and isinstance(s.get("id"), int)}
            subscriptions.update(new)
            stamp = time.time_ns()
            for subscription, channel in new.items():
                message = ({"transforms": self._edges(None, stamp)} if channel == CHANNEL
                           else scene_update(self._scene(stamp)[_TOPIC_OF[channel]]))
                await ws.send(_data(subscription, stamp, message))
        elif op == "unsubscribe":
            for subscription in request.get("subscriptionIds", []):
                subscriptions.pop(subscription, None)

    # ------------------------------------------------------------------ service to clients
    def _edges(self, names: list[str] | None, stamp_ns: int) -> list[dict[str, Any]]:
        """The edges of the frames ``names`` (every frame by default) that have a parent, at ``stamp_ns``."""
        tree = self.ctx.live().tree
        metres = metres_per_unit(tree, "Foxglove")
        out = []
        for name in tree if names is None else [n for n in names if n in tree]:
            parent = tree.parent(name)
            if parent is not None:
                tf = tree.transform(name)
                out.append(frame_transform(stamp_ns, parent, name, scale_lengths(tf.translation, metres),
                                           tf.as_quaternion(order="xyzw")))
        return out

    def _scene(self, stamp_ns: int, frames: list[str] | None = None) -> dict[str, list[dict[str, Any]]]:
        """The scene entities of every frame with shapes (or of each of ``frames``), by topic."""
        live = self.ctx.live()
        return scene_entities(live.tree, stamp_ns, frames=frames, mesh_base=os.path.dirname(os.path.abspath(live.path)))

    def _shapes(self) -> dict[str, tuple[Geometry, ...]]:
        """The shapes of each frame that has some, now."""
        tree = self.ctx.live().tree
        return {name: tree.geometry(name) for name in tree.frames_with_geometry() if tree.geometry(name)}

    def _samples(self, frames: dict[str, Any]) -> list[tuple[int, list[dict[str, Any]]]]:
        """A ``samples`` event's frames as (stamp, transforms) messages, in time order."""
        metres = metres_per_unit(self.ctx.live().tree, "Foxglove")
        by_stamp: dict[int, list[dict[str, Any]]] = {}
        for name, (stamps, dq) in frames.items():
            parent = self.live.frames.get(name, (None,))[0]
            if parent is None:
                continue
            tfs = ft.Transform.from_dual_quaternion(dq)
            for stamp, t, q in zip(stamps.tolist(), scale_lengths(tfs.translation, metres).reshape(-1, 3),
                                   tfs.as_quaternion(order="xyzw").reshape(-1, 4)):
                if stamp >= 0:
                    ns = nanoseconds(stamp)
                    by_stamp.setdefault(ns, []).append(frame_transform(ns, parent, name, t, q))
        return sorted(by_stamp.items())

    async def _forward(self, event: dict[str, Any]) -> None:
        """One event of the service, to every subscribed client."""
        kind, now = event["kind"], time.time_ns()
        scenes: dict[str, dict[str, Any]] = {}
        frame: str = event.get("frame", "")
        if kind == "samples":
            messages = self._samples(event[RAW_FRAMES].frames)
        elif kind in ("created", "replaced"):
            messages = [(now, self._edges([frame], now))]
            tree, had = self.ctx.live().tree, self._shown.pop(frame, ())  # (its shapes as the topics have them)
            shapes = tree.geometry(frame) if frame in tree else ()
            if shapes:
                self._shown[frame] = shapes
            if shapes != had:  # (entities move with their frames: a new pose alone sends none)
                scenes = {topic: scene_update(entities, [deletion(now, frame)])
                          for topic, entities in self._scene(now, [frame]).items()}
        elif kind in ("bulk", "resync", "reloaded"):
            messages = [(now, self._edges(None, now))]
            scenes = {topic: scene_update(entities, [deletion(now)]) for topic, entities in self._scene(now).items()}
            self._shown = self._shapes()
        elif kind == "deleted":  # Foxglove's transforms have no removal; its scene entities do
            messages = []
            if self._shown.pop(frame, ()):
                scenes = {topic: scene_update([], [deletion(now, frame)]) for topic in SCENES}
        else:  # cleared: the service dropped samples
            return
        for stamp, transforms in messages:
            if transforms:
                await self._broadcast(CHANNEL, stamp, {"transforms": transforms})
        for topic, update in scenes.items():
            await self._broadcast(SCENES[topic], now, update)

    async def _broadcast(self, channel: int, stamp_ns: int, message: dict[str, Any]) -> None:
        """``message`` to every subscriber of ``channel``."""
        sends = [(ws, _data(subscription, stamp_ns, message)) for ws, subscriptions in list(self._clients.items())
                 for subscription, subscribed in subscriptions.items() if subscribed == channel]
        results = await asyncio.gather(*(asyncio.wait_for(ws.send(data), SEND_SECONDS) for ws, data in sends),
                                       return_exceptions=True)
        for (ws, _), result in zip(sends, results):
            if isinstance(result, Exception):
                self._clients.pop(ws, None)
                asyncio.create_task(ws.close(1008, "too slow"))


def _data(subscription: int, stamp_ns: int, message: dict[str, Any]) -> bytes:
    """Foxglove's binary message-data frame of a JSON message (``FrameTransforms``, ``SceneUpdate``)."""
    payload = json.dumps(message, allow_nan=False).encode()
    return struct.pack("<BIQ", _MESSAGE_DATA, subscription, stamp_ns) + payload
