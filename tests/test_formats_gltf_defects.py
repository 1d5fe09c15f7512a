"""glTF defects of issue 19 (items 13, 14, 16, 19): deep nesting refused located, buffer files
outside the glTF's folder refused unless allowed, a leaf's non-positive scale with its own
message, and lengths in metres both ways. The oracle for what a file holds is pygltflib (an
independent reader) and plain arithmetic (1 cm = 0.01 m)."""

from __future__ import annotations

import base64
import json
import os
from pathlib import Path

import numpy as np
import pytest

import frametree as ft
from frametree._cli import main


def write(path: Path, doc: dict) -> Path:
    path.write_text(json.dumps(doc))
    return path


def moving_doc(tmp_path: Path) -> dict:
    """A file ``save_gltf`` wrote: one moving frame, its keyframes in a data: buffer."""
    tree = ft.FrameTree()
    tree.add_frame("scene")
    tree.add_frame("arm", "scene")
    tree.make_dynamic("arm")
    tree.set_transform("arm", ft.Transform.from_components([[0, 0, 0], [1, 0, 0], [2, 1, 0]]), stamp=[0.0, 1.0, 2.0])
    ft.save_gltf(tree, tmp_path / "made.gltf")
    return json.loads((tmp_path / "made.gltf").read_text())


def test_deep_nesting_is_a_located_format_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = '{"asset": {"version": "2.0"},\n "nodes": [{"extras": ' + "[" * 3000 + "]" * 3000 + "}]}"
    path = tmp_path / "deep.gltf"
    path.write_text(text)
    with pytest.raises(ft.FormatError) as info:  # on main: RecursionError
        ft.load_gltf(path)
    assert str(info.value).startswith(f"{path}:2:")
    assert "nested too deeply: expected at most 100 levels of arrays and objects" in str(info.value)
    glb = tmp_path / "deep.glb"
    chunk = text.encode() + b" " * (-len(text) % 4)
    glb.write_bytes(b"glTF" + (2).to_bytes(4, "little") + (20 + len(chunk)).to_bytes(4, "little")
                    + len(chunk).to_bytes(4, "little") + b"JSON" + chunk)
    assert main(["import", str(glb)]) == 3
    assert f"frametree: {glb}:2:" in capsys.readouterr().err


def test_a_buffer_outside_the_folder_is_refused_unless_allowed(tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    doc = moving_doc(tmp_path)
    blob = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])
    (tmp_path / "outside.bin").write_bytes(blob)
    (tmp_path / "model" / "sub").mkdir(parents=True)
    (tmp_path / "model" / "inside.bin").write_bytes(blob)
    os.symlink(tmp_path / "outside.bin", tmp_path / "model" / "link.bin")
    for uri, leaves in [("../outside.bin", True), ("inside.bin", False), ("sub/../inside.bin", False),
                        ("link.bin", True), ("%2E%2E/outside.bin", True), (str(tmp_path / "outside.bin"), True)]:
        doc["buffers"][0]["uri"] = uri
        path = write(tmp_path / "model" / "robot.gltf", doc)
        if not leaves:
            assert ft.load_gltf(path).is_dynamic("arm"), uri
            continue
        with pytest.raises(ft.FormatError) as info:  # on main: read, wherever it was (absolute paths refused)
            ft.load_gltf(path)
        assert str(info.value) == (f"{path}: buffers[0].uri: expected a path inside the glTF file's folder "
                                   f"({tmp_path / 'model'}), got {uri!r}, which leaves it (allow_outside=True, "
                                   "frametree import --allow-outside, reads it)"), uri
        tree = ft.load_gltf(path, allow_outside=True)
        assert tree.samples("arm")[0].tolist() == [0.0, 1.0, 2.0]
    doc["buffers"][0]["uri"] = "../outside.bin"
    path = write(tmp_path / "model" / "robot.gltf", doc)
    assert main(["import", str(path)]) == 3
    assert "which leaves it" in capsys.readouterr().err
    assert main(["import", str(path), "--allow-outside"]) == 0
    assert "arm:" in capsys.readouterr().out
    assert main(["import", str(tmp_path / "made.gltf"), "--format", "tf-json", "--allow-outside"]) == 2  # usage: a glTF flag on a tf-json import


def test_a_leaf_with_a_negative_or_zero_scale_has_its_own_message(tmp_path: Path) -> None:
    for scale, kind in (([-1, 1, 1], "negative"), ([1, 0, 1], "zero")):
        doc = {"asset": {"version": "2.0"}, "nodes": [{"name": "box", "scale": scale}]}
        with pytest.raises(ft.FormatError) as info:
            ft.load_gltf(write(tmp_path / "a.gltf", doc))
        message = str(info.value)
        assert "nodes[0] 'box'.scale: expected a scale of positive numbers on a node without children" in message
        assert f"got {[float(v) for v in scale]}: a negative one mirrors the node and a zero one collapses it" \
            in message
        assert "with children" not in message, kind  # on main: the message for a node with children


def scene(unit: str, per_metre: float) -> ft.FrameTree:
    """One scene, its lengths in ``unit`` (``per_metre`` of them to the metre): a static frame, and a
    moving one."""
    tree = ft.FrameTree(length_unit=unit)
    tree.add_frame("lab")
    tree.add_frame("arm", "lab", ft.Transform.from_axis_angle([0, 0, 1], 30, degrees=True,
                                                              translation=np.array([1.0, 0.25, 0.5]) * per_metre))
    tree.add_frame("tool", "arm")
    tree.make_dynamic("tool")
    tree.set_transform("tool", ft.Transform.from_components(np.array([[0, 0, 0.1], [0.2, 0, 0.1]]) * per_metre),
                       stamp=[0.0, 1.0])
    return tree


@pytest.mark.parametrize("suffix", [".gltf", ".glb"])
def test_a_centimetre_scene_is_written_in_metres(tmp_path: Path, suffix: str) -> None:
    pygltflib = pytest.importorskip("pygltflib")
    cm, m = scene("cm", 100.0), scene("m", 1.0)
    ft.save_gltf(cm, tmp_path / f"cm{suffix}")
    ft.save_gltf(m, tmp_path / f"m{suffix}")
    read_cm = pygltflib.GLTF2().load(str(tmp_path / f"cm{suffix}"))
    read_m = pygltflib.GLTF2().load(str(tmp_path / f"m{suffix}"))
    np.testing.assert_allclose(read_cm.nodes[0].translation, [1.0, 0.25, 0.5], rtol=1e-15)  # on main: [100, 25, 50]
    np.testing.assert_allclose(read_cm.nodes[0].translation, read_m.nodes[0].translation, rtol=1e-15)
    # the keyframes, as float32 in the buffer: the same bytes as the metre scene's (to float32 rounding)
    keys_cm = read_cm.binary_blob() if suffix == ".glb" else base64.b64decode(read_cm.buffers[0].uri.split(",")[1])
    keys_m = read_m.binary_blob() if suffix == ".glb" else base64.b64decode(read_m.buffers[0].uri.split(",")[1])
    np.testing.assert_allclose(np.frombuffer(keys_cm, "<f4"), np.frombuffer(keys_m, "<f4"), rtol=1e-7)
    # read back: in centimetres by default (frametree recorded the scene's unit), in metres when asked
    back = ft.load_gltf(tmp_path / f"cm{suffix}")
    assert back.length_unit == "cm"
    metres = ft.load_gltf(tmp_path / f"cm{suffix}", length_unit="m")
    assert metres.length_unit == "m"
    for t in (0.0, 0.5, 1.0):
        for name in ("arm", "tool"):
            want = m.pose(name, relative_to="lab", at=t)
            got = metres.pose(name, relative_to="lab", at=t)
            np.testing.assert_allclose(got.translation, want.translation, atol=1e-7)
            np.testing.assert_allclose(back.pose(name, relative_to="lab", at=t).translation,
                                       want.translation * 100, atol=1e-5)
    mm = ft.load_gltf(tmp_path / f"m{suffix}", length_unit="mm")  # a plain metre file, read into millimetres
    np.testing.assert_allclose(mm.transform("arm").translation, [1000, 250, 500], rtol=1e-15)


def test_units_that_cannot_be_converted(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    odd = ft.FrameTree(length_unit="px")
    odd.add_frame("lab")
    odd.add_frame("arm", "lab", ft.Transform.from_translation([3, 0, 0]))
    with pytest.raises(ft.FrameTreeError, match=r"length unit: glTF lengths are metres, expected a tree in a unit "
                                                r"frametree converts \(m, km, dm, cm, mm, .*\), got 'px'"):
        ft.dumps_gltf(odd)  # on main: written as 3 m
    path = write(tmp_path / "a.gltf", {"asset": {"version": "2.0"}, "nodes": [{"name": "a", "translation": [1, 0, 0]}]})
    with pytest.raises(ft.FormatError, match=r"length_unit: expected a length unit frametree converts .* got 'px'"):
        ft.load_gltf(path, length_unit="px")
    assert main(["import", str(path), "--length-unit", "cm"]) == 0
    assert ft.loads_scene(capsys.readouterr().out).transform("a").translation.tolist() == [100.0, 0.0, 0.0]
    assert main(["import", str(path), "--format", "tf-json", "--length-unit", "cm"]) == 2  # usage


def test_a_file_an_older_frametree_wrote_is_read_as_written(tmp_path: Path) -> None:
    """Before lengths were converted, an export in centimetres held centimetres (no ``lengths`` key)."""
    doc = {"asset": {"version": "2.0", "extras": {"frametree": {"length_unit": "cm"}}},
           "nodes": [{"name": "a", "translation": [100, 0, 0]}]}
    path = write(tmp_path / "old.gltf", doc)
    tree = ft.load_gltf(path)
    assert tree.length_unit == "cm" and tree.transform("a").translation.tolist() == [100.0, 0.0, 0.0]
    np.testing.assert_allclose(ft.load_gltf(path, length_unit="m").transform("a").translation, [1, 0, 0])
