"""ROS transforms: TFMessage / TransformStamped JSON, tf2's frame listing, and bags.

Oracles: numbers worked out by hand, and bags written here with rosbags' own ROS 1 and
ROS 2 writers (sqlite3 and MCAP storage).
"""

from __future__ import annotations

import builtins
import json
import math
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

import frametree as ft
from frametree._cli import main
from oracles import rz

S = math.sqrt(0.5)


def stamped(parent: str, child: str, t: list[float], q_xyzw: list[float], sec: int = 0, nanosec: int = 0,
            ros: int = 2) -> dict[str, Any]:
    stamp = {"sec": sec, "nanosec": nanosec} if ros == 2 else {"secs": sec, "nsecs": nanosec}
    return {"header": {"stamp": stamp, "frame_id": parent}, "child_frame_id": child,
            "transform": {"translation": dict(zip("xyz", t)), "rotation": dict(zip("xyzw", q_xyzw))}}


def write(tmp_path: Path, doc: Any, name: str = "tf.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(doc) if not isinstance(doc, str) else doc)
    return path


# --------------------------------------------------------------------------- JSON
def test_tf_message_reads_into_the_hand_computed_tree(tmp_path: Path) -> None:
    msg = {"transforms": [stamped("map", "odom", [1, 2, 0], [0, 0, S, S], 12, 500_000_000),
                          stamped("/odom", "/base_link", [0.5, 0, 0], [0, 0, 0, 1], 12, 600_000_000)]}
    samples = ft.read_tf_json(write(tmp_path, msg))
    assert [(s.stamp_ns, s.parent, s.child) for s in samples] == [
        (12_500_000_000, "map", "odom"), (12_600_000_000, "odom", "base_link")]
    tree = ft.load_tf_json(write(tmp_path, msg))
    assert list(tree) == ["map", "odom", "base_link"] and tree.roots() == ["map"]
    np.testing.assert_allclose(tree.transform("odom").rotation, [S, 0, 0, S])  # wxyz: 90 deg about z
    # base_link: (0.5, 0, 0) turned 90 deg about z is (0, 0.5, 0); plus (1, 2, 0)
    np.testing.assert_allclose(tree.pose("base_link", relative_to="map").translation, [1, 2.5, 0], atol=1e-15)


def test_single_transform_stamped_ros1_stamps_and_lists(tmp_path: Path) -> None:
    one = stamped("world", "cam", [0, 0, 1], [1, 0, 0, 0], 3, 7, ros=1)
    assert ft.read_tf_json(write(tmp_path, one))[0].stamp_ns == 3_000_000_007
    both = [{"transforms": [one]}, stamped("cam", "lens", [0, 0, 0.1], [0, 0, 0, 1])]
    tree = ft.load_tf_json(write(tmp_path, both))
    np.testing.assert_allclose(tree.transform("cam").rotation, [0, 1, 0, 0])  # 180 deg about x
    np.testing.assert_allclose(tree.pose("lens", relative_to="world").translation, [0, 0, 0.9], atol=1e-15)
    no_stamp = stamped("a", "b", [0, 0, 0], [0, 0, 0, 1])
    del no_stamp["header"]["stamp"]
    assert ft.read_tf_json(write(tmp_path, no_stamp))[0].stamp_ns == 0


def test_latest_only_keeps_the_last_value_even_a_new_parent_which_a_moving_frame_refuses(tmp_path: Path) -> None:
    msgs = [stamped("map", "odom", [1, 0, 0], [0, 0, 0, 1], 1), stamped("odom", "base", [1, 0, 0], [0, 0, 0, 1], 1),
            stamped("odom", "base", [2, 0, 0], [0, 0, 0, 1], 2), stamped("map", "base", [5, 0, 0], [0, 0, 0, 1], 3)]
    tree = ft.load_tf_json(write(tmp_path, msgs), latest_only=True)
    assert tree.parent("base") == "map" and not tree.is_dynamic("base")
    np.testing.assert_allclose(tree.transform("base").translation, [5, 0, 0])
    with pytest.raises(ft.FormatError) as err:
        ft.load_tf_json(write(tmp_path, msgs))
    assert "frame 'base': expected one parent over its samples, got 'odom' and then 'map' at stamp 3000000000 ns" \
        in str(err.value) and "--latest" in str(err.value)


def test_json_messages_at_several_stamps_make_a_moving_frame(tmp_path: Path) -> None:
    msgs = [stamped("map", "odom", [1, 0, 0], [0, 0, 0, 1], 1),  # one stamp: static
            stamped("odom", "base", [0, 0, 0], [0, 0, 0, 1], 2), stamped("odom", "base", [2, 0, 0], [0, 0, 1, 0], 4)]
    tree = ft.load_tf_json(write(tmp_path, msgs))
    assert not tree.is_dynamic("odom") and tree.is_dynamic("base") and tree.time_range("base") == (2.0, 4.0)
    tf = tree.pose("base", relative_to="map", at=3.0)  # halfway: (1, 0, 0) along, 90 of the 180 deg about z
    np.testing.assert_allclose(tf.translation, [2, 0, 0], atol=1e-15)
    np.testing.assert_allclose(tf.as_rotation_matrix(), rz(math.pi / 2), atol=1e-15)


def test_round_trip_writes_ros_field_layout(tmp_path: Path) -> None:
    tree = ft.FrameTree()
    tree.add_frame("map")
    tree.add_frame("odom", "map", ft.Transform.from_axis_angle([0, 0, 1], 90, degrees=True, translation=[1, 2, 3]))
    tree.add_frame("base", "odom", ft.Transform.from_translation([0.5, 0, 0]))
    doc = json.loads(ft.dumps_tf_json(tree, stamp_ns=12_500_000_000))
    first = doc["transforms"][0]
    assert first["header"] == {"stamp": {"sec": 12, "nanosec": 500_000_000}, "frame_id": "map"}
    assert first["child_frame_id"] == "odom"
    np.testing.assert_allclose([first["transform"]["rotation"][k] for k in "xyzw"], [0, 0, S, S])
    np.testing.assert_allclose([first["transform"]["translation"][k] for k in "xyz"], [1, 2, 3])
    ros1 = json.loads(ft.dumps_tf_json(tree, stamp_ns=5, ros=1))["transforms"][1]["header"]
    assert ros1 == {"seq": 0, "stamp": {"secs": 0, "nsecs": 5}, "frame_id": "odom"}
    for ros in (1, 2):
        ft.save_tf_json(tree, tmp_path / f"ros{ros}.json", ros=ros, stamp_ns=9)
        back = ft.load_tf_json(tmp_path / f"ros{ros}.json")
        assert list(back) == list(tree)
        for name in tree:
            assert back.pose(name, relative_to="map").approx_equal(tree.pose(name, relative_to="map"), atol=1e-12)
    with pytest.raises(ft.FrameTreeError, match="ros: expected 1 or 2, got 3"):
        ft.dumps_tf_json(tree, ros=3)
    with pytest.raises(ft.FrameTreeError, match="stamp_ns: expected a whole number"):
        ft.dumps_tf_json(tree, stamp_ns=-1)


def test_a_moving_frame_is_written_once_per_sample_at_its_stamp_and_loads_back_moving(tmp_path: Path) -> None:
    tree = ft.FrameTree()
    tree.add_frame("map")
    tree.add_frame("odom", "map", ft.Transform.from_translation([1, 0, 0]))
    stamps = [12.25, 13.5, 14.0]  # exact in binary, so exact in nanoseconds
    for k, stamp in enumerate(stamps):  # k * 60 deg about z, k metres along x
        tf = ft.Transform.from_axis_angle([0, 0, 1], 60 * k, degrees=True, translation=[k, 0, 0])
        if k == 0:
            tree.add_frame("base", "odom", tf, stamp=stamp)
        else:
            tree.set_transform("base", tf, stamp=stamp)
    doc = json.loads(ft.dumps_tf_json(tree, stamp_ns=7))
    heads = [(m["child_frame_id"], m["header"]["stamp"]["sec"], m["header"]["stamp"]["nanosec"]) for m in doc["transforms"]]
    assert heads == [("odom", 0, 7), ("base", 12, 250_000_000), ("base", 13, 500_000_000), ("base", 14, 0)]
    for k, message in enumerate(doc["transforms"][1:]):
        half = math.radians(60 * k) / 2
        np.testing.assert_allclose([message["transform"]["rotation"][c] for c in "xyzw"],
                                   [0, 0, math.sin(half), math.cos(half)], atol=1e-15)
        np.testing.assert_allclose([message["transform"]["translation"][c] for c in "xyz"], [k, 0, 0], atol=1e-15)
    ft.save_tf_json(tree, tmp_path / "moving.json")
    back = ft.load_tf_json(tmp_path / "moving.json")
    assert back.is_dynamic("base") and not back.is_dynamic("odom") and back.time_range("base") == (12.25, 14.0)
    tf = back.pose("base", relative_to="map", at=12.875)  # halfway between the first two: 30 deg, 0.5 m
    expected = Slerp([0, 1], Rotation.from_euler("z", [[0], [60]], degrees=True))([0.5]).as_matrix()[0]
    np.testing.assert_allclose(tf.as_rotation_matrix(), expected, atol=1e-12)
    np.testing.assert_allclose(tf.translation, [1.5, 0, 0], atol=1e-12)
    early = ft.FrameTree()
    early.add_frame("map")
    early.add_frame("base", "map", ft.Transform.identity(), stamp=-1.0)
    with pytest.raises(ft.FrameTreeError, match=r"frame 'base': a ROS stamp is a time >= 0, got a sample at t=-1.0 s"):
        ft.dumps_tf_json(early)


@pytest.mark.parametrize(("change", "message"), [
    (lambda m: m["transform"]["rotation"].update(w=0.0), "message.transform.rotation: expected a unit quaternion (x, y, z, w), got [0.0, 0.0, 0.0, 0.0]"),
    (lambda m: m["transform"]["rotation"].update(w=1.2), "expected a unit quaternion"),
    (lambda m: m["transform"]["translation"].pop("z"), "message.transform.translation: expected an object with x, y, z"),
    (lambda m: m["transform"]["translation"].update(x="1"), "message.transform.translation: expected 3 numbers"),
    (lambda m: m.update(child_frame_id="/"), "message.child_frame_id: expected a non-empty frame id"),
    (lambda m: m.pop("child_frame_id"), "message.child_frame_id: expected a frame id string, got null"),
    (lambda m: m.update(child_frame_id="map"), "expected a child frame other than its parent, got 'map' for both"),
    (lambda m: m["header"]["stamp"].update(secs=1), "message.header.stamp: expected {sec, nanosec} (ROS 2) or {secs, nsecs} (ROS 1)"),
    (lambda m: m["header"]["stamp"].update(nanosec=1_000_000_000), "and nanosec from 0 to 999999999"),
    (lambda m: m["header"]["stamp"].update(sec=1.5), "expected whole sec from"),
    (lambda m: m.pop("transform"), "message: expected a TransformStamped object"),
    (lambda m: m["transform"]["translation"].update(x=1e200), "message.transform: translation: expected components within"),
    (lambda m: m.update(header=[]), "message.header: expected an object with frame_id and stamp, got an array"),
])
def test_bad_messages_are_refused_naming_the_place(tmp_path: Path, change: Any, message: str) -> None:
    msg = stamped("map", "odom", [1, 2, 3], [0, 0, 0, 1], 1, 2)
    change(msg)
    with pytest.raises(ft.FormatError) as err:
        ft.load_tf_json(write(tmp_path, msg))
    assert message in str(err.value)


def test_every_bad_transform_is_named_and_a_cycle_refused(tmp_path: Path) -> None:
    bad = stamped("map", "odom", [1, 2, 3], [0, 0, 0, 0])
    with pytest.raises(ft.FormatError) as err:
        ft.load_tf_json(write(tmp_path, {"transforms": [bad, stamped("a", "b", [0, 0, 0], [0, 0, 0, 1]), bad]}))
    assert [p.message.split(":")[0] for p in err.value.problems] == [
        "transforms[0].transform.rotation", "transforms[2].transform.rotation"]
    loop = [stamped("a", "b", [0, 0, 0], [0, 0, 0, 1]), stamped("b", "a", [0, 0, 0], [0, 0, 0, 1])]
    with pytest.raises(ft.FormatError, match="makes a cycle"):
        ft.load_tf_json(write(tmp_path, loop))
    with pytest.raises(ft.FormatError, match="not valid JSON"):
        ft.load_tf_json(write(tmp_path, "{"))
    with pytest.raises(ft.FormatError, match="transforms: expected an array of TransformStamped"):
        ft.load_tf_json(write(tmp_path, {"transforms": 3}))


# --------------------------------------------------------------------------- tf2 listing
LISTING = """\
odom: 
  parent: 'map'
  broadcaster: 'default_authority'
  rate: 10000.000
  most_recent_transform: 0.000
  oldest_transform: 0.000
  buffer_length: 0.000
base_link: 
  parent: 'odom'
  broadcaster: '/robot_state_publisher'
  rate: 20.202
  most_recent_transform: 1700000000.250
  oldest_transform: 1699999995.300
  transform_delay: 0.013
  buffer_length: 4.950
"""


def test_all_frames_as_yaml_gives_the_hierarchy_without_poses(tmp_path: Path) -> None:
    tree = ft.load_tf_frames(write(tmp_path, LISTING, "frames.yaml"))
    assert list(tree) == ["map", "odom", "base_link"] and tree.parent("base_link") == "odom"
    assert tree.transform("base_link") == ft.Transform.identity()
    assert tree.metadata("base_link") == {"tf2": {
        "broadcaster": "/robot_state_publisher", "rate": 20.202, "most_recent_transform": 1700000000.25,
        "oldest_transform": 1699999995.3, "transform_delay": 0.013, "buffer_length": 4.95, "pose": "unknown"}}
    assert len(ft.load_tf_frames(write(tmp_path, "[]", "none.yaml"))) == 0


@pytest.mark.parametrize(("text", "message"), [
    ("odom: \n  rate: 1.0\n", "frames.yaml:1: frame 'odom': expected a parent line"),
    ("odom: \n  parent: map\n", "frames.yaml:2: expected one of parent"),
    ("odom: \n  parent: 'map'\n  rate: fast\n", "frames.yaml:3: rate: expected a number, got 'fast'"),
    ("  parent: 'map'\n", "frames.yaml:1: expected 'FRAME:' or an indented '  key: value'"),
    ("odom: \n  parent: 'map'\nodom: \n  parent: 'map'\n", "frames.yaml:3: frame 'odom' listed twice"),
    ("odom: \n  parent: 'odom'\n", "makes a cycle"),
])
def test_bad_listings_are_refused_with_a_line(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(ft.FormatError) as err:
        ft.load_tf_frames(write(tmp_path, text, "frames.yaml"))
    assert message in str(err.value)


# --------------------------------------------------------------------------- bags
rosbags = pytest.importorskip("rosbags", reason="rosbags (the formats extra) is not installed")
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402

TF = "tf2_msgs/msg/TFMessage"
# (topic, log time, stamp sec, nanosec, parent, child, translation, rotation xyzw)
RECORDS = [
    ("/tf_static", 1, 0, 0, "/map", "odom", [1.0, 2.0, 0.0], [0.0, 0.0, S, S]),
    ("/tf", 2, 10, 5, "odom", "base_link", [0.5, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
    ("/tf", 3, 10, 100_000_005, "odom", "base_link", [0.75, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]),
    ("/scan", 4, 10, 0, "", "", [0, 0, 0], [0, 0, 0, 1]),  # not a transform topic: never read
]


def tf_message(store: Any, parent: str, child: str, sec: int, nanosec: int, t: list[float], q: list[float]) -> Any:
    T = store.types
    header = {"stamp": T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), "frame_id": parent}
    if "seq" in T["std_msgs/msg/Header"].__dataclass_fields__:
        header["seq"] = 0
    transform = T["geometry_msgs/msg/Transform"](translation=T["geometry_msgs/msg/Vector3"](*t),
                                                 rotation=T["geometry_msgs/msg/Quaternion"](*q))
    return T[TF](transforms=[T["geometry_msgs/msg/TransformStamped"](
        header=T["std_msgs/msg/Header"](**header), child_frame_id=child, transform=transform)])


def write_ros2(path: Path, storage: Any, records: list[Any] = RECORDS) -> None:
    store = get_typestore(Stores.ROS2_HUMBLE)
    with Writer2(path, version=9, storage_plugin=storage) as writer:
        conns = {}
        for topic, time, sec, ns, parent, child, t, q in records:
            if topic == "/scan":
                if topic not in conns:
                    conns[topic] = writer.add_connection(topic, "std_msgs/msg/String", typestore=store)
                writer.write(conns[topic], time, store.serialize_cdr(store.types["std_msgs/msg/String"](data="x"),
                                                                     "std_msgs/msg/String"))
                continue
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, TF, typestore=store)
            writer.write(conns[topic], time, store.serialize_cdr(tf_message(store, parent, child, sec, ns, t, q), TF))


def write_ros1(path: Path, records: list[Any] = RECORDS[:3]) -> None:
    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", TF))
    with Writer1(path) as writer:
        conns = {}
        for topic, time, sec, ns, parent, child, t, q in records:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, TF, typestore=store)
            writer.write(conns[topic], time, store.serialize_ros1(tf_message(store, parent, child, sec, ns, t, q), TF))


@pytest.fixture(params=["ros1", "ros2-sqlite3", "ros2-mcap", "ros2-db3-file", "ros2-mcap-file"])
def bag(request: pytest.FixtureRequest, tmp_path: Path) -> Path:
    if request.param == "ros1":
        write_ros1(tmp_path / "tf.bag")
        return tmp_path / "tf.bag"
    storage = StoragePlugin.MCAP if "mcap" in request.param else StoragePlugin.SQLITE3
    write_ros2(tmp_path / "bag", storage)
    if request.param.endswith("-file"):
        return next(p for p in (tmp_path / "bag").iterdir() if p.suffix in (".db3", ".mcap"))
    return tmp_path / "bag"


def test_bag_samples_carry_stamps_topics_and_frames(bag: Path) -> None:
    samples = list(ft.read_rosbag(bag))
    assert [(s.stamp_ns, s.parent, s.child, s.static) for s in samples] == [
        (0, "map", "odom", True), (10_000_000_005, "odom", "base_link", False),
        (10_100_000_005, "odom", "base_link", False)]
    np.testing.assert_allclose(samples[0].transform.rotation, [S, 0, 0, S])


def test_an_independent_reader_sees_the_same_mcap_transforms(tmp_path: Path) -> None:
    reader = pytest.importorskip("mcap_ros2.reader", reason="mcap-ros2-support (a test dependency) is not installed")
    write_ros2(tmp_path / "bag", StoragePlugin.MCAP)
    path = next((tmp_path / "bag").glob("*.mcap"))
    theirs = []
    for m in reader.read_ros2_messages(str(path), topics=["/tf", "/tf_static"]):
        for ts in m.ros_msg.transforms:
            t, r = ts.transform.translation, ts.transform.rotation
            theirs.append((ts.header.stamp.sec * 10**9 + ts.header.stamp.nanosec, ts.header.frame_id.lstrip("/"),
                           ts.child_frame_id, [t.x, t.y, t.z], [r.w, r.x, r.y, r.z]))
    ours = list(ft.read_rosbag(path))
    assert [(s.stamp_ns, s.parent, s.child) for s in ours] == [x[:3] for x in theirs]
    for sample, (*_, t, q_wxyz) in zip(ours, theirs):
        np.testing.assert_allclose(sample.transform.translation, t, atol=1e-15)
        np.testing.assert_allclose(sample.transform.rotation, q_wxyz, atol=1e-15)


def test_bag_tree_holds_the_last_value_of_each_edge(bag: Path) -> None:
    tree = ft.load_rosbag(bag)
    assert list(tree) == ["map", "odom", "base_link"]
    # base_link: (0.75, 0, 0) in odom, turned 180 deg about z; odom turned 90 deg about z at (1, 2, 0)
    tf = tree.pose("base_link", relative_to="map")
    np.testing.assert_allclose(tf.translation, [1, 2.75, 0], atol=1e-15)
    np.testing.assert_allclose(tf.as_rotation_matrix(), rz(1.5 * math.pi), atol=1e-15)  # 90 + 180 deg about z
    assert len(ft.load_rosbag(bag, topics=["/tf_static"])) == 2


# A moving frame at four stamps (Unix-epoch seconds, as a robot stamps them) under a static one
EPOCH = 1_700_000_000
TURNS = [0.0, 0.6, 1.9, 2.5]  # radians about (1, 2, 2)/3, the last step more than half a turn back
MOVING = [("/tf_static", 1, 0, 0, "map", "odom", [1.0, 2.0, 0.0], [0.0, 0.0, S, S]),
          *[("/tf", 2 + k, EPOCH, ns, "odom", "arm", [0.1 * k, 0.5 - 0.2 * k * k, 1.0],
             [*(math.sin(a / 2) * np.array([1, 2, 2]) / 3).tolist(), math.cos(a / 2)])
            for k, (ns, a) in enumerate(zip([0, 250_000_000, 500_000_000, 900_000_000], TURNS))]]


def matrix(t: list[float], q_xyzw: list[float]) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = Rotation.from_quat(q_xyzw).as_matrix(), t
    return m


@pytest.fixture(params=["ros1", "ros2-sqlite3", "ros2-mcap"])
def moving_bag(request: pytest.FixtureRequest, tmp_path: Path) -> Path:
    if request.param == "ros1":
        write_ros1(tmp_path / "tf.bag", MOVING)
        return tmp_path / "tf.bag"
    write_ros2(tmp_path / "bag", StoragePlugin.MCAP if "mcap" in request.param else StoragePlugin.SQLITE3, MOVING)
    return tmp_path / "bag"


def test_a_tf_frame_moves_through_every_sample_and_a_static_one_stays(moving_bag: Path) -> None:
    tree = ft.load_rosbag(moving_bag)
    stamps = [float(Fraction(EPOCH * 10**9 + r[3], 10**9)) for r in MOVING[1:]]  # the nearest float seconds
    assert not tree.is_dynamic("odom") and tree.is_dynamic("arm") and tree.interpolation("arm") == "linear"
    assert tree.time_range("arm") == (stamps[0], stamps[-1])
    map_odom = matrix(*MOVING[0][6:])
    for stamp, (*_, t, q) in zip(stamps, MOVING[1:]):  # at a stamp: that sample, by the 4x4 product
        np.testing.assert_allclose(tree.pose("arm", relative_to="odom", at=stamp).as_matrix(), matrix(t, q), atol=1e-12)
        np.testing.assert_allclose(tree.pose("arm", relative_to="map", at=stamp).as_matrix(), map_odom @ matrix(t, q),
                                   atol=1e-12)
    # between stamps: tf2's lerp of the translation and SLERP of the rotation, by scipy
    between = np.array([stamps[0] + 0.1, stamps[1] + 0.05, stamps[2] + 0.3, stamps[3] - 1e-3])
    slerp = Slerp(stamps, Rotation.from_quat([r[7] for r in MOVING[1:]]))
    oracle = np.tile(np.eye(4), (len(between), 1, 1))
    oracle[:, :3, :3] = slerp(between).as_matrix()
    for axis in range(3):
        oracle[:, axis, 3] = np.interp(between, stamps, [r[6][axis] for r in MOVING[1:]])
    np.testing.assert_allclose(tree.pose("arm", relative_to="odom", at=between).as_matrix(), oracle, atol=1e-9)
    np.testing.assert_allclose(tree.pose("arm", relative_to="map", at=between).as_matrix(), map_odom @ oracle,
                               atol=1e-9)
    with pytest.raises(ft.ExtrapolationError):
        tree.pose("arm", relative_to="map", at=stamps[-1] + 0.1)


def test_latest_only_gives_the_last_value_tree(moving_bag: Path, tmp_path: Path) -> None:
    tree = ft.load_rosbag(moving_bag, latest_only=True)
    assert not tree.is_dynamic("arm")
    np.testing.assert_allclose(tree.transform("arm").as_matrix(), matrix(*MOVING[-1][6:]), atol=1e-12)
    assert main(["import", str(moving_bag), "--latest", "-o", str(tmp_path / "last.yaml")]) == 0
    loaded = ft.load_scene(tmp_path / "last.yaml")
    assert not loaded.is_dynamic("arm")
    np.testing.assert_allclose(loaded.transform("arm").as_matrix(), matrix(*MOVING[-1][6:]), atol=1e-12)


def test_an_imported_moving_bag_saves_keyframes_that_load_back(moving_bag: Path, tmp_path: Path) -> None:
    tree = ft.load_rosbag(moving_bag)
    scene = tmp_path / "scene.yaml"
    assert main(["import", str(moving_bag), "-o", str(scene)]) == 0
    assert "keyframes:" in scene.read_text()
    loaded = ft.load_scene(scene)
    assert loaded.is_dynamic("arm") and loaded.interpolation("arm") == "linear" and not loaded.is_dynamic("odom")
    (stamps, samples), (ours, held) = loaded.samples("arm"), tree.samples("arm")
    np.testing.assert_array_equal(stamps, ours)  # the float seconds come back exactly
    np.testing.assert_allclose(samples.as_matrix(), held.as_matrix(), atol=1e-12)


def test_a_frame_on_both_tf_and_tf_static_or_reparented_on_tf_is_refused(tmp_path: Path,
                                                                        capsys: pytest.CaptureFixture[str]) -> None:
    both = [*MOVING, ("/tf_static", 9, EPOCH, 0, "odom", "arm", [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])]
    write_ros2(tmp_path / "both", StoragePlugin.SQLITE3, both)
    with pytest.raises(ft.FormatError, match="frame 'arm': expected it on one of /tf and /tf_static, got it on both"):
        ft.load_rosbag(tmp_path / "both")
    assert not ft.load_rosbag(tmp_path / "both", latest_only=True).is_dynamic("arm")
    moved = [*MOVING, ("/tf", 9, EPOCH + 1, 0, "map", "arm", [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])]
    write_ros1(tmp_path / "moved.bag", moved)
    with pytest.raises(ft.FormatError, match="frame 'arm': expected one parent over its samples, got 'odom' and "
                                             "then 'map' at stamp 1700000001000000000 ns"):
        ft.load_rosbag(tmp_path / "moved.bag")
    assert main(["import", str(tmp_path / "moved.bag"), "--latest"]) == 0
    capsys.readouterr()
    assert main(["import", str(tmp_path / "robot.urdf"), "--latest"]) != 0
    assert "--latest keeps the last of a ROS file's stamped transforms, got a urdf file" in capsys.readouterr().err


def test_bag_without_transforms_or_with_a_wrong_type_is_refused(tmp_path: Path) -> None:
    write_ros2(tmp_path / "bag", StoragePlugin.SQLITE3)
    with pytest.raises(ft.FormatError, match="expected a topic /odom_tf, got /scan, /tf, /tf_static"):
        ft.load_rosbag(tmp_path / "bag", topics=["/odom_tf"])
    with pytest.raises(ft.FormatError, match="topic /scan: expected tf2_msgs/msg/TFMessage, got std_msgs/msg/String"):
        ft.load_rosbag(tmp_path / "bag", topics=["/scan"])
    for name, data in [("bad.bag", b"#ROSBAG V2.0\nxx"), ("bad.mcap", b"junk"), ("bad.db3", b"junk" * 100)]:
        (tmp_path / name).write_bytes(data)
        with pytest.raises(ft.FormatError, match="expected a readable ROS bag"):
            ft.load_rosbag(tmp_path / name)
    with pytest.raises(ft.FormatError, match="no such file or folder"):
        ft.load_rosbag(tmp_path / "missing.bag")


def test_a_bad_transform_in_a_bag_is_named_by_topic_and_time(tmp_path: Path) -> None:
    zero = ("/tf", 9, 11, 0, "odom", "base_link", [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0])
    write_ros2(tmp_path / "bag", StoragePlugin.SQLITE3, [*RECORDS, zero])
    with pytest.raises(ft.FormatError) as err:
        ft.load_rosbag(tmp_path / "bag")
    assert "/tf at 9 ns: transforms[0].transform.rotation: expected a unit quaternion" in str(err.value)


def test_cli_imports_a_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_ros1(tmp_path / "tf.bag")
    assert main(["import", str(tmp_path / "tf.bag"), "-o", str(tmp_path / "robot.yaml")]) == 0
    assert ft.load_scene(tmp_path / "robot.yaml").parent("base_link") == "odom"


def test_a_missing_extra_is_one_line_naming_the_pip_install(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    real_import = builtins.__import__

    def no_rosbags(name: str, *args: Any, **kwargs: Any) -> Any:
        if name.startswith("rosbags"):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_rosbags)
    with pytest.raises(ft.MissingExtraError) as err:
        ft.load_rosbag(tmp_path / "tf.bag")
    assert isinstance(err.value, ModuleNotFoundError) and err.value.name == "rosbags"
    assert str(err.value) == "reading ROS bags needs the 'rosbags' package: pip install 'frametree[formats]'"
    (tmp_path / "tf.bag").write_bytes(b"")
    assert main(["import", str(tmp_path / "tf.bag")]) == 6
    assert capsys.readouterr().err == f"frametree: {err.value}\n"


# ---------------------------------------------- load_rosbag's quick reading agrees with the careful one
def _random_records(rng: np.random.Generator, count: int) -> list[Any]:
    """Transforms of a small robot over ``count`` messages: statics, moving frames (some with a
    leading slash, some at a repeated stamp), in log order."""
    out = [("/tf_static", 1, 0, 0, "/map", "odom", [1.0, 2.0, 0.0], [0.0, 0.0, S, S]),
           ("/tf_static", 2, 0, 0, "base_link", "laser", [0.1, 0.0, 0.2], [0.0, 0.0, 0.0, 1.0])]
    for k in range(count):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        parent, child = [("odom", "base_link"), ("/base_link", "arm"), ("arm", "/hand")][k % 3]
        sec, ns = divmod(1_700_000_000_000_000_000 + 10_000_000 * (k // 3) + (k == 7), 1_000_000_000)
        out.append(("/tf", 3 + k, sec, ns, parent, child, rng.uniform(-2, 2, 3).tolist(), q.tolist()))
    return out


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_the_quick_reading_of_a_bag_is_the_careful_one_and_the_bag_itself(tmp_path: Path, storage: str) -> None:
    from frametree._formats._ros import tree_from_tf

    records = _random_records(np.random.default_rng(26), 3000)
    write_ros2(tmp_path / "bag", StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3, records)
    quick = ft.load_rosbag(tmp_path / "bag")
    careful = tree_from_tf(ft.read_rosbag(tmp_path / "bag"))
    assert list(quick) == list(careful) == ["map", "odom", "base_link", "laser", "arm", "hand"]
    for name in quick:
        assert quick.parent(name) == careful.parent(name) and quick.is_dynamic(name) == careful.is_dynamic(name)
        if quick.is_dynamic(name):
            (a, ta), (b, tb) = quick.samples(name), careful.samples(name)
            assert np.array_equal(a, b) and np.array_equal(ta.dual_quaternion, tb.dual_quaternion)
        else:
            assert np.array_equal(quick.joint_origin(name).dual_quaternion, careful.joint_origin(name).dual_quaternion)
    # and against the records themselves, as 4x4 matrices
    hand = [r for r in records if r[5] == "/hand"]
    stamps, _ = quick.samples("hand")
    assert len(stamps) == len(hand) and stamps[0] == (hand[0][2] * 10**9 + hand[0][3]) / 10**9
    for record, got in zip(hand[::97], quick.samples("hand")[1][::97]):
        x, y, z, w = record[7]
        m = np.eye(4)
        m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
        m[:3, 3] = record[6]
        np.testing.assert_allclose(got.as_matrix(), m, atol=1e-12)


@pytest.mark.parametrize("bad, message", [
    (("odom", "base_link", [float("nan"), 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
     "transforms[0].transform.translation: expected 3 finite numbers"),
    (("odom", "odom", [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]), "expected a child frame other than its parent"),
    (("/odom", "odom", [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]), "expected a child frame other than its parent"),
    (("", "base_link", [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]), "header.frame_id: expected a non-empty frame id"),
    (("odom", "base_link", [0.0, 0.0, 0.0], [0.0, 0.0, 0.5, 0.5]), "expected a unit quaternion"),
    (("odom", "base_link", [1e200, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]), "/tf at 9 ns: transforms[0].transform"),
])
def test_what_the_quick_reading_refuses_the_careful_one_names(tmp_path: Path, bad: Any, message: str) -> None:
    parent, child, t, q = bad
    records = [*_random_records(np.random.default_rng(5), 5000), ("/tf", 9, 11, 0, parent, child, t, q)]
    records.sort(key=lambda r: r[1])
    write_ros2(tmp_path / "bag", StoragePlugin.SQLITE3, records)
    with pytest.raises(ft.FormatError) as err:
        ft.load_rosbag(tmp_path / "bag")
    assert "/tf at 9 ns: transforms[0]" in str(err.value) and message in str(err.value), str(err.value)
