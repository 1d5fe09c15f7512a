"""The ``frametree`` commands that write a scene file: ``init``, ``set`` and ``rm``.

Each edit runs under the file's writers' lock from the read to the rename, and again on
the new text when a program that ignores the lock saved the file in between. Moving
frames' keyframes are ``_cli_keyframes``'s. ``_cli.py`` registers these with
``add_commands`` and maps their errors to exit codes.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
from collections.abc import Callable, Sequence

import frametree as ft
from frametree import _cli_keyframes as _keyframes
from frametree._cli_args import (UsageError, add_at, add_joints, add_scene, add_units, default_scene,
                                 joint_positions, shown_position)
from frametree._cli_text import short_pose

__all__ = ["add_commands"]

_POSE_FLAGS = ("rotation", "matrix", "dual_quaternion")
_YAML_FLAGS = (*_POSE_FLAGS, "metadata")
_LINE_BREAKS = frozenset("\n\r\x85\u2028\u2029")  # every character YAML parsers end a line at
#: How often ``set`` and ``rm`` read, edit and save again when the file changed meanwhile.
_EDIT_TRIES = 5


def _flag(key: str) -> str:
    return "--" + key.replace("_", "-")


def _flow_value(key: str, text: str) -> str:
    """``text`` if it is one YAML flow collection on one line, as the flag's help shows.

    The flags' values are pasted into a frame body, one ``key: value`` line each; a value
    on one line that opens with ``{`` or ``[`` can only ever be that key's value (another
    key needs a new line), so nothing a user types reaches another key.
    """
    stripped = text.strip()
    if any(c in _LINE_BREAKS for c in text) or not stripped[:1] in ("{", "["):
        raise UsageError(f"{_flag(key)}: expected one line of YAML flow, a mapping '{{...}}' or a list '[...]', "
                         f"got {text!r}")
    return stripped


def _parsed(body: dict[str, str], unit: str, typed: list[str]) -> tuple[str | None, ft.Transform, object]:
    """``parse_frame`` of the flags' body; a problem names the flag whose value it is in.

    ``typed`` are the keys whose values the user typed as YAML: a problem in the whole body
    is looked for in each of them alone first (a syntax error's line may be the next one).
    """
    def flagged(key: str | None, problems: list[ft.Problem]) -> str:  # (key None: not one flag's)
        given = f" {body[key]!r}" if key in body else ""
        return "; ".join(dict.fromkeys(f"{_flag(key)}{given}: {p.message}" if key else p.message for p in problems))

    try:
        return ft.parse_frame("\n".join(f"{key}: {value}" for key, value in body.items()), angle_unit=unit)
    except ft.SceneError as exc:
        for flag in typed:
            try:
                ft.parse_frame(f"parent: p\n{flag}: {body[flag]}", angle_unit=unit)  # (a parent: a pose is allowed)
            except ft.SceneError as alone:
                raise UsageError(flagged(flag, alone.problems)) from None
        keys = list(body)
        located: dict[str | None, list[ft.Problem]] = {}
        for problem in exc.problems:
            key: str | None = (str(problem.location[0]) if problem.location else
                   keys[problem.line - 1] if problem.line is not None and 0 < problem.line <= len(keys) else None)
            located.setdefault(key, []).append(problem)
        raise UsageError("; ".join(flagged(key, problems) for key, problems in located.items())) from None


def _retried(command: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """``command`` (it opens ``args.scene``, edits, saves) under the file's lock, run again on the
    new text when a program that ignores the lock saved the file between the read and the save."""
    @functools.wraps(command)
    def run(args: argparse.Namespace) -> int:
        for _ in range(_EDIT_TRIES):
            try:
                with ft.SceneFile.lock(args.scene):
                    return command(args)
            except ft.SceneChangedError:
                continue
        raise ft.SceneError(ft.Problem(f"the file kept changing on disk while saving ({_EDIT_TRIES} tries); "
                                       "nothing was written, run the command again", file=args.scene))
    return run


def _cmd_init(args: argparse.Namespace) -> int:
    path = args.file or args.scene or default_scene(create=True)
    if args.file and args.scene:
        raise UsageError("init: the scene file is given twice; name it once (init FILE, or --scene FILE)")
    if os.path.lexists(path) and not args.force:
        raise UsageError(f"{path} exists: pass --force to start it again (its frames are lost), or edit it with set")
    tree = ft.FrameTree(length_unit=args.length)
    if args.root:
        tree.add_frame(args.root)
    with ft.SceneFile.lock(path):
        if args.force and os.path.lexists(path):
            os.unlink(path)  # started again on purpose: whatever it held (even a broken file) goes
        ft.save_scene(tree, path, angle_unit=args.units or "deg")
    root = f", root {args.root!r}" if args.root else ""
    print(f"created {path}: a scene in {args.length} and {args.units or 'deg'}{root}; add frames with "
          f"frametree set FRAME --parent {args.root or 'P'} --translation X Y Z --scene {path}")
    return 0


def _pose_only(args: argparse.Namespace, tree: ft.FrameTree) -> bool:
    """Whether ``set`` changes nothing of an existing frame but its one static pose."""
    return (args.metadata is None and args.at is None and not args.moving and not args.static
            and args.parent in (None, tree.parent(args.frame)))


@_retried
def _cmd_set(args: argparse.Namespace) -> int:
    changes = [key for key in ("parent", "translation", *_YAML_FLAGS) if getattr(args, key) is not None]
    if args.joint_position is not None:
        if args.frame is None:
            raise UsageError("set: --joint-position moves the joint of FRAME: name it (or use --joint NAME=VALUE)")
        args.joints = [*args.joints, (args.frame, args.joint_position)]
    elif args.joints and args.frame is not None:
        raise UsageError(f"set {args.frame}: --joint NAME=VALUE names its joint itself: drop {args.frame!r}")
    if args.joints:
        if changes or args.static or args.moving:
            raise UsageError("set: --joint moves joints and goes alone; set a joint frame's pose (its origin) "
                             "in another call")
        return _set_joints(args)
    if args.frame is None:
        raise UsageError("set: name the FRAME to add or change (or move joints with --joint NAME=VALUE)")
    if args.static and args.at is not None:
        raise UsageError(f"set {args.frame}: --static gives a frame one pose, at every time: drop --at")
    if args.moving and args.at is None:
        raise UsageError(f"set {args.frame}: --moving needs the keyframe's time: give --at T")
    if args.interpolation is not None and args.at is None:
        raise UsageError(f"set {args.frame}: --interpolation says how a frame that starts moving at --at T "
                         "moves: give --at T")
    created = not os.path.lexists(args.scene)
    scene = ft.SceneFile.new(args.scene, angle_unit=args.units or "deg") if created else ft.SceneFile.open(args.scene)
    tree = scene.tree
    # An included frame is its file's, but for its pose, which this file may override (and a frame
    # of this file may hang below one).
    refused = scene.included(args.frame)
    if refused is not None and not (scene.overridable(args.frame) and _pose_only(args, tree)):
        raise refused
    exists = args.frame in tree
    if not changes and not args.static and (exists or len(tree)):
        raise UsageError(f"set {args.frame}: nothing to change; give --parent, --translation, --rotation, "
                         "--matrix, --dual-quaternion, --metadata or --joint NAME=VALUE")
    if not exists and args.parent is None and len(tree):
        roots = ", ".join(tree.roots()[:3])
        raise ft.FrameTreeError(f"frame {args.frame!r} is new: say where it hangs with --parent P (the roots: "
                                f"{roots}), or --parent '' for another root")
    body: dict[str, str] = {key: _flow_value(key, getattr(args, key))
                            for key in _YAML_FLAGS if getattr(args, key) is not None}
    # The body is a scene-file frame entry in YAML, so --rotation and friends take
    # exactly what a scene file takes and the scene layer validates it.
    if args.parent is not None:
        body = {"parent": json.dumps(args.parent) if args.parent else "null", **body}
    elif exists:
        body = {"parent": json.dumps(tree.parent(args.frame)), **body}
    if args.translation is not None:
        body["translation"] = json.dumps(args.translation)
    pose_keys = {"translation", *_POSE_FLAGS} & body.keys()
    if exists:
        # a joint frame's pose keys are its joint's origin; a keyframe's, the frame's edge at --at
        edge = _keyframes.base_pose(tree, args.frame, args.at)
        if pose_keys == {"rotation"} or (not pose_keys and args.static):  # keep where it is
            body["translation"] = json.dumps(edge.translation.tolist())
        if pose_keys == {"translation"} and not args.replace or (not pose_keys and args.static):
            body["rotation"] = json.dumps({"wxyz": edge.rotation.tolist()})  # keep how it is turned
        if "metadata" not in body:
            body["metadata"] = json.dumps(tree.metadata(args.frame))
    typed = [key for key in _YAML_FLAGS if getattr(args, key) is not None]
    parent, tf_parent_frame, metadata = _parsed(body, args.units or scene.angle_unit, typed)
    if pose_keys or args.at is not None or args.static:
        line = _keyframes.set_pose(scene, args, parent, tf_parent_frame, metadata)
        if line is not None:
            print(f"{'created ' if created else ''}{args.scene}: {line}")
            return 0
    note = ""
    if not exists:
        tree.add_frame(args.frame, parent, tf_parent_frame, metadata=metadata)
    else:
        old_parent, old_edge = tree.parent(args.frame), tree.transform(args.frame)
        old_metadata = tree.metadata(args.frame)
        if parent is None and old_parent is not None and not old_edge.approx_equal(ft.Transform.identity(), atol=0):
            note = (f"; it is now a root, so its pose in {old_parent!r} ({short_pose(old_edge)}) "
                    "was dropped: a root has no pose")
        if parent != old_parent:
            keep = "transform" if pose_keys or args.keep_transform else "pose"
            tree.reparent(args.frame, parent, keep=keep)
        if pose_keys:
            tree.set_transform(args.frame, tf_parent_frame)
        if metadata != old_metadata:
            tree.set_metadata(args.frame, metadata)
        if (parent == old_parent and tree.transform(args.frame) == old_edge
                and tree.metadata(args.frame) == old_metadata):
            print(f"{args.scene}: {args.frame!r} unchanged (it already has these values); nothing written")
            return 0
    scene.save()
    if created:
        print(f"created {args.scene}: added {args.frame!r}" + (" (a root)" if args.parent is None else ""))
    else:
        print(f"{args.scene}: {'updated' if exists else 'added'} {args.frame!r}{note}")
    return 0


def _set_joints(args: argparse.Namespace) -> int:
    """``set --joint NAME=VALUE ...``: several joints in one save (at ``--at T`` for moving ones)."""
    scene = ft.SceneFile.open(args.scene)
    tree = scene.tree
    unit = args.units or scene.angle_unit
    new = joint_positions(tree, args.joints, unit=unit, clamp=args.clamp, moving=args.at is not None)
    shown = ", ".join(f"{name}={shown_position(tree, tree.joint(tree.joints()[name]), value, unit)}"
                      for name, value in new.items())
    if args.at is None:
        before = tree.joint_positions()
        if all(before[name] == value for name, value in new.items()):
            print(f"{args.scene}: unchanged ({shown} already); nothing written")
            return 0
        tree.set_joint_positions(new)
    else:
        tree.set_joint_positions(new, stamp=args.at)
    scene.save()
    print(f"{args.scene}: set {shown}" + ("" if args.at is None else f" at t={args.at:g}"))
    return 0


def _names_list(names: Sequence[str], most: int = 5) -> str:
    shown = ", ".join(map(repr, names[:most]))
    return shown + (f" and {len(names) - most} more" if len(names) > most else "")


@_retried
def _cmd_rm(args: argparse.Namespace) -> int:
    scene = ft.SceneFile.open(args.scene)
    refused = scene.included(args.frame)
    if refused is not None:
        raise refused
    tree = scene.tree
    if args.at is not None:
        if args.children not in (None, "refuse"):
            raise UsageError(f"rm {args.frame}: --at drops one keyframe and keeps the frame: drop --children")
        tree.pose(args.frame, relative_to=args.frame)  # an unknown frame: its own error
        print(f"{args.scene}: {_keyframes.remove_keyframe(scene, args.frame, args.at)}")
        return 0
    tree.pose(args.frame, relative_to=args.frame)
    children = tree.children(args.frame)
    if children and args.children in (None, "refuse"):
        raise ft.FrameTreeError(f"frame {args.frame!r} has {len(children)} child frame(s) ({_names_list(children)}): "
                                "pass --children delete to remove them too, or --children reparent to hand them "
                                "to its parent")
    before = len(tree)
    dropped: list[str] = []
    if args.children == "reparent" and tree.parent(args.frame) is None:
        # its children become roots, and a root has no pose: their edges go
        identity = ft.Transform.identity()
        dropped = [c for c in children if not tree.transform(c).approx_equal(identity, atol=0)]
    tree.remove_frame(args.frame, children=args.children or "refuse")
    scene.save()
    others = before - len(tree) - 1
    note = ""
    if dropped:
        note = (f"; {_names_list(dropped)} became root(s), so their poses in {args.frame!r} were dropped: "
                "a root has no pose")
    print(f"{args.scene}: removed {args.frame!r}" + (f" and {others} frame(s) below it" if others else "") + note)
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add ``init``, ``set`` and ``rm`` to the CLI's subcommands."""
    p = sub.add_parser("init", help="start a scene file", description=(
        "Start a scene file: 'frametree init robot.yaml --root world' writes an empty scene with one root. "
        "Without FILE: --scene's, else $FRAMETREE_SCENE, else ./frametree.yaml."))
    p.add_argument("file", nargs="?", metavar="FILE", help="the scene file to write")
    p.add_argument("--scene", "-s", metavar="FILE", help="the same as FILE")
    p.add_argument("--root", metavar="NAME", help="a root frame to start with (e.g. world)")
    add_units(p, "the file declares for angles")
    p.add_argument("--length", default="m", metavar="UNIT", help="the file's length unit (default: m)")
    p.add_argument("--force", action="store_true", help="replace FILE if it exists")
    p.set_defaults(run=_cmd_init, creates=True)

    p = sub.add_parser("set", help="add or change a frame, or move joints, keeping the rest of the file",
                       description=(
                           "Add or change FRAME (its parent, pose, metadata), or move joints with --joint "
                           "NAME=VALUE (several in one call). On a file that does not exist yet, set creates it; "
                           "the first frame of a scene becomes its root."))
    p.add_argument("frame", nargs="?", metavar="FRAME")
    add_scene(p, frame=True, legacy="set FILE FRAME", verb="edits")
    p.add_argument("--parent", metavar="P", help="parent frame ('' for a root)")
    p.add_argument("--translation", nargs=3, type=float, metavar=("X", "Y", "Z"))
    p.add_argument("--rotation", metavar="YAML",
                   help="a rotation as in scene files, e.g. '{axis: [0, 1, 0], angle: 30}' or '{rpy: [0, 0, 90]}'")
    p.add_argument("--matrix", metavar="YAML", help="a 4x4 matrix as rows, e.g. '[[1,0,0,0],...]'")
    p.add_argument("--dual-quaternion", dest="dual_quaternion", metavar="YAML",
                   help="'{real: [w, x, y, z], dual: [w, x, y, z]}'")
    p.add_argument("--metadata", metavar="YAML", help="free-form metadata, e.g. '{mesh: arm.obj}'")
    add_joints(p, "move a joint, saved in the file")
    p.add_argument("--joint-position", dest="joint_position", type=float, metavar="VALUE",
                   help="move FRAME's joint to VALUE (the same as --joint FRAME=VALUE)")
    add_units(p, "of --rotation and --joint angles")
    p.add_argument("--replace", action="store_true",
                   help="with --translation alone, reset the rotation instead of keeping it")
    p.add_argument("--keep-transform", action="store_true",
                   help="with --parent alone, keep the edge's numbers instead of the frame's pose")
    add_at(p, "set the keyframe at T seconds of a moving frame or joint (added, or replaced if one is at T)")
    p.add_argument("--moving", action="store_true",
                   help="with --at on a static frame, make it move: this keyframe becomes its first")
    p.add_argument("--interpolation", choices=("linear", "sclerp", "step"),
                   help="with --at, how a frame that starts moving here is interpolated (default linear; "
                        "a moving frame keeps its own)")
    p.add_argument("--static", action="store_true",
                   help="make a moving frame static: the pose given (or its last keyframe) replaces its keyframes")
    p.set_defaults(run=_cmd_set, creates=False)

    p = sub.add_parser("rm", help="remove a frame (or one keyframe of a moving frame)")
    p.add_argument("frame", metavar="FRAME")
    add_scene(p, frame=True, legacy="rm FILE FRAME", verb="edits")
    p.add_argument("--children", choices=("delete", "reparent", "refuse"),
                   help="what to do with its children: remove them too, or hand them to its parent "
                        "(default: refuse, when it has any)")
    add_at(p, "drop only the moving frame's keyframe at T seconds")
    p.set_defaults(run=_cmd_rm)
