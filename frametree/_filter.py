"""``MessageFilter``: stamped items released with their pose as soon as a mirror can answer it
(tf2's ``MessageFilter``, which Python's tf2 lacks).

Hand the filter stamped items (a camera image: its frame, its stamp, any payload) and a
target frame. Each item is a wait in the mirror's registry (``frametree._wait``): the
update that makes its pose answerable releases it, with ``pose`` (``tf_target_frame`` at
its stamp), in the order items can be answered (for one frame, stamp order). An item
that cannot be answered is dropped, with the reason:

* its stamp is older than the mirror's history window keeps (at once: no sample can
  come for it);
* it waited longer than ``timeout`` (the reason says what was still missing);
* the queue was full: at most ``queue_size`` items wait, and a new one pushes the oldest
  out (tf2's rule: the newest data is the one worth waiting for).

Items come back through ``callback`` (and ``dropped``), called on one thread of the
filter's own, in order, never holding the mirror's lock (a callback may query the mirror),
or, without callbacks, through ``async for item in filter`` in the event loop the filter
was made in. No thread, task or timer is made per item: one timer covers the earliest
deadline.
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import frametree as ft

from ._wait import Wait

__all__ = ["MessageFilter", "Stamped"]


@dataclass(frozen=True)
class Stamped:
    """An item back from a ``MessageFilter``: released with its ``pose``, or dropped with its ``reason``.

    ``pose`` is ``tf_target_frame`` at ``stamp`` (``None`` when dropped); ``reason`` is
    empty when released, else why it was dropped (``error`` is then the error, a
    ``FrameTreeError``: ``TransformTimeoutError`` for a timeout).
    """

    frame: str
    stamp: float
    payload: Any
    pose: ft.Transform | None = None
    reason: str = ""
    error: ft.FrameTreeError | None = None

    @property
    def dropped(self) -> bool:
        return self.pose is None


@dataclass(eq=False)
class _Item(Wait):
    """A filter's wait: the item's payload, its deadline, whether the filter holds it."""

    data: Any = None
    deadline: float = float("inf")
    held: bool = False


class MessageFilter:
    """Release stamped items with their pose in ``target`` as soon as ``mirror`` can answer it.

    Parameters
    ----------
    mirror : Mirror or BusMirror
        The tree the poses come from.
    target : str
        The frame every pose is expressed in.
    queue_size : int
        Most items waiting at once; a new one beyond drops the oldest ("queue full").
    timeout : float, optional
        Seconds an item may wait before it is dropped (``None``: as long as it takes).
    callback, dropped : callable, optional
        ``callback(item)`` for each released ``Stamped``, ``dropped(item)`` for each dropped
        one (none: dropped items are not reported), called on the filter's one thread.
        Without ``callback``, read the items with ``async for`` (make the filter in the
        running loop then).
    """

    def __init__(self, mirror: Any, target: str, *, queue_size: int = 1000, timeout: float | None = None,
                 callback: Callable[[Stamped], Any] | None = None,
                 dropped: Callable[[Stamped], Any] | None = None) -> None:
        if not isinstance(queue_size, int) or queue_size < 1:
            raise ft.FrameTreeError(f"queue_size: expected a whole number of items >= 1, got {queue_size!r}")
        if timeout is not None and not timeout > 0:
            raise ft.FrameTreeError(f"timeout: expected seconds > 0 (or None), got {timeout!r}")
        self.target = target
        self.queue_size = queue_size
        self.timeout = timeout
        self._mirror = mirror
        self._pending: deque[_Item] = deque()  # in arrival order (done ones are skipped)
        self._waiting = 0
        self._out: deque[Stamped] = deque()
        self._closed = False
        self._callback, self._dropped = callback, dropped
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._woken = threading.Condition()
        self._ready: asyncio.Event | None = None
        self._timer: asyncio.TimerHandle | None = None
        self._arming = False  # a _rearm is scheduled on the loop
        if callback is None:
            try:
                self._loop = asyncio.get_running_loop()
            except RuntimeError:
                raise ft.FrameTreeError("MessageFilter: give a callback, or make the filter in a running "
                                        "event loop to read it with async for") from None
            self._ready = asyncio.Event()
            self._signalled = False
        else:
            self._thread = threading.Thread(target=self._dispatch, name="frametree-filter", daemon=True)
            self._thread.start()

    def __len__(self) -> int:
        """How many items wait."""
        return self._waiting

    # ------------------------------------------------------------------ in
    def add(self, frame: str, stamp: float, payload: Any = None) -> None:
        """Hand over one item: ``payload`` seen in ``frame`` at ``stamp`` (seconds)."""
        if self._closed:
            raise ft.FrameTreeError("MessageFilter: add after close")
        deadline = time.monotonic() + self.timeout if self.timeout is not None else float("inf")
        item = _Item(frame, self.target, float(stamp), _no_deliver, data=payload, deadline=deadline)
        item.deliver = lambda value: self._delivered(item, value)
        mirror = self._mirror
        with mirror._lock:
            self._expire_locked(time.monotonic())
            while self._waiting >= self.queue_size:
                oldest = self._oldest()
                mirror._changed.waiters.discard(oldest)
                self._waiting -= 1
                self._emit(Stamped(oldest.frame, float(oldest.at), oldest.data, reason=(
                    f"the filter's queue is full ({self.queue_size} items waiting): the oldest goes first")))
            if mirror._changed.waiters.add(mirror._tree, item):
                item.held = True
                self._pending.append(item)
                self._waiting += 1
        self._arm()

    def _oldest(self) -> _Item:
        while self._pending[0].done:
            self._pending.popleft()
        return self._pending.popleft()

    def _delivered(self, item: _Item, value: Any) -> None:
        """The registry's answer for ``item`` (the mirror's lock held): its pose, or why never."""
        if item.held:
            self._waiting -= 1
        if isinstance(value, ft.Transform):
            self._emit(Stamped(item.frame, float(item.at), item.data, pose=value))
        else:
            self._emit(Stamped(item.frame, float(item.at), item.data, reason=str(value), error=value))

    # ------------------------------------------------------------------ out
    def _emit(self, item: Stamped) -> None:
        """Queue ``item`` for the reader (any thread; the mirror's lock may be held)."""
        if item.dropped and self._callback is not None and self._dropped is None:
            return
        self._out.append(item)
        if self._loop is not None:
            if not self._signalled:
                self._signalled = True
                try:
                    self._loop.call_soon_threadsafe(self._wake)
                except RuntimeError:  # the loop is closed
                    pass
        else:
            with self._woken:
                self._woken.notify()

    def _wake(self) -> None:
        self._signalled = False
        assert self._ready is not None
        self._ready.set()

    def _dispatch(self) -> None:
        """The filter's one thread: callbacks in order, outside the mirror's lock; timeouts."""
        while True:
            left = self._until_deadline()  # (the mirror's lock, then this one: never both at once)
            with self._woken:
                if not self._out and not self._closed:
                    self._woken.wait(left)
                if self._closed and not self._out:
                    return
            self._expire(time.monotonic())
            while self._out:
                item = self._out.popleft()
                handler = self._dropped if item.dropped else self._callback
                if handler is not None:
                    handler(item)

    def __aiter__(self) -> MessageFilter:
        return self

    async def __anext__(self) -> Stamped:
        """The next released or dropped item (``async for``); ends once the filter is closed."""
        assert self._ready is not None
        while not self._out:
            if self._closed:
                raise StopAsyncIteration
            self._ready.clear()
            if self._out:
                break
            await self._ready.wait()
        return self._out.popleft()

    # ------------------------------------------------------------------ timeouts
    def _until_deadline(self) -> float | None:
        """Seconds to the earliest deadline (``None``: no item has one)."""
        if self.timeout is None:
            return None
        with self._mirror._lock:
            while self._pending and self._pending[0].done:
                self._pending.popleft()
            return max(0.0, self._pending[0].deadline - time.monotonic()) if self._pending else None

    def _arm(self) -> None:
        """Make sure a timer covers the earliest deadline (async mode; the thread does its own)."""
        if self.timeout is None:
            return
        if self._loop is None:
            with self._woken:
                self._woken.notify()
            return
        if self._timer is None and not self._arming:
            self._arming = True
            self._loop.call_soon_threadsafe(self._rearm)

    def _rearm(self) -> None:
        """(On the loop.) Drop what timed out; one timer for the next deadline, replacing any other."""
        self._arming = False
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        self._expire(time.monotonic())
        left = self._until_deadline()
        if left is not None and not self._closed:
            self._timer = self._loop.call_later(left, self._rearm)  # type: ignore[union-attr]

    def _expire(self, now: float) -> None:
        with self._mirror._lock:
            self._expire_locked(now)

    def _expire_locked(self, now: float) -> None:
        """Drop every waiting item whose deadline passed, saying what it still missed."""
        waiters, tree = self._mirror._changed.waiters, self._mirror._tree
        while self._pending and (self._pending[0].done or self._pending[0].deadline <= now):
            item = self._pending.popleft()
            if item.done:
                continue
            reason = waiters.check(tree, item).reason
            waiters.discard(item)
            self._waiting -= 1
            error = ft.TransformTimeoutError(item.frame, self.target, item.at, self.timeout or 0.0, reason)
            self._emit(Stamped(item.frame, float(item.at), item.data, reason=str(error), error=error))

    # ------------------------------------------------------------------ end
    def close(self) -> None:
        """Stop: the waiting items are forgotten (not reported); ``async for`` ends."""
        with self._mirror._lock:
            self._closed = True
            for item in self._pending:
                if not item.done:
                    self._mirror._changed.waiters.discard(item)
            self._pending.clear()
            self._waiting = 0
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        if self._loop is not None:
            try:
                self._loop.call_soon_threadsafe(self._wake)
            except RuntimeError:
                pass
        if self._thread is not None:
            with self._woken:
                self._woken.notify()
            if threading.current_thread() is not self._thread:
                self._thread.join()

    def __enter__(self) -> MessageFilter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _no_deliver(value: Any) -> None:  # (replaced by each item's own before it is registered)
    raise AssertionError("an item's deliver is set before it is registered")
