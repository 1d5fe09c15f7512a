"""``frametree ros2-frames`` and ``ros2-echo``: read a ROS 2 domain's ``/tf`` and ``/tf_static``
over rmw_zenoh (the ``ros2`` extra), as ``tf2_monitor`` and ``tf2_echo`` do, with no ROS installed.

* ``frametree ros2-frames``: follow for ``--listen`` seconds, then print one JSON line per frame:
  its parent, and whether it is static or moving (with its samples' time range).
* ``frametree ros2-echo FRAME --in REF``: wait (``--timeout``) until the pose of FRAME in REF
  is known, then print it as one JSON line (``frametree.pose_report``), ``--count`` times,
  ``--every`` seconds apart.

``_cli.py`` registers them with one call and maps its errors to exit codes, as for every command.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import frametree as ft
from frametree._cli_args import count

__all__ = ["add_command", "add_serve_options", "serve_bridge", "wants_bridge"]


def _mirror(args: argparse.Namespace) -> ft.Ros2Mirror:
    return ft.Ros2Mirror(args.connect, domain=args.domain, namespace=args.namespace, mode=args.mode,
                         distro=args.distro)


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


def _report(mirror: ft.Ros2Mirror, args: argparse.Namespace) -> dict[str, Any]:
    """The pose of ``args.frame`` in ``args.ref``, once the mirror can say it (``FrameTreeError``,
    the last reason it could not, after ``--timeout`` seconds)."""
    deadline = time.monotonic() + args.timeout
    while True:
        try:
            return ft.pose_report(mirror.tree(), args.frame, relative_to=args.ref)
        except ft.FrameTreeError as exc:
            if time.monotonic() > deadline:
                raise ft.FrameTreeError(f"no pose of {args.frame!r} in {args.ref!r} on ROS 2 domain {args.domain} "
                                        f"within {args.timeout:g} s: {exc}") from None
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
    p.add_argument("--ros2-namespace", metavar="NS", help="bridge /NS/tf and /NS/tf_static")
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
    from ._ros2.session import require

    require()
    domain, namespace = args.ros2_domain or 0, args.ros2_namespace or ""
    keys.data_key(domain, keys.topic_name("tf", namespace))  # (checks both now)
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
    """Add ``ros2-frames`` and ``ros2-echo`` to the CLI's subcommands."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--connect", default="tcp/localhost:7447", metavar="ENDPOINT",
                        help="the robot's rmw_zenohd router (default: tcp/localhost:7447)")
    common.add_argument("--domain", type=int, default=0, help="ROS_DOMAIN_ID (default: 0)")
    common.add_argument("--namespace", default="", metavar="NS", help="read /NS/tf and /NS/tf_static")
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
