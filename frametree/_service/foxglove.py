"""The service as a Foxglove WebSocket server (``frametree serve --foxglove PORT``).

Foxglove connects to ``ws://HOST:PORT`` (its "Foxglove WebSocket" data source) and its
3-D panel shows the service's frames, moving as they change. The server speaks the
published protocol ``foxglove.websocket.v1`` (JSON text messages, binary message data),
with ``websockets``, the ``foxglove`` install extra:

* on connecting, a client gets ``serverInfo`` and the ``advertise`` of one channel,
  ``/tf``: ``foxglove.FrameTransforms`` in JSON, its JSON schema given;
* on ``subscribe`` to it, every edge of the tree at once (each frame's pose in its
  parent, a moving frame's newest sample), stamped with the server's clock; then, as
  the service commits changes, a message per change: the frames an edit created or
  replaced (the whole tree again after a ``bulk``, ``resync`` or a reload of the file),
  and the samples of each ``POST /samples`` batch at their own stamps (live frames
  move in Foxglove as they do in the service). ``unsubscribe`` stops them.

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
import struct
import time
from typing import Any

import frametree as ft

from .._foxglove import FRAME_TRANSFORMS_SCHEMA, MANY, frame_transform
from .._formats._edges import metres_per_unit, scale_lengths
from .._formats._ros import nanoseconds
from .._errors import MissingExtraError
from .events import RAW_FRAMES, Follower
from .routes import Context
from .live import LiveFrames

__all__ = ["SUBPROTOCOL", "FoxgloveServer", "require"]

log = logging.getLogger("frametree.foxglove")

SUBPROTOCOL = "foxglove.websocket.v1"
CHANNEL = 1  # the one channel, /tf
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
        self._clients: dict[Any, set[int]] = {}  # connection -> its subscription ids on /tf

    async def start(self) -> None:
        serve = require()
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
        await ws.send(json.dumps({"op": "advertise", "channels": [{
            "id": CHANNEL, "topic": "/tf", "encoding": "json", "schemaName": MANY,
            "schema": json.dumps(FRAME_TRANSFORMS_SCHEMA), "schemaEncoding": "jsonschema"}]}))
        subscriptions = self._clients.setdefault(ws, set())
        try:
            async for text in ws:
                await self._request(ws, subscriptions, text)
        finally:
            self._clients.pop(ws, None)

    async def _request(self, ws: Any, subscriptions: set[int], text: Any) -> None:
        """One client message: ``subscribe`` (sending the tree at once) or ``unsubscribe``; others ignored."""
        try:
            request = json.loads(text) if isinstance(text, str) else {}
        except ValueError:
            request = {}
        op = request.get("op") if isinstance(request, dict) else None
        if op == "subscribe":
            new = [s["id"] for s in request.get("subscriptions", [])
                   if isinstance(s, dict) and s.get("channelId") == CHANNEL and isinstance(s.get("id"), int)]
            subscriptions.update(new)
            stamp = time.time_ns()
            for subscription in new:
                await ws.send(_data(subscription, stamp, self._edges(None, stamp)))
        elif op == "unsubscribe":
            subscriptions.difference_update(request.get("subscriptionIds", []))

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
        if kind == "samples":
            messages = self._samples(event[RAW_FRAMES].frames)
        elif kind in ("created", "replaced"):
            messages = [(now, self._edges([event["frame"]], now))]
        elif kind in ("bulk", "resync", "reloaded"):
            messages = [(now, self._edges(None, now))]
        else:  # deleted, cleared: Foxglove's transforms have no removal
            return
        for stamp, transforms in messages:
            if transforms:
                await self._broadcast(stamp, transforms)

    async def _broadcast(self, stamp_ns: int, transforms: list[dict[str, Any]]) -> None:
        sends = [(ws, _data(subscription, stamp_ns, transforms))
                 for ws, subscriptions in list(self._clients.items()) for subscription in subscriptions]
        results = await asyncio.gather(*(asyncio.wait_for(ws.send(data), SEND_SECONDS) for ws, data in sends),
                                       return_exceptions=True)
        for (ws, _), result in zip(sends, results):
            if isinstance(result, Exception):
                self._clients.pop(ws, None)
                asyncio.create_task(ws.close(1008, "too slow"))


def _data(subscription: int, stamp_ns: int, transforms: list[dict[str, Any]]) -> bytes:
    """Foxglove's binary message-data frame of a ``FrameTransforms`` message."""
    payload = json.dumps({"transforms": transforms}, allow_nan=False).encode()
    return struct.pack("<BIQ", _MESSAGE_DATA, subscription, stamp_ns) + payload
