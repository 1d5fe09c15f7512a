"""``serve``: run the service with uvicorn until interrupted."""

from __future__ import annotations

import logging
import os
import sys
from typing import Any

import uvicorn

import frametree as ft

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


def serve(scene_path: str | os.PathLike[str], *, host: str = "127.0.0.1", port: int = 8000,
          token: str | None = None, token_reads: bool = False, log_level: str = "info") -> None:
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
    log_level : str
        uvicorn's log level.

    Raises
    ------
    SceneError
        The scene file does not load.
    FrameTreeError
        ``token_reads`` without a token.
    """
    if token_reads and not token:
        raise ft.FrameTreeError("--token-reads: expected a token (--token or FRAMETREE_TOKEN), got none")
    scene = ft.SceneFile.open(scene_path)
    warning = bind_warning(host, token)
    if warning:
        print(warning, file=sys.stderr, flush=True)
    _log_to_stderr()
    app = create_app(scene, token=token, token_reads=token_reads)
    config = uvicorn.Config(app, host=host, port=port, log_level=log_level, access_log=False,
                            lifespan="on", timeout_graceful_shutdown=5)
    _Server(config).run()
