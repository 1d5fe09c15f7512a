"""The gate every request passes before it is routed: ``Host``, ``HEAD``, path encoding.

* **Host.** Only the host names in the allowed set (by default the loopback names
  ``127.0.0.1``, ``localhost`` and ``[::1]``, with any port) are served. A web page
  that rebinds its own domain name to 127.0.0.1 sends ``Host: its-domain``, so checking
  the name closes DNS rebinding against a loopback service with no token.
* **HEAD.** Answered like ``GET`` without a body (FastAPI routes take only the methods
  they name); a streamed reply ends after its headers.
* **Encoding.** A path or query string whose percent-escapes are not UTF-8 is refused
  (400), rather than decoded with U+FFFD in place of the bad bytes.

A pure ASGI middleware, so it also covers the OpenAPI routes and any router mounted
later. Its refusals go through ``errors.problem_response`` like every other error.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any
from urllib.parse import unquote_to_bytes

from .errors import HTTPProblem, problem_response

__all__ = ["Gate", "LOOPBACK_HOSTS", "normalise_host"]

#: Host names served by default (any port).
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "[::1]")


def normalise_host(name: str) -> str:
    """``name`` as compared: lower case, no trailing dot, IPv6 in brackets, no port.

    >>> normalise_host("LocalHost.:8000"), normalise_host("::1"), normalise_host("[::1]:80")
    ('localhost', '[::1]', '[::1]')
    """
    name = name.strip().lower()
    if name.startswith("["):
        name = name[: name.find("]") + 1] if "]" in name else name
    elif name.count(":") == 1:
        name = name.partition(":")[0]
    elif name.count(":") > 1:  # a bare IPv6 address (only from configuration)
        name = f"[{name}]"
    return name.rstrip(".")


def _utf8(raw: bytes) -> bool:
    try:
        unquote_to_bytes(raw.replace(b"+", b" ")).decode("utf-8")
    except UnicodeDecodeError:
        return False
    return True


class Gate:
    """ASGI middleware: refuse foreign hosts and badly encoded paths, answer ``HEAD``.

    Parameters
    ----------
    app : ASGI application
    allowed_hosts : iterable of str
        Host names served (any port); ``"*"`` serves every name.
    """

    def __init__(self, app: Any, allowed_hosts: Iterable[str] = LOOPBACK_HOSTS) -> None:
        self.app = app
        hosts = {normalise_host(h) for h in allowed_hosts}
        self.any_host = "*" in hosts
        self.allowed = frozenset(hosts - {"*"})

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        problem = self._problem(scope)
        if problem is not None:
            await problem_response(problem)(scope, receive, send)
            return
        if scope["method"] != "HEAD":
            await self.app(scope, receive, send)
            return
        await self.app({**scope, "method": "GET"}, receive, _headers_only(send))

    def _problem(self, scope: dict[str, Any]) -> HTTPProblem | None:
        if not self.any_host:
            host = next((v for k, v in scope["headers"] if k == b"host"), None)
            name = normalise_host(host.decode("latin-1")) if host is not None else None
            if name not in self.allowed:
                got = "no Host header" if name is None else repr(host.decode("latin-1"))[:80]
                return HTTPProblem(400, "invalid_host", f"Host: expected one of {', '.join(sorted(self.allowed))} "
                                   f"(frametree serve --allow-host NAME adds one), got {got}")
        raw_path = scope.get("raw_path") or scope["path"].encode("utf-8", "surrogateescape")
        if not _utf8(raw_path) or not _utf8(scope.get("query_string", b"")):
            return HTTPProblem(400, "invalid_path", "request path: expected UTF-8 percent-escapes, got "
                               f"{(raw_path + b'?' + scope.get('query_string', b'')).decode('latin-1')[:120]!r}")
        return None


def _headers_only(send: Any) -> Any:
    """``send`` for a HEAD request: the headers, then an empty body that ends the reply."""
    done = False

    async def head_send(message: dict[str, Any]) -> None:
        nonlocal done
        if message["type"] != "http.response.body":
            await send(message)
        elif not done:
            done = True
            await send({"type": "http.response.body", "body": b"", "more_body": False})

    return head_send
