"""The ``frametree`` command: a thin shell over the public API.

Exit codes (mapped in ``main``, and only there):

==  ========================================================================
0   success
1   ``check`` found problems in a scene file
2   usage error (unknown option, missing argument)
3   a scene file is missing, unreadable or invalid
4   a frame problem: unknown frame, no path between frames, cycle, children,
    no data at the time asked for (a moving frame)
5   ``serve`` could not start listening (address in use, unknown host, a zenoh endpoint)
6   an optional part is not installed (``plot`` needs ``pip install 'frametree[plot]'``, bags ``[formats]``)
==  ========================================================================
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

import frametree as ft
from frametree import _cli_keyframes as _keyframes
from frametree import _cli_live as _live
from frametree._cli_formats import add_commands as _add_format_commands
from frametree._cli_serve import ServeError
from frametree._cli_serve import add_command as _add_serve_command

EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE, EXIT_SCENE, EXIT_FRAME, EXIT_SERVE = 0, 1, 2, 3, 4, 5
EXIT_MISSING = 6


# --------------------------------------------------------------------------- formatting
def _num(x: float, digits: int = 6) -> str:
    """A number rounded for reading: 6 significant digits, no ``-0``, no ``1e-16`` noise."""
    if abs(x) < 5e-13:
        x = 0.0
    text = f"{x:.{digits}g}"
    return "0" if text in ("-0", "0") else text


def _vec(values: Sequence[float]) -> str:
    return "(" + ", ".join(_num(v) for v in values) + ")"


def _pose_lines(tf: ft.Transform, unit: str) -> list[str]:
    axis, angle = tf.as_axis_angle(degrees=True)
    roll, pitch, yaw = tf.as_rpy(degrees=True)
    w, x, y, z = tf.rotation
    m = tf.as_matrix()
    width = max(len(_num(v)) for v in m.ravel())
    rows = ["[" + "  ".join(_num(v).rjust(width) for v in row) + "]" for row in m]
    labels = ["translation", "rotation", "axis-angle", "roll/pitch/yaw", "matrix"]
    pad = max(map(len, labels)) + 2
    return [
        f"{'translation':<{pad}}{_vec(tf.translation)} {unit}",
        f"{'rotation':<{pad}}w={_num(w)} x={_num(x)} y={_num(y)} z={_num(z)}  (quaternion w, x, y, z)",
        f"{'axis-angle':<{pad}}{_num(float(angle))} deg about {_vec(axis)}",
        f"{'roll/pitch/yaw':<{pad}}{_num(roll)}, {_num(pitch)}, {_num(yaw)} deg  (fixed axes x, y, z)",
        f"{'matrix':<{pad}}" + rows[0],
        *(" " * pad + row for row in rows[1:]),
    ]


def _json_lines(report: dict[str, Any]) -> str:
    """JSON with one key a line and the matrix one row a line: full precision, easy to read."""
    lines = []
    for key, value in report.items():
        if key == "matrix":
            rows = ",\n    ".join(json.dumps(row) for row in value)
            text = f"[\n    {rows}\n  ]"
        else:
            text = json.dumps(value)
        lines.append(f"  {json.dumps(key)}: {text}")
    return "{\n" + ",\n".join(lines) + "\n}"


def _short_poses(tfs: ft.Transform) -> list[str]:
    """``t=(x, y, z)`` and, when it turns, ``A deg about (ax, ay, az)`` for each of a stack."""
    axes, angles = tfs.as_axis_angle(degrees=True)
    return [f"t={_vec(t)}" + ("" if angle < 5e-10 else f"  {_num(angle)} deg about {_vec(axis)}")
            for t, axis, angle in zip(tfs.translation.tolist(), axes.tolist(), angles.tolist())]


# --------------------------------------------------------------------------- commands
def _cmd_where(args: argparse.Namespace) -> int:
    if (args.scene is None) == (args.url is None):
        raise _UsageError("where: give --scene FILE, or --url URL to ask a running service")
    if args.url is not None:
        _live.where(args, _pose_lines, _json_lines, _num)
        return EXIT_OK
    tree = ft.load_scene(args.scene)
    if args.format == "json":
        print(_json_lines(ft.pose_report(tree, args.frame, relative_to=args.ref, at=args.at)))
        return EXIT_OK
    tf = tree.pose(args.frame, relative_to=args.ref, at=args.at)
    path = tree.path(args.frame, relative_to=args.ref)
    stamp = args.at if args.at is not None else tree.latest_time(args.frame, relative_to=args.ref)
    when = "" if stamp is None else f" at t={_num(stamp, 15)} s"
    print(f"{args.frame} in {args.ref}{when}    (path: {' -> '.join(path)})")
    for line in _pose_lines(tf, tree.length_unit):
        print(line)
    return EXIT_OK


def _cmd_check(args: argparse.Namespace) -> int:
    failed = 0
    for path in args.files:
        try:
            tree = ft.load_scene(path)
        except ft.SceneError as exc:
            failed += 1
            for problem in exc.problems:
                print(problem, file=sys.stderr)
        else:
            print(f"{path}: ok, {len(tree)} frames, {len(tree.roots())} root(s)")
    return EXIT_PROBLEMS if failed else EXIT_OK


_MAX_INDENT = 24  # deeper frames keep this indentation and show their depth as a number


def _tree_line(name: str, depth: int) -> str:
    """``name`` indented by its depth; past ``_MAX_INDENT`` levels, ``[depth] name``."""
    if depth <= _MAX_INDENT:
        return "  " * depth + name
    return "  " * _MAX_INDENT + f"[{depth}] {name}"


def _cmd_tree(args: argparse.Namespace) -> int:
    tree = ft.load_scene(args.file)
    if args.ref is not None:
        tree.pose(args.ref, relative_to=args.ref)  # unknown frame: fail before printing
    # depth first, parents before children, children in order; a list as the stack, so a
    # chain of any depth costs time and memory linear in the number of frames
    order: list[tuple[str, int, str]] = []  # (frame, depth, its root)
    stack = [(root, 0, root) for root in reversed(tree.roots())]
    while stack:
        name, depth, root = stack.pop()
        order.append((name, depth, root))
        stack.extend((child, depth + 1, root) for child in reversed(tree.children(name)))
    if not order:
        return EXIT_OK
    names = [name for name, _, _ in order]
    edges = _short_poses(ft.Transform.concatenate([tree.transform(name) for name in names]))
    in_ref: dict[str, str] = {}
    if args.ref is not None:
        ref_root = next(root for name, _, root in order if name == args.ref)
        same = [name for name, _, root in order if root == ref_root]
        try:
            in_ref = dict(zip(same, _short_poses(tree.poses(same, relative_to=args.ref))))
        except ft.ExtrapolationError:  # a moving frame without samples: no time they all share
            in_ref = dict.fromkeys(same, "no common time")
    write = sys.stdout.write
    for (name, depth, root), edge in zip(order, edges):
        moving = _motion_mark(tree, name) or _joint_mark(tree, name)
        shown = name != root and not (tree.is_dynamic(name) and tree.time_range(name) is None)  # no samples
        line = _tree_line(name, depth) + moving + ("  " + edge + (" (last)" if tree.is_dynamic(name) else "")
                                                   if shown else "")
        if args.ref is not None and name != args.ref:
            line += f"  | in {args.ref}: " + in_ref[name] if name in in_ref else f"  | no path to {args.ref}"
        write(line + "\n")
    return EXIT_OK


def _motion_mark(tree: ft.FrameTree, name: str) -> str:
    """``  [moving, linear, 2 keyframes, t 0 to 2]`` for a moving frame, ``""`` for a static one."""
    if not tree.is_dynamic(name):
        return ""
    count, span = len(tree.samples(name)[0]), tree.time_range(name)
    mark = f"  [moving, {tree.interpolation(name)}, {count} keyframe{'s' if count != 1 else ''}"
    return mark + ("]" if span is None else f", t {_num(span[0], 15)} to {_num(span[1], 15)}]")


def _joint_mark(tree: ft.FrameTree, name: str) -> str:
    """``  [revolute 'j1' at 0.3 rad, -2.9 to 2.9]`` for a joint frame, ``""`` for others."""
    joint = tree.joint(name)
    if joint is None:
        return ""
    label = "" if joint.name == name else f" {joint.name!r}"
    if joint.type == "fixed":
        return f"  [fixed joint{label}]"
    unit = "rad" if joint.type != "prismatic" else tree.length_unit
    mark = f"  [{joint.type}{label} at {_num(joint.position, 6)} {unit}"
    if joint.limits is not None:
        mark += f", {_num(joint.limits[0], 6)} to {_num(joint.limits[1], 6)}"
    return mark + (f", mimics {joint.mimic.joint!r}]" if joint.mimic is not None else "]")


def _cmd_sample(args: argparse.Namespace) -> int:
    if not args.step > 0 or args.end < args.start:
        print(f"frametree: expected --step > 0 and --to >= --from, got --from {args.start:g} --to {args.end:g} "
              f"--step {args.step:g}", file=sys.stderr)
        return EXIT_USAGE
    tree = ft.load_scene(args.file)
    count = int((args.end - args.start) / args.step * (1 + 1e-12)) + 1
    times = args.start + args.step * np.arange(count)
    poses = tree.pose(args.frame, relative_to=args.ref, at=times)
    if args.format == "json":
        rows = []
        for t, tf in zip(times, poses):  # one sample a line
            report = {"stamp": float(t), **ft.transform_report(tf)}
            del report["matrix"]
            rows.append("    " + json.dumps(report))
        print("{\n" + f'  "frame": {json.dumps(args.frame)},\n  "relative_to": {json.dumps(args.ref)},\n'
              + '  "samples": [\n' + ",\n".join(rows) + "\n  ]\n}")
    elif args.format == "csv":
        print("t,x,y,z,qw,qx,qy,qz")
        for t, xyz, wxyz in zip(times, poses.translation, poses.rotation):
            print(",".join(repr(float(v)) for v in (t, *xyz, *wxyz)))
    else:
        print(f"{args.frame} in {args.ref}, t from {_num(args.start, 15)} to {_num(times[-1], 15)} s "
              f"every {_num(args.step, 15)} s ({tree.length_unit})")
        width = max(len(_num(t, 15)) for t in times)
        for t, text in zip(times, _short_poses(poses)):
            print(f"t={_num(t, 15):<{width}}  {text}")
    return EXIT_OK


def _dot_string(text: str) -> str:
    """``text`` as a DOT quoted string, kept as UTF-8 (Graphviz draws ``\\u00f6`` literally).

    Inside DOT's quotes only ``\\"`` is an escape; a backslash is doubled so that a name
    ending in one cannot swallow the closing quote, and so that it shows as one backslash in
    the label (Graphviz reads labels as escape strings).
    """
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


_MERMAID_ENTITIES = {"#": "#35;", '"': "#quot;", "<": "#lt;", ">": "#gt;", "&": "#amp;", "`": "#96;"}


def _mermaid_label(text: str) -> str:
    """``text`` inside a Mermaid ``["..."]`` label: entity codes for what Mermaid would read."""
    return "".join(_MERMAID_ENTITIES.get(c, c) for c in text)


def _write_utf8(text: str) -> None:
    """Write ``text`` to stdout as UTF-8, whatever the locale says."""
    sys.stdout.flush()
    out = getattr(sys.stdout, "buffer", None)
    if out is None:
        sys.stdout.write(text)
    else:
        out.write(text.encode("utf-8", "surrogateescape"))
        out.flush()


def _cmd_graph(args: argparse.Namespace) -> int:
    tree = ft.load_scene(args.file)
    names = list(tree)
    edges = [(tree.parent(name), name) for name in names if tree.parent(name) is not None]
    if args.format == "dot":
        lines = ["digraph frames {", "  rankdir=TB;"]
        lines += [f"  {_dot_string(name)};" for name in names]
        lines += [f"  {_dot_string(parent)} -> {_dot_string(name)};" for parent, name in edges]
        lines.append("}")
    else:
        ids = {name: f"f{i}" for i, name in enumerate(names)}
        lines = ["graph TD"]
        lines += [f'  {ids[name]}["{_mermaid_label(name)}"]' for name in names]
        lines += [f"  {ids[parent]} --> {ids[name]}" for parent, name in edges]
    _write_utf8("\n".join(lines) + "\n")
    return EXIT_OK


def _cmd_schema(args: argparse.Namespace) -> int:
    print(json.dumps(ft.scene_json_schema(), indent=2))
    return EXIT_OK


class _UsageError(Exception):
    """A command line that cannot mean anything: exit code 2, like argparse's own errors."""


_POSE_FLAGS = ("rotation", "matrix", "dual_quaternion")
_YAML_FLAGS = (*_POSE_FLAGS, "metadata")
_LINE_BREAKS = frozenset("\n\r\x85\u2028\u2029")  # every character YAML parsers end a line at


def _flow_value(flag: str, text: str) -> str:
    """``text`` if it is one YAML flow collection on one line, as the flag's help shows.

    The flags' values are pasted into a frame body, one ``key: value`` line each; a value
    on one line that opens with ``{`` or ``[`` can only ever be that key's value (another
    key needs a new line), so nothing a user types reaches another key.
    """
    name = "--" + flag.replace("_", "-")
    stripped = text.strip()
    if any(c in _LINE_BREAKS for c in text) or not stripped[:1] in ("{", "["):
        raise _UsageError(f"{name}: expected one line of YAML flow, a mapping '{{...}}' or a list '[...]', "
                          f"got {text!r}")
    return stripped


def _short_poses_of(tf: ft.Transform) -> str:
    """``_short_poses`` of one transform."""
    return _short_poses(ft.Transform.concatenate([tf]))[0]


#: How often ``set`` and ``rm`` read, edit and save again when the file changed meanwhile.
_EDIT_TRIES = 5


def _retried(command: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """``command`` (it opens ``args.file``, edits, saves) under the file's lock, run again on the
    new text when a program that ignores the lock saved the file between the read and the save."""
    @functools.wraps(command)
    def run(args: argparse.Namespace) -> int:
        for _ in range(_EDIT_TRIES):
            try:
                with ft.SceneFile.lock(args.file):
                    return command(args)
            except ft.SceneChangedError:
                continue
        raise ft.SceneError(ft.Problem(f"the file kept changing on disk while saving ({_EDIT_TRIES} tries); "
                                       "nothing was written, run the command again", file=args.file))
    return run


@_retried
def _cmd_set(args: argparse.Namespace) -> int:
    changes = [key for key in ("parent", "translation", *_YAML_FLAGS) if getattr(args, key) is not None]
    if args.joint_position is not None:
        if changes or args.at is not None or args.static or args.moving:
            raise _UsageError(f"set {args.frame!r}: --joint-position moves a joint and goes alone; set the "
                              "pose (the joint's origin) in another call")
        return _set_joint_position(args)
    if args.static and args.at is not None:
        raise _UsageError(f"set {args.frame!r}: --static gives a frame one pose, at every time: drop --at")
    if args.moving and args.at is None:
        raise _UsageError(f"set {args.frame!r}: --moving needs the keyframe's time: give --at T")
    if args.interpolation is not None and args.at is None:
        raise _UsageError(f"set {args.frame!r}: --interpolation says how a frame that starts moving at --at T "
                          "moves: give --at T")
    if not changes and not args.static:
        raise _UsageError(f"set {args.frame!r}: nothing to change; give --parent, --translation, --rotation, "
                          "--matrix, --dual-quaternion, --metadata or --joint-position")
    body: dict[str, str] = {key: _flow_value(key, getattr(args, key))
                            for key in _YAML_FLAGS if getattr(args, key) is not None}
    created = not os.path.lexists(args.file)
    scene = ft.SceneFile.new(args.file, angle_unit=args.units or "deg") if created else ft.SceneFile.open(args.file)
    tree = scene.tree
    exists = args.frame in tree
    if not exists and args.parent is None:
        raise ft.FrameTreeError(f"frame {args.frame!r} is new: say where it hangs with --parent P "
                                "(or --parent '' for a root, which has no pose)")
    # The body is a scene-file frame entry in YAML, so --rotation and friends take
    # exactly what a scene file takes and the scene layer validates it.
    if args.parent is not None:
        body["parent"] = json.dumps(args.parent) if args.parent else "null"
    elif exists:
        body["parent"] = json.dumps(tree.parent(args.frame))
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
    parent, tf_parent_frame, metadata = ft.parse_frame(
        "\n".join(f"{key}: {value}" for key, value in body.items()), angle_unit=args.units or scene.angle_unit)
    if pose_keys or args.at is not None or args.static:
        line = _keyframes.set_pose(scene, args, parent, tf_parent_frame, metadata)
        if line is not None:
            print(f"{'created ' if created else ''}{args.file}: {line}")
            return EXIT_OK
    note = ""
    if not exists:
        tree.add_frame(args.frame, parent, tf_parent_frame, metadata=metadata)
    else:
        old_parent, old_edge = tree.parent(args.frame), tree.transform(args.frame)
        old_metadata = tree.metadata(args.frame)
        if parent is None and old_parent is not None and not old_edge.approx_equal(ft.Transform.identity(), atol=0):
            note = (f"; it is now a root, so its pose in {old_parent!r} ({_short_poses_of(old_edge)}) "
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
            print(f"{args.file}: {args.frame!r} unchanged (it already has these values); nothing written")
            return EXIT_OK
    scene.save()
    if created:
        print(f"created {args.file}: added {args.frame!r}")
    else:
        print(f"{args.file}: {'updated' if exists else 'added'} {args.frame!r}{note}")
    return EXIT_OK


def _set_joint_position(args: argparse.Namespace) -> int:
    """``set FILE FRAME --joint-position VALUE``: in the file's angle unit (or --units), length for prismatic."""
    scene = ft.SceneFile.open(args.file)
    tree = scene.tree
    joint = tree.joint(args.frame) if args.frame in tree else None
    if joint is None:
        tree.pose(args.frame, relative_to=args.frame)  # unknown frame: its own error
        raise ft.FrameTreeError(f"frame {args.frame!r} has no joint: expected a frame with a joint: in the file")
    unit = args.units or scene.angle_unit
    turns = joint.type in ("revolute", "continuous")
    value = math.radians(args.joint_position) if turns and unit == "deg" else args.joint_position
    if value == joint.position:
        print(f"{args.file}: joint {joint.name!r} unchanged (it is at {args.joint_position:g} already); nothing written")
        return EXIT_OK
    tree.set_joint_positions({joint.name: value}, clamp=args.clamp)
    if args.clamp and tree.joint(args.frame).position != value:
        value = tree.joint(args.frame).position
        args.joint_position = math.degrees(value) if turns and unit == "deg" else value
    scene.save()
    shown = f"{args.joint_position:g} {unit if turns else tree.length_unit}"
    print(f"{args.file}: joint {joint.name!r} of {args.frame!r} set to {shown}")
    return EXIT_OK


def _names_list(names: Sequence[str], most: int = 5) -> str:
    shown = ", ".join(map(repr, names[:most]))
    return shown + (f" and {len(names) - most} more" if len(names) > most else "")


@_retried
def _cmd_rm(args: argparse.Namespace) -> int:
    scene = ft.SceneFile.open(args.file)
    tree = scene.tree
    if args.at is not None:
        if args.children != "refuse":
            raise _UsageError(f"rm {args.frame!r}: --at drops one keyframe and keeps the frame: drop --children")
        tree.pose(args.frame, relative_to=args.frame)  # an unknown frame: its own error
        print(f"{args.file}: {_keyframes.remove_keyframe(scene, args.frame, args.at)}")
        return EXIT_OK
    before = len(tree)
    dropped: list[str] = []
    if args.children == "reparent" and args.frame in tree and tree.parent(args.frame) is None:
        # its children become roots, and a root has no pose: their edges go
        identity = ft.Transform.identity()
        dropped = [c for c in tree.children(args.frame) if not tree.transform(c).approx_equal(identity, atol=0)]
    tree.remove_frame(args.frame, children=args.children)
    scene.save()
    others = before - len(tree) - 1
    note = ""
    if dropped:
        note = (f"; {_names_list(dropped)} became root(s), so their poses in {args.frame!r} were dropped: "
                "a root has no pose")
    print(f"{args.file}: removed {args.frame!r}" + (f" and {others} frame(s) below it" if others else "") + note)
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace) -> int:
    tree = ft.load_scene(args.file)
    fig = ft.plot_frames(tree, relative_to=args.ref, frames=args.frames, at=args.at)
    out = args.output or os.path.splitext(os.path.basename(args.file))[0] + ".png"
    kind = os.path.splitext(out)[1].lower().lstrip(".")
    # No date, version or random ids in the file, so the same scene gives the same bytes.
    from matplotlib import rc_context  # (loaded already by plot_frames)

    with rc_context({"svg.hashsalt": "frametree"}):
        fig.savefig(out, dpi=args.dpi, metadata={"png": {"Software": None}, "svg": {"Date": None},
                                                  "pdf": {"CreationDate": None}}[kind])
    print(f"{out}: {fig.axes[0].get_title()}")
    return EXIT_OK


def _picture(text: str) -> str:
    if os.path.splitext(text)[1].lower() not in (".png", ".svg", ".pdf"):
        raise argparse.ArgumentTypeError(f"expected a file name ending in .png, .svg or .pdf, got {text!r}")
    return text


# --------------------------------------------------------------------------- parser
_AT_HELP = "the time in seconds, for moving frames (default: the latest time all have data for)"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="frametree",
        description="Where is a frame relative to another? Query, check and edit frametree scene files.",
    )
    parser.add_argument("--version", action="version", version=f"frametree {ft.__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("where", help="pose of FRAME relative to another frame")
    p.add_argument("frame", metavar="FRAME")
    p.add_argument("--in", dest="ref", required=True, metavar="REF", help="the frame to express it in")
    p.add_argument("--scene", metavar="FILE", help="scene file (YAML)")
    p.add_argument("--url", metavar="URL", help="ask a running service instead of reading a file")
    p.add_argument("--wait", type=float, metavar="S", help="with --url, wait up to S seconds for the data")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.add_argument("--at", type=float, metavar="T", help=_AT_HELP)
    p.set_defaults(run=_cmd_where)

    p = sub.add_parser("check", help="validate scene files; print every problem")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.set_defaults(run=_cmd_check)

    p = sub.add_parser("tree", help="print the hierarchy with each frame's pose in its parent")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--in", dest="ref", metavar="REF", help="also show each pose in REF")
    p.set_defaults(run=_cmd_tree)

    p = sub.add_parser("sample", help="poses of FRAME relative to another frame over a span of time")
    p.add_argument("file", metavar="FILE")
    p.add_argument("frame", metavar="FRAME")
    p.add_argument("--in", dest="ref", required=True, metavar="REF", help="the frame to express it in")
    p.add_argument("--from", dest="start", type=float, required=True, metavar="T0", help="first time, seconds")
    p.add_argument("--to", dest="end", type=float, required=True, metavar="T1", help="last time, seconds")
    p.add_argument("--step", type=float, required=True, metavar="DT", help="seconds between samples")
    p.add_argument("--format", choices=("text", "csv", "json"), default="text")
    p.set_defaults(run=_cmd_sample)

    p = sub.add_parser("graph", help="the frame graph for Graphviz (dot) or Markdown (mermaid)")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--format", choices=("dot", "mermaid"), default="dot")
    p.set_defaults(run=_cmd_graph)

    p = sub.add_parser("schema", help="the JSON Schema of scene files (for yaml-language-server)")
    p.set_defaults(run=_cmd_schema)

    p = sub.add_parser("set", help="add or change a frame in a scene file, keeping everything else")
    p.add_argument("file", metavar="FILE")
    p.add_argument("frame", metavar="FRAME")
    p.add_argument("--parent", metavar="P", help="parent frame ('' for a root)")
    p.add_argument("--translation", nargs=3, type=float, metavar=("X", "Y", "Z"))
    p.add_argument("--rotation", metavar="YAML",
                   help="a rotation as in scene files, e.g. '{axis: [0, 1, 0], angle: 30}' or '{rpy: [0, 0, 90]}'")
    p.add_argument("--matrix", metavar="YAML", help="a 4x4 matrix as rows, e.g. '[[1,0,0,0],...]'")
    p.add_argument("--dual-quaternion", dest="dual_quaternion", metavar="YAML",
                   help="'{real: [w, x, y, z], dual: [w, x, y, z]}'")
    p.add_argument("--metadata", metavar="YAML", help="free-form metadata, e.g. '{mesh: arm.obj}'")
    p.add_argument("--joint-position", dest="joint_position", type=float, metavar="VALUE",
                   help="move FRAME's joint: an angle (--units, default the file's) or a length for prismatic")
    p.add_argument("--units", choices=("deg", "rad"),
                   help="angle unit of --rotation and --joint-position (default: the file's)")
    p.add_argument("--clamp", action="store_true", help="with --joint-position, stop at the joint's limits")
    p.add_argument("--replace", action="store_true",
                   help="with --translation alone, reset the rotation instead of keeping it")
    p.add_argument("--keep-transform", action="store_true",
                   help="with --parent alone, keep the edge's numbers instead of the frame's pose")
    p.add_argument("--at", type=float, metavar="T",
                   help="set the keyframe at T seconds of a moving frame (added, or replaced if one is at T)")
    p.add_argument("--moving", action="store_true",
                   help="with --at on a static frame, make it move: this keyframe becomes its first")
    p.add_argument("--interpolation", choices=("linear", "sclerp", "step"),
                   help="with --at, how a frame that starts moving here is interpolated (default linear; "
                        "a moving frame keeps its own)")
    p.add_argument("--static", action="store_true",
                   help="make a moving frame static: the pose given (or its last keyframe) replaces its keyframes")
    p.set_defaults(run=_cmd_set)

    p = sub.add_parser("rm", help="remove a frame from a scene file")
    p.add_argument("file", metavar="FILE")
    p.add_argument("frame", metavar="FRAME")
    p.add_argument("--children", choices=("refuse", "delete", "reparent"), default="refuse",
                   help="what to do with its children (default: refuse)")
    p.add_argument("--at", type=float, metavar="T", help="drop only the moving frame's keyframe at T seconds")
    p.set_defaults(run=_cmd_rm)

    p = sub.add_parser("plot", help="draw the frames as axis triads in 3-D (PNG, SVG or PDF)")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--in", dest="ref", metavar="REF", help="the frame whose axes are the plot's (default: the root of the first --frames, or the first root)")
    p.add_argument("-o", "--output", type=_picture, metavar="PICTURE",
                   help="where to write it, .png, .svg or .pdf (default: FILE's name with .png, here)")
    p.add_argument("--frames", nargs="+", metavar="FRAME", help="draw only these frames")
    p.add_argument("--dpi", type=float, default=130, help="resolution of a PNG (default: 130)")
    p.add_argument("--at", type=float, metavar="T", help=_AT_HELP)
    p.set_defaults(run=_cmd_plot)

    _add_serve_command(sub)
    _add_format_commands(sub)  # import, export
    _live.add_commands(sub)  # echo, monitor
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; every error becomes one line on stderr and an exit code, here only."""
    args = _parser().parse_args(argv)
    try:
        return args.run(args)
    except _UsageError as exc:
        print(f"frametree: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except ServeError as exc:
        if str(exc):  # (uvicorn has said why itself)
            print(f"frametree: {exc}", file=sys.stderr)
        return EXIT_SERVE
    except ft.SceneError as exc:
        for problem in exc.problems:
            print(f"frametree: {problem}", file=sys.stderr)
        return EXIT_SCENE
    except ft.FrameTreeError as exc:
        print(f"frametree: {exc}", file=sys.stderr)
        return EXIT_FRAME
    except BrokenPipeError:
        return EXIT_OK
    except ModuleNotFoundError as exc:  # an extra that is not installed: the message says which
        print(f"frametree: {exc}", file=sys.stderr)
        return EXIT_MISSING
    except OSError as exc:  # a save that could not be written: the old file is still there
        print(f"frametree: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_SCENE
    except RecursionError:
        print("frametree: input nested too deeply", file=sys.stderr)
        return EXIT_SCENE
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
