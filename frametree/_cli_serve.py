"""``frametree serve``: the HTTP service over a scene file, optionally bridged to a zenoh bus
and to a ROS 2 domain (``--ros2``, in ``_cli_ros2``).

A scene file that does not exist yet is started empty. The address is tried before
anything else, so a port in use or an unknown host is one line, and the service's URLs
(the viewer, the API) are printed once it is free. ``_cli.py`` registers the command
with one call and maps its errors to exit codes, as for every command: ``ServeError``
(the service or the bus could not start listening) is exit 5.
"""

from __future__ import annotations

import argparse
import errno
import os
import sys
from typing import Any

import frametree as ft
from frametree._cli_args import UsageError, add_package_path, add_scene, given_token, package_dirs, positive_seconds
from frametree._cli_ros2 import add_serve_options, serve_bridge, wants_bridge

__all__ = ["ServeError", "add_command"]


class ServeError(Exception):
    """``serve`` could not start listening; the message says why."""


def _check_address(host: str, port: int, flag: str = "--port") -> None:
    """Bind ``host:port`` once, as uvicorn will (``SO_REUSEADDR``), so a busy port is one clear line
    naming ``flag``, the option that gave the port."""
    import socket  # (here: 8 ms that no other command should pay)

    try:
        infos = socket.getaddrinfo(host or None, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        raise ServeError(f"--host {host}: cannot resolve it ({exc.strerror}); expected an address or a "
                         "known host name, e.g. --host 127.0.0.1") from None
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(address)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise ServeError(f"{flag} {port}: address already in use on {host} (another server?); pick a "
                                 f"free one, e.g. {flag} {port + 1 if port < 65535 else 8000}") from None
            raise ServeError(f"--host {host} {flag} {port}: cannot listen there: {exc.strerror}") from None


def _urls(host: str, port: int, scheme: str = "http") -> str:
    """The service's addresses, for the line printed on start."""
    shown = "127.0.0.1" if host in ("", "0.0.0.0") else "[::1]" if host == "::" else \
        f"[{host}]" if ":" in host else host
    base = f"{scheme}://{shown}:{port}"
    return f"viewer {base}/  API {base}/frames, {base}/pose?frame=F&relative_to=R  health {base}/health"


def _cmd_serve(args: argparse.Namespace) -> int:
    token = given_token(args)
    from frametree._service.auth import plain_http_problem
    from frametree._service.server import tls_options
    from frametree._service.tokens import Tokens

    try:
        tls = bool(tls_options(args.tls_cert, args.tls_key, args.tls_client_ca))
        Tokens(token, args.token_file)  # (a bad line: one line, exit 2, before anything listens)
    except ft.FrameTreeError as exc:
        raise UsageError(str(exc)) from None
    guarded = bool(token) or args.token_file is not None
    if wants_bridge(args) and (tls or (args.token_file is not None and not token)):
        raise UsageError("--ros2: expected a service on plain HTTP with --token (the bridge's own), got "
                         + ("--tls-cert" if tls else "--token-file without --token")
                         + " (the bridge reaches the service over loopback HTTP)")
    refused = plain_http_problem(args.host, guarded, tls=tls, insecure_http=args.insecure_http)
    if refused:
        raise UsageError(refused)
    if args.port:
        _check_address(args.host, args.port)
    if args.foxglove is not None:
        from frametree._service.foxglove import require

        require()  # (a missing extra: its one line, before "serving")
        _check_address(args.host, args.foxglove, flag="--foxglove")
    if args.rerun is not None:
        from frametree._service import rerun_live

        try:
            rerun_live.check_url(args.rerun)
        except ft.FrameTreeError as exc:
            raise UsageError(str(exc)) from None
        rerun_live.require()  # (a missing extra: its one line, before "serving")
    if not os.path.lexists(args.scene):
        ft.save_scene(ft.FrameTree(), args.scene)  # (under the lock, and only if no file appeared meanwhile)
        print(f"created {args.scene}: an empty scene (add frames with PUT /frames/NAME or frametree set)")
    options = _zenoh_options(args)
    try:
        bus = ft.Bus(**options) if options is not None else None
    except ft.FrameTreeError as exc:  # a bad endpoint, a port in use: the bus cannot listen
        raise ServeError(str(exc)) from None
    where = _urls(args.host, args.port, "https" if tls else "http") if args.port else \
        "on a port the system chooses (uvicorn says which)"
    print(f"serving {args.scene}: {where}", flush=True)
    sys.stdout.flush()
    try:
        ros2 = serve_bridge(args, token)  # (--ros2: once the service answers)
    except BaseException:
        if bus is not None:
            bus.close()
        raise
    try:
        ft.serve(args.scene, host=args.host, port=args.port, token=token, token_file=args.token_file,
                 token_reads=args.token_reads,
                 allow_hosts=args.allow_host, history=args.history, jump_back=args.jump_back, bus=bus,
                 bus_accept=args.zenoh_accept,
                 tls_cert=args.tls_cert, tls_key=args.tls_key, tls_client_ca=args.tls_client_ca,
                 insecure_http=args.insecure_http, foxglove_port=args.foxglove,
                 rerun_url=args.rerun, package_dirs=package_dirs(args.package_path))
    except SystemExit as exc:  # uvicorn exits when it cannot bind; it has said why on stderr
        if exc.code not in (None, 0):
            raise ServeError(f"could not listen on {args.host}:{args.port} (the reason is above)") from None
    finally:
        if ros2 is not None:
            ros2.close()
        if bus is not None:
            bus.close()
    return 0


def _zenoh_options(args: argparse.Namespace) -> dict[str, Any] | None:
    """``serve``'s zenoh arguments as ``frametree.Bus`` arguments (``None``: no bus)."""
    given = args.zenoh_listen or args.zenoh_connect or args.zenoh_config or args.zenoh_scene or args.zenoh_accept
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


def _token(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a non-empty token, got {text!r}")
    return text


def add_command(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add ``serve`` to the CLI's subcommands."""
    p = sub.add_parser("serve", help="serve a scene file over HTTP (a new file starts empty)", description=(
        "Serve the scene file over HTTP: the viewer at /, the API (/frames, /pose, /events, ...) beside it. "
        "Writes are saved into the file. A file that does not exist yet is started empty."))
    add_scene(p, verb="serves")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=_port, default=8000)
    p.add_argument("--token", type=_token, help="bearer token required for writes and samples, named 'token' "
                                                "(default: $FRAMETREE_TOKEN)")
    p.add_argument("--token-file", metavar="FILE",
                   help="named tokens with scopes, one a line: NAME read,write,samples TOKEN (or sha256:HASH); "
                        "# comments; read again when it changes (see the security guide)")
    p.add_argument("--token-reads", action="store_true", help="require a token (with the read scope) for reads too")
    p.add_argument("--tls-cert", metavar="FILE", help="serve HTTPS with this certificate (PEM; its chain after it)")
    p.add_argument("--tls-key", metavar="FILE", help="the private key of --tls-cert (PEM)")
    p.add_argument("--tls-client-ca", metavar="FILE",
                   help="with --tls-cert: accept only clients with a certificate this CA signed (mutual TLS)")
    p.add_argument("--insecure-http", action="store_true",
                   help="serve a token over plain HTTP beyond loopback all the same (refused otherwise)")
    p.add_argument("--allow-host", action="append", default=[], metavar="NAME",
                   help="also answer requests whose Host is NAME (repeatable; '*' for any); "
                        "by default only loopback names and --host")
    p.add_argument("--history", type=positive_seconds, default=10.0, metavar="SECONDS",
                   help="seconds of samples each live frame keeps, in memory only (default: 10, like tf2)")
    p.add_argument("--jump-back", type=positive_seconds, metavar="SECONDS",
                   help="a live frame whose new samples go back more than SECONDS before its newest drops its "
                        "samples first (a clock that restarted), with a 'cleared' event; default: refused")
    p.add_argument("--foxglove", type=int, metavar="PORT",
                   help="also serve the frames to Foxglove: a Foxglove WebSocket server on --host at PORT "
                        "(ws://HOST:PORT; pip install 'frametree[foxglove]')")
    p.add_argument("--rerun", metavar="URL",
                   help="also stream the frames, their changes and samples to the rerun viewer (or relay) at this "
                        "gRPC URL, e.g. rerun+http://127.0.0.1:9876/proxy (pip install 'frametree[rerun]')")
    p.add_argument("--zenoh", action="store_true",
                   help="bridge to a zenoh bus (pip install 'frametree[zenoh]'); implied by the options below")
    p.add_argument("--zenoh-listen", action="append", default=[], metavar="ENDPOINT",
                   help="zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable)")
    p.add_argument("--zenoh-connect", action="append", default=[], metavar="ENDPOINT",
                   help="zenoh endpoint of a peer to connect to (repeatable); with any endpoint, no multicast")
    p.add_argument("--zenoh-config", metavar="FILE", help="a zenoh configuration file (JSON5)")
    p.add_argument("--zenoh-scene", metavar="NAME", help="the bus scene name in key expressions (default: default)")
    p.add_argument("--zenoh-accept", action="append", default=[], metavar="PREFIX",
                   help="take from the bus only frames whose names start with PREFIX (repeatable; e.g. robot1/); "
                        "others are dropped and logged once each")
    add_package_path(p, "the viewer's meshes")
    add_serve_options(p)
    p.set_defaults(run=_cmd_serve)
