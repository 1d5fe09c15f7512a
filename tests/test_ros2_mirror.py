"""``Ros2Mirror``'s tf2 rules and ``Ros2Publisher``'s checks, on loopback through a router configured
as rmw_zenohd is. Messages come from a raw zenoh publisher in this process that builds them with
rosbags and ``struct`` (not frametree's codec), so bad ones can be sent too."""

from __future__ import annotations

import json
import math
import struct
import subprocess
import sys
import time
from collections.abc import Iterator

import numpy as np
import pytest
from oracles import homogeneous, rz
from ros2_helpers import TF_HASH, TF_TYPE
from service_helpers import wait_until

import frametree as ft

zenoh = pytest.importorskip("zenoh")
pytest.importorskip("zenoh.ext")
pytest.importorskip("rosbags")

WAIT = 20.0


def cdr(transforms: list[tuple]) -> bytes:
    """A TFMessage of ``(stamp_s, parent, child, xyz, xyzw)`` by rosbags."""
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    msg = t["tf2_msgs/msg/TFMessage"](transforms=[
        t["geometry_msgs/msg/TransformStamped"](
            header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](
                sec=int(s), nanosec=round((s - int(s)) * 1e9)), frame_id=p),
            child_frame_id=c, transform=t["geometry_msgs/msg/Transform"](
                translation=t["geometry_msgs/msg/Vector3"](x=v[0], y=v[1], z=v[2]),
                rotation=t["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])))
        for s, p, c, v, q in transforms])
    return bytes(store.serialize_cdr(msg, "tf2_msgs/msg/TFMessage"))


class Talker:
    """A raw rmw_zenoh-style publisher on /tf and /tf_static of domain 0 (prefix: a namespace)."""

    def __init__(self, endpoint: str, prefix: str = "") -> None:
        cfg = zenoh.Config()
        cfg.insert_json5("mode", '"client"')
        cfg.insert_json5("connect/endpoints", json.dumps([endpoint]))
        self.session = zenoh.open(cfg)
        self.prefix, self.seq = prefix, 0

    def put(self, topic: str, transforms: list[tuple], attachment: bytes | None = b"") -> None:
        self.seq += 1
        if attachment == b"":
            attachment = struct.pack("<qqB16s", self.seq, time.time_ns(), 16, bytes(16))
        self.session.put(f"0/{self.prefix}{topic}/{TF_TYPE}/{TF_HASH}", cdr(transforms), attachment=attachment)

    def close(self) -> None:
        self.session.close()


I = (0.0, 0.0, 0.0, 1.0)


@pytest.fixture
def follow(router) -> Iterator:
    """``follow(**mirror options)``: a mirror and a talker, the talker's /tf seen by the mirror."""
    made = []

    def make(**options):
        mirror = ft.Ros2Mirror(router, **options)
        talker = Talker(router)
        made.extend([mirror, talker])
        wait_until(lambda: (talker.put("tf", [(1.0, "sync_parent", "sync", (0, 0, 0), I)]), "sync" in mirror)[1],
                   WAIT, interval=0.1)
        return mirror, talker

    yield make
    for thing in reversed(made):
        thing.close()


def settle(mirror, talker: Talker) -> None:
    """Wait until the mirror took the talker's messages so far (one marker message after them)."""
    marker = f"marker_{talker.seq}"
    talker.put("tf", [(1.0, "sync_parent", marker, (0, 0, 0), I)])
    assert mirror.wait_for(marker, timeout=WAIT)


def test_a_frames_kind_is_that_of_its_first_message(follow):
    mirror, talker = follow()
    talker.put("tf_static", [(0.0, "base", "arm", (1, 0, 0), I)])
    talker.put("tf", [(5.0, "base", "arm", (2, 0, 0), I)])  # tf2: replaces the static's value
    talker.put("tf", [(5.0, "odom", "base", (0, 1, 0), I)])
    talker.put("tf_static", [(6.0, "odom", "base", (0, 3, 0), I)])  # tf2: a sample at its stamp
    settle(mirror, talker)
    tree = mirror.tree()
    assert not tree.is_dynamic("arm") and np.allclose(tree.transform("arm").translation, [2, 0, 0])
    assert tree.is_dynamic("base") and tree.time_range("base") == (5.0, 6.0)
    assert np.allclose(mirror.pose("base", relative_to="odom", at=5.5).translation, [0, 2, 0])
    assert mirror.rejected == 0


def test_out_of_order_samples_and_the_history_window(follow):
    mirror, talker = follow(history=1.0)
    for stamp in (10.0, 10.5, 10.25):
        talker.put("tf", [(stamp, "odom", "base", (stamp, 0, 0), I)])
    talker.put("tf", [(8.0, "odom", "base", (99, 0, 0), I)])  # older than the window: dropped (TF_OLD_DATA)
    settle(mirror, talker)
    stamps, _ = mirror.tree().samples("base")
    assert stamps.tolist() == [10.0, 10.25, 10.5] and mirror.rejected == 1
    assert np.allclose(mirror.pose("base", relative_to="odom", at=10.375).translation, [10.375, 0, 0])


def test_a_clock_that_jumps_back_clears_a_frames_samples_when_asked(follow):
    mirror, talker = follow(jump_back=0.5)
    talker.put("tf_static", [(0.0, "map", "odom", (1, 0, 0), I)])
    for stamp in (100.0, 100.1):
        talker.put("tf", [(stamp, "odom", "base", (stamp, 0, 0), I)])
        talker.put("tf", [(stamp, "base", "wheel", (0, stamp, 0), I)])
    talker.put("tf", [(100.05, "odom", "base", (5, 0, 0), I)])  # out of order, not a jump
    talker.put("tf", [(2.0, "odom", "base", (2, 0, 0), I)])  # a looping bag
    settle(mirror, talker)
    tree = mirror.tree()
    assert tree.time_range("base") == (2.0, 2.0)
    assert tree.time_range("wheel") == (100.0, 100.1)  # until its own stamps jump back
    talker.put("tf", [(2.0, "base", "wheel", (0, 2, 0), I)])
    settle(mirror, talker)
    assert mirror.tree().time_range("wheel") == (2.0, 2.0)
    assert np.allclose(mirror.pose("wheel", relative_to="map", at=2.0).translation, [3, 2, 0])
    assert not tree.is_dynamic("odom") and mirror.rejected == 0


def test_without_jump_back_a_jump_back_is_too_old(follow):
    mirror, talker = follow()
    talker.put("tf", [(100.0, "odom", "base", (1, 0, 0), I)])
    talker.put("tf", [(2.0, "odom", "base", (2, 0, 0), I)])
    settle(mirror, talker)
    assert mirror.tree().time_range("base") == (100.0, 100.0) and mirror.rejected == 1


def test_parents_heard_of_later_cycles_and_new_parents(follow):
    mirror, talker = follow()
    yaw = 0.3
    talker.put("tf_static", [(0.0, "base", "laser", (0.5, 0, 0), (0, 0, math.sin(yaw / 2), math.cos(yaw / 2)))])
    assert_root = None
    settle(mirror, talker)
    assert mirror.tree().parent("base") is assert_root  # a root standing in for it
    talker.put("tf", [(1.0, "odom", "base", (1, 2, 0), I)])
    talker.put("tf_static", [(0.0, "laser", "odom", (0, 0, 0), I)])  # would close a cycle: left out
    talker.put("tf", [(1.0, "odom", "odom", (0, 0, 0), I)])  # its own parent: left out
    settle(mirror, talker)
    tree = mirror.tree()
    assert tree.parent("base") == "odom" and tree.parent("odom") is None and mirror.rejected == 2
    expected = homogeneous(np.eye(3), np.array([1, 2, 0])) @ homogeneous(rz(yaw), np.array([0.5, 0, 0]))
    assert np.allclose(mirror.pose("laser", relative_to="odom").as_matrix(), expected, atol=1e-12)
    talker.put("tf", [(3.0, "map", "base", (7, 0, 0), I)])  # a new parent: its samples start again there
    settle(mirror, talker)
    tree = mirror.tree()
    assert tree.parent("base") == "map" and tree.time_range("base") == (3.0, 3.0)


@pytest.mark.parametrize("attachment", [None, b"\x0asource_gid" + bytes(66), bytes(32)])
def test_a_message_without_rmw_zenohs_attachment_is_left_out(follow, attachment):
    mirror, talker = follow()
    talker.put("tf", [(1.0, "odom", "base", (1, 0, 0), I)], attachment=attachment)
    settle(mirror, talker)
    assert "base" not in mirror and mirror.rejected == 1


def test_namespaced_topics(router):
    with ft.Ros2Mirror(router, namespace="/robot1", mode="peer") as ours, ft.Ros2Mirror(router) as plain, \
            ft.Ros2Publisher(router, namespace="/robot1") as publisher:
        def sent() -> bool:
            publisher.publish("base", ft.Transform.from_translation([1, 0, 0]), parent="odom", stamp=1.0)
            return "base" in ours
        wait_until(sent, WAIT, interval=0.1)
        publisher.send_static("laser", ft.Transform.from_translation([0, 1, 0]), parent="base")
        publisher.send_static("camera", ft.Transform.from_translation([0, 0, 1]), parent="base")
        assert ours.wait_for("camera", timeout=WAIT) and ours.wait_for("laser", timeout=WAIT)
        assert np.allclose(ours.pose("camera", relative_to="odom").translation, [1, 0, 1])
        assert len(plain.tree()) == 0 and "robot1" in ours.url


def test_several_namespaces_into_one_tree_each_with_its_prefix(router):
    # two robots naming their links alike, and the domain's own /tf, into one mirror
    namespaces = {"": "", "/robot1": "robot1/", "/robot2/": "robot2/"}
    robots = {name: Talker(router, prefix=f"{name}/") for name in ("robot1", "robot2")}
    plain = Talker(router)
    poses = {"robot1": ((1.0, 0.0, 0.0), 0.5, (0.2, 0.0, 0.1)), "robot2": ((0.0, 2.0, 0.0), -1.0, (0.0, 0.3, 0.0))}
    try:
        with ft.Ros2Mirror(router, namespace=namespaces) as mirror:
            assert mirror.namespaces == {"": "", "/robot1": "robot1/", "/robot2": "robot2/"}

            def heard() -> bool:
                for name, (xyz, yaw, laser) in poses.items():
                    turn = (0, 0, math.sin(yaw / 2), math.cos(yaw / 2))
                    robots[name].put("tf", [(1.0, "odom", "base_link", xyz, turn)])
                    robots[name].put("tf_static", [(0.0, "base_link", "laser", laser, I)])
                plain.put("tf", [(1.0, "map", "beacon", (5, 5, 0), I)])
                return all(f in mirror for f in ("robot1/laser", "robot2/laser", "beacon"))
            wait_until(heard, WAIT, interval=0.1)
            tree = mirror.tree()
            assert sorted(tree) == ["beacon", "map", "robot1/base_link", "robot1/laser", "robot1/odom",
                                    "robot2/base_link", "robot2/laser", "robot2/odom"]
            assert not tree.is_dynamic("robot1/laser") and tree.is_dynamic("robot2/base_link")
            for name, (xyz, yaw, laser) in poses.items():
                want = homogeneous(rz(yaw), np.array(xyz)) @ homogeneous(np.eye(3), np.array(laser))
                got = mirror.pose(f"{name}/laser", relative_to=f"{name}/odom").as_matrix()
                assert np.allclose(got, want, atol=1e-12)
            assert mirror.rejected == 0
    finally:
        for talker in (*robots.values(), plain):
            talker.close()
    with pytest.raises(ft.FrameTreeError, match="namespace '/robot1': prefix: expected"):
        ft.Ros2Mirror(router, namespace={"/robot1": "robot\t1/"})
    with pytest.raises(ft.FrameTreeError, match="expected at least one namespace"):
        ft.Ros2Mirror(router, namespace=[])


def test_a_static_message_holds_every_static_sent(router):
    with ft.Ros2Publisher(router) as publisher:
        publisher.send_static("a", ft.Transform.from_translation([1, 0, 0]), parent="base")
        publisher.send_static("b", ft.Transform.from_translation([0, 1, 0]), parent="base")
        publisher.send_static("a", ft.Transform.from_translation([2, 0, 0]), parent="base")  # replaces
        with ft.Ros2Mirror(router) as late:  # the cache holds one message: it must hold them all
            assert late.wait_for("a", timeout=WAIT) and late.wait_for("b", timeout=WAIT)
            assert np.allclose(late.pose("a", relative_to="base").translation, [2, 0, 0])


def test_publisher_and_mirror_refuse_what_they_cannot_send_or_reach(router):
    with ft.Ros2Publisher(router) as publisher:
        with pytest.raises(ft.FrameTreeError, match="tf2 drops a leading '/'"):
            publisher.send_static("/a", ft.Transform.identity(), parent="base")
        with pytest.raises(ft.FrameTreeError, match="expected a parent other than itself"):
            publisher.send_static("a", ft.Transform.identity(), parent="a")
        with pytest.raises(ft.FrameTreeError, match="stamp: expected 2 finite"):
            publisher.publish("a", ft.Transform.from_translation([[0, 0, 0], [1, 0, 0]]), parent="b", stamp=[1.0])
        odd = ft.FrameTree(length_unit="furlong")
        odd.add_frame("x")
        odd.add_frame("y", "x", ft.Transform.from_translation([1, 0, 0]))
        with pytest.raises(ft.FrameTreeError, match="ROS lengths are metres"):
            publisher.publish_static(odd)
    with pytest.raises(ft.FrameTreeError, match="mode: expected 'client' or 'peer'"):
        ft.Ros2Mirror(router, mode="router")
    with pytest.raises(ft.FrameTreeError, match="namespace: expected a ROS name"):
        ft.Ros2Mirror(router, namespace="robot 1")
    with pytest.raises(ft.FrameTreeError, match="jump_back: expected a non-negative number of seconds"):
        ft.Ros2Mirror(router, jump_back=-1)


def test_a_missing_extra_names_the_install(monkeypatch):
    import frametree._ros2.codec as codec
    monkeypatch.setitem(sys.modules, "zenoh", None)
    with pytest.raises(ft.MissingExtraError, match=r"pip install 'frametree\[ros2\]'"):
        ft.Ros2Mirror()
    monkeypatch.undo()
    monkeypatch.setitem(sys.modules, "rosbags.typesys", None)
    codec.typestore.cache_clear()
    try:
        with pytest.raises(ft.MissingExtraError, match=r"rosbags.*pip install 'frametree\[ros2\]'"):
            ft.Ros2Publisher()
    finally:
        monkeypatch.undo()
        codec.typestore.cache_clear()


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "frametree", *args], capture_output=True, text=True, timeout=120)


def test_the_command_line_reads_a_domain(router):
    with ft.Ros2Publisher(router) as publisher:
        publisher.send_static("laser", ft.Transform.from_translation([0.25, 0, 0.5]), parent="base_link")
        publisher.send_static("base_link", ft.Transform.from_axis_angle([0, 0, 1], 90, degrees=True), parent="odom")
        done = _cli("ros2-echo", "laser", "--in", "odom", "--connect", router, "--timeout", "20")
        assert done.returncode == 0, done.stderr
        report = json.loads(done.stdout)
        expected = homogeneous(rz(math.pi / 2), np.zeros(3)) @ homogeneous(np.eye(3), np.array([0.25, 0, 0.5]))
        assert np.allclose(report["matrix"], expected, atol=1e-12) and report["path"] == ["odom", "base_link", "laser"]
        done = _cli("ros2-frames", "--connect", router, "--listen", "2")
        assert done.returncode == 0, done.stderr
        lines = [json.loads(line) for line in done.stdout.splitlines()]
        assert {"frame": "laser", "parent": "base_link"} in lines and {"frame": "odom", "parent": None} in lines
        with ft.Ros2Publisher(router, namespace="/robot1") as robot1:  # where, one shot; a namespace with its prefix
            robot1.send_static("laser", ft.Transform.from_translation([0, 0.5, 0]), parent="base_link")
            done = _cli("ros2-where", "robot1/laser", "--namespace", "/robot1=robot1/", "--namespace", "",
                        "--connect", router, "--format", "json", "--timeout", "20")
            assert done.returncode == 0, done.stderr
            report = json.loads(done.stdout)
            assert report["path"] == ["robot1/base_link", "robot1/laser"]
            assert report["relative_to"] == "robot1/base_link"
            assert np.allclose(report["matrix"], homogeneous(np.eye(3), np.array([0, 0.5, 0])), atol=1e-12)
        done = _cli("ros2-where", "laser", "--in", "odom", "--connect", router, "--timeout", "20")
        assert done.returncode == 0, done.stderr
        assert done.stdout.startswith("laser in odom    (path: odom -> base_link -> laser)")
        assert "translation" in done.stdout and " m" in done.stdout
    done = _cli("ros2-echo", "laser", "--in", "odom", "--connect", router, "--timeout", "0.5")
    assert done.returncode == 4 and "no pose of 'laser' in 'odom' on ROS 2 domain 0 within 0.5 s" in done.stderr
    done = _cli("ros2-where", "laser", "--connect", router, "--timeout", "0.5", "--at", "3")
    assert done.returncode == 4 and "no pose of 'laser' in 'its root' at t=3 s on ROS 2 domain 0" in done.stderr
    done = _cli("ros2-echo", "laser", "--in", "odom", "--namespace", "bad name", "--connect", router)
    assert done.returncode == 4 and "namespace: expected a ROS name" in done.stderr


def test_humble_keys_carry_no_type_hash(router):
    from frametree._ros2 import keys
    assert keys.data_key(0, "/tf", type_hash=keys.type_hash("humble")) == \
        "0/tf/tf2_msgs::msg::dds_::TFMessage_/TypeHashNotSupported"
    with pytest.raises(ft.FrameTreeError, match="distro: expected one of jazzy, kilted, rolling, humble"):
        keys.type_hash("iron")
    talker = Talker(router)
    with ft.Ros2Mirror(router, distro="humble") as humble, ft.Ros2Mirror(router) as jazzy:
        def sent() -> bool:
            talker.session.put("0/tf/tf2_msgs::msg::dds_::TFMessage_/TypeHashNotSupported",
                               cdr([(1.0, "odom", "base", (1, 0, 0), I)]),
                               attachment=struct.pack("<qqB16s", 1, time.time_ns(), 16, bytes(16)))
            return "base" in humble
        wait_until(sent, WAIT, interval=0.1)
        assert "base" not in jazzy  # Humble and Jazzy keys do not meet, as their nodes do not
    talker.close()


def test_a_payload_that_is_not_a_tfmessage_is_left_out_and_following_goes_on(follow):
    mirror, talker = follow()
    key = f"0/tf/{TF_TYPE}/{TF_HASH}"
    good = struct.pack("<qqB16s", 1, time.time_ns(), 16, bytes(16))
    talker.session.put(key, b"\x00\x01\x00\x00" + b"\xff" * 7, attachment=good)
    talker.session.put(key, b"\x00\x00\x00\x00" + bytes(40), attachment=good)  # big-endian CDR: refused
    talker.put("tf", [(1.0, "odom", "base", (1, 0, 0), I)])
    settle(mirror, talker)
    assert "base" in mirror and mirror.rejected == 2
