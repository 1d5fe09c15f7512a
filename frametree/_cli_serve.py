"""``frametree serve``: the HTTP service over a scene file, optionally bridged to a zenoh bus.

``_cli.py`` registers it with one call and maps its errors to exit codes, as for every
command: ``ServeError`` (the service or the bus could not start listening) is exit 5.
"""

from __future__ import annotations

import argparse
import math
import os
from typing import Any

import frametree as ft

__all__ = ["ServeError", "add_command"]


class ServeError(Exception):
    """``serve`` could not start listening; the message says why (empty when uvicorn said it)."""


def _cmd_serve(args: argparse.Namespace) -> int:
    token = args.token if args.token is not None else os.environ.get("FRAMETREE_TOKEN") or None
    options = _zenoh_options(args)
    try:
        bus = ft.Bus(**options) if options is not None else None
    except ft.FrameTreeError as exc:  # a bad endpoint, a port in use: the bus cannot listen
        raise ServeError(str(exc)) from None
    try:
        ft.serve(args.scene, host=args.host, port=args.port, token=token, token_reads=args.token_reads,
                 allow_hosts=args.allow_host, history=args.history, jump_back=args.jump_back, bus=bus)
    except SystemExit as exc:  # uvicorn exits when it cannot bind; it has said why on stderr
        if exc.code not in (None, 0):
            raise ServeError("") from None
    finally:
        if bus is not None:
            bus.close()
    return 0


def _zenoh_options(args: argparse.Namespace) -> dict[str, Any] | None:
    """``serve``'s zenoh arguments as ``frametree.Bus`` arguments (``None``: no bus)."""
    given = args.zenoh_listen or args.zenoh_connect or args.zenoh_config or args.zenoh_scene
    if not (args.zenoh or given):
        return None
    return {"scene": args.zenoh_scene or "default", "listen": args.zenoh_listen, "connect": args.zenoh_connect,
            "config": args.zenoh_config}


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port number from 0 to 65535, got {text!r}")
    return port


def _history(text: str) -> float:
    try:
        seconds = float(text)
    except ValueError:
        seconds = -1.0
    if not (math.isfinite(seconds) and seconds > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return seconds


def _token(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a non-empty token, got {text!r}")
    return text


def add_command(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add ``serve`` to the CLI's subcommands."""
    p = sub.add_parser("serve", help="serve a scene file over HTTP")
    p.add_argument("--scene", required=True, metavar="FILE")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=_port, default=8000)
    p.add_argument("--token", type=_token, help="bearer token required for writes (default: $FRAMETREE_TOKEN)")
    p.add_argument("--token-reads", action="store_true", help="require the token for reads too")
    p.add_argument("--allow-host", action="append", default=[], metavar="NAME",
                   help="also answer requests whose Host is NAME (repeatable; '*' for any); "
                        "by default only loopback names and --host")
    p.add_argument("--history", type=_history, default=10.0, metavar="SECONDS",
                   help="seconds of samples each live frame keeps, in memory only (default: 10, like tf2)")
    p.add_argument("--jump-back", type=_history, metavar="SECONDS",
                   help="a live frame whose new samples go back more than SECONDS before its newest drops its "
                        "samples first (a clock that restarted), with a 'cleared' event; default: refused")
    p.add_argument("--zenoh", action="store_true",
                   help="bridge to a zenoh bus (pip install 'frametree[zenoh]'); implied by the options below")
    p.add_argument("--zenoh-listen", action="append", default=[], metavar="ENDPOINT",
                   help="zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable)")
    p.add_argument("--zenoh-connect", action="append", default=[], metavar="ENDPOINT",
                   help="zenoh endpoint of a peer to connect to (repeatable); with any endpoint, no multicast")
    p.add_argument("--zenoh-config", metavar="FILE", help="a zenoh configuration file (JSON5)")
    p.add_argument("--zenoh-scene", metavar="NAME", help="the bus scene name in key expressions (default: default)")
    p.set_defaults(run=_cmd_serve)
