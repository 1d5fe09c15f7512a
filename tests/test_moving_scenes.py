"""Moving frames in scene files: keyframes, their errors, the JSON Schema and saving."""

from __future__ import annotations

import math
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from ruamel.yaml import YAML

import frametree
from frametree import SceneError, SceneFile, Transform, load_scene, loads_scene, parse_frame, scene_json_schema
from oracles import homogeneous, rz

TURNTABLE = """\
frametree: 1
frames:
  scene: {}
  # the table turns a quarter and rises while it does
  turntable:
    parent: scene
    interpolation: sclerp          # linear (default) | sclerp | step
    keyframes:
      - {t: 0.0, rotation: {axis: [0, 0, 1], angle: 0}}
      - {t: 2.0, rotation: {axis: [0, 0, 1], angle: 90}, translation: [0, 0, 1]}
  cup:
    parent: turntable
    translation: [1, 0, 0]     # on the rim
"""


def test_keyframes_load_into_a_moving_frame():
    tree = loads_scene(TURNTABLE)
    assert tree.is_dynamic("turntable") and not tree.is_dynamic("cup")
    assert tree.interpolation("turntable") == "sclerp" and tree.time_range("turntable") == (0.0, 2.0)
    # a screw: a quarter turn about z while rising 1, so half-way is 45 degrees and 0.5 up
    want = homogeneous(rz(math.pi / 4), [0, 0, 0.5]) @ homogeneous(np.eye(3), [1, 0, 0])
    np.testing.assert_allclose(tree.pose("cup", relative_to="scene", at=1.0).as_matrix(), want, atol=1e-12)
    end = homogeneous(rz(math.pi / 2), [0, 0, 1]) @ homogeneous(np.eye(3), [1, 0, 0])
    np.testing.assert_allclose(tree.pose("cup", relative_to="scene").as_matrix(), end, atol=1e-12)


def test_every_pose_form_works_in_a_keyframe_and_linear_is_the_default():
    tree = loads_scene("""\
frametree: 1
units: {angle: rad}
frames:
  w: {}
  m:
    parent: w
    keyframes:
      - {t: 0, translation: [1, 0, 0]}
      - {t: 1, rotation: {rpy: [0, 0, 1.5707963267948966]}}
      - {t: 2, matrix: [[1, 0, 0, 0], [0, 1, 0, 2], [0, 0, 1, 0], [0, 0, 0, 1]]}
      - {t: 3, dual_quaternion: {real: [1, 0, 0, 0], dual: [0, 0, 0, 1.5]}}
      - {t: 4, rotation: {xyzw: [0, 0, 1, 0]}}
""")
    assert tree.interpolation("m") == "linear"
    stamps, samples = tree.samples("m")
    np.testing.assert_array_equal(stamps, [0, 1, 2, 3, 4])
    np.testing.assert_allclose(samples.translation, [[1, 0, 0], [0, 0, 0], [0, 2, 0], [0, 0, 3], [0, 0, 0]],
                               atol=1e-12)
    np.testing.assert_allclose(samples[1].as_rotation_matrix(), rz(math.pi / 2), atol=1e-12)


def located(text: str) -> list[tuple[int | None, str]]:
    with pytest.raises(SceneError) as err:
        loads_scene(text, source="s.yaml")
    return [(p.line, p.message) for p in err.value.problems]


MOVING = "frametree: 1\nframes:\n  w: {}\n  m:\n    parent: w\n    keyframes:\n"  # keyframes from line 7


def test_unsorted_and_repeated_times_are_located_at_their_t():
    problems = located(MOVING + """\
      - {t: 1, translation: [0, 0, 0]}
      - {t: 1, translation: [1, 0, 0]}
      - {t: 0.5, translation: [2, 0, 0]}
""")
    assert problems[0][0] == 8 and "repeats the time" in problems[0][1]
    assert problems[1][0] == 9 and "0.5 comes before" in problems[1][1] and "increasing t" in problems[1][1]


def test_two_pose_forms_in_a_keyframe_keyframes_beside_a_pose_and_interpolation_alone():
    problems = located("""\
frametree: 1
frames:
  w: {}
  m:
    parent: w
    rotation: {wxyz: [1, 0, 0, 0]}
    keyframes:
      - {t: 0, rotation: {wxyz: [1, 0, 0, 0]}, matrix: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}
      - {t: 1, tx: 3}
  n:
    parent: w
    interpolation: cubic
  o:
    parent: w
    interpolation: step
""")
    text = "\n".join(f"{line}: {message}" for line, message in problems)
    assert "7: keyframes: cannot go with 'rotation'" in text and "keyframes or a pose, not both" in text
    assert "8: keyframes[0]: two pose forms, 'rotation' and 'matrix'" in text
    assert "unknown key 'tx'" in text
    assert "12: interpolation: expected 'linear', 'sclerp' or 'step', got 'cubic'" in text
    assert "15: interpolation: goes with keyframes" in text


def test_a_bad_rotation_in_a_keyframe_is_located():
    problems = located(MOVING + """\
      - {t: 0, rotation: {wxyz: [1, 0, 0, 0]}}
      - {t: 1, rotation: {wxyz: [0, 0, 0, 0]}}
""")
    assert len(problems) == 1 and problems[0][0] == 8 and "non-zero" in problems[0][1]


def test_the_json_schema_takes_keyframes_and_refuses_them_beside_a_pose():
    schema = scene_json_schema()
    yaml = YAML(typ="safe")
    jsonschema.validate(yaml.load(TURNTABLE), schema)
    bad = yaml.load(TURNTABLE.replace("    interpolation: sclerp", "    translation: [0, 0, 1]"))
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema)
    alone = yaml.load("frametree: 1\nframes:\n  w: {}\n  m: {parent: w, interpolation: step}\n")
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(alone, schema)


def test_parse_frame_refuses_keyframes():
    with pytest.raises(SceneError) as err:
        parse_frame({"parent": "w", "keyframes": [{"t": 0}]})
    assert err.value.problems[0].location == ("keyframes",)


def test_saves_keep_moving_frames_as_written_until_they_change(tmp_path: Path):
    path = tmp_path / "turntable.yaml"
    path.write_text(TURNTABLE)
    sf = SceneFile.open(path)
    sf.save()
    assert path.read_text() == TURNTABLE  # no change: byte for byte
    sf.tree.set_transform("cup", Transform.from_translation([2, 0, 0]))
    sf.save()
    text = path.read_text()
    assert "interpolation: sclerp          # linear (default) | sclerp | step" in text  # untouched
    assert "translation: [2.0, 0.0, 0.0]" in text
    sf.tree.set_transform("turntable", Transform.from_axis_angle([0, 0, 1], math.pi), stamp=4.0)
    sf.save()
    text = path.read_text()
    assert "# the table turns a quarter" in text  # the comment above the frame stays
    assert "- {t: 4.0, translation: [0.0, 0.0, 0.0], rotation: {wxyz: [" in text
    again = load_scene(path)
    stamps, samples = again.samples("turntable")
    want_stamps, want = sf.tree.samples("turntable")
    np.testing.assert_array_equal(stamps, want_stamps)
    assert samples.approx_equal(want, atol=1e-12).all()
    assert again.interpolation("turntable") == "sclerp"


def test_a_tree_built_in_code_round_trips_with_its_moving_frames():
    tree = frametree.FrameTree()
    tree.add_frame("w")
    tree.add_frame("arm", "w", Transform.from_translation([0.1, 0.2, 0.3]), stamp=1.5, interpolation="step")
    tree.set_transform("arm", Transform.from_rotvec([0.1, 0.2, 0.3]), stamp=2.5)
    tree.add_frame("idle", "w", interpolation="linear")  # dynamic, no samples yet
    back = loads_scene(frametree.dumps_scene(tree))
    assert back.interpolation("arm") == "step" and back.is_dynamic("idle") and back.time_range("idle") is None
    for t in (1.5, 2.0, 2.5):
        assert back.pose("arm", relative_to="w", at=t).approx_equal(tree.pose("arm", relative_to="w", at=t),
                                                                     atol=1e-12)


def test_the_turntable_scene_by_hand():
    tree = load_scene(Path(__file__).resolve().parents[1] / "scenes" / "turntable.yaml")
    c = math.sqrt(2) / 2
    want = homogeneous(rz(math.pi / 4), [0.3 * c, 0.3 * c, 0.8])
    np.testing.assert_allclose(tree.pose("cup", relative_to="room", at=1.0).as_matrix(), want, atol=1e-12)
    chord = tree.pose("marker_linear", relative_to="stand", at=1.0).translation
    arc = tree.pose("marker_sclerp", relative_to="stand", at=1.0).translation
    np.testing.assert_allclose(chord, [0.15, 0.15, 0], atol=1e-12)
    np.testing.assert_allclose(arc, [0.3 * c, 0.3 * c, 0], atol=1e-12)
    np.testing.assert_allclose(arc, tree.pose("cup", relative_to="stand", at=1.0).translation, atol=1e-12)
