"""glTF animations as moving frames, and moving frames as a glTF animation.

Oracles: the keyframes the Khronos glTF tutorial publishes for its SimpleSkin sample
(Debian's assimp-testmodels ships the file), scipy's Slerp and numpy's interp for the
motion between keyframes, and the written buffers decoded here with base64 and
``np.frombuffer`` (and pygltflib's reading of the container), not with the reader under
test.
"""

from __future__ import annotations

import base64
import json
import math
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

import frametree as ft
from frametree._cli import main

SKIN = Path("/usr/share/assimp/models/glTF2/simple_skin/simple_skin.gltf")
MORPH = Path("/usr/share/assimp/models/glTF2/glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf")
needs_samples = pytest.mark.skipif(
    not SKIN.is_file(), reason="Debian's assimp-testmodels is not installed (.ci/install-formats-data installs it)")

# The glTF tutorial's SimpleSkin: node 2 turns about z, keyframes every 0.5 s, as published (x, y, z, w).
C, S = 0.924, 0.383
TUTORIAL = [(0, 0, 0, 1), (0, 0, S, C), (0, 0, 0.707, 0.707), (0, 0, 0.707, 0.707), (0, 0, S, C), (0, 0, 0, 1),
            (0, 0, 0, 1), (0, 0, -S, C), (0, 0, -0.707, 0.707), (0, 0, -0.707, 0.707), (0, 0, -S, C), (0, 0, 0, 1)]


@needs_samples
def test_the_tutorials_skin_joint_moves_through_its_published_keyframes() -> None:
    tree = ft.load_gltf(SKIN)
    assert [name for name in tree if tree.is_dynamic(name)] == ["node_2"]
    stamps, samples = tree.samples("node_2")
    np.testing.assert_array_equal(stamps, np.arange(12) * 0.5)
    published = Rotation.from_quat(TUTORIAL)  # scipy's order is (x, y, z, w) too; it normalizes
    np.testing.assert_allclose(samples.as_rotation_matrix(), published.as_matrix(), atol=1e-12)
    for t in (0.25, 0.8, 3.6, 5.2):  # between keyframes: glTF's LINEAR is SLERP
        k = int(t / 0.5)
        expected = Slerp([0, 1], published[k:k + 2])([(t - 0.5 * k) / 0.5]).as_matrix()[0]
        tf = tree.pose("node_2", relative_to="scene", at=t)
        np.testing.assert_allclose(tf.as_rotation_matrix(), expected, atol=1e-12)
        np.testing.assert_allclose(tf.translation, [0, 1, 0], atol=1e-15)  # node 1's offset
    assert tree.metadata("scene")["gltf"]["animations"] == [None]
    still = ft.load_gltf(SKIN, animation=None)
    assert not any(still.is_dynamic(name) for name in still)
    assert still.metadata("scene")["gltf"]["animation"] is None


@needs_samples
def test_a_morph_weights_animation_moves_no_frame_and_is_listed_by_name() -> None:
    tree = ft.load_gltf(MORPH)
    assert not any(tree.is_dynamic(name) for name in tree)
    assert tree.metadata(tree.roots()[0])["gltf"]["animations"] == ["Square"]
    assert ft.load_gltf(MORPH, animation="Square").metadata(tree.roots()[0])["gltf"]["animation"] == 0
    with pytest.raises(ft.FormatError, match=r"animation: expected the index or name of one of the file's "
                                             r"animations \(0 'Square'\), got 'Walk'"):
        ft.load_gltf(MORPH, animation="Walk")


def animated(channels: list[tuple[str, str, list[float], list[list[float]]]], nodes: list[Any] | None = None,
             extras: dict[str, Any] | None = None) -> dict[str, Any]:
    """A glTF document animating node 1 (child of node 0): each channel is (path, mode, times, values)."""
    blob = bytearray()
    accessors, views, samplers, chans = [], [], [], []
    for path, mode, times, values in channels:
        for data, kind in ((times, "SCALAR"), (values, "VEC4" if path == "rotation" else "VEC3")):
            raw = np.asarray(data, dtype="<f4").tobytes()
            views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(raw)})
            accessors.append({"bufferView": len(views) - 1, "componentType": 5126, "count": len(data), "type": kind})
            blob.extend(raw)
        samplers.append({"input": len(accessors) - 2, "output": len(accessors) - 1, "interpolation": mode})
        chans.append({"sampler": len(samplers) - 1, "target": {"node": 1, "path": path}})
    clip: dict[str, Any] = {"name": "clip", "channels": chans, "samplers": samplers}
    if extras:
        clip["extras"] = extras
    return {"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}],
            "nodes": nodes or [{"name": "base", "children": [1]}, {"name": "arm", "translation": [0, 0, 5]}],
            "animations": [clip], "accessors": accessors, "bufferViews": views,
            "buffers": [{"byteLength": len(blob),
                         "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}]}


def write(tmp_path: Path, doc: dict[str, Any], name: str = "a.gltf") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def test_channels_at_different_times_are_merged_without_changing_the_motion(tmp_path: Path) -> None:
    quarter = [0, 0, math.sin(math.pi / 4), math.cos(math.pi / 4)]
    doc = animated([("translation", "LINEAR", [0.0, 2.0], [[0, 0, 0], [4, 0, 0]]),
                    ("rotation", "LINEAR", [1.0, 3.0], [[0, 0, 0, 1], quarter])])
    tree = ft.load_gltf(write(tmp_path, doc))
    np.testing.assert_array_equal(tree.samples("arm")[0], [0.0, 1.0, 2.0, 3.0])
    turn = Slerp([1.0, 3.0], Rotation.from_quat([[0, 0, 0, 1], quarter]))
    for t in np.linspace(0, 3, 13):  # each channel on its own, held at its ends as glTF says
        tf = tree.pose("arm", relative_to="base", at=t)
        np.testing.assert_allclose(tf.translation, [np.interp(t, [0, 2], [0, 4]), 0, 0], atol=1e-6)
        np.testing.assert_allclose(tf.as_rotation_matrix(), turn([min(max(t, 1.0), 3.0)]).as_matrix()[0], atol=1e-6)


def test_step_keeps_the_earlier_key_and_an_unanimated_channel_keeps_the_rest_pose(tmp_path: Path) -> None:
    tree = ft.load_gltf(write(tmp_path, animated([("translation", "STEP", [0.0, 1.0], [[1, 0, 0], [2, 0, 0]])])))
    assert tree.interpolation("arm") == "step"
    np.testing.assert_allclose(tree.pose("arm", relative_to="base", at=0.99).translation, [1, 0, 0])
    np.testing.assert_allclose(tree.pose("arm", relative_to="base", at=1.0).translation, [2, 0, 0])
    doc = animated([("translation", "STEP", [0.0, 2.0], [[1, 0, 0], [3, 0, 0]]),
                    ("rotation", "STEP", [1.0, 3.0], [[0, 0, 0, 1], [0, 0, 1, 0]])])
    tree = ft.load_gltf(write(tmp_path, doc))  # merged at 0, 1, 2, 3: each channel still steps at its own keys
    for t, x, half_turns in ((0.5, 1, 0), (1.5, 1, 0), (2.5, 3, 0), (3.0, 3, 1)):
        tf = tree.pose("arm", relative_to="base", at=t)
        np.testing.assert_allclose(tf.translation, [x, 0, 0], atol=1e-12)
        np.testing.assert_allclose(tf.as_rotation_matrix(), Rotation.from_rotvec([0, 0, math.pi * half_turns]
                                                                                ).as_matrix(), atol=1e-12)
    doc = animated([("rotation", "LINEAR", [0.0, 1.0], [[0, 0, 0, 1], [0, 0, 1, 0]])])
    tree = ft.load_gltf(write(tmp_path, doc))
    np.testing.assert_allclose(tree.pose("arm", relative_to="base", at=0.5).translation, [0, 0, 5])  # the node's own


@pytest.mark.parametrize(("change", "message"), [
    (lambda d: d["animations"][0]["samplers"][0].update(interpolation="CUBICSPLINE"),
     "animations[0].samplers[0].interpolation: expected LINEAR or STEP"),
    (lambda d: d["accessors"][0].update(count=9), "accessors[0]: expected 9 aligned SCALAR of 4-byte numbers"),
    (lambda d: d["accessors"][1].update(type="VEC2"), "accessors[1].type: expected 'VEC3'"),
    (lambda d: d["accessors"][0].update(componentType=5121, normalized=True), "accessors[0].componentType: expected 5126"),
    (lambda d: d["accessors"][0].update(sparse={}), "accessors[0]: expected a dense accessor"),
    (lambda d: d["buffers"][0].update(uri="https://example.com/a.bin"), "buffers[0].uri: expected a data URI or a path"),
    (lambda d: d["buffers"][0].update(uri="data:application/octet-stream;base64,@@@@"), "expected base64 data"),
    (lambda d: d["buffers"][0].update(byteLength=10 ** 6), "buffers[0].byteLength: expected a whole number from 1"),
    (lambda d: d["buffers"][0].update(uri="missing.bin"), "buffers[0].uri:"),
    (lambda d: d["animations"][0]["channels"][0].update(sampler=5), "animations[0].channels[0].sampler"),
    (lambda d: d["animations"][0]["channels"][0]["target"].update(path="skew"), "expected translation, rotation"),
    (lambda d: d["nodes"][1].update(matrix=[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1], translation=None)
     or d["nodes"][1].pop("translation"), "glTF animates only nodes with translation/rotation/scale"),
])
def test_a_malformed_animation_is_refused_naming_the_place(tmp_path: Path, change: Any, message: str) -> None:
    doc = animated([("translation", "LINEAR", [0.0, 1.0], [[0, 0, 0], [1, 0, 0]])])
    change(doc)
    with pytest.raises(ft.FormatError, match=None) as info:
        ft.load_gltf(write(tmp_path, doc))
    assert message in str(info.value)
    assert not ft.load_gltf(write(tmp_path, doc), animation=None).is_dynamic("arm")  # the rest pose still reads


def test_times_values_and_interpolations_that_cannot_be_held_are_refused(tmp_path: Path) -> None:
    cases = [
        ([("translation", "LINEAR", [1.0, 1.0], [[0, 0, 0], [1, 0, 0]])], "expected strictly increasing times"),
        ([("rotation", "LINEAR", [0.0, 1.0], [[0, 0, 0, 1], [0, 0, 0, 2]])], "expected unit quaternions"),
        ([("translation", "LINEAR", [0.0, 1.0], [[0, 0, float("nan")], [1, 0, 0]])], "expected finite numbers"),
        ([("translation", "LINEAR", [0.0, 1.0], [[0, 0, 0], [1, 0, 0]]),
          ("rotation", "STEP", [0.0, 1.0], [[0, 0, 0, 1], [0, 0, 0, 1]])], "got linear and step"),
        ([("translation", "LINEAR", [0.0, 1.0], [[0, 0, 0], [1, 0, 0]])] * 2, "expected one translation channel"),
        ([("scale", "LINEAR", [0.0, 1.0], [[1, 1, 1], [2, 2, 2]])], None),  # a leaf's scale only scales its mesh
    ]
    for channels, message in cases:
        path = write(tmp_path, animated(channels))
        if message is None:
            assert not ft.load_gltf(path).is_dynamic("arm")
            continue
        with pytest.raises(ft.FormatError) as info:
            ft.load_gltf(path)
        assert message in str(info.value), (message, str(info.value))
    doc = animated([("translation", "LINEAR", [0.0, 1.0], [[0, 0, 0], [1, 0, 0]])], extras={"frametree": {"t0": 1e300}})
    with pytest.raises(ft.FormatError, match=r"animations\[0\]\.extras\.frametree\.t0: expected a start time "
                                             r"that keeps nodes\[1\]'s 2 key times apart, got 1e\+300"):
        ft.load_gltf(write(tmp_path, doc))  # 1e300 + 0 == 1e300 + 1: the keys would collapse into one
    nodes = [{"name": "base", "children": [1]}, {"name": "arm", "children": [2]}, {"name": "tip"}]
    doc = animated([("scale", "LINEAR", [0.0, 1.0], [[1, 1, 1], [2, 2, 2]])], nodes=nodes)
    with pytest.raises(ft.FormatError, match=r"expected no scale on nodes\[1\], which has children"):
        ft.load_gltf(write(tmp_path, doc))


def moving_tree() -> ft.FrameTree:
    """Three moving frames at Unix-epoch stamps, one per interpolation."""
    tree = ft.FrameTree()
    tree.add_frame("world")
    tree.add_frame("base", "world", ft.Transform.from_translation([0, 0, 1]))
    t0 = 1_765_000_000.0
    for name, method in (("lin", "linear"), ("screw", "sclerp"), ("step", "step")):
        stamps = t0 + np.array([0.0, 0.5, 1.25, 2.0])
        turn = ft.Transform.from_axis_angle([0, 0, 1], [0.0, 40.0, 100.0, 170.0], degrees=True,
                                            translation=[[0, 0, 0], [1, 0, 0], [1, 2, 0], [0, 2, 3]])
        tree.add_frame(name, "base", turn, stamp=stamps, interpolation=method)
    return tree


@pytest.mark.parametrize("suffix", [".gltf", ".glb"])
def test_moving_frames_export_as_one_clip_and_load_back_moving(tmp_path: Path, suffix: str) -> None:
    tree = moving_tree()
    path = tmp_path / f"moving{suffix}"
    ft.save_gltf(tree, path)
    back = ft.load_gltf(path)
    for name in ("lin", "screw", "step"):
        assert back.interpolation(name) == tree.interpolation(name)
        np.testing.assert_allclose(back.samples(name)[0], tree.samples(name)[0], rtol=0, atol=1e-6)
        for t in 1_765_000_000.0 + np.array([0.0, 0.3, 0.5, 1.0, 1.9, 2.0]):  # float32 keys: about 1e-7
            assert back.pose(name, relative_to="world", at=t).approx_equal(
                tree.pose(name, relative_to="world", at=t), atol=1e-5), (name, t)
    assert not back.is_dynamic("base")


def test_the_written_clip_decodes_independently(tmp_path: Path) -> None:
    tree = moving_tree()
    doc = json.loads(ft.dumps_gltf(tree))
    clip, = doc["animations"]
    assert clip["name"] == "frametree" and clip["extras"] == {"frametree": {"t0": 1_765_000_000.0}}
    blob = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])
    assert len(blob) == doc["buffers"][0]["byteLength"]

    def read(i: int) -> np.ndarray:
        acc = doc["accessors"][i]
        view = doc["bufferViews"][acc["bufferView"]]
        width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc["type"]]
        return np.frombuffer(blob, "<f4", acc["count"] * width, view["byteOffset"]).reshape(acc["count"], width)

    nodes = {node["name"]: i for i, node in enumerate(doc["nodes"])}
    modes = {}
    for channel in clip["channels"]:
        sampler = clip["samplers"][channel["sampler"]]
        name = doc["nodes"][channel["target"]["node"]]["name"]
        modes[name] = (sampler["interpolation"], sampler.get("extras"))
        stamps, samples = tree.samples(name)
        np.testing.assert_allclose(read(sampler["input"])[:, 0], stamps - 1_765_000_000.0, atol=1e-7)
        assert doc["accessors"][sampler["input"]]["max"] == [2.0]  # glTF requires the input's bounds
        expected = samples.translation if channel["target"]["path"] == "translation" else \
            Rotation.from_matrix(samples.as_rotation_matrix()).as_quat()
        got = read(sampler["output"])
        if channel["target"]["path"] == "rotation":  # q and -q are one rotation
            got = got * np.sign(np.sum(got * expected, axis=1))[:, None]
        np.testing.assert_allclose(got, expected, atol=1e-6)
    assert set(nodes) == {"base", "lin", "screw", "step"}
    assert modes == {"lin": ("LINEAR", None), "screw": ("LINEAR", {"frametree": {"interpolation": "sclerp"}}),
                     "step": ("STEP", None)}


def test_the_glb_keeps_its_keyframes_in_the_binary_chunk(tmp_path: Path) -> None:
    ft.save_gltf(moving_tree(), tmp_path / "m.glb")
    data = (tmp_path / "m.glb").read_bytes()
    size, kind = struct.unpack_from("<II", data, 12)
    assert kind == 0x4E4F534A
    doc = json.loads(data[20:20 + size])
    assert doc["buffers"] == [{"byteLength": doc["buffers"][0]["byteLength"]}]  # no uri: the BIN chunk
    start = 20 + size
    binary, kind = struct.unpack_from("<II", data, start)
    assert kind == 0x004E4942 and binary >= doc["buffers"][0]["byteLength"] and start + 8 + binary == len(data)
    pygltflib = pytest.importorskip("pygltflib")
    glb = pygltflib.GLTF2().load(str(tmp_path / "m.glb"))
    assert len(glb.animations) == 1 and len(glb.binary_blob()) == binary
    (tmp_path / "cut.glb").write_bytes(data[:12] + data[12:start + 8] + data[start + 8:start + 16])
    with pytest.raises(ft.FormatError, match="GLB container"):
        ft.load_gltf(tmp_path / "cut.glb")


def test_cli_imports_an_animation_or_the_rest_pose(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ft.save_gltf(moving_tree(), tmp_path / "m.gltf")
    assert main(["import", str(tmp_path / "m.gltf"), "-o", str(tmp_path / "m.yaml")]) == 0
    assert ft.load_scene(tmp_path / "m.yaml").interpolation("screw") == "sclerp"
    assert main(["import", str(tmp_path / "m.gltf"), "--animation", "none", "-o", str(tmp_path / "r.yaml")]) == 0
    assert not ft.load_scene(tmp_path / "r.yaml").is_dynamic("screw")
    capsys.readouterr()
    assert main(["import", str(tmp_path / "m.gltf"), "--animation", "3"]) == 3
    assert "animation: expected the index or name of one of the file's animations (0 'frametree'), got 3" \
        in capsys.readouterr().err
    assert main(["import", str(tmp_path / "m.gltf"), "--format", "gltf", "--animation", "frametree"]) == 0


def _swing() -> ft.FrameTree:
    """A shoulder that swings 0 -> 270 degrees about z in two seconds, the long way."""
    tree = ft.FrameTree()
    tree.add_frame("base")
    tree.add_frame("arm", "base", ft.Transform.from_translation([0.0, 0.0, 1.0]),
                   joint=ft.Joint("continuous", axis=[0, 0, 1], name="shoulder"))
    tree.add_frame("hand", "arm", ft.Transform.from_translation([1.0, 0.0, 0.0]))
    tree.make_dynamic("arm")
    tree.set_joint_positions({"shoulder": [0.0, math.radians(270)]}, stamp=[0.0, 2.0])
    return tree


def test_a_joint_swinging_past_half_a_turn_exports_the_way_it_went(tmp_path: Path) -> None:
    """glTF and tf2 interpolate poses, which turn the short way: the writer adds keys so
    that each step turns at most 90 degrees, and another program's slerp (scipy's) of the
    keys it reads follows the joint: 135 degrees at t = 1, not -45."""
    tree = _swing()
    doc = json.loads(ft.dumps_gltf(tree))
    blob = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])

    def read(i: int) -> np.ndarray:
        acc = doc["accessors"][i]
        view = doc["bufferViews"][acc["bufferView"]]
        width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc["type"]]
        return np.frombuffer(blob, "<f4", acc["count"] * width, view["byteOffset"]).reshape(acc["count"], width)

    clip, = doc["animations"]
    sampler = next(clip["samplers"][c["sampler"]] for c in clip["channels"] if c["target"]["path"] == "rotation")
    times, keys = read(sampler["input"])[:, 0].astype(float), Rotation.from_quat(read(sampler["output"]))
    steps = (keys[:-1].inv() * keys[1:]).magnitude()
    assert len(times) == 4 and np.all(np.degrees(steps) <= 90 + 1e-4)
    for t in (0.5, 1.0, 1.5, 1.9):
        turned = Slerp(times, keys)(t).as_rotvec()
        want = math.radians(135 * t)
        np.testing.assert_allclose(turned, [0, 0, want] if want <= math.pi else [0, 0, want - 2 * math.pi],
                                   atol=1e-6)
    for back in (ft.load_gltf(_saved(tmp_path, tree, "swing.glb")), ft.load_tf_json(_saved(tmp_path, tree, "swing.json"))):
        for t in (0.25, 1.0, 1.7):
            theta = math.radians(135 * t)
            want = np.array([math.cos(theta), math.sin(theta), 1.0])  # the hand, 1 m out on the arm
            np.testing.assert_allclose(back.pose("hand", relative_to="base", at=t).translation, want, atol=1e-6)


def _saved(tmp_path: Path, tree: ft.FrameTree, name: str) -> Path:
    path = tmp_path / name
    (ft.save_gltf if name.endswith(".glb") else ft.save_tf_json)(tree, path)
    return path
