"""Joints in the tree: the edge ``tf_origin * motion(axis, position)`` against 4x4 matrix products
written here, limits, clamping, atomic batches, mimics and the cache."""

from __future__ import annotations

import math

import numpy as np
import pytest

import frametree as ft
from frametree import FrameTree, Joint, Mimic, Transform


def rot(axis, angle):
    """Rodrigues' formula: the 4x4 turn of ``angle`` about unit ``axis``."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    m = np.eye(4)
    m[:3, :3] = np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx
    return m


def trans(t):
    m = np.eye(4)
    m[:3, 3] = t
    return m


def arm() -> FrameTree:
    tree = FrameTree()
    tree.add_frame("base")
    tree.add_frame("shoulder", "base", Transform.from_translation([0, 0, 0.3]),
                   joint=Joint("revolute", axis=[0, 0, 1], limits=(-2.9, 2.9), name="j1"))
    tree.add_frame("upper", "shoulder", Transform.from_rpy([0.1, 0.2, 0.3], translation=[0.1, 0, 0.2]),
                   joint=Joint("continuous", axis=[0, 1, 1]))
    tree.add_frame("slide", "upper", Transform.from_translation([0.5, 0, 0]),
                   joint=Joint("prismatic", axis=[1, 2, 0], limits=(0.0, 0.4), name="j3"))
    tree.add_frame("tool", "slide", Transform.from_translation([0, 0, 0.1]))
    return tree


def origin_upper():
    return Transform.from_rpy([0.1, 0.2, 0.3], translation=[0.1, 0, 0.2]).as_matrix()


@pytest.mark.parametrize("q1, q2, q3", [(0.0, 0.0, 0.0), (0.7, -2.0, 0.25), (-2.9, 5.0, 0.4)])
def test_chain_against_matrix_products(q1, q2, q3):
    tree = arm()
    tree.set_joint_positions({"j1": q1, "upper": q2, "j3": q3})
    u = np.array([1, 2, 0]) / math.sqrt(5)
    expected = (trans([0, 0, 0.3]) @ rot([0, 0, 1], q1) @ origin_upper() @ rot([0, 1, 1], q2)
                @ trans([0.5, 0, 0]) @ trans(q3 * u) @ trans([0, 0, 0.1]))
    np.testing.assert_allclose(tree.pose("tool", relative_to="base").as_matrix(), expected, atol=1e-12)
    np.testing.assert_allclose(tree.joint_origin("upper").as_matrix(), origin_upper(), atol=1e-12)
    assert tree.joint_positions() == {"j1": q1, "upper": q2, "j3": q3}


def test_cached_poses_follow_every_change():
    tree = arm()
    before = tree.pose("tool", relative_to="base")  # fills the caches
    version = tree.version
    tree.set_joint_positions({"j1": 1.0, "j3": 0.1})
    assert tree.version == version + 1  # one step for the batch
    changed, _ = tree.changed_since(version)
    assert changed == {"shoulder", "slide"}
    expected = (trans([0, 0, 0.3]) @ rot([0, 0, 1], 1.0) @ origin_upper() @ trans([0.5, 0, 0])
                @ trans(0.1 * np.array([1, 2, 0]) / math.sqrt(5)) @ trans([0, 0, 0.1]))
    np.testing.assert_allclose(tree.pose("tool", relative_to="base").as_matrix(), expected, atol=1e-12)
    np.testing.assert_allclose(tree.poses(relative_to="base")[-1].as_matrix(), expected, atol=1e-12)
    assert not tree.pose("tool", relative_to="base").approx_equal(before)
    # a new origin keeps the position
    tree.set_transform("shoulder", Transform.from_translation([0, 0, 1.0]))
    expected = trans([0, 0, 1.0]) @ np.linalg.inv(trans([0, 0, 0.3])) @ expected
    np.testing.assert_allclose(tree.pose("tool", relative_to="base").as_matrix(), expected, atol=1e-12)
    assert tree.joint("shoulder").position == 1.0


def test_out_of_limits_is_refused_whole_batch_unless_clamped():
    tree = arm()
    version, before = tree.version, tree.joint_positions()
    with pytest.raises(ft.FrameTreeError, match=r"joint 'j3': position: .*\[0\.0, 0\.4\].*got 0\.5"):
        tree.set_joint_positions({"j1": 1.0, "j3": 0.5})
    assert tree.version == version and tree.joint_positions() == before  # all or nothing
    with pytest.raises(ft.UnknownFrameError, match="unknown joint 'j4'"):
        tree.set_joint_positions({"j1": 1.0, "j4": 0.5})
    with pytest.raises(ft.FrameTreeError, match="finite"):
        tree.set_joint_positions({"j1": float("nan")})
    assert tree.joint_positions() == before
    tree.set_joint_positions({"j1": 9.0, "j3": -1.0}, clamp=True)
    assert tree.joint_positions()["j1"] == 2.9 and tree.joint_positions()["j3"] == 0.0


def test_joint_checks():
    with pytest.raises(ft.FrameTreeError, match="axis: expected a non-zero vector"):
        Joint("revolute", axis=[0, 0, 0])
    with pytest.raises(ft.FrameTreeError, match="continuous joint has none"):
        Joint("continuous", limits=(-1, 1))
    with pytest.raises(ft.FrameTreeError, match="type: expected one of"):
        Joint("ball")
    with pytest.raises(ft.FrameTreeError, match="position: expected a position within"):
        Joint("revolute", limits=(0.1, 1.0))
    tree = arm()
    with pytest.raises(ft.FrameTreeError, match="root"):
        tree.add_frame("r", joint=Joint("revolute"))
    with pytest.raises(ft.FrameTreeError, match="taken"):
        tree.add_frame("x", "tool", joint=Joint("revolute", name="j1"))
    assert "x" not in tree
    with pytest.raises(ft.FrameTreeError, match="a joint interpolates its position"):
        tree.make_dynamic("shoulder", interpolation="sclerp")  # a moving joint: see test_joint_motion.py


def test_mimic_follows_and_is_not_set_alone():
    tree = FrameTree()
    tree.add_frame("hand")
    tree.add_frame("left", "hand", joint=Joint("prismatic", axis=[0, 1, 0], limits=(0, 0.04)))
    tree.add_frame("right", "hand", joint=Joint("prismatic", axis=[0, -1, 0], mimic=Mimic("left", 2.0, 0.01)))
    tree.set_joint_positions({"left": 0.03})
    assert tree.joint_positions()["right"] == pytest.approx(0.07)
    np.testing.assert_allclose(tree.pose("right", relative_to="hand").translation, [0, -0.07, 0], atol=1e-15)
    with pytest.raises(ft.FrameTreeError, match="mimics 'left'"):
        tree.set_joint_positions({"right": 0.0})
    with pytest.raises(ft.FrameTreeError, match="unknown joint 'nope'"):
        tree.add_frame("z", "hand", joint=Joint("revolute", mimic=Mimic("nope")))


def test_reparent_remove_copy_and_set_joint():
    tree = arm()
    tree.set_joint_positions({"j1": 0.5, "upper": 1.0})
    other = tree.copy()
    tool = tree.pose("tool", relative_to="base")
    tree.reparent("upper", "base")  # keeps the pose; the origin absorbs the difference
    assert tree.pose("tool", relative_to="base").approx_equal(tool, atol=1e-12)
    assert tree.joint("upper").position == 1.0
    tree.remove_frame("upper", children="delete")
    assert tree.joints() == {"j1": "shoulder"}
    assert other.joints() == {"j1": "shoulder", "upper": "upper", "j3": "slide"}
    tree.set_joint("shoulder", None)  # the edge stays where the joint put it
    assert tree.joint("shoulder") is None and tree.joint_positions() == {}
    np.testing.assert_allclose(tree.transform("shoulder").as_matrix(),
                               trans([0, 0, 0.3]) @ rot([0, 0, 1], 0.5), atol=1e-12)


# ---------------------------------------------------------------- scene files
SCENE = """frametree: 1
units: {angle: deg}
frames:
  base: {}
  # the shoulder turns
  shoulder:
    parent: base
    translation: [0, 0, 0.3]
    joint: {type: revolute, axis: [0, 0, 1], position: 90, limits: [-170, 170], name: j1}
  slide: {parent: shoulder, joint: {type: prismatic, axis: [1, 0, 0], position: 0.2, limits: [0, 0.5]}}
  tool: {parent: slide, translation: [1, 0, 0]}   # keep me
"""


def test_scene_joint_in_file_units():
    tree = ft.loads_scene(SCENE)
    assert tree.joint_positions() == {"j1": math.pi / 2, "slide": 0.2}
    assert tree.joint("shoulder").limits == (math.radians(-170), math.radians(170))
    expected = trans([0, 0, 0.3]) @ rot([0, 0, 1], math.pi / 2) @ trans([0.2, 0, 0]) @ trans([1, 0, 0])
    np.testing.assert_allclose(tree.pose("tool", relative_to="base").as_matrix(), expected, atol=1e-12)


def test_scene_save_keeps_text_and_rewrites_the_moved_joint(tmp_path):
    path = tmp_path / "arm.yaml"
    path.write_text(SCENE)
    scene = ft.SceneFile.open(path)
    scene.save()
    assert path.read_text() == SCENE  # nothing changed, nothing written differently
    scene.tree.set_joint_positions({"slide": 0.4})
    scene.save()
    text = path.read_text()
    assert "# the shoulder turns\n  shoulder:\n    parent: base\n    translation: [0, 0, 0.3]\n" in text
    assert "tool: {parent: slide, translation: [1, 0, 0]}   # keep me" in text
    assert ("  slide:\n    parent: shoulder\n    translation: [0.0, 0.0, 0.0]\n    rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}\n"
            "    joint: {type: prismatic, axis: [1.0, 0.0, 0.0], position: 0.4, limits: [0.0, 0.5], name: slide}\n"
            ) in text
    again = ft.load_scene(path)
    assert again.joint_positions() == {"j1": math.pi / 2, "slide": 0.4}
    assert again.pose("tool", relative_to="base").approx_equal(scene.tree.pose("tool", relative_to="base"),
                                                               atol=1e-12)


@pytest.mark.parametrize("unit", ["deg", "rad"])
def test_scene_dump_and_load_round_trip(unit):
    tree = arm()
    tree.set_joint_positions({"j1": 0.7, "upper": -2.0, "j3": 0.25})
    again = ft.loads_scene(ft.dumps_scene(tree, angle_unit=unit))
    assert again.joints() == tree.joints()
    for name, value in tree.joint_positions().items():
        assert again.joint_positions()[name] == pytest.approx(value, abs=1e-14)
    assert again.poses(relative_to="base").approx_equal(tree.poses(relative_to="base"), atol=1e-12).all()


BAD = {
    "zero axis": ("b: {parent: a, joint: {type: revolute, axis: [0, 0, 0]}}",
                  ":5:42: frame 'b': joint.axis: expected a non-zero vector, got [0, 0, 0]"),
    "outside limits": ("b: {parent: a, joint: {type: revolute, axis: [0, 0, 1], position: 100, limits: [-90, 90]}}",
                       ":5:59: frame 'b': joint.position: expected a position within the limits [-90, 90], got 100"),
    "limits on continuous": ("b: {parent: a, joint: {type: continuous, axis: [0, 0, 1], limits: [1, 2]}}",
                             "frame 'b': joint.limits: a continuous joint has no limits"),
    "no axis": ("b: {parent: a, joint: {type: prismatic}}",
                "frame 'b': joint: missing key 'axis' (a prismatic joint needs its axis)"),
    "bad type": ("b: {parent: a, joint: {type: ball, axis: [0, 0, 1]}}", "frame 'b': joint.type:"),
    "with keyframes": ("b: {parent: a, keyframes: [], joint: {type: fixed}}",
                       "frame 'b': keyframes: a fixed joint does not move (expected keyframes only beside a "
                       "moving joint)"),
    # a moving joint's keyframes (see test_joint_motion.py)
    "keyframes: a pose in a joint's keyframe": (
        "b: {parent: a, keyframes: [{t: 0, rotation: {wxyz: [1, 0, 0, 0]}}], joint: {type: continuous, "
        "axis: [0, 0, 1]}}", "frame 'b': keyframes[0].rotation: a joint frame's keyframes hold the joint's position"),
    "keyframes: a position on a frame without a joint": (
        "b: {parent: a, keyframes: [{t: 0, position: 3}]}",
        "frame 'b': keyframes[0].position: a position needs a joint"),
    "keyframes: unsorted t": (
        "b: {parent: a, keyframes: [{t: 1, position: 0}, {t: 0, position: 1}], joint: {type: continuous, "
        "axis: [0, 0, 1]}}", "frame 'b': keyframes[1].t: 0 comes before the keyframe before it"),
    "keyframes: no position": (
        "b: {parent: a, keyframes: [{t: 1}], joint: {type: continuous, axis: [0, 0, 1]}}",
        "frame 'b': keyframes[0]: missing key 'position'"),
    "keyframes: outside the limits": (
        "b: {parent: a, keyframes: [{t: 1, position: 100}], joint: {type: revolute, axis: [0, 0, 1], "
        "limits: [-90, 90]}}", "frame 'b': keyframes[0].position: expected a position within the limits [-90, 90]"),
    "keyframes: a position beside them": (
        "b: {parent: a, keyframes: [{t: 1, position: 1}], joint: {type: continuous, axis: [0, 0, 1], "
        "position: 3}}", "frame 'b': joint.position: a moving joint takes its position from its keyframes"),
    "keyframes: sclerp": (
        "b: {parent: a, interpolation: sclerp, keyframes: [], joint: {type: continuous, axis: [0, 0, 1]}}",
        "frame 'b': interpolation: a joint interpolates its position"),
    "keyframes: a mimic": (
        "b: {parent: a, keyframes: [], joint: {type: continuous, axis: [0, 0, 1], mimic: {joint: c}}}",
        "frame 'b': keyframes: the joint mimics another"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_scene_joint_errors_are_located(case):
    body, message = BAD[case]
    text = f"frametree: 1\nunits: {{angle: deg}}\nframes:\n  a: {{}}\n  {body}\n"
    with pytest.raises(ft.SceneError) as info:
        ft.loads_scene(text, source="arm.yaml")
    assert message in str(info.value)
    assert str(info.value).startswith("arm.yaml:5:")


def test_json_schema_takes_joints():
    jsonschema = pytest.importorskip("jsonschema")
    schema = ft.scene_json_schema()
    good = {"frametree": 1, "frames": {"a": {}, "b": {"parent": "a", "joint": {
        "type": "revolute", "axis": [0, 0, 1], "position": 0.0, "limits": [-2.9, 2.9]}}}}
    jsonschema.validate(good, schema)
    for joint in ({"type": "revolute"}, {"type": "continuous", "axis": [0, 0, 1], "limits": [0, 1]},
                  {"type": "revolute", "axis": [0, 0, 1], "speed": 3}):
        bad = {"frametree": 1, "frames": {"a": {}, "b": {"parent": "a", "joint": joint}}}
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(bad, schema)


# ---------------------------------------------------------------- laws
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from quick import examples  # noqa: E402

finite = st.floats(-10, 10, allow_nan=False)
axes = st.tuples(finite, finite, finite).filter(lambda a: np.linalg.norm(a) > 1e-3)


@settings(max_examples=examples(60), deadline=None)
@given(kind=st.sampled_from(["revolute", "continuous", "prismatic"]), axis=axes, position=finite,
       rpy=st.tuples(finite, finite, finite), xyz=st.tuples(finite, finite, finite))
def test_edge_is_origin_times_motion(kind, axis, position, rpy, xyz):
    """The edge against a 4x4 product: origin @ (Rodrigues turn | translation along the unit axis)."""
    tree = FrameTree()
    tree.add_frame("p")
    origin = Transform.from_rpy(rpy, translation=xyz)
    tree.add_frame("c", "p", origin, joint=Joint(kind, axis=axis))
    tree.set_joint_positions({"c": position})
    u = np.asarray(axis) / np.linalg.norm(axis)
    motion = trans(position * u) if kind == "prismatic" else rot(u, position)
    np.testing.assert_allclose(tree.pose("c", relative_to="p").as_matrix(), origin.as_matrix() @ motion,
                               atol=1e-9)


def test_scene_joint_names_clash_or_mimic_nothing():
    head = "frametree: 1\nframes:\n  a: {}\n  b: {parent: a, joint: {type: revolute, axis: [0, 0, 1]}}\n"
    with pytest.raises(ft.SceneError, match="arm.yaml: frame 'c': joint name 'b' is taken by frame 'b'"):
        ft.loads_scene(head + "  c: {parent: a, joint: {type: revolute, axis: [0, 0, 1], name: b}}\n",
                       source="arm.yaml")
    with pytest.raises(ft.SceneError, match="arm.yaml: joint 'c': mimic: unknown joint 'zz'"):
        ft.loads_scene(head + "  c: {parent: a, joint: {type: revolute, axis: [0, 0, 1], mimic: {joint: zz}}}\n",
                       source="arm.yaml")


def test_cli_set_pose_of_a_joint_frame_sets_its_origin(tmp_path, capsys):
    from frametree._cli import main

    path = tmp_path / "arm.yaml"
    path.write_text(SCENE)
    assert main(["set", str(path), "shoulder", "--translation", "0", "0", "0.5"]) == 0
    tree = ft.load_scene(path)
    assert tree.joint("shoulder").position == math.pi / 2  # the joint stays where it was
    np.testing.assert_allclose(tree.joint_origin("shoulder").translation, [0, 0, 0.5])
    assert main(["set", str(path), "shoulder", "--joint-position", "45"]) == 0  # the file's degrees
    assert ft.load_scene(path).joint_positions()["j1"] == pytest.approx(math.pi / 4)
    assert main(["set", str(path), "shoulder", "--joint-position", "1", "--translation", "0", "0", "1"]) == 2
    capsys.readouterr()
    assert main(["tree", str(path)]) == 0
    assert "shoulder  [revolute 'j1' at 0.785398 rad, -2.96706 to 2.96706]" in capsys.readouterr().out
