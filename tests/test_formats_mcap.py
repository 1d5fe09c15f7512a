"""MCAP files: Foxglove's ``foxglove.FrameTransforms`` written, Foxglove's and ROS 2's transforms read.

Oracles: the ``mcap`` package's own reader, each message's JSON decoded here and checked
against the file's embedded schema (jsonschema), its transforms made 4x4 matrices by scipy
and multiplied along chains; ROS 2 bags written by rosbags' MCAP writer and read by the
bag import; hand-written MCAP files for what is refused.
"""

from __future__ import annotations

import builtins
import io
import json
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from rosbags.rosbag2 import StoragePlugin

import frametree as ft
from frametree._cli import main
from test_formats_ros import MOVING as ROS_MOVING, write_ros2
from viewer_scene import MOVING, SCENE, STATIC, T0, TIMES, assert_same_poses, matrix, scene

NS = 1_000_000_000


def read_back(path: Path) -> list[tuple[str, int, dict[str, Any]]]:
    """(topic, log time, decoded message) of every message, by mcap's reader, each checked
    against its channel's JSON schema."""
    out = []
    with open(path, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            assert (schema.name, schema.encoding, channel.message_encoding) == (
                "foxglove.FrameTransforms", "jsonschema", "json")
            doc = json.loads(message.data)
            jsonschema.validate(doc, json.loads(schema.data))
            assert message.publish_time == message.log_time
            out.append((channel.topic, message.log_time, doc))
    return out


def test_an_independent_reader_sees_every_edge_at_its_stamps(tmp_path: Path) -> None:
    tree = scene()
    count = ft.save_mcap(tree, tmp_path / "scene.mcap")
    messages = read_back(tmp_path / "scene.mcap")
    # static edges once, first, at the earliest sample's stamp; the moving ones at their stamps
    assert messages[0][:2] == ("/tf_static", int(T0) * NS)
    assert {t["child_frame_id"] for t in messages[0][2]["transforms"]} == STATIC
    assert all(topic == "/tf" for topic, _, _ in messages[1:])
    stamps = [log for _, log, _ in messages[1:]]
    assert stamps == sorted(set(stamps))  # one message per stamp, in time order
    seen: dict[str, list[float]] = {}
    for topic, log, doc in messages:
        for tf in doc["transforms"]:
            stamp = tf["timestamp"]["sec"] * NS + tf["timestamp"]["nsec"]
            assert stamp == log
            child, parent = tf["child_frame_id"], tf["parent_frame_id"]
            assert parent == tree.parent(child)
            t = stamp / NS
            seen.setdefault(child, []).append(t)
            ours = tree.pose(child, relative_to=parent, at=t).as_matrix()
            theirs = matrix([tf["translation"][k] for k in "xyz"], [tf["rotation"][k] for k in "xyzw"])
            np.testing.assert_allclose(theirs, ours, atol=1e-12, rtol=0, err_msg=f"{child} at {t}")
    assert count == sum(len(v) for v in seen.values())
    for name in MOVING - {"arm"}:
        assert seen[name] == tree.samples(name)[0].tolist()
    # the shoulder swings 200 degrees in half a second: samples in between, none more than 90 apart
    assert len(seen["arm"]) == 6 and set(tree.samples("arm")[0].tolist()) <= set(seen["arm"])
    # 4x4 products along the chains, from the file's numbers alone
    edges = {(tf["child_frame_id"], log): matrix([tf["translation"][k] for k in "xyz"],
                                                 [tf["rotation"][k] for k in "xyzw"])
             for _, log, doc in messages for tf in doc["transforms"]}
    static = {child: m for (child, log), m in edges.items() if child in STATIC}
    for t in (T0, T0 + 1.0):
        ns = round(t * NS)
        slider = static["base"] @ edges["arm", ns] @ edges["slider", ns]
        np.testing.assert_allclose(slider, tree.pose("slider", relative_to="world", at=t).as_matrix(), atol=1e-12)
    ns = int(T0) * NS + 250_000_000
    np.testing.assert_allclose(edges["drone", ns] @ static["camera"],
                               tree.pose("camera", relative_to="world", at=T0 + 0.25).as_matrix(), atol=1e-12)


def test_frametree_to_mcap_and_back_is_the_same_tree_to_1e9(tmp_path: Path) -> None:
    tree = scene()
    ft.save_mcap(tree, tmp_path / "scene.mcap")
    back = ft.load_mcap(tmp_path / "scene.mcap")
    assert_same_poses(tree, back, atol=1e-9)  # sample times and between: interpolation recorded
    assert [back.interpolation(n) for n in ("drone", "gate", "arm")] == ["sclerp", "step", "linear"]
    assert not back.is_dynamic("camera") and back.is_dynamic("slider")
    ft.save_mcap(ft.FrameTree(), tmp_path / "empty.mcap")  # no transforms: an empty tree back
    assert len(ft.load_mcap(tmp_path / "empty.mcap")) == 0


def test_a_scene_includes_an_mcap_file_under_a_frame(tmp_path: Path) -> None:
    ft.save_mcap(scene(), tmp_path / "robot.mcap")
    (tmp_path / "room.yaml").write_text("frametree: 1\nframes:\n  room: {}\n"
                                        "  robot: {parent: room, translation: [0, 0, 1],"
                                        " include: {file: robot.mcap, prefix: r/}}\n")
    room = ft.load_scene(tmp_path / "room.yaml")
    assert room.parent("r/world") == "robot" and room.is_dynamic("r/arm")
    for t in (T0, T0 + 0.3):
        np.testing.assert_allclose(room.pose("r/camera", relative_to="robot", at=t).as_matrix(),
                                   scene().pose("camera", relative_to="world", at=t).as_matrix(), atol=1e-12)


def test_the_cli_exports_and_imports_mcap(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "scene.yaml").write_text(SCENE)
    out = tmp_path / "scene.mcap"
    assert main(["export", "--scene", str(tmp_path / "scene.yaml"), "-o", str(out)]) == 0
    assert capsys.readouterr().out.startswith(f"{out}: 16 transforms for 6 edges")
    assert main(["export", "--scene", str(tmp_path / "scene.yaml"), "-o", str(out)]) == 2  # exists
    assert main(["export", "--scene", str(tmp_path / "scene.yaml"), "--format", "mcap"]) == 2
    assert "writes a binary file: give it with -o FILE.mcap" in capsys.readouterr().err
    assert main(["import", str(out), "-o", str(tmp_path / "back.yaml")]) == 0
    assert_same_poses(scene(), ft.load_scene(tmp_path / "back.yaml"), atol=1e-9)


def test_lengths_are_metres_and_the_static_stamp_can_be_given(tmp_path: Path) -> None:
    tree = ft.loads_scene("frametree: 1\nunits: {length: cm}\nframes:\n  a: {}\n"
                          "  b: {parent: a, translation: [0, 0, 250]}\n")
    ft.save_mcap(tree, tmp_path / "cm.mcap", stamp_ns=7)
    [(topic, log, doc)] = read_back(tmp_path / "cm.mcap")
    assert (topic, log, doc["transforms"][0]["translation"]) == ("/tf_static", 7, {"x": 0.0, "y": 0.0, "z": 2.5})
    assert ft.load_mcap(tmp_path / "cm.mcap").length_unit == "m"


def test_ros2_tf_in_mcap_reads_as_the_bag_import_reads_it(tmp_path: Path) -> None:
    write_ros2(tmp_path / "bag", StoragePlugin.MCAP, ROS_MOVING)
    path = next((tmp_path / "bag").glob("*.mcap"))
    ours, bags = list(ft.read_mcap(path)), list(ft.read_rosbag(path))
    assert [s[:3] + s[4:] for s in ours] == [s[:3] + s[4:] for s in bags] and len(ours) == 5
    for a, b in zip(ours, bags):
        np.testing.assert_array_equal(a.transform.dual_quaternion, b.transform.dual_quaternion)
    tree, bag = ft.load_mcap(path), ft.load_rosbag(path)
    assert tree.is_dynamic("arm") and not tree.is_dynamic("odom")
    np.testing.assert_array_equal(tree.samples("arm")[0], bag.samples("arm")[0])
    assert main(["import", str(path), "--latest", "-o", str(tmp_path / "ros.yaml")]) == 0
    assert not ft.load_scene(tmp_path / "ros.yaml").is_dynamic("arm")


def hand_written(path: Path, channels: list[tuple[str, str, str, str, list[bytes]]],
                 metadata: dict[str, str] | None = None) -> Path:
    """An MCAP file of (topic, schema name, schema encoding, message encoding, messages) channels."""
    out = io.BytesIO()
    writer = Writer(out)
    writer.start()
    for topic, name, schema_encoding, encoding, messages in channels:
        schema = writer.register_schema(name=name, encoding=schema_encoding, data=b"{}")
        channel = writer.register_channel(topic=topic, message_encoding=encoding, schema_id=schema)
        for k, data in enumerate(messages):
            writer.add_message(channel_id=channel, log_time=10 + k, publish_time=10 + k, data=data)
    if metadata is not None:
        writer.add_metadata("frametree", metadata)
    writer.finish()
    path.write_bytes(out.getvalue())
    return path


def one(parent: str, child: str, q: list[float], sec: int = 1, nsec: int = 0) -> dict[str, Any]:
    return {"timestamp": {"sec": sec, "nsec": nsec}, "parent_frame_id": parent, "child_frame_id": child,
            "translation": {"x": 1.0, "y": 0.0, "z": 0.0}, "rotation": dict(zip("xyzw", q))}


def test_single_foxglove_frame_transforms_on_any_topic_are_read(tmp_path: Path) -> None:
    messages = [json.dumps(one("map", "robot", [0, 0, 0, 1], sec=s)).encode() for s in (1, 2)]
    path = hand_written(tmp_path / "one.mcap", [("/robot_pose", "foxglove.FrameTransform", "jsonschema", "json",
                                                  messages),
                                                 ("/log", "foxglove.Log", "jsonschema", "json", [b"{}"])])
    tree = ft.load_mcap(path)
    assert list(tree) == ["map", "robot"] and tree.samples("robot")[0].tolist() == [1.0, 2.0]


def test_foxglove_protobuf_messages_as_its_sdk_writes_them_are_read(tmp_path: Path) -> None:
    """Written with Foxglove's own compiled schemas and mcap's protobuf writer (descriptors in the file)."""
    pb = pytest.importorskip("foxglove_schemas_protobuf.FrameTransforms_pb2",
                             reason="foxglove-schemas-protobuf (a test dependency) is not installed")
    from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
    from mcap_protobuf.writer import Writer as ProtobufWriter

    records = [(0, "world", "base", [1.0, 2.0, 0.5], [0.0, 0.0, 0.25881904510252074, 0.9659258262890683]),
               (1, "base", "arm", [0.0, 0.0, 0.3], [0.0, 0.0, 0.0, 1.0]),
               (2, "base", "arm", [0.1, 0.0, 0.3], [0.0, 0.6, 0.0, 0.8])]
    with open(tmp_path / "sdk.mcap", "wb") as stream, ProtobufWriter(stream) as writer:
        for k, (sec, parent, child, t, q) in enumerate(records):
            message = pb.FrameTransforms(transforms=[FrameTransform(
                parent_frame_id=parent, child_frame_id=child, translation=dict(zip("xyz", t)),
                rotation=dict(zip("xyzw", q)), timestamp={"seconds": T0_SECONDS + sec, "nanos": 5})])
            writer.write_message("/tf_static" if k == 0 else "/tf", message, log_time=k, publish_time=k)
    tree = ft.load_mcap(tmp_path / "sdk.mcap")
    assert list(tree) == ["world", "base", "arm"] and not tree.is_dynamic("base") and tree.is_dynamic("arm")
    stamps, samples = tree.samples("arm")
    assert stamps.tolist() == [((T0_SECONDS + s) * NS + 5) / NS for s in (1, 2)]  # nanos kept
    for (sec, parent, child, t, q), tf in zip(records[1:], samples):
        np.testing.assert_allclose(tf.as_matrix(), matrix(t, q), atol=1e-15)
    np.testing.assert_allclose(tree.transform("base").as_matrix(), matrix(*records[0][3:]), atol=1e-15)


T0_SECONDS = int(T0)


def test_what_is_not_a_transform_file_is_refused_naming_it(tmp_path: Path) -> None:
    (tmp_path / "junk.mcap").write_bytes(b"junk")
    with pytest.raises(ft.FormatError, match="expected a readable MCAP file, got"):
        ft.load_mcap(tmp_path / "junk.mcap")
    with pytest.raises(ft.FormatError, match="no such file"):
        ft.load_mcap(tmp_path / "missing.mcap")
    log = hand_written(tmp_path / "log.mcap", [("/log", "foxglove.Log", "jsonschema", "json", [b"{}"])])
    with pytest.raises(ft.FormatError, match=r"expected a channel of foxglove.FrameTransforms, .*, got /log "
                                             r"\(foxglove.Log\)"):
        ft.load_mcap(log)
    flat = hand_written(tmp_path / "flat.mcap", [("/tf", "foxglove.FrameTransforms", "flatbuffer", "flatbuffer",
                                                   [b"\x0a\x00"])])
    with pytest.raises(ft.FormatError, match=r"topic /tf: expected foxglove.FrameTransforms encoded as json or "
                                             r"protobuf, got flatbuffer \(schema flatbuffer\)"):
        ft.load_mcap(flat)
    broken = hand_written(tmp_path / "broken.mcap", [("/tf", "foxglove.FrameTransform", "jsonschema", "json",
                                                       [b"{not json"])])
    with pytest.raises(ft.FormatError, match="/tf at 10 ns"):
        ft.load_mcap(broken)
    bad = {"transforms": [one("map", "a", [0, 0, 0, 1]), one("map", "b", [0, 0, 0, 0]),
                          {**one("map", "c", [0, 0, 0, 1]), "timestamp": {"sec": -1, "nsec": 0}}]}
    path = hand_written(tmp_path / "bad.mcap", [("/tf", "foxglove.FrameTransforms", "jsonschema", "json",
                                                  [json.dumps(bad).encode()])])
    with pytest.raises(ft.FormatError) as err:
        ft.load_mcap(path)
    assert "/tf at 10 ns: transforms[1].transform.rotation: expected a unit quaternion" in str(err.value)
    assert "/tf at 10 ns: transforms[2].timestamp: expected whole sec >= 0" in str(err.value)
    good = [json.dumps({"transforms": [one("map", "a", [0, 0, 0, 1], sec=s)]}).encode() for s in (1, 2)]
    meta = hand_written(tmp_path / "meta.mcap", [("/tf", "foxglove.FrameTransforms", "jsonschema", "json", good)],
                        {"interpolation": json.dumps({"a": "cubic"})})
    with pytest.raises(ft.FormatError, match="metadata frametree: interpolation: expected an object of frame names"):
        ft.load_mcap(meta)


def test_a_missing_extra_is_one_line_naming_the_pip_install(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    real_import = builtins.__import__

    def no_mcap(name: str, *args: Any, **kwargs: Any) -> Any:
        if name.startswith("mcap"):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_mcap)
    with pytest.raises(ft.MissingExtraError) as err:
        ft.save_mcap(scene(), tmp_path / "x.mcap")
    assert str(err.value) == "writing MCAP files needs the 'mcap' package: pip install 'frametree[mcap]'"
    (tmp_path / "x.mcap").write_bytes(b"")
    assert main(["import", str(tmp_path / "x.mcap")]) == 6
    assert capsys.readouterr().err == ("frametree: reading MCAP files needs the 'mcap' package: "
                                       "pip install 'frametree[mcap]'\n")
    assert not (tmp_path / "y.mcap").exists()
