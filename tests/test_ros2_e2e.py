"""ROS 2 over rmw_zenoh end to end on loopback: a zenoh router started from rmw_zenoh's default router
configuration (tests/data/rmw_zenoh), a "ROS node" played by a second process that speaks the
contract with zenoh and rosbags only (tests/ros2_node.py), and frametree's ``Ros2Mirror`` and
``Ros2Publisher`` as clients of the router. No ROS 2 runs here. Every wait is bounded.
"""

from __future__ import annotations

import json
import math
import queue
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from oracles import homogeneous, rx, rz
from ros2_helpers import TF_HASH
from service_helpers import ServiceProcess, wait_until

import frametree as ft

zenoh = pytest.importorskip("zenoh")
pytest.importorskip("zenoh.ext")
pytest.importorskip("rosbags")

HERE = Path(__file__).parent
NODE = HERE / "ros2_node.py"
WAIT = 20.0


class Node:
    """The node process, its output lines read by a thread (every read bounded)."""

    def __init__(self, *args: str) -> None:
        self.process = subprocess.Popen([sys.executable, str(NODE), *args], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, text=True)
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.process.stdout:  # type: ignore[union-attr]
            self.lines.put(line.strip())

    def expect(self, text: str) -> None:
        assert self.next() == text

    def next(self) -> str:
        try:
            return self.lines.get(timeout=WAIT)
        except queue.Empty:
            raise AssertionError(f"the node said nothing within {WAIT} s") from None

    def json_lines(self, count: int) -> list[dict]:
        return [json.loads(self.next()) for _ in range(count)]

    def send(self, line: str) -> None:
        self.process.stdin.write(line + "\n")  # type: ignore[union-attr]
        self.process.stdin.flush()  # type: ignore[union-attr]

    def stop(self) -> None:
        try:
            self.process.stdin.close()  # type: ignore[union-attr]
            self.process.wait(10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(5)


def quaternion_z(angle: float) -> list[float]:
    return [0.0, 0.0, math.sin(angle / 2), math.cos(angle / 2)]


def quaternion_x(angle: float) -> list[float]:
    return [math.sin(angle / 2), 0.0, 0.0, math.cos(angle / 2)]


# --------------------------------------------------------------------------- the robot's frames
MAP_ODOM = (1.0, -2.0, 0.0, 0.25)  # x, y, z, yaw
BASE_LASER = ((0.2, 0.0, 0.1), math.pi / 2)  # about x
BASE_CAMERA = ((0.1, 0.05, 0.3), -0.4)
STAMPS = [(100, k * 100_000_000) for k in range(20)]


def base_at(k: float) -> np.ndarray:
    """odom -> base_link at sample k (fractions interpolate: x and yaw are linear in k)."""
    return homogeneous(rz(math.radians(5 * k)), np.array([0.1 * k, 0.5, 0.0]))


def robot_messages() -> list[dict]:
    statics = [[0, 0, "map", "odom", list(MAP_ODOM[:3]), quaternion_z(MAP_ODOM[3])],
               [0, 0, "base_link", "laser", list(BASE_LASER[0]), quaternion_x(BASE_LASER[1])],
               [0, 0, "/base_link", "camera", list(BASE_CAMERA[0]), quaternion_x(BASE_CAMERA[1])]]
    order = list(range(20))
    order[10], order[11] = 11, 10  # one pair out of order, as a network may deliver them
    moving = [{"topic": "tf", "transforms": [[*STAMPS[k], "odom", "base_link", [0.1 * k, 0.5, 0.0],
                                              quaternion_z(math.radians(5 * k))]]} for k in order]
    return [{"topic": "tf_static", "transforms": statics}, *moving]


def oracle(frame: str, k: float) -> np.ndarray:
    """tf_map_frame at sample k, by 4x4 products."""
    map_odom = homogeneous(rz(MAP_ODOM[3]), np.array(MAP_ODOM[:3]))
    below = {"laser": homogeneous(rx(BASE_LASER[1]), np.array(BASE_LASER[0])),
             "camera": homogeneous(rx(BASE_CAMERA[1]), np.array(BASE_CAMERA[0])), "base_link": np.eye(4)}[frame]
    return map_odom @ base_at(k) @ below


def test_a_ros_nodes_tf_and_late_joined_tf_static_reach_a_mirror(router):
    node = Node("talk", router, "0", json.dumps(robot_messages()))
    try:
        node.expect("static")  # published before any mirror exists: the mirror joins late
        with ft.Ros2Mirror(router) as mirror:
            assert mirror.wait_for("camera", timeout=WAIT) and mirror.wait_for("odom", timeout=WAIT)
            tree = mirror.tree()
            assert tree.parent("laser") == "base_link" and tree.parent("camera") == "base_link"  # '/' dropped
            assert not tree.is_dynamic("laser") and not tree.is_dynamic("odom")
            node.send("go")
            node.expect("done")
            assert mirror.wait_for("base_link", stamp=101.9, timeout=WAIT)
            for k in (0, 5, 10, 11, 19):
                got = mirror.pose("laser", relative_to="map", at=100 + k / 10).as_matrix()
                assert np.allclose(got, oracle("laser", k), atol=1e-12)
            # between samples 5 and 6 (linear translation, slerp about z: yaw linear)
            assert np.allclose(mirror.pose("camera", relative_to="map", at=100.55).as_matrix(),
                               oracle("camera", 5.5), atol=1e-9)
            # tf2's Time(0): the latest common time of the path
            assert mirror.latest_time("laser", relative_to="map") == 101.9
            assert np.allclose(mirror.pose("laser", relative_to="map").as_matrix(), oracle("laser", 19), atol=1e-12)
            assert mirror.pose("laser", relative_to="camera").approx_equal(
                ft.Transform.from_matrix(np.linalg.inv(oracle("camera", 0)) @ oracle("laser", 0)))
            assert mirror.rejected == 0 and mirror.seq == 21
            with pytest.raises(ft.ExtrapolationError):
                mirror.pose("laser", relative_to="map", at=99.0)
    finally:
        node.stop()


def _expected_payload(transforms: list[tuple]) -> bytes:
    """A TFMessage of ``(sec, nanosec, parent, child, xyz, xyzw)`` by rosbags directly (the node's side)."""
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    msg = t["tf2_msgs/msg/TFMessage"](transforms=[
        t["geometry_msgs/msg/TransformStamped"](
            header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=s, nanosec=n), frame_id=p),
            child_frame_id=c, transform=t["geometry_msgs/msg/Transform"](
                translation=t["geometry_msgs/msg/Vector3"](x=v[0], y=v[1], z=v[2]),
                rotation=t["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])))
        for s, n, p, c, v, q in transforms])
    return bytes(store.serialize_cdr(msg, "tf2_msgs/msg/TFMessage"))


def _attachment(line: dict) -> tuple[int, int, int, bytes]:
    raw = bytes.fromhex(line["attachment"])
    assert len(raw) == 33
    return struct.unpack("<qqB16s", raw)


def test_frametrees_publications_reach_a_ros_node_byte_exact(router):
    # values a dual quaternion holds exactly, so the bytes can be compared whole (a cm tree: 25 cm is 0.25 m)
    tree = ft.FrameTree(length_unit="cm")
    tree.add_frame("map")
    tree.add_frame("odom", "map", ft.Transform.from_translation([25.0, -150.0, 200.0]))
    tree.add_frame("base_link", "odom", interpolation="linear")
    tree.add_frame("laser", "base_link", ft.Transform.from_quaternion([0.5, 0.5, 0.5, 0.5], order="xyzw",
                                                                      translation=[50.0, 0.0, 12.5]))
    with ft.Ros2Publisher(router) as publisher:
        assert publisher.publish_static(tree, stamp=5.25) == 2  # before the node exists: it joins late
        node = Node("listen", router, "0")
        try:
            node.expect("ready")
            [static] = node.json_lines(1)
            assert static["topic"] == "tf_static"
            assert static["key"] == f"0/tf_static/tf2_msgs::msg::dds_::TFMessage_/{TF_HASH}"
            assert bytes.fromhex(static["payload"]) == _expected_payload([
                (5, 250_000_000, "map", "odom", (0.25, -1.5, 2.0), (0, 0, 0, 1)),
                (5, 250_000_000, "base_link", "laser", (0.5, 0.0, 0.125), (0.5, 0.5, 0.5, 0.5))])
            seq, source_ns, size, static_gid = _attachment(static)
            assert (seq, size) == (1, 16) and abs(source_ns - time.time_ns()) < 60e9

            moves = ft.Transform.from_translation([[0.0, 0.0, 0.0], [0.25, 0.0, 0.0], [0.5, 0.0, 0.0]])
            deadline = time.monotonic() + WAIT
            lines: list[dict] = []
            while not lines and time.monotonic() < deadline:  # the node's /tf subscription reaches us in a moment
                publisher.publish("base_link", moves, parent="odom", stamp=[1.0, 1.5, 2.0])
                try:
                    lines.append(json.loads(node.lines.get(timeout=0.5)))
                except queue.Empty:
                    pass
            [tf] = lines
            assert tf["topic"] == "tf" and tf["key"] == f"0/tf/tf2_msgs::msg::dds_::TFMessage_/{TF_HASH}"
            assert bytes.fromhex(tf["payload"]) == _expected_payload(
                [(1, 0, "odom", "base_link", (0.0, 0, 0), (0, 0, 0, 1)),
                 (1, 500_000_000, "odom", "base_link", (0.25, 0, 0), (0, 0, 0, 1)),
                 (2, 0, "odom", "base_link", (0.5, 0, 0), (0, 0, 0, 1))])
            seq, _, size, tf_gid = _attachment(tf)
            assert seq >= 1 and size == 16 and tf_gid != static_gid

            node.send("tokens")
            tokens = json.loads(node.next())["tokens"]
            ours = [t for t in tokens if "/frametree" in t]
            assert len(ours) == 3, tokens
            for token in ours:  # rmw_zenoh's Entity::make: its parts, none empty
                parts = token.split("/")
                assert parts[0] == "@ros2_lv" and parts[1] == "0" and all(parts)
                assert parts[6:9] == ["%", "%", "frametree"]
            kinds = sorted((t.split("/")[5], *t.split("/")[9:]) for t in ours)
            assert kinds == [("MP", "%tf", "tf2_msgs::msg::dds_::TFMessage_", TF_HASH, "::,100:,:,:,,"),
                             ("MP", "%tf_static", "tf2_msgs::msg::dds_::TFMessage_", TF_HASH, ":1:,1:,:,:,,"),
                             ("NN",)]
        finally:
            node.stop()


SCENE = """frametree: 1
units: {angle: deg, length: cm}
frames:
  map: {}
  odom: {parent: map, translation: [100, -200, 0], rotation: {axis: [0, 0, 1], angle: 90}}
"""


MAST = ((0.0, 0.0, 1.5), 0.3)  # odom -> mast, about z: a robot static below a frame of the file


def _static(parent: str, child: str, pose: tuple, about=quaternion_x) -> list:
    return [0, 0, parent, child, list(pose[0]), about(pose[1])]


def test_serve_bridges_a_service_and_a_ros_node_both_ways(router, tmp_path):
    scene = tmp_path / "robot.yaml"
    scene.write_text(SCENE)
    statics = {"topic": "tf_static", "transforms": [_static("base_link", "laser", BASE_LASER),
                                                    _static("odom", "mast", MAST, quaternion_z)]}
    node = Node("talk", router, "0", json.dumps([statics, *robot_messages()[1:]]))
    node.expect("static")  # before the service and its bridge exist: the bridge joins late
    service = ServiceProcess(scene, extra=["--ros2-connect", router]).start()
    centimetres = np.diag([100.0, 100.0, 100.0, 1.0])
    map_odom = homogeneous(rz(math.pi / 2), np.array([1.0, -2.0, 0.0]))

    def in_cm(matrix: np.ndarray) -> np.ndarray:
        return centimetres @ matrix @ np.linalg.inv(centimetres)

    def posed(frame: str, ref: str, want: np.ndarray, at: float | None = None) -> bool:
        try:
            return bool(np.allclose(client.pose(frame, ref, at=at).as_matrix(), want, atol=1e-9))
        except ft.FrameTreeError:
            return False

    try:
        with ft.Client(service.url) as client, ft.Ros2Mirror(router) as ros:
            # the scene's static frames reach ROS, in metres (the robot's mast makes odom a stand-in root first)
            wait_until(lambda: "odom" in ros.tree() and ros.tree().parent("odom") == "map", WAIT, interval=0.1)
            assert np.allclose(ros.pose("odom", relative_to="map").as_matrix(), map_odom, atol=1e-12)
            # a robot static below a file frame is a static live frame at once, at every time
            mast = in_cm(map_odom @ homogeneous(rz(MAST[1]), np.array(MAST[0])))
            wait_until(lambda: posed("mast", "map", mast), WAIT, interval=0.1)
            assert posed("mast", "map", mast, at=-5.0)
            node.send("go")
            node.expect("done")

            # the robot's /tf frames become live frames of the service (below the file's odom), in centimetres
            wait_until(lambda: posed("base_link", "map", in_cm(map_odom @ base_at(19)), at=101.9), WAIT, interval=0.1)
            for k in (0, 5, 10, 11, 19):
                want = in_cm(map_odom @ base_at(k))
                assert np.allclose(client.pose("base_link", "map", at=100 + k / 10).as_matrix(), want, atol=1e-9)
            # its static below a moving robot frame goes in once that frame is there
            laser = homogeneous(rx(BASE_LASER[1]), np.array(BASE_LASER[0]))
            wait_until(lambda: posed("laser", "map", in_cm(map_odom @ base_at(10) @ laser), at=101.0), WAIT,
                       interval=0.1)
            frames = client.frames()
            assert frames["laser"] == "base_link" and frames["mast"] == "odom"
            snapshot = client.snapshot()
            assert {"laser", "mast", "base_link"} <= set(snapshot["live"])
            assert [f for f in snapshot["frames"] if f["name"] == "laser"][0].keys() >= {"dual_quaternion"}
            assert scene.read_text() == SCENE  # none of it went into the file
            # nothing echoes back to ROS
            assert ros.tree().parent("laser") == "base_link" and ros.rejected == 0
            assert ros.tree().time_range("base_link") == (100.0, 101.9)

            # the robot restarts with a new calibration of its laser: the service's static is replaced
            node.stop()
            moved = ((0.25, -0.1, 0.2), -math.pi / 3)
            node = Node("talk", router, "0", json.dumps([{"topic": "tf_static", "transforms": [
                _static("base_link", "laser", moved)]}]))
            node.expect("static")
            laser = homogeneous(rx(moved[1]), np.array(moved[0]))
            wait_until(lambda: posed("laser", "base_link", in_cm(laser)), WAIT, interval=0.1)
            assert posed("laser", "map", in_cm(map_odom @ base_at(10) @ laser), at=101.0)
            assert posed("mast", "map", mast)  # the other static stays
            # a robot frame deleted in the service comes back with the robot's next message of it
            client.remove_frame("mast")
            assert "mast" not in client.frames()
            node.stop()
            node = Node("talk", router, "0", json.dumps([statics]))
            node.expect("static")
            wait_until(lambda: posed("mast", "map", mast), WAIT, interval=0.1)
    finally:
        node.stop()
        service.stop()


def test_a_node_that_starts_after_the_mirror_gets_its_statics_through(router):
    with ft.Ros2Mirror(router) as mirror:
        node = Node("talk", router, "0", json.dumps(robot_messages()[:1]))  # a late publisher
        try:
            node.expect("static")
            assert mirror.wait_for("laser", timeout=WAIT) and mirror.wait_for("camera", timeout=WAIT)
            assert mirror.tree().parent("base_link") is None  # a stand-in root until /tf says where it hangs
            assert np.allclose(mirror.pose("laser", relative_to="base_link").as_matrix(),
                               homogeneous(rx(BASE_LASER[1]), np.array(BASE_LASER[0])), atol=1e-12)
        finally:
            node.stop()


TWO_ROBOTS = """frametree: 1
units: {angle: deg, length: m}
frames:
  world: {}
  robot1/map: {parent: world, translation: [10, 0, 0]}
  robot2/map: {parent: world, translation: [0, 10, 0], rotation: {axis: [0, 0, 1], angle: 180}}
"""


def test_serve_bridges_two_namespaced_robots_with_the_same_link_names(router, tmp_path):
    scene = tmp_path / "fleet.yaml"
    scene.write_text(TWO_ROBOTS)
    robots = {"robot1": (0.5, 0.1), "robot2": (-1.5, -0.7)}  # each: x of base_link, yaw of map -> odom

    def messages(x: float, yaw: float) -> list[dict]:
        return [{"topic": "tf_static", "transforms": [[0, 0, "map", "odom", [0, 0, 0], quaternion_z(yaw)],
                                                      _static("base_link", "laser", BASE_LASER)]},
                {"topic": "tf", "transforms": [[7, 0, "odom", "base_link", [x, 0, 0], [0, 0, 0, 1]]]}]

    service = ServiceProcess(scene, extra=["--ros2-connect", router, "--ros2-namespace", "/robot1=robot1/",
                                           "--ros2-namespace", "/robot2=robot2/"]).start()
    nodes = [Node("talk", router, "0", json.dumps(messages(*robots[name])), name) for name in robots]
    try:
        for node in nodes:
            node.expect("static")
            node.send("go")
            node.expect("done")
        with ft.Client(service.url) as client:
            maps = {"robot1": homogeneous(np.eye(3), np.array([10.0, 0, 0])),
                    "robot2": homogeneous(rz(math.pi), np.array([0, 10.0, 0]))}
            laser = homogeneous(rx(BASE_LASER[1]), np.array(BASE_LASER[0]))

            def posed(frame: str, want: np.ndarray, at: float) -> bool:
                try:
                    return bool(np.allclose(client.pose(frame, "world", at=at).as_matrix(), want, atol=1e-9))
                except ft.FrameTreeError:
                    return False

            for name, (x, yaw) in robots.items():
                want = maps[name] @ homogeneous(rz(yaw), np.zeros(3)) @ homogeneous(np.eye(3), np.array([x, 0, 0])) \
                    @ laser
                wait_until(lambda: posed(f"{name}/laser", want, 7.0), WAIT, interval=0.1)
            frames = client.frames()
            assert frames["robot1/laser"] == "robot1/base_link" and frames["robot2/odom"] == "robot2/map"
            assert "laser" not in frames and "odom" not in frames

            # robot1 restarts docked: its base_link now hangs below a new static dock, and its laser
            # (a static below base_link, not sent again) comes along
            nodes[0].stop()
            dock = ((3.0, 1.0, 0.0), 0.8)
            nodes[0] = Node("talk", router, "0", json.dumps([
                {"topic": "tf_static", "transforms": [_static("map", "dock", dock, quaternion_z)]},
                {"topic": "tf", "transforms": [[8, 0, "dock", "base_link", [0.25, 0, 0], [0, 0, 0, 1]]]}]), "robot1")
            nodes[0].expect("static")
            nodes[0].send("go")
            nodes[0].expect("done")
            want = maps["robot1"] @ homogeneous(rz(dock[1]), np.array(dock[0])) \
                @ homogeneous(np.eye(3), np.array([0.25, 0, 0])) @ laser
            wait_until(lambda: posed("robot1/laser", want, 8.0), WAIT, interval=0.1)
            frames = client.frames()
            assert frames["robot1/base_link"] == "robot1/dock" and frames["robot1/laser"] == "robot1/base_link"
    finally:
        for node in nodes:
            node.stop()
        service.stop()
