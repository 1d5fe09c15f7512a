"""The ``frametree`` commands that read a scene and print: ``where``, ``check``, ``tree``, ``sample``.

``_cli.py`` registers them with ``add_commands`` and maps their errors to exit codes.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

import frametree as ft
from frametree._cli_args import UsageError, add_at, add_in, add_joints, add_scene, add_units, joint_positions
from frametree import _cli_live as _live
from frametree._cli_text import json_lines, num, pose_lines, short_poses, vec

__all__ = ["add_commands"]


def _root_of(tree: ft.FrameTree, frame: str) -> str:
    """The root above ``frame`` (``--in``'s default)."""
    tree.pose(frame, relative_to=frame)  # an unknown frame: its own error
    while (parent := tree.parent(frame)) is not None:
        frame = parent
    return frame


def _with_joints(args: argparse.Namespace, scene: ft.SceneFile | None = None) -> ft.FrameTree:
    """The scene's tree (``scene``'s, if open), its joints moved by ``--joint`` (in memory only)."""
    if not args.joints and scene is None:
        return ft.load_scene(args.scene)
    scene = scene or ft.SceneFile.open(args.scene)
    tree = scene.tree
    tree.set_joint_positions(joint_positions(tree, args.joints, unit=args.units or scene.angle_unit,
                                             clamp=args.clamp))
    return tree


def _axes(args: argparse.Namespace, ref: str) -> str | None:
    """The frame whose axes ``--velocity`` writes in (``--expressed-in``, else ``ref``); ``None`` without
    ``--velocity``."""
    if args.expressed_in is not None and not args.velocity:
        raise UsageError(f"--expressed-in {args.expressed_in}: expected --velocity with it (it names the axes "
                         "the velocity is written in), got no --velocity")
    return (args.expressed_in or ref) if args.velocity else None


def _velocity_lines(twist: ft.Twist, frame: str, ref: str, axes: str, unit: str) -> list[str]:
    """``where --velocity``'s text: what the twist is of, then its two vectors."""
    return [f"velocity        of {frame}'s origin, measured in {ref}, in {axes}'s axes",
            f"  linear        {vec(twist.linear)} {unit}/s",
            f"  angular       {vec(twist.angular)} rad/s"]


def _cmd_where(args: argparse.Namespace) -> int:
    if args.url is not None:
        _live.where(args)
        return 0
    tree = _with_joints(args)
    ref = args.ref if args.ref is not None else _root_of(tree, args.frame)
    axes = _axes(args, ref)
    twist = None if axes is None else tree.velocity(args.frame, relative_to=ref, at=args.at, expressed_in=axes)
    if args.format == "json":
        report = ft.pose_report(tree, args.frame, relative_to=ref, at=args.at)
        if twist is not None:
            report["velocity"] = {"measured_in": ref, "expressed_in": axes, "linear": twist.linear.tolist(),
                                  "angular": twist.angular.tolist()}
        print(json_lines(report))
        return 0
    tf = tree.pose(args.frame, relative_to=ref, at=args.at)
    path = tree.path(args.frame, relative_to=ref)
    stamp = args.at if args.at is not None else tree.latest_time(args.frame, relative_to=ref)
    when = "" if stamp is None else f" at t={num(stamp, 15)} s"
    moved = "".join(f", {name}={value:g}" for name, value in args.joints)  # as typed
    print(f"{args.frame} in {ref}{when}    (path: {' -> '.join(path)}{moved})")
    for line in pose_lines(tf, tree.length_unit):
        print(line)
    if twist is not None and axes is not None:
        for line in _velocity_lines(twist, args.frame, ref, axes, tree.length_unit):
            print(line)
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    files = [*args.files, *([args.scene] if args.scene is not None else [])]
    failed = 0
    for path in files:
        try:
            scene = ft.SceneFile.open(path)
        except ft.SceneError as exc:  # findings: on stdout, one per line, as linters print them
            failed += 1
            for problem in exc.problems:
                print(problem)
        else:
            tree = scene.tree
            brought = sum(len(part.owners) for part in scene.parts)
            parts = f" ({brought} of them from {len(scene.included_files())} included file(s))" if brought else ""
            print(f"{path}: ok, {len(tree)} frames{parts}, {len(tree.roots())} root(s)")
    return 1 if failed else 0


_MAX_INDENT = 24  # deeper frames keep this indentation and show their depth as a number


def _tree_line(name: str, depth: int) -> str:
    """``name`` indented by its depth; past ``_MAX_INDENT`` levels, ``[depth] name``."""
    if depth <= _MAX_INDENT:
        return "  " * depth + name
    return "  " * _MAX_INDENT + f"[{depth}] {name}"


def _edges_at(tree: ft.FrameTree, names: list[str], at: float | None) -> list[str]:
    """Each frame's pose in its parent (at ``at``; a moving frame with no data there says so)."""
    edges = short_poses(ft.Transform.concatenate([tree.transform(name) for name in names]))
    if at is None:
        return [edge + (" (last)" if tree.is_dynamic(name) else "") for name, edge in zip(names, edges)]
    for k, name in enumerate(names):
        parent = tree.parent(name)
        if tree.is_dynamic(name) and parent is not None:
            edges[k] = _pose_or_gap(tree, name, parent, at)
    return edges


def _pose_or_gap(tree: ft.FrameTree, name: str, ref: str, at: float | None) -> str:
    try:
        return short_poses(ft.Transform.concatenate([tree.pose(name, relative_to=ref, at=at)]))[0]
    except ft.ExtrapolationError as exc:
        span = exc.data_range
        return "no data " + ("yet" if span is None else f"at t={num(at or 0, 15)} (data t {num(span[0], 15)} "
                                                         f"to {num(span[1], 15)})")


def _cmd_tree(args: argparse.Namespace) -> int:
    scene = ft.SceneFile.open(args.scene)  # its includes: where each subtree comes from
    tree = _with_joints(args, scene)
    includes = {part.frame: f"  [include {part.written}" + (f" as {part.prefix}" if part.prefix else "")
                + f": {len(part.owners)} frames]" for part in scene.parts}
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
        return 0
    names = [name for name, _, _ in order]
    edges = _edges_at(tree, names, args.at)
    in_ref: dict[str, str] = {}
    if args.ref is not None:
        ref_root = next(root for name, _, root in order if name == args.ref)
        same = [name for name, _, root in order if root == ref_root]
        try:
            in_ref = dict(zip(same, short_poses(tree.poses(same, relative_to=args.ref, at=args.at))))
        except ft.ExtrapolationError:  # no time they all share: each on its own
            in_ref = {name: _pose_or_gap(tree, name, args.ref, args.at) for name in same}
    write = sys.stdout.write
    for (name, depth, root), edge in zip(order, edges):
        moving = _motion_mark(tree, name) or _joint_mark(tree, name)
        shown = name != root and not (tree.is_dynamic(name) and tree.time_range(name) is None)  # no samples
        line = _tree_line(name, depth) + moving + ("  " + edge if shown else "") + includes.get(name, "")
        if args.ref is not None and name != args.ref:
            line += f"  | in {args.ref}: " + in_ref[name] if name in in_ref else f"  | no path to {args.ref}"
        write(line + "\n")
    return 0


def _motion_mark(tree: ft.FrameTree, name: str) -> str:
    """``  [moving, linear, 2 keyframes, t 0 to 2]`` for a moving frame, ``""`` for a static one."""
    if not tree.is_dynamic(name):
        return ""
    count, span = len(tree.samples(name)[0]), tree.time_range(name)
    mark = f"  [moving, {tree.interpolation(name)}, {count} keyframe{'s' if count != 1 else ''}"
    return mark + ("]" if span is None else f", t {num(span[0], 15)} to {num(span[1], 15)}]")


def _joint_mark(tree: ft.FrameTree, name: str) -> str:
    """``  [revolute 'j1' at 0.3 rad, -2.9 to 2.9]`` for a joint frame, ``""`` for others."""
    joint = tree.joint(name)
    if joint is None:
        return ""
    label = "" if joint.name == name else f" {joint.name!r}"
    if joint.type == "fixed":
        return f"  [fixed joint{label}]"
    unit = "rad" if joint.type != "prismatic" else tree.length_unit
    mark = f"  [{joint.type}{label} at {num(joint.position, 6)} {unit}"
    if joint.limits is not None:
        mark += f", {num(joint.limits[0], 6)} to {num(joint.limits[1], 6)}"
    return mark + (f", mimics {joint.mimic.joint!r}]" if joint.mimic is not None else "]")


def _path_data(tree: ft.FrameTree, frame: str, ref: str) -> tuple[tuple[float, float] | None, np.ndarray]:
    """The span every moving edge between ``frame`` and ``ref`` has data for, and their keyframes' times.

    The span is ``None`` on a static path; an ``ExtrapolationError`` when a moving edge
    has no data, or the edges' spans do not overlap.
    """
    path = tree.path(frame, relative_to=ref)
    on_path = set(path)
    moving = [name for name in path if tree.parent(name) in on_path and tree.is_dynamic(name)]
    if not moving:
        return None, np.empty(0)
    spans: list[tuple[str, tuple[float, float]]] = []
    for name in moving:
        span = tree.time_range(name)
        if span is None:
            raise ft.ExtrapolationError(ft.ExtrapolationError.NO_DATA, name, tree.parent(name), None, None)
        spans.append((name, span))
    first = max(span[0] for _, span in spans)
    last = min(span[1] for _, span in spans)
    if first > last:
        raise ft.FrameTreeError(f"{frame!r} in {ref!r}: the moving frames on the path have no time in common ("
                                + ", ".join(f"{name!r} t {num(s[0], 15)} to {num(s[1], 15)}" for name, s in spans)
                                + ")")
    stamps = np.unique(np.concatenate([tree.samples(name)[0] for name in moving]))
    return (first, last), stamps


def _sample_times(tree: ft.FrameTree, args: argparse.Namespace, ref: str) -> np.ndarray:
    """``--from``/``--to``/``--step`` as times, defaulting to the data's span and its keyframes."""
    if args.step is not None and not args.step > 0:
        raise UsageError(f"--step: expected a number of seconds > 0, got {args.step:g}")
    span, stamps = _path_data(tree, args.frame, ref)
    if span is None and (args.start is None or args.end is None or args.step is None):
        raise UsageError(f"{args.frame!r} in {ref!r} is static (no moving frame between them): give --from T0 "
                         "--to T1 --step DT for a table of times, or ask 'where'")
    start: float = args.start if args.start is not None else span[0]  # type: ignore[index]
    end: float = args.end if args.end is not None else span[1]  # type: ignore[index]
    if end < start:
        raise UsageError(f"expected --to >= --from, got --from {start:g} --to {end:g}")
    if span is not None and (start < span[0] or end > span[1]):
        flags = " and ".join(flag for flag, outside in (("--from", start < span[0]), ("--to", end > span[1]))
                             if outside)
        raise ft.FrameTreeError(f"{flags}: {args.frame!r} in {ref!r} has data from t={num(span[0], 15)} to "
                                f"t={num(span[1], 15)} s, got --from {num(start, 15)} --to {num(end, 15)}: give "
                                f"times within it, or leave {flags} out for the whole span")
    if args.step is None:
        return stamps[(stamps >= start) & (stamps <= end)]
    count = int((end - start) / args.step * (1 + 1e-12)) + 1
    return start + args.step * np.arange(count)


def _cmd_sample(args: argparse.Namespace) -> int:
    tree = _with_joints(args)
    ref = args.ref if args.ref is not None else _root_of(tree, args.frame)
    axes = _axes(args, ref)
    times = _sample_times(tree, args, ref)
    poses = tree.pose(args.frame, relative_to=ref, at=times)
    twist = None if axes is None else tree.velocity(args.frame, relative_to=ref, at=times, expressed_in=axes)
    if args.format == "json":
        rows = []
        for k, (t, tf) in enumerate(zip(times, poses)):  # one sample a line
            report = {"stamp": float(t), **ft.transform_report(tf)}
            del report["matrix"]
            if twist is not None:
                report["linear"], report["angular"] = twist.linear[k].tolist(), twist.angular[k].tolist()
            rows.append("    " + json.dumps(report))
        axes_line = "" if axes is None else f'  "expressed_in": {json.dumps(axes)},\n'
        print("{\n" + f'  "frame": {json.dumps(args.frame)},\n  "relative_to": {json.dumps(ref)},\n' + axes_line
              + '  "samples": [\n' + ",\n".join(rows) + "\n  ]\n}")
    elif args.format == "csv":
        print("t,x,y,z,qw,qx,qy,qz" + ("" if twist is None else ",vx,vy,vz,wx,wy,wz"))
        rates = np.zeros((len(times), 0)) if twist is None else np.hstack([twist.linear, twist.angular])
        for t, xyz, wxyz, rate in zip(times, poses.translation, poses.rotation, rates):
            print(",".join(repr(float(v)) for v in (t, *xyz, *wxyz, *rate)))
    else:
        every = f"every {num(args.step, 15)} s" if args.step is not None else f"at its {len(times)} keyframe time(s)"
        print(f"{args.frame} in {ref}, t from {num(times[0], 15)} to {num(times[-1], 15)} s {every} "
              f"({tree.length_unit})")
        width = max(len(num(t, 15)) for t in times)
        for k, (t, text) in enumerate(zip(times, short_poses(poses))):
            moving = "" if twist is None else f"  v={vec(twist.linear[k])} w={vec(twist.angular[k])} rad/s"
            print(f"t={num(t, 15):<{width}}  {text}{moving}")
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add ``where``, ``check``, ``tree`` and ``sample`` to the CLI's subcommands."""
    p = sub.add_parser("where", help="the pose of FRAME in another frame", description=(
        "The pose of FRAME expressed in REF: translation, quaternion, axis-angle, roll/pitch/yaw "
        "and the 4x4 matrix, with the path walked. --joint poses joints for this one query; "
        "the file is not changed."))
    p.add_argument("frame", metavar="FRAME")
    add_in(p)
    add_scene(p)
    p.add_argument("--format", choices=("text", "json"), default="text", help="what it prints (default: text)")
    add_at(p)
    add_joints(p, "for this query only")
    add_units(p, "of --joint angles")
    _live.add_url(p)
    _add_velocity(p)
    p.set_defaults(run=_cmd_where)

    p = sub.add_parser("check", help="validate scene files; print every problem found (on stdout)",
                       description="Validate scene files. Each problem is one line on stdout, "
                                   "FILE:LINE:COLUMN: what is wrong; exit 1 if any file has one.")
    p.add_argument("files", nargs="*", metavar="FILE", help="scene files (default: --scene's)")
    p.add_argument("--scene", "-s", metavar="FILE", help="a scene file to check, too")
    p.set_defaults(run=_cmd_check, needs_scene=False)

    p = sub.add_parser("tree", help="the hierarchy, each frame with its pose in its parent")
    add_scene(p, legacy="tree FILE")
    add_in(p, "also show each pose in REF", default="only each pose in its parent")
    add_at(p, "the time in seconds: moving frames' poses then (default: their last keyframes)")
    add_joints(p, "show the tree with these joint positions")
    add_units(p, "of --joint angles")
    p.set_defaults(run=_cmd_tree)

    p = sub.add_parser("sample", help="poses of FRAME in another frame over a span of time")
    p.add_argument("frame", metavar="FRAME")
    add_scene(p, frame=True, legacy="sample FILE FRAME")
    add_in(p)
    p.add_argument("--from", dest="start", type=float, metavar="T0",
                   help="first time, seconds (default: the first every moving frame on the path has data for)")
    p.add_argument("--to", dest="end", type=float, metavar="T1",
                   help="last time, seconds (default: the last every moving frame on the path has data for)")
    p.add_argument("--step", type=float, metavar="DT",
                   help="seconds between samples (default: at the keyframes' own times)")
    p.add_argument("--format", choices=("text", "csv", "json"), default="text", help="what it prints (default: text)")
    add_joints(p, "with these (static) joint positions")
    add_units(p, "of --joint angles")
    _add_velocity(p)
    p.set_defaults(run=_cmd_sample)


def _add_velocity(p: argparse.ArgumentParser) -> None:
    """``--velocity`` and ``--expressed-in E``."""
    p.add_argument("--velocity", action="store_true",
                   help="also FRAME's velocity measured in REF: its origin's linear velocity (length units/s) and "
                        "its angular velocity (rad/s), from the interpolation itself")
    p.add_argument("--expressed-in", dest="expressed_in", metavar="FRAME",
                   help="with --velocity: the frame whose axes the velocity is written in (default: REF)")
