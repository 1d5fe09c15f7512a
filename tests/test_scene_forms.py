"""Every way a scene file can write a pose loads to what scipy's Rotation says it is.

The oracle is scipy.spatial.transform.Rotation (and plain 4x4 matrix algebra written
here), never frametree's own conversions.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from quick import examples
from scipy.spatial.transform import Rotation

import frametree
from frametree import loads_scene, parse_frame, scene_json_schema

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
angle_deg = st.floats(min_value=-720, max_value=720, allow_nan=False)
vec3 = st.tuples(finite, finite, finite)
unit_ish = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 4).filter(lambda q: np.linalg.norm(q) > 1e-3)
axis3 = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3).filter(lambda a: np.linalg.norm(a) > 1e-3)
SEQUENCES = ["xyz", "zyx", "xzx", "yxz", "zxz", "XYZ", "ZYX", "ZXZ", "YZY", "XZY"]


def yaml_num(v: float) -> str:
    return repr(float(v))


def yaml_list(vs) -> str:
    return "[" + ", ".join(yaml_num(v) for v in vs) + "]"


def one_frame(rotation: str, *, unit: str = "deg", translation=(0.0, 0.0, 0.0)) -> frametree.FrameTree:
    text = (f"frametree: 1\nunits: {{angle: {unit}}}\nframes:\n  root: {{}}\n"
            f"  f:\n    parent: root\n    translation: {yaml_list(translation)}\n    rotation: {rotation}\n")
    return loads_scene(text)


def check(tree: frametree.FrameTree, expected: Rotation, translation=(0.0, 0.0, 0.0)) -> None:
    tf = tree.transform("f")
    np.testing.assert_allclose(tf.as_rotation_matrix(), expected.as_matrix(), atol=1e-9)
    np.testing.assert_allclose(tf.translation, translation, atol=1e-9 * (1 + np.max(np.abs(translation))))


@settings(max_examples=examples(40), deadline=None)
@given(q=unit_ish, t=vec3)
def test_wxyz_xyzw_and_components(q, t):
    w, x, y, z = q
    expected = Rotation.from_quat([x, y, z, w])  # scipy is scalar-last
    check(one_frame(f"{{wxyz: {yaml_list(q)}}}", translation=t), expected, t)
    check(one_frame(f"{{xyzw: {yaml_list([x, y, z, w])}}}", translation=t), expected, t)
    check(one_frame(f"{{w: {w!r}, x: {x!r}, y: {y!r}, z: {z!r}}}", translation=t), expected, t)


@settings(max_examples=examples(40), deadline=None)
@given(axis=axis3, angle=angle_deg)
def test_axis_angle_degrees_and_radians(axis, angle):
    a = np.asarray(axis) / np.linalg.norm(axis)
    expected = Rotation.from_rotvec(a * math.radians(angle))
    check(one_frame(f"{{axis: {yaml_list(axis)}, angle: {angle!r}}}"), expected)
    check(one_frame(f"{{axis: {yaml_list(axis)}, angle: {math.radians(angle)!r}}}", unit="rad"), expected)


@settings(max_examples=examples(40), deadline=None)
@given(rpy=st.tuples(angle_deg, angle_deg, angle_deg))
def test_rpy_is_fixed_axes_xyz(rpy):
    r, p, y = np.radians(rpy)
    # URDF: R = Rz(yaw) Ry(pitch) Rx(roll), written out as matrices here
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    expected = Rotation.from_matrix(rz @ ry @ rx)
    check(one_frame(f"{{rpy: {yaml_list(rpy)}}}"), expected)
    check(one_frame(f"{{rpy: {yaml_list(np.radians(rpy))}}}", unit="rad"), expected)
    check(one_frame(f"{{rpy: {yaml_list(rpy)}}}"), Rotation.from_euler("xyz", rpy, degrees=True))


@settings(max_examples=examples(40), deadline=None)
@given(angles=st.tuples(angle_deg, angle_deg, angle_deg), seq=st.sampled_from(SEQUENCES))
def test_euler_uses_scipy_letters(angles, seq):
    expected = Rotation.from_euler(seq, angles, degrees=True)
    check(one_frame(f"{{euler: {yaml_list(angles)}, sequence: {seq}}}"), expected)


@settings(max_examples=examples(30), deadline=None)
@given(q=unit_ish, t=vec3)
def test_rotation_matrix_4x4_and_dual_quaternion(q, t):
    w, x, y, z = q
    rot = Rotation.from_quat([x, y, z, w])
    m = rot.as_matrix()
    rows = "[" + ", ".join(yaml_list(r) for r in m) + "]"
    check(one_frame(f"{{matrix: {rows}}}", translation=t), rot, t)
    m4 = np.eye(4)
    m4[:3, :3], m4[:3, 3] = m, t
    rows4 = "[" + ", ".join(yaml_list(r) for r in m4) + "]"
    tree = loads_scene(f"frametree: 1\nframes:\n  root: {{}}\n  f: {{parent: root, matrix: {rows4}}}\n")
    check(tree, rot, t)
    # dual part d = 1/2 t r, with the Hamilton product written out here
    r = np.array([w, x, y, z]) / np.linalg.norm(q)
    tq = np.array([0.0, *t])
    d = 0.5 * np.array([
        tq[0] * r[0] - tq[1] * r[1] - tq[2] * r[2] - tq[3] * r[3],
        tq[0] * r[1] + tq[1] * r[0] + tq[2] * r[3] - tq[3] * r[2],
        tq[0] * r[2] - tq[1] * r[3] + tq[2] * r[0] + tq[3] * r[1],
        tq[0] * r[3] + tq[1] * r[2] - tq[2] * r[1] + tq[3] * r[0],
    ])
    tree = loads_scene("frametree: 1\nframes:\n  root: {}\n"
                       f"  f: {{parent: root, dual_quaternion: {{real: {yaml_list(r)}, dual: {yaml_list(d)}}}}}\n")
    check(tree, rot, t)


def test_quaternion_sign_as_written_is_kept_and_normalised():
    tree = one_frame("{wxyz: [-2, 0, 0, 0]}")
    np.testing.assert_array_equal(tree.transform("f").rotation, [-1.0, 0.0, 0.0, 0.0])
    tree = one_frame("{wxyz: [0.9659, 0, 0.2588, 0]}")  # the seed page's rounded value
    assert np.linalg.norm(tree.transform("f").rotation) == pytest.approx(1.0, abs=1e-15)


def test_defaults_and_units():
    tree = loads_scene("frametree: 1\nframes:\n  a: {}\n  b: {parent: a}\n  c:\n"
                       "  d: {parent: c, translation: [1, 2, 3]}\n")
    assert tree.length_unit == "m"
    assert tree.parent("c") is None and tree.parent("b") == "a"
    np.testing.assert_array_equal(tree.transform("b").dual_quaternion, [1, 0, 0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(tree.transform("d").translation, [1, 2, 3])
    tree = loads_scene("frametree: 1\nunits: {length: furlong}\nframes: {}\n")
    assert tree.length_unit == "furlong" and len(tree) == 0


def test_yaml_1_2_scalars():
    # on / no / yes are names under YAML 1.2; 1e3 is a float
    tree = loads_scene("frametree: 1\nframes:\n  on: {}\n  no: {parent: on, translation: [1e3, 0, 0]}\n"
                       "  yes: {parent: no, metadata: {flag: off, n: 0x10}}\n")
    assert list(tree) == ["on", "no", "yes"]
    np.testing.assert_allclose(tree.transform("no").translation, [1000.0, 0, 0])
    assert tree.metadata("yes") == {"flag": "off", "n": 16}


def test_metadata_is_kept_as_written():
    tree = loads_scene("frametree: 1\nframes:\n  a:\n"
                       "    metadata: {mesh: a.obj, list: [1, 2.5, x], nested: {k: null}}\n")
    assert tree.metadata("a") == {"mesh": "a.obj", "list": [1, 2.5, "x"], "nested": {"k": None}}


def test_anchors_and_merge_keys_are_fine_in_moderation():
    text = """frametree: 1
shared: &turn {axis: [0, 0, 1], angle: 90}
frames:
  a: {}
  b: {parent: a, rotation: *turn, metadata: &m {kind: crate}}
  c: {parent: a, rotation: *turn, metadata: {<<: *m, size: 2}}
"""
    # 'shared' is not a scene key, so this file is refused, but by name
    with pytest.raises(frametree.SceneError, match="unknown key 'shared'"):
        loads_scene(text)
    text = text.replace("shared: &turn {axis: [0, 0, 1], angle: 90}\n", "")
    text = text.replace("b: {parent: a, rotation: *turn,",
                        "b: {parent: a, rotation: &turn {axis: [0, 0, 1], angle: 90},")
    tree = loads_scene(text)
    check_b = tree.transform("c").as_rotation_matrix()
    np.testing.assert_allclose(check_b, Rotation.from_euler("z", 90, degrees=True).as_matrix(), atol=1e-12)
    assert tree.metadata("c") == {"kind": "crate", "size": 2}
    meta = tree.metadata("b")
    meta["kind"] = "changed"
    assert tree.metadata("c")["kind"] == "crate"


def test_parse_frame_uses_the_same_rules():
    parent, tf, meta = parse_frame({"parent": "a", "rotation": {"rpy": [0, 0, 90]}, "metadata": {"k": 1}})
    assert parent == "a" and meta == {"k": 1}
    np.testing.assert_allclose(tf.as_rotation_matrix(), Rotation.from_euler("z", 90, degrees=True).as_matrix(),
                               atol=1e-12)
    _, tf, _ = parse_frame({"parent": "a", "rotation": {"axis": [0, 1, 0], "angle": math.pi / 6}}, angle_unit="rad")
    np.testing.assert_allclose(tf.apply([0, 0, 100]), [50, 0, 86.60254037844386], atol=1e-9)
    assert parse_frame(None)[0] is None
    with pytest.raises(frametree.SceneError) as err:
        parse_frame({"parent": "a", "rotation": {"wxyz": [1, 0, "x"]}, "translaton": [1, 2, 3]})
    locations = {p.location for p in err.value.problems}
    assert ("rotation", "wxyz", 2) in locations and ("translaton",) in locations
    assert "did you mean 'translation'" in str(err.value)
    with pytest.raises(frametree.SceneError) as err:
        parse_frame({"parent": "a", "rotation": {"wxyz": [0, 0, 0, 0]}})
    assert err.value.problems[0].location == ("rotation", "wxyz")
    assert "non-zero" in str(err.value)
    with pytest.raises(frametree.SceneError):
        parse_frame({}, angle_unit="grad")


def test_json_schema_describes_the_format():
    schema = scene_json_schema()
    assert schema["$schema"].startswith("https://json-schema.org/")
    assert set(schema["required"]) == {"frametree", "frames"}
    assert schema["additionalProperties"] is False
    rotation = schema["$defs"]["RotationModel"]
    forms = {tuple(f["required"]) for f in rotation["oneOf"]}
    assert ("wxyz",) in forms and ("axis", "angle") in forms and ("euler", "sequence") in forms
    frame = schema["$defs"]["FrameModel"]
    assert frame["additionalProperties"] is False
    assert set(frame["properties"]) == {"parent", "translation", "rotation", "dual_quaternion", "matrix", "metadata",
                                        "interpolation", "keyframes", "joint", "include", "geometry", "inertial", "covariance"}
    assert "XYZ" in str(rotation["properties"]["sequence"])


def test_the_loader_reads_yaml_exactly_as_ruamel_does():
    from ruamel.yaml import YAML

    from frametree._scene._yaml import new_yaml

    text = """
ints: [0, -7, 0o17, 0x1F, 1_000]
floats: [1e3, -2.5E-3, .inf, -.Inf, 3.]
bools: [true, false, True, FALSE, on, off, yes, no, y, n]
nulls: [~, null, Null, ""]
strings: ['1.5', "x\\ty", plain text, 2001-12-14]
nested: {a: [1, {b: c}], d: &x [1, 2], e: *x}
"""
    assert new_yaml().load(text) == YAML(typ="safe", pure=False).load(text)


def test_example_scenes_validate_against_the_json_schema():
    jsonschema = pytest.importorskip("jsonschema")
    from pathlib import Path

    from ruamel.yaml import YAML

    schema = scene_json_schema()
    for path in sorted((Path(__file__).resolve().parent.parent / "scenes").glob("*.yaml")):
        jsonschema.validate(YAML(typ="safe").load(path.read_text()), schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"frametree": 1, "frames": {"a": {"translaton": [1, 2, 3]}}}, schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"frametree": 1, "frames": {"a": {"rotation": {"wxyz": [1, 0, 0, 0], "rpy": [0, 0, 0]}}}},
                            schema)


def test_parse_frame_takes_yaml_text_too():
    parent, tf, meta = parse_frame("parent: a\nrotation: {axis: [0, 1, 0], angle: 30}\nmetadata: {k: on}")
    assert parent == "a" and meta == {"k": "on"}
    np.testing.assert_allclose(tf.apply([0, 0, 100]), [50, 0, 86.60254037844386], atol=1e-9)
    for text, what in [("parent: [", "YAML syntax"), ("parent: a\nparent: b", "duplicate key 'parent'"),
                       ("translaton: [1, 2, 3]", "did you mean 'translation'")]:
        with pytest.raises(frametree.SceneError, match=what):
            parse_frame(text)


def test_metadata_nested_too_deep_is_refused_with_its_location():
    deep: list = []
    for _ in range(150):
        deep = [deep]
    with pytest.raises(frametree.SceneError) as info:
        parse_frame({"parent": "a", "metadata": {"a": deep}})
    assert info.value.problems[0].location[0] == "metadata"
    assert "at most 100 levels" in str(info.value)


# --------------------------------------------------------------------------- issue 9, items 5 and 13: metadata
def _nested(levels: int) -> dict:
    """Metadata ``levels`` mappings deep, the metadata mapping included."""
    value: dict = {"leaf": 1}
    for _ in range(levels - 1):
        value = {"k": value}
    return value


def test_metadata_at_the_limit_saves_and_loads_and_one_level_more_is_refused_everywhere(tmp_path):
    from frametree._metadata import MAX_METADATA_DEPTH

    tree = frametree.FrameTree()
    tree.add_frame("a", metadata=_nested(MAX_METADATA_DEPTH))
    path = tmp_path / "deep.yaml"
    frametree.save_scene(tree, path)
    assert frametree.load_scene(path).metadata("a") == _nested(MAX_METADATA_DEPTH)
    too_deep = _nested(MAX_METADATA_DEPTH + 1)
    message = f"nested too deeply: expected at most {MAX_METADATA_DEPTH} levels of mappings and lists"
    with pytest.raises(frametree.FrameTreeError, match=message):
        tree.add_frame("b", metadata=too_deep)
    with pytest.raises(frametree.FrameTreeError, match=message):
        tree.set_metadata("a", too_deep)
    with pytest.raises(frametree.FrameTreeError, match=message):
        frametree.FrameTree.from_frames(["b"], [None], metadata=[too_deep])
    with pytest.raises(frametree.SceneError, match=message):
        parse_frame({"metadata": too_deep})
    text = path.read_text().replace("leaf: 1", "k: {leaf: 1}")
    with pytest.raises(frametree.SceneError, match=message) as info:
        loads_scene(text, source="deep.yaml")
    assert info.value.problems[0].line is not None
    assert tree.metadata("a") == _nested(MAX_METADATA_DEPTH)  # a refused change changes nothing


@pytest.mark.parametrize("levels", [500, 5000])
def test_very_deep_metadata_is_a_clear_error_not_a_recursion_error(levels):
    deep: list = []
    for _ in range(levels):
        deep = [deep]
    tree = frametree.FrameTree()
    with pytest.raises(frametree.FrameTreeError, match="frame 'a': metadata.x.*nested too deeply"):
        tree.add_frame("a", metadata={"x": deep})
    with pytest.raises(frametree.SceneError, match="nested too deeply"):
        parse_frame({"metadata": {"x": deep}})


def test_self_referencing_metadata_is_refused_where_it_is_set():
    loop: dict = {"name": "loop"}
    loop["self"] = loop
    listed: list = [1]
    listed.append(listed)
    tree = frametree.FrameTree()
    for bad in (loop, {"l": listed}):
        with pytest.raises(frametree.FrameTreeError, match="refers to itself"):
            tree.add_frame("a", metadata=bad)
        with pytest.raises(frametree.SceneError, match="refers to itself"):
            parse_frame({"metadata": bad})
    shared = [1, 2]
    tree.add_frame("a", metadata={"x": shared, "y": shared})  # shared, not cyclic: fine
    shared.append(shared)  # the tree keeps its own copy
    assert tree.metadata("a") == {"x": [1, 2], "y": [1, 2]}


@pytest.mark.parametrize("value, message", [
    ("\ud800", "lone surrogate U+D800"), (float("inf"), "expected a finite number, got inf"),
    (1e400, "expected a finite number, got inf"), (float("nan"), "expected a finite number, got nan"),
    ({1.5: float("-inf")}, "expected a finite number"), ((1, 2), "got tuple"), (object(), "got object"),
])
def test_metadata_values_no_file_can_hold_are_refused_before_anything_is_saved(tmp_path, value, message):
    path = tmp_path / "s.yaml"
    path.write_text("frametree: 1\nframes:\n  a: {}\n")
    before = path.read_text()
    with pytest.raises(frametree.SceneError, match=re.escape(message)) as info:  # a service PUT body, parsed
        parse_frame({"parent": "a", "metadata": {"x": [value]}})
    assert info.value.problems[0].location[:3] == ("metadata", "x", 0)
    sf = frametree.SceneFile.open(path)
    with pytest.raises(frametree.FrameTreeError, match=re.escape(message)):
        sf.tree.add_frame("b", "a", metadata={"x": [value]})
    sf.save()
    assert path.read_text() == before


def test_non_finite_metadata_in_a_file_is_located():
    with pytest.raises(frametree.SceneError) as info:
        loads_scene("frametree: 1\nframes:\n  a: {}\n  b:\n    parent: a\n    metadata:\n      ok: 1\n"
                    "      x: [1, 1e400]\n", source="f.yaml")
    (problem,) = info.value.problems
    assert (problem.line, problem.column, problem.frame) == (8, 14, "b")
    assert problem.message == "metadata.x[1]: expected a finite number, got inf"


# --------------------------------------------------------------------------- issue 9, item 7: the file side
@pytest.mark.parametrize("q", [[1e-300, 0, 0, 0], [0, 1e-13, 0, 0], [1e-12, 0, 0, 0], [1e-11, 0, 0, 0],
                               [1e300, 1e300, 0, 0], [1e308, -1e308, 1e308, 1e308], [0, 0, 0, 0]])
@pytest.mark.parametrize("form", ["wxyz", "xyzw", "components"])
def test_a_quaternion_in_a_file_follows_the_rule_of_from_quaternion(q, form):
    try:
        expected = frametree.Transform.from_quaternion(q)
    except frametree.TransformError as exc:
        expected = exc
    w, x, y, z = (repr(float(v)) for v in q)
    body = {"wxyz": f"{{wxyz: [{w}, {x}, {y}, {z}]}}", "xyzw": f"{{xyzw: [{x}, {y}, {z}, {w}]}}",
            "components": f"{{w: {w}, x: {x}, y: {y}, z: {z}}}"}[form]
    text = f"frametree: 1\nframes:\n  a: {{}}\n  b: {{parent: a, rotation: {body}}}\n"
    if isinstance(expected, Exception):
        with pytest.raises(frametree.SceneError, match="expected a non-zero quaternion"):
            loads_scene(text)
    else:
        assert loads_scene(text).transform("b").approx_equal(expected, atol=0)


def test_a_tiny_quaternion_beside_a_huge_one_in_a_file_is_refused_as_it_is_alone():
    text = ("frametree: 1\nframes:\n  a: {}\n  b: {parent: a, rotation: {wxyz: [1e-300, 0, 0, 0]}}\n"
            "  c: {parent: a, rotation: {wxyz: [1e300, 1e300, 0, 0]}}\n")
    with pytest.raises(frametree.TransformError):
        frametree.Transform.from_quaternion([1e-300, 0, 0, 0])
    with pytest.raises(frametree.SceneError, match="frame 'b': rotation.wxyz: expected a non-zero quaternion"):
        loads_scene(text)
