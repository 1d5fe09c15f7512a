"""``covariance:`` in scene files: read, kept on save, propagated, and refused where wrong.

Oracles: the text itself (a save keeps every untouched byte), the numbers as written (a
loaded covariance is the matrix of the file, a saved one loads back equal), pytransform3d's
``concat_globally_uncertain_transforms`` folded along a chain whose edges are built from the
file's numbers with pytransform3d's own ``transform_from_pq`` and ``matrix_from_axis_angle``,
and the careful reader (the fast one must hand such files over, and read them no other way).
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import frametree as ft
from frametree import FrameTree, Joint, Transform
from frametree._scene import _load
from frametree._scene._bulk import fast_frames

pt = pytest.importorskip("pytransform3d")
from pytransform3d.rotations import matrix_from_axis_angle  # noqa: E402
from pytransform3d.transformations import transform_from, transform_from_pq  # noqa: E402
from pytransform3d.uncertainty import concat_globally_uncertain_transforms  # noqa: E402

SCENE = """\
# a camera rig; the mount was calibrated
frametree: 1
units: {angle: deg, length: m}
frames:
  world: {}
  base:
    parent: world
    translation: [1, 0, 0]    # on the floor
    covariance: {sigma: [0.01, 0.01, 0.1, 0.001, 0.001, 0.002]}
  # the arm, by hand
  arm:
    parent: base
    translation: [0, 0, 0.5]
    joint: {type: revolute, axis: [0, 0, 1], position: 30}
    covariance: {diagonal: [1e-6, 1e-6, 4e-6, 1e-8, 1e-8, 1e-8]}
  camera:
    parent: arm
    rotation: {axis: [0, 0, 1], angle: 30}
    covariance:   # from the calibration
      - [1e-4, 0, 0, 0, 0, 0]
      - [0, 1e-4, 0, 0, 0, 0]
      - [0, 0, 1e-4, 0, 0, 1e-6]
      - [0, 0, 0, 1e-6, 0, 0]
      - [0, 0, 0, 0, 1e-6, 0]
      - [0, 0, 1e-6, 0, 0, 1e-6]
  lamp:
    parent: world
    translation: [0, 2, 2]
"""


def random_cov(rng: np.random.Generator, size: float = 0.05) -> np.ndarray:
    a = rng.normal(size=(6, 6)) * size
    return a @ a.T + np.eye(6) * size**2 * 0.1


def test_covariances_load_as_written() -> None:
    tree = ft.loads_scene(SCENE)
    np.testing.assert_array_equal(tree.covariance("base"), np.diag(np.square([0.01, 0.01, 0.1, 0.001, 0.001, 0.002])))
    np.testing.assert_array_equal(tree.covariance("arm"), np.diag([1e-6, 1e-6, 4e-6, 1e-8, 1e-8, 1e-8]))
    want = np.diag([1e-4, 1e-4, 1e-4, 1e-6, 1e-6, 1e-6])
    want[2, 5] = want[5, 2] = 1e-6
    np.testing.assert_array_equal(tree.covariance("camera"), want)
    assert tree.covariance("lamp") is None and tree.covariance("world") is None
    # the joint keeps its origin's covariance as it moves, and its position is the file's
    assert tree.joint("arm").position == pytest.approx(np.radians(30))


def test_the_fast_reader_hands_covariances_to_the_careful_path() -> None:
    assert fast_frames(SCENE) is None
    plain = SCENE.replace("    covariance: {sigma: [0.01, 0.01, 0.1, 0.001, 0.001, 0.002]}\n", "")
    assert fast_frames(plain.split("  # the arm")[0]) is not None  # without it, the fast reader reads it
    careful = _load.load_text(SCENE, "s.yaml", try_fast=False).tree
    tree = ft.loads_scene(SCENE)
    for name in tree:
        assert tree.pose(name, relative_to="world") == careful.pose(name, relative_to="world")
        a, b = tree.covariance(name), careful.covariance(name)
        assert (a is None and b is None) or np.array_equal(a, b)


def test_a_save_keeps_the_file_and_writes_covariances_that_load_back_equal(tmp_path) -> None:
    path = tmp_path / "rig.yaml"
    path.write_text(SCENE)
    sf = ft.SceneFile.open(path)
    sf.save()
    assert path.read_text() == SCENE  # nothing changed: byte for byte
    rng = np.random.default_rng(4)
    dense = random_cov(rng)
    sf.tree.set_transform("lamp", Transform.from_translation([0, 2, 2.5]), covariance=dense)
    sf.tree.add_frame("marker", "camera", Transform.from_rpy([0.1, 0.2, 0.3], translation=[0.1, 0, 0]),
                      covariance=np.diag([1e-3] * 3 + [1e-5] * 3))
    sf.save()
    text = path.read_text()
    head, _, rest = text.partition("  lamp:\n")
    assert head == SCENE.partition("  lamp:\n")[0]  # every untouched frame, comments included
    assert rest.startswith("    parent: world\n    translation: [0.0, 2.0, 2.5]\n")
    assert "    covariance: {diagonal: [0.001, 0.001, 0.001, 1e-05, 1e-05, 1e-05]}\n" in rest
    back = ft.load_scene(path)
    np.testing.assert_array_equal(back.covariance("lamp"), dense)  # every bit: repr of each entry
    for name in sf.tree:
        a, b = sf.tree.covariance(name), back.covariance(name)
        assert (a is None and b is None) or np.array_equal(a, b), name
    # a covariance taken away is taken out of the file, the rest kept
    sf.tree.set_transform("base", sf.tree.transform("base"))
    sf.save()
    assert "sigma" not in path.read_text() and ft.load_scene(path).covariance("base") is None
    assert path.read_text().startswith("# a camera rig; the mount was calibrated\n")


def test_a_tree_built_in_code_saves_and_loads_back_with_its_covariances(tmp_path) -> None:
    rng = np.random.default_rng(9)
    tree = FrameTree()
    tree.add_frame("map")
    tree.add_frame("robot", "map", Transform.from_rotvec(rng.normal(size=3), translation=rng.normal(size=3)),
                   covariance=random_cov(rng))
    tree.add_frame("arm", "robot", Transform.from_translation([0, 0, 1]), joint=Joint("revolute", axis=[0, 1, 0]),
                   covariance=random_cov(rng))
    tree.set_joint_positions({"arm": 0.4})
    tree.add_frame("spinner", "arm", Transform.identity(), stamp=0.0)
    tree.set_transform("spinner", Transform.from_axis_angle([0, 0, 1], 1.0), stamp=1.0)
    tree.make_static("spinner")
    tree.set_transform("spinner", tree.transform("spinner"), covariance=random_cov(rng))
    tree.make_dynamic("spinner", stamp=0.0)  # a moving edge keeps its edge's covariance at every time
    tree.set_transform("spinner", Transform.identity(), stamp=1.0)
    path = tmp_path / "built.yaml"
    ft.save_scene(tree, path)
    back = ft.load_scene(path)
    for name in tree:
        a, b = tree.covariance(name), back.covariance(name)
        assert (a is None and b is None) or np.array_equal(a, b), name
        np.testing.assert_allclose(back.pose(name, relative_to="map", at=0.5, covariance=True).covariance,
                                   tree.pose(name, relative_to="map", at=0.5, covariance=True).covariance,
                                   atol=1e-15)
    assert ft.dumps_scene(back) == ft.dumps_scene(tree) == path.read_text()


def test_an_include_brings_its_covariances(tmp_path) -> None:
    (tmp_path / "rig.yaml").write_text(SCENE)
    (tmp_path / "two.yaml").write_text("frametree: 1\nframes:\n  site: {}\n  left:\n    parent: site\n"
                                       "    include: {file: rig.yaml, prefix: l/}\n")
    tree = ft.load_scene(tmp_path / "two.yaml")
    np.testing.assert_array_equal(tree.covariance("l/camera"), ft.loads_scene(SCENE).covariance("camera"))


def test_a_chain_from_a_file_matches_pytransform3d() -> None:
    """Five uncertain edges written as translation, axis-angle and six rows of numbers; the
    pose's covariance at fourth order against pytransform3d folding the file's numbers."""
    rng = np.random.default_rng(21)
    lines = ["frametree: 1", "units: {angle: rad}", "frames:", "  f0: {}"]
    edges = []
    for k in range(1, 6):
        t, axis, angle, cov = rng.normal(size=3), rng.normal(size=3), float(rng.uniform(0.1, 3)), random_cov(rng)
        lines += [f"  f{k}:", f"    parent: f{k - 1}", f"    translation: {t.tolist()}",
                  f"    rotation: {{axis: {axis.tolist()}, angle: {angle!r}}}", "    covariance:",
                  *(f"      - {row.tolist()}" for row in cov)]
        rot = matrix_from_axis_angle(np.r_[axis / np.linalg.norm(axis), angle])
        edges.append((transform_from(rot, t), cov))
    tree = ft.loads_scene("\n".join(lines) + "\n")
    mean, cov = np.eye(4), np.zeros((6, 6))
    for edge, edge_cov in edges:
        mean, cov = concat_globally_uncertain_transforms(edge, edge_cov, mean, cov)
    got = tree.pose("f5", relative_to="f0", covariance="fourth")
    np.testing.assert_allclose(got.pose.as_matrix(), mean, atol=1e-12)
    np.testing.assert_allclose(got.covariance, cov, rtol=1e-9, atol=1e-15)
    # the same edge written {sigma: ...}: the diagonal of squares
    one = ft.loads_scene("frametree: 1\nframes:\n  a: {}\n  b:\n    parent: a\n    translation: [0, 0, 0]\n"
                         "    covariance: {sigma: [0.1, 0.2, 0.3, 1, 2, 3]}\n")
    edge = transform_from_pq(np.r_[0.0, 0, 0, 1, 0, 0, 0])
    _, want = concat_globally_uncertain_transforms(edge, np.diag([0.01, 0.04, 0.09, 1, 4, 9]), np.eye(4),
                                                   np.zeros((6, 6)))
    np.testing.assert_allclose(one.pose("b", relative_to="a", covariance="fourth").covariance, want, rtol=1e-12)


BAD = """\
frametree: 1
frames:
  world:
    covariance: {diagonal: [1, 1, 1, 1, 1, 1]}
  a:
    parent: world
    covariance: [[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0]]
  b:
    parent: world
    covariance: {sigma: [0.1, 0.1, x, 0.1, -0.1, 0.1]}
  c:
    parent: world
    covariance:
      - [1, 0.5, 0, 0, 0, 0]
      - [0, 1, 0, 0, 0, 0]
      - [0, 0, 1, 0, 0, 0]
      - [0, 0, 0, 1, 0, 0]
      - [0, 0, 0, 0, 1, 0]
      - [0, 0, 0, 0, 0, 1]
  d:
    parent: world
    covariance: {diagonal: [1, 1, 1, 1, 1, -1]}
  e:
    parent: world
    covariance: [[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0], [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1], [0, 0, 0, 0, 0, true]]
  f:
    parent: world
    covariance: {diag: [1, 1, 1, 1, 1, 1]}
  g:
    parent: world
    covariance: [[1, 2, 0, 0, 0, 0], [2, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0], [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1]]
  h:
    parent: world
    covariance: 0.1
"""

WANT = [
    (4, 5, "world", "covariance: a root (no parent) has no edge to be unsure of; give it a parent or drop its "
                    "covariance"),
    (7, 17, "a", "covariance: expected 6 rows of 6 numbers (a 6x6 matrix), {diagonal: [6 variances]} or "
                 "{sigma: [6 standard deviations]}, got [[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0]]"),
    (10, 36, "b", "covariance.sigma[2]: expected a finite number, got 'x'"),
    (10, 44, "b", "covariance.sigma[4]: expected a standard deviation (at least 0), got -0.1"),
    (13, 5, "c", "covariance: expected a symmetric matrix, got one that is not ([0][1] is 0.5, [1][0] is 0.0)"),
    (22, 44, "d", "covariance.diagonal[5]: expected a variance (at least 0), got -1"),
    (25, 98, "e", "covariance[4]: expected a row of 6 numbers, got [0, 0, 0, 0, 1]"),
    (25, 131, "e", "covariance[5][5]: expected a finite number, got true"),
    (28, 17, "f", "covariance: expected 6 rows of 6 numbers (a 6x6 matrix), {diagonal: [6 variances]} or "
                  "{sigma: [6 standard deviations]}, got keys 'diag'"),
    (31, 5, "g", "covariance: expected a positive semi-definite matrix, got one with eigenvalue -1.0"),
    (34, 17, "h", "covariance: expected 6 rows of 6 numbers (a 6x6 matrix), {diagonal: [6 variances]} or "
                  "{sigma: [6 standard deviations]}, got 0.1"),
]


def test_every_bad_covariance_is_located() -> None:
    with pytest.raises(ft.SceneError) as info:
        ft.loads_scene(BAD, source="bad.yaml")
    got = [(p.line, p.column, p.frame, p.message) for p in info.value.problems]
    assert got == WANT
    assert str(info.value.problems[0]).startswith("bad.yaml:4:5: frame 'world': covariance: a root")


def test_frametree_check_refuses_a_bad_covariance_with_its_place(tmp_path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(BAD)
    run = subprocess.run([sys.executable, "-m", "frametree", "check", str(bad)], capture_output=True, text=True)
    assert run.returncode != 0
    assert f"{bad}:31:5: frame 'g': covariance: expected a positive semi-definite matrix" in run.stdout + run.stderr
    good = tmp_path / "rig.yaml"
    good.write_text(SCENE)
    assert subprocess.run([sys.executable, "-m", "frametree", "check", str(good)], capture_output=True).returncode == 0


def test_the_json_schema_knows_covariance() -> None:
    jsonschema = pytest.importorskip("jsonschema")
    from ruamel.yaml import YAML

    schema = ft.scene_json_schema()
    assert "covariance" in schema["$defs"]["FrameModel"]["properties"]
    validator = jsonschema.Draft202012Validator(schema)
    assert not list(validator.iter_errors(YAML(typ="safe").load(SCENE)))
    assert not list(validator.iter_errors(YAML(typ="safe").load(MOVING)))  # keyframes carry them too
    for bad in ([[1.0] * 6] * 5, {"diag": [1.0] * 6}, {"sigma": [1.0] * 5}, "big"):
        data = {"frametree": 1, "frames": {"a": {}, "b": {"parent": "a", "covariance": bad}}}
        assert list(validator.iter_errors(data)), bad


def test_a_root_has_no_covariance_and_a_frame_body_takes_none() -> None:
    tree = FrameTree()
    with pytest.raises(ft.FrameTreeError, match="frame 'w': covariance: a root .no parent. has no edge"):
        tree.add_frame("w", covariance=np.eye(6))
    tree.add_frame("w")
    with pytest.raises(ft.FrameTreeError, match="a root .no parent. has no edge"):
        tree.set_transform("w", Transform.identity(), covariance=np.eye(6))
    with pytest.raises(ft.SceneError, match=r"covariance: expected one pose here, got a covariance"):
        ft.parse_frame({"parent": "w", "covariance": {"diagonal": [1] * 6}})


def test_an_included_frames_covariance_is_its_files(tmp_path) -> None:
    (tmp_path / "rig.yaml").write_text(SCENE)
    path = tmp_path / "two.yaml"
    path.write_text("frametree: 1\nframes:\n  site: {}\n  left:\n    parent: site\n"
                    "    include: {file: rig.yaml, prefix: l/}\n")
    sf = ft.SceneFile.open(path)
    sf.tree.set_transform("l/lamp", sf.tree.transform("l/lamp"), covariance=np.eye(6))
    with pytest.raises(ft.IncludedFrameError):
        sf.save()
    assert (tmp_path / "rig.yaml").read_text() == SCENE


MOVING = """\
frametree: 1
frames:
  room: {}
  platter:
    parent: room
    keyframes:   # three quarters of a turn: the file's angles say so, samples are added between
      - {t: 0, rotation: {axis: [0, 0, 1], angle: 0}, covariance: {diagonal: [1e-4, 1e-4, 1e-4, 0, 0, 0]}}
      - {t: 3, rotation: {axis: [0, 0, 1], angle: 270}, covariance: {sigma: [0.03, 0.03, 0.03, 0, 0, 0]}}
      - {t: 4, rotation: {axis: [0, 0, 1], angle: 270}}
"""


def test_keyframes_carry_covariances_and_added_samples_blend_them(tmp_path) -> None:
    tree = ft.loads_scene(MOVING)
    stamps, _ = tree.samples("platter")
    assert len(stamps) > 3  # the long turn's added samples
    first, second = np.diag([1e-4] * 3 + [0] * 3), np.diag(np.square([0.03] * 3 + [0] * 3))
    for t in (0.0, 0.4, 1.0, 1.5, 2.2, 3.0):
        s = t / 3
        got = tree.pose("platter", relative_to="room", at=t, covariance=True).covariance
        np.testing.assert_allclose(got, (1 - s) * first + s * second, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(tree.pose("platter", relative_to="room", at=3.5, covariance=True).covariance,
                               0.5 * second, atol=1e-18)  # the last keyframe has none: exact
    path = tmp_path / "moving.yaml"
    path.write_text(MOVING)
    sf = ft.SceneFile.open(path)
    sf.save()
    assert path.read_text() == MOVING
    sf.tree.set_transform("platter", Transform.identity(), stamp=4.0, covariance=np.eye(6) * 1e-6)
    sf.save()
    back = ft.load_scene(path)
    assert back.sample_covariances("platter").keys() == sf.tree.sample_covariances("platter").keys()
    for t, cov in sf.tree.sample_covariances("platter").items():
        np.testing.assert_array_equal(back.sample_covariances("platter")[t], cov)


def test_bad_keyframe_covariances_are_located() -> None:
    bad = MOVING.replace("sigma: [0.03, 0.03, 0.03, 0, 0, 0]", "sigma: [0.03, 0.03, 0.03, 0, 0]") + """\
  spinner:
    parent: room
    keyframes:
      - {t: 0, covariance: [[1, 2, 0, 0, 0, 0], [2, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0], [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1]]}
  arm:
    parent: room
    keyframes:
      - {t: 0, position: 0, covariance: {diagonal: [1, 1, 1, 1, 1, 1]}}
    joint: {type: continuous, axis: [0, 0, 1]}
"""
    with pytest.raises(ft.SceneError) as info:
        ft.loads_scene(bad, source="bad.yaml")
    got = [(p.line, p.column, p.frame, p.message) for p in info.value.problems]
    line = bad.split("\n")
    at = line[7].index("[0.03") + 1
    assert got == [
        (8, at, "platter", "keyframes[1].covariance.sigma: expected 6 standard deviations, got [0.03, 0.03, 0.03, 0, 0]"),
        (13, line[12].index("covariance") + 1, "spinner", "keyframes[0].covariance: expected a positive "
         "semi-definite matrix, got one with eigenvalue -1.0"),
        (17, line[16].index("covariance") + 1, "arm", "keyframes[0].covariance: a joint frame's keyframes hold its "
         "position, which has no covariance here (expected the covariance beside joint:, the origin's)"),
    ]
