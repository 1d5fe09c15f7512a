"""``frametree ros2-frames``, ``ros2-echo`` and ``ros2-where``: read a ROS 2 domain's ``/tf`` and
``/tf_static`` over rmw_zenoh (the ``ros2`` extra), as ``tf2_monitor`` and ``tf2_echo`` do, with no
ROS installed.

* ``frametree ros2-frames``: follow for ``--listen`` seconds, then print one JSON line per frame:
  its parent, and whether it is static or moving (with its samples' time range).
* ``frametree ros2-echo FRAME --in REF``: wait (``--timeout``) until the pose of FRAME in REF
  is known, then print it as one JSON line (``frametree.pose_report``), ``--count`` times,
  ``--every`` seconds apart.
* ``frametree ros2-where FRAME [--in REF] [--at T]``: ``where``'s one answer (text, or
  ``--format json``), from the domain: as soon as the pose is known, within ``--timeout``.

Each takes ``--namespace NS`` (repeatable: several namespaces into one tree), ``NS=PREFIX``
putting PREFIX before every frame name of that namespace.

``_cli.py`` registers them with one call and maps its errors to exit codes, as for every command.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import frametree as ft
from frametree._cli_args import add_at, add_in, count
from frametree._cli_live import _print_pose
from frametree._cli_query import _root_of
from frametree._cli_text import json_lines

__all__ = ["add_command", "add_serve_options", "serve_bridge", "wants_bridge"]


def _mirror(args: argparse.Namespace) -> ft.Ros2Mirror:
    return ft.Ros2Mirror(args.connect, domain=args.domain, namespace=_namespaces(args.namespace), mode=args.mode,
                         distro=args.distro)


def _namespace(text: str) -> tuple[str, str]:
    """``--namespace NS`` or ``NS=PREFIX`` (a ROS name holds no ``=``); checked by ``Ros2Mirror``."""
    name, _, prefix = text.partition("=")
    return name, prefix


def _namespaces(given: list[tuple[str, str]] | None) -> dict[str, str]:
    """The ``--namespace`` flags as ``Ros2Mirror``'s ``namespace`` (``/tf`` without any)."""
    return dict(given or [("", "")])


def _cmd_frames(args: argparse.Namespace) -> int:
    with _mirror(args) as mirror:
        time.sleep(args.listen)
        tree = mirror.tree()
    for name in tree:
        item: dict[str, Any] = {"frame": name, "parent": tree.parent(name)}
        if tree.is_dynamic(name):
            item["moving"] = list(tree.time_range(name) or ())
        print(json.dumps(item))
    return 0


def _cmd_echo(args: argparse.Namespace) -> int:
    with _mirror(args) as mirror:
        for k in range(args.count):
            if k:
                time.sleep(args.every)
            print(json.dumps(_report(mirror, args)), flush=True)
    return 0


def _cmd_where(args: argparse.Namespace) -> int:
    with _mirror(args) as mirror:
        report = _report(mirror, args)
    if args.format == "json":
        print(json_lines(report))
    else:
        _print_pose(report, "m")
    return 0


def _report(mirror: ft.Ros2Mirror, args: argparse.Namespace) -> dict[str, Any]:
    """The pose of ``args.frame`` in ``args.ref`` (its root without ``--in``; at ``--at``, if
    given), once the mirror can say it (``FrameTreeError``, the last reason it could not,
    after ``--timeout`` seconds)."""
    deadline = time.monotonic() + args.timeout
    at = getattr(args, "at", None)
    while True:
        tree = mirror.tree()
        try:
            ref = args.ref if args.ref is not None else _root_of(tree, args.frame)
            return ft.pose_report(tree, args.frame, relative_to=ref, at=at)
        except ft.FrameTreeError as exc:
            if time.monotonic() > deadline:
                when = "" if at is None else f" at t={at:g} s"
                raise ft.FrameTreeError(f"no pose of {args.frame!r} in {args.ref or 'its root'!r}{when} on ROS 2 "
                                        f"domain {args.domain} within {args.timeout:g} s: {exc}") from None
        time.sleep(0.05)


def add_serve_options(p: argparse.ArgumentParser) -> None:
    """``serve``'s ``--ros2`` options."""
    p.add_argument("--ros2", action="store_true",
                   help="bridge to a ROS 2 domain over rmw_zenoh (pip install 'frametree[ros2]'): the robot's "
                        "/tf and /tf_static become live frames, the scene's frames go out on them; "
                        "implied by the options below")
    p.add_argument("--ros2-connect", metavar="ENDPOINT", help="the robot's rmw_zenohd router "
                   "(default: tcp/localhost:7447)")
    p.add_argument("--ros2-domain", type=int, metavar="N", help="ROS_DOMAIN_ID (default: 0)")
    p.add_argument("--ros2-namespace", type=_namespace, action="append", metavar="NS[=PREFIX]",
                   help="bridge /NS/tf and /NS/tf_static (repeatable: the robot's frames come from each, the "
                        "service's go out on the first); =PREFIX puts PREFIX before the names of NS's frames")
    p.add_argument("--ros2-distro", choices=("jazzy", "kilted", "rolling", "humble"),
                   help="the robot's ROS 2 distribution (default: jazzy)")


def wants_bridge(args: argparse.Namespace) -> bool:
    """Whether ``serve``'s arguments ask for the ROS 2 bridge."""
    return bool(args.ros2 or args.ros2_connect or args.ros2_domain is not None or args.ros2_namespace
                or args.ros2_distro)


def serve_bridge(args: argparse.Namespace, token: str | None) -> Any:
    """The bridge ``serve --ros2`` asks for, started as soon as the service answers (``None``
    without it); ``FrameTreeError`` for a bad domain or namespace, before anything listens."""
    if not wants_bridge(args):
        return None
    from ._ros2 import keys
    from ._ros2.bridge import bridge_when_ready
    from ._ros2.mirror import namespace_prefixes
    from ._ros2.session import require

    require()
    domain, namespace = args.ros2_domain or 0, namespace_prefixes(_namespaces(args.ros2_namespace))
    keys.data_key(domain, "/tf")  # (checks the domain now, as namespace_prefixes the namespaces)
    host = "127.0.0.1" if args.host in ("0.0.0.0", "::", "") else args.host
    return bridge_when_ready(f"http://{host}:{args.port}", token, connect=args.ros2_connect or "tcp/localhost:7447",
                             domain=domain, namespace=namespace, distro=args.ros2_distro or "jazzy")


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected seconds >= 0, got {text!r}")
    return value


def add_command(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add ``ros2-frames``, ``ros2-echo`` and ``ros2-where`` to the CLI's subcommands."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--connect", default="tcp/localhost:7447", metavar="ENDPOINT",
                        help="the robot's rmw_zenohd router (default: tcp/localhost:7447)")
    common.add_argument("--domain", type=int, default=0, help="ROS_DOMAIN_ID (default: 0)")
    common.add_argument("--namespace", type=_namespace, action="append", metavar="NS[=PREFIX]",
                        help="read /NS/tf and /NS/tf_static (repeatable: several into one tree); =PREFIX puts "
                             "PREFIX before every frame name NS brings (/robot1=robot1/: robot1/base_link)")
    common.add_argument("--mode", choices=("client", "peer"), default="client",
                        help="a zenoh client of the router (default), or a peer as ROS nodes are")
    common.add_argument("--distro", choices=("jazzy", "kilted", "rolling", "humble"), default="jazzy",
                        help="the robot's ROS 2 distribution (default: jazzy; humble has no type hashes)")

    p = sub.add_parser("ros2-frames", parents=[common],
                       help="every frame a ROS 2 domain sends on /tf and /tf_static, with its parent "
                            "(tf2_monitor; pip install 'frametree[ros2]')")
    p.add_argument("--listen", type=_seconds, default=3.0, metavar="SECONDS",
                   help="how long to follow before printing (default: 3)")
    p.set_defaults(run=_cmd_frames)

    p = sub.add_parser("ros2-echo", parents=[common],
                       help="the pose of FRAME in REF on a ROS 2 domain, as JSON lines (tf2_echo; "
                            "pip install 'frametree[ros2]')")
    p.add_argument("frame", metavar="FRAME")
    p.add_argument("--in", dest="ref", required=True, metavar="REF", help="the frame to express it in")
    p.add_argument("--timeout", type=_seconds, default=10.0, metavar="SECONDS",
                   help="how long to wait for the pose (default: 10)")
    p.add_argument("--count", type=count, default=1, metavar="N", help="how many poses to print (default: 1)")
    p.add_argument("--every", type=_seconds, default=1.0, metavar="SECONDS",
                   help="seconds between them (default: 1)")
    p.set_defaults(run=_cmd_echo)

    p = sub.add_parser("ros2-where", parents=[common],
                       help="the pose of FRAME in another frame on a ROS 2 domain, once (where; "
                            "pip install 'frametree[ros2]')",
                       description="The pose of FRAME in REF, as 'where' prints it (lengths in metres), as soon as "
                                   "the domain's /tf and /tf_static say it, within --timeout.")
    p.add_argument("frame", metavar="FRAME")
    add_in(p)
    add_at(p, "the time in seconds (default: the latest time every moving frame on the path has data for, "
              "tf2's Time(0))")
    p.add_argument("--format", choices=("text", "json"), default="text", help="what it prints (default: text)")
    p.add_argument("--timeout", type=_seconds, default=10.0, metavar="SECONDS",
                   help="how long to wait for the pose (default: 10)")
    p.set_defaults(run=_cmd_where)
