"""``MessageFilter`` (tf2's): stamped items released with their pose as a real service's mirror
can answer, in stamp order, or dropped with their reason; poses against 4x4 oracles."""

from __future__ import annotations

import asyncio
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from service_helpers import wait_until
from test_wait import along, oracle

import frametree as ft


_names = iter(f"cam{k}" for k in range(1000))


@pytest.fixture
def cam(server) -> str:
    name = next(_names)
    with ft.Client(server.url) as c:
        c.add_samples(declare=[{"frame": name, "parent": "scene", "interpolation": "linear"}])
    return name


def test_ten_thousand_items_come_back_in_stamp_order_while_samples_stream_in(server, cam) -> None:
    stamps = np.linspace(0.05, 9.95, 10_000)
    chunks = np.array_split(np.arange(len(stamps)), 100)
    with ft.Client(server.url) as c, c.mirror() as m:
        async def main() -> tuple[list[ft.Stamped], int, int]:
            loop = asyncio.get_running_loop()
            pool = ThreadPoolExecutor(1)  # the publisher's one thread, started before counting
            await loop.run_in_executor(pool, int)
            before = threading.active_count()
            f = m.message_filter("scene", queue_size=len(stamps))  # the camera in the scene
            f_out: list[ft.Stamped] = []

            async def publish() -> None:  # a batch of 10 samples every few ms, 0.1 s of data each
                for k in range(100):
                    times = np.linspace(k / 10, (k + 1) / 10, 10, endpoint=False)
                    await loop.run_in_executor(pool, c.add_samples, c.sample_list(cam, along(times), times))
                await loop.run_in_executor(pool, c.add_samples, c.sample_list(cam, along(10.0), 10.0))

            async def feed() -> None:  # the camera's images, 100 at a time, as the data comes
                for chunk in chunks:
                    for i in chunk:
                        f.add(cam, stamps[i], payload=int(i))
                    await asyncio.sleep(0.002)

            publisher, feeder = asyncio.create_task(publish()), asyncio.create_task(feed())
            during = 0
            async for item in f:
                f_out.append(item)
                during = max(during, threading.active_count())
                if len(f_out) == len(stamps):
                    break
            await asyncio.gather(publisher, feeder)
            f.close()
            pool.shutdown()
            return f_out, before, during

        out, before, during = asyncio.run(main())
        assert m.pending_waits() == 0
    assert [item.reason for item in out if item.dropped] == []
    assert [item.payload for item in out] == list(range(len(stamps)))  # stamp order
    assert during == before  # no thread per item, nor per filter
    for item in out[::97]:
        np.testing.assert_allclose(item.pose.as_matrix(), oracle(item.stamp), atol=1e-9)


def test_a_full_queue_drops_the_oldest_with_the_reason(server, cam) -> None:
    released: list[ft.Stamped] = []
    dropped: list[ft.Stamped] = []
    with ft.Client(server.url) as c, c.mirror() as m:
        with m.message_filter("scene", queue_size=5, callback=released.append, dropped=dropped.append) as f:
            for k in range(8):
                f.add(cam, 1.0 + k / 10, payload=k)
            assert len(f) == 5 and m.pending_waits() == 5
            c.add_samples(c.sample_list(cam, along([1.0, 2.0]), [1.0, 2.0]))
            wait_until(lambda: len(released) == 5)
        assert m.pending_waits() == 0
    assert [d.payload for d in dropped] == [0, 1, 2]
    assert {d.reason for d in dropped} == {"the filter's queue is full (5 items waiting): the oldest goes first"}
    assert [r.payload for r in released] == [3, 4, 5, 6, 7]
    for r in released:
        np.testing.assert_allclose(r.pose.as_matrix(), oracle(r.stamp), atol=1e-9)


def test_items_too_old_or_waiting_too_long_are_dropped_with_their_reason(server, cam) -> None:
    dropped: list[ft.Stamped] = []
    released: list[ft.Stamped] = []
    with ft.Client(server.url) as c, c.mirror() as m:
        m.wait(c.add_samples(c.sample_list(cam, along([20.0, 21.0]), [20.0, 21.0]))["seq"])
        with m.message_filter("scene", timeout=0.2, callback=released.append, dropped=dropped.append) as f:
            f.add(cam, 5.0, "old")  # older than the 10 s window before t=21: at once
            f.add(cam, 25.0, "late")  # waits 0.2 s for data that does not come
            f.add(cam, 20.5, "now")
            threads = threading.active_count()
            wait_until(lambda: len(dropped) == 2)
            assert threading.active_count() == threads
    assert [r.payload for r in released] == ["now"]
    old, late = dropped
    assert old.payload == "old" and "can never be answered" in old.reason
    assert isinstance(old.error, ft.ExtrapolationError)
    assert late.payload == "late" and isinstance(late.error, ft.TransformTimeoutError)
    assert late.reason.startswith(f"waited 0.2 s for the pose of {cam!r} in 'scene' at t=25.0, gave up: ")
    assert late.reason.endswith("its data runs from t=20.0 to t=21.0; extrapolation into the future")


def test_a_callback_may_query_the_mirror(server, cam) -> None:
    """The callbacks run outside the mirror's lock (tf2's waitForTransform-in-a-filter deadlock)."""
    seen: list[np.ndarray] = []
    with ft.Client(server.url) as c, c.mirror() as m:
        def on_item(item: ft.Stamped) -> None:
            seen.append(m.pose(cam, relative_to="scene", at=item.stamp).as_matrix())

        with m.message_filter("scene", callback=on_item) as f:
            f.add(cam, 1.5)
            c.add_samples(c.sample_list(cam, along([1.0, 2.0]), [1.0, 2.0]))
            wait_until(lambda: seen)
    np.testing.assert_allclose(seen[0], oracle(1.5), atol=1e-9)


def test_a_filter_needs_a_callback_or_a_loop(server) -> None:
    with ft.Client(server.url) as c, c.mirror() as m:
        with pytest.raises(ft.FrameTreeError, match="give a callback, or make the filter in a running event loop"):
            m.message_filter("scene")
        with pytest.raises(ft.FrameTreeError, match="queue_size: expected a whole number"):
            m.message_filter("scene", queue_size=0, callback=print)


def test_async_timeouts_drop_with_the_reason_and_leave_no_timer(server, cam) -> None:
    with ft.Client(server.url) as c, c.mirror() as m:
        async def main() -> list[ft.Stamped]:
            f = m.message_filter("scene", timeout=0.2)
            for k in range(50):  # two waves of items, none of which the data will reach
                f.add(cam, 1.0 + k, payload=k)
            await asyncio.sleep(0.1)
            for k in range(50, 100):
                f.add(cam, 1.0 + k, payload=k)
            out = [await f.__anext__() for _ in range(100)]
            assert f._timer is None and len(f) == 0 and m.pending_waits() == 0
            f.close()
            assert [item async for item in f] == []
            return out

        out = asyncio.run(main())
    assert [item.payload for item in out] == list(range(100))
    assert all(isinstance(item.error, ft.TransformTimeoutError) and "holds no samples yet" in item.reason
               for item in out)
