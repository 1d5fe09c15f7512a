"""``wait=SECONDS`` on ``GET /pose`` and ``POST /poses``: answered when the data arrives.

A request that cannot be answered yet (an unknown frame, no path, no data at its time)
and asks to wait holds one future in the service's registry of waits (``frametree._wait``)
and awaits it, at most ``wait`` seconds (``MAX_WAIT`` at most). Every committed change is
published through the broker, on the event loop; the ``WaitingBroker`` then notifies the
registry with the tree just changed, which settles the futures of the waits it made
answerable. No loop polls, on either side; a waiting request costs a future, no thread.

The broker also keeps who published each live frame's last samples (``GET /stats``).

A wait that can never succeed (a time older than the history window) is answered at once
with its ``409 extrapolation``; one that runs out of time is ``409 wait_timeout`` (a
``TransformTimeoutError``), whose ``reason`` says what was still missing.
"""

from __future__ import annotations

import asyncio
import functools
from collections.abc import Callable
from typing import Any

import frametree as ft

from .._wait import Wait, Waiters, settle
from .errors import HTTPProblem
from .events import RAW_FRAMES, Broker

__all__ = ["WaitingBroker", "MAX_WAIT", "WAIT_HELP", "answerable"]

#: Longest wait one request may ask for, in seconds (longer ones wait this long).
MAX_WAIT = 60.0
WAIT_HELP = (f"seconds to wait for the data when it cannot be answered yet (at most {MAX_WAIT:g}); "
             "answered as soon as it arrives")


class WaitingBroker(Broker):
    """A ``Broker`` that also answers the pending waits after each ``publish``.

    ``tree`` gives the served tree (``None`` before the service is ready).
    """

    def __init__(self, tree: Callable[[], ft.FrameTree | None], **options: Any) -> None:
        super().__init__(**options)
        self.waiters = Waiters()
        #: Who sent each live frame's last samples (``GET /stats``): ``_publisher``.
        self.publishers: dict[str, str] = {}
        self._tree_of = tree

    def publish(self, events: list[dict[str, Any]]) -> None:
        for event in events:
            if event.get("kind") == "samples" and RAW_FRAMES in event:
                who = _publisher(event)
                self.publishers.update(dict.fromkeys(event[RAW_FRAMES].frames, who))
        super().publish(events)
        tree = self._tree_of()
        if tree is not None:
            self.waiters.notify(tree)


def _seconds(wait: float | None) -> float:
    if wait is None:
        return 0.0
    if not wait >= 0 or wait == float("inf"):  # (NaN too)
        raise HTTPProblem(422, "invalid_request", f"wait: expected a number of seconds >= 0, got {wait!r}")
    return min(float(wait), MAX_WAIT)


async def answerable(broker: Any, tree_of: Callable[[], ft.FrameTree], frames: list[str], relative_to: str,
                     at: Any, wait: float | None) -> ft.FrameTree:
    """The served tree, once each of ``frames`` can be answered in ``relative_to`` at ``at``,
    or at once without ``wait``; ``TransformTimeoutError`` if ``wait`` seconds pass first."""
    seconds = _seconds(wait)
    tree = tree_of()
    if not seconds or not isinstance(broker, WaitingBroker):
        return tree
    loop = asyncio.get_running_loop()
    deadline = loop.time() + seconds
    for frame in frames:
        tree = tree_of()
        if tree.can_transform(frame, relative_to=relative_to, at=at):
            continue
        future: asyncio.Future[Any] = loop.create_future()
        wait_ = Wait(frame, relative_to, at, functools.partial(settle, future))
        if not broker.waiters.add(tree, wait_):
            await future  # (settled already: raises the error of a wait that can never succeed)
            continue
        try:
            async with asyncio.timeout_at(deadline):
                await future
        except TimeoutError:
            if future.cancelled():  # (by the timeout; else it was answered as time ran out)
                reason = broker.waiters.check(tree_of(), wait_).reason
                raise ft.TransformTimeoutError(frame, relative_to, at, seconds, reason) from None
        finally:
            broker.waiters.discard(wait_)
    return tree_of()


def _publisher(event: dict[str, Any]) -> str:
    """Who sent a ``samples`` event: its ``source`` (a token's name, ``local`` or ``bus``), and the
    name its batch gave itself (``POST /samples?source=NAME``) before it when there is one."""
    source, named = str(event.get("source", "local")), event.get("publisher")
    if not named or named == source:
        return source
    return str(named) if source in ("local", "bus") else f"{named} ({source})"
