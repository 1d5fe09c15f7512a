"""``create_app``: the FastAPI application serving one scene file.

Startup opens nothing (the caller hands in an open ``frametree.SceneFile`` or a path);
the lifespan starts the single writer task and the file watcher, and on shutdown
commits what is queued, then stops them. The API is described at ``/openapi.json``
(guarded like every read); the HTML pages FastAPI would add at ``/docs`` and ``/redoc``
are off, because they load their JavaScript from a CDN.
"""

from __future__ import annotations

import copy
import functools
import os
from collections.abc import AsyncIterator, Iterable, Sequence
from contextlib import asynccontextmanager
from typing import Any

from fastapi import Depends, FastAPI
from fastapi.responses import JSONResponse

import frametree as ft

from . import watcher
from .auth import Guard
from .tokens import Tokens
from .errors import install_error_handlers
from .gate import LOOPBACK_HOSTS, Gate, allowed_names
from .hot import HotReads
from .waiting import WaitingBroker
from .joints import make_joints_router
from .routes import MAX_BODY_BYTES, Context, make_router
from .live import HISTORY_SECONDS, LiveFrames
from .samples import make_samples_router
from .stats import make_stats_router
from .store import LiveScene
from .viewer import make_viewer_router

__all__ = ["create_app"]

_DESCRIPTION = """\
A live frametree scene file over HTTP. Every 2xx reply to a write of a frame means the change
is in the file on disk (atomic write, fsynced; comments and untouched frames kept). Samples of
live frames (`POST /samples`) are held in memory only, within the history window. Errors are
JSON `{"error", "detail"}`. With tokens, writes need `Authorization: Bearer TOKEN` with the
`write` scope, samples the `samples` scope (403 names a scope a token lacks).
"""


def _inline_refs(schema: dict[str, Any]) -> dict[str, Any]:
    """``schema`` with its ``$defs`` references inlined (for embedding in OpenAPI)."""
    defs = schema.get("$defs", {})

    def walk(node: Any, depth: int = 0) -> Any:
        if isinstance(node, dict):
            ref = node.get("$ref")
            if isinstance(ref, str) and ref.startswith("#/$defs/") and depth < 20:
                return walk(copy.deepcopy(defs[ref.split("/")[-1]]), depth + 1)
            return {k: walk(v, depth) for k, v in node.items() if k != "$defs"}
        if isinstance(node, list):
            return [walk(v, depth) for v in node]
        return node

    return walk(schema)


def _frame_body_schema() -> dict[str, Any] | None:
    """The JSON Schema of a PUT body: a scene-file frame plus optional ``units``."""
    try:
        scene = ft.scene_json_schema()
        defs = scene["$defs"]
        frame_key = next(k for k in defs if k.lower().startswith("frame"))
        units_key = next(k for k in defs if k.lower().startswith("units"))
        frame = _inline_refs({**defs[frame_key], "$defs": defs})
        frame.setdefault("properties", {})["units"] = _inline_refs({**defs[units_key], "$defs": defs})
        return frame
    except Exception:  # documentation only: never stop the service for it
        return None


def create_app(scene: Any, *, token: str | None = None, token_file: str | os.PathLike[str] | None = None,
               token_reads: bool = False, allow_hosts: Iterable[str] = (), max_body_bytes: int = MAX_BODY_BYTES,
               poll_seconds: float = watcher.POLL_SECONDS, history: float = HISTORY_SECONDS,
               jump_back: float | None = None, bus: Any = None, bus_accept: Iterable[str] = (),
               foxglove: tuple[str, int] | None = None, rerun: str | None = None,
               package_dirs: Sequence[str | os.PathLike[str]] = ()) -> FastAPI:
    """The ASGI application serving ``scene``.

    Parameters
    ----------
    scene : frametree.SceneFile or path
        The scene file to serve (a path is opened with ``SceneFile.open``).
    token : str, optional
        Bearer token required for every request that changes state (named ``token``, every scope).
    token_file : path, optional
        A file of named tokens with scopes (``read``, ``write``, ``samples``; see
        ``frametree._service.tokens``), read again when it changes.
    token_reads : bool
        Require a token with the ``read`` scope for reads too (and for ``/openapi.json``;
        ``/health`` then says only whether the service is ready).
    allow_hosts : iterable of str
        Host names served besides the loopback ones (``127.0.0.1``, ``localhost``,
        ``[::1]``), any port; ``"*"`` serves any ``Host`` (then DNS rebinding is open:
        use a token). Other ``Host`` headers get 400.
    max_body_bytes : int
        Largest request body accepted (413 beyond).
    poll_seconds : float
        How often the file is checked for outside edits.
    history : float
        Seconds of samples each live frame keeps (``POST /samples``; in memory only).
    jump_back : float, optional
        Seconds: samples of a live frame that go back more than this before its newest
        clear its samples first (``serve --jump-back``; see ``samples``).
    bus : frametree.Bus, optional
        A zenoh bus to bridge the service to (``serve --zenoh``; see ``bus``). The caller
        opens and closes it.
    bus_accept : iterable of str
        Frame-name prefixes: only samples (and deletes, clears) of frames under one of them
        enter from the bus (``serve --zenoh-accept``); none: every frame.
    foxglove : (host, port), optional
        Serve the tree to Foxglove too, as a Foxglove WebSocket server there (``serve
        --foxglove``; see ``foxglove``).
    rerun : str, optional
        Stream the tree and its changes to the rerun viewer at this gRPC URL too (``serve
        --rerun``; see ``rerun_live``).
    package_dirs : sequence of path-like
        Where the viewer's ``package://`` meshes are looked for (``serve --package-path``;
        see ``Geometry.find_file``), before the folders around the scene file.

    Returns
    -------
    fastapi.FastAPI
        Serve it with uvicorn (``frametree.serve`` does).

    Raises
    ------
    FrameTreeError
        An empty token, a token file that does not load (``FILE:LINE:COL``), ``token_reads``
        without a token, a history that is not positive, or
        an ``allow_hosts`` name that is not a host name, an IP address or ``*``.
    """
    hosts = allowed_names((*LOOPBACK_HOSTS, *allow_hosts))  # a bad name fails here, not per request
    live = LiveFrames(history, jump_back)
    guard = Guard(Tokens(token, token_file), token_reads=token_reads)
    if isinstance(scene, (str, os.PathLike)):
        scene = ft.SceneFile.open(scene)
    broker = WaitingBroker(lambda: ctx.store.tree if ctx.store is not None else None)  # (answers wait=)
    ctx = Context(guard=guard, broker=broker, max_body_bytes=max_body_bytes)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        store = LiveScene(scene, broker.publish, live)
        store.start()
        ctx.store = store
        watch = watcher.start(store, poll_seconds)
        bridge = None
        if bus is not None:
            from .bus import Bridge  # (zenoh: only when asked for)
            bridge = Bridge(bus, ctx, live, tuple(bus_accept))
            await bridge.start()
        viewer = None
        if foxglove is not None:
            from .foxglove import FoxgloveServer  # (websockets: only when asked for)
            viewer = FoxgloveServer(ctx, live, *foxglove)
            await viewer.start()
        logger = None
        if rerun is not None:
            from .rerun_live import RerunLogger  # (rerun-sdk: only when asked for)
            logger = RerunLogger(ctx, live, rerun)
            await logger.start()
        try:
            yield
        finally:
            if logger is not None:
                await logger.stop()
            if viewer is not None:
                await viewer.stop()
            if bridge is not None:
                await bridge.stop()
            await watcher.stop(watch)
            broker.close()
            await store.stop()

    app = _Service(title="frametree", version=ft.__version__, description=_DESCRIPTION, lifespan=lifespan,
                  docs_url=None, redoc_url=None, openapi_url=None)
    app.state.frametree = ctx
    install_error_handlers(app)
    app.include_router(make_router(ctx, _frame_body_schema()))
    app.include_router(make_joints_router(ctx))
    app.include_router(make_viewer_router(ctx, live, package_dirs))
    app.include_router(make_samples_router(ctx, live))
    app.include_router(make_stats_router(ctx, live))

    @app.get("/openapi.json", include_in_schema=False,
             dependencies=[Depends(guard.read)] if guard.token_reads else [])
    async def openapi() -> JSONResponse:
        return JSONResponse(app.openapi())

    app.front = Gate(HotReads(functools.partial(FastAPI.__call__, app), ctx), allowed_hosts=hosts)
    return app


class _Service(FastAPI):
    """FastAPI behind the gate and the hot reads (``front``), which every request passes first.

    Outside FastAPI, not a middleware of it, so a hot read answered from the cache costs
    the gate and a look-up, not FastAPI's per-request machinery.
    """

    front: Any

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        await self.front(scope, receive, send)
