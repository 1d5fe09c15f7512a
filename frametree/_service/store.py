"""The live scene: one file on disk, one writer, readers that only see what is saved.

Two trees are kept:

* the **working** tree, inside a ``frametree.SceneFile``, touched only by the writer
  task. A write is checked and applied to it, then the file is saved (atomic, fsynced,
  only changed frames spliced into the text so comments survive);
* the **committed** tree, which every reader uses. After a save succeeds, the writer
  replays the same changes on it, synchronously on the event loop, so a reader never
  sees a half-applied change nor one that is not yet on disk.

Writes queue up for the single writer task. It takes everything queued (up to
``MAX_BATCH``) as one batch, applies each change in order (a change that is refused
gets its error at once and changes nothing), saves once for the whole batch (group
commit) and only then replies to each writer and publishes the events. A batch that
cannot be saved is answered 503 and both trees go back to what is on disk.

Someone else's edits (an editor, ``frametree set``, a script) are never written over:

* every save runs under the file's writers' lock (``SceneFile.lock``) and goes ahead
  only if the file still holds exactly the bytes the working tree was built from
  (content hash, checked at the rename). If not, the writer reloads the file, applies
  the batch again on the new tree and saves that (up to ``SAVE_TRIES`` times, then 503),
  so an acknowledged write is never lost and neither is the person's edit;
* the file is reloaded only once it has stopped changing: the same bytes twice,
  ``SETTLE_SECONDS`` apart (an editor writing in place, in pieces, is not read
  half-way; a text that stops mid-line, as a half-written one usually does, must hold
  still four times as long), or at once if it holds what a frametree writer (the CLI,
  another ``SceneFile``) last saved there, which is always whole. The watcher's reload reads and parses in a thread, outside the writer
  task and outside the lock; the writer then only checks that the file still holds
  what was parsed and swaps the trees.

Every write is checked before it is saved (finite metadata, valid Unicode), and a
save that would not load back (past the file's load limit, text YAML would refuse) is
refused with 422; the batch then changes nothing.
"""

from __future__ import annotations

import asyncio
import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import frametree as ft

from .changes import Delete, Events, Put, diff_events, frame_view
from .errors import HTTPProblem
from .watcher import file_stamp

__all__ = ["LiveScene", "frame_view", "MAX_BATCH", "SAVE_TRIES", "SETTLE_SECONDS", "SETTLE_TIMEOUT"]

log = logging.getLogger("frametree.service")

#: Most writes committed by one save.
MAX_BATCH = 1000
#: An outside edit is taken once the file holds the same bytes this many seconds apart.
SETTLE_SECONDS = 0.2
#: Longest wait for an outside edit to settle before a write gives up (503).
SETTLE_TIMEOUT = 5.0
#: How often one batch is applied again on a file someone else changed at the moment of saving.
SAVE_TRIES = 3


@dataclass
class _Found:
    """The file on disk once it stopped changing: opened, or why it does not load."""

    digest: str | None
    stat: Any  # LiveScene._stats(): the file's and its included files' (mtime, size, inode)
    scene: Any = None  # frametree.SceneFile
    problem: str | None = None
    tree: Any = None  # a copy of scene's tree for the readers, made in the reading thread


class _Unsettled(Exception):
    """The file kept changing for longer than ``SETTLE_TIMEOUT``."""


@dataclass
class _Job:
    change: Any  # Put | Delete | _Found (a reload)
    future: asyncio.Future[Any] = field(repr=False)
    events: Events = field(default_factory=list)
    source: str = "local"  # who asked: a token's name (the events' source)


def _ends_a_line(path: str) -> bool:
    """Whether the file's last byte ends a line (a text cut off mid-write rarely does)."""
    try:
        with open(path, "rb") as f:
            f.seek(-1, os.SEEK_END)
            return f.read(1) == b"\n"
    except OSError:  # empty or gone: nothing to wait longer for
        return True


class LiveScene:
    """A scene file served live: the committed tree for readers, one writer task.

    Parameters
    ----------
    scene : frametree.SceneFile
        The open scene file; from now on only this object's writer task touches it.
    publish : callable
        Called on the event loop with each committed batch's events.
    live : LiveFrames, optional
        The in-memory live frames (``samples``): kept in the committed tree, never in
        the working tree, carried over a reload.
    """

    def __init__(self, scene: Any, publish: Callable[[Events], None], live: Any = None) -> None:
        self.path: str = os.fspath(scene.path)
        self._scene = scene
        self._publish = publish
        self.tree: ft.FrameTree = scene.tree.copy()
        self._live = live
        self.text: str = scene.text
        self.angle_unit: str = scene.angle_unit
        self.commits = 0
        self.broken: str | None = None  # why the file on disk does not load, while it does not
        self._known_stat: tuple[int, int, int] | None = None  # the watcher's first look checks the bytes
        self._queue: asyncio.Queue[_Job | None] = asyncio.Queue()
        self._writer: asyncio.Task[None] | None = None
        self._saving = False

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Start the writer task (on the running loop), after removing what killed writers left."""
        leftovers = self._scene.remove_stale_temps()
        if leftovers:
            log.warning("removed %d temporary file(s) left by a writer that was killed mid-save: %s",
                        len(leftovers), ", ".join(leftovers))
        self._writer = asyncio.get_running_loop().create_task(self._write_loop(), name="frametree-writer")

    async def stop(self) -> None:
        """Commit what is queued, then stop the writer."""
        if self._writer is None:
            return
        await self._queue.put(None)
        await self._writer
        self._writer = None

    # ------------------------------------------------------------------ writes
    async def put_frame(self, name: str, parent: str | None, transform: ft.Transform,
                        metadata: dict[str, Any] | None, *, source: str = "local") -> dict[str, Any]:
        """Create or replace ``name``; returns its view plus ``created``, once on disk (``source``:
        who asked, the events' ``source``)."""
        if self._live is not None and name in self._live.frames:
            raise HTTPProblem(409, "duplicate_frame", f"{name!r} is a live frame (in memory, fed by POST "
                              "/samples); expected a name that is not (DELETE /frames/{name} removes a live "
                              "frame)", frame=name)
        pose_only = name in self.tree and parent == self.tree.parent(name) and \
            dict(metadata or {}) == self.tree.metadata(name)
        self._refuse_included(name, pose_only)  # (below one is fine: the frame is this file's)
        return await self._submit(Put(name, parent, transform, dict(metadata or {})), source)

    def _refuse_included(self, name: str, pose_only: bool = False) -> None:
        """``IncludedFrameError`` (409 included_frame) for a frame an include brings: its file's to
        edit, but for a static frame's pose (``pose_only``), which the scene file overrides."""
        refused = self._scene.included(name)
        if refused is not None and not (pose_only and self._scene.overridable(name)):
            raise refused

    async def delete_frame(self, name: str, children: str = "refuse", *, source: str = "local") -> dict[str, Any]:
        """Remove ``name``; returns ``{"removed": [...]}``, once on disk (a live frame: at once,
        nothing on disk changes)."""
        if self._live is not None and name in self._live.frames:
            events = self._live.remove(self.tree, name, children, source)
            self._publish(events)
            return {"removed": [e["frame"] for e in events]}
        self._refuse_included(name)
        return await self._submit(Delete(name, children), source)

    async def submit(self, change: Any, *, source: str = "local") -> Any:
        """Apply ``change`` (with ``validate``, ``check``, ``apply`` and ``reply``, as ``PUT /joints``'s)
        in the writer's queue; its reply, once on disk."""
        return await self._submit(change, source)

    async def reload(self) -> None:
        """Take the file from disk once it stopped changing, if someone else changed it.

        The waiting, reading and parsing happen here, in a thread; only the swap goes
        through the writer (queued behind pending writes).
        """
        try:
            found = await asyncio.to_thread(self._settled)
        except _Unsettled:
            return  # still being written: the watcher looks again
        await self._submit(found)

    async def _submit(self, change: Any, source: str = "local") -> Any:
        if self._writer is None or self._writer.done():
            raise HTTPProblem(503, "scene_unavailable", "the service is shutting down")
        future: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        await self._queue.put(_Job(change, future, source=source))
        return await asyncio.shield(future)

    def file_changed(self) -> bool:
        """Whether the file on disk, or one it includes, differs (by mtime, size or inode) from what we
        saw last."""
        return not self._saving and self._stats() != self._known_stat

    def _stats(self) -> Any:
        """The scene file's ``file_stamp``, with those of the files it includes (watched as it is)."""
        stat = file_stamp(self.path)
        included = self._scene.included_files()
        return stat if not included else (stat, tuple(file_stamp(f) for f in included))

    # ------------------------------------------------------------------ reading the file (in threads)
    def _settled(self) -> _Found:
        """The file once it holds the same bytes ``SETTLE_SECONDS`` apart, opened (or its problem).

        The bytes seen first are parsed at once, while the settle wait runs (a 10 000-frame
        file takes about that long): the result is taken only if the file still holds
        exactly those bytes when the wait is over, else the new bytes are read the same way.
        """
        deadline = time.monotonic() + SETTLE_TIMEOUT
        while True:
            began = time.monotonic()
            stat, digest = self._stats(), ft.SceneFile.file_digest(self.path)
            found = self._open(digest, stat)
            if digest is None or digest != ft.SceneFile.last_saved_digest(self.path) \
                    or self._scene.includes_changed():  # an included file: no frametree save, so wait
                # not a whole frametree save: wait until it stops changing, longer if it stops mid-line
                wait = SETTLE_SECONDS if _ends_a_line(self.path) else 4 * SETTLE_SECONDS
                time.sleep(max(0.0, began + wait - time.monotonic()))
            if found.digest == digest and ft.SceneFile.file_digest(self.path) == digest \
                    and self._stats() == stat:
                return found
            if time.monotonic() > deadline:
                raise _Unsettled

    def _open(self, digest: str | None, stat: Any) -> _Found:
        """The file opened, if it held the bytes ``digest`` while it was read (else digest ``""``)."""
        if digest is not None and digest == self._scene.digest and not self._scene.includes_changed():
            return _Found(digest, stat, self._scene)  # what we hold already
        try:
            scene = type(self._scene).open(self.path)
        except (ft.FrameTreeError, OSError) as exc:
            if ft.SceneFile.file_digest(self.path) != digest or self._stats() != stat:
                return _Found("", stat, problem="changed while read")  # not the bytes in question
            if isinstance(exc, OSError):
                return _Found(digest, stat, problem=f"cannot read {self.path}: {exc}")
            return _Found(digest, stat, problem=str(exc).replace("\n", "; "))
        return _Found(scene.digest, stat, scene, tree=scene.tree.copy())  # the bytes parsed

    def _note_saved(self) -> None:
        """Remember the file's stat if it holds what we saved (else the watcher looks again)."""
        stat = self._stats()
        self._known_stat = stat if ft.SceneFile.file_digest(self.path) == self._scene.digest else None

    # ------------------------------------------------------------------ the writer
    async def _write_loop(self) -> None:
        stopping = False
        while not stopping:
            first = await self._queue.get()
            batch: list[_Job] = []
            if first is None:
                stopping = True
            else:
                batch.append(first)
            while len(batch) < MAX_BATCH and not self._queue.empty():
                job = self._queue.get_nowait()
                if job is None:
                    stopping = True
                    break
                batch.append(job)
            if batch:
                try:
                    await self._commit(batch)
                except Exception as exc:  # a bug: answer, and go back to what is on disk
                    log.exception("writer failed")
                    _fail(batch, HTTPProblem(500, "internal", f"internal error ({type(exc).__name__}); "
                                             "see the server log"))
                    try:
                        await self._restore()
                    except Exception:  # the writer must outlive anything
                        log.exception("could not restore the trees from disk")

    async def _commit(self, batch: list[_Job]) -> None:
        writes = []
        for job in batch:
            if isinstance(job.change, _Found):
                self._take(job.change, check=True)
                job.future.set_result(None)
            else:
                writes.append(job)
        if not writes:
            return
        for job in writes:
            try:
                job.change.validate()
            except ft.FrameTreeError as exc:
                _fail([job], exc)
        writes = [job for job in writes if not job.future.done()]
        apply = True
        for _ in range(SAVE_TRIES):
            if self.broken is not None:
                _fail(writes, HTTPProblem(503, "scene_unavailable",
                                          f"the scene file on disk does not load, so writes wait until it is "
                                          f"fixed: {self.broken}"))
                if not apply:
                    self._discard()
                return
            if apply:
                writes = self._apply(writes)
                if not writes:
                    return
            self._saving = True
            try:
                await asyncio.to_thread(self._save)
            except ft.SceneChangedError:  # someone else saved: take their file, then ours on top
                try:
                    found = await asyncio.to_thread(self._settled)
                except _Unsettled:
                    break
                apply = found.scene is not self._scene  # else the file is back to what we built on
                if apply:
                    self._discard()
                    self._take(found, check=False)
                continue
            except ft.SceneError as exc:  # it would not load back: refused, nothing changed
                _fail(writes, exc)
                self._discard()
                return
            except Exception as exc:
                log.error("could not save %s: %s", self.path, exc)
                _fail(writes, HTTPProblem(503, "scene_unavailable", f"could not save the scene file: {exc}"))
                await self._restore()
                return
            finally:
                self._saving = False
            self._publish_saved(writes)
            return
        _fail(writes, HTTPProblem(503, "scene_unavailable", "the scene file kept changing on disk while "
                                  "saving; nothing was written, try again"))
        self._discard()

    def _discard(self) -> None:
        """The working tree back to the committed one (the next save compares every frame)."""
        self._scene.tree = self._file_copy()

    def _file_copy(self) -> ft.FrameTree:
        """A copy of the committed tree without the live frames (which the file never holds)."""
        tree = self.tree.copy()
        if self._live is not None:
            self._live.strip(tree)
        return tree

    def _save(self) -> None:
        self._scene.save()
        self._note_saved()

    def _apply(self, writes: list[_Job]) -> list[_Job]:
        """Apply each write to the working tree; answer the refused ones; the applied ones."""
        work = self._scene.tree
        applied: list[_Job] = []
        for job in writes:
            try:
                job.change.check(work)
            except ft.FrameTreeError as exc:
                _fail([job], exc)
                continue
            before = work.version
            try:
                job.events = job.change.apply(work)
            except ft.FrameTreeError as exc:  # a check missed something: nothing may be half-done
                if work.version != before:
                    raise
                _fail([job], exc)
                continue
            applied.append(job)
        return applied

    def _publish_saved(self, applied: list[_Job]) -> None:
        """On disk: make it visible, in one go on the event loop."""
        events: Events = []
        replies = []
        if self._live is not None:  # a file frame deleted takes the live frames below it; a file
            # frame written over a live frame's name (declared while the write queued) replaces it.
            # A write to a frame is not a delete of its children: live frames below it stay.
            for job in applied:
                if isinstance(job.change, Delete) or (isinstance(job.change, Put)
                                                       and job.change.name in self._live.frames):
                    events += self._live.prune(self.tree, [job.change.name], job.source)
        for job in applied:
            job.events = job.change.apply(self.tree)
            for event in job.events:
                event["source"] = job.source
            events += job.events
            replies.append(job.change.reply(self.tree, job.events))
        self.text = self._scene.text
        self.commits += 1
        self._publish(events)
        for job, reply in zip(applied, replies):
            if not job.future.done():
                job.future.set_result(reply)

    def _take(self, found: _Found, *, check: bool) -> None:
        """Serve what ``found`` read from disk; with ``check``, only if the file still holds it."""
        if check and found.digest != self._scene.digest and ft.SceneFile.file_digest(self.path) != found.digest:
            return  # changed again since it was read: the watcher looks again
        if found.problem is not None:
            self._known_stat = found.stat
            self._mark_broken(found.problem)
            return
        self._mark_fixed()
        if found.scene is self._scene:
            self._known_stat = found.stat
            return
        self._adopt(found.scene, found.tree)
        self._known_stat = found.stat
        log.warning("reloaded %s after an outside edit (%d frames)", self.path, len(self.tree))

    def _adopt(self, scene: Any, tree: ft.FrameTree | None = None) -> None:
        """Serve ``scene`` (just opened from disk) from now on, with events for what changed;
        ``tree`` is a copy of its tree, if one is made already."""
        old, old_text, old_scene = self.tree, self.text, self._scene
        self._scene = scene
        self._known_stat = None  # the caller knows better, or the watcher looks again
        if scene.text == old_text and scene.included_digests == old_scene.included_digests:
            return
        self.tree = tree if tree is not None else scene.tree.copy()
        if self._live is not None:
            self._live.carry(old, self.tree)
        self.text = scene.text
        self.angle_unit = scene.angle_unit
        self.commits += 1
        same = scene.same_frames(old_scene) if old_scene.text == old_text else set()  # (cheap: no parse)
        events = diff_events(old, self.tree, same)
        events.append({"kind": "reloaded", "frame": None, "parent": None, "source": "file",
                       "frames": len(self.tree)})
        self._publish(events)

    def _mark_broken(self, why: str) -> None:
        if self.broken != why:
            log.warning("%s changed on disk but does not load; keeping the last good tree (%d frames): %s",
                        self.path, len(self.tree), why)
        self.broken = why

    def _mark_fixed(self) -> None:
        if self.broken is not None:
            log.warning("%s loads again", self.path)
        self.broken = None

    async def _restore(self) -> None:
        """After a failed save: the working tree back to what is on disk.

        Readers keep the committed tree unless the file on disk says otherwise (a save
        that failed after its rename), in which case they get the file and its events.
        """
        try:
            scene = await asyncio.to_thread(type(self._scene).open, self.path)
        except Exception as exc:
            log.error("cannot reopen %s after a failed save (%s); serving the last committed tree", self.path, exc)
            self._scene.tree = self._file_copy()  # the next save compares every frame
            return
        self._adopt(scene)


def _fail(jobs: list[_Job], exc: Exception) -> None:
    for job in jobs:
        if not job.future.done():
            job.future.set_exception(exc)
