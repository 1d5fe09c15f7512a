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

Events are published only after the change is on disk, in commit order. Two events
say "read the tree again" instead of describing each frame:

* ``bulk``: one commit that changed more than ``BULK_EVENTS`` frames (deleting a big
  subtree, reloading a rewritten file) is sent as this one event, with ``changes``
  (how many frame events it stands for) and ``counts`` (per kind) instead of a flood;
* ``resync``: sent to one stream whose queue overflowed (a client too slow to keep up
  with ``QUEUE_LIMIT`` events). What was queued for it is dropped; its ``seq`` is the
  last event it stands for. The stream then goes on from there: nothing is missed
  silently, and the writer never waits for a slow client.

After either, a client re-reads the tree (``GET /frames``); events after it describe
changes from that state on (a few may repeat what the re-read already showed). On the
wire they are server-sent events (``text/event-stream``): ``id: <seq>``,
``event: <kind>``, ``data: <json>``.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from typing import Any

__all__ = ["Broker", "sse_stream", "PING_SECONDS", "QUEUE_LIMIT", "BULK_EVENTS"]

#: Seconds between keep-alive comments on an idle stream.
PING_SECONDS = 15.0
#: Events a stream may fall behind by before it is told to resync.
QUEUE_LIMIT = 10_000
#: Most frame events one commit sends one by one; a bigger commit is one ``bulk`` event.
BULK_EVENTS = 1000

_CLOSED = object()


class Broker:
    """Fan out events to every subscribed stream, in the order they were published.

    Parameters
    ----------
    queue_limit : int
        Events a stream may fall behind by before it gets ``resync``.
    bulk_events : int
        Most events one ``publish`` sends one by one (more become one ``bulk``).
    """

    def __init__(self, queue_limit: int = QUEUE_LIMIT, bulk_events: int = BULK_EVENTS) -> None:
        self._subscribers: set[asyncio.Queue[Any]] = set()
        self._seq = 0
        self.queue_limit = queue_limit
        self.bulk_events = bulk_events

    @property
    def seq(self) -> int:
        """The ``seq`` of the last event published (0 before any)."""
        return self._seq

    def subscribe(self) -> asyncio.Queue[Any]:
        """A new queue that receives every event published from now on."""
        queue: asyncio.Queue[Any] = asyncio.Queue(self.queue_limit)
        self._subscribers.add(queue)
        return queue

    def unsubscribe(self, queue: asyncio.Queue[Any]) -> None:
        """Stop feeding ``queue``."""
        self._subscribers.discard(queue)

    def publish(self, events: list[dict[str, Any]]) -> None:
        """Number ``events`` and hand them to every subscriber (call on the event loop).

        ``events`` are one commit's; more than ``bulk_events`` of them go out as one
        ``bulk`` event.
        """
        if not events:
            return
        if len(events) > self.bulk_events:
            events = [_bulk(events)]
        for event in events:
            self._seq += 1
            event["seq"] = self._seq
        for queue in list(self._subscribers):
            try:
                for event in events:
                    queue.put_nowait(event)
            except asyncio.QueueFull:  # too slow: what it has not read is replaced by one resync
                _drain(queue)
                queue.put_nowait({"kind": "resync", "frame": None, "parent": None, "source": "service",
                                  "seq": self._seq, "reason": f"this stream fell {self.queue_limit} events "
                                  "behind; read the tree again"})

    def close(self) -> None:
        """End every stream (server shutdown)."""
        for queue in list(self._subscribers):
            _force_close(queue)
        self._subscribers.clear()


def _bulk(events: list[dict[str, Any]]) -> dict[str, Any]:
    """One event standing for a commit's many."""
    counts: dict[str, int] = {}
    for event in events:
        counts[event["kind"]] = counts.get(event["kind"], 0) + 1
    sources = {event.get("source", "api") for event in events}
    return {"kind": "bulk", "frame": None, "parent": None,
            "source": sources.pop() if len(sources) == 1 else "mixed",
            "changes": len(events), "counts": counts}


def _drain(queue: asyncio.Queue[Any]) -> None:
    while not queue.empty():
        queue.get_nowait()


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
