"""Change events: a broker that fans committed changes out to ``GET /events`` streams.

Every committed change becomes one event, a JSON object::

    {"seq": 17, "kind": "replaced", "frame": "arm", "parent": "base",
     "transform": {"translation": [...], "rotation": {...}, "dual_quaternion": {...},
                   "matrix": [...]},
     "source": "local"}

``kind`` is ``created``, ``replaced`` or ``deleted`` for a frame (``transform`` is the
frame's new pose in its parent, absent for ``deleted``; a moving frame's event also has
its ``interpolation``, and its ``transform`` is only its newest sample: its samples are in
``GET /snapshot``; a joint frame's event also has its ``joint``: type, axis, limits,
position, name, mimic and origin, a moving joint's positions being in ``GET /snapshot``),
or ``reloaded`` once after the
file was reloaded because someone else edited it (``source`` is then ``"file"`` for the
frame events of that reload too). ``source`` says who made a change: the name of the
token its request carried (``serve --token-file``; ``token`` for ``--token``), ``local``
for a service without tokens, ``bus`` for what came from the zenoh bus, ``file`` for an
outside edit. ``seq`` grows by one per event.

Events are published only after the change is on disk, in commit order. Two events
say "read the tree again" instead of describing each frame:

* ``bulk``: one commit that changed more than ``BULK_EVENTS`` frames (deleting a big
  subtree, reloading a rewritten file) is sent as this one event, with ``changes``
  (how many frame events it stands for) and ``counts`` (per kind) instead of a flood;
* ``resync``: sent to one stream whose queue overflowed (a client too slow to keep up
  with ``QUEUE_LIMIT`` events). What was queued for it is dropped; its ``seq`` is the
  last event it stands for. The stream then goes on from there: nothing is missed
  silently, and the writer never waits for a slow client.

After either, a client re-reads the tree (``GET /frames``, or ``GET /snapshot``, whose
``seq`` says which event it reflects); events after it describe changes from that state
on (a few may repeat what the re-read already showed).

A live frame's ``deleted`` event has ``"live": true``. A ``cleared`` event says live
frames dropped every sample and stay declared: ``{"kind": "cleared", "frames": [...],
"reason": "request"}`` (``DELETE /samples``), or ``"reason": "jump_back"`` just before
the ``samples`` event of a batch whose stamps went back (``serve --jump-back``).

A ``samples`` event (see ``samples``) carries a batch of samples of live frames, with
``stamp`` (the newest stamp in it) and ``count``; its weight against the limits below is
its number of samples. Its samples are ``frames`` (``{name: {"stamps": [...],
"dual_quaternions": [[8 numbers], ...]}}``), or, on a stream opened with
``GET /events?samples=packed``, ``packed`` (``{"frames": [[name, N], ...], "float64":
BASE64}``, see ``frametree._packed``): the same numbers, exact, without a float's text
to write or parse (what mirrors ask for). Each form is written once per event, when a
stream first needs it (the JSON one in a worker thread).

**Resuming.** On the wire events are server-sent events (``text/event-stream``):
``id: <instance>-<seq>``, ``event: <kind>``, ``data: <json>``, where ``instance`` names
this run of the service. The broker keeps the last events (``BACKLOG_EVENTS`` of them,
``BACKLOG_SAMPLES`` samples at most) so a client that reconnects with
``Last-Event-ID`` gets exactly the events after that one, none lost, none repeated. An
id the backlog no longer holds, or one from another run of the service (a restart), gets
one ``resync`` event first instead. A stream whose queue holds more than
``queue_limit`` events or ``QUEUE_SAMPLES`` samples unread is told to resync as above:
a reader that stops reading holds a bounded amount of memory and never slows a writer.
"""

from __future__ import annotations

import asyncio
import json
import logging
import secrets
from collections import deque
from collections.abc import AsyncIterator, Awaitable, Callable
from typing import Any

import numpy as np

from .._packed import encode_frames

__all__ = ["Broker", "Follower", "SampleFrames", "sse_stream", "joint_data", "RAW_FRAMES", "PING_SECONDS", "QUEUE_LIMIT", "QUEUE_SAMPLES", "BULK_EVENTS",
           "BACKLOG_EVENTS", "BACKLOG_SAMPLES"]

#: Seconds between keep-alive comments on an idle stream.
PING_SECONDS = 15.0
#: Events a stream may fall behind by before it is told to resync.
QUEUE_LIMIT = 10_000
#: Most frame events one commit sends one by one; a bigger commit is one ``bulk`` event.
BULK_EVENTS = 1000
#: Samples a stream may hold unread before it is told to resync.
QUEUE_SAMPLES = 500_000
#: Most events kept for ``Last-Event-ID`` resumes.
BACKLOG_EVENTS = 10_000
#: Most samples (in ``samples`` events) kept for ``Last-Event-ID`` resumes.
BACKLOG_SAMPLES = 500_000

#: Key of a ``samples`` event holding its samples (a ``SampleFrames``), written out once
#: per wire form, not once per stream.
RAW_FRAMES = "_frames"

_CLOSED = object()


class Broker:
    """Fan out events to every subscribed stream, in the order they were published.

    Parameters
    ----------
    queue_limit : int
        Events a stream may fall behind by before it gets ``resync``.
    bulk_events : int
        Most events one ``publish`` sends one by one (more become one ``bulk``).
    queue_samples : int
        Samples a stream may fall behind by before it gets ``resync``.
    backlog_events, backlog_samples : int
        How much is kept for resuming with ``Last-Event-ID``.
    """

    def __init__(self, queue_limit: int = QUEUE_LIMIT, bulk_events: int = BULK_EVENTS, *,
                 queue_samples: int = QUEUE_SAMPLES, backlog_events: int = BACKLOG_EVENTS,
                 backlog_samples: int = BACKLOG_SAMPLES) -> None:
        self._subscribers: dict[asyncio.Queue[Any], int] = {}  # queue -> samples it holds unread
        self._seq = 0
        self.instance = secrets.token_hex(6)
        self.queue_limit = queue_limit
        self.bulk_events = bulk_events
        self.queue_samples = queue_samples
        self._backlog: deque[dict[str, Any]] = deque()
        self._backlog_samples = 0
        self.backlog_events = backlog_events
        self.backlog_samples = backlog_samples

    @property
    def seq(self) -> int:
        """The ``seq`` of the last event published (0 before any)."""
        return self._seq

    def event_id(self, seq: int) -> str:
        """The SSE id of event ``seq`` of this run: ``<instance>-<seq>``."""
        return f"{self.instance}-{seq}"

    def subscribe(self, last_event_id: str | None = None) -> asyncio.Queue[Any]:
        """A new queue that receives every event published from now on.

        With ``last_event_id`` (a ``Last-Event-ID`` header), it first holds the events
        after that one, or one ``resync`` if they are no longer all kept.
        """
        queue: asyncio.Queue[Any] = asyncio.Queue(self.queue_limit)
        self._subscribers[queue] = 0
        if last_event_id is not None:
            missed = self._since(last_event_id)
            if missed is None or len(missed) > self.queue_limit:
                self._resync(queue, "the events after the one you last saw are no longer kept "
                             "(or the service restarted); read the tree again")
            else:
                for event in missed:
                    self._put(queue, event)
        return queue

    def _since(self, last_event_id: str) -> list[dict[str, Any]] | None:
        """The kept events after ``last_event_id``; ``None`` if some of them are not kept."""
        instance, _, seq_text = last_event_id.strip().rpartition("-")
        if instance != self.instance or not seq_text.isdigit() or int(seq_text) > self._seq:
            return None
        seq = int(seq_text)
        first = self._backlog[0]["seq"] if self._backlog else self._seq + 1
        if seq + 1 < first:
            return None
        return [e for e in self._backlog if e["seq"] > seq]

    def unsubscribe(self, queue: asyncio.Queue[Any]) -> None:
        """Stop feeding ``queue``."""
        self._subscribers.pop(queue, None)

    def taken(self, queue: asyncio.Queue[Any], event: dict[str, Any]) -> None:
        """``event`` was read from ``queue`` (its samples no longer count against it)."""
        if queue in self._subscribers:
            self._subscribers[queue] -= _weight(event)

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
            self._keep(event)
        for queue in list(self._subscribers):
            try:
                for event in events:
                    self._put(queue, event)
            except asyncio.QueueFull:  # too slow: what it has not read is replaced by one resync
                self._resync(queue, f"this stream fell {self.queue_limit} events or {self.queue_samples} "
                             "samples behind; read the tree again")

    def _put(self, queue: asyncio.Queue[Any], event: dict[str, Any]) -> None:
        weight = _weight(event)
        if self._subscribers[queue] + weight > self.queue_samples:
            raise asyncio.QueueFull
        queue.put_nowait(event)
        self._subscribers[queue] += weight

    def _resync(self, queue: asyncio.Queue[Any], reason: str) -> None:
        _drain(queue)
        self._subscribers[queue] = 0
        queue.put_nowait({"kind": "resync", "frame": None, "parent": None, "source": "service",
                          "seq": self._seq, "reason": reason})

    def _keep(self, event: dict[str, Any]) -> None:
        self._backlog.append(event)
        self._backlog_samples += _weight(event)
        while self._backlog and (len(self._backlog) > self.backlog_events
                                 or self._backlog_samples > self.backlog_samples):
            self._backlog_samples -= _weight(self._backlog.popleft())

    def close(self) -> None:
        """End every stream (server shutdown)."""
        for queue in list(self._subscribers):
            _force_close(queue)
        self._subscribers.clear()


def _weight(event: dict[str, Any]) -> int:
    """What an event counts against the sample limits: its samples."""
    return int(event.get("count", 0)) if event.get("kind") == "samples" else 0


def _bulk(events: list[dict[str, Any]]) -> dict[str, Any]:
    """One event standing for a commit's many."""
    counts: dict[str, int] = {}
    for event in events:
        counts[event["kind"]] = counts.get(event["kind"], 0) + 1
    sources = {event.get("source", "local") for event in events}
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


class SampleFrames:
    """The samples of one ``samples`` event, per frame (stamps ``(N,)``, dual quaternions
    ``(N, 8)``), and their two wire forms, each written when first asked for."""

    def __init__(self, frames: dict[str, tuple[np.ndarray, np.ndarray]]) -> None:
        self.frames = frames
        self._text: dict[bool, str] = {}

    def text(self, packed: bool) -> str:
        """The event's ``packed`` (``packed=True``) or ``frames`` value, as JSON text."""
        if packed not in self._text:
            value = encode_frames(self.frames) if packed else {
                name: {"stamps": t.tolist(), "dual_quaternions": dq.tolist()} for name, (t, dq) in self.frames.items()}
            self._text[packed] = json.dumps(value, separators=(",", ":"))
        return self._text[packed]

    def written(self, packed: bool) -> bool:
        """Whether ``text(packed)`` is written already (costs nothing)."""
        return packed in self._text


def joint_data(tree: Any, name: str) -> dict[str, Any] | None:
    """A joint frame's joint (of a ``frametree.FrameTree``) as events and ``GET /snapshot`` carry it (``None`` for others):
    ``type``, ``axis``, ``limits``, ``position`` (radians or length units; a moving joint's
    newest), ``name``, ``mimic`` (``{joint, multiplier, offset}`` or ``None``) and ``origin``
    (the fixed part of the edge, a dual quaternion), enough to build it with ``Joint``."""
    joint = tree.joint(name)
    if joint is None:
        return None
    mimic = joint.mimic
    return {"type": joint.type, "axis": list(joint.axis),
            "limits": None if joint.limits is None else list(joint.limits),
            "position": joint.position, "name": joint.name,
            "mimic": None if mimic is None else {"joint": mimic.joint, "multiplier": mimic.multiplier,
                                                 "offset": mimic.offset},
            "origin": tree.joint_origin(name).dual_quaternion.tolist()}


def encode(event: dict[str, Any], instance: str, packed: bool = False) -> bytes:
    """One event in the server-sent events wire format (``instance``: the broker's;
    ``packed``: a ``samples`` event's samples in the packed form)."""
    raw = event.get(RAW_FRAMES)
    if raw is None:
        data = json.dumps(event, separators=(",", ":"))
    else:
        data = json.dumps({k: v for k, v in event.items() if k != RAW_FRAMES}, separators=(",", ":"))
        data = f'{data[:-1]},"{"packed" if packed else "frames"}":{raw.text(packed)}}}'
    return f"id: {instance}-{event['seq']}\nevent: {event['kind']}\ndata: {data}\n\n".encode()


class Follower:
    """A task that hands each event the service publishes to ``handle``, in order, until the
    broker closes the stream (``start`` and ``stop`` on the event loop): what the bus bridge and
    the Foxglove server follow. One event's failure is logged (``what`` says what it was for,
    ``could not <what> event <seq>``) and the next goes on.
    """

    def __init__(self, broker: Broker, handle: Callable[[dict[str, Any]], Awaitable[None]], *, name: str,
                 what: str, log: logging.Logger) -> None:
        self.broker, self.handle, self.name, self.what, self.log = broker, handle, name, what, log

    def start(self) -> None:
        self._queue = self.broker.subscribe()
        self._task = asyncio.create_task(self._run(), name=self.name)

    async def stop(self) -> None:
        self.broker.unsubscribe(self._queue)
        self._task.cancel()
        try:
            await self._task
        except asyncio.CancelledError:
            pass

    async def _run(self) -> None:
        while True:
            event = await self._queue.get()
            if event is _CLOSED:
                return
            self.broker.taken(self._queue, event)
            try:
                await self.handle(event)
            except Exception as exc:  # keep following whatever one event does
                self.log.warning("could not %s event %s: %s", self.what, event.get("seq"), exc)


async def sse_stream(broker: Broker, queue: asyncio.Queue[Any], ping_seconds: float = PING_SECONDS,
                     packed: bool = False) -> AsyncIterator[bytes]:
    """The body of a ``GET /events`` response for an already subscribed ``queue``.

    Starts with a comment line so a client knows the subscription is live, then one
    event per change and a comment every ``ping_seconds`` while idle. With ``packed``,
    samples come in the packed form.
    """
    try:
        yield f": frametree events; last seq {broker.seq}; instance {broker.instance}\n\n".encode()
        while True:
            try:
                event = await asyncio.wait_for(queue.get(), ping_seconds)
            except asyncio.TimeoutError:
                yield b": ping\n\n"
                continue
            if event is _CLOSED:
                return
            broker.taken(queue, event)
            raw = event.get(RAW_FRAMES)
            if raw is not None and not packed and not raw.written(False):  # thousands of floats to write
                await asyncio.to_thread(raw.text, False)
            yield encode(event, broker.instance, packed)
    finally:
        broker.unsubscribe(queue)
