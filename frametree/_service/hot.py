"""``HotReads``: the hot reads (``GET /pose``, ``/frames``, ``/frames/{name}``) answered from a cache.

A pose query through FastAPI costs about ten times what the HTTP server spends on it
(routing, dependency and query validation, the response object, the JSON), and a client
asking many times a second asks the same few questions while the tree stays the same.
So each reply FastAPI gives to one of these reads is kept, exactly as it was sent (status,
headers, body), under its path and raw query string, for as long as the committed tree is
the same object at the same ``version`` (every change to a tree bumps it); the next
request for the same bytes is answered with them, without entering FastAPI. A reply is
only ever one FastAPI gave, so the two paths cannot disagree.

What is never answered from the cache: anything but ``GET`` (and ``HEAD``, which the gate
turns into a ``GET`` without its body) of those paths; a query with a ``wait`` parameter
(its answer depends on when it is asked); a request the token policy does not let read (it
goes to FastAPI, which answers 401 or 403); the service before it is ready; replies of
500 and up, streamed ones, and ones over ``MAX_BODY``. The gate (``gate.Gate``) runs
before this, so ``Host`` and path checks apply to every request alike.
"""

from __future__ import annotations

from typing import Any
from urllib.parse import parse_qsl

from .routes import Context

__all__ = ["HotReads", "MAX_BYTES", "ENTRY_BYTES", "MAX_KEY", "MAX_BODY"]

#: Bytes of replies kept at most (bodies, headers, keys and ``ENTRY_BYTES`` each): all are dropped
#: when a new one would pass it, as when the tree changes.
MAX_BYTES = 4 * 1024 * 1024
#: What Python holds for one kept reply besides its bytes (its dicts, lists, tuples and the
#: objects' headers: about 1 KiB, measured), counted so that many small replies stay in ``MAX_BYTES``.
ENTRY_BYTES = 1024
#: Longest path plus query string whose reply is kept, in bytes.
MAX_KEY = 1024
#: Largest reply body kept, in bytes.
MAX_BODY = 64 * 1024

_Reply = tuple[dict[str, Any], dict[str, Any]]


class HotReads:
    """ASGI middleware: replay FastAPI's replies to hot reads while the tree is unchanged.

    Parameters
    ----------
    app : ASGI application
        What answers everything (FastAPI's stack below the gate).
    ctx : Context
        The service's shared state: its store (the committed tree) and its guard.
    """

    def __init__(self, app: Any, ctx: Context) -> None:
        self.app = app
        self.ctx = ctx
        self._tree: Any = None
        self._version = -1
        self._replies: dict[tuple[str, bytes], _Reply] = {}
        self._bytes = 0  # of the replies kept

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        store = self.ctx.store
        if scope["type"] != "http" or scope["method"] != "GET" or store is None:
            await self.app(scope, receive, send)
            return
        path, query = scope["path"], scope["query_string"]
        guard = self.ctx.guard
        if (path != "/pose" and path != "/frames" and not path.startswith("/frames/")) \
                or len(query) + len(path) > MAX_KEY \
                or (guard.token_reads and not guard.grants(_authorization(scope["headers"]))):
            await self.app(scope, receive, send)
            return
        tree = store.tree
        version = tree.version
        if tree is not self._tree or version != self._version:
            self._replies, self._bytes = {}, 0
            self._tree, self._version = tree, version
        key = (path, query)
        reply = self._replies.get(key)
        if reply is not None:
            await send(reply[0])
            await send(reply[1])
            return
        sent: list[dict[str, Any]] = []

        async def keep(message: dict[str, Any]) -> None:
            sent.append(message)
            await send(message)

        await self.app(scope, receive, keep)
        if (len(sent) == 2 and sent[0]["type"] == "http.response.start" and sent[0]["status"] < 500
                and not sent[1].get("more_body", False) and len(sent[1].get("body", b"")) <= MAX_BODY
                and store.tree is tree and tree.version == version and self._tree is tree
                and self._version == version and not _waits(query)):
            start, body = sent
            size = ENTRY_BYTES + len(body.get("body", b"")) + len(query) + len(path) \
                + sum(len(name) + len(value) for name, value in start["headers"])
            if self._bytes + size > MAX_BYTES:
                self._replies, self._bytes = {}, 0
            self._replies[key] = ({**start, "headers": list(start["headers"])}, dict(body))
            self._bytes += size


def _waits(query: bytes) -> bool:
    """Whether ``query`` has a ``wait`` parameter, read as Starlette reads it (escapes decoded)."""
    return any(name == "wait" for name, _ in parse_qsl(query.decode("latin-1"), keep_blank_values=True))


def _authorization(headers: list[tuple[bytes, bytes]]) -> str | None:
    value = next((v for k, v in headers if k == b"authorization"), None)
    return None if value is None else value.decode("latin-1")
