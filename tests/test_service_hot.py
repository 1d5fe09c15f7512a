"""The hot reads (``frametree/_service/hot.py``): ``GET /pose``, ``/frames`` and ``/frames/{name}``
asked again while the tree is unchanged are answered from a cache of FastAPI's own replies.

Driven in process through the ASGI interface, so every message the app sends (status, every
header, the body) is compared as sent: the second answer to the same request, which does not
reach FastAPI (a counting middleware inside FastAPI says so), must be the first one's bytes. The
oracle of a changed pose is a product of 4x4 matrices.
"""

from __future__ import annotations

import asyncio
import json
import tracemalloc
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

import numpy as np
import pytest
from service_helpers import SEED_SCENE

from frametree._service import create_app, hot

TOKEN = "hot-s3cret"
HOST = (b"host", b"127.0.0.1:8000")

#: (path, query): good and bad reads of the seed scene.
CASES = [
    ("/pose", b"frame=prop&relative_to=scene"),
    ("/pose", b"relative_to=scene&frame=prop"),
    ("/pose", b"frame=container&relative_to=prop&at=1.5"),
    ("/pose", b"frame=ghost&relative_to=scene"),  # 404 unknown_frame
    ("/pose", b"frame=prop&relative_to=nowhere"),
    ("/pose", b"frame=prop"),  # 422: relative_to missing
    ("/pose", b""),
    ("/pose", b"frame=prop&relative_to=scene&at=x"),  # 422: not a number
    ("/pose", b"frame=prop&relative_to=scene&at=nan"),  # 422: not finite
    ("/pose", b"frame=&relative_to=scene"),  # 422 invalid_name
    ("/pose", b"frame=%C3%A9t%C3%A9&relative_to=scene"),  # 404, a UTF-8 name
    ("/frames", b""),
    ("/frames/prop", b""),
    ("/frames/ghost", b""),
    ("/frames/..", b""),
]


class Counted:
    """ASGI middleware inside FastAPI: counts the requests that reach FastAPI's stack."""

    def __init__(self, app: Any) -> None:
        self.app = app
        self.count = 0
        Counted.last = self

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] == "http":
            self.count += 1
        await self.app(scope, receive, send)


Counted.last: Counted


async def call(app: Any, path: str, query: bytes = b"", *, method: str = "GET", body: bytes = b"",
               headers: tuple[tuple[bytes, bytes], ...] = (HOST,)) -> list[dict[str, Any]]:
    """Every message ``app`` sends in reply to one request."""
    scope = {"type": "http", "asgi": {"version": "3.0", "spec_version": "2.3"}, "http_version": "1.1",
             "server": ("127.0.0.1", 8000), "client": ("127.0.0.1", 50000), "scheme": "http", "root_path": "",
             "method": method, "path": path, "raw_path": path.encode(), "query_string": query,
             "headers": [*headers, *([(b"content-type", b"application/json")] if body else [])], "state": {}}
    sent: list[dict[str, Any]] = []

    async def receive() -> dict[str, Any]:
        return {"type": "http.request", "body": body, "more_body": False}

    async def send(message: dict[str, Any]) -> None:
        sent.append(message)

    await app(scope, receive, send)
    return sent


def reply(sent: list[dict[str, Any]]) -> tuple[int, list[tuple[bytes, bytes]], bytes]:
    """Status, headers and the whole body of a reply's messages."""
    start = sent[0]
    return start["status"], list(start["headers"]), b"".join(m.get("body", b"") for m in sent[1:])


@asynccontextmanager
async def served(tmp_path: Any, **options: Any) -> AsyncIterator[tuple[Any, Counted]]:
    """``create_app`` over a copy of the seed scene, its lifespan running, FastAPI's requests counted."""
    path = tmp_path / "scene.yaml"
    path.write_text(SEED_SCENE)
    app = create_app(path, **options)
    app.add_middleware(Counted)
    async with app.router.lifespan_context(app):
        await call(app, "/health")  # (builds the middleware stack: Counted.last)
        yield app, Counted.last


def run(coroutine: Any) -> Any:
    return asyncio.run(coroutine)


@pytest.mark.parametrize("path, query", CASES)
def test_a_read_asked_again_is_fastapis_reply_byte_for_byte_without_fastapi(tmp_path, path, query):
    async def go() -> None:
        async with served(tmp_path) as (app, counted):
            before = counted.count
            first = reply(await call(app, path, query))
            assert counted.count == before + 1  # the first one is FastAPI's
            for _ in range(3):
                assert reply(await call(app, path, query)) == first
            assert counted.count == before + 1, "asked again, it reached FastAPI"
            head = reply(await call(app, path, query, method="HEAD"))
            assert head == (first[0], first[1], b"")
            assert counted.count == before + 1

    run(go())


def _matrix(axis_angle_deg: tuple[list[float], float] | None = None, t: list[float] | None = None) -> np.ndarray:
    m = np.eye(4)
    if axis_angle_deg is not None:
        axis, deg = np.asarray(axis_angle_deg[0], float), np.radians(axis_angle_deg[1])
        axis = axis / np.linalg.norm(axis)
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        m[:3, :3] = np.eye(3) + np.sin(deg) * k + (1 - np.cos(deg)) * k @ k  # Rodrigues
    if t is not None:
        m[:3, 3] = t
    return m


def test_a_change_to_the_tree_is_answered_at_once(tmp_path):
    query = b"frame=prop&relative_to=scene"
    container = _matrix(([0, 1, 0], 30))

    async def pose(app: Any) -> np.ndarray:
        status, _, body = reply(await call(app, "/pose", query))
        assert status == 200, body
        return np.asarray(json.loads(body)["matrix"])

    async def go() -> None:
        async with served(tmp_path) as (app, counted):
            assert np.allclose(await pose(app), container @ _matrix(t=[0, 0, 100]))
            await pose(app)  # (from the cache)
            sent = await call(app, "/frames/prop", method="PUT", body=b'{"parent": "container", "translation": [7, 0, 0]}')
            assert reply(sent)[0] == 200
            assert np.allclose(await pose(app), container @ _matrix(t=[7, 0, 0]))
            frame = json.loads(reply(await call(app, "/frames/prop"))[2])
            assert frame["transform"]["translation"] == [7, 0, 0]
            # a live frame's samples change the tree too: its latest pose, then at a time
            samples = json.dumps({"declare": [{"frame": "arm", "parent": "prop"}],
                                  "samples": [{"frame": "arm", "stamp": 1.0, "translation": [0, 1, 0]}]}).encode()
            assert reply(await call(app, "/samples", method="POST", body=samples))[0] in (200, 202)
            arm = b"frame=arm&relative_to=scene"
            first = json.loads(reply(await call(app, "/pose", arm))[2])
            assert np.allclose(first["matrix"], container @ _matrix(t=[7, 0, 0]) @ _matrix(t=[0, 1, 0]))
            more = json.dumps({"samples": [{"frame": "arm", "stamp": 2.0, "translation": [0, 3, 0]}]}).encode()
            assert reply(await call(app, "/samples", method="POST", body=more))[0] in (200, 202)
            latest = json.loads(reply(await call(app, "/pose", arm))[2])
            assert np.allclose(latest["matrix"], container @ _matrix(t=[7, 0, 0]) @ _matrix(t=[0, 3, 0]))

    run(go())


def test_a_query_that_waits_always_reaches_fastapi(tmp_path):
    async def go() -> None:
        async with served(tmp_path) as (app, counted):
            for query in (b"frame=prop&relative_to=scene&wait=0", b"frame=prop&relative_to=scene&%77ait=0",
                          b"frame=ghost&relative_to=scene&wait=0.01"):  # (the last one times out)
                before = counted.count
                for _ in range(3):
                    assert reply(await call(app, "/pose", query))[0] in (200, 409)
                assert counted.count == before + 3, query

    run(go())


def test_without_the_token_a_cached_read_is_refused_as_fastapi_refuses_it(tmp_path):
    auth = (HOST, (b"authorization", f"Bearer {TOKEN}".encode()))
    query = b"frame=prop&relative_to=scene"

    async def go() -> None:
        async with served(tmp_path, token=TOKEN, token_reads=True) as (app, counted):
            good = reply(await call(app, "/pose", query, headers=auth))
            assert good[0] == 200 and reply(await call(app, "/pose", query, headers=auth)) == good
            for headers in ((HOST,), (HOST, (b"authorization", b"Bearer wrong")), (HOST, (b"authorization", b"Basic x"))):
                before = counted.count
                status, _, body = reply(await call(app, "/pose", query, headers=headers))
                assert status == 401 and json.loads(body)["error"] == "unauthorized", body
                assert counted.count == before + 1  # FastAPI's refusal, never the cached pose

    run(go())


def test_the_gate_comes_before_a_cached_read(tmp_path):
    query = b"frame=prop&relative_to=scene"

    async def go() -> None:
        async with served(tmp_path) as (app, counted):
            assert reply(await call(app, "/pose", query))[0] == 200
            for headers in (((b"host", b"attacker.example"),), ((b"host", b"localhost:1@evil.com"),), ()):
                status, _, body = reply(await call(app, "/pose", query, headers=headers))
                assert status == 400 and json.loads(body)["error"] == "invalid_host", body
            status, _, body = reply(await call(app, "/pose", b"frame=%FF&relative_to=scene"))
            assert status == 400 and json.loads(body)["error"] == "invalid_path"

    run(go())


def test_many_distinct_small_replies_stay_within_the_cache_budget(tmp_path, monkeypatch):
    """Unique queries, each a small 404 kept: the memory Python holds for them (tracemalloc, not the
    cache's own count) stays near ``MAX_BYTES``, not ten times it as when only bodies and keys counted."""
    budget = 256 * 1024
    monkeypatch.setattr(hot, "MAX_BYTES", budget)

    async def go() -> int:
        async with served(tmp_path) as (app, counted):
            for i in range(50):  # (FastAPI's own first-request allocations, before measuring)
                await call(app, "/pose", b"frame=warm%d&relative_to=scene" % i)
            tracemalloc.start()
            try:
                base, grown = tracemalloc.get_traced_memory()[0], 0
                for i in range(3000):
                    status, _, _ = reply(await call(app, "/pose", b"frame=g%d&relative_to=scene" % i))
                    assert status == 404
                    grown = max(grown, tracemalloc.get_traced_memory()[0] - base)
            finally:
                tracemalloc.stop()
            return grown

    grown = run(go())
    assert grown < 2 * budget, f"{grown} bytes held for a {budget}-byte budget"
