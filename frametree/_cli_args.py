"""The grammar every ``frametree`` command shares, written once.

* ``--scene FILE`` names the scene file of every command that reads or writes one. Left
  out, it is ``$FRAMETREE_SCENE``, else ``frametree.yaml`` in the working folder. The
  old spellings with the file first (``tree FILE``, ``set FILE FRAME``) still work, with
  a one-line note on stderr (``settle``).
* ``--in REF``: the frame poses are expressed in (default: the frame's root).
* ``--at T``: the time, in seconds, for moving frames and joints; a span of time is
  ``START:END`` in the same seconds (``plot --trail``, ``time_span``).
* ``--units deg|rad``: the unit of every angle typed on the line (default: the file's).
* ``--joint NAME=VALUE`` (repeatable): a joint's position, by joint name or by the name
  of the frame it moves, in ``--units`` (a length, in the file's length unit, for a
  prismatic joint); ``--clamp`` stops a value at the joint's limits instead of refusing it.
* ``--format``: the format of what the command prints or writes; for ``import``, of the
  foreign file it reads (the scene side is always a scene file).
* ``--package-path DIR`` (repeatable, or folders joined by the path separator as
  ``ROS_PACKAGE_PATH`` joins them): where ``package://`` meshes are (``import``, ``serve``).
"""

from __future__ import annotations

import argparse
import difflib
import math
import os
import sys
from typing import NoReturn

import frametree as ft

__all__ = ["SCENE_ENV", "SCENE_HERE", "Parser", "UsageError", "add_at", "add_in", "add_joints", "add_package_path",
           "add_scene", "add_units", "default_scene", "given_token", "joint_positions", "package_dirs", "settle",
           "shown_position", "usage_note"]

#: The environment variable naming the scene file when ``--scene`` is left out.
SCENE_ENV = "FRAMETREE_SCENE"
#: The scene file found in the working folder when neither ``--scene`` nor ``$FRAMETREE_SCENE`` is given.
SCENE_HERE = "frametree.yaml"


class UsageError(Exception):
    """A command line that cannot be run as typed: exit code 2, like argparse's own errors."""


class Parser(argparse.ArgumentParser):
    """argparse's parser, its errors one line that names the flag and says where the help is."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message} (see '{self.prog} --help')\n")


def add_scene(p: argparse.ArgumentParser, *, frame: bool = False, legacy: str | None = None,
              verb: str = "reads") -> None:
    """``--scene FILE``, and the hidden positional of the old spelling ``legacy`` (e.g. ``"set FILE FRAME"``)."""
    p.add_argument("--scene", "-s", metavar="FILE",
                   help=f"the scene file it {verb} (default: ${SCENE_ENV}, else ./{SCENE_HERE})")
    if legacy is not None:
        p.add_argument("legacy", nargs="?", help=argparse.SUPPRESS)
        p.set_defaults(legacy_spelling=legacy, legacy_frame=frame)


def add_in(p: argparse.ArgumentParser, what: str = "the frame to express poses in",
           default: str = "the frame's root") -> None:
    """``--in REF``."""
    p.add_argument("--in", dest="ref", metavar="REF", help=f"{what} (default: {default})")


def add_at(p: argparse.ArgumentParser, what: str = "") -> None:
    """``--at T``."""
    p.add_argument("--at", type=float, metavar="T",
                   help=what or "the time in seconds, for moving frames (default: the latest time all have data for)")


def add_units(p: argparse.ArgumentParser, what: str = "of angles typed on the line") -> None:
    """``--units deg|rad``."""
    p.add_argument("--units", choices=("deg", "rad"), help=f"the unit {what} (default: the file's)")


def add_package_path(p: argparse.ArgumentParser, what: str) -> None:
    """``--package-path DIR`` (repeatable); ``what`` says what the folders are for."""
    p.add_argument("--package-path", metavar="DIR", action="append",
                   help=f"{what}: a folder to find package:// meshes in (DIR/pkg/..., or DIR itself named pkg); "
                        "give it again, or join folders with the path separator as ROS_PACKAGE_PATH does")


def package_dirs(values: list[str] | None) -> list[str]:
    """``--package-path``: each one a folder or several joined by the path separator (as ROS_PACKAGE_PATH)."""
    return [d for value in values or () for d in value.split(os.pathsep) if d]


def _joint_pair(text: str) -> tuple[str, float]:
    name, eq, value = text.rpartition("=")
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not eq or not name or not math.isfinite(number):
        raise argparse.ArgumentTypeError(f"expected NAME=NUMBER (e.g. --joint elbow=-45), got {text!r}")
    return name, number


def positive_seconds(text: str) -> float:
    """A flag's value: a finite number of seconds above 0."""
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def time_span(text: str) -> tuple[float, float]:
    """A flag's value: ``START:END``, two finite times in seconds (as ``--at`` takes one), START before END."""
    start, colon, end = text.partition(":")
    try:
        span = (float(start), float(end)) if colon else (math.nan, math.nan)
    except ValueError:
        span = (math.nan, math.nan)
    if not (all(math.isfinite(t) for t in span) and span[0] < span[1]):
        raise argparse.ArgumentTypeError(f"expected START:END, two times in seconds with START before END "
                                         f"(e.g. 0:2.5), got {text!r}")
    return span


def count(text: str) -> int:
    """A flag's value: a whole number of at least 1."""
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return int(text)


def add_joints(p: argparse.ArgumentParser, what: str) -> None:
    """``--joint NAME=VALUE`` (repeatable) and ``--clamp``."""
    p.add_argument("--joint", dest="joints", type=_joint_pair, action="append", default=[],
                   metavar="NAME=VALUE",
                   help=f"{what}: a joint (by its name, or the name of the frame it moves) at VALUE, an angle "
                        "in --units or a length for a prismatic joint (repeatable)")
    p.add_argument("--clamp", action="store_true",
                   help="stop a --joint value at the joint's limits instead of refusing it")


def given_token(args: argparse.Namespace) -> str | None:
    """``--token``, else ``$FRAMETREE_TOKEN`` (``None``: neither, or an empty variable)."""
    return args.token if args.token is not None else os.environ.get("FRAMETREE_TOKEN") or None


def usage_note(text: str) -> None:
    """One line on stderr that is not an error (an old spelling, say)."""
    print(f"frametree: note: {text}", file=sys.stderr)


def settle(args: argparse.Namespace) -> None:
    """Resolve the old file-first spellings and the default scene file, in place."""
    legacy = getattr(args, "legacy", None)
    spelling = getattr(args, "legacy_spelling", None)
    frame = getattr(args, "frame", None)
    if legacy is None and spelling is not None and args.legacy_frame and args.scene is None and frame \
            and getattr(args, "joints", None) and frame.endswith((".yaml", ".yml")) and os.path.isfile(frame):
        args.frame, legacy = None, frame  # set FILE --joint NAME=VALUE: the frame is not needed
    elif legacy is not None and args.legacy_frame:
        args.frame = legacy
        legacy = frame
    if legacy is not None:
        if args.scene is not None:
            raise UsageError(f"{args.command}: the scene file is given twice; name it once, with --scene FILE")
        args.scene = legacy
        command, frame = str(spelling).split()[0], " FRAME" if args.legacy_frame and args.frame else ""
        old = f"{command} FILE{frame}"
        usage_note(f"'{old}' is the old spelling; write '{command}{frame} --scene FILE'")
    if "scene" in args and args.scene is None and not (getattr(args, "files", None) or getattr(args, "file", None)
                                                       or getattr(args, "url", None)):  # (where --url: no file)
        args.scene = default_scene(create=getattr(args, "creates", False))


def default_scene(*, create: bool = False) -> str:
    """``$FRAMETREE_SCENE``, else ``./frametree.yaml`` (if it is there, or ``create``)."""
    named = os.environ.get(SCENE_ENV)
    if named:
        return named
    if create or os.path.lexists(SCENE_HERE):
        return SCENE_HERE
    raise UsageError(f"no scene file: pass --scene FILE (or set {SCENE_ENV}=FILE, or run where a "
                     f"{SCENE_HERE} is; 'frametree init' starts one)")


def _find_joint(tree: ft.FrameTree, name: str) -> tuple[str, ft.Joint]:
    """The frame and the joint ``--joint NAME=...`` names (by the joint's name or by its frame's)."""
    by_name = tree.joints()
    frame = by_name.get(name, name)
    joint = tree.joint(frame) if frame in tree else None
    if joint is not None:
        return frame, joint
    known = [*by_name, *by_name.values()]
    close = difflib.get_close_matches(name, known, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    listed = ", ".join(list(by_name)[:8]) + (", ..." if len(by_name) > 8 else "")
    raise ft.UnknownFrameError(name, f"--joint {name}=...: no joint, nor frame with a joint, named {name!r}{hint}; "
                                     + (f"the joints: {listed}" if by_name else "the scene has no joints"))


def joint_positions(tree: ft.FrameTree, pairs: list[tuple[str, float]], *, unit: str, clamp: bool,
                    moving: bool = False) -> dict[str, float]:
    """``--joint`` values as ``{joint name: position in radians or length}``, checked in the flag's words.

    ``unit`` is the angle unit they were typed in; ``moving`` says the caller gives them a
    time (``set --at``), so moving joints are welcome and static ones refused.
    """
    out: dict[str, float] = {}
    for name, value in pairs:
        frame, joint = _find_joint(tree, name)
        flag = f"--joint {name}={value:g}"
        key = joint.name or frame
        if joint.type == "fixed":
            raise ft.FrameTreeError(f"{flag}: joint {key!r} is fixed: it has no position to set")
        if joint.mimic is not None:
            raise ft.FrameTreeError(f"{flag}: joint {key!r} follows {joint.mimic.joint!r} (mimic): "
                                    f"give --joint {joint.mimic.joint}=VALUE instead")
        if tree.is_dynamic(frame) != moving:
            raise ft.FrameTreeError(f"{flag}: joint {key!r} moves (it has keyframes): give the time with "
                                    "--at T" if not moving else
                                    f"{flag}: joint {key!r} is static: drop --at (a keyframe needs a moving joint)")
        if key in out:
            raise UsageError(f"{flag}: joint {key!r} is given twice")
        turns = joint.type in ("revolute", "continuous")
        position = math.radians(value) if turns and unit == "deg" else value
        if joint.limits is not None:
            low, high = joint.limits
            if clamp:
                position = min(max(position, low), high)
            elif not low <= position <= high:
                shown = unit if turns else tree.length_unit
                scale = math.degrees if turns and unit == "deg" else float
                raise ft.FrameTreeError(f"{flag}: expected a position within the joint's limits, {scale(low):g} to "
                                        f"{scale(high):g} {shown}; pass --clamp to stop at the nearest limit")
        out[key] = position
    return out


def shown_position(tree: ft.FrameTree, joint: ft.Joint, position: float, unit: str) -> str:
    """``30 deg`` or ``0.1 m``: a joint position as the user typed it."""
    if joint.type in ("revolute", "continuous"):
        return f"{math.degrees(position) if unit == 'deg' else position:g} {unit}"
    return f"{position:g} {tree.length_unit}"
