"""The writes a service makes to its file's frames, and the events they give: ``PUT`` and
``DELETE /frames`` (``Put``, ``Delete``: ``validate``, ``check``, ``apply``, ``reply``, as the
single writer of ``store`` runs them), a frame's view (``frame_view``) and its event
(``frame_event``), and the events that tell one tree from another (``diff_events``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import frametree as ft

from .events import joint_data

__all__ = ["Delete", "Events", "Put", "diff_events", "frame_event", "frame_view"]

Events = list[dict[str, Any]]


def frame_view(tree: ft.FrameTree, name: str) -> dict[str, Any]:
    """``GET /frames/{name}``: the frame, its parent, its pose in its parent, its children.

    A joint frame's ``transform`` is its whole edge; its ``joint`` holds the joint's name,
    type, position (radians or length units) and ``origin``, the pose a ``PUT`` sets.
    """
    view = {
        "name": name,
        "parent": tree.parent(name),
        "transform": ft.transform_report(tree.transform(name)),
        "children": tree.children(name),
        "metadata": tree.metadata(name),
    }
    joint = tree.joint(name)
    if joint is not None:
        view["joint"] = {"name": joint.name, "type": joint.type, "position": joint.position,
                         "origin": ft.transform_report(tree.joint_origin(name))}
    return view


def frame_event(tree: ft.FrameTree, name: str, kind: str, source: str = "local") -> dict[str, Any]:
    """A frame's event; a joint frame's carries its ``joint`` (``joint_data``), a moving
    frame's its ``interpolation`` (its ``transform`` is then only its newest sample: read
    ``GET /snapshot`` for the samples, or a moving joint's positions)."""
    event = {"kind": kind, "frame": name, "parent": tree.parent(name),
             "transform": ft.transform_report(tree.transform(name)), "source": source}
    joint = joint_data(tree, name)
    if joint is not None:
        event["joint"] = joint
    if tree.is_dynamic(name):
        event["interpolation"] = tree.interpolation(name)
    return event


def _motion(tree: ft.FrameTree, name: str) -> tuple[Any, ...] | None:
    """What a frame's edge holds beyond its newest edge: its joint and origin, a moving
    frame's samples (a moving joint's positions: 270 and -90 degrees make the same edges,
    not the same swing); ``None`` for a plain static frame."""
    joint = tree.joint(name)
    dynamic = tree.is_dynamic(name)
    if joint is None and not dynamic:
        return None
    held: tuple[Any, ...] = () if joint is None else (joint, tree.joint_origin(name).dual_quaternion.tobytes())
    if not dynamic:
        return held
    stamps, samples = tree.samples(name)
    positions = b"" if joint is None else tree.joint_samples(name)[1].tobytes()
    return (*held, tree.interpolation(name), stamps.tobytes(), samples.dual_quaternion.tobytes(), positions)


# --------------------------------------------------------------------------- changes
@dataclass
class Put:
    """Create or replace one frame (``PUT /frames/{name}``)."""

    name: str
    parent: str | None
    transform: ft.Transform
    metadata: dict[str, Any]

    def check(self, tree: ft.FrameTree) -> None:
        name, parent = self.name, self.parent
        if parent is None:
            return
        if parent not in tree:
            raise ft.UnknownFrameError(parent, f"frame {name!r}: unknown parent {parent!r}")
        if name in tree:
            p: str | None = parent
            while p is not None:  # the new parent must not hang below the frame
                if p == name:
                    raise ft.CycleError(name, parent)
                p = tree.parent(p)

    def validate(self) -> None:
        """``SceneError`` unless the scene file can hold the frame and ``GET`` can answer it.

        Metadata must be finite (JSON has no inf or nan) and every string valid Unicode
        (no lone surrogates, which YAML cannot hold). The save checks again that what it
        writes reads back, but that would refuse the whole batch; this refuses one write.
        """
        try:
            json.dumps([self.name, self.metadata], allow_nan=False, ensure_ascii=False).encode("utf-8")
        except ValueError as exc:  # UnicodeEncodeError is one
            what = ("name and metadata: expected valid Unicode text, got a lone surrogate"
                    if isinstance(exc, UnicodeError) else "metadata: expected finite numbers (JSON has no inf or nan)")
            raise ft.SceneError(ft.Problem(what, frame=self.name)) from None

    def apply(self, tree: ft.FrameTree) -> Events:
        name = self.name
        if name not in tree:
            tree.add_frame(name, self.parent, self.transform, metadata=self.metadata)
            return [frame_event(tree, name, "created")]
        if tree.parent(name) != self.parent:
            tree.reparent(name, self.parent, keep="transform")
        if tree.joint_origin(name) != self.transform:  # equal values leave the file alone (a joint's: its origin)
            tree.set_transform(name, self.transform)
        if tree.metadata(name) != self.metadata:
            tree.set_metadata(name, self.metadata)
        return [frame_event(tree, name, "replaced")]

    def reply(self, tree: ft.FrameTree, events: Events) -> dict[str, Any]:
        return {**frame_view(tree, self.name), "created": events[0]["kind"] == "created"}


@dataclass
class Delete:
    """Remove one frame (``DELETE /frames/{name}``)."""

    name: str
    children: str = "refuse"

    def validate(self) -> None:
        """Nothing to check outside the tree."""

    def check(self, tree: ft.FrameTree) -> None:
        if self.name not in tree:
            raise ft.UnknownFrameError(self.name)
        kids = tree.children(self.name)
        if kids and self.children == "refuse":
            raise ft.FrameHasChildrenError(self.name, kids)

    def apply(self, tree: ft.FrameTree) -> Events:
        name = self.name
        kids = tree.children(name)
        doomed = [name]
        if self.children == "delete":
            stack = list(kids)
            while stack:
                frame = stack.pop()
                doomed.append(frame)
                stack.extend(tree.children(frame))
        tree.remove_frame(name, children=self.children)
        events = []
        if self.children == "reparent":
            events = [frame_event(tree, kid, "replaced") for kid in kids]
        return events + [{"kind": "deleted", "frame": f, "parent": None, "source": "local"} for f in doomed]

    def reply(self, tree: ft.FrameTree, events: Events) -> dict[str, Any]:
        return {"removed": [e["frame"] for e in events if e["kind"] == "deleted"]}


def diff_events(old: ft.FrameTree, new: ft.FrameTree, same: set[str]) -> Events:
    """Events that turn ``old`` into ``new`` (for a reload), in ``new``'s frame order; the
    frames in ``same`` are known to be alike in both (by their text: not a joint that mimics
    another, which moves when its leader's text changes)."""
    events = []
    followers = {frame for frame in new.joints().values() if new.joint(frame).mimic is not None}  # type: ignore[union-attr]
    same = same - followers
    for name in new:
        if name not in old:
            events.append(frame_event(new, name, "created", "file"))
        elif name not in same and (old.parent(name) != new.parent(name)
                                   or old.transform(name) != new.transform(name)
                                   or old.metadata(name) != new.metadata(name)
                                   or _motion(old, name) != _motion(new, name)):
            events.append(frame_event(new, name, "replaced", "file"))
    events += [{"kind": "deleted", "frame": n, "parent": None, "source": "file"} for n in old if n not in new]
    return events
