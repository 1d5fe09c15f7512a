"""Change events: a broker that fans committed changes out to ``GET /events`` streams.

Every committed change becomes one event, a JSON object::

    {"seq": 17, "kind": "replaced", "frame": "arm", "parent": "base",
     "transform": {"translation": [...], "rotation": {...}, "dual_quaternion": {...},
                   "matrix": [...]},
     "source": "api"}

``kind`` is ``created``, ``replaced`` or ``deleted`` for a frame (``transform`` is the
frame's new pose in its parent, absent for ``deleted``), or ``reloaded`` once after the
file was reloaded because someone else edited it (``source`` is then ``"file"`` for the
frame events of that reload too). ``seq`` grows by one per event.

Events are published only after the change is on disk, in commit order. Each stream
has a bounded queue; a client too slow to keep up is dropped (its stream ends) rather
than slowing the writer down. On the wire they are server-sent events
(``text/event-stream``): ``id: <seq>``, ``event: <kind>``, ``data: <json>``.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from typing import Any

__all__ = ["Broker", "sse_stream", "PING_SECONDS"]

#: Seconds between keep-alive comments on an idle stream.
PING_SECONDS = 15.0
#: Events a stream may fall behind by before it is dropped.
QUEUE_LIMIT = 10_000

_CLOSED = object()


class Broker:
    """Fan out events to every subscribed stream, in the order they were published."""

    def __init__(self) -> None:
        self._subscribers: set[asyncio.Queue[Any]] = set()
        self._seq = 0

    @property
    def seq(self) -> int:
        """The ``seq`` of the last event published (0 before any)."""
        return self._seq

    def subscribe(self) -> asyncio.Queue[Any]:
        """A new queue that receives every event published from now on."""
        queue: asyncio.Queue[Any] = asyncio.Queue(QUEUE_LIMIT)
        self._subscribers.add(queue)
        return queue

    def unsubscribe(self, queue: asyncio.Queue[Any]) -> None:
        """Stop feeding ``queue``."""
        self._subscribers.discard(queue)

    def publish(self, events: list[dict[str, Any]]) -> None:
        """Number ``events`` and hand them to every subscriber (call on the event loop)."""
        for event in events:
            self._seq += 1
            event["seq"] = self._seq
        if not events:
            return
        for queue in list(self._subscribers):
            try:
                for event in events:
                    queue.put_nowait(event)
            except asyncio.QueueFull:  # too slow: drop it, its stream ends
                self._subscribers.discard(queue)
                _force_close(queue)

    def close(self) -> None:
        """End every stream (server shutdown)."""
        for queue in list(self._subscribers):
            _force_close(queue)
        self._subscribers.clear()


def _force_close(queue: asyncio.Queue[Any]) -> None:
    while True:
        try:
            queue.put_nowait(_CLOSED)
            return
        except asyncio.QueueFull:
            queue.get_nowait()


def encode(event: dict[str, Any]) -> bytes:
    """One event in the server-sent events wire format."""
    data = json.dumps(event, separators=(",", ":"))
    return f"id: {event['seq']}\nevent: {event['kind']}\ndata: {data}\n\n".encode()


async def sse_stream(broker: Broker, queue: asyncio.Queue[Any],
                     ping_seconds: float = PING_SECONDS) -> AsyncIterator[bytes]:
    """The body of a ``GET /events`` response for an already subscribed ``queue``.

    Starts with a comment line so a client knows the subscription is live, then one
    event per change and a comment every ``ping_seconds`` while idle.
    """
    try:
        yield f": frametree events; last seq {broker.seq}\n\n".encode()
        while True:
            try:
                event = await asyncio.wait_for(queue.get(), ping_seconds)
            except asyncio.TimeoutError:
                yield b": ping\n\n"
                continue
            if event is _CLOSED:
                return
            yield encode(event)
    finally:
        broker.unsubscribe(queue)
