"""Frames over Eclipse Zenoh: ``frametree.Bus``, its mirrors and ``frametree serve --zenoh``.

Real zenoh sessions in peer mode on loopback: multicast scouting off, every session
listening on its own ``tcp/127.0.0.1`` port picked at run time and connecting to a hub.
Every wait is bounded.
"""

from __future__ import annotations

import json
import logging
import math
import subprocess
import sys
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from oracles import homogeneous, rx, ry, rz
from service_helpers import SEED_SCENE, ServiceProcess, free_port, wait_until

import frametree as ft

pytest.importorskip("zenoh", reason="the zenoh extra is not installed: pip install 'frametree[zenoh]'")

WAIT = 10.0  # seconds: the bound on every wait for the bus


def endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


@pytest.fixture
def buses() -> Iterator[Callable[..., ft.Bus]]:
    """Open buses on loopback: the first listens (the hub), each later one connects to it."""
    opened: list[ft.Bus] = []
    hub: list[str] = []

    def open_bus(**kwargs) -> ft.Bus:
        here = endpoint()
        bus = ft.Bus(listen=[here], connect=hub[:1], **kwargs)
        opened.append(bus)
        if hub:
            wait_until(lambda: list(bus.session.info.peers_zid()), WAIT)
        hub.append(here)
        return bus

    yield open_bus
    for bus in reversed(opened):
        bus.close()


def until(send: Callable[[], None], seen: Callable[[], bool]) -> None:
    """Send (an idempotent publication) until it is seen: subscriptions take a moment to reach
    a publisher that has just connected."""
    wait_until(lambda: (send(), seen())[1], WAIT, interval=0.1)


def matrix(tf: ft.Transform) -> np.ndarray:
    return tf.as_matrix()


# --------------------------------------------------------------------------- the library API
def test_import_frametree_loads_no_zenoh() -> None:
    code = "import sys, frametree, frametree._bus; print('zenoh' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.stdout.strip() == "False", done.stderr


MISSING = "import sys; sys.modules['zenoh'] = None\n"


def test_a_missing_extra_names_the_install() -> None:
    code = MISSING + "import frametree\ntry:\n    frametree.Bus()\nexcept frametree.MissingExtraError as e:\n    print(e)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.stdout.strip() == "the zenoh bus needs the 'eclipse-zenoh' package: pip install 'frametree[zenoh]'"


def test_serve_zenoh_without_the_extra_exits_6(tmp_path) -> None:
    scene = tmp_path / "scene.yaml"
    scene.write_text(SEED_SCENE)
    code = MISSING + ("from frametree._cli import main\n"
                      f"sys.exit(main(['serve', '--scene', {str(scene)!r}, '--port', '{free_port()}', '--zenoh']))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 6
    assert done.stderr.strip().splitlines() == [
        "frametree: the zenoh bus needs the 'eclipse-zenoh' package: pip install 'frametree[zenoh]'"]


def test_serve_with_a_bad_endpoint_says_so_in_one_line(tmp_path) -> None:
    scene = tmp_path / "scene.yaml"
    scene.write_text(SEED_SCENE)
    done = subprocess.run([sys.executable, "-m", "frametree", "serve", "--scene", str(scene), "--port",
                           str(free_port()), "--zenoh-listen", "tcp/nowhere"], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 5
    assert done.stderr.strip().splitlines() == ["frametree serve: zenoh: could not open a session: invalid socket address"]


def test_key_expressions_and_payloads_are_the_documented_ones() -> None:
    from frametree._bus import decode_samples, decode_static, frame_of, key, samples_payload

    assert key("lab", "samples", "arm_1") == "frametree/lab/samples/arm_1"
    assert key("lab", "static", "a/b *?") == "frametree/lab/static/a%2Fb%20%2A%3F"
    assert frame_of("frametree/lab/static/a%2Fb%20%2A%3F") == ("static", "a/b *?")
    # what another program would write by hand: a scene file's pose forms
    parent, interpolation, stamps, tfs = decode_samples("arm", json.dumps({
        "parent": "base", "interpolation": "step", "units": {"angle": "rad"},
        "samples": [{"stamp": 2.0, "translation": [1, 2, 3], "rotation": {"axis": [0, 0, 1], "angle": math.pi / 2}},
                    {"stamp": 3.0, "matrix": homogeneous(rx(0.5), [0, 0, 1]).tolist()}]}))
    assert (parent, interpolation, stamps.tolist()) == ("base", "step", [2.0, 3.0])
    np.testing.assert_allclose(tfs[0].as_matrix(), homogeneous(rz(math.pi / 2), [1, 2, 3]), atol=1e-12)
    np.testing.assert_allclose(tfs[1].as_matrix(), homogeneous(rx(0.5), [0, 0, 1]), atol=1e-12)
    # the stacked form Bus.publish sends reads back to the same numbers
    again = decode_samples("arm", samples_payload("base", "linear", stamps, tfs))
    assert again[:2] == ("base", "linear") and np.array_equal(again[3].dual_quaternion, tfs.dual_quaternion)
    parent, tf = decode_static("table", '{"parent": "base", "translation": [1, 0, 0], '
                                        '"rotation": {"axis": [0, 0, 1], "angle": 90}}')
    assert parent == "base"
    np.testing.assert_allclose(tf.as_matrix(), homogeneous(rz(math.pi / 2), [1, 0, 0]), atol=1e-12)


def test_publish_refuses_what_a_follower_could_not_use(buses) -> None:
    bus = buses()
    one = ft.Transform.identity()
    with pytest.raises(ft.FrameTreeError, match="expected a parent the first time"):
        bus.publish("arm", one, 1.0)
    bus.publish("arm", one, 1.0, parent="base")
    bus.publish("arm", one, 2.0)  # the parent is remembered
    with pytest.raises(ft.FrameTreeError, match="published with parent 'base'"):
        bus.publish("arm", one, 3.0, parent="table")
    with pytest.raises(ft.FrameTreeError, match="expected 2 finite time"):
        bus.publish("arm", ft.Transform.identity(2), [1.0])
    with pytest.raises(ft.FrameTreeError, match="interpolation"):
        bus.publish("hand", one, 1.0, parent="arm", interpolation="cubic")
    with pytest.raises(ft.FrameTreeError, match="frame name"):
        bus.publish("", one, 1.0, parent="arm")


# --------------------------------------------------------------------------- publishers and mirrors
STAMPS = np.arange(20) / 10  # 10 Hz for 2 s


def arm_samples() -> tuple[ft.Transform, list[np.ndarray]]:
    """tf_table_arm: turning 5 degrees and sliding 0.1 along x per sample."""
    matrices = [homogeneous(rz(math.radians(5 * k)), [0.1 * k, 0, 0.5]) for k in range(len(STAMPS))]
    return ft.Transform.from_matrix(np.array(matrices)), matrices


def cam_samples() -> tuple[ft.Transform, list[np.ndarray]]:
    """tf_arm_cam: tilting 3 degrees about x per sample, 0.2 above the arm."""
    matrices = [homogeneous(rx(math.radians(3 * k)), [0, 0, 0.2]) for k in range(len(STAMPS))]
    return ft.Transform.from_matrix(np.array(matrices)), matrices


M_BASE_TABLE = homogeneous(rz(math.radians(30)), [1, 2, 0])


def test_prefixed_names_of_an_included_robot_go_over_the_bus(buses) -> None:
    """Names a scene made of parts brings (``left/wrist_3_link``) are frames like any other on the bus."""
    publisher = buses()
    mirror = buses().mirror()
    publisher.publish_static("left/base_link", ft.Transform.from_translation([0, 0.4, 0]), parent=None)
    stamps = np.array([0.0, 1.0])
    wrist = ft.Transform.from_translation(np.array([[0, 0, 0.1], [0, 0, 0.3]]))
    until(lambda: publisher.publish("left/wrist_3_link", wrist, stamps, parent="left/base_link"),
          lambda: mirror.wait_for("left/wrist_3_link", 1.0, 0.05))
    np.testing.assert_allclose(mirror.tree().pose("left/wrist_3_link", relative_to="left/base_link", at=0.5)
                               .as_matrix()[:3, 3], [0, 0, 0.2], atol=1e-12)
    assert publisher.key("samples", "left/wrist_3_link") == "frametree/default/samples/left%2Fwrist_3_link"


def test_two_publishers_and_two_mirrors_agree(buses) -> None:
    robot, camera = buses(), buses()
    m1, m2 = buses().mirror(), buses().mirror()
    for bus in (robot, camera):  # both publishers reach both mirrors before the real data
        probe = f"probe-{bus.session.zid()}"
        until(lambda: bus.publish(probe, ft.Transform.identity(), 0.0, parent="probes"),
              lambda: all(m.wait_for(probe, 0.0, 0.05) for m in (m1, m2)))
    robot.publish_static("base", ft.Transform.identity(), parent=None)
    robot.publish_static("table", ft.Transform.from_matrix(M_BASE_TABLE), parent="base")
    arm, arm_m = arm_samples()
    cam, cam_m = cam_samples()
    for k in range(0, len(STAMPS), 5):  # several messages each, interleaved
        robot.publish("arm", arm[k:k + 5], STAMPS[k:k + 5], parent="table")
        camera.publish("cam", cam[k:k + 5], STAMPS[k:k + 5], parent="arm", interpolation="sclerp")
    for m in (m1, m2):
        assert m.wait_for("cam", STAMPS[-1], WAIT) and m.wait_for("arm", STAMPS[-1], WAIT)
        wait_until(lambda: "table" in m and m.tree().parent("table") == "base", WAIT)
    # at the sample times: the 4x4 matrix product, written out
    for k in (0, 3, 7, 12, 19):
        expected = M_BASE_TABLE @ arm_m[k] @ cam_m[k]
        for m in (m1, m2):
            np.testing.assert_allclose(m.pose("cam", relative_to="base", at=STAMPS[k]).as_matrix(), expected,
                                       atol=1e-9)
    # between them: both mirrors give the same numbers as a library tree holding the same samples
    library = ft.FrameTree()
    library.add_frame("base")
    library.add_frame("table", "base", ft.Transform.from_matrix(M_BASE_TABLE))
    library.add_frame("arm", "table", arm, stamp=STAMPS)
    library.add_frame("cam", "arm", cam, stamp=STAMPS, interpolation="sclerp")
    times = np.array([0.05, 0.33, 1.01, 1.87])
    for m in (m1, m2):
        assert m.tree().interpolation("cam") == "sclerp"
        assert np.array_equal(m.pose("cam", relative_to="base", at=times).dual_quaternion,
                              library.pose("cam", relative_to="base", at=times).dual_quaternion)
    assert (m1.rejected, m2.rejected) == (0, 0)


def test_a_big_message_of_samples_reaches_the_followers(buses) -> None:
    """300 000 samples in one ``publish`` (28 MB of JSON): zenoh's default congestion control
    dropped a message that big whole, before it left the publisher, and nobody logged it."""
    publisher = buses()
    mirror = buses().mirror(history=1e6)
    until(lambda: publisher.publish("probe", ft.Transform.identity(), 0.0, parent="w"),
          lambda: mirror.wait_for("probe", 0.0, 0.05))
    n = 300_000
    stamps = 0.01 * np.arange(n)
    xyz = np.column_stack([np.arange(n), np.zeros(n), -np.arange(n)]) * 1e-3
    publisher.publish("arm", ft.Transform.from_translation(xyz), stamps, parent="w")
    assert mirror.wait_for("arm", stamps[-1], 60)
    held, samples = mirror.tree().samples("arm")
    assert np.array_equal(held, stamps) and np.allclose(samples.translation, xyz, atol=1e-12)
    np.testing.assert_allclose(mirror.pose("arm", relative_to="w", at=123.455).translation,
                               [12.3455, 0, -12.3455], atol=1e-9)  # linear between samples 12345 and 12346
    assert mirror.rejected == 0


def test_a_frame_whose_parent_comes_later_is_hung_in_place(buses) -> None:
    publisher = buses()
    mirror = buses().mirror()
    arm, arm_m = arm_samples()
    until(lambda: publisher.publish("arm", arm, STAMPS, parent="table"),
          lambda: mirror.wait_for("arm", STAMPS[-1], 0.05))
    assert mirror.tree().parent("table") is None  # a root standing in for it
    publisher.publish_static("base", ft.Transform.identity(), parent=None)
    publisher.publish_static("table", ft.Transform.from_matrix(M_BASE_TABLE), parent="base")
    wait_until(lambda: mirror.tree().parent("table") == "base", WAIT)
    np.testing.assert_allclose(mirror.pose("arm", relative_to="base", at=STAMPS[4]).as_matrix(),
                               M_BASE_TABLE @ arm_m[4], atol=1e-9)
    late = buses().mirror()  # a follower that starts now gets the static frames by asking
    assert late.tree().parent("table") == "base"
    np.testing.assert_allclose(late.pose("table", relative_to="base").as_matrix(), M_BASE_TABLE, atol=1e-12)
    publisher.remove_static("table")  # arm still hangs below it: a root again
    wait_until(lambda: mirror.tree().parent("table") is None, WAIT)
    assert mirror.tree().parent("arm") == "table"
    publisher.remove_static("base")  # nothing below it: gone
    wait_until(lambda: "base" not in mirror, WAIT)


BAD = [  # (frame, kind, payload, what the log says)
    ("x", "samples", b"not json", "not JSON"),
    ("x", "samples", b"[1, 2]", "expected a JSON object, got list"),
    ("x", "samples", b'{"samples": []}', "parent: frame name: expected a non-empty string"),
    ("x", "samples", b'{"parent": "base", "samples": [{"stamp": 1, "rotation": {"wxyz": [0, 0, 0, 0]}}]}',
     "samples of 'x': samples: "),
    ("x", "samples", b'{"parent": "base", "interpolation": "cubic", "samples": []}',
     "interpolation: expected linear, sclerp or step"),
    ("x", "samples", b'{"parent": "base", "samples": [{"frame": "y", "stamp": 1, "translation": [0, 0, 0]}]}',
     "without 'frame'"),
    ("x", "samples", b'{"parent": "base", "samples": [], "colour": "red"}', "unknown key(s) ['colour']"),
    ("arm", "samples", b'{"parent": "base", "samples": [{"stamp": 5, "translation": [0, 0, 0]}]}',
     "expected parent 'table'"),
    ("table", "samples", b'{"parent": "base", "samples": [{"stamp": 5, "translation": [0, 0, 0]}]}',
     "expected parent 'base' and no interpolation"),
    ("base", "static", b'{"parent": "arm"}', "does not fit"),  # a cycle
    ("base", "static", b'{"parent": null, "translation": [1, 0, 0]}', "a root (no parent) has no pose"),
    ("arm", "static", b'{"parent": "table"}', "replaced does not fit"),  # arm moves: not a static frame
]


def test_bad_payloads_are_logged_and_ignored(buses, caplog) -> None:
    publisher = buses()
    mirror = buses().mirror()
    arm, _ = arm_samples()
    publisher.publish_static("base", ft.Transform.identity(), parent=None)
    publisher.publish_static("table", ft.Transform.from_matrix(M_BASE_TABLE), parent="base")
    until(lambda: publisher.publish("arm", arm[:10], STAMPS[:10], parent="table"),
          lambda: mirror.wait_for("arm", STAMPS[9], 0.05) and "table" in mirror)
    before = mirror.tree()
    caplog.set_level(logging.WARNING, logger="frametree.bus")
    for frame, kind, payload, _ in BAD:
        publisher.session.put(publisher.key(kind, frame), payload)
    publisher.session.put("frametree/default/samples/%0A", b"{}")  # not a frame name
    publisher.session.put("frametree/default/colours/x", b"{}")  # not a kind of message
    wait_until(lambda: mirror.rejected == len(BAD), WAIT)

    def logged_now() -> str:
        return "\n".join(r.getMessage() for r in caplog.records if r.name == "frametree.bus")

    # the two bad keys come after BAD but are not counted as rejected samples: wait for their lines
    wait_until(lambda: "colours/x" in logged_now() and "frame name: expected printable" in logged_now(), WAIT)
    publisher.publish("arm", arm[10:], STAMPS[10:])  # and it goes on following
    assert mirror.wait_for("arm", STAMPS[-1], WAIT)
    after = mirror.tree()
    assert sorted(after) == sorted(before) and after.parent("arm") == "table" and after.parent("base") is None
    assert np.array_equal(after.pose("arm", relative_to="base", at=STAMPS[:10]).dual_quaternion,
                          before.pose("arm", relative_to="base", at=STAMPS[:10]).dual_quaternion)
    logged = logged_now()
    for frame, kind, _, reason in BAD:
        assert reason in logged, (frame, reason, logged)
    assert "frame name: expected printable characters" in logged
    assert ("expected a key frametree/<scene>/samples|static|keyframes|clear/<frame>, "
            "got 'frametree/default/colours/x'") in logged


# --------------------------------------------------------------------------- serve --zenoh
@pytest.fixture
def served(tmp_path) -> Iterator[tuple[ServiceProcess, str]]:
    scene = tmp_path / "scene.yaml"
    scene.write_text(SEED_SCENE)
    here = endpoint()
    with ServiceProcess(scene, extra=["--zenoh-listen", here]) as service:
        yield service, here


def test_serve_zenoh_takes_a_big_message_and_logs_one_beyond_post_samples_limits(served) -> None:
    """50 000 samples in one message (4.6 MB: dropped by zenoh's default congestion control)
    are taken; one of more bytes, or more samples, than ``POST /samples`` takes is refused
    with a log line, not lost without a word."""
    from frametree._service.samples import MAX_SAMPLES, SAMPLE_BODY_BYTES

    service, here = served
    bus = ft.Bus(listen=[endpoint()], connect=[here])
    try:
        wait_until(lambda: list(bus.session.info.peers_zid()), WAIT)
        with ft.Client(service.url) as client:
            until(lambda: bus.publish("probe", ft.Transform.identity(), 0.0, parent="scene"), lambda: "probe" in client)
            n = 50_000
            stamps = 1e-4 * np.arange(n)
            xyz = np.column_stack([np.arange(n), np.ones(n), np.zeros(n)])
            bus.publish("arm", ft.Transform.from_translation(xyz), stamps, parent="scene")
            wait_until(lambda: "arm" in client, 60)
            item = next(f for f in client.snapshot()["frames"] if f["name"] == "arm")
            assert np.array_equal(item["stamps"], stamps)
            assert np.array_equal(ft.Transform.from_dual_quaternion(item["dual_quaternions"]).translation, xyz)
            bus.put_samples("huge", b" " * (SAMPLE_BODY_BYTES + 1))  # refused unread: its size says enough
            wait_until(lambda: "ignored bus samples of 'huge': expected a message of at most" in service.log(), 60)
            many = MAX_SAMPLES + 1
            body = ('{"parent":"scene","samples":[{"stamps":[' + ",".join(f"{k * 1e-5!r}" for k in range(many))
                    + '],"dual_quaternions":[' + ",".join(["[1,0,0,0,0,0,0,0]"] * many) + "]}]}")
            bus.put_samples("many", body.encode())
            wait_until(lambda: f"ignored bus samples of 'many': expected at most {MAX_SAMPLES} samples" in service.log(),
                       120)
            assert "huge" not in client and "many" not in client
    finally:
        bus.close()


def test_serve_zenoh_bridges_both_ways(served, buses) -> None:
    service, here = served
    text = service.scene.read_text()
    bus = ft.Bus(listen=[endpoint()], connect=[here])
    try:
        wait_until(lambda: list(bus.session.info.peers_zid()), WAIT)
        mirror = bus.mirror()
        seen: list[str] = []  # every message on cam's key, ours included
        bus.session.declare_subscriber(bus.key("samples", "cam"), lambda s: seen.append(str(s.key_expr)))
        with ft.Client(service.url) as client:
            # the file's frames are on the bus, as the service has them
            assert sorted(mirror.tree()) == ["container", "prop", "scene"]
            assert mirror.pose("prop", relative_to="scene").approx_equal(client.pose("prop", "scene"), atol=1e-12)
            # HTTP -> bus
            arm, arm_m = arm_samples()
            client.add_samples(declare=[{"frame": "arm", "parent": "container"}])
            until(lambda: client.add_samples(client.sample_list("arm", arm, STAMPS)),
                  lambda: mirror.wait_for("arm", STAMPS[-1], 0.05))
            for t in (0.0, 0.45, 1.3, 1.9):
                assert mirror.pose("arm", relative_to="scene", at=t).approx_equal(
                    client.pose("arm", "scene", at=t), atol=1e-12)
            np.testing.assert_allclose(mirror.pose("arm", relative_to="container", at=STAMPS[6]).as_matrix(),
                                       arm_m[6], atol=1e-9)
            # bus -> HTTP
            cam, cam_m = cam_samples()
            bus.publish("cam", cam, STAMPS, parent="arm")
            wait_until(lambda: "cam" in client, WAIT)
            for k in (2, 11, 19):
                np.testing.assert_allclose(client.pose("cam", "container", at=STAMPS[k]).as_matrix(),
                                           arm_m[k] @ cam_m[k], atol=1e-9)
            # no echo: a later batch over HTTP reaches the bus after any echo of cam would have
            client.add_samples(client.sample_list("arm", arm[:1], [2.0]))
            assert mirror.wait_for("arm", 2.0, WAIT)
            assert seen == [bus.key("samples", "cam")]
            # a follower that starts late asks, and the service answers with its live frames
            late = bus.mirror()
            assert {"arm", "cam"} <= set(late.tree())
            assert np.array_equal(late.pose("cam", relative_to="scene", at=STAMPS).dual_quaternion,
                                  mirror.pose("cam", relative_to="scene", at=STAMPS).dual_quaternion)
            # file frames changed over HTTP reach the bus
            client.set_frame("prop", "container", ft.Transform.from_translation([0, 0, 50]))
            wait_until(lambda: mirror.pose("prop", relative_to="container").approx_equal(
                ft.Transform.from_translation([0, 0, 50]), atol=1e-12), WAIT)
            # what the service cannot take from the bus is logged and dropped
            bus.publish("prop", ft.Transform.identity(), 1.0, parent="container")  # a file frame
            bus.publish("ghost", ft.Transform.identity(), 1.0, parent="nowhere")
            wait_until(lambda: "ignored bus samples of 'ghost'" in service.log(), WAIT)
            assert "ignored bus samples of 'prop'" in service.log()
            assert "ghost" not in client and client.health()
            client.remove_frame("prop")
            wait_until(lambda: "prop" not in mirror, WAIT)
        assert service.scene.read_text() != text  # the set_frame, fsynced as ever ...
        assert "arm" not in service.scene.read_text() and "cam" not in service.scene.read_text()  # ... no samples
    finally:
        bus.close()
    service.stop()
    assert "Application shutdown complete" in service.log()  # the bridge stopped cleanly


def test_serve_zenoh_publishes_static_live_frames_as_static_frames(served) -> None:
    service, here = served
    bus = ft.Bus(listen=[endpoint()], connect=[here])
    try:
        wait_until(lambda: list(bus.session.info.peers_zid()), WAIT)
        mirror = bus.mirror()
        with ft.Client(service.url) as client:
            mast = ft.Transform.from_axis_angle([0, 0, 1], 30, degrees=True, translation=[0, 0, 150])
            client.add_samples(client.sample_list("mast", mast, [4.0]),
                               declare=[{"frame": "mast", "parent": "container", "static": True}])
            wait_until(lambda: "mast" in mirror, WAIT)
            want = homogeneous(ry(math.radians(30)), np.zeros(3)) @ homogeneous(rz(math.radians(30)),
                                                                              np.array([0, 0, 150.0]))
            np.testing.assert_allclose(mirror.pose("mast", relative_to="scene").as_matrix(), want, atol=1e-9)
            assert not mirror.tree().is_dynamic("mast")
            client.remove_frame("mast")
            wait_until(lambda: "mast" not in mirror, WAIT)
    finally:
        bus.close()


# --------------------------------------------------------------------------- keyframed frames
def test_keyframes_are_held_whole_and_replaced(buses) -> None:
    publisher = buses()
    mirror = buses().mirror(history=10.0)
    publisher.publish_static("base", ft.Transform.identity(), parent=None)
    stamps = np.array([0.0, 12.0, 25.0])  # further apart than the mirror's history window
    turns = ft.Transform.from_matrix(np.array([homogeneous(rz(math.radians(a)), [a / 10, 0, 0]) for a in (0, 60, 90)]))
    until(lambda: publisher.publish_keyframes("platter", turns, stamps, parent="base", interpolation="sclerp"),
          lambda: mirror.wait_for("platter", 25.0, 0.05))
    got_stamps, _ = mirror.tree().samples("platter")
    assert got_stamps.tolist() == [0.0, 12.0, 25.0] and mirror.tree().interpolation("platter") == "sclerp"
    np.testing.assert_allclose(mirror.pose("platter", relative_to="base", at=12.0).as_matrix(),
                               homogeneous(rz(math.radians(60)), [6, 0, 0]), atol=1e-9)
    publisher.publish_keyframes("platter", turns[1:], [1.0, 2.0], parent="base")  # replaces, not adds
    wait_until(lambda: mirror.tree().samples("platter")[0].tolist() == [1.0, 2.0], WAIT)
    assert mirror.tree().interpolation("platter") == "linear"
    publisher.publish("arm", turns[:1], [5.0], parent="platter")  # a live frame below it
    assert mirror.wait_for("arm", 5.0, WAIT)
    late = buses().mirror()  # asks, and gets the keyframes as last published
    assert late.tree().samples("platter")[0].tolist() == [1.0, 2.0]
    # samples on a keyframed frame's key are refused; so are keyframes of a live frame
    publisher.session.put(publisher.key("samples", "platter"), samples_of("base", 3.0))
    publisher.session.put(publisher.key("keyframes", "arm"), samples_of("platter", 3.0))
    wait_until(lambda: mirror.rejected == 2, WAIT)
    assert mirror.tree().samples("platter")[0].tolist() == [1.0, 2.0]
    publisher.remove_static("platter")  # a delete of another kind than the frame's: ignored
    publisher.remove_keyframes("platter")  # arm hangs below it: a root standing in for it
    wait_until(lambda: mirror.tree().parent("platter") is None, WAIT)
    assert not mirror.tree().is_dynamic("platter") and mirror.tree().parent("arm") == "platter"
    assert mirror.rejected == 2


def samples_of(parent: str, stamp: float) -> bytes:
    return json.dumps({"parent": parent, "samples": [{"stamp": stamp, "translation": [0, 0, 0]}]}).encode()


KEYFRAMED_SCENE = """\
frametree: 1
units: {angle: deg, length: m}
frames:
  room: {}
  stand:
    parent: room
    translation: [1, 0, 0.5]
  platter:
    parent: stand
    interpolation: sclerp
    keyframes:
      - {t: 0, translation: [0.3, 0, 0], rotation: {axis: [0, 0, 1], angle: 0}}
      - {t: 12, translation: [0.3, 0, 0], rotation: {axis: [0, 0, 1], angle: 90}}
      - {t: 30, translation: [0, 0.3, 0], rotation: {axis: [0, 0, 1], angle: 180}}
  cup:
    parent: platter
    translation: [0, 0.2, 0.05]
"""

EDITED = """\
  platter:
    parent: stand
    keyframes:
      - {t: 5, rotation: {axis: [1, 0, 0], angle: 10}}
      - {t: 6, rotation: {axis: [1, 0, 0], angle: 40}}
"""


def agree(mirror: ft.BusMirror, scene: str, times: list[float]) -> bool:
    """Whether ``mirror`` has ``scene``'s frames with the poses ``load_scene`` gives, at ``times``."""
    want = ft.loads_scene(scene)
    try:
        return sorted(mirror.tree()) == sorted(want) and all(
            np.all(mirror.pose(f, relative_to="room", at=times).approx_equal(
                want.pose(f, relative_to="room", at=times), atol=1e-12)) for f in ("platter", "cup"))
    except ft.FrameTreeError:  # not all there yet
        return False


def test_serve_zenoh_publishes_the_file_keyframes(tmp_path) -> None:
    scene = tmp_path / "scene.yaml"
    scene.write_text(KEYFRAMED_SCENE)
    here = endpoint()
    with ServiceProcess(scene, extra=["--zenoh-listen", here]) as service:
        bus = ft.Bus(listen=[endpoint()], connect=[here])
        try:
            wait_until(lambda: list(bus.session.info.peers_zid()), WAIT)
            mirror = bus.mirror()  # started after the service: it asks for the keyframes
            times = [0.0, 3.7, 12.0, 20.5, 30.0]
            assert agree(mirror, KEYFRAMED_SCENE, times)
            assert mirror.tree().interpolation("platter") == "sclerp"
            np.testing.assert_allclose(mirror.pose("cup", relative_to="room", at=12.0).as_matrix(),  # by hand
                                       homogeneous(np.eye(3), [1, 0, 0.5]) @ homogeneous(rz(math.pi / 2), [0.3, 0, 0])
                                       @ homogeneous(np.eye(3), [0, 0.2, 0.05]), atol=1e-12)
            # an edit of the keyframes in the file (fewer of them, other poses, linear) reaches it
            edited = KEYFRAMED_SCENE.replace(KEYFRAMED_SCENE[KEYFRAMED_SCENE.index("  platter:"):
                                                             KEYFRAMED_SCENE.index("  cup:")], EDITED)
            scene.write_text(edited)
            wait_until(lambda: agree(mirror, edited, [5.0, 5.25, 5.5, 6.0]), WAIT)
            assert mirror.tree().samples("platter")[0].tolist() == [5.0, 6.0]
            assert agree(bus.mirror(), edited, [5.0, 5.5, 6.0])  # a late follower too
            # a keyframed frame turned static, then removed from the file
            still = edited.replace(EDITED, "  platter: {parent: stand, translation: [0, 0, 1]}\n")
            scene.write_text(still)
            wait_until(lambda: agree(mirror, still, [0.0]), WAIT)
            assert not mirror.tree().is_dynamic("platter")
            gone = still.replace("  platter: {parent: stand, translation: [0, 0, 1]}\n", "").replace(
                "parent: platter", "parent: stand")
            scene.write_text(gone)
            wait_until(lambda: "platter" not in mirror and mirror.tree().parent("cup") == "stand", WAIT)
            scene.write_text(KEYFRAMED_SCENE)  # and back
            wait_until(lambda: agree(mirror, KEYFRAMED_SCENE, times), WAIT)
            assert mirror.rejected == 0
        finally:
            bus.close()


# --------------------------------------------------------------------------- joints on the bus
JOINTS_SCENE = """\
frametree: 1
units: {angle: deg, length: m}
frames:
  base: {}
  arm:
    parent: base
    translation: [0, 0, 1]
    keyframes:
      - {t: 0, position: 0}
      - {t: 2, position: 270}
    joint: {type: continuous, axis: [0, 0, 1], name: shoulder}
  full:
    parent: base
    keyframes:
      - {t: 0, position: 0}
      - {t: 2, position: 360}
    joint: {type: continuous, axis: [0, 0, 1]}
  finger:
    parent: arm
    translation: [0.1, 0, 0]
    joint: {type: revolute, axis: [0, 0, 1], limits: [-200, 200], mimic: {joint: shoulder, multiplier: 0.5}}
  hand: {parent: arm, translation: [1, 0, 0]}
  wrist:
    parent: hand
    joint: {type: revolute, axis: [1, 0, 0], position: 10, limits: [-90, 90], name: twist}
"""


def joint_oracle(t: float, twist: float = 10.0) -> dict[str, np.ndarray]:
    """Each frame's pose in ``base`` at ``t``: arm and full turned about z by the keyframed angle
    (``np.interp``, the way the joint went), the finger by half the arm's, the wrist by ``twist`` about x."""
    arm_deg, full_deg = np.interp(t, [0, 2], [0, 270]), np.interp(t, [0, 2], [0, 360])
    arm = homogeneous(rz(math.radians(arm_deg)), [0, 0, 1])
    hand = arm @ homogeneous(np.eye(3), [1, 0, 0])
    return {"arm": arm, "full": homogeneous(rz(math.radians(full_deg)), [0, 0, 0]), "hand": hand,
            "finger": arm @ homogeneous(rz(math.radians(arm_deg / 2)), [0.1, 0, 0]),
            "wrist": hand @ homogeneous(rx(math.radians(twist)), [0, 0, 0])}


def joints_agree(mirror: ft.BusMirror, twist: float = 10.0) -> bool:
    try:
        return all(np.allclose(mirror.pose(frame, relative_to="base", at=t).as_matrix(), want, atol=1e-12)
                   for t in (0.25, 1.0, 1.5, 2.0) for frame, want in joint_oracle(t, twist).items())
    except ft.FrameTreeError:  # not all there yet
        return False


def test_a_bus_mirror_carries_joints_as_joints(tmp_path) -> None:
    scene = tmp_path / "scene.yaml"
    scene.write_text(JOINTS_SCENE)
    here = endpoint()
    with ServiceProcess(scene, extra=["--zenoh-listen", here]) as service:
        bus = ft.Bus(listen=[endpoint()], connect=[here])
        try:
            wait_until(lambda: list(bus.session.info.peers_zid()), WAIT)
            mirror = bus.mirror()  # started after the service: it asks
            wait_until(lambda: joints_agree(mirror), WAIT)
            # the long way round: 135 degrees about +z at t = 1, not 45 about -z; 0 -> 360 turns
            np.testing.assert_allclose(mirror.pose("hand", relative_to="base", at=1.0).as_matrix(),
                                       homogeneous(rz(math.radians(135)), [0, 0, 1]) @ homogeneous(np.eye(3), [1, 0, 0]),
                                       atol=1e-12)
            np.testing.assert_allclose(mirror.pose("full", relative_to="base", at=1.0).as_matrix(),
                                       homogeneous(rz(math.pi), [0, 0, 0]), atol=1e-12)
            tree = mirror.tree()  # the joints themselves, as the service has them
            assert tree.joints() == {"shoulder": "arm", "full": "full", "finger": "finger", "twist": "wrist"}
            assert tree.joint("finger").mimic == ft.Mimic("shoulder", 0.5, 0.0)
            assert tree.joint("wrist").limits == pytest.approx((-math.pi / 2, math.pi / 2))
            assert tree.joint("arm").type == "continuous" and tree.interpolation("arm") == "linear"
            stamps, positions = tree.joint_samples("arm")
            assert stamps.tolist() == [0.0, 2.0]
            np.testing.assert_allclose(positions, [0, math.radians(270)], atol=1e-15)
            with ft.Client(service.url) as client:  # the service agrees
                for t in (0.25, 1.0, 1.5):
                    for frame, want in joint_oracle(t).items():
                        np.testing.assert_allclose(client.pose(frame, "base", at=t).as_matrix(), want, atol=1e-9)
                # a static joint moved over HTTP reaches the bus as a joint change
                client.set_joints({"twist": 40})
                wait_until(lambda: joints_agree(mirror, twist=40.0), WAIT)
                assert mirror.tree().joint("wrist").position == pytest.approx(math.radians(40))
            # an edit of the keyframes in the file: the moving joint and its follower swing the new way
            scene.write_text(JOINTS_SCENE.replace("position: 270}", "position: -270}"))
            wait_until(lambda: np.allclose(mirror.pose("finger", relative_to="base", at=1.0).as_matrix(),
                                           homogeneous(rz(math.radians(-135)), [0, 0, 1])
                                           @ homogeneous(rz(math.radians(-67.5)), [0.1, 0, 0]), atol=1e-12), WAIT)
            late = bus.mirror()  # a late follower too
            assert late.tree().joint_samples("arm")[1].tolist() == pytest.approx([0, -math.radians(270)])
            assert mirror.rejected == 0 and late.rejected == 0
        finally:
            bus.close()



def test_published_joints_reach_a_follower_in_any_order(buses) -> None:
    publisher = buses()
    mirror = buses().mirror()
    tree = ft.loads_scene(JOINTS_SCENE)
    from frametree._service.events import joint_data

    publisher.publish_static("base", ft.Transform.identity(), parent=None)
    finger, arm = joint_data(tree, "finger"), joint_data(tree, "arm")
    # the follower first: it waits for the joint it mimics
    until(lambda: publisher.publish_joint("finger", finger, parent="arm", interpolation="linear"),
          lambda: "finger" in mirror._waiting)
    assert "finger" not in mirror
    publisher.publish_joint("arm", arm, parent="base", interpolation="linear", stamps=[0.0, 2.0],
                            positions=[0.0, math.radians(270)])
    wait_until(lambda: "finger" in mirror, WAIT)
    for t in (0.5, 1.0, 1.5):
        want = joint_oracle(t)
        for frame in ("arm", "finger"):
            np.testing.assert_allclose(mirror.pose(frame, relative_to="base", at=t).as_matrix(), want[frame],
                                       atol=1e-12)
    # what a follower could not use is refused at the publisher
    with pytest.raises(ft.FrameTreeError, match="joint"):
        publisher.publish_joint("bad", {**arm, "type": "hinge"}, parent="base")
    with pytest.raises(ft.FrameTreeError, match="as many positions as stamps"):
        publisher.publish_joint("bad", arm, parent="base", interpolation="linear", stamps=[0.0], positions=[0, 1])
    # the moving joint turned static, then an edge that is no joint: followers follow
    publisher.publish_joint("arm", {**arm, "position": 0.5}, parent="base")
    wait_until(lambda: not mirror.tree().is_dynamic("arm"), WAIT)
    np.testing.assert_allclose(mirror.pose("finger", relative_to="base").as_matrix(),
                               homogeneous(rz(0.5), [0, 0, 1]) @ homogeneous(rz(0.25), [0.1, 0, 0]), atol=1e-12)
    assert mirror.rejected == 0
