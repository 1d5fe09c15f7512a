"""Waiting for a pose without polling: the registry of pending waits, and the mirrors' waits.

A wait is an entry in a ``Waiters`` registry: the pose it wants (frame, reference frame,
time) and what to do with the answer (``deliver``). Whoever changes the tree calls
``notify(tree)`` right after the change, holding the lock that guards the tree; the
registry then answers every wait the change made answerable (the pose is computed there,
on the tree just changed, so the answer is the data that woke it) and fails at once
every wait that became hopeless (a time older than the history window). Nothing polls:
a wait costs nothing until an update comes, and no thread of its own.

Waits are grouped by ``(frame, relative_to)`` and kept in time order within a group, so
an update looks at few of them: the group is read from its earliest time on and the read
stops at the first wait that must wait for later data (every later one would too) or
whose path is not there (the same path for all of them).

The mirrors (``Mirror``, ``BusMirror``) get their waits from ``Waiting``: their condition
variable is a ``Changes``, whose ``notify_all`` (called wherever a mirror applies an
update) also notifies its registry and its listeners.
"""

from __future__ import annotations

import asyncio
import bisect
import itertools
import math
import threading
import time
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

import frametree as ft

__all__ = ["Waiters", "Wait", "Changes", "Waiting", "ToLoop", "settle"]

Deliver = Callable[[Any], None]  # called with the Transform, or the FrameTreeError that ends the wait


@dataclass(eq=False)
class Wait:
    """One pending wait: the pose wanted and where its answer goes."""

    frame: str
    relative_to: str
    at: Any
    deliver: Deliver
    key: tuple[float, int] = (0.0, 0)
    done: bool = False
    missing: Any = field(default=None, repr=False)  # the error it would get now, while it waits


def _latest_key(at: Any) -> float:
    """The time a wait's group is ordered by: its latest time (``-inf`` for "the latest")."""
    if at is None:
        return -math.inf
    times = np.asarray(at, dtype=float)
    return float(times.max()) if times.size else -math.inf


class Waiters:
    """The pending waits on one tree; every method is called holding the tree's lock."""

    def __init__(self) -> None:
        self._groups: dict[tuple[str, str], list[tuple[tuple[float, int], Wait]]] = {}
        self._serial = itertools.count()
        # Per group, the time from which no wait can be answered by the tree as it is (a wait
        # there needs later data, or the path is missing: -inf); cleared by every notify.
        self._blocked: dict[tuple[str, str], float] = {}

    def __len__(self) -> int:
        return sum(len(group) for group in self._groups.values())

    def add(self, tree: ft.FrameTree, wait: Wait) -> bool:
        """Answer ``wait`` now if ``tree`` can (or never can); else hold it. Whether it is held.

        A wait at or after its group's blocked time is held without a check: the tree has
        not changed since it was found blocked there (every change is notified).
        """
        name = (wait.frame, wait.relative_to)
        latest = _latest_key(wait.at)
        blocked = self._blocked.get(name)
        if blocked is None or latest < blocked:
            if _try(tree, wait):
                return False
            if _blocks(wait.missing):
                self._blocked[name] = -math.inf if _no_path(wait.missing) else min(latest, blocked or math.inf)
        wait.key = (latest, next(self._serial))
        bisect.insort(self._groups.setdefault(name, []), (wait.key, wait))
        return True

    def discard(self, wait: Wait) -> None:
        """Forget ``wait`` (answered, timed out or cancelled): nothing of it stays behind."""
        wait.done = True
        group = self._groups.get((wait.frame, wait.relative_to))
        if group is None:
            return
        i = bisect.bisect_left(group, (wait.key,))
        if i < len(group) and group[i][1] is wait:
            del group[i]
        if not group:
            del self._groups[(wait.frame, wait.relative_to)]

    def check(self, tree: ft.FrameTree, wait: Wait) -> ft.TransformCheck:
        """Why ``wait`` is still waiting, as of ``tree`` now."""
        return tree.can_transform(wait.frame, relative_to=wait.relative_to, at=wait.at)

    def notify(self, tree: ft.FrameTree) -> None:
        """``tree`` changed: answer (or fail) every wait it made answerable (or hopeless)."""
        loops: dict[asyncio.AbstractEventLoop, list[tuple[asyncio.Future[Any], Any]]] = {}
        self._blocked.clear()
        for name in list(self._groups):
            group = self._groups[name]
            ready, failed, blocked = self._ready(tree, group, loops)
            if blocked is not None:
                self._blocked[name] = blocked
            if ready:
                _answer(tree, name, ready, loops)
            if ready or failed:
                group[:] = [item for item in group if not item[1].done]
                if not group:
                    del self._groups[name]
        for loop, answers in loops.items():
            _to_loop(loop, answers)

    @staticmethod
    def _ready(tree: ft.FrameTree, group: list[tuple[tuple[float, int], Wait]],
               loops: dict[asyncio.AbstractEventLoop, list[tuple[asyncio.Future[Any], Any]]]
               ) -> tuple[list[Wait], int, float | None]:
        """The waits of one group ``tree`` can answer, in time order; how many it failed (the
        hopeless ones, and those found done: cancelled, or ended by their filter); and the
        time from which the group is blocked (``None``: it is not).

        The times one path can answer make one interval: from the first answerable wait
        at a single time, a galloping search finds the last wait inside it, and every
        single-time wait between is answerable without a check of its own.
        """
        ready: list[Wait] = []
        failed = 0
        i, n = 0, len(group)
        while i < n:
            wait = group[i][1]
            if wait.done:
                failed += 1
                i += 1
                continue
            check = tree.can_transform(wait.frame, relative_to=wait.relative_to, at=wait.at)
            if check.never:
                failed += 1
                _deliver(wait, check.error, loops)
            elif not check:
                wait.missing = check.error
                if _blocks(check.error):  # later data, or a path: every later wait of the group needs it too
                    return ready, failed, -math.inf if _no_path(check.error) else group[i][0][0]
            else:
                ready.append(wait)
                if _single(wait.at):
                    last = _last_inside(tree, group, i)
                    for _, other in group[i + 1:last + 1]:
                        if not other.done and (_single(other.at) or tree.can_transform(
                                other.frame, relative_to=other.relative_to, at=other.at)):
                            ready.append(other)
                    i = last
            i += 1
        return ready, failed, None


def _blocks(error: Any) -> bool:
    """Whether a wait kept by ``error`` keeps every later wait of its group (all but a time
    before the data, which a later-stamped wait may not need)."""
    return not (isinstance(error, ft.ExtrapolationError) and error.kind == ft.ExtrapolationError.PAST)


def _no_path(error: Any) -> bool:
    """Whether ``error`` holds every time back (a missing frame or path, no data at all)."""
    return not (isinstance(error, ft.ExtrapolationError) and error.kind == ft.ExtrapolationError.FUTURE)


def _single(at: Any) -> bool:
    return at is not None and np.ndim(at) == 0


def _last_inside(tree: ft.FrameTree, group: list[tuple[tuple[float, int], Wait]], i: int) -> int:
    """The last index from ``i`` on whose time the path of ``group`` can answer (``i``'s can)."""
    wait = group[i][1]

    def inside(k: int) -> bool:
        return bool(tree.can_transform(wait.frame, relative_to=wait.relative_to, at=group[k][0][0]))

    good, step, n = i, 1, len(group)
    while good + step < n and inside(good + step):
        good += step
        step *= 2
    bad = min(good + step, n)  # the first index known to be outside (or the end)
    while bad - good > 1:
        mid = (good + bad) // 2
        good, bad = (mid, bad) if inside(mid) else (good, mid)
    return good


def _answer(tree: ft.FrameTree, path: tuple[str, str], ready: list[Wait],
            loops: dict[asyncio.AbstractEventLoop, list[tuple[asyncio.Future[Any], Any]]]) -> None:
    """Deliver each of ``ready``'s pose: those at a single time from one stacked query."""
    frame, ref = path
    single = [w for w in ready if _single(w.at)]
    if single:
        stack = tree.pose(frame, relative_to=ref, at=np.array([float(w.at) for w in single]))
        for k, wait in enumerate(single):
            _deliver(wait, stack[k], loops)
    for wait in ready:
        if not wait.done:
            _deliver(wait, tree.pose(frame, relative_to=ref, at=wait.at), loops)


def _deliver(wait: Wait, value: Any,
             loops: dict[asyncio.AbstractEventLoop, list[tuple[asyncio.Future[Any], Any]]] | None) -> None:
    """``wait`` is over: hand it ``value`` (an answer for a loop goes into ``loops``, when given,
    to be sent with the others)."""
    wait.done = True
    deliver = wait.deliver
    if loops is not None and isinstance(deliver, ToLoop):
        loops.setdefault(deliver.loop, []).append((deliver.future, value))
    else:
        deliver(value)


def _try(tree: ft.FrameTree, wait: Wait) -> bool:
    """Deliver ``wait``'s pose (or its hopeless error) if ``tree`` can say; whether it did.

    A wait kept waiting holds the error it would get in ``missing``.
    """
    check = tree.can_transform(wait.frame, relative_to=wait.relative_to, at=wait.at)
    if not check and not check.never:
        wait.missing = check.error
        return False
    _deliver(wait, tree.pose(wait.frame, relative_to=wait.relative_to, at=wait.at) if check else check.error, None)
    return True


def settle(future: asyncio.Future[Any], value: Any) -> None:
    """Resolve ``future`` with ``value`` (raise it if it is an error), unless it is done already."""
    if future.done():
        return
    if isinstance(value, BaseException):
        future.set_exception(value)
    else:
        future.set_result(value)


class ToLoop:
    """A ``deliver`` settling ``future`` on ``loop`` from any thread; ``Waiters.notify`` hands
    one update's answers to each loop in one call (one wake-up of the loop, not one per wait)."""

    __slots__ = ("loop", "future")

    def __init__(self, loop: asyncio.AbstractEventLoop, future: asyncio.Future[Any]) -> None:
        self.loop = loop
        self.future = future

    def __call__(self, value: Any) -> None:
        _to_loop(self.loop, [(self.future, value)])


def _to_loop(loop: asyncio.AbstractEventLoop, answers: list[tuple[asyncio.Future[Any], Any]]) -> None:
    try:
        loop.call_soon_threadsafe(_settle_all, answers)
    except RuntimeError:  # the loop is closed: nobody waits any more
        pass


def _settle_all(answers: list[tuple[asyncio.Future[Any], Any]]) -> None:
    for future, value in answers:
        settle(future, value)


class Changes(threading.Condition):
    """A mirror's condition variable: ``notify_all`` (called holding it, after each update)
    also answers the registry's waits and calls the listeners (``listen``)."""

    def __init__(self, lock: threading.Lock, tree: Callable[[], ft.FrameTree]) -> None:
        super().__init__(lock)
        self.waiters = Waiters()
        self._tree = tree
        self._listeners: set[Callable[[], None]] = set()

    def notify_all(self) -> None:
        super().notify_all()
        tree = self._tree()
        self.waiters.notify(tree)
        for listener in list(self._listeners):
            listener()

    def listen(self, listener: Callable[[], None]) -> None:
        """Call ``listener()`` after every update (holding the lock: it must be quick)."""
        self._listeners.add(listener)

    def unlisten(self, listener: Callable[[], None]) -> None:
        self._listeners.discard(listener)


class Waiting:
    """The waits of a mirror: ``can_transform``, ``wait_for_transform`` (blocking, any thread),
    ``wait_for_transform_async`` and ``changes`` (asyncio: nothing blocks the loop, a
    cancelled wait leaves nothing behind) and ``message_filter``.

    The mirror provides ``_lock``, ``_changed`` (a ``Changes`` on it) and ``_tree``.
    """

    _lock: threading.Lock
    _changed: Changes
    _tree: ft.FrameTree
    seq: int

    def can_transform(self, frame: str, *, relative_to: str, at: Any = None) -> ft.TransformCheck:
        """``FrameTree.can_transform`` on the mirrored tree: whether a pose can be answered now, and why not."""
        with self._lock:
            return self._tree.can_transform(frame, relative_to=relative_to, at=at)

    def wait_for_transform(self, frame: str, *, relative_to: str, at: Any = None,
                           timeout: float | None = 10.0) -> ft.Transform:
        """The pose of ``frame`` in ``relative_to`` at ``at``, as soon as the mirror can answer it.

        Blocks the calling thread (woken by the update that makes it answerable, never
        polling) for at most ``timeout`` seconds (``None``: as long as it takes).

        Raises
        ------
        TransformTimeoutError
            ``timeout`` passed first; it says what was still missing.
        ExtrapolationError
            At once, when no update can help: ``at`` is older than the history window.
        """
        deadline = math.inf if timeout is None else time.monotonic() + timeout
        with self._changed:
            while True:
                check = self._tree.can_transform(frame, relative_to=relative_to, at=at)
                if check:
                    return self._tree.pose(frame, relative_to=relative_to, at=at)
                if check.never:
                    raise check.error  # type: ignore[misc]
                left = deadline - time.monotonic()
                if left <= 0:
                    raise ft.TransformTimeoutError(frame, relative_to, at, timeout or 0.0, check.reason)
                self._changed.wait(None if left == math.inf else left)

    async def wait_for_transform_async(self, frame: str, *, relative_to: str, at: Any = None,
                                       timeout: float | None = 10.0) -> ft.Transform:
        """``wait_for_transform`` for asyncio: the same answer and errors; the loop is never
        blocked (the wait is a future, settled by the mirror's update), and a cancelled
        or timed-out wait leaves nothing behind."""
        loop = asyncio.get_running_loop()
        future: asyncio.Future[Any] = loop.create_future()
        wait = Wait(frame, relative_to, at, ToLoop(loop, future))
        with self._lock:  # (held by the mirror only for in-memory changes: microseconds)
            held = self._changed.waiters.add(self._tree, wait)
        try:
            async with asyncio.timeout(timeout):
                return cast(ft.Transform, await future)
        except TimeoutError:
            if future.done() and not future.cancelled():  # answered as time ran out
                return cast(ft.Transform, future.result())
            raise ft.TransformTimeoutError(frame, relative_to, at, timeout or 0.0, self._reason(wait)) from None
        finally:
            if held and not wait.done:  # (an answered wait is gone already: no lock to take)
                with self._lock:
                    self._changed.waiters.discard(wait)

    def _reason(self, wait: Wait) -> str:
        """Why ``wait`` is still waiting: as of now if the lock is free, else as of the last update."""
        if self._lock.acquire(blocking=False):
            try:
                return self._changed.waiters.check(self._tree, wait).reason
            finally:
                self._lock.release()
        return str(wait.missing)

    def pending_waits(self) -> int:
        """How many asynchronous waits (``wait_for_transform_async``, message filters) are pending."""
        with self._lock:
            return len(self._changed.waiters)

    async def changes(self) -> AsyncIterator[int]:
        """``async for seq in mirror.changes()``: the mirror's ``seq`` after each update (updates
        that come faster than they are read are seen once, as the latest); ends when the
        loop cancels it, leaving nothing behind."""
        loop = asyncio.get_running_loop()
        woken = asyncio.Event()

        def listener() -> None:
            try:
                loop.call_soon_threadsafe(woken.set)
            except RuntimeError:
                pass

        self._changed.listen(listener)
        try:
            while True:
                await woken.wait()
                woken.clear()
                yield self.seq
        finally:
            self._changed.unlisten(listener)

    async def aclose(self) -> None:
        """``close()`` in a worker thread (it joins the mirror's own thread): the loop goes on."""
        await asyncio.to_thread(self.close)  # type: ignore[attr-defined]

    async def __aenter__(self) -> Waiting:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    def message_filter(self, target: str, **options: Any) -> Any:
        """A ``MessageFilter`` on this mirror: stamped items released with their pose in ``target``."""
        from ._filter import MessageFilter
        return MessageFilter(self, target, **options)
