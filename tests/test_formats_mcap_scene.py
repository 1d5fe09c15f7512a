"""Frames' geometry in MCAP files: ``foxglove.SceneUpdate`` on ``/scene`` and ``/scene/collision``.

Oracles: the ``mcap`` package's own reader; each message checked against its embedded JSON
schema (jsonschema) and parsed into Foxglove's own compiled protobuf ``SceneUpdate``
(``foxglove-schemas-protobuf``: every field name is Foxglove's); its numbers against the
scene's worked by hand (centimetres to metres, diameters, scipy's quaternion) and the mesh
files' own bytes.
"""

from __future__ import annotations

import base64
import datetime
import json
import warnings
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest
from google.protobuf import json_format
from mcap.reader import make_reader
from scipy.spatial.transform import Rotation

import frametree as ft
from geometry_scene import OBJ, STL, T0_NS, write_scene

scene_pb2 = pytest.importorskip("foxglove_schemas_protobuf.SceneUpdate_pb2",
                                reason="foxglove-schemas-protobuf (in the test extra) is not installed")


def as_protobuf(doc: dict[str, Any]) -> Any:
    """``doc`` parsed into Foxglove's protobuf ``SceneUpdate`` (its times made protobuf's JSON: RFC 3339
    timestamps, durations in seconds)."""
    def times(node: Any, key: str = "") -> Any:
        if isinstance(node, dict) and set(node) == {"sec", "nsec"}:
            if key == "lifetime":
                return f"{node['sec']}.{node['nsec']:09d}s"
            moment = datetime.datetime.fromtimestamp(node["sec"], datetime.timezone.utc)
            return moment.strftime("%Y-%m-%dT%H:%M:%S") + f".{node['nsec']:09d}Z"
        if isinstance(node, dict):
            return {k: times(v, k) for k, v in node.items()}
        return [times(v) for v in node] if isinstance(node, list) else node

    return json_format.ParseDict(times(doc), scene_pb2.SceneUpdate())


def scene_messages(path: Path) -> dict[str, tuple[int, dict[str, Any]]]:
    """Each ``SceneUpdate`` topic's one message: (log time, decoded JSON), checked as the module says."""
    out = {}
    with open(path, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            if schema.name != "foxglove.SceneUpdate":
                continue
            assert (schema.encoding, channel.message_encoding) == ("jsonschema", "json") and channel.topic not in out
            doc = json.loads(message.data)
            jsonschema.validate(doc, json.loads(schema.data))
            as_protobuf(doc)
            out[channel.topic] = (message.log_time, doc)
    return out


def xyz(v: dict[str, float], keys: str = "xyz") -> list[float]:
    return [v[k] for k in keys]


def test_an_independent_reader_sees_each_frames_shapes(tmp_path: Path) -> None:
    tree = write_scene(tmp_path)
    with pytest.warns(ft.GeometryWarning, match=r"frame 'table': visual 3: mesh file 'meshes/gone.stl': not found"):
        ft.save_mcap(tree, tmp_path / "scene.mcap", mesh_base=tmp_path)
    topics = scene_messages(tmp_path / "scene.mcap")
    assert set(topics) == {"/scene", "/scene/collision"}
    (log, visual), (_, collision) = topics["/scene"], topics["/scene/collision"]
    assert log == T0_NS and visual["deletions"] == []  # at the start: the earliest sample
    [table] = visual["entities"]  # (arm has a collision box only)
    assert (table["id"], table["frame_id"], table["frame_locked"], table["lifetime"]) == (
        "table", "table", True, {"sec": 0, "nsec": 0})
    assert [pair["key"] for pair in table["metadata"]] == ["frametree.geometry"]
    [box] = table["cubes"]
    np.testing.assert_allclose(xyz(box["size"]), [1.2, 0.8, 0.04], atol=1e-15)
    np.testing.assert_allclose(xyz(box["pose"]["position"]), [0, 0, 0.72], atol=1e-15)
    assert box["color"] == {"r": 0.6, "g": 0.4, "b": 0.2, "a": 1.0}
    [sphere] = table["spheres"]
    np.testing.assert_allclose(xyz(sphere["size"]), [0.1] * 3, atol=1e-15)
    np.testing.assert_allclose(xyz(sphere["pose"]["orientation"], "xyzw"),
                               Rotation.from_euler("z", 90, degrees=True).as_quat(), atol=1e-15)
    assert sphere["color"] == {"r": 0.7, "g": 0.7, "b": 0.7, "a": 1.0}  # no material: grey
    stl, glb = table["models"]  # (gone.stl left out)
    assert base64.b64decode(stl["data"]) == STL.encode() and stl["media_type"] == "model/stl" and stl["url"] == ""
    np.testing.assert_allclose(xyz(stl["scale"]), [0.001] * 3, atol=1e-18)
    assert stl["override_color"] and stl["color"] == {"r": 0.8, "g": 0.8, "b": 0.8, "a": 0.5}
    assert base64.b64decode(glb["data"]) == (tmp_path / "meshes" / "robot.glb").read_bytes()
    assert glb["media_type"] == "model/gltf-binary" and not glb["override_color"]
    np.testing.assert_allclose(xyz(glb["pose"]["position"]), [0, 0, 0.1], atol=1e-15)
    assert table["cylinders"] == [] and table["arrows"] == table["lines"] == table["texts"] == []
    table_c, arm_c = collision["entities"]
    [cylinder] = table_c["cylinders"]
    np.testing.assert_allclose(xyz(cylinder["size"]), [0.06, 0.06, 0.7], atol=1e-15)  # diameters, length
    np.testing.assert_allclose(xyz(cylinder["pose"]["position"]), [0.55, 0.35, 0.35], atol=1e-15)
    assert (cylinder["bottom_scale"], cylinder["top_scale"]) == (1.0, 1.0)
    [obj] = table_c["models"]
    assert base64.b64decode(obj["data"]) == OBJ.encode() and obj["media_type"] == "model/obj"
    assert arm_c["frame_id"] == "arm" and xyz(arm_c["cubes"][0]["size"]) == pytest.approx([0.1, 0.1, 0.5])


def test_load_mcap_reads_the_frames_of_a_file_with_a_scene(tmp_path: Path) -> None:
    tree = write_scene(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ft.GeometryWarning)
        ft.save_mcap(tree, tmp_path / "scene.mcap", mesh_base=tmp_path)
    back = ft.load_mcap(tmp_path / "scene.mcap")
    assert set(back) == set(tree) and back.parent("arm") == "table"
    for t in (0.0, 0.5, 1.0):
        np.testing.assert_allclose(back.pose("arm", relative_to="world", at=T0_NS / 1e9 + t).translation,
                                   [1.0, 0.2 * t, 0.8], atol=1e-12)
    for frame in ("table", "arm"):  # frametree's description in the entities' metadata: every shape, in metres
        ours, theirs = tree.geometry(frame), back.geometry(frame)
        assert [(g.shape, g.role, g.file, g.material) for g in theirs] == \
            [(g.shape, g.role, g.file, g.material) for g in ours]
        for a, b in zip(ours, theirs):
            assert b.size == pytest.approx([v / 100 for v in a.size], abs=1e-12)
            np.testing.assert_allclose(b.origin.as_matrix()[:3, 3], a.origin.as_matrix()[:3, 3] / 100, atol=1e-12)
    assert back.inertial("table").mass == 20.0  # type: ignore[union-attr]


def write_scene_update(path: Path, doc: dict[str, Any]) -> None:
    """An MCAP file of one static transform and one JSON ``SceneUpdate`` ``doc`` on ``/scene``."""
    from mcap.writer import Writer

    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start()
        tf = writer.register_schema(name="foxglove.FrameTransforms", encoding="jsonschema", data=b"{}")
        scene = writer.register_schema(name="foxglove.SceneUpdate", encoding="jsonschema", data=b"{}")
        channels = [writer.register_channel(topic=t, message_encoding="json", schema_id=s)
                    for t, s in (("/tf_static", tf), ("/scene", scene))]
        writer.add_message(channel_id=channels[0], log_time=5, publish_time=5, data=json.dumps({"transforms": [
            {"timestamp": {"sec": 0, "nsec": 5}, "parent_frame_id": "w", "child_frame_id": "a",
             "translation": {"x": 1, "y": 0, "z": 0}, "rotation": {"x": 0, "y": 0, "z": 0, "w": 1}}]}).encode())
        writer.add_message(channel_id=channels[1], log_time=7, publish_time=7, data=json.dumps(doc).encode())
        writer.finish()


def test_a_scene_not_frametrees_is_left_alone_and_a_broken_description_named(tmp_path: Path) -> None:
    cube = {"pose": {"position": {"x": 0, "y": 0, "z": 0}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}},
            "size": {"x": 1, "y": 1, "z": 1}, "color": {"r": 1, "g": 0, "b": 0, "a": 1}}
    write_scene_update(tmp_path / "theirs.mcap", {"deletions": [], "entities": [
        {"frame_id": "a", "id": "x", "cubes": [cube]}]})
    tree = ft.load_mcap(tmp_path / "theirs.mcap")
    assert set(tree) == {"w", "a"} and tree.geometry("a") == ()
    write_scene_update(tmp_path / "broken.mcap", {"deletions": [], "entities": [
        {"frame_id": "a", "id": "a", "metadata": [{"key": "frametree.geometry", "value": "{\"geometry\": [{}]}"}]}]})
    with pytest.raises(ft.FormatError, match=r"broken\.mcap: /scene at 7 ns: entities\[0\]: metadata "
                                             r"frametree\.geometry: expected frametree's geometry description"):
        ft.load_mcap(tmp_path / "broken.mcap")


def test_a_package_file_not_found_is_sent_as_its_url(tmp_path: Path) -> None:
    tree = ft.FrameTree()
    tree.add_frame("w")
    tree.set_geometry("w", ft.Geometry("mesh", file="package://robot/meshes/base.dae", scale=0.5))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning: Foxglove finds the package
        ft.save_mcap(tree, tmp_path / "w.mcap")
    [model] = scene_messages(tmp_path / "w.mcap")["/scene"][1]["entities"][0]["models"]
    assert (model["url"], model["data"], model["media_type"]) == ("package://robot/meshes/base.dae", "", "")
    assert xyz(model["scale"]) == [0.5] * 3


def test_a_tree_without_geometry_has_no_scene_topic(tmp_path: Path) -> None:
    tree = ft.loads_scene("frametree: 1\nframes:\n  w: {}\n  a: {parent: w, translation: [1, 0, 0]}\n")
    ft.save_mcap(tree, tmp_path / "plain.mcap")
    assert scene_messages(tmp_path / "plain.mcap") == {}


def test_the_cli_export_finds_the_meshes_beside_the_scene(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    from frametree._cli import main

    write_scene(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ft.GeometryWarning)  # gone.stl
        assert main(["export", "--scene", "../scene.yaml", "-o", "scene.mcap"]) == 0
    models = scene_messages(elsewhere / "scene.mcap")["/scene"][1]["entities"][0]["models"]
    assert [m["media_type"] for m in models] == ["model/stl", "model/gltf-binary"]
