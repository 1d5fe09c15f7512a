"""Copying one tree into another under a frame, every name prefixed: ``graft`` and ``prefixed``.

This is how a scene file's ``include:`` and the loaders' ``prefix=`` bring a part (a robot,
a building) into a scene: each of the part's frames is added as ``prefix + name``, its
roots below ``under`` at identity (or as roots), with its edge, metadata, geometry, joint (the joint's
name and the joint it mimics prefixed too) and, for a moving frame, its samples.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from .._errors import FrameTreeError
from .._names import name_problem
from .joint import Joint, Mimic

if TYPE_CHECKING:
    from .tree import FrameTree

__all__ = ["graft", "prefix_problem", "prefixed"]


def prefix_problem(prefix: object) -> str | None:
    """What is wrong with ``prefix`` as a prefix of frame names ("expected X, got Y"), or ``None``.

    The empty prefix is fine; any other must itself follow the frame-name rule
    (``frametree._names``), so every prefixed name does as long as it is short enough.
    """
    if not isinstance(prefix, str):
        return f"prefix: expected a string, got {type(prefix).__name__}"
    if not prefix:
        return None
    problem = name_problem(prefix)
    return None if problem is None else problem.replace("frame name:", "prefix:", 1)


def _order(part: FrameTree) -> list[str]:
    """The part's frames, parents before children."""
    out: list[str] = []
    todo = list(reversed(part.roots()))
    while todo:
        name = todo.pop()
        out.append(name)
        todo.extend(reversed(part.children(name)))
    return out


def _renamed(joint: Joint, frame: str, prefix: str) -> Joint:
    mimic = joint.mimic
    return dataclasses.replace(joint, name=prefix + (joint.name or frame),
                               mimic=None if mimic is None else Mimic(prefix + mimic.joint, mimic.multiplier,
                                                                      mimic.offset))


def graft(tree: FrameTree, part: FrameTree, *, under: str | None = None, prefix: str = "") -> list[str]:
    """Add every frame of ``part`` to ``tree`` as ``prefix + name``; returns the names added.

    ``part``'s roots go below ``under`` at identity (roots of ``tree`` if ``None``).
    Nothing is added if a name (frame or joint) would collide or a prefix is wrong:
    ``FrameTreeError`` naming the first such name.
    """
    problem = prefix_problem(prefix)
    if problem is not None:
        raise FrameTreeError(problem)
    order = _order(part)
    joints = {name: part.joint(name) for name in order if part.joint(name) is not None}
    taken = [prefix + n for n in order if prefix + n in tree]
    if taken:
        raise FrameTreeError(f"frame {taken[0]!r} already exists" + (f" (and {len(taken) - 1} more)"
                                                                       if len(taken) > 1 else ""))
    held = tree.joints()
    clash = [prefix + (j.name or n) for n, j in joints.items() if prefix + (j.name or n) in held]
    if clash:
        raise FrameTreeError(f"joint {clash[0]!r} already exists (it moves frame {held[clash[0]]!r})")
    for name in order:
        problem = name_problem(prefix + name)
        if problem is not None:
            raise FrameTreeError(problem)
    added = []
    for name in order:
        parent = part.parent(name)
        new = prefix + name
        meta = part.metadata(name) or None
        if parent is None:
            tree.add_frame(new, under, None, metadata=meta)
        elif part.is_dynamic(name) and name not in joints:
            tree.add_frame(new, prefix + parent, metadata=meta, interpolation=part.interpolation(name),
                           covariance=part.covariance(name))
            stamps, samples = part.samples(name)
            if len(stamps):
                tree.set_transform(new, samples, stamp=stamps)
            kept = part.sample_covariances(name)
            if kept:
                slot = tree._id(new)
                tree._covariances.put_samples(slot, np.array(list(kept)), np.array(list(kept.values())),
                                              tree._dynamic[slot])
        else:
            tree.add_frame(new, prefix + parent, part.joint_origin(name), metadata=meta,
                           covariance=part.covariance(name))
        shapes = part._graph.shapes(name)
        if shapes is not None:
            tree._graph.set_shapes(new, shapes)
        added.append(new)
    pending = dict(joints)
    while pending:  # leaders before the joints that mimic them, to any depth
        ready = {n: j for n, j in pending.items()
                 if j.mimic is None or j.mimic.joint not in {(k.name or m) for m, k in pending.items()}}
        if not ready:
            ready = pending  # a mimic of an unknown joint: let set_joint say so
        for name, joint in ready.items():
            tree.set_joint(prefix + name, _renamed(joint, name, prefix))
            del pending[name]
    for name, joint in joints.items():
        if part.is_dynamic(name) and joint.mimic is None:
            tree.make_dynamic(prefix + name, interpolation=part.interpolation(name))
            stamps, positions = part.joint_samples(name)
            if len(stamps):
                tree.set_joint_positions({prefix + (joint.name or name): positions}, stamp=stamps)
    return added


def prefixed(part: FrameTree, prefix: str) -> FrameTree:
    """A copy of ``part`` with every frame and joint name prefixed (``part`` itself if the prefix is empty)."""
    if prefix == "":
        return part
    from .tree import FrameTree

    out = FrameTree(length_unit=part.length_unit)
    graft(out, part, prefix=prefix)
    return out
