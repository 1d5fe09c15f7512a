"""``serve``: run the service with uvicorn until interrupted.

uvicorn runs with the bounds of ``limits``: a deadline and a size for request headers,
a short keep-alive, a cap on open connections below the open-files limit, and a log
that says a flood of the same problem once; with httptools' parser and uvloop's event
loop where their wheels are installed (dependencies of frametree on Linux and macOS),
else with h11 and asyncio (``server_config``).
"""

from __future__ import annotations

import logging
import os
import ssl
import sys
import warnings
from collections.abc import Iterable, Sequence
from typing import Any

import uvicorn

import frametree as ft

from . import limits
from .app import create_app
from .auth import bind_warning, plain_http_problem

__all__ = ["serve", "server_config", "event_loop"]


class _Server(uvicorn.Server):
    """uvicorn's server, ending event streams first so shutdown does not wait on them."""

    async def shutdown(self, sockets: Any = None) -> None:
        ctx = getattr(getattr(self.config.app, "state", None), "frametree", None)
        if ctx is not None:
            ctx.broker.close()
        await super().shutdown(sockets=sockets)


def _log_to_stderr() -> None:
    logger = logging.getLogger("frametree")
    if not logger.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("frametree: %(levelname)s: %(message)s"))
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)
        logger.propagate = False


def _quiet_floods() -> None:
    """One ``FloodFilter`` on every logger a flood of bad clients would fill (after uvicorn's setup)."""
    flood = limits.FloodFilter()
    for name in ("frametree.service", "uvicorn.error", "asyncio"):
        logger = logging.getLogger(name)
        if not any(isinstance(f, limits.FloodFilter) for f in logger.filters):
            logger.addFilter(flood)


def _served_hosts(host: str, allow_hosts: Iterable[str]) -> list[str]:
    """``allow_hosts`` plus the address bound, when it is one address (not 0.0.0.0 or ::)."""
    extra = [host] if host not in ("", "0.0.0.0", "::") else []
    return [*extra, *allow_hosts]


def _why(exc: OSError | ssl.SSLError) -> str:
    return str(exc.strerror if isinstance(exc, OSError) and exc.strerror and not isinstance(exc, ssl.SSLError)
               else exc.reason if isinstance(exc, ssl.SSLError) and exc.reason else exc)


def tls_options(cert: str | os.PathLike[str] | None, key: str | os.PathLike[str] | None,
                client_ca: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """uvicorn's ssl options for a certificate and key (and a CA for client certificates),
    checked by loading them once, so a bad file is one line before anything listens.

    Raises
    ------
    FrameTreeError
        One of the pair without the other, a CA without them, or a file that does not load.
    """
    if cert is None and key is None:
        if client_ca is not None:
            raise ft.FrameTreeError("--tls-client-ca: expected --tls-cert and --tls-key with it, got neither")
        return {}
    if cert is None or key is None:
        raise ft.FrameTreeError(f"--tls-{'cert' if cert is None else 'key'}: expected --tls-cert and --tls-key "
                                f"together, got only --tls-{'cert' if cert is not None else 'key'}")
    probe = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    try:
        probe.load_cert_chain(os.fspath(cert), os.fspath(key))
    except (OSError, ssl.SSLError) as exc:
        raise ft.FrameTreeError(f"--tls-cert/--tls-key: expected a PEM certificate and its private key, got "
                                f"{os.fspath(cert)} and {os.fspath(key)}, which do not load ({_why(exc)})") from None
    if client_ca is not None:
        try:
            probe.load_verify_locations(os.fspath(client_ca))
        except (OSError, ssl.SSLError) as exc:
            raise ft.FrameTreeError(f"--tls-client-ca: expected a PEM bundle of CA certificates, got "
                                    f"{os.fspath(client_ca)}, which does not load ({_why(exc)})") from None
    options: dict[str, Any] = {"ssl_certfile": os.fspath(cert), "ssl_keyfile": os.fspath(key)}
    if client_ca is not None:
        options.update(ssl_ca_certs=os.fspath(client_ca), ssl_cert_reqs=ssl.CERT_REQUIRED)
    return options


def _open(scene_path: str | os.PathLike[str], package_dirs: Sequence[str | os.PathLike[str]]) -> ft.SceneFile:
    """``SceneFile.open``, less its warnings of ``package://`` meshes the viewer finds in ``package_dirs``."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = ft.SceneFile.open(scene_path)
    for w in caught:
        mesh = getattr(w.message, "mesh", None)
        if not (package_dirs and mesh is not None and
                ft.Geometry("mesh", file=mesh[0]).find_file(mesh[1], package_dirs) is not None):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return scene


def serve(scene_path: str | os.PathLike[str], *, host: str = "127.0.0.1", port: int = 8000,
          token: str | None = None, token_file: str | os.PathLike[str] | None = None, token_reads: bool = False,
          allow_hosts: Iterable[str] = (), log_level: str = "info", history: float = 10.0,
          jump_back: float | None = None, bus: Any = None, bus_accept: Iterable[str] = (),
          tls_cert: str | os.PathLike[str] | None = None, tls_key: str | os.PathLike[str] | None = None,
          tls_client_ca: str | os.PathLike[str] | None = None, insecure_http: bool = False,
          foxglove_port: int | None = None, rerun_url: str | None = None,
          package_dirs: Sequence[str | os.PathLike[str]] = ()) -> None:
    """Serve ``scene_path`` over HTTP (or HTTPS) until interrupted (blocking).

    The scene is loaded first, so a broken file fails here with ``SceneError`` before
    anything listens. Binding an address other than loopback without a token prints a
    warning on stderr; with a token but without TLS it is refused (the token would cross
    the network in clear text) unless ``insecure_http``.

    Parameters
    ----------
    scene_path : path
        The scene file: the live store. Writes are saved into it (atomic, fsynced).
    host, port : str, int
        Where to listen; 127.0.0.1:8000 by default.
    token : str, optional
        Bearer token required for every request that changes state (the CLI also takes
        it from ``FRAMETREE_TOKEN``).
    token_file : path, optional
        A file of named tokens with scopes (``serve --token-file``), read again when it changes.
    token_reads : bool
        Require a token (with the ``read`` scope) for reads as well.
    allow_hosts : iterable of str
        ``Host`` names served besides the loopback ones and ``host`` itself (any port);
        ``"*"`` serves any. Others get 400, which closes DNS rebinding.
    log_level : str
        uvicorn's log level.
    history : float
        Seconds of samples each live frame keeps in memory (``POST /samples``); 10 by
        default, like tf2's buffer. Samples are never written to the file.
    jump_back : float, optional
        Seconds: a live frame's samples that go back more than this before its newest
        clear its samples first (a ``cleared`` event) instead of being refused; ``None``
        (default): refused as older than the history window.
    bus : frametree.Bus, optional
        Bridge the service to this zenoh bus (``serve --zenoh``); the caller closes it.
    bus_accept : iterable of str
        Take from the bus only the frames whose names start with one of these prefixes
        (``serve --zenoh-accept``); the others are dropped and logged once each.
    tls_cert, tls_key : path, optional
        Serve HTTPS with this certificate (PEM, its chain after it) and private key.
    tls_client_ca : path, optional
        With them: accept only clients whose certificate this CA bundle signed (mutual TLS).
    insecure_http : bool
        Serve a token over plain HTTP on a non-loopback address all the same.
    foxglove_port : int, optional
        Also serve the tree to Foxglove, as a Foxglove WebSocket server on ``host`` at
        this port (``serve --foxglove``; needs ``pip install 'frametree[foxglove]'``).
    rerun_url : str, optional
        Also stream the tree, its changes and its samples to the rerun viewer (or relay) at
        this gRPC URL, e.g. ``rerun+http://127.0.0.1:9876/proxy`` (``serve --rerun``; needs
        ``pip install 'frametree[rerun]'``). A viewer that is not there never stops the service.
    package_dirs : sequence of path-like
        Folders the viewer's ``package://pkg/path`` meshes are looked for in, as ``DIR/pkg/path``
        or, for a folder named ``pkg``, ``DIR/path`` (``serve --package-path``; ROS's package
        path), before the folders around the scene file.

    Raises
    ------
    SceneError
        The scene file does not load.
    FrameTreeError
        An empty token, ``token_reads`` without a token, or with ``foxglove_port`` (Foxglove's
        protocol carries no token), a ``rerun_url`` that is not a rerun gRPC URL, a certificate
        or key that does not load, or a token on a non-loopback address without TLS (and
        without ``insecure_http``).
    MissingExtraError
        ``foxglove_port`` without ``websockets`` installed, ``rerun_url`` without ``rerun-sdk``.
    """
    if token is not None and not token.strip():
        raise ft.FrameTreeError(f"--token: expected a non-empty token, got {token!r}")
    if token_reads and not token and token_file is None:
        raise ft.FrameTreeError("--token-reads: expected a token (--token, FRAMETREE_TOKEN or --token-file), got none")
    ssl_options = tls_options(tls_cert, tls_key, tls_client_ca)
    guarded = bool(token) or token_file is not None
    refused = plain_http_problem(host, guarded, tls=bool(ssl_options), insecure_http=insecure_http)
    if refused:
        raise ft.FrameTreeError(refused)
    if foxglove_port is not None:
        if token_reads:
            raise ft.FrameTreeError("--foxglove: Foxglove's WebSocket protocol carries no token, so it cannot "
                                    "serve a scene whose reads need one (--token-reads)")
        from .foxglove import require

        require()
    if rerun_url is not None:
        from . import rerun_live

        rerun_live.check_url(rerun_url)
        rerun_live.require()
    scene = _open(scene_path, package_dirs)
    allow_hosts = list(allow_hosts)
    warning = bind_warning(host, guarded, any_host="*" in allow_hosts)
    if warning:
        print(warning, file=sys.stderr, flush=True)
    _log_to_stderr()
    app = create_app(scene, token=token, token_file=token_file, token_reads=token_reads,
                     allow_hosts=_served_hosts(host, allow_hosts),
                     history=history, jump_back=jump_back, bus=bus, bus_accept=bus_accept,
                     foxglove=None if foxglove_port is None else (host, foxglove_port), rerun=rerun_url,
                     package_dirs=package_dirs)
    config = server_config(app, host=host, port=port, log_level=log_level, **ssl_options)
    _quiet_floods()
    _Server(config).run()


def event_loop() -> str:
    """uvicorn's event loop: ``"uvloop"`` where its wheel is installed, else ``"asyncio"``."""
    try:
        import uvloop  # noqa: F401
    except ImportError:  # no uvloop wheel for this platform (Windows, for one)
        return "asyncio"
    return "uvloop"


def server_config(app: Any, *, host: str, port: int, log_level: str = "info", **options: Any) -> uvicorn.Config:
    """The uvicorn configuration ``serve`` runs ``app`` with (``options``: TLS), with the bounds of
    ``limits``, httptools and uvloop where their wheels are installed (h11 and asyncio otherwise)."""
    cap = limits.connection_cap(limits.raise_open_files())
    protocol, parser = limits.http_protocols()
    loop = event_loop()
    logging.getLogger("frametree.service").info("HTTP: uvicorn %s with %s on %s", uvicorn.__version__, parser, loop)
    return uvicorn.Config(app, host=host, port=port, log_level=log_level, access_log=False, loop=loop,
                          lifespan="on", timeout_graceful_shutdown=5, http=limits.bounded_protocol(cap, base=protocol),
                          h11_max_incomplete_event_size=limits.MAX_HEADER_BYTES,
                          timeout_keep_alive=limits.KEEP_ALIVE_SECONDS, backlog=limits.BACKLOG, **options)
