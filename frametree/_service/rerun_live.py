"""The service streaming to a rerun viewer (``frametree serve --rerun URL``).

``URL`` is a rerun gRPC address, a viewer's or a relay's (``rerun+http://127.0.0.1:9876/proxy``,
what ``rerun`` or ``rerun --serve-relay`` listens on). Through ``rerun-sdk`` (the ``rerun``
install extra) the service sends, with a recording stream of its own (not rerun's global
one; application ``frametree``, recording ``frametree-INSTANCE`` for this run of the service):

* at start, the whole tree laid out as ``save_rrd`` writes it (``frametree._formats._rerun``'s
  own chunks): every frame the entity ``/frames/NAME`` in its named frame, its edge a
  ``Transform3D`` with ``parent_frame``/``child_frame``, static frames as static data,
  moving frames' held samples on the timeline ``time`` (and, between them, ``RATE`` rows a
  second of frametree's interpolation), each with frametree's float64 record, and every
  frame's geometry (``_rerun_geometry``'s chunks, static; mesh files relative to the scene
  file);
* then, as the service commits changes: a created or replaced frame again (a static frame's
  static data is its newest pose at every time: rerun's static data has no history), and
  its geometry when that changed (shapes it no longer has cleared; a new pose alone sends
  no geometry: the shapes live in the frame's named frame and move with it); a deleted frame and its shapes cleared
  (rerun's ``Clear``, static); after ``bulk``, ``resync`` or a reload of
  the file, the whole tree again, frames no longer in it cleared; and each ``POST /samples``
  batch at its own stamps (rows at the samples only: they come at the robot's rate).

The timeline holds timestamps when the first stamps it gets are all after 2001 (Unix
seconds, as robots stamp them), else durations (seconds from 0), and keeps that kind.

Logging never holds up the service: chunks are built and sent from one worker thread,
in order (connecting alone takes rerun 5 s when no viewer answers). rerun's gRPC sink
buffers what it cannot send yet, but gives up on a viewer that does not answer within
10 s or whose connection breaks; so every ``CHECK_SECONDS`` the worker checks that the
viewer took what was sent (``flush``), and if not connects again; when a viewer answers
after that, it is sent the whole tree again: a viewer started later, or restarted, gets
the tree as it is then (what happened while none listened is not replayed). That is logged once when the viewer goes
away and once when it answers again. At stop the service waits ``STOP_SECONDS`` for the
buffer to drain, then exits whatever rerun is doing.
"""

from __future__ import annotations

import asyncio
import logging
import os
import queue
import re
import threading
import time
from collections.abc import Callable
from typing import Any

import frametree as ft

from .._formats._edges import metres_per_unit
from .._formats._rerun import (entity_of, epoch_of, frame_chunks, rerun_sdk, sample_chunks, tree_chunks,
                               tree_epoch)
from .._formats._rerun_geometry import geometry_entities
from .events import RAW_FRAMES, Follower
from .live import LiveFrames
from .routes import Context

__all__ = ["RerunLogger", "check_url", "require", "RATE", "AXIS_LENGTH"]

log = logging.getLogger("frametree.rerun")

#: Rows a second of a moving frame's interpolation between its held samples (as ``save_rrd``).
RATE = 30.0
#: Metres: the length of each frame's axes in the viewer.
AXIS_LENGTH = 0.1
#: Seconds the service waits at stop for what is buffered to reach the viewer.
STOP_SECONDS = 2.0
#: Seconds between two checks that the viewer takes what is sent.
CHECK_SECONDS = 2.0
#: Seconds a viewer may take to accept what was sent before it counts as gone.
FLUSH_SECONDS = 10.0
_IDLE = object()  # (the worker's) no job came before the next check was due
_URL = re.compile(r"rerun(\+https?)?://[^/\s]+:\d+/(proxy|relay)/?")


def require() -> Any:
    """The ``rerun`` module, or ``MissingExtraError`` naming the ``rerun`` extra."""
    return rerun_sdk("serve --rerun")


def check_url(url: str) -> str:
    """``url`` if it is a rerun gRPC address, else ``FrameTreeError`` saying what one looks like."""
    if not _URL.fullmatch(url):
        raise ft.FrameTreeError(f"--rerun: expected a rerun gRPC URL such as rerun+http://127.0.0.1:9876/proxy "
                                f"(scheme rerun://, rerun+http:// or rerun+https://, a port, /proxy), got {url!r}")
    return url


class RerunLogger:
    """Streams the service behind ``ctx`` and ``live`` to the rerun viewer at ``url`` (``start`` and
    ``stop`` on the event loop)."""

    def __init__(self, ctx: Context, live: LiveFrames, url: str) -> None:
        self.ctx, self.live, self.url = ctx, live, check_url(url)
        self._epoch: bool | None = None  # the timeline's kind, once stamps have fixed it
        # the frames the viewer holds: their geometry and inertial as sent, and their shapes' entities
        self._logged: dict[str, tuple[Any, set[str]]] = {}

    async def start(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._away = False  # (the worker's) the viewer did not take what was sent
        rr = self.rr = require()
        self._stream = rr.RecordingStream("frametree", recording_id=f"frametree-{self.ctx.broker.instance}")
        self._jobs: queue.SimpleQueue[Callable[[], None] | None] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._work, name="frametree-rerun", daemon=True)
        self._thread.start()
        self._jobs.put(lambda: self._stream.connect_grpc(self.url))  # (5 s when no viewer answers)
        self._whole()
        self._follower = Follower(self.ctx.broker, self._forward, name="frametree-rerun-events",
                                  what="log to rerun", log=log)
        self._follower.start()
        log.info("streaming the frames to rerun at %s", self.url)

    async def stop(self) -> None:
        await self._follower.stop()
        self._jobs.put(None)
        await asyncio.to_thread(self._thread.join, STOP_SECONDS + 1.0)

    # ------------------------------------------------------------------ the worker thread
    def _work(self) -> None:
        due = time.monotonic() + CHECK_SECONDS
        while True:
            try:
                job: Any = self._jobs.get(timeout=max(due - time.monotonic(), 0.0))
            except queue.Empty:
                job = _IDLE
            if job is None:
                break
            checking = time.monotonic() >= due
            try:
                if job is not _IDLE:
                    job()
                if checking:
                    self._check()
            except Exception as exc:  # keep logging whatever one job does
                log.warning("could not log to rerun at %s: %s", self.url, exc)
            if checking:
                due = time.monotonic() + CHECK_SECONDS
        try:
            self._stream.flush(timeout_sec=STOP_SECONDS)
            self._stream.disconnect()
        except Exception as exc:  # no viewer: what was buffered is dropped
            if not self._away:
                log.warning("rerun at %s did not take what was logged: %s", self.url, exc)

    def _check(self) -> None:
        """Whether the viewer took what was sent. If not (it is not there, or went away: rerun's sink
        then gives up), connect again; when one answers after that, send it the whole tree."""
        try:
            self._stream.flush(timeout_sec=FLUSH_SECONDS)
        except Exception as exc:
            if not self._away:
                log.warning("rerun at %s is not there (%s): trying again every %g s, the whole tree sent when "
                            "it answers", self.url, exc, CHECK_SECONDS)
            self._away = True
            self._stream.connect_grpc(self.url)
            return
        if self._away:
            log.info("rerun at %s answers again: sending it the whole tree", self.url)
            self._away = False
            self._loop.call_soon_threadsafe(self._whole)

    def _send(self, build: Callable[[], list[Any]]) -> None:
        """Build chunks (``build``) and send them, both in the worker thread."""
        self._jobs.put(lambda: self._stream.send_chunks(build()))

    # ------------------------------------------------------------------ the service to rerun
    def _epoch_for(self, stamps: Any) -> bool:
        """The timeline's kind, fixed by the first ``stamps`` it gets."""
        if self._epoch is None:
            self._epoch = epoch_of(stamps)
        return self._epoch

    def _mesh_base(self) -> str:
        """The folder mesh files are relative to: the scene file's."""
        return os.path.dirname(os.path.abspath(self.ctx.live().path))

    def _held(self, tree: ft.FrameTree, names: list[str]) -> tuple[set[str], bool]:
        """Note that the viewer holds frames ``names`` of ``tree`` with their shapes; return the entities it
        held for them that they no longer have (shapes gone), and whether any one's geometry or inertial
        is not what was sent."""
        gone: set[str] = set()
        changed = False
        for name in names:
            shown, shapes = (tree.geometry(name), tree.inertial(name)), geometry_entities(entity_of(self.rr, name),
                                                                                          tree, name)
            before = self._logged.get(name)
            changed |= before is None or before[0] != shown
            gone |= before[1] - shapes if before is not None else set()
            self._logged[name] = shown, shapes
        return gone, changed

    def _whole(self) -> None:
        """The whole tree (a copy, built in the worker), clearing the frames (and shapes) the viewer holds
        beyond it."""
        tree = self.ctx.live().tree.copy()
        if self._epoch is None:
            self._epoch = tree_epoch(tree)
        gone = {entity for name in set(self._logged) - set(tree) for entity in self._forget(name)}
        gone |= self._held(tree, list(tree))[0]
        epoch, base = self._epoch is not False, self._mesh_base()
        self._send(lambda: [*self._clears(gone), *tree_chunks(self.rr, tree, epoch=epoch, rate=RATE,
                                                              axis_length=AXIS_LENGTH, mesh_base=base)[0]])

    def _forget(self, name: str) -> set[str]:
        """The entities of frame ``name`` and of its shapes, which the viewer no longer holds."""
        return {entity_of(self.rr, name), *self._logged.pop(name, (None, set()))[1]}

    def _clears(self, entities: set[str]) -> list[Any]:
        return [self.rr.chunk.Chunk.from_columns(entity, [], self.rr.Clear.columns(is_recursive=[False]))
                for entity in sorted(entities)]

    def _frame(self, name: str) -> None:
        """Frame ``name`` again: its chunks built here (one frame), sent by the worker."""
        tree = self.ctx.live().tree
        if name not in tree:
            return
        if tree.is_dynamic(name) and tree.samples(name)[0].size:
            self._epoch_for(tree.samples(name)[0][:1])
        gone, changed = self._held(tree, [name])  # (a new pose alone: its shapes move with its frame)
        chunks = [*self._clears(gone), *frame_chunks(
            self.rr, tree, name, epoch=self._epoch is not False, rate=RATE, axis_length=AXIS_LENGTH,
            metres=metres_per_unit(tree, "rerun"), mesh_base=self._mesh_base(), geometry=changed)[0]]
        self._send(lambda: chunks)

    def _samples(self, frames: dict[str, Any]) -> None:
        """A ``samples`` event's frames on the timeline, at their stamps (built by the worker)."""
        metres = metres_per_unit(self.ctx.live().tree, "rerun")
        parents = {name: self.live.frames[name][0] for name in frames if name in self.live.frames}
        epoch = self._epoch_for([float(stamps[0]) for stamps, _ in frames.values() if len(stamps)])
        rr = self.rr

        def build() -> list[Any]:
            return [chunk for name, (stamps, dq) in frames.items() if name in parents and len(stamps)
                    for chunk in sample_chunks(rr, entity_of(rr, name), name, parents[name], stamps,
                                               ft.Transform.from_dual_quaternion(dq), metres, epoch)]

        self._send(build)

    async def _forward(self, event: dict[str, Any]) -> None:
        """One event of the service, to rerun."""
        kind = event["kind"]
        if kind == "samples":
            self._samples(event[RAW_FRAMES].frames)
        elif kind in ("created", "replaced"):
            self._frame(event["frame"])
        elif kind == "deleted":
            gone = self._forget(event["frame"])
            self._send(lambda: self._clears(gone))
        elif kind in ("bulk", "resync", "reloaded"):
            self._whole()
        # cleared: the service dropped samples; the viewer's timeline keeps what it was sent
