"""``GET /stats``: per live or moving frame, tf2_monitor's numbers (``frametree monitor``).

For each frame whose edge holds samples (a live frame, or a moving frame of the scene
file): ``rate``, its samples per second over the samples held (``(n - 1) / (newest -
oldest)``, ``None`` with fewer than two), ``delay``, the service's clock (``time.time()``)
minus its newest stamp (meaningful when stamps are wall-clock seconds, as a robot's
are), ``samples`` held, and ``publisher``: who sent the last batch of samples it
received: the name the batch gave (``POST /samples?source=NAME``), with the name of the
token that sent it after it in brackets (``arm-driver (robot)``); the token's name, ``local``
(no tokens) or ``bus`` when the batch named none; ``file`` for a moving frame of the scene
file.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from fastapi import APIRouter, Depends

import frametree as ft

from .routes import JSON, Context
from .live import LiveFrames

__all__ = ["make_stats_router", "frame_stats"]


def frame_stats(tree: ft.FrameTree, live: LiveFrames, publishers: dict[str, str], now: float) -> list[dict[str, Any]]:
    """The ``frames`` of ``GET /stats``: one row per frame that moves, live frames first."""
    names = [n for n in live.moving() if n in tree] + [n for n in tree if n not in live.frames and tree.is_dynamic(n)]
    rows = []
    for name in names:
        stamps = _stamps(tree, name)
        n = len(stamps)
        span = float(stamps[-1] - stamps[0]) if n > 1 else 0.0
        rows.append({"frame": name, "parent": tree.parent(name), "live": name in live.frames,
                     "rate": (n - 1) / span if span > 0 else None,
                     "delay": now - float(stamps[-1]) if n else None,
                     "newest": float(stamps[-1]) if n else None, "oldest": float(stamps[0]) if n else None,
                     "samples": n, "publisher": publishers.get(name, "local" if name in live.frames else "file")})
    return rows


def _stamps(tree: ft.FrameTree, name: str) -> Any:
    """The stamps ``name``'s edge holds: its samples', or a moving joint's positions'."""
    if tree.joint(name) is None:
        return tree.samples(name)[0]
    try:
        return tree.joint_samples(name)[0]
    except ft.FrameTreeError:  # a joint that mimics another: it holds none of its own
        return np.zeros(0)


def make_stats_router(ctx: Context, live: LiveFrames) -> APIRouter:
    """``GET /stats``, bound to ``ctx``."""
    router = APIRouter()
    reads = [Depends(ctx.guard.read)] if ctx.guard.token_reads else []

    @router.get("/stats", dependencies=reads,
                summary="per live or moving frame: rate (Hz), delay (s), samples held, publisher")
    async def stats() -> JSON:
        tree = ctx.live().tree
        publishers = getattr(ctx.broker, "publishers", {})
        return JSON({"now": time.time(), "length_unit": tree.length_unit, "history": live.history,
                     "frames": frame_stats(tree, live, publishers, time.time())})

    return router
