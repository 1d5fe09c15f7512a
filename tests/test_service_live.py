"""Following the tree live: server-sent events through the client's iterator, and
edits someone else makes to the file while it is served."""

from __future__ import annotations

import asyncio
import os
import threading

import httpx
import numpy as np
import pytest
from service_helpers import SEED_SCENE, ServiceProcess, wait_until

import frametree as ft


def _serve(folder):
    path = folder / "scene.yaml"
    path.write_text(SEED_SCENE)
    return ServiceProcess(path)


@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    """One server for the tests that only add frames of their own."""
    with _serve(tmp_path_factory.mktemp("live")) as srv, ft.Client(srv.url) as client:
        yield srv, client


@pytest.fixture
def served(tmp_path):
    """A server of its own, for tests that edit the file behind its back."""
    with _serve(tmp_path) as srv, ft.Client(srv.url) as client:
        yield srv, client


def test_events_one_per_change_with_the_new_pose(shared):
    srv, client = shared
    with client.events(timeout=10) as stream:
        client.set_frame("cam", parent="prop", translation=[1, 2, 3])
        client.set_frame("cam", parent="prop", rotation={"axis": [0, 0, 1], "angle": 90})
        client.set_frame("lens", parent="cam", translation=[0, 0, 1])
        client.remove_frame("cam", children="delete")
        events = stream.take(5)
    kinds = [(e.kind, e.frame) for e in events]
    assert kinds == [("created", "cam"), ("replaced", "cam"), ("created", "lens"),
                     ("deleted", "cam"), ("deleted", "lens")]
    assert [e.seq for e in events] == sorted(e.seq for e in events)
    assert events[0].parent == "prop" and np.allclose(events[0].transform.translation, [1, 2, 3])
    assert events[1].transform.approx_equal(ft.Transform.from_axis_angle([0, 0, 1], 90, degrees=True))
    assert events[3].transform is None and all(e.source == "local" for e in events)


def test_refused_writes_send_no_event_and_many_streams_see_the_same(shared):
    srv, client = shared
    with client.events(timeout=10) as a, client.events(timeout=10) as b:
        with pytest.raises(ft.CycleError):
            client.set_frame("container", parent="prop")
        client.set_frame("ok", parent="scene")
        assert next(a).frame == "ok" and next(b).frame == "ok"


def test_events_under_concurrent_writers_arrive_in_commit_order(shared):
    srv, client = shared
    with client.events(timeout=10) as stream:
        def work(k):
            with ft.Client(srv.url) as c:
                for i in range(20):
                    c.set_frame(f"e{k}_{i}", parent="scene", translation=[k, i, 0])
        threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(60)
        events = stream.take(80)
    assert sorted(e.frame for e in events) == sorted(f"e{k}_{i}" for k in range(4) for i in range(20))
    for k in range(4):  # each writer's own changes in its order
        mine = [int(e.frame.split("_")[1]) for e in events if e.frame.startswith(f"e{k}_")]
        assert mine == list(range(20))


def _edit(path, text: str, *, atomic: bool) -> None:
    if atomic:  # how many editors save: write a new file, rename it over the old
        tmp = path.with_name(path.name + ".edit")
        tmp.write_text(text)
        os.replace(tmp, path)
    else:  # in place
        with open(path, "w") as fh:
            fh.write(text)


@pytest.mark.parametrize("atomic", [True, False], ids=["rename", "in-place"])
def test_outside_edit_is_reloaded_when_valid(served, atomic):
    srv, client = served
    with client.events(timeout=10) as stream:
        edited = SEED_SCENE.replace("translation: [0, 0, 100]", "translation: [0, 0, 200]") + \
            "  lamp:\n    parent: scene\n    translation: [5, 5, 5]   # added by hand\n"
        _edit(srv.scene, edited, atomic=atomic)
        wait_until(lambda: "lamp" in client.frames(), timeout=5)
        got = [next(stream) for _ in range(3)]
    assert np.allclose(client.pose("prop", "container").translation, [0, 0, 200])
    assert client.scene_text() == edited
    assert {(e.kind, e.frame, e.source) for e in got} == {("replaced", "prop", "file"),
                                                         ("created", "lamp", "file"),
                                                         ("reloaded", None, "file")}
    # service writes go on from the edited file, keeping the hand-written comment
    client.set_frame("after", parent="lamp")
    text = srv.scene.read_text()
    assert "# added by hand" in text and "after" in text


def test_invalid_outside_edit_keeps_the_last_good_tree(served):
    srv, client = served
    with httpx.Client(base_url=srv.url, timeout=30) as http:
        good = client.frames()
        srv.scene.write_text(SEED_SCENE.replace("parent: container", "parent: nowhere"))
        wait_until(lambda: not http.get("/health").json()["file_ok"], timeout=5)
        assert client.frames() == good  # still serving the last good tree
        assert client.pose("prop", "scene").translation[0] == pytest.approx(50)
        assert "nowhere" in http.get("/health").json()["file_problem"]
        log = srv.log()
        assert "does not load" in log and "nowhere" in log  # the log says why
        # writes wait: they would overwrite the person's half-done edit
        r = http.put("/frames/w", json={"parent": "scene"})
        assert r.status_code == 503 and r.json()["error"] == "scene_unavailable"
        assert "nowhere" in srv.scene.read_text()
        # fixed on disk: reloaded, writable again
        srv.scene.write_text(SEED_SCENE)
        wait_until(lambda: http.get("/health").json()["file_ok"], timeout=5)
        assert http.put("/frames/w", json={"parent": "scene"}).status_code == 201
        assert "w" in ft.load_scene(srv.scene)


def test_own_writes_are_not_taken_for_outside_edits(shared):
    srv, client = shared
    with client.events(timeout=1.0) as stream:
        for i in range(5):
            client.set_frame(f"o{i}", parent="scene")
        got = stream.take(5)
        with pytest.raises(TimeoutError):
            next(stream)  # no "reloaded" after our own saves
    assert all(e.source == "local" for e in got)


# --------------------------------------------------------------------------- big changes, slow readers
def test_a_big_change_is_one_bulk_event_and_the_stream_goes_on(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_text("frametree: 1\nframes:\n  scene: {}\n  big: {parent: scene}\n"
                    + "".join(f"  f{i}: {{parent: big}}\n" for i in range(10_500)))
    with ServiceProcess(path) as srv, ft.Client(srv.url) as client, client.events(timeout=60) as stream:
        assert client.remove_frame("big", children="delete") is None
        client.set_frame("after", parent="scene")
        bulk, after = stream.take(2)
    assert bulk.kind == "bulk" and bulk.needs_resync and bulk.frame is None
    assert bulk.data["changes"] == 10_501 and bulk.data["counts"] == {"deleted": 10_501}
    assert (after.kind, after.frame, after.needs_resync) == ("created", "after", False)
    assert after.seq == bulk.seq + 1
    assert set(ft.load_scene(path)) == {"scene", "after"}


def test_a_stream_that_falls_behind_is_told_to_resync_then_goes_on():
    from frametree._service.events import Broker

    def frame_events(n: int, start: int) -> list[dict]:
        return [{"kind": "created", "frame": f"f{start + i}", "parent": "scene", "source": "api"} for i in range(n)]

    async def run() -> tuple[list[dict], list[dict]]:
        broker = Broker(queue_limit=5, bulk_events=100)
        slow, prompt = broker.subscribe(), broker.subscribe()
        got_prompt = []
        for k in range(4):  # 12 events: the slow stream overflows, the prompt one reads them all
            broker.publish(frame_events(3, 3 * k))
            while not prompt.empty():
                got_prompt.append(prompt.get_nowait())
        broker.publish(frame_events(2, 12))
        got_slow = [slow.get_nowait() for _ in range(slow.qsize())]
        got_prompt += [prompt.get_nowait() for _ in range(prompt.qsize())]
        return got_slow, got_prompt

    slow, prompt = asyncio.run(run())
    assert [e["seq"] for e in prompt] == list(range(1, 15))  # nothing dropped for a reader that keeps up
    # the slow one: a resync standing for everything up to its seq, then the stream goes on
    resync = [e for e in slow if e["kind"] == "resync"]
    assert len(resync) >= 1 and "read the tree again" in resync[-1]["reason"]
    last = slow.index(resync[-1])
    assert [e["seq"] for e in slow[last + 1:]] == list(range(resync[-1]["seq"] + 1, 15))
    assert slow[-1]["frame"] == "f13"
