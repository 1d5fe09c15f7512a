"""``frametree import`` and ``frametree export``: scene files from and to foreign formats (URDF among them).

``_cli.py`` registers these with one call and maps their errors to exit codes, as for
every command: a foreign file that does not read is a ``FormatError`` (a ``SceneError``,
exit 3); a flag that does not fit the file, or an output that exists without
``--force``, a usage error (exit 2).
"""

from __future__ import annotations

import argparse
import os
import sys

import frametree as ft
from frametree._cli_args import UsageError, add_package_path, add_scene, package_dirs
from frametree._file_kinds import SUFFIXES, kind_of

__all__ = ["add_commands"]

_IMPORTERS = {
    "gltf": lambda args: ft.load_gltf(args.file, root=args.root, animation=_animation(args.animation),
                                      length_unit=args.length_unit, allow_outside=args.allow_outside,
                                      prefix=args.prefix),
    "tf-json": lambda args: ft.load_tf_json(args.file, latest_only=args.latest, prefix=args.prefix),
    "tf-frames": lambda args: ft.load_tf_frames(args.file, prefix=args.prefix),
    "bag": lambda args: ft.load_rosbag(args.file, latest_only=args.latest, prefix=args.prefix),
    "mcap": lambda args: ft.load_mcap(args.file, latest_only=args.latest, prefix=args.prefix),
    "rrd": lambda args: ft.load_rrd(args.file, timeline=args.timeline, latest_only=args.latest, prefix=args.prefix),
    "urdf": lambda args: ft.load_urdf(args.file, visuals=args.visuals, prefix=args.prefix,
                                      package_dirs=package_dirs(args.package_path)),
}
_EXPORTERS = ("gltf", "tf-json", "urdf", "mcap", "rrd")
_BINARY = ("mcap", "rrd")  # written to a file only


def _animation(value: str | None) -> int | str | None:
    """``--animation``: an index, ``none``, or a name (default: the first animation)."""
    if value is None:
        return 0
    if value == "none":
        return None
    return int(value) if value.isdigit() else value


def _guess(path: str, given: str | None, allowed: set[str]) -> str:
    if given is not None:
        return given
    kind = kind_of(path)
    if kind not in allowed:
        names = sorted(s for s, k in SUFFIXES.items() if k in allowed)
        raise UsageError(f"{path}: cannot tell the format from the name: expected {', '.join(names)}"
                         + (" or a bag folder" if "bag" in allowed else "") + "; say which with --format")
    return kind


def _stamp(args: argparse.Namespace) -> int:
    """``--stamp`` for tf-json: 0 when not given."""
    return 0 if args.stamp is None else int(args.stamp)


def _refuse_overwrite(path: str, force: bool) -> None:
    if os.path.lexists(path) and not force:
        raise UsageError(f"{path} exists: pass --force to replace it")


def _cmd_import(args: argparse.Namespace) -> int:
    kind = _guess(args.file, args.format, set(_IMPORTERS))
    if args.root is not None and kind != "gltf":
        raise UsageError(f"--root names the root frame of a glTF import, got a {kind} file")
    if args.animation is not None and kind != "gltf":
        raise UsageError(f"--animation chooses a glTF file's animation, got a {kind} file")
    if args.length_unit is not None and kind != "gltf":
        raise UsageError(f"--length-unit converts a glTF file's metres, got a {kind} file")
    if args.allow_outside and kind != "gltf":
        raise UsageError(f"--allow-outside lets a glTF file's buffers leave its folder, got a {kind} file")
    if args.visuals and kind != "urdf":
        raise UsageError(f"--visuals adds a URDF's visual and collision origins, got a {kind} file")
    if args.timeline is not None and kind != "rrd":
        raise UsageError(f"--timeline chooses a rerun recording's timeline, got a {kind} file")
    if args.package_path and kind != "urdf":
        raise UsageError(f"--package-path is where a URDF's package:// meshes are, got a {kind} file")
    if args.latest and kind not in ("tf-json", "bag", "mcap", "rrd"):
        raise UsageError(f"--latest keeps the last of a ROS file's stamped transforms, got a {kind} file")
    if args.output is not None:
        _refuse_overwrite(args.output, args.force)
    tree = _IMPORTERS[kind](args)
    unit = "rad" if kind == "urdf" else "deg"  # a URDF's limits and positions, as it writes them
    if args.output is None:
        sys.stdout.write(ft.dumps_scene(tree, angle_unit=unit))
        return 0
    # save_scene keeps the text of frames that did not change in a file --force replaces
    ft.save_scene(tree, args.output, angle_unit=unit)
    print(f"{args.output}: {len(tree)} frames from {args.file}")
    return 0


def _folder(scene: str) -> str:
    """The folder of the scene file ``scene``: where its mesh files are found."""
    return os.path.dirname(os.path.abspath(scene))


def _cmd_export(args: argparse.Namespace) -> int:
    kind = _guess(args.output, args.format, set(_EXPORTERS)) if args.output or args.format else None
    if kind is None:
        raise UsageError("say the format with --format gltf|tf-json|urdf|mcap|rrd (or give -o FILE.gltf, .glb, "
                         ".json, .urdf, .mcap, .rrd)")
    if args.rate is not None and kind != "rrd":
        raise UsageError(f"--rate sets a rerun recording's rows a second, got a {kind} output")
    if args.output is None and kind in _BINARY:
        raise UsageError(f"--format {kind} writes a binary file: give it with -o FILE.{kind}")
    if args.output is not None and kind == "tf-json" and args.output.lower().endswith((".gltf", ".glb")):
        raise UsageError(f"--format tf-json writes JSON messages, got an output named {args.output}")
    tree = ft.load_scene(args.scene)
    if args.output is None:
        text = {"gltf": lambda: ft.dumps_gltf(tree), "urdf": lambda: ft.dumps_urdf(tree),
                "tf-json": lambda: ft.dumps_tf_json(tree, stamp_ns=_stamp(args), ros=args.ros)}[kind]()
        sys.stdout.write(text)
        return 0
    _refuse_overwrite(args.output, args.force)
    edges = len(tree) - len(tree.roots())
    if kind == "gltf":
        ft.save_gltf(tree, args.output)
        written = f"{edges} nodes"
    elif kind == "urdf":
        ft.save_urdf(tree, args.output)
        written = f"{edges} joints"
    elif kind == "mcap":
        written = (f"{ft.save_mcap(tree, args.output, stamp_ns=args.stamp, mesh_base=_folder(args.scene))} "
                   f"transforms for {edges} edges")
    elif kind == "rrd":
        rate = None if args.rate == 0 else 30.0 if args.rate is None else args.rate
        written = (f"{ft.save_rrd(tree, args.output, rate=rate, mesh_base=_folder(args.scene))} transforms for "
                   f"{edges} edges")
    else:  # a moving frame's edge is one message per sample
        messages = ft.save_tf_json(tree, args.output, stamp_ns=_stamp(args), ros=args.ros)
        written = f"{messages} transforms for {edges} edges"
    print(f"{args.output}: {written} from {args.scene}")
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add ``import`` and ``export`` to the CLI's subcommands."""
    p = sub.add_parser("import", help="a scene file from URDF, glTF, ROS transforms (JSON, tf2 listing), a ROS bag, "
                                      "an MCAP file or a rerun recording")
    p.add_argument("file", metavar="FILE",
                   help=".urdf, .gltf, .glb, .json (TF messages), .bag, .db3, .mcap (Foxglove's or ROS 2's "
                        "transforms), .rrd (a rerun recording) or a bag folder")
    p.add_argument("-o", "--output", "--scene", metavar="SCENE", help="scene file to write (default: print it)")
    p.add_argument("--format", choices=sorted(_IMPORTERS),
                   help="the input's format (default: from its name; tf-frames is tf2's allFramesAsYAML)")
    p.add_argument("--root", metavar="NAME", help="glTF: the root frame's name (default: the scene's, else 'scene')")
    p.add_argument("--animation", metavar="NAME|INDEX|none",
                   help="glTF: the animation whose keyframes make moving frames (default: the first; none: "
                        "every node at its rest pose)")
    p.add_argument("--length-unit", metavar="UNIT",
                   help="glTF: the scene's length unit, its metres converted (m, cm, mm, ...; default: the unit "
                        "frametree recorded when it wrote the file, else m)")
    p.add_argument("--allow-outside", action="store_true",
                   help="glTF: read buffer files outside the file's folder (a uri with ../ or an absolute path)")
    p.add_argument("--visuals", action="store_true",
                   help="URDF: add each link's visual and collision origins as child frames")
    add_package_path(p, "URDF")
    p.add_argument("--latest", action="store_true",
                   help="bag, mcap, rrd, tf-json: only the last transform of each edge (default: a frame sent at "
                        "several stamps moves, its scene frame holding every sample as keyframes)")
    p.add_argument("--timeline", metavar="NAME",
                   help="rrd: the timeline whose transforms are read (default: the one they are on, else 'time')")
    p.add_argument("--prefix", metavar="P", default="",
                   help="put P before every frame and joint name (left/ gives left/base_link), to bring one "
                        "robot in twice")
    p.add_argument("--force", action="store_true", help="replace SCENE if it exists")
    p.set_defaults(run=_cmd_import)

    p = sub.add_parser("export", help="a scene file as URDF, glTF nodes, ROS TF messages (JSON), Foxglove "
                                      "transforms (MCAP) or a rerun recording")
    add_scene(p, legacy="export SCENE")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="file to write, .gltf/.glb/.json/.urdf/.mcap/.rrd (default: print it)")
    p.add_argument("--format", choices=_EXPORTERS, help="default: from the output's name")
    p.add_argument("--ros", type=int, choices=(1, 2), default=2,
                   help="tf-json: ROS 2 stamps (sec, nanosec; default) or ROS 1 (seq, secs, nsecs)")
    p.add_argument("--stamp", type=int, metavar="NS",
                   help="tf-json: the stamp, in nanoseconds (default 0); mcap: the static transforms' stamp "
                        "(default: the earliest moving sample's)")
    p.add_argument("--rate", type=float, metavar="HZ",
                   help="rrd: rows a second between a moving frame's samples, as rerun shows the latest row "
                        "(default 30; 0: the samples only)")
    p.add_argument("--force", action="store_true", help="replace FILE if it exists")
    p.set_defaults(run=_cmd_export)
