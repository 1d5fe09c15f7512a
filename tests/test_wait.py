"""Waiting without blocking: ``can_transform``, mirrors' waits (sync and asyncio) and ``wait=`` over HTTP.

Real services on loopback; every pose is checked against 4x4 matrices written out by hand
(``oracles``). No timed assertions: a wait that should fail at once is given a long
timeout, so it would fail the test by raising the wrong error, not by being slow.
"""

from __future__ import annotations

import asyncio
import json
import socket
import threading

import httpx
import numpy as np
import pytest
from oracles import homogeneous, rz

import frametree as ft

LONG = 60.0  # seconds: a timeout that must never be reached


_names = iter(f"arm{k}" for k in range(10_000))


@pytest.fixture
def arm(server) -> str:
    """A new live frame below ``scene`` (no samples yet)."""
    name = next(_names)
    with ft.Client(server.url) as c:
        c.add_samples(declare=[{"frame": name, "parent": "scene", "interpolation": "linear"}])
    return name


def along(t: np.ndarray) -> ft.Transform:
    """The arm's samples: at ``t`` it is turned ``t`` rad about z and ``t`` cm up."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    half = t / 2
    real = np.stack([np.cos(half), 0 * t, 0 * t, np.sin(half)], axis=1)
    return ft.Transform.from_quaternion(real, translation=np.stack([0 * t, 0 * t, t], axis=1))


def oracle(t: float) -> np.ndarray:
    return homogeneous(rz(t), np.array([0.0, 0.0, t]))


def post(url: str, frame: str, stamps, delay: float = 0.0) -> threading.Thread:
    """Post ``frame``'s samples at ``stamps`` from another thread, after ``delay`` seconds."""
    def send() -> None:
        with ft.Client(url) as c:
            c.add_samples(c.sample_list(frame, along(stamps), stamps))
    worker = threading.Timer(delay, send)
    worker.start()
    return worker


# --------------------------------------------------------------------------- can_transform
def test_can_transform_says_why_in_the_words_of_the_error() -> None:
    tree = ft.FrameTree(history=10.0)
    tree.add_frame("base")
    tree.add_frame("arm", "base")
    tree.make_dynamic("arm")
    tree.add_frame("moon")
    asks = [("cam", "base", None), ("arm", "moon", None), ("arm", "base", None)]
    for frame, ref, at in asks:  # unknown frame, no path, no data
        check = tree.can_transform(frame, relative_to=ref, at=at)
        with pytest.raises(ft.FrameTreeError) as raised:
            tree.pose(frame, relative_to=ref, at=at)
        assert not check and not check.never
        assert check.reason == str(raised.value) and type(check.error) is type(raised.value)
    tree.set_transform("arm", along(np.arange(21.0, 30.0)), stamp=np.arange(21.0, 30.0))  # the window: 19 .. 29
    assert tree.can_transform("arm", relative_to="base") and tree.can_transform("arm", relative_to="base", at=[21, 25.5])
    assert tree.can_transform("arm", relative_to="base", at=25.5).reason == ""
    future = tree.can_transform("arm", relative_to="base", at=31.0)
    assert not future and not future.never and "2 s after its last sample" in future.reason
    assert future.reason == str(pytest.raises(ft.ExtrapolationError, tree.pose, "arm", relative_to="base", at=31.0).value)
    later = tree.can_transform("arm", relative_to="base", at=20.0)  # before the first, inside the window
    assert not later and not later.never and "before its first sample" in later.reason
    never = tree.can_transform("arm", relative_to="base", at=5.0)
    assert not never and never.never and "can never be answered" in never.reason
    assert isinstance(never.error, ft.ExtrapolationError) and never.error.kind == "past"
    bad = tree.can_transform("arm", relative_to="base", at=float("nan"))
    assert not bad and bad.never and "finite" in bad.reason


def test_a_mirror_can_transform(server, arm) -> None:
    with ft.Client(server.url) as c, c.mirror() as m:
        assert "holds no samples" in m.can_transform(arm, relative_to="scene").reason
        seq = c.add_samples(c.sample_list(arm, along([1.0, 2.0]), [1.0, 2.0]))["seq"]
        assert m.wait(seq)
        assert m.can_transform(arm, relative_to="scene", at=1.5)
        assert not m.can_transform(arm, relative_to="nowhere").error.frame == arm


# --------------------------------------------------------------------------- mirror waits
def test_a_wait_is_answered_by_a_batch_posted_after_it_began(server, arm) -> None:
    with ft.Client(server.url) as c, c.mirror() as m:
        assert not m.can_transform(arm, relative_to="scene", at=1.25)
        worker = post(server.url, arm, [1.0, 1.5], delay=0.2)
        got = m.wait_for_transform(arm, relative_to="scene", at=1.25, timeout=LONG)
        worker.join()
    np.testing.assert_allclose(got.as_matrix(), oracle(1.25), atol=1e-12)


def test_a_wait_times_out_saying_what_was_missing(server, arm) -> None:
    with ft.Client(server.url) as c, c.mirror() as m:
        with pytest.raises(ft.TransformTimeoutError) as never_came:
            m.wait_for_transform("ghost", relative_to="scene", timeout=0.2)
        assert "gave up: unknown frame 'ghost'" in str(never_came.value)
        assert isinstance(never_came.value, ft.FrameTreeError) and isinstance(never_came.value, TimeoutError)
        m.wait(c.add_samples(c.sample_list(arm, along([1.0, 2.0]), [1.0, 2.0]))["seq"])
        with pytest.raises(ft.TransformTimeoutError) as stops:
            m.wait_for_transform(arm, relative_to="scene", at=3.0, timeout=0.2)
        assert stops.value.reason.endswith("its data runs from t=1.0 to t=2.0; extrapolation into the future")
        assert stops.value.frame == arm and stops.value.at == 3.0


def test_a_wait_that_can_never_succeed_fails_at_once(server, arm) -> None:
    with ft.Client(server.url) as c, c.mirror() as m:
        m.wait(c.add_samples(c.sample_list(arm, along([20.0, 21.0]), [20.0, 21.0]))["seq"])
        with pytest.raises(ft.ExtrapolationError, match="can never be answered") as raised:
            m.wait_for_transform(arm, relative_to="scene", at=5.0, timeout=LONG)  # the window keeps 11 s on
        assert raised.value.kind == "past"

        async def wait_async() -> None:
            await m.wait_for_transform_async(arm, relative_to="scene", at=5.0, timeout=LONG)

        with pytest.raises(ft.ExtrapolationError, match="can never be answered"):
            asyncio.run(wait_async())
        assert m.pending_waits() == 0


def test_ten_thousand_async_waits_cost_no_thread_each(server, arm) -> None:
    times = np.linspace(1.0, 2.0, 10_000)
    with ft.Client(server.url) as c, c.mirror() as m:
        async def main() -> tuple[list[ft.Transform], int, int]:
            before = threading.active_count()
            waits = [asyncio.create_task(m.wait_for_transform_async(arm, relative_to="scene", at=t, timeout=LONG))
                     for t in times]
            await asyncio.sleep(0)  # every task has registered its wait
            while m.pending_waits() < len(times):
                await asyncio.sleep(0.01)
            during = threading.active_count()
            await asyncio.to_thread(c.add_samples, c.sample_list(arm, along([1.0, 2.0]), [1.0, 2.0]))
            return await asyncio.gather(*waits), before, during

        got, before, during = asyncio.run(main())
        assert m.pending_waits() == 0
    assert during == before  # 10 000 waits pending, not one thread more
    for t, tf in zip(times[::499], got[::499]):
        np.testing.assert_allclose(tf.as_matrix(), oracle(t), atol=1e-9)


def test_cancelled_async_waits_and_listeners_leave_nothing_behind(server, arm) -> None:
    with ft.Client(server.url) as c, c.mirror() as m:
        async def main() -> list[int]:
            waits = [asyncio.create_task(m.wait_for_transform_async(arm, relative_to="scene", at=100.0 + k,
                                                                    timeout=LONG)) for k in range(100)]
            seen: list[int] = []

            async def follow() -> None:
                async for seq in m.changes():
                    seen.append(seq)

            follower = asyncio.create_task(follow())
            while m.pending_waits() < 100:
                await asyncio.sleep(0.01)
            seq = (await asyncio.to_thread(c.add_samples, c.sample_list(arm, along(1.0), 1.0)))["seq"]
            while not seen or seen[-1] < seq:
                await asyncio.sleep(0.01)
            for task in (*waits, follower):
                task.cancel()
            results = await asyncio.gather(*waits, follower, return_exceptions=True)
            assert all(isinstance(r, asyncio.CancelledError) for r in results)
            assert asyncio.all_tasks() == {asyncio.current_task()}
            return seen

        seen = asyncio.run(main())
        assert seen and m.pending_waits() == 0 and not m._changed._listeners


# --------------------------------------------------------------------------- wait= over HTTP
def test_wait_over_raw_http_from_a_plain_socket(server, arm) -> None:
    """A client that is not frametree's: one GET on a socket, answered once the batch is in."""
    request = (f"GET /pose?frame={arm}&relative_to=scene&at=1.5&wait=30 HTTP/1.1\r\n"
               f"Host: 127.0.0.1:{server.port}\r\nConnection: close\r\n\r\n").encode()
    with socket.create_connection(("127.0.0.1", server.port), timeout=LONG) as sock:
        sock.sendall(request)
        post(server.url, arm, [1.0, 2.0], delay=0.2).join()
        reply = b""
        while chunk := sock.recv(65536):
            reply += chunk
    head, _, body = reply.partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 200")
    report = json.loads(body)
    dq = report["dual_quaternion"]
    got = ft.Transform.from_dual_quaternion([*dq["real"], *dq["dual"]])
    np.testing.assert_allclose(got.as_matrix(), oracle(1.5), atol=1e-12)


def test_wait_over_http_times_out_with_the_reason_and_is_capped(server, arm) -> None:
    reply = httpx.get(server.url + "/pose", params={"frame": arm, "relative_to": "scene", "wait": "0.2"})
    assert reply.status_code == 409
    body = reply.json()
    assert body["error"] == "wait_timeout" and body["timeout"] == 0.2
    assert body["reason"].endswith("it holds no samples yet (add one with set_transform(name, tf, stamp=t); "
                                   "a moving joint's with set_joint_positions({joint: position}, stamp=t))")
    bad = httpx.get(server.url + "/pose", params={"frame": arm, "relative_to": "scene", "wait": "-1"})
    assert bad.status_code == 422 and "wait" in bad.json()["detail"]


def test_poses_wait_for_every_frame_and_the_client_passes_wait_through(server, arm) -> None:
    with ft.Client(server.url) as c:
        c.add_samples(declare=[{"frame": arm + "b", "parent": arm, "interpolation": "linear"}])
        post(server.url, arm, [1.0, 2.0], delay=0.1)
        post(server.url, arm + "b", [1.0, 2.0], delay=0.3)
        mine, below = c.poses([arm, arm + "b"], "scene", at=[1.0, 2.0], wait=LONG)
        np.testing.assert_allclose(mine.as_matrix(), [oracle(1.0), oracle(2.0)], atol=1e-12)
        np.testing.assert_allclose(below.as_matrix(), [oracle(1.0) @ oracle(1.0), oracle(2.0) @ oracle(2.0)],
                                   atol=1e-12)
        with pytest.raises(ft.TransformTimeoutError, match="gave up: cannot look up") as raised:
            c.pose(arm, "scene", at=9.0, wait=0.2)
        assert raised.value.status == 409 and "after its last sample" in raised.value.reason
        with pytest.raises(ft.ExtrapolationError, match="can never be answered"):
            c.pose(arm, "scene", at=-20.0, wait=LONG)


def test_many_waiting_requests_add_no_service_thread(server, arm) -> None:
    """300 requests wait at once; the service's thread count does not grow with them."""
    def threads() -> int:
        with open(f"/proc/{server.proc.pid}/status") as status:
            return int(next(line for line in status if line.startswith("Threads:")).split()[1])

    async def main() -> tuple[list[httpx.Response], int, int]:
        before = threads()
        limits = httpx.Limits(max_connections=400)
        async with httpx.AsyncClient(base_url=server.url, limits=limits, timeout=LONG) as http:
            asks = [asyncio.create_task(http.get("/pose", params={"frame": arm, "relative_to": "scene",
                                                                  "at": str(1.0 + k / 300), "wait": "30"}))
                    for k in range(300)]
            await asyncio.sleep(1.0)  # (they are all in by now: the count below would see threads for them)
            during = threads()
            await asyncio.to_thread(post(server.url, arm, [1.0, 2.0]).join)
            return await asyncio.gather(*asks), before, during

    replies, before, during = asyncio.run(main())
    assert during <= before
    for k, reply in enumerate(replies):
        dq = reply.json()["dual_quaternion"]
        got = ft.Transform.from_dual_quaternion([*dq["real"], *dq["dual"]])
        np.testing.assert_allclose(got.as_matrix(), oracle(1.0 + k / 300), atol=1e-9)


def test_the_registry_answers_each_wait_once_the_tree_can_and_only_then() -> None:
    """The registry alone, on a library tree: out-of-order waits, a wait before the data (which
    a later sample may fill), waits past the data, one whose frame is missing, a hopeless one."""
    from frametree._wait import Wait, Waiters

    tree = ft.FrameTree(history=100.0)
    tree.add_frame("base")
    tree.add_frame("arm", "base")
    tree.make_dynamic("arm")
    got: dict[str, object] = {}
    waits = Waiters()

    def wait(label: str, frame: str, at: object) -> bool:
        return waits.add(tree, Wait(frame, "base", at, lambda value: got.setdefault(label, value)))

    def update(first: float, last: float) -> None:  # a sample a second (turns under half a turn apart)
        stamps = np.arange(first, last + 0.5)
        tree.set_transform("arm", along(stamps), stamp=stamps)
        waits.notify(tree)

    update(10, 20)
    assert not wait("now", "arm", 15.0) and "now" in got  # answered at once, never held
    assert wait("late", "arm", 25.0) and wait("later", "arm", 30.0)  # (the second held unchecked)
    assert wait("before", "arm", 5.0) and wait("cam", "cam", 10.0) and wait("both", "arm", [12.0, 26.0])
    assert wait("latest", "arm", None) is False
    assert len(waits) == 5
    update(21, 26)
    assert set(got) == {"now", "latest", "late", "both"}
    update(4, 9)  # out of order, before the first: fills t=5
    assert "before" in got and "later" not in got
    update(27, 31)
    assert "later" in got and len(waits) == 1  # the camera's still waits
    tree.add_frame("cam", "arm")
    waits.notify(tree)
    assert len(waits) == 0
    for label, t in [("now", 15.0), ("late", 25.0), ("later", 30.0), ("before", 5.0)]:
        np.testing.assert_allclose(got[label].as_matrix(), oracle(t), atol=1e-9)
    np.testing.assert_allclose(got["both"].as_matrix(), [oracle(12.0), oracle(26.0)], atol=1e-9)
    np.testing.assert_allclose(got["cam"].as_matrix(), oracle(10.0), atol=1e-9)
    update(200, 200)  # the window now keeps t >= 100
    assert not wait("hopeless", "arm", 50.0) and isinstance(got["hopeless"], ft.ExtrapolationError)
