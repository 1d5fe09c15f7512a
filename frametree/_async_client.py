"""``AsyncClient``: the ``Client`` for asyncio, on ``httpx.AsyncClient``.

The same methods, answers and errors as ``Client`` (the requests and the reading of the
replies are shared: ``frametree._requests``), each a coroutine; ``events()`` is an async
iterator. Nothing blocks the event loop: a mirror is made and closed in a worker thread
(``await client.mirror()``, ``await mirror.aclose()``), and its waits are awaited
(``await mirror.wait_for_transform_async(...)``, ``async for seq in mirror.changes()``)::

    async with frametree.AsyncClient("http://127.0.0.1:8000") as client:
        tf = await client.pose("arm", "base", at=12.5, wait=2.0)
        async with client.events() as events:
            async for event in events:
                print(event.kind, event.frame)
"""

from __future__ import annotations

import asyncio
import ssl
from collections.abc import AsyncIterator, Iterable, Mapping, Sequence
from typing import Any, TypeVar

import httpx
import numpy as np

import frametree as ft

from . import _requests as _r
from ._client import Client, FrameInfo
from ._http import Event, raise_for

T = TypeVar("T")

__all__ = ["AsyncClient", "AsyncEventStream"]


class AsyncClient:
    """A frametree service at ``url``, for asyncio: ``Client``'s methods as coroutines.

    Parameters
    ----------
    url, token, timeout, verify, cert
        As for ``Client``.
    """

    def __init__(self, url: str, token: str | None = None, *, timeout: float = 30.0,
                 verify: _r.Verify = True, cert: _r.ClientCert | None = None) -> None:
        self.url = url.rstrip("/")
        self._headers = {"Authorization": f"Bearer {token}"} if token else {}
        self._timeout = timeout
        self._verify = _r.tls_context(self.url, verify, cert)
        self._http = httpx.AsyncClient(base_url=self.url, headers=self._headers, timeout=timeout,
                                       verify=self._verify)

    async def aclose(self) -> None:
        """Close the connection pool."""
        await self._http.aclose()

    async def __aenter__(self) -> AsyncClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    def __repr__(self) -> str:
        return f"AsyncClient({self.url!r})"

    async def _run(self, call: _r.Call[T]) -> T:
        try:
            response = await self._http.request(call.method, call.path, **call.kwargs)
        except httpx.HTTPError as exc:
            raise _r.unreachable(self.url, exc) from exc
        raise_for(response)
        return call.read(response)

    # ------------------------------------------------------------------ reads
    async def health(self) -> dict[str, Any]:
        """``Client.health``."""
        return await self._run(_r.health())

    async def frames(self) -> dict[str, str | None]:
        """``Client.frames``."""
        return await self._run(_r.frames())

    async def frame(self, name: str) -> FrameInfo:
        """``Client.frame``."""
        return await self._run(_r.frame(name, FrameInfo._from_json))

    async def contains(self, name: str) -> bool:
        """Whether the service holds frame ``name`` (``name in client`` of ``Client``)."""
        try:
            await self.frame(name)
        except ft.UnknownFrameError:
            return False
        return True

    async def pose_report(self, frame: str, relative_to: str, at: float | None = None, *,
                          wait: float | None = None) -> dict[str, Any]:
        """``Client.pose_report`` (``wait``: answered when the data arrives)."""
        return await self._run(_r.pose_report(frame, relative_to, at, wait, self._timeout))

    async def pose(self, frame: str, relative_to: str, at: Any = None, *, wait: float | None = None) -> ft.Transform:
        """``Client.pose``."""
        return await self._run(_r.pose(frame, relative_to, at, wait, self._timeout))

    async def poses(self, frames: Sequence[str], relative_to: str, at: Any = None, *,
                    wait: float | None = None) -> ft.Transform | list[ft.Transform]:
        """``Client.poses``."""
        return await self._run(_r.poses(frames, relative_to, at, wait, self._timeout))

    async def snapshot(self) -> dict[str, Any]:
        """``Client.snapshot``."""
        return await self._run(_r.snapshot())

    async def transform_points(self, points: Any, from_frame: str, to_frame: str) -> np.ndarray:
        """``Client.transform_points``."""
        return await self._run(_r.transform_points(points, from_frame, to_frame))

    async def scene_text(self) -> str:
        """``Client.scene_text``."""
        return await self._run(_r.scene_text())

    async def stats(self) -> dict[str, Any]:
        """``Client.stats``."""
        return await self._run(_r.stats())

    # ------------------------------------------------------------------ writes
    async def set_frame(self, name: str, parent: str | None = None, transform: ft.Transform | None = None,
                        metadata: Mapping[str, Any] | None = None, **pose_form: Any) -> FrameInfo:
        """``Client.set_frame``."""
        return await self._run(_r.set_frame(name, parent, transform, metadata, pose_form, FrameInfo._from_json))

    async def add_samples(self, samples: Any = (), *, declare: Any = (), source: str | None = None) -> dict[str, Any]:
        """``Client.add_samples``."""
        return await self._run(_r.add_samples(samples, declare, source))

    async def clear_samples(self, frame: str | Iterable[str] | None = None) -> dict[str, Any]:
        """``Client.clear_samples``."""
        return await self._run(_r.clear_samples(frame))

    sample_list = staticmethod(Client.sample_list)

    async def joints(self) -> dict[str, Any]:
        """``Client.joints``."""
        return await self._run(_r.joints())

    async def set_joints(self, positions: Mapping[str, float], *, clamp: bool = False) -> dict[str, Any]:
        """``Client.set_joints``."""
        return await self._run(_r.set_joints(positions, clamp))

    async def remove_frame(self, name: str, *, children: str = "refuse") -> None:
        """``Client.remove_frame``."""
        await self._run(_r.remove_frame(name, children))

    # ------------------------------------------------------------------ following
    async def mirror(self, *, timeout: float = 10.0) -> Any:
        """A ``Mirror`` of the served tree, ready when this returns (made in a worker thread:
        reading the snapshot does not block the loop). Its queries are in memory; await its
        ``wait_for_transform_async`` and ``changes``; ``await mirror.aclose()`` when done."""
        from ._mirror import Mirror
        return await asyncio.to_thread(Mirror, self.url, self._headers, timeout=timeout, verify=self._verify)

    def events(self, *, timeout: float | None = None, last_event_id: str | None = None,
               packed: bool = False) -> AsyncEventStream:
        """``Client.events`` as an async iterator (``async with client.events() as s: async for e in s``);
        subscribed on entering (or on the first ``__anext__``)."""
        return AsyncEventStream(self.url, self._headers, timeout, last_event_id, packed, verify=self._verify)


class AsyncEventStream:
    """The events of one ``GET /events`` subscription, for ``async for``; ``aclose()`` when done
    (or use ``async with``). A cancelled reader's stream is closed with it."""

    def __init__(self, url: str, headers: Mapping[str, str], timeout: float | None,
                 last_event_id: str | None = None, packed: bool = False, *,
                 verify: ssl.SSLContext | bool = True) -> None:
        self.url = url
        sent, self._params = _r.events_request(headers, last_event_id, packed)
        self._http = httpx.AsyncClient(base_url=url, headers=sent, timeout=httpx.Timeout(10.0, read=timeout),
                                       verify=verify)
        self._response: httpx.Response | None = None
        self._lines: AsyncIterator[str] | None = None
        self._sse = _r.SSE(Event._from_json)
        self._closed = False

    async def _open(self) -> None:
        try:
            request = self._http.build_request("GET", "/events", params=self._params)
            self._response = await self._http.send(request, stream=True)
        except httpx.HTTPError as exc:
            await self.aclose()
            raise _r.unreachable(self.url, exc) from exc
        if not self._response.is_success:
            await self._response.aread()
            await self.aclose()
            raise_for(self._response)
        self._lines = self._response.aiter_lines()

    async def __aenter__(self) -> AsyncEventStream:
        if self._lines is None:
            await self._open()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    def __aiter__(self) -> AsyncEventStream:
        return self

    async def __anext__(self) -> Event:
        if self._closed:
            raise StopAsyncIteration
        try:
            if self._lines is None:
                await self._open()
            assert self._lines is not None
            while True:
                try:
                    line = await self._lines.__anext__()
                except StopAsyncIteration:
                    await self.aclose()
                    raise
                except httpx.ReadTimeout:
                    await self.aclose()
                    raise TimeoutError("no event from the frametree service in time (stream closed)") from None
                except httpx.HTTPError as exc:
                    await self.aclose()
                    raise ft.FrameTreeError(f"event stream broke: {type(exc).__name__}: {exc}") from exc
                event = self._sse.feed(line)
                if event is not None:
                    return event
        except asyncio.CancelledError:
            await asyncio.shield(self.aclose())
            raise

    async def aclose(self) -> None:
        """End the subscription."""
        if not self._closed:
            self._closed = True
            try:
                if self._response is not None:
                    await self._response.aclose()
            finally:
                await self._http.aclose()
