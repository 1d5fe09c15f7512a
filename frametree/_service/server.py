"""``serve``: run the service with uvicorn until interrupted.

uvicorn runs with the bounds of ``limits``: a deadline and a size for request headers,
a short keep-alive, a cap on open connections below the open-files limit, and a log
that says a flood of the same problem once.
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Iterable
from typing import Any

import uvicorn

import frametree as ft

from . import limits
from .app import create_app
from .auth import bind_warning

__all__ = ["serve"]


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


def serve(scene_path: str | os.PathLike[str], *, host: str = "127.0.0.1", port: int = 8000,
          token: str | None = None, token_reads: bool = False, allow_hosts: Iterable[str] = (),
          log_level: str = "info", history: float = 10.0, jump_back: float | None = None, bus: Any = None,
          foxglove_port: int | None = None) -> None:
    """Serve ``scene_path`` over HTTP until interrupted (blocking).

    The scene is loaded first, so a broken file fails here with ``SceneError`` before
    anything listens. Binding an address other than loopback without a token prints a
    warning on stderr.

    Parameters
    ----------
    scene_path : path
        The scene file: the live store. Writes are saved into it (atomic, fsynced).
    host, port : str, int
        Where to listen; 127.0.0.1:8000 by default.
    token : str, optional
        Bearer token required for every request that changes state (the CLI also takes
        it from ``FRAMETREE_TOKEN``).
    token_reads : bool
        Require the token for reads as well.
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
    foxglove_port : int, optional
        Also serve the tree to Foxglove, as a Foxglove WebSocket server on ``host`` at
        this port (``serve --foxglove``; needs ``pip install 'frametree[foxglove]'``).

    Raises
    ------
    SceneError
        The scene file does not load.
    FrameTreeError
        An empty token, ``token_reads`` without a token, or with ``foxglove_port`` (Foxglove's
        protocol carries no token).
    MissingExtraError
        ``foxglove_port`` without ``websockets`` installed.
    """
    if token is not None and not token.strip():
        raise ft.FrameTreeError(f"--token: expected a non-empty token, got {token!r}")
    if token_reads and not token:
        raise ft.FrameTreeError("--token-reads: expected a token (--token or FRAMETREE_TOKEN), got none")
    if foxglove_port is not None:
        if token_reads:
            raise ft.FrameTreeError("--foxglove: Foxglove's WebSocket protocol carries no token, so it cannot "
                                    "serve a scene whose reads need one (--token-reads)")
        from .foxglove import require

        require()
    scene = ft.SceneFile.open(scene_path)
    allow_hosts = list(allow_hosts)
    warning = bind_warning(host, token, any_host="*" in allow_hosts)
    if warning:
        print(warning, file=sys.stderr, flush=True)
    _log_to_stderr()
    app = create_app(scene, token=token, token_reads=token_reads, allow_hosts=_served_hosts(host, allow_hosts),
                     history=history, jump_back=jump_back, bus=bus,
                     foxglove=None if foxglove_port is None else (host, foxglove_port))
    cap = limits.connection_cap(limits.raise_open_files())
    config = uvicorn.Config(app, host=host, port=port, log_level=log_level, access_log=False,
                            lifespan="on", timeout_graceful_shutdown=5, http=limits.bounded_protocol(cap),
                            h11_max_incomplete_event_size=limits.MAX_HEADER_BYTES,
                            timeout_keep_alive=limits.KEEP_ALIVE_SECONDS, backlog=limits.BACKLOG)
    _quiet_floods()
    _Server(config).run()
