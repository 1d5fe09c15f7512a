"""Hostile glTF animations: each malformed file is a ``FormatError`` naming the place
(never another exception), built by mutating one field of a file ``save_gltf`` wrote."""

from __future__ import annotations

import copy
import json

import pytest

import frametree as ft


def _base(tmp_path) -> dict:
    tree = ft.FrameTree()
    tree.add_frame("scene")
    tree.add_frame("arm", "scene")
    tree.make_dynamic("arm")
    tree.set_transform("arm", ft.Transform.from_components([[0, 0, 0], [1, 0, 0], [2, 1, 0]]), stamp=[0.0, 1.0, 2.0])
    ft.save_gltf(tree, tmp_path / "base.gltf")
    return json.loads((tmp_path / "base.gltf").read_text())


def _uri(value):
    return lambda doc: doc["buffers"][0].update(uri=value)


# (mutation, the place the error must name)
BAD = {
    "a NUL in the buffer uri": (_uri("a%00b"), "buffers[0].uri"),
    "a buffer uri too long for the filesystem": (_uri("a" * 5000), "buffers[0].uri"),
    "a buffer uri below a file": (_uri("base.gltf/x"), "buffers[0].uri"),
    "a file: uri": (_uri("file:///etc/passwd"), "buffers[0].uri"),
    "a data uri without base64": (_uri("data:application/octet-stream,AAAA"), "buffers[0].uri"),
    "a 1 GB byteLength": (lambda doc: doc["buffers"][0].update(byteLength=1 << 30), "buffers[0].byteLength"),
    "interpolation a list": (lambda doc: doc["animations"][0]["samplers"][0].update(interpolation=["LINEAR"]),
                             "samplers[0].interpolation"),
    "interpolation an object": (lambda doc: doc["animations"][0]["samplers"][0].update(interpolation={}),
                                "samplers[0].interpolation"),
    "componentType a list": (lambda doc: doc["accessors"][0].update(componentType=[5126]),
                             "accessors[0].componentType"),
    "byteStride below the element": (lambda doc: doc["bufferViews"][0].update(byteStride=1), "accessors[0]"),
    "count 2**62": (lambda doc: doc["accessors"][0].update(count=2**62), "accessors[0]"),
    "bufferView past the buffer": (lambda doc: doc["bufferViews"][0].update(byteOffset=10**9), "accessors[0]"),
    "a node animated twice": (lambda doc: doc["animations"][0]["channels"].append(
        copy.deepcopy(doc["animations"][0]["channels"][0])), "channels[2]"),
    "decreasing times": (lambda doc: doc["accessors"][0].update(count=2, byteOffset=4), None),
}


@pytest.mark.parametrize("name", list(BAD))
def test_a_hostile_animation_is_a_format_error_naming_the_place(tmp_path, name):
    mutate, place = BAD[name]
    doc = _base(tmp_path)
    mutate(doc)
    path = tmp_path / "bad.gltf"
    path.write_text(json.dumps(doc))
    try:
        ft.load_gltf(path)
    except ft.FormatError as exc:
        assert place is None or place in str(exc), str(exc)
    else:
        assert place is None, "loaded"


@pytest.mark.parametrize("t0", [10**400, -(10**400), "1.0", [1], None], ids=["10^400", "-10^400", "str", "list", "null"])
def test_a_t0_that_is_no_float_is_taken_as_zero(tmp_path, t0):
    doc = _base(tmp_path)
    doc["animations"][0]["extras"] = {"frametree": {"t0": t0}}
    path = tmp_path / "t0.gltf"
    path.write_text(json.dumps(doc))
    assert ft.load_gltf(path).time_range("arm") == (0.0, 2.0)


def test_an_unreadable_scene_path_is_a_format_error(tmp_path):
    with pytest.raises(ft.FormatError, match="cannot read"):
        ft.load_gltf(tmp_path / ("a" * 5000 + ".gltf"))
