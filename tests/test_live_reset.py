"""Live frames can be deleted and reset: tf2's answer to a clock that jumps back.

One stray future stamp (or a publisher whose clock restarts, a looping bag, a simulator
reset) used to lock a live frame as "older than the history window" until a restart,
and a live frame could be neither deleted (404) nor replaced (409). Here: the library
(``clear_samples``, ``jump_back``), the service (``DELETE /frames/{live}``,
``DELETE /samples``, ``serve --jump-back``) with its mirrors, and the zenoh bus (a
``clear`` message, a live frame's delete, a ``BusMirror``'s ``jump_back``), each
against real servers and real zenoh sessions on loopback. Oracles: 4x4 matrices.
"""

from __future__ import annotations

import math

import httpx
import numpy as np
import pytest
from oracles import homogeneous, rz
from service_helpers import SEED_SCENE, ServiceProcess, free_port, wait_until

import frametree as ft

WAIT = 10.0
FUTURE = 1.0e9  # one stray stamp, years ahead


def shift(x: float) -> ft.Transform:
    return ft.Transform.from_translation([x, 0, 0])


def x_at(mirror, frame: str, parent: str, t: float) -> float:
    return float(mirror.pose(frame, relative_to=parent, at=t).translation[0])


# --------------------------------------------------------------------------- the library
def test_clear_samples_empties_a_frame_that_stays_dynamic() -> None:
    tree = ft.FrameTree(history=10.0)
    tree.add_frame("w")
    tree.add_frame("a", "w")
    tree.add_frame("b", "w")
    tree.make_dynamic("a")
    tree.make_dynamic("b")
    tree.set_transform("a", shift(1.0), stamp=FUTURE)
    tree.set_transform("b", shift(2.0), stamp=3.0)
    with pytest.raises(ft.FrameTreeError, match="older than the history window"):
        tree.set_transform("a", shift(5.0), stamp=5.0)  # locked by the stray stamp ...
    assert tree.clear_samples("a") == ["a"]  # ... until cleared
    assert tree.is_dynamic("a") and tree.time_range("a") is None
    with pytest.raises(ft.ExtrapolationError):
        tree.pose("a", relative_to="w", at=5.0)
    tree.set_transform("a", shift(5.0), stamp=5.0)
    np.testing.assert_allclose(tree.pose("a", relative_to="w", at=5.0).as_matrix(),
                               homogeneous(np.eye(3), [5, 0, 0]), atol=1e-15)
    assert tree.time_range("b") == (3.0, 3.0)  # the other frame kept its samples
    assert sorted(tree.clear_samples()) == ["a", "b"] and tree.time_range("b") is None
    with pytest.raises(ft.FrameTreeError, match="static"):
        tree.clear_samples("w")


def test_jump_back_clears_a_frame_whose_clock_restarted() -> None:
    tree = ft.FrameTree(history=10.0, jump_back=3.0)
    tree.add_frame("w")
    tree.add_frame("a", "w")
    tree.make_dynamic("a")
    tree.set_transform("a", shift(1.0), stamp=20.0)
    assert not tree.jumps_back("a", 18.0) and tree.jumps_back("a", 16.5)
    tree.set_transform("a", shift(2.0), stamp=18.0)  # within the threshold: an ordinary late sample
    assert tree.samples("a")[0].tolist() == [18.0, 20.0]
    tree.set_transform("a", ft.Transform.from_translation([[3, 0, 0], [4, 0, 0]]), stamp=[0.0, 1.0])  # restarted
    assert tree.samples("a")[0].tolist() == [0.0, 1.0]
    np.testing.assert_allclose(tree.pose("a", relative_to="w", at=0.5).translation, [3.5, 0, 0], atol=1e-15)
    stray = ft.FrameTree(history=10.0, jump_back=60.0)  # a stray future stamp no longer locks the frame
    stray.add_frame("w")
    stray.add_frame("a", "w")
    stray.make_dynamic("a")
    stray.set_transform("a", shift(1.0), stamp=FUTURE)
    stray.set_transform("a", shift(2.0), stamp=5.0)
    assert stray.samples("a")[0].tolist() == [5.0]
    assert stray.copy().jump_back == 60.0


def test_a_moving_joint_clears_with_its_followers() -> None:
    tree = ft.FrameTree(history=10.0, jump_back=1.0)
    tree.add_frame("base")
    tree.add_frame("arm", "base", joint=ft.Joint("continuous", axis=(0, 0, 1), name="shoulder"))
    tree.add_frame("finger", "arm", shift(0.1), joint=ft.Joint("continuous", axis=(0, 0, 1),
                                                                mimic=ft.Mimic("shoulder", 0.5)))
    tree.make_dynamic("arm")
    tree.set_joint_positions({"shoulder": [0.0, 1.0]}, stamp=[100.0, 101.0])
    with pytest.raises(ft.FrameTreeError, match="mimics"):
        tree.clear_samples("finger")
    tree.set_joint_positions({"shoulder": [2.0, 3.0]}, stamp=[0.0, 1.0])  # jumped back: both cleared first
    assert tree.joint_samples("arm")[0].tolist() == [0.0, 1.0]
    np.testing.assert_allclose(tree.pose("finger", relative_to="base", at=0.5).as_matrix(),
                               homogeneous(rz(2.5), [0, 0, 0]) @ homogeneous(rz(1.25), [0.1, 0, 0]), atol=1e-12)
    assert sorted(tree.clear_samples("arm")) == ["arm", "finger"]
    with pytest.raises(ft.ExtrapolationError):
        tree.pose("finger", relative_to="base", at=0.5)


# --------------------------------------------------------------------------- the service
@pytest.fixture
def served(tmp_path):
    path = tmp_path / "scene.yaml"
    path.write_text(SEED_SCENE)
    with ServiceProcess(path) as srv, ft.Client(srv.url) as client:
        yield srv, client


def _declare(client: ft.Client, *frames: tuple[str, str]) -> None:
    client.add_samples(declare=[{"frame": f, "parent": p} for f, p in frames])


def test_a_live_frame_is_deleted_and_mirrors_follow(served) -> None:
    srv, client = served
    _declare(client, ("arm", "container"), ("hand", "arm"), ("cam", "container"))
    for frame in ("arm", "hand", "cam"):
        client.add_samples(client.sample_list(frame, shift(1.0), [1.0]))
    with client.mirror() as mirror, client.events(timeout=10) as stream:
        text = srv.scene.read_text()
        with pytest.raises(ft.FrameHasChildrenError):
            client.remove_frame("arm")
        with pytest.raises(ft.FrameTreeError, match="children=delete"):
            client.remove_frame("arm", children="reparent")
        client.remove_frame("arm", children="delete")  # was 404
        events = stream.take(2)
        assert [(e.kind, e.frame, e.data.get("live")) for e in events] == [("deleted", "hand", True),
                                                                           ("deleted", "arm", True)]
        client.remove_frame("cam")
        assert mirror.wait(stream.take(1)[0].seq, WAIT)
        assert "cam" not in mirror and "arm" not in mirror and "hand" not in mirror
        assert "arm" not in client.frames() and srv.scene.read_text() == text  # nothing on disk changed
        # the name is free again: a new live frame, or a file frame
        _declare(client, ("arm", "scene"))
        client.add_samples(client.sample_list("arm", shift(7.0), [2.0]))
        wait_until(lambda: "arm" in mirror and mirror.time_range("arm") == (2.0, 2.0), WAIT)
        assert mirror.tree().parent("arm") == "scene"
    with pytest.raises(ft.UnknownFrameError):
        client.remove_frame("nowhere")


def test_clearing_samples_over_http_unlocks_a_frame_and_mirrors_follow(served) -> None:
    srv, client = served
    _declare(client, ("arm", "container"), ("cam", "container"))
    client.add_samples(client.sample_list("arm", shift(1.0), [FUTURE]))
    client.add_samples(client.sample_list("cam", shift(2.0), [3.0]))
    with pytest.raises(ft.FrameTreeError, match="older than the history window"):
        client.add_samples(client.sample_list("arm", shift(5.0), [5.0]))  # locked
    with client.mirror() as mirror:
        reply = client.clear_samples("arm")
        assert reply["cleared"] == ["arm"] and mirror.wait(reply["seq"], WAIT)
        assert mirror.time_range("arm") is None and mirror.time_range("cam") == (3.0, 3.0)
        reply = client.add_samples(client.sample_list("arm", shift(5.0), [5.0]))  # unlocked
        assert mirror.wait(reply["seq"], WAIT)
        for replica in (mirror, client):
            np.testing.assert_allclose(
                (replica.pose("arm", relative_to="container", at=5.0) if replica is mirror
                 else replica.pose("arm", "container", at=5.0)).as_matrix(), homogeneous(np.eye(3), [5, 0, 0]),
                atol=1e-12)
        reply = client.clear_samples()  # every live frame
        assert sorted(reply["cleared"]) == ["arm", "cam"] and mirror.wait(reply["seq"], WAIT)
        assert mirror.time_range("arm") is None and mirror.time_range("cam") is None
        assert set(client.snapshot()["live"]) == {"arm", "cam"}  # still declared
    with pytest.raises(ft.UnknownFrameError):
        client.clear_samples("nowhere")
    refused = httpx.delete(srv.url + "/samples", params={"frame": "prop"}, timeout=30)  # a file frame
    assert refused.status_code == 409 and refused.json()["error"] == "not_live"


def test_serve_jump_back_resets_a_restarted_clock_with_an_event(tmp_path) -> None:
    path = tmp_path / "scene.yaml"
    path.write_text(SEED_SCENE)
    with ServiceProcess(path, extra=["--jump-back", "2"]) as srv, ft.Client(srv.url) as client:
        _declare(client, ("arm", "container"))
        client.add_samples(client.sample_list("arm", ft.Transform.from_translation([[1, 0, 0], [2, 0, 0]]),
                                              [100.0, 101.0]))
        with client.mirror() as mirror, client.events(timeout=10) as stream:
            client.add_samples(client.sample_list("arm", shift(3.0), [99.5]))  # late, within 2 s: kept
            reply = client.add_samples(client.sample_list(  # restarted from 0
                "arm", ft.Transform.from_translation([[5, 0, 0], [6, 0, 0]]), [0.0, 1.0]))
            events = stream.take(3)
            assert [e.kind for e in events] == ["samples", "cleared", "samples"]
            assert events[1].data["frames"] == ["arm"] and events[1].data["reason"] == "jump_back"
            assert mirror.wait(reply["seq"], WAIT)
            for t, x in ((0.0, 5.0), (0.5, 5.5), (1.0, 6.0)):
                assert x_at(mirror, "arm", "container", t) == pytest.approx(x, abs=1e-12)
                assert client.pose("arm", "container", at=t).translation[0] == pytest.approx(x, abs=1e-12)
            assert mirror.time_range("arm") == (0.0, 1.0)
    with ServiceProcess(path) as srv, ft.Client(srv.url) as client:  # without the option: refused, as before
        _declare(client, ("arm", "container"))
        client.add_samples(client.sample_list("arm", shift(1.0), [100.0]))
        with pytest.raises(ft.FrameTreeError, match="older than the history window"):
            client.add_samples(client.sample_list("arm", shift(5.0), [0.0]))


# --------------------------------------------------------------------------- the bus
zenoh = pytest.importorskip("zenoh", reason="the zenoh extra is not installed")


def _bus(connect: list[str] = ()) -> tuple[ft.Bus, str]:
    here = f"tcp/127.0.0.1:{free_port()}"
    bus = ft.Bus(listen=[here], connect=list(connect))
    if connect:
        wait_until(lambda: list(bus.session.info.peers_zid()), WAIT)
    return bus, here


def test_the_bus_clears_deletes_and_resets_live_frames(tmp_path) -> None:
    path = tmp_path / "scene.yaml"
    path.write_text(SEED_SCENE)
    here = f"tcp/127.0.0.1:{free_port()}"
    with ServiceProcess(path, extra=["--zenoh-listen", here, "--jump-back", "2"]) as srv, \
            ft.Client(srv.url) as client:
        publisher, _ = _bus([here])
        follower, _ = _bus([here])
        try:
            mirror = follower.mirror()
            resetting = follower.mirror(jump_back=2.0)
            publisher.publish_static("base", ft.Transform.identity(), parent=None)
            # a bus publisher's frame, into the service and both mirrors
            wait_until(lambda: (publisher.publish("arm", shift(1.0), FUTURE, parent="container"),
                                "arm" in client and mirror.wait_for("arm", FUTURE, 0.05))[1], WAIT, interval=0.1)
            # its clock restarts: it says so with a clear message, then publishes from 0
            publisher.clear_samples("arm")
            wait_until(lambda: mirror.time_range("arm") is None and _range(client, "arm") is None, WAIT)
            publisher.publish("arm", shift(2.0), 1.0)
            wait_until(lambda: mirror.time_range("arm") == (1.0, 1.0) and _range(client, "arm") == (1.0, 1.0), WAIT)
            # it restarts again without saying so: the service and a mirror with jump_back reset themselves
            publisher.publish("arm", shift(3.0), 200.0)
            wait_until(lambda: resetting.time_range("arm") == (200.0, 200.0) and _range(client, "arm") == (200.0, 200.0),
                       WAIT)
            publisher.publish("arm", shift(4.0), 0.5)
            wait_until(lambda: resetting.time_range("arm") == (0.5, 0.5) and _range(client, "arm") == (0.5, 0.5), WAIT)
            assert x_at(resetting, "arm", "container", 0.5) == pytest.approx(4.0, abs=1e-12)
            assert mirror.time_range("arm") == (200.0, 200.0) and mirror.rejected == 1  # no jump_back: refused
            # HTTP clears and deletes reach the bus
            _declare(client, ("cam", "container"), ("lens", "cam"))
            client.add_samples(client.sample_list("cam", shift(5.0), [10.0]))
            client.add_samples(client.sample_list("lens", shift(6.0), [10.0]))
            wait_until(lambda: mirror.wait_for("lens", 10.0, 0.05), WAIT)
            client.clear_samples("cam")
            wait_until(lambda: mirror.time_range("cam") is None, WAIT)
            assert mirror.time_range("lens") == (10.0, 10.0)
            client.remove_frame("cam", children="delete")
            wait_until(lambda: "cam" not in mirror and "lens" not in mirror, WAIT)
            # a bus delete of a live frame deletes it in the service, and in followers
            publisher.remove_live("arm")
            wait_until(lambda: "arm" not in client and "arm" not in mirror and "arm" not in resetting, WAIT)
            wait_until(lambda: (publisher.publish("arm", shift(9.0), 3.0, parent="scene"),  # anew, elsewhere
                                "arm" in client and _range(client, "arm") == (3.0, 3.0)
                                and mirror.wait_for("arm", 3.0, 0.05))[1], WAIT, interval=0.1)
            assert client.frame("arm").parent == "scene" and mirror.tree().parent("arm") == "scene"
        finally:
            publisher.close()
            follower.close()


def _range(client: ft.Client, frame: str) -> tuple[float, float] | None:
    """A live frame's time range in the service (``GET /snapshot``)."""
    item = next(f for f in client.snapshot()["frames"] if f["name"] == frame)
    return (item["stamps"][0], item["stamps"][-1]) if item["stamps"] else None


def test_bus_clear_and_delete_between_two_sessions() -> None:
    publisher, here = _bus()
    follower, _ = _bus([here])
    try:
        mirror = follower.mirror()
        publisher.publish_static("base", ft.Transform.identity(), parent=None)
        wait_until(lambda: (publisher.publish("arm", shift(1.0), FUTURE, parent="base"),
                            mirror.wait_for("arm", FUTURE, 0.05))[1], WAIT, interval=0.1)
        publisher.publish("hand", shift(0.5), 1.0, parent="arm")
        wait_until(lambda: mirror.wait_for("hand", 1.0, 0.05), WAIT)
        publisher.clear_samples("arm")
        wait_until(lambda: mirror.time_range("arm") is None, WAIT)
        publisher.publish("arm", shift(2.0), 1.0)
        wait_until(lambda: mirror.time_range("arm") == (1.0, 1.0), WAIT)
        np.testing.assert_allclose(mirror.pose("hand", relative_to="base", at=1.0).translation, [2.5, 0, 0],
                                   atol=1e-12)
        publisher.clear_samples("base")  # not a live frame: ignored
        publisher.remove_live("arm")  # hand still hangs below it: a root stands in for arm
        wait_until(lambda: mirror.tree().parent("arm") is None, WAIT)
        assert not mirror.tree().is_dynamic("arm") and mirror.tree().parent("hand") == "arm"
        publisher.remove_live("hand")
        wait_until(lambda: "hand" not in mirror, WAIT)
        assert mirror.rejected == 0
        wait_until(lambda: (publisher.publish("arm", shift(3.0), 4.0, parent="base"),  # published anew
                            mirror.wait_for("arm", 4.0, 0.05) and mirror.tree().parent("arm") == "base")[1],
                   WAIT, interval=0.1)
    finally:
        publisher.close()
        follower.close()
