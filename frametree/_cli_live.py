"""``frametree echo`` and ``frametree monitor`` (tf2_echo and tf2_monitor), and ``where --url``:
the command line on a running service.

``_cli.py`` registers them with one call (``add_commands``) and maps their errors to exit
codes, as for every command: a service that does not answer, or a frame it does not hold,
is a ``FrameTreeError`` (exit 4); Ctrl-C ends ``echo`` and ``monitor`` (exit 130).

* ``where FRAME --url URL`` asks the service instead of reading a file (``--wait S``: as
  soon as the data is there);
* ``echo FRAME --in REF --url URL`` follows the service (a ``Mirror``: no polling) and
  prints the pose each time it changes; with ``--rate HZ``, at that rate instead.
  While the pose cannot be answered it says why, once, on stderr.
* ``monitor --url URL`` shows ``GET /stats`` as a table (frame, parent, rate, delay,
  samples, publisher), refreshed in place on a terminal every ``--interval`` seconds;
  ``--once`` prints it once.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

import numpy as np

import frametree as ft

from ._cli_args import UsageError, add_in, count, given_token
from ._cli_text import json_lines, num, pose_lines

__all__ = ["add_commands", "add_url", "where"]

#: Clear the terminal and go to its top left corner (``monitor`` on a terminal).
CLEAR = "\x1b[H\x1b[J"


def _client(args: argparse.Namespace) -> Any:
    token = given_token(args)
    return ft.Client(args.url, token=token, verify=args.ca if args.ca is not None else True)


def _ref(client: Any, args: argparse.Namespace) -> str:
    """``--in REF``, else the root ``FRAME`` hangs from (as ``where`` on a file)."""
    if args.ref is not None:
        return str(args.ref)
    parents = client.frames()
    if args.frame not in parents:
        raise ft.UnknownFrameError(args.frame)
    frame = args.frame
    while parents[frame] is not None:
        frame = parents[frame]
    return str(frame)


def where(args: argparse.Namespace) -> None:
    """``where FRAME --url URL``: the running service's answer, printed as ``where`` prints one
    (with ``--wait S``, as soon as the data is there)."""
    if args.scene is not None or args.joints:
        raise UsageError("--url asks the running service: give no --scene or --joint with it")
    with _client(args) as client:
        report = client.pose_report(args.frame, _ref(client, args), args.at, wait=args.wait)
        if args.format == "json":
            print(json_lines(report))
            return
        _print_pose(report, client.stats()["length_unit"])


def _print_pose(report: dict[str, Any], unit: str) -> None:
    when = f" at t={num(report['stamp'], 15)} s" if report.get("stamp") is not None else ""
    print(f"{report['frame']} in {report['relative_to']}{when}    (path: {' -> '.join(report['path'])})")
    dq = report["dual_quaternion"]
    for line in pose_lines(ft.Transform.from_dual_quaternion([*dq["real"], *dq["dual"]]), unit):
        print(line)


def _cmd_echo(args: argparse.Namespace) -> int:
    shown, last, told = 0, None, ""
    with _client(args) as client:
        unit = client.stats()["length_unit"]
        ref = _ref(client, args)
        with client.mirror() as mirror:
            while True:
                seq = mirror.seq
                check = mirror.can_transform(args.frame, relative_to=ref)
                if check.never:
                    raise check.error
                if not check and check.reason != told:
                    print(f"frametree: waiting: {check.reason}", file=sys.stderr, flush=True)
                    told = check.reason
                elif check:
                    report = ft.pose_report(mirror.tree(), args.frame, relative_to=ref)
                    if args.rate is not None or report["dual_quaternion"] != last:
                        last = report["dual_quaternion"]
                        if args.format == "json":
                            print(json.dumps(report), flush=True)
                        else:
                            _print_pose(report, unit)
                            print(flush=True)
                        shown += 1
                        if shown == args.count:
                            break
                if args.rate is not None:
                    time.sleep(1.0 / args.rate)
                else:
                    mirror.wait(seq + 1, timeout=3600.0)  # woken by the next change
    return 0


def table(stats: dict[str, Any]) -> list[str]:
    """``monitor``'s table of ``GET /stats``: one line per frame, columns aligned."""
    head = ["frame", "parent", "rate (Hz)", "delay (s)", "samples", "publisher"]
    rows = [[r["frame"], str(r["parent"]), _fixed(r["rate"], 2), _fixed(r["delay"], 3), str(r["samples"]),
             str(r["publisher"])] for r in stats["frames"]]
    widths = [max(len(row[k]) for row in [head, *rows]) for k in range(len(head))]
    right = {2, 3, 4}
    return ["  ".join(cell.rjust(w) if k in right else cell.ljust(w) for k, (cell, w) in
                      enumerate(zip(row, widths))).rstrip() for row in [head, *rows]]


def _fixed(value: float | None, digits: int) -> str:
    return "-" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


def _cmd_monitor(args: argparse.Namespace) -> int:
    on_terminal = sys.stdout.isatty() and not args.once
    with _client(args) as client:
        while True:
            stats = client.stats()
            lines = table(stats) if stats["frames"] else ["no live or moving frames"]
            text = "\n".join(lines)
            print(CLEAR + text if on_terminal else text, flush=True)
            if args.once:
                return 0
            time.sleep(args.interval)
            if not on_terminal:
                print(flush=True)


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _access(p: argparse.ArgumentParser) -> None:
    """How ``--url`` is reached: ``--token`` and ``--ca``."""
    p.add_argument("--token", metavar="TOKEN", help="bearer token sent to the service (default: $FRAMETREE_TOKEN)")
    p.add_argument("--ca", metavar="FILE", help="for an https:// URL: the CA bundle (PEM) that signed the "
                                               "service's certificate (default: the system's trusted CAs)")


def add_url(p: argparse.ArgumentParser) -> None:
    """``where``'s ``--url URL`` and ``--wait S`` (``_cli_query`` adds them)."""
    p.add_argument("--url", metavar="URL", help="ask a running service instead of reading a scene file")
    p.add_argument("--wait", type=float, metavar="S", help="with --url, wait up to S seconds for the data to arrive")
    _access(p)


def add_commands(sub: Any) -> None:
    """Register ``echo`` and ``monitor`` on the CLI's subparsers."""
    p = sub.add_parser("echo", help="follow a running service and print FRAME's pose each time it changes")
    p.add_argument("frame", metavar="FRAME")
    add_in(p)
    p.add_argument("--url", required=True, metavar="URL", help="the service, e.g. http://127.0.0.1:8000")
    _access(p)
    p.add_argument("--rate", type=_positive, metavar="HZ", help="print at this rate instead of on each change")
    p.add_argument("--count", type=count, metavar="N", help="stop after N poses (default: until Ctrl-C)")
    p.add_argument("--format", choices=("text", "json"), default="text",
                   help="json: one pose report a line (as where --format json, on one line)")
    p.set_defaults(run=_cmd_echo)

    p = sub.add_parser("monitor", help="per live or moving frame of a running service: rate, delay, "
                                       "samples held, publisher")
    p.add_argument("--url", required=True, metavar="URL", help="the service, e.g. http://127.0.0.1:8000")
    _access(p)
    p.add_argument("--once", action="store_true", help="print the table once and stop")
    p.add_argument("--interval", type=_positive, default=1.0, metavar="S",
                   help="seconds between refreshes (default: 1)")
    p.set_defaults(run=_cmd_monitor)
