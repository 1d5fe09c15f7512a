"""Live frames: moving frames whose samples stream in, held in memory, never in the file.

``POST /samples`` declares live frames and adds samples to them, a batch at a time::

    {"declare": [{"frame": "arm", "parent": "base", "interpolation": "linear"}],
     "samples": [{"frame": "arm", "stamp": 12.5, "translation": [0, 0, 1],
                  "rotation": {"wxyz": [1, 0, 0, 0]}}, ...],
     "units": {"angle": "deg"}}

Each sample takes any pose form of a scene file's frame (``frametree.parse_samples``).
The same batch may come packed (``Content-Type: application/x-frametree-samples``, see
``frametree._packed``): a small JSON header ``{"declare", "samples": [{"frame",
"count"}, ...]}`` and the stacks' stamps and dual quaternions as raw float64, parsed with
``numpy.frombuffer`` and checked as the JSON stacks are (what ``Client.add_samples``
sends for stacks: no float to parse, so the GIL, and with it the event loop, is free).
A sample's frame must be live: declared before, or in ``declare`` of the same request
(declaring a live frame again with the same parent and interpolation is allowed and
does nothing). An empty stack names its frame all the same (it is refused for a frame
that is not live, and changes nothing for one that is). The batch is all or nothing:
one bad sample, an unknown frame, a sample older than the history window, and nothing
changes; the error names it. The window is counted from the frame's newest sample once
the batch is in (held before or in the batch itself), so a batch whose own samples
span more than the window, a new frame's first one too, is refused: no sample of an
accepted batch is dropped at once, and the reply's ``accepted`` counts samples held.

A **static live frame** (``{"frame", "parent", "static": true}`` in ``declare``; what
``serve --ros2`` makes of a robot's ``/tf_static``) holds one pose and no history: each
batch's last sample of it replaces its pose (its stamp is not kept, and no window applies),
as tf2 keeps a static transform. Its changes are ``created`` and ``replaced`` frame events
(with ``"live": true``), as a file frame's, before the batch's ``samples`` event; it
may hang below a moving live frame declared in an earlier request only.

A live frame is a dynamic frame of the served tree, below any frame (static or live),
but only in memory: it is not in the scene file, it is gone when the service stops,
and its samples older than the history window (``serve --history``, counted from each
frame's newest sample) are dropped. A file frame cannot hang below a live frame (the
file would not load without it); deleting a file frame deletes the live frames below
it. Each accepted batch is one ``samples`` event. ``GET /snapshot`` gives every frame
with its samples and the ``seq`` of the last event it reflects, for a replica to start
from (``client.mirror()``).

``DELETE /frames/{live frame}`` removes a live frame (``?children=delete`` with the live
frames below it), one ``deleted`` event each (with ``"live": true``), deepest first.
``DELETE /samples`` (``?frame=NAME``, repeatable; none: every live frame) drops a live
frame's samples and keeps it declared, tf2's answer to a clock that jumped back: one
``cleared`` event, ``{"kind": "cleared", "frames": [...], "reason": "request"}``. With
``serve --jump-back SECONDS`` a batch whose samples of a frame go back more than that
before its newest sample (a publisher whose clock restarted, a looping bag, a simulator
reset, one stray future stamp before) clears that frame first instead of being refused
as older than the window: a ``cleared`` event with ``"reason": "jump_back"`` comes just
before the batch's ``samples`` event. Mirrors apply both.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, Literal

import anyio
import numpy as np
from fastapi import APIRouter, Depends, Query, Request
from starlette.concurrency import run_in_threadpool

import frametree as ft

from .. import _packed
from .auth import LOCAL, audit, source_of
from .errors import ERROR_SCHEMA, HTTPProblem
from .events import RAW_FRAMES, SampleFrames, joint_data
from .changes import frame_event
from .poses import MAX_POSES, poses_request
from .routes import JSON, BigJSON, Context, _angle_unit, _object, _string, check_name, media_type, parse_json, read_body
from .waiting import WAIT_HELP, answerable

__all__ = ["LiveFrames", "make_samples_router", "off_the_loop", "HISTORY_SECONDS", "MAX_SAMPLES", "STATIC",
           "SAMPLE_BODY_BYTES", "MAX_POSES", "INLINE_POSES", "BIG_READS"]

#: What a static live frame holds in place of an interpolation (``LiveFrames.frames``).
STATIC = "static"
#: Most (source, frame) pairs whose first batch the log names.
MAX_ANNOUNCED = 10_000
#: Default history window of live frames, in seconds (tf2's cache time).
HISTORY_SECONDS = 10.0
#: Most samples one ``POST /samples`` takes (413 beyond).
MAX_SAMPLES = 200_000
#: Largest ``POST /samples`` body, in bytes (413 beyond).
SAMPLE_BODY_BYTES = 32 * 1024 * 1024
#: Largest packed body checked on the event loop itself (about 2000 samples: a
#: millisecond or so); a bigger one is checked in a worker thread.
INLINE_BYTES = 2000 * 72 + 4096
#: Poses (frames times times) a ``POST /poses`` computes on the event loop itself (a
#: millisecond or so); more are computed in a worker thread, over a copy of the tree.
INLINE_POSES = 256
#: Big reads (more poses than that, and every ``GET /snapshot``) computed at once, each in a
#: worker thread; more wait their turn, holding nothing.
BIG_READS = 2

Events = list[dict[str, Any]]
Saved = dict[str, tuple[np.ndarray, np.ndarray]]


def _problem(message: str, location: tuple[str | int, ...]) -> Exception:
    return ft.SceneError(ft.Problem(message, location=location))


class LiveFrames:
    """The live frames of one service: which they are, and how to keep them in its trees.

    The samples themselves live in the served (committed) tree; this object knows the
    live frames' names, parents and interpolations (``STATIC`` for a static live frame:
    one pose, no samples), in declaration order (a parent is always declared before its
    live children), so the store can take them out of a tree meant for the file and put
    them back into a tree it reloaded.
    """

    def __init__(self, history: float = HISTORY_SECONDS, jump_back: float | None = None) -> None:
        for what, value in (("history", history), ("jump_back", 1.0 if jump_back is None else jump_back)):
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ft.FrameTreeError(f"{what}: expected a positive number of seconds, got {value!r}")
        self.history = float(history)
        self.jump_back = None if jump_back is None else float(jump_back)
        self.frames: dict[str, tuple[str, str]] = {}  # name -> (parent, interpolation or STATIC)
        self.heard: dict[str, float] = {}  # moving live frame -> time.monotonic() when its last samples came in

    def is_static(self, name: str) -> bool:
        """Whether ``name`` is a static live frame."""
        return self.frames.get(name, ("", ""))[1] == STATIC

    def moving(self) -> dict[str, tuple[str, str]]:
        """The live frames that hold samples (all but the static ones): name -> (parent, interpolation)."""
        return {name: held for name, held in self.frames.items() if held[1] != STATIC}

    def copy(self) -> LiveFrames:
        """The same live frames (names, parents, interpolations) and window, apart from these."""
        other = LiveFrames(self.history, self.jump_back)
        other.frames = dict(self.frames)
        other.heard = dict(self.heard)
        return other

    def age(self, name: str) -> float | None:
        """Seconds since live frame ``name`` last received samples (``None``: never, or not live)."""
        heard = self.heard.get(name) if name in self.frames else None
        return None if heard is None else time.monotonic() - heard

    # ------------------------------------------------------------------ the store's hooks
    def strip(self, tree: ft.FrameTree) -> None:
        """Remove every live frame from ``tree`` (a copy about to become the file's)."""
        for name in reversed(list(self.frames)):
            if name in tree:
                tree.remove_frame(name)

    def carry(self, old: ft.FrameTree, new: ft.FrameTree) -> None:
        """Put the live frames of ``old`` (with their samples) into ``new`` (a reloaded tree).

        One whose parent is gone, or whose name is now a file frame, is dropped.
        """
        new.history = self.history
        for name, (parent, interpolation) in list(self.frames.items()):
            if parent not in new or name in new or name not in old:
                del self.frames[name]
                self.heard.pop(name, None)
                continue
            if interpolation == STATIC:
                new.add_frame(name, parent, old.transform(name), covariance=old.covariance(name))
                continue
            stamps, samples = old.samples(name)
            kept = old.sample_covariances(name)
            covariances = None
            if kept:  # (NaN: a sample without one)
                covariances = np.array([kept.get(t, np.full((6, 6), np.nan)) for t in stamps.tolist()])
            self._add(new, name, parent, interpolation, stamps, samples, covariances)

    def prune(self, tree: ft.FrameTree, written: Iterable[str], source: str = LOCAL) -> Events:
        """Delete from ``tree`` the live frames named in ``written`` (file frames about to be
        deleted, or written over a live frame's name) or below one of them; their ``deleted``
        events."""
        doomed = set(written)
        gone = []
        for name, (parent, _) in self.frames.items():
            if name in doomed or parent in doomed:
                doomed.add(name)
                gone.append(name)
        for name in reversed(gone):
            tree.remove_frame(name)
            del self.frames[name]
            self.heard.pop(name, None)
        return [_deleted(f, source) for f in reversed(gone)]

    def remove(self, tree: ft.FrameTree, name: str, children: str, source: str = LOCAL) -> Events:
        """Delete live frame ``name`` from ``tree`` (``children="delete"``: and the live frames
        below it; ``"refuse"``: 409 if there are any); their ``deleted`` events, deepest first."""
        kids = tree.children(name)
        if kids and children != "delete":
            raise ft.FrameHasChildrenError(name, kids) if children == "refuse" else HTTPProblem(
                409, "has_children", f"live frame {name!r} has live frames below it ({', '.join(kids)}), whose "
                "samples are relative to it: delete them too with ?children=delete", frame=name)
        gone = [name]
        for frame, (parent, _) in self.frames.items():
            if parent in gone:
                gone.append(frame)
        tree.remove_frame(name, children="delete")
        for frame in gone:
            del self.frames[frame]
            self.heard.pop(frame, None)
        return [_deleted(f, source) for f in reversed(gone)]

    def clear(self, tree: ft.FrameTree, names: list[str] | None, reason: str = "request",
              source: str = LOCAL) -> Events:
        """Drop the samples of live frames ``names`` (``None``: all) in ``tree``, keeping them
        declared; their ``cleared`` event (none if there is no live frame)."""
        for name in names or ():
            if self.is_static(name):
                raise HTTPProblem(409, "not_live", f"frame {name!r} is a static live frame: it holds one pose, "
                                  "no samples to clear (DELETE /frames/{name} removes it)", frame=name)
            if name not in self.frames:
                if name in tree:
                    raise HTTPProblem(409, "not_live", f"frame {name!r} is not a live frame (it is in the scene "
                                      "file): only live frames' samples are cleared", frame=name)
                raise ft.UnknownFrameError(name, f"unknown live frame {name!r}")
        chosen = list(self.moving()) if names is None else list(dict.fromkeys(names))
        for name in chosen:
            tree.clear_samples(name)
        return [_cleared(chosen, reason, source)] if chosen else []

    @staticmethod
    def _add(tree: ft.FrameTree, name: str, parent: str, interpolation: str, stamps: np.ndarray | None = None,
             samples: ft.Transform | None = None, covariances: np.ndarray | None = None) -> None:
        tree.add_frame(name, parent)
        if interpolation == STATIC:  # (its pose comes with its first sample)
            return
        tree.make_dynamic(name, interpolation=interpolation)
        if stamps is not None and samples is not None and len(stamps):
            tree.set_transform(name, samples, stamp=stamps, covariance=covariances)

    # ------------------------------------------------------------------ ingest
    def ingest(self, tree: ft.FrameTree, batch: Batch, source: str = LOCAL) -> Events:
        """Apply one checked batch to ``tree``, all or nothing; its ``samples`` event (after a
        ``cleared`` one for the frames whose stamps jumped back, with ``jump_back``).

        Everything is checked before anything changes: declarations, that every frame
        the samples name is live (an empty stack's too), that no sample is older than
        the window allows once the batch is in. Runs on the event loop, without
        awaiting, so readers see all of it or none. A static live frame takes its last
        sample of the batch as its pose; its ``created`` or ``replaced`` event comes
        before the ``samples`` event (which holds the moving frames only).
        """
        stamps, transforms = batch.stamps, batch.transforms
        new: dict[str, tuple[str, str]] = {}
        for k, (name, parent, interpolation) in enumerate(batch.declare):
            known = self.frames.get(name) or new.get(name)
            if known is not None:
                if known != (parent, interpolation):
                    raise HTTPProblem(409, "duplicate_frame", f"declare[{k}]: live frame {name!r} is declared "
                                      f"already with parent {known[0]!r}, {_kind(known[1])}, "
                                      f"got {parent!r}, {_kind(interpolation)}", frame=name)
                continue
            if name in tree:
                raise HTTPProblem(409, "duplicate_frame", f"declare[{k}]: {name!r} is a frame of the scene "
                                  "file, not a live frame (expected a new name)", frame=name)
            if parent not in tree and parent not in new:
                raise ft.UnknownFrameError(parent, f"declare[{k}]: live frame {name!r}: unknown parent {parent!r}")
            if interpolation == STATIC and new.get(parent, ("", STATIC))[1] != STATIC:
                raise HTTPProblem(422, "invalid_request", f"declare[{k}]: static live frame {name!r}: expected a "
                                  f"parent declared in an earlier request, got {parent!r}, a moving live frame "
                                  "declared in this one", frame=name)
            new[name] = (parent, interpolation)
        for name, i in batch.named.items():
            if name not in self.frames and name not in new:
                if name in tree:
                    raise ft.FrameTreeError(f"samples[{i}]: frame {name!r} is not a live frame (it is in "
                                            "the scene file); declare a live frame to stream samples to")
                raise ft.UnknownFrameError(name, f"samples[{i}]: unknown frame {name!r} (declare it "
                                           "in the same request: {\"declare\": [{\"frame\", \"parent\"}]})")
        tree.history, tree.jump_back = self.history, self.jump_back
        kinds = {**self.frames, **new}
        statics = [name for name in kinds if kinds[name][1] == STATIC and (name in new or name in batch.groups)]
        groups = {name: rows for name, rows in batch.groups.items() if kinds[name][1] != STATIC}
        jumped = [name for name, rows in groups.items() if name in self.frames
                  and tree.jumps_back(name, stamps[rows])]  # (set_transform clears them first)
        for name, rows in groups.items():
            self._check_window(tree, name, batch, rows, name in jumped)
        for name, (parent, interpolation) in new.items():
            self._add(tree, name, parent, interpolation)
            self.frames[name] = (parent, interpolation)
        now = time.monotonic()
        for name, rows in batch.groups.items():
            if name in groups:
                tree.set_transform(name, transforms[rows], stamp=stamps[rows],
                                   covariance=None if batch.covariances is None else batch.covariances[rows])
                if len(rows):
                    self.heard[name] = now
            else:  # a static live frame: its last sample is its pose (and its covariance, the edge's)
                last = int(rows[-1])
                cov = None if batch.covariances is None or np.isnan(batch.covariances[last, 0, 0]) else \
                    batch.covariances[last]
                tree.set_transform(name, transforms[last], covariance=cov)
        events = [{**frame_event(tree, name, "created" if name in new else "replaced", source), "live": True}
                  for name in statics]
        moving_new = {n: held for n, held in new.items() if held[1] != STATIC}
        if not moving_new and not groups:
            return events
        count = sum(len(rows) for rows in groups.values())
        newest = max((float(stamps[rows].max()) for rows in groups.values()), default=None)
        events += [_cleared(jumped, "jump_back", source)] if jumped else []
        declared = [{"frame": n, "parent": p, "interpolation": i} for n, (p, i) in moving_new.items()]
        return events + [{"kind": "samples", "frame": None, "parent": None, "source": source,
                          "stamp": newest, "count": count, "declared": declared,
                          RAW_FRAMES: SampleFrames({n: batch.frames[n] for n in groups})}]

    def _check_window(self, tree: ft.FrameTree, name: str, batch: Batch, rows: np.ndarray, fresh: bool) -> None:
        """Refuse the batch if the window, counted from ``name``'s newest sample once ``rows`` are
        in (``fresh``: its held samples are cleared first), would drop one of them at once (the
        tree keeps stamps from newest - history on)."""
        sent = batch.stamps[rows]
        span = tree.time_range(name) if name in self.frames and not fresh else None
        newest = float(sent.max()) if span is None else max(float(sent.max()), float(span[1]))
        oldest = int(np.argmin(sent))
        if sent[oldest] < newest - self.history:
            whose = "held" if span is not None and newest == float(span[1]) else "in this batch"
            raise ft.FrameTreeError(
                f"{batch.place(int(rows[oldest]))}: frame {name!r}: a sample at t={float(sent[oldest])!r} is older "
                f"than the history window allows ({self.history:g} s before its newest sample, at t={newest!r}, "
                f"{whose}); it would be dropped at once, so nothing was taken (send at most "
                f"{self.history:g} s of a frame's samples at a time)")


def _kind(interpolation: str) -> str:
    """A live frame's kind in words: ``static`` or ``linear interpolation``."""
    return interpolation if interpolation == STATIC else f"{interpolation} interpolation"


def _deleted(frame: str, source: str) -> dict[str, Any]:
    return {"kind": "deleted", "frame": frame, "parent": None, "source": source, "live": True}


def _cleared(frames: list[str], reason: str, source: str) -> dict[str, Any]:
    """A ``cleared`` event: live ``frames`` dropped their samples (``reason``: ``request`` or ``jump_back``)."""
    return {"kind": "cleared", "frame": None, "parent": None, "source": source, "frames": frames, "reason": reason}


@dataclass
class Batch:
    """One ``POST /samples`` body, checked: declarations, each frame's rows, the samples,
    each frame's stamps and dual quaternions (for its event), the body's items ``(frame,
    number of samples, whether a stack)`` in order, and each frame they name (an empty
    stack's too) with the index of its first item."""

    declare: list[tuple[str, str, str]]
    groups: dict[str, np.ndarray]
    stamps: np.ndarray
    transforms: ft.Transform
    frames: dict[str, tuple[np.ndarray, np.ndarray]]
    items: list[tuple[str, int, bool]]
    named: dict[str, int]
    covariances: np.ndarray | None = None  # (N, 6, 6), NaN for a sample without one

    @classmethod
    def of(cls, declare: list[tuple[str, str, str]], names: list[str], stamps: np.ndarray,
           transforms: ft.Transform, items: list[tuple[str, int, bool]] | None = None,
           covariances: np.ndarray | None = None) -> Batch:
        """The batch of checked ``declare`` and samples (off the event loop, or briefly on it);
        ``items`` by default: one single sample an item; ``covariances`` as ``parse_samples`` gives them."""
        groups = _groups(names)
        dq = transforms.dual_quaternion.reshape(-1, 8)
        items = [(n, 1, False) for n in names] if items is None else items
        frames = [name for name, _, _ in items]
        named = dict(zip(reversed(frames), range(len(frames) - 1, -1, -1)))  # each frame's first item (in C)
        return cls(declare, groups, stamps, transforms, {n: (stamps[rows], dq[rows]) for n, rows in groups.items()},
                   items, named, covariances)

    def place(self, row: int) -> str:
        """Where sample ``row`` (of all, in order) is in the body: ``samples[i].stamps[j]`` or ``samples[i].stamp``."""
        start = 0
        for i, (_, n, stacked) in enumerate(self.items):
            if row < start + n:
                return f"samples[{i}].stamps[{row - start}]" if stacked else f"samples[{i}].stamp"
            start += n
        raise IndexError(row)


def _groups(names: list[str]) -> dict[str, np.ndarray]:
    """The rows of each frame name, in first-seen order."""
    if not names:
        return {}
    unique, first, inverse = np.unique(np.asarray(names, dtype=object), return_index=True, return_inverse=True)
    rows = np.split(np.argsort(inverse, kind="stable"), np.cumsum(np.bincount(inverse))[:-1])
    return {str(unique[k]): rows[k] for k in np.argsort(first)}


def _declaration(item: Any, k: int) -> tuple[str, str, str]:
    where = f"declare[{k}]"
    if not isinstance(item, dict) or set(item) - {"frame", "parent", "interpolation", "static"}:
        raise HTTPProblem(422, "invalid_request", f"{where}: expected {{frame, parent, interpolation}} or "
                          f"{{frame, parent, static: true}}, got {json.dumps(item)[:80]}")
    name = check_name(_string(item, "frame"), creating=True)
    parent = _string(item, "parent")
    static = item.get("static", False)
    if not isinstance(static, bool) or static and "interpolation" in item:
        raise HTTPProblem(422, "invalid_request", f"{where}.static: expected true or false (a static live frame "
                          f"has no interpolation), got {json.dumps(item)[:80]}")
    if static:
        return name, parent, STATIC
    interpolation = item.get("interpolation", "linear")
    if interpolation not in ("linear", "sclerp", "step"):
        raise HTTPProblem(422, "invalid_request", f"{where}.interpolation: expected linear, sclerp or step, "
                          f"got {json.dumps(interpolation)[:40]}")
    return name, parent, interpolation


def _samples_request(raw: bytes, angle_unit: str, length_unit: str | None) -> Batch:
    """A POST /samples body checked in full (a worker thread)."""
    body = dict(_object(parse_json(raw, _problem), "samples body"))
    extra = set(body) - {"declare", "samples", "units"}
    if extra:
        raise HTTPProblem(422, "invalid_request", f"unknown key(s) {sorted(extra)} (expected declare, samples, units)")
    angle_unit = _angle_unit(body.get("units"), angle_unit, length_unit)
    declare = body.get("declare", [])
    items = body.get("samples", [])
    if not isinstance(declare, list) or not isinstance(items, list):
        raise HTTPProblem(422, "invalid_request", "declare and samples: expected lists")
    if len(items) > MAX_SAMPLES:
        raise HTTPProblem(413, "too_large", f"samples: expected at most {MAX_SAMPLES} a request, got {len(items)}")
    decls = [_declaration(item, k) for k, item in enumerate(declare)]
    try:
        names, stamps, transforms, covariances = ft.parse_samples(items, angle_unit=angle_unit, covariances=True)
    except ft.SceneError as exc:  # each problem's place, from the body's top
        raise ft.SceneError([ft.Problem(p.message, location=("samples", *p.location)) for p in exc.problems]) from None
    stacked = [(item["frame"], len(item["stamps"]), True) if "stamps" in item else (item["frame"], 1, False)
               for item in items]  # parse_samples's rule: an item with stamps is a stack
    return Batch.of(decls, names, stamps, transforms, stacked, covariances)


def _packed_request(raw: bytes) -> Batch:
    """A packed POST /samples body checked in full (on the event loop if small, else in a
    worker thread): the same checks and errors as the JSON form's stacks."""
    try:
        header, payload = _packed.split(raw)
    except _packed.PackedError as exc:
        raise HTTPProblem(400, "malformed_json", f"request body: {exc}") from None
    header = dict(_object(parse_json(header, _problem, "packed samples header"), "packed samples header"))
    extra = set(header) - {"declare", "samples"}
    if extra:
        raise HTTPProblem(422, "invalid_request", f"header: unknown key(s) {sorted(extra)} (expected declare, "
                          "samples)")
    declare, items = header.get("declare", []), header.get("samples", [])
    if not isinstance(declare, list) or not isinstance(items, list):
        raise HTTPProblem(422, "invalid_request", "header: declare and samples: expected lists")
    entries = []
    for i, item in enumerate(items):
        if (not isinstance(item, dict) or set(item) != {"frame", "count"} or not isinstance(item["frame"], str)
                or isinstance(item["count"], bool) or not isinstance(item["count"], int) or item["count"] < 0):
            raise ft.SceneError(ft.Problem(f"expected {{frame: NAME, count: N >= 0}}, got {json.dumps(item)[:80]}",
                                           location=("samples", i)))
        entries.append((item["frame"], item["count"]))
    if sum(n for _, n in entries) > MAX_SAMPLES:
        raise HTTPProblem(413, "too_large", f"samples: expected at most {MAX_SAMPLES} a request, got "
                          f"{sum(n for _, n in entries)}")
    decls = [_declaration(item, k) for k, item in enumerate(declare)]
    names, stamps, transforms = _packed.checked(entries, payload)
    return Batch.of(decls, names, stamps, transforms, [(frame, n, True) for frame, n in entries])


async def off_the_loop(limiter: anyio.CapacityLimiter, read: Callable[[], tuple[ft.FrameTree, Any]],
                       work: Callable[[ft.FrameTree, Any], Any]) -> Any:
    """``work(tree, state)`` in a worker thread (at most ``limiter``'s many at once), over a copy
    of the served ``tree`` and the ``state`` read with it by ``read()`` on the event loop.

    The copy is taken on the loop, where every change to the served tree is made, so the
    work sees whole batches, as it would on the loop; it costs O(frames), not O(samples)
    (a history's samples are shared until the served tree writes to it). A big read so
    holds the loop no longer than that copy.
    """
    async with limiter:  # (waiting here holds no copy)
        tree, state = read()
        return await run_in_threadpool(work, tree.copy(), state)


def snapshot(tree: ft.FrameTree, live: LiveFrames, seq: int, instance: str, packed: bool = False) -> dict[str, Any]:
    """Every frame with its edge (a dual quaternion, or interpolation, stamps and samples;
    with ``packed``, a dynamic frame's samples as ``packed``, as in a packed event).

    A joint frame also has its ``joint`` (``events.joint_data``: type, axis, limits,
    position, name, mimic, origin). A moving joint has its ``interpolation`` and, instead
    of edge samples, its ``stamps`` and joint ``positions`` (with ``packed``,
    ``packed_positions``), none for one that mimics another (it follows its leader).
    Stamps, samples and positions are numpy arrays: ``BigJSON`` writes them.
    """
    frames = []
    for name in tree:
        item: dict[str, Any] = {"name": name, "parent": tree.parent(name)}
        joint = joint_data(tree, name)
        if joint is not None:
            item["joint"] = joint
        if joint is not None and tree.is_dynamic(name):
            item["interpolation"] = tree.interpolation(name)
            if joint["mimic"] is None:
                item.update(_joint_positions(*tree.joint_samples(name), packed))
        elif tree.is_dynamic(name):
            stamps, samples = tree.samples(name)
            dq = samples.dual_quaternion.reshape(-1, 8)
            item["interpolation"] = tree.interpolation(name)
            if packed:
                item["packed"] = _packed.encode_frames({name: (stamps, dq)})
            else:
                item.update(stamps=stamps, dual_quaternions=dq)  # (arrays: BigJSON writes them a piece at a time)
        else:
            item["dual_quaternion"] = tree.transform(name).dual_quaternion.tolist()
        frames.append(item)
    return {"instance": instance, "seq": seq, "history": live.history, "length_unit": tree.length_unit,
            "live": list(live.frames), "frames": frames}


def _joint_positions(stamps: np.ndarray, positions: np.ndarray, packed: bool) -> dict[str, Any]:
    """A moving joint's stamped positions as a snapshot holds them."""
    if packed:
        return {"packed_positions": _packed.encode_positions(stamps, positions)}
    return {"stamps": stamps, "positions": positions}


def _announce(announced: set[tuple[str, str]], who: str, frames: Iterable[str]) -> None:
    """Log the first batch each source sends for each live frame (not every batch: a publisher
    sends hundreds a second)."""
    new = [frame for frame in frames if (who, frame) not in announced]
    if new and len(announced) < MAX_ANNOUNCED:
        announced.update((who, frame) for frame in new)
        shown = ", ".join(new[:10]) + (f" and {len(new) - 10} more" if len(new) > 10 else "")
        audit.info("samples of %s from %s", shown, who)


def make_samples_router(ctx: Context, live: LiveFrames) -> APIRouter:
    """``POST /samples``, ``POST /poses`` and ``GET /snapshot``, bound to ``ctx``."""
    router = APIRouter()
    reads = [Depends(ctx.guard.read)] if ctx.guard.token_reads else []
    errors = {s: {"description": "error", "content": {"application/json": {"schema": ERROR_SCHEMA}}}
              for s in (400, 401, 403, 404, 409, 413, 422)}
    announced: set[tuple[str, str]] = set()  # (source, frame) pairs the log has named

    @router.post("/samples", dependencies=[Depends(ctx.guard.samples)], responses=errors,
                 summary="declare live frames and add a batch of samples, all or nothing (in memory only)")
    async def post_samples(request: Request, source: str | None = Query(
            None, max_length=200, description="who publishes these samples (GET /stats, frametree monitor)")) -> JSON:
        store = ctx.live()
        raw = await read_body(request, SAMPLE_BODY_BYTES, also=_packed.MEDIA_TYPE)
        if media_type(request) == _packed.MEDIA_TYPE and len(raw) <= INLINE_BYTES:
            batch = _packed_request(raw)  # a few hundred µs of numpy: cheaper than handing the GIL around
        elif media_type(request) == _packed.MEDIA_TYPE:
            batch = await run_in_threadpool(_packed_request, raw)
        else:
            batch = await run_in_threadpool(_samples_request, raw, store.angle_unit, store.tree.length_unit)
        who = source_of(request)
        events = live.ingest(store.tree, batch, source=who)
        for event in events:
            if event.get("kind") == "samples":
                if source:
                    event["publisher"] = source
                _announce(announced, who, event[RAW_FRAMES].frames)
        ctx.broker.publish(events)
        return JSON({"accepted": len(batch.stamps), "seq": ctx.broker.seq})

    @router.delete("/samples", dependencies=[Depends(ctx.guard.clear)], responses=errors,
                   summary="drop live frames' samples, keeping them declared (a clock that jumped back)")
    async def clear_samples(request: Request, frame: list[str] | None = Query(
            None, description="a live frame (repeatable); none: every live frame")) -> JSON:
        events = live.clear(ctx.live().tree, frame, source=source_of(request))
        ctx.broker.publish(events)
        return JSON({"cleared": events[0]["frames"] if events else [], "seq": ctx.broker.seq})

    big_reads = anyio.CapacityLimiter(BIG_READS)

    @router.post("/poses", dependencies=reads, responses=errors,
                 summary="many frames' poses in relative_to, each at one time or a list of times, and with "
                         "\"velocity\": true their velocities")
    async def poses(request: Request, wait: float | None = Query(None, description=WAIT_HELP)) -> JSON:
        raw = await read_body(request, ctx.max_body_bytes)
        asked = await run_in_threadpool(poses_request, raw)
        frames, relative_to, at = asked.frames, asked.relative_to, asked.at
        await answerable(ctx.broker, lambda: ctx.live().tree, frames, relative_to, at, wait)  # (with wait=)
        count = len(frames) * (len(at) if isinstance(at, np.ndarray) else 1)

        def answer(tree: ft.FrameTree, _: Any = None) -> list[dict[str, Any]]:
            out = []
            for name in frames:
                item: dict[str, Any] = {"frame": name}
                if asked.covariance is False:
                    item["dual_quaternion"] = tree.pose(name, relative_to=relative_to, at=at).dual_quaternion
                else:  # (the pose and its covariance, from one walk of the path)
                    found = tree.pose(name, relative_to=relative_to, at=at, covariance=asked.covariance)
                    item.update(dual_quaternion=found.pose.dual_quaternion, covariance=found.covariance)
                if asked.velocity:  # GET /velocity's twist
                    twist = tree.velocity(name, relative_to=relative_to, at=at, expressed_in=asked.expressed_in)
                    item.update(linear=twist.linear, angular=twist.angular)
                out.append(item)
            return out

        if count <= INLINE_POSES:
            out = answer(ctx.live().tree)
        else:
            out = await off_the_loop(big_reads, lambda: (ctx.live().tree, None), answer)
        head = {"relative_to": relative_to, "at": at}
        if asked.velocity:
            head["expressed_in"] = asked.expressed_in or relative_to
        return await run_in_threadpool(lambda: BigJSON({**head, "poses": out}))

    @router.get("/snapshot", dependencies=reads, responses=errors,
                summary="every frame with its edge or samples, and the seq of the last event it reflects")
    async def get_snapshot(samples: Literal["json", "packed"] = Query(
            "json", description="how live frames carry their samples: JSON lists, or packed float64")) -> JSON:
        def read() -> tuple[ft.FrameTree, tuple[LiveFrames, int]]:  # the seq and live frames of that tree
            return ctx.live().tree, (live.copy(), ctx.broker.seq)

        def answer(tree: ft.FrameTree, state: tuple[LiveFrames, int]) -> JSON:
            return BigJSON(snapshot(tree, *state, ctx.broker.instance, packed=samples == "packed"))

        return await off_the_loop(big_reads, read, answer)

    return router
