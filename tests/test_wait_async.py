"""asyncio: ``frametree.AsyncClient``, a mirror used from a running loop, cancellation leaving nothing.

A real service on loopback; poses are checked against 4x4 matrices written out by hand.
"""

from __future__ import annotations

import asyncio
import math
import threading
from collections.abc import Iterator

import numpy as np
import pytest
from oracles import homogeneous, ry
from service_helpers import SEED_SCENE, ServiceProcess, wait_until
from test_wait import LONG, along, oracle

import frametree as ft

#: The seed scene's prop in the scene: 30 degrees about y, then 100 cm up in the container.
PROP = homogeneous(ry(math.radians(30)), np.zeros(3)) @ homogeneous(np.eye(3), np.array([0.0, 0.0, 100.0]))


@pytest.fixture
def service(tmp_path) -> Iterator[ServiceProcess]:
    scene = tmp_path / "scene.yaml"
    scene.write_text(SEED_SCENE)
    with ServiceProcess(scene) as svc:
        yield svc


def run(coroutine) -> object:
    """Run ``coroutine`` on a new loop; it must leave no task behind."""
    async def checked():
        try:
            return await coroutine
        finally:
            assert asyncio.all_tasks() == {asyncio.current_task()}
    return asyncio.run(checked())


def test_the_async_client_has_the_clients_methods_and_answers(service) -> None:
    sync_names = {n for n in dir(ft.Client) if not n.startswith("_")}
    async_names = {n for n in dir(ft.AsyncClient) if not n.startswith("_")}
    assert sync_names - async_names == {"close"} and async_names - sync_names == {"aclose", "contains"}
    assert ft.Client.__doc__ and all(getattr(ft.AsyncClient, n).__doc__ for n in async_names)

    async def main() -> None:
        async with ft.AsyncClient(service.url) as c:
            assert (await c.health())["status"] == "ok"
            assert await c.frames() == {"scene": None, "container": "scene", "prop": "container"}
            assert (await c.frame("prop")).metadata == {"mesh": "prop.obj"}
            assert await c.contains("prop") and not await c.contains("ghost")
            np.testing.assert_allclose((await c.pose("prop", "scene")).as_matrix(), PROP, atol=1e-9)
            np.testing.assert_allclose(await c.transform_points([0, 0, 0], "prop", "scene"), PROP[:3, 3], atol=1e-9)
            assert "prop" in await c.scene_text()
            info = await c.set_frame("tool", parent="prop", translation=[1, 2, 3])
            assert info.created and info.parent == "prop"
            with pytest.raises(ft.UnknownFrameError, match="ghost"):
                await c.pose("ghost", "scene")
            await c.add_samples(declare=[{"frame": "arm", "parent": "scene", "interpolation": "linear"}])
            waiting = asyncio.create_task(c.poses(["arm"], "scene", at=[1.0, 1.5], wait=LONG))
            await asyncio.sleep(0.2)
            await c.add_samples(c.sample_list("arm", along([1.0, 2.0]), [1.0, 2.0]))
            (got,) = await waiting
            np.testing.assert_allclose(got.as_matrix(), [oracle(1.0), oracle(1.5)], atol=1e-12)
            with pytest.raises(ft.TransformTimeoutError, match="after its last sample"):
                await c.pose("arm", "scene", at=3.0, wait=0.2)
            await c.remove_frame("tool")
            assert not await c.contains("tool")

    run(main())


def test_async_events_and_a_cancelled_reader_leave_nothing(service) -> None:
    async def main() -> None:
        async with ft.AsyncClient(service.url) as c:
            async with c.events() as events:
                await c.set_frame("tool", parent="prop", translation=[1, 2, 3])
                event = await events.__anext__()
                assert (event.kind, event.frame, event.parent) == ("created", "tool", "prop")
                np.testing.assert_allclose(event.transform.translation, [1, 2, 3])
            seen: list[ft._client.Event] = []

            async def read() -> None:
                async for e in c.events():
                    seen.append(e)

            reader = asyncio.create_task(read())
            await asyncio.sleep(0.3)
            await c.set_frame("tool", parent="prop", translation=[4, 5, 6])
            while not seen:
                await asyncio.sleep(0.01)
            reader.cancel()
            with pytest.raises(asyncio.CancelledError):
                await reader
            assert seen[0].kind == "replaced"

    run(main())


def test_a_mirror_from_a_running_loop_waits_follows_and_closes(service) -> None:
    before = {t.ident for t in threading.enumerate()}

    async def main() -> None:
        async with ft.AsyncClient(service.url) as c:
            await c.add_samples(declare=[{"frame": "arm", "parent": "scene", "interpolation": "linear"}])
            async with await c.mirror() as m:
                seqs: list[int] = []

                async def follow() -> None:
                    async for seq in m.changes():
                        seqs.append(seq)

                follower = asyncio.create_task(follow())
                waiting = asyncio.create_task(m.wait_for_transform_async("arm", relative_to="scene", at=1.5,
                                                                         timeout=LONG))
                ticks = 0

                async def tick() -> None:  # the loop stays free while the wait is pending
                    nonlocal ticks
                    while not waiting.done():
                        ticks += 1
                        await asyncio.sleep(0.01)

                ticker = asyncio.create_task(tick())
                reply = await c.add_samples(c.sample_list("arm", along([1.0, 2.0]), [1.0, 2.0]))
                np.testing.assert_allclose((await waiting).as_matrix(), oracle(1.5), atol=1e-12)
                await ticker
                assert ticks > 0
                while not seqs or seqs[-1] < reply["seq"]:
                    await asyncio.sleep(0.01)
                follower.cancel()
                await asyncio.gather(follower, return_exceptions=True)
                with pytest.raises(ft.TransformTimeoutError, match="gave up: unknown frame 'ghost'"):
                    await m.wait_for_transform_async("ghost", relative_to="scene", timeout=0.1)
                assert m.pending_waits() == 0 and not m._changed._listeners

    run(main())
    left = [t for t in threading.enumerate() if t.ident not in before and t.is_alive()]
    assert [t.name for t in left if t.name == "frametree-mirror"] == []


def test_closing_a_mirror_ends_its_thread(service) -> None:
    """Defect: close() left the mirror's thread blocked on the event stream (up to the 15 s
    ping) and returned after its 5 s join gave up, the thread still running."""
    with ft.Client(service.url) as c:
        m = c.mirror()
        thread = m._thread
        wait_until(lambda: m._stream is not None)  # following the stream
        c.set_frame("tool", parent="prop")  # an event read: the stream is live on both ends
        assert m.wait(c.health()["events"])
        m.close()
        assert not thread.is_alive()
