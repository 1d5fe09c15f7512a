"""``frametree set FRAME --at T`` and ``rm FRAME --at T``: keyframes of moving frames.

``set`` parses the pose flags (``_cli._cmd_set``) and hands the pose here; these edit the
scene's tree and save it, so the file's lock, the check for a save by another program
meanwhile and the text-preserving save are ``set``'s and ``rm``'s own. A frame's kind
never changes by accident: ``--at`` on a static frame, or a pose without ``--at`` on a
moving one, is refused with the flag that does it on purpose (``--moving``, ``--static``).
``--interpolation`` chooses how a frame that starts moving moves; a moving frame keeps its own.
"""

from __future__ import annotations

import argparse
from typing import Any

import frametree as ft

__all__ = ["base_pose", "remove_keyframe", "set_pose"]


def _span(tree: ft.FrameTree, name: str) -> str:
    stamps = tree.samples(name)[0]
    if len(stamps) == 1:
        return f"1 keyframe, at t={stamps[0]:g}"
    return f"{len(stamps)} keyframes, t {stamps[0]:g} to {stamps[-1]:g}"


def base_pose(tree: ft.FrameTree, name: str, at: float | None) -> ft.Transform:
    """What a partial pose (``--translation`` or ``--rotation`` alone) keeps the rest of:
    the frame's edge at ``at`` (clipped to its keyframes' span) for a moving frame, else its edge."""
    if at is None or not tree.is_dynamic(name):
        return tree.joint_origin(name)
    first, last = tree.time_range(name)
    return tree.pose(name, relative_to=tree.parent(name), at=min(max(at, first), last))


def set_pose(scene: ft.SceneFile, args: argparse.Namespace, parent: str | None, tf: ft.Transform,
             metadata: Any) -> str | None:
    """Set ``args.frame``'s pose ``tf`` as a keyframe at ``args.at`` (or, with ``--static``, as its
    one pose); save. Returns the line to print, ``None`` when the frame is not this module's."""
    tree, name, t = scene.tree, args.frame, args.at
    exists = name in tree
    moving = exists and tree.is_dynamic(name)
    if t is None and not moving and not args.static:
        return None  # a static frame's pose: set's usual work
    if exists and parent != tree.parent(name):
        raise ft.FrameTreeError(f"frame {name!r}: a keyframe keeps the frame's parent; move it under "
                                f"{parent!r} in another call, without --at or --static")
    if t is None:
        if not moving:
            raise ft.FrameTreeError(f"frame {name!r} is static already: set its pose without --static")
        if not args.static:
            raise ft.FrameTreeError(f"frame {name!r} moves ({_span(tree, name)}): give --at T to add or "
                                    "replace the keyframe at T, or --static to replace its keyframes "
                                    "with this one pose")
        span = _span(tree, name)
        tree.make_static(name, tf)
        line = f"{name!r} is static now; its keyframes ({span}) were dropped"
    elif not exists:
        tree.add_frame(name, parent, tf, stamp=t, metadata=metadata, interpolation=args.interpolation)
        scene.save()
        return f"added {name!r}, moving ({tree.interpolation(name)}), with its keyframe at t={t:g}"
    elif not moving:
        if not args.moving:
            raise ft.FrameTreeError(f"frame {name!r} is static (one pose, no keyframes): --at T sets a "
                                    "keyframe of a moving frame; to make it move on purpose, add --moving "
                                    "(this keyframe becomes its first, and its one pose is dropped)")
        tree.make_dynamic(name, interpolation=args.interpolation or "linear")
        tree.set_transform(name, tf, stamp=t)
        line = f"{name!r} moves now ({tree.interpolation(name)}), with its keyframe at t={t:g}"
    else:
        if args.interpolation not in (None, tree.interpolation(name)):
            raise ft.FrameTreeError(f"frame {name!r} moves with {tree.interpolation(name)} interpolation "
                                    f"already: --interpolation {args.interpolation} chooses it only for a frame "
                                    "that starts moving; change its 'interpolation:' line in the file")
        stamps, samples = tree.samples(name)
        held = [k for k, s in enumerate(stamps) if s == t]
        if held and samples[held[0]] == tf and metadata == tree.metadata(name):
            return f"{name!r} unchanged (its keyframe at t={t:g} already has these values); nothing written"
        tree.set_transform(name, tf, stamp=t)
        line = f"{'replaced' if held else 'added'} the keyframe at t={t:g} of {name!r} ({_span(tree, name)})"
    if metadata != tree.metadata(name):
        tree.set_metadata(name, metadata)
    scene.save()
    return line


def remove_keyframe(scene: ft.SceneFile, name: str, t: float) -> str:
    """Drop ``name``'s keyframe at ``t`` and save; returns the line to print."""
    tree = scene.tree
    if not tree.is_dynamic(name):
        raise ft.FrameTreeError(f"frame {name!r} is static: it has no keyframes; without --at, rm "
                                "removes the frame")
    stamps = tree.samples(name)[0]
    if t not in stamps:
        raise ft.FrameTreeError(f"frame {name!r} has no keyframe at t={t:g} ({_span(tree, name)})")
    if len(stamps) == 1:
        raise ft.FrameTreeError(f"frame {name!r}: t={t:g} is its only keyframe; keep a pose with "
                                f"set {name} --static and pose flags, or rm the frame without --at")
    tree.remove_sample(name, t)
    scene.save()
    return f"removed the keyframe at t={t:g} of {name!r} ({_span(tree, name)})"
