"""What one client may hold of the server: time for its headers, a connection slot, log lines.

uvicorn bounds the idle time between requests (``timeout_keep_alive``) and, with h11, the
size of a request's headers (``h11_max_incomplete_event_size``), but not the time a client
may take to send its headers, nor the number of connections: a few hundred sockets that
send half a request line each used to hold every file descriptor, and the server
stopped answering anyone. So:

* ``bounded_protocol`` is uvicorn's HTTP protocol, httptools' where its wheel is installed
  (``http_protocols``), else h11's, with a header deadline (a connection
  that has not sent complete headers within ``header_seconds`` of its first byte, or
  of connecting, is closed) and a cap on open connections: past it, the connection
  that has waited longest for its headers is closed to make room, and if none is
  waiting the new one is closed at once. Requests already being answered are never
  cut off for a newcomer. With httptools, which takes headers of any size, it also
  answers 400 to headers still incomplete after ``MAX_HEADER_BYTES``, as h11 does.
* ``raise_open_files`` raises the soft limit on open files to the hard one, and the
  connection cap is set below it, with room for one burst of ``BACKLOG`` accepts.
* ``FloodFilter`` logs the first record of a kind, then at most one a window with a
  count of those it held back, so a flood of the same bad request is a few lines, not
  megabytes.
"""

from __future__ import annotations

import asyncio
import logging
import time
from typing import Any

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

__all__ = ["HEADER_SECONDS", "MAX_HEADER_BYTES", "KEEP_ALIVE_SECONDS", "BACKLOG", "FloodFilter", "bounded_protocol",
           "http_protocols", "raise_open_files", "connection_cap"]

log = logging.getLogger("frametree.service")

#: Seconds a client may take to send a request's headers.
HEADER_SECONDS = 10.0
#: Largest request line plus headers (uvicorn answers 400 beyond).
MAX_HEADER_BYTES = 16 * 1024
#: Seconds an idle keep-alive connection stays open.
KEEP_ALIVE_SECONDS = 5
#: Connections the kernel queues for accepting, and so the most accepted in one go.
BACKLOG = 64
#: Open files kept free of connections: bursts of accepts (they are counted only
#: after), the scene file, its lock and temporary copy, the logs.
_SPARE_FILES = 2 * BACKLOG + 64


def raise_open_files() -> int:
    """Raise the soft limit on open files as far as the hard limit allows; the new soft limit."""
    try:
        import resource
    except ImportError:  # not POSIX
        return 1024
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    target = hard if hard != resource.RLIM_INFINITY else max(soft, 65536)
    if soft != resource.RLIM_INFINITY and soft < target:
        try:
            resource.setrlimit(resource.RLIMIT_NOFILE, (target, hard))
            soft = target
        except (ValueError, OSError):
            pass
    return soft if soft != resource.RLIM_INFINITY else 65536


def connection_cap(open_files: int) -> int:
    """Most connections to keep open with ``open_files`` file descriptors."""
    return max(8, open_files - _SPARE_FILES)


def http_protocols() -> tuple[type[asyncio.Protocol], str]:
    """uvicorn's HTTP protocol class to build on, and its parser's name: httptools (llhttp, in C)
    where its wheel is installed, else h11 (pure Python, about a third of the speed)."""
    try:
        from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol
    except ImportError:  # no httptools wheel for this platform
        return H11Protocol, "h11"
    return HttpToolsProtocol, "httptools"


class _Bounded:
    """The header deadline and the connection cap, for either of uvicorn's HTTP protocols.

    The protocol class says when the peer is between requests or sending headers
    (``_idle``) and calls ``_disarm`` once a request's headers are complete.
    """

    waiting: dict[Any, None]  # (set by ``bounded_protocol``: one registry a server)
    max_connections: int
    header_seconds: float
    _deadline: Any = None  # the connection's timer, while one is set
    _since: float | None = None  # when it began waiting for headers; None: it is not waiting
    # (from uvicorn's protocol classes)
    connections: set[Any]
    transport: Any
    loop: asyncio.AbstractEventLoop

    def _idle(self) -> bool:
        raise NotImplementedError

    def connection_made(self, transport: Any) -> None:
        super().connection_made(transport)  # type: ignore[misc]
        if len(self.connections) > self.max_connections:
            oldest = next(iter(self.waiting), None)
            if oldest is None:  # every slot is answering a request: turn the newcomer away
                log.warning("%d connections open, all busy: closing a new one", len(self.connections) - 1)
                transport.close()
                return
            log.warning("%d connections open: closing the one waiting longest for its headers",
                        len(self.connections) - 1)
            oldest._drop()
        self._arm()

    def data_received(self, data: bytes) -> None:
        if self._since is None and self._idle():
            self._arm()  # the next request on a kept-alive connection
        super().data_received(data)  # type: ignore[misc]

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm()
        if self._deadline is not None:
            self._deadline.cancel()
            self._deadline = None
        super().connection_lost(exc)  # type: ignore[misc]

    # One timer a connection, not one a request: arming notes the time, and a timer that
    # finds the connection re-armed since it was set waits again for the rest.
    def _arm(self) -> None:
        self.waiting[self] = None
        self._since = self.loop.time()
        if self._deadline is None:
            self._deadline = self.loop.call_at(self._since + self.header_seconds, self._too_slow)

    def _disarm(self) -> None:
        self.waiting.pop(self, None)
        self._since = None

    def _too_slow(self) -> None:
        self._deadline = None
        if self._since is None:  # not waiting for headers: the next _arm sets a timer again
            return
        due = self._since + self.header_seconds
        if self.loop.time() < due:
            self._deadline = self.loop.call_at(due, self._too_slow)
        elif self._idle():
            log.warning("closed a connection that sent no complete request headers in %g s", self.header_seconds)
            self._drop()
        else:  # answering a request, the next one's headers pending: a deadline from now
            self._disarm()
            self._arm()

    def _drop(self) -> None:
        self._disarm()
        if not self.transport.is_closing():
            self.transport.close()


class _BoundedH11(_Bounded, H11Protocol):
    """h11's protocol, bounded (h11 bounds the size of headers itself: ``h11_max_incomplete_event_size``)."""

    def _idle(self) -> bool:
        return self.conn.their_state is h11.IDLE

    def handle_events(self) -> None:
        super().handle_events()
        if self._since is not None and not self._idle():
            self._disarm()  # headers complete: the request is being answered


def _bounded_httptools(base: type[asyncio.Protocol]) -> type[_Bounded]:
    class _BoundedHttpTools(_Bounded, base):  # type: ignore[valid-type, misc]
        """httptools' protocol, bounded, and its headers too: llhttp takes headers of any size, so
        a request whose headers are still incomplete after ``MAX_HEADER_BYTES`` gets 400."""

        _headers_pending = True  # between requests, or reading one's headers
        _header_bytes = 0  # received since the headers being read began (or the last ones ended)

        def _idle(self) -> bool:
            return self._headers_pending and (self.cycle is None or self.cycle.response_complete)

        def data_received(self, data: bytes) -> None:
            if self._headers_pending:
                self._header_bytes += len(data)
            super().data_received(data)
            if self._headers_pending and self._header_bytes > MAX_HEADER_BYTES and not self.transport.is_closing():
                log.warning("refused request headers over %d bytes", MAX_HEADER_BYTES)
                self._disarm()
                self.send_400_response("Invalid HTTP request received.")

        def on_headers_complete(self) -> None:
            self._headers_pending = False
            self._header_bytes = 0
            self._disarm()  # headers complete: the request is being answered
            super().on_headers_complete()

        def on_message_complete(self) -> None:
            super().on_message_complete()
            self._headers_pending = True

    return _BoundedHttpTools


def bounded_protocol(max_connections: int, header_seconds: float = HEADER_SECONDS,
                     base: type[asyncio.Protocol] | None = None) -> type[asyncio.Protocol]:
    """uvicorn's HTTP protocol (``base``, by default ``http_protocols()``'s) with a header deadline
    and a connection cap (one class per server)."""
    base = http_protocols()[0] if base is None else base
    bounded = _BoundedH11 if issubclass(base, H11Protocol) else _bounded_httptools(base)
    return type("BoundedProtocol", (bounded,), {"waiting": {}, "max_connections": max_connections,
                                                "header_seconds": header_seconds})


class FloodFilter(logging.Filter):
    """Pass the first record of each kind, then one a ``window`` with a count of the rest.

    A kind is the logger, level and message template (``record.msg``), so the same
    problem with different details counts as one kind.
    """

    def __init__(self, window: float = 10.0, max_kinds: int = 1000) -> None:
        super().__init__()
        self.window = window
        self.max_kinds = max_kinds
        self._seen: dict[tuple[str, int, str], tuple[float, int]] = {}

    def filter(self, record: logging.LogRecord) -> bool:
        key = (record.name, record.levelno, str(record.msg))
        now = time.monotonic()
        last, held = self._seen.get(key, (-float("inf"), 0))
        if now - last < self.window:
            self._seen[key] = (last, held + 1)
            return False
        if len(self._seen) >= self.max_kinds:
            self._seen.clear()
        self._seen[key] = (now, 0)
        if held:
            record.msg = f"{record.msg} (and {held} more like it in the last {self.window:g} s)"
        return True
