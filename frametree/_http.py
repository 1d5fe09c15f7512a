"""What the HTTP clients share: an event of ``GET /events`` (``Event``), a subscription's
stream (``EventStream``), and the one place an error reply becomes the library's exception
(``raise_for``): 404 ``UnknownFrameError``, 409 ``CycleError``, ``FrameHasChildrenError`` or
``NoPathError``, 422 ``SceneError`` (a frame body) or ``TransformError`` (points), anything
else ``FrameTreeError``; each carries ``status`` and ``error`` (the service's code).
``Client``, ``AsyncClient`` and the mirrors import it; it imports none of them.
"""

from __future__ import annotations

import socket
import ssl
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import httpx
import numpy as np

import frametree as ft

from . import _packed
from . import _requests as _r

__all__ = ["Event", "EventStream", "raise_for"]

_transform = _r.transform


@dataclass(frozen=True)
class Event:
    """One committed change, as streamed by ``GET /events``.

    ``id`` is its server-sent event id (``<instance>-<seq>``), for ``events(last_event_id=)``;
    a ``samples`` event (``data["frames"]``, ``data["stamp"]``) is one batch of samples.

    ``kind`` is ``created``, ``replaced``, ``deleted`` or ``reloaded`` (the file was
    edited outside the service); ``transform`` is the frame's new pose in its parent
    (``None`` for ``deleted`` and ``reloaded``); ``source`` says who made the change: the name of
the token that made it, ``local`` (a service without tokens), ``file`` or ``bus``.
    A live frame's ``deleted`` has ``data["live"]``; ``cleared`` says live frames
    (``data["frames"]``) dropped their samples (``data["reason"]``: ``request``, or
    ``jump_back`` just before a batch whose stamps went back).

    Two kinds stand for changes not described one by one, and ask you to read the
    tree again (``needs_resync`` is true): ``bulk``, one commit that changed many
    frames (``data["changes"]``, ``data["counts"]``), and ``resync``, sent when this
    stream fell too far behind and events were dropped for it.
    """

    seq: int
    kind: str
    frame: str | None
    parent: str | None
    transform: ft.Transform | None
    source: str
    data: dict[str, Any] = field(repr=False)
    id: str | None = None

    def samples(self) -> dict[str, tuple[np.ndarray, ft.Transform]]:
        """A ``samples`` event's samples: each frame's stamps ``(N,)`` and transforms (a stack
        of N), from either wire form (``frames`` or ``packed``); ``{}`` for other kinds."""
        if self.kind != "samples":
            return {}
        if "packed" in self.data:
            frames = _packed.decode_frames(self.data["packed"])
        else:
            frames = {name: (np.asarray(b["stamps"], dtype=float), np.asarray(b["dual_quaternions"], dtype=float))
                      for name, b in self.data["frames"].items()}
        return {name: (t, ft.Transform.from_dual_quaternion(dq.reshape(-1, 8))) for name, (t, dq) in frames.items()}

    @property
    def needs_resync(self) -> bool:
        """Whether this event stands for changes it does not list (``bulk``, ``resync``)."""
        return self.kind in ("bulk", "resync")

    @classmethod
    def _from_json(cls, data: dict[str, Any], event_id: str | None = None) -> Event:
        tf = _transform(data["transform"]) if data.get("transform") else None
        return cls(int(data.get("seq", 0)), data["kind"], data.get("frame"), data.get("parent"), tf,
                   data.get("source", "local"), data, event_id)


# --------------------------------------------------------------------------- errors
def _rebuild(cls: type[ft.FrameTreeError], detail: str, **attrs: Any) -> ft.FrameTreeError:
    """An instance of ``cls`` whose message is the service's ``detail``."""
    exc = cls.__new__(cls)
    Exception.__init__(exc, detail)
    for key, value in attrs.items():
        setattr(exc, key, value)
    return exc


def _problems(body: Mapping[str, Any], detail: str) -> list[ft.Problem]:
    out = []
    for p in body.get("problems") or []:
        out.append(ft.Problem(str(p.get("message", "")), frame=p.get("frame"),
                              location=tuple(p.get("location") or ())))
    return out or [ft.Problem(detail)]


def _error_for(status: int, body: Mapping[str, Any]) -> ft.FrameTreeError:
    """The library exception for an error reply (the one place errors are mapped)."""
    code = str(body.get("error", "")) if isinstance(body, Mapping) else ""
    detail = str(body.get("detail", "")) if isinstance(body, Mapping) else ""
    detail = detail or f"HTTP {status}"
    frame = body.get("frame") if isinstance(body, Mapping) else None
    if code == "unknown_frame":
        exc: ft.FrameTreeError = _rebuild(ft.UnknownFrameError, detail, frame=frame)
    elif code == "cycle":
        exc = _rebuild(ft.CycleError, detail, frame=frame, parent=body.get("parent"))
    elif code == "has_children":
        exc = _rebuild(ft.FrameHasChildrenError, detail, frame=frame, children=list(body.get("children") or []))
    elif code == "no_path":
        exc = _rebuild(ft.NoPathError, detail, frame=frame, relative_to=body.get("relative_to"))
    elif code == "duplicate_frame":
        exc = _rebuild(ft.DuplicateFrameError, detail, frame=frame)
    elif code == "extrapolation":
        span, ranges = body.get("data_range"), body.get("ranges")
        exc = _rebuild(ft.ExtrapolationError, detail, kind=body.get("kind"), frame=frame, parent=body.get("parent"),
                       time=body.get("time"), data_range=tuple(span) if span else None,
                       ranges=[(f, p, tuple(r)) for f, p, r in ranges] if ranges else None)
    elif code == "wait_timeout":
        exc = _rebuild(ft.TransformTimeoutError, detail, frame=frame, relative_to=body.get("relative_to"),
                       at=None, timeout=body.get("timeout"), reason=body.get("reason"))
    elif code == "invalid_transform":
        exc = ft.TransformError(detail)
    elif code in ("invalid_frame", "invalid_name", "malformed_json", "invalid_request", "invalid"):
        exc = ft.SceneError(_problems(body, detail))
    elif status == 404:
        exc = _rebuild(ft.UnknownFrameError, detail, frame=frame)
    else:
        exc = ft.FrameTreeError(f"{detail} (HTTP {status})" if code in ("", "internal") else detail)
    exc.status = status  # type: ignore[attr-defined]
    exc.error = code  # type: ignore[attr-defined]
    return exc


def raise_for(response: httpx.Response) -> None:
    if response.is_success:
        return
    try:
        body = response.json()
    except ValueError:
        body = {"detail": response.text[:200]}
    raise _error_for(response.status_code, body if isinstance(body, dict) else {"detail": str(body)})


class EventStream:
    """The events of one ``GET /events`` subscription; iterate, then ``close()``."""

    def __init__(self, url: str, headers: Mapping[str, str], timeout: float | None,
                 last_event_id: str | None = None, packed: bool = False, *,
                 verify: ssl.SSLContext | bool = True) -> None:
        self._closed = False
        sent, params = _r.events_request(headers, last_event_id, packed)
        self._http = httpx.Client(base_url=url, headers=sent, timeout=httpx.Timeout(10.0, read=timeout),
                                  verify=verify)
        try:
            self._response = self._http.send(self._http.build_request("GET", "/events", params=params), stream=True)
        except httpx.HTTPError as exc:
            self._closed = True
            self._http.close()
            raise _r.unreachable(url, exc) from exc
        if not self._response.is_success:
            self._response.read()
            self.close()
            raise_for(self._response)
        self._lines = self._response.iter_lines()
        self._sse = _r.SSE(Event._from_json)

    def __iter__(self) -> Iterator[Event]:
        return self

    def __next__(self) -> Event:
        while True:
            try:
                line = next(self._lines)
            except StopIteration:
                self.close()
                raise
            except httpx.ReadTimeout:
                self.close()  # the stream's position is lost: subscribe again to go on
                raise TimeoutError("no event from the frametree service in time (stream closed)") from None
            except httpx.HTTPError as exc:
                self.close()
                raise ft.FrameTreeError(f"event stream broke: {type(exc).__name__}: {exc}") from exc
            event = self._sse.feed(line)
            if event is not None:
                return event

    def close(self) -> None:
        """End the subscription (from any thread: a read blocked in another one returns)."""
        if not self._closed:
            self._closed = True
            _shut(self._response)
            try:
                self._response.close()
            finally:
                self._http.close()

    def __enter__(self) -> EventStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def take(self, n: int) -> list[Event]:
        """The next ``n`` events (blocking, bounded by the stream's timeout)."""
        return [next(self) for _ in range(n)]


def _shut(response: httpx.Response) -> None:
    """Shut ``response``'s socket down: a thread blocked reading it wakes at once (closing
    it alone leaves that read waiting for the next byte, up to the service's 15 s ping)."""
    stream = response.extensions.get("network_stream")
    sock = stream.get_extra_info("socket") if stream is not None else None
    if sock is not None:
        try:
            sock.shutdown(socket.SHUT_RDWR)
        except OSError:  # closed already
            pass
