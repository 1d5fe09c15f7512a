"""The gate every request passes before it is routed: ``Host``, ``HEAD``, size, path encoding.

* **Host.** Only the host names in the allowed set (by default the loopback names
  ``127.0.0.1``, ``localhost`` and ``[::1]``, with any port) are served, there must be
  one ``Host`` header (RFC 9112), and all of it must parse as host then optional
  ``:port`` (RFC 3986): ``[::1]evil.com`` or ``localhost:1@evil.com`` is refused, not
  read as a loopback name. A web page
  that rebinds its own domain name to 127.0.0.1 sends ``Host: its-domain``, so checking
  the name closes DNS rebinding against a loopback service with no token.
* **HEAD.** Answered like ``GET`` without a body (FastAPI routes take only the methods
  they name); a streamed reply ends after its headers.
* **Size.** A request line and headers over ``limits.MAX_HEADER_BYTES`` are refused (400)
  however they came: the protocols refuse them while incomplete, but not when they arrive
  complete in one read, as they do behind a pipelined request.
* **Encoding.** A path or query string whose percent-escapes are not UTF-8 is refused
  (400), rather than decoded with U+FFFD in place of the bad bytes.

A pure ASGI middleware in front of the whole app (``app._Service``), so it also covers
the OpenAPI routes, the hot reads (``hot``) and any router mounted later. Its refusals go through ``errors.problem_response`` like every other error.
"""

from __future__ import annotations

import ipaddress
import re
from collections.abc import Iterable
from typing import Any
from urllib.parse import unquote_to_bytes

import frametree as ft

from .errors import HTTPProblem, problem_response
from .limits import MAX_HEADER_BYTES

__all__ = ["Gate", "LOOPBACK_HOSTS", "allowed_names", "normalise_host"]

#: Host names served by default (any port).
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "[::1]")
#: Distinct ``Host`` headers (name and port) remembered as allowed, so as not to parse them again.
_SERVED_HOSTS = 256


#: ``Host`` as RFC 3986 allows it here: a bracketed IP literal or a DNS-style name (letters,
#: digits, ``-``, ``.``, ``_``), then optionally ``:`` and digits. Nothing else: no ``@``,
#: nothing after ``]`` but a port, no percent-escapes or sub-delimiters.
_AUTHORITY = re.compile(r"(\[[0-9a-f:.]+\]|[a-z0-9._-]+)(?::[0-9]*)?")


def normalise_host(name: str) -> str | None:
    """``name`` (a ``Host`` header) as compared, or ``None`` when it is not a host[:port].

    Lower case, one trailing dot dropped, IPv6 in brackets in its compressed form, no port.
    The whole value must parse: ``[::1]evil.com`` and ``localhost:1@evil.com`` give ``None``.

    >>> normalise_host("LocalHost.:8000"), normalise_host("[0:0::1]:80"), normalise_host("[::1]x")
    ('localhost', '[::1]', None)
    """
    match = _AUTHORITY.fullmatch(name.lower())
    if match is None:
        return None
    host = match.group(1)
    if host.startswith("["):
        try:
            return f"[{ipaddress.IPv6Address(host[1:-1]).compressed}]"
        except ValueError:
            return None
    if host.startswith(".") or ".." in host:  # an empty label
        return None
    return host[:-1] if host.endswith(".") else host


def allowed_names(names: Iterable[str]) -> frozenset[str]:
    """Configured host names (``--allow-host``) as ``normalise_host`` gives them; ``"*"`` kept.

    A bare IPv6 address (``::1``) is taken as ``[::1]``.

    Raises
    ------
    FrameTreeError
        A name that is not a host name, an IP address or ``*``.
    """
    allowed = set()
    for name in names:
        text = name.strip()
        bare_ipv6 = text.count(":") > 1 and not text.startswith("[")
        host = "*" if text == "*" else normalise_host(f"[{text}]" if bare_ipv6 else text)
        if host is None:
            raise ft.FrameTreeError(f"--allow-host: expected a host name, an IP address or *, got {name!r}")
        allowed.add(host)
    return frozenset(allowed)


def _utf8(raw: bytes) -> bool:
    if raw.isascii() and b"%" not in raw:  # (the common case, without the decoding)
        return True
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

    Raises
    ------
    FrameTreeError
        A name that ``allowed_names`` refuses.
    """

    def __init__(self, app: Any, allowed_hosts: Iterable[str] = LOOPBACK_HOSTS) -> None:
        self.app = app
        hosts = allowed_names(allowed_hosts)
        self.any_host = "*" in hosts
        self.allowed = frozenset(hosts - {"*"})
        self._served: set[bytes] = set()  # Host headers found allowed (at most _SERVED_HOSTS)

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
        raw_path = scope.get("raw_path") or scope["path"].encode("utf-8", "surrogateescape")
        query = scope.get("query_string", b"")
        host, hosts, size = None, 0, len(raw_path) + len(query)
        for key, value in scope["headers"]:
            size += len(key) + len(value) + 4
            if key == b"host":
                host, hosts = value if host is None else host, hosts + 1
        if size > MAX_HEADER_BYTES:
            return HTTPProblem(400, "headers_too_large", f"request line and headers: expected at most "
                               f"{MAX_HEADER_BYTES} bytes, got {size}")
        if hosts > 1:  # (RFC 9112 3.2: which one a proxy in front read is anyone's guess)
            return HTTPProblem(400, "invalid_host", f"Host: expected one header, got {hosts}")
        if not self.any_host and host not in self._served:
            name = normalise_host(host.decode("latin-1")) if host is not None else None
            if name not in self.allowed:
                got = "no Host header" if host is None else repr(host.decode("latin-1"))[:80]
                return HTTPProblem(400, "invalid_host", f"Host: expected one of {', '.join(sorted(self.allowed))} "
                                   f"(frametree serve --allow-host NAME adds one), got {got}")
            if host is not None and len(self._served) < _SERVED_HOSTS:
                self._served.add(host)
        if not _utf8(raw_path) or not _utf8(query):
            return HTTPProblem(400, "invalid_path", "request path: expected UTF-8 percent-escapes, got "
                               f"{(raw_path + b'?' + query).decode('latin-1')[:120]!r}")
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
