"""The live frames of one service (``LiveFrames``) and a checked batch of their samples
(``Batch``): which frames are live, their parents and interpolations, how a batch goes into
a tree (all or nothing, the history window, a clock that jumps back, static live frames),
and the events it gives. ``samples`` reads the requests and serves the routes; its module
doc says what the service promises of them.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

import frametree as ft

from .auth import LOCAL
from .changes import frame_event
from .errors import HTTPProblem
from .events import RAW_FRAMES, SampleFrames

__all__ = ["Batch", "Events", "HISTORY_SECONDS", "LiveFrames", "STATIC", "problem"]

#: What a static live frame holds in place of an interpolation (``LiveFrames.frames``).
STATIC = "static"
#: Default history window of live frames, in seconds (tf2's cache time).
HISTORY_SECONDS = 10.0

Events = list[dict[str, Any]]
Saved = dict[str, tuple[np.ndarray, np.ndarray]]


def problem(message: str, location: tuple[str | int, ...]) -> Exception:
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
