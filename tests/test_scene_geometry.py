"""Scene files' ``geometry:`` and ``inertial:``: what they read as (rotations against ``oracles``),
the usual mistakes at FILE:LINE:COL, saves that keep every other byte, the JSON Schema, the
fast reader handing them on, and a robot's geometry through a scene's ``include:``. (On main
each of these keys was refused as unknown.)"""

from __future__ import annotations

import math
import os
import warnings

import numpy as np
import pytest

import frametree as ft
from frametree._scene._bulk import fast_frames
from oracles import homogeneous, rx, ry, rz

SCENE = """\
frametree: 1
units: {angle: deg, length: m}
frames:
  world: {}
  # the table, with its legs for collisions
  table:
    parent: world
    translation: [1, 0, 0]
    geometry:
      - {box: [1.2, 0.8, 0.04], translation: [0, 0, 0.72], material: {name: oak, color: [0.6, 0.4, 0.2]}}
      - {cylinder: {radius: 0.03, length: 0.7}, translation: [0.55, 0.35, 0.35], role: collision}
    inertial: {mass: 20, inertia: {ixx: 1.2, ixy: 0.1, iyy: 2.1, izz: 3.0}, translation: [0, 0, 0.5]}
  gripper:   # a part on the table
    parent: table
    translation: [0, 0, 0.74]
    geometry: {mesh: {file: parts/gripper.stl, scale: 0.001}, color: [0.8, 0.8, 0.8, 0.5], rotation: {rpy: [0, 90, 30]}}
  ball:
    parent: world
    geometry: {sphere: {radius: 0.1}, name: ball, rotation: {axis: [0, 0, 1], angle: 90}}
    metadata: {kind: toy}
"""


@pytest.fixture
def scene(tmp_path):
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "gripper.stl").write_bytes(b"solid g\nendsolid g\n")
    path = tmp_path / "scene.yaml"
    path.write_text(SCENE)
    return path


def test_geometry_reads_as_written(scene):
    tree = ft.load_scene(scene)
    top, leg = tree.geometry("table")
    assert (top.shape, top.size, top.role) == ("box", (1.2, 0.8, 0.04), "visual")
    assert top.material == ft.Material("oak", (0.6, 0.4, 0.2, 1.0))
    np.testing.assert_allclose(top.origin.as_matrix(), homogeneous(np.eye(3), np.array([0, 0, 0.72])), atol=1e-15)
    assert (leg.shape, leg.size, leg.role, leg.material) == ("cylinder", (0.03, 0.7), "collision", None)
    inertial = tree.inertial("table")
    assert inertial.mass == 20.0
    assert inertial.inertia == ((1.2, 0.1, 0.0), (0.1, 2.1, 0.0), (0.0, 0.0, 3.0))
    (mesh,) = tree.geometry("gripper")
    assert (mesh.file, mesh.scale) == ("parts/gripper.stl", (0.001, 0.001, 0.001))
    assert mesh.material == ft.Material(rgba=(0.8, 0.8, 0.8, 0.5))
    d = math.radians
    np.testing.assert_allclose(mesh.origin.as_matrix(), homogeneous(rz(d(30)) @ ry(d(90)) @ rx(0), np.zeros(3)),
                               atol=1e-15)
    (ball,) = tree.geometry("ball")
    assert (ball.shape, ball.size, ball.name) == ("sphere", (0.1,), "ball")
    np.testing.assert_allclose(ball.origin.as_matrix()[:3, :3], rz(d(90)), atol=1e-15)
    assert tree.geometry("world") == () and tree.inertial("gripper") is None
    assert tree.metadata("ball") == {"kind": "toy"}


def test_the_fast_reader_hands_geometry_to_the_careful_path(scene):
    assert fast_frames(SCENE) is None
    assert fast_frames("frametree: 1\nframes:\n  a: {}\n  b: {parent: a, translation: [1, 0, 0]}\n") is not None


def test_save_keeps_every_byte_and_rewrites_only_a_changed_frame(scene):
    sf = ft.SceneFile.open(scene)
    sf.save(overwrite=True)
    assert scene.read_text() == SCENE
    ft.save_scene(ft.load_scene(scene), scene)
    assert scene.read_text() == SCENE
    with ft.SceneFile.edit(scene) as sf:
        sf.tree.set_geometry("ball", ft.Geometry("box", (0.1, 0.2, 0.3), role="collision"))
    text = scene.read_text()
    head = SCENE[:SCENE.index("  ball:")]
    assert text.startswith(head)  # the comments, the table's and the gripper's text as written
    assert text[len(head):] == ("  ball:\n    parent: world\n    translation: [0.0, 0.0, 0.0]\n"
                                "    rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}\n"
                                "    geometry: {box: [0.1, 0.2, 0.3], role: collision}\n"
                                "    metadata:\n      kind: toy\n")
    again = ft.load_scene(scene)
    assert again.geometry("ball") == (ft.Geometry("box", (0.1, 0.2, 0.3), role="collision"),)
    assert again.geometry("table") == ft.load_scene(scene).geometry("table")


def test_load_save_load_is_the_same_geometry(scene, tmp_path):
    tree = ft.load_scene(scene)
    out = tmp_path / "out.yaml"
    ft.save_scene(tree, out)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ft.GeometryWarning)  # parts/ is beside the first file only
        again = ft.load_scene(out)
    for frame in tree:
        for a, b in zip(tree.geometry(frame), again.geometry(frame), strict=True):
            assert (a.shape, a.size, a.file, a.scale, a.role, a.name, a.material) == \
                (b.shape, b.size, b.file, b.scale, b.role, b.name, b.material)
            assert a.origin.approx_equal(b.origin, atol=1e-12)
        assert (tree.inertial(frame) is None) == (again.inertial(frame) is None)
    assert again.inertial("table").inertia == tree.inertial("table").inertia


def test_a_missing_mesh_is_a_warning_naming_it(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("frametree: 1\nframes:\n  a: {geometry: {mesh: {file: nothere.obj}}}\n")
    with pytest.warns(ft.GeometryWarning) as caught:
        tree = ft.load_scene(path)
    assert [str(w.message) for w in caught] == [f"{path}: frame 'a': mesh 'nothere.obj' not found; kept as written"]
    assert tree.geometry("a")[0].file == "nothere.obj"


MISTAKES = [
    ("{box: [1, 2]}", 5, 21, "geometry.box: expected 3 lengths [x, y, z], got 2 items"),
    ("{sphere: {radius: -1}}", 5, 33, "geometry.sphere.radius: expected a number >= 0"),
    ("{box: [1, 1, 1], color: [1, 0, 0, 2]}", 5, 49, "geometry.color[3]: expected a number <= 1"),
    ("{cylinder: {radius: 1}}", 5, 16, "geometry.cylinder: missing key 'length'"),
    ("{mesh: {scale: 0.001}}", 5, 16, "geometry.mesh: missing key 'file'"),
    ("{mesh: {file: a.stl, scale: 0}}", 5, 36, "geometry.mesh.scale: expected numbers other than 0"),
    ("{box: [1, 1, 1], sphere: {radius: 1}}", 5, 5,
     "geometry: expected one shape (box, cylinder, sphere or mesh), got 'box' and 'sphere'"),
    ("{}", 5, 5, "geometry: expected one shape (box, cylinder, sphere or mesh), got {}"),
    ("{boxx: [1, 1, 1]}", 5, 16, "geometry: unknown key 'boxx' (did you mean 'box'?)"),
    ("{box: [1, 1, 1], role: seen}", 5, 38, "geometry.role: expected 'visual' or 'collision', got 'seen'"),
    ("{box: [1, 1, 1], color: [1, 1, 1], material: {name: x}}", 5, 32,
     "geometry.color: cannot go with 'material'"),
    ("{box: [1, 1, 1], rotation: {wxyz: [0, 0, 0, 0]}}", 5, 43, "geometry.rotation.wxyz: expected a non-zero"),
    ("[{box: [1, 1, 1]}, 7]", 5, 34, "geometry[1]: expected a mapping, got 7"),
]


@pytest.mark.parametrize(("geometry", "line", "column", "message"), MISTAKES)
def test_the_usual_mistakes_are_located(tmp_path, geometry, line, column, message):
    path = tmp_path / "bad.yaml"
    path.write_text(f"frametree: 1\nframes:\n  world: {{}}\n  a:\n    geometry: {geometry}\n    parent: world\n")
    with pytest.raises(ft.SceneError) as info:
        ft.load_scene(path)
    first = str(info.value).splitlines()[0]
    assert first.startswith(f"{path}:{line}:{column}: frame 'a': {message}"), first


def test_inertial_mistakes_are_located(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("frametree: 1\nframes:\n  a:\n    inertial: {inertia: {ixx: 1}}\n"
                    "  b:\n    inertial: {mass: 1, inertia: {iyx: 2}}\n")
    with pytest.raises(ft.SceneError) as info:
        ft.load_scene(path)
    assert str(info.value).splitlines() == [f"{path}:4:5: frame 'a': inertial: missing key 'mass'",
                                            f"{path}:6:35: frame 'b': inertial.inertia: unknown key 'iyx'"]


def test_the_json_schema_knows_geometry():
    jsonschema = pytest.importorskip("jsonschema")
    from ruamel.yaml import YAML

    schema = ft.scene_json_schema()
    yaml = YAML(typ="safe")
    jsonschema.validate(yaml.load(SCENE), schema)
    for bad in ("{box: [1, 1]}", "{box: [1, 1, 1], sphere: {radius: 1}}", "{mesh: {scale: 1}}", "{boxx: 1}",
                "{box: [1, 1, 1], color: [1, 1, 1], material: {name: x}}", "{sphere: {radius: -1}}"):
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(yaml.load(f"frametree: 1\nframes:\n  a: {{geometry: {bad}}}\n"), schema)


def test_parse_frame_refuses_geometry():
    with pytest.raises(ft.SceneError, match="got geometry"):
        ft.parse_frame({"parent": "a", "geometry": {"box": [1, 1, 1]}})


def test_a_robot_included_brings_its_geometry(tmp_path):
    pybullet_data = pytest.importorskip("pybullet_data")
    robot = os.path.join(pybullet_data.getDataPath(), "r2d2.urdf")
    path = tmp_path / "s.yaml"
    path.write_text(f"frametree: 1\nframes:\n  world: {{}}\n  mount:\n    parent: world\n"
                    f"    include: {{file: {robot}, prefix: r2/}}\n")
    tree = ft.load_scene(path)
    direct = ft.load_urdf(robot)
    assert all(tree.geometry("r2/" + f) == direct.geometry(f) and tree.inertial("r2/" + f) == direct.inertial(f)
               for f in direct)
    assert sum(len(tree.geometry(f)) for f in tree) > 10


def test_an_included_frames_geometry_is_its_own_files(tmp_path):
    part = tmp_path / "part.yaml"
    part.write_text("frametree: 1\nframes:\n  body: {geometry: {box: [1, 1, 1]}}\n")
    path = tmp_path / "s.yaml"
    path.write_text("frametree: 1\nframes:\n  world: {}\n  mount:\n    parent: world\n"
                    "    include: {file: part.yaml, prefix: p/}\n")
    sf = ft.SceneFile.open(path)
    assert sf.tree.geometry("p/body") == (ft.Geometry("box", (1, 1, 1)),)
    sf.tree.set_geometry("p/body", ft.Geometry("sphere", (1,)))
    with pytest.raises(ft.IncludedFrameError):
        sf.save()
    assert part.read_text().endswith("{box: [1, 1, 1]}}\n")


PART = """\
frametree: 1
frames:
  link:
    geometry:
      - {mesh: {file: meshes/a.stl}}
      - {mesh: {file: "meshes/two.glb#meshes/1"}, role: collision}
      - {mesh: {file: package://robot/meshes/a.stl}}
  arm_mount:
    parent: link
    include: {file: arm/arm.yaml}
"""
ARM = "frametree: 1\nframes:\n  forearm: {geometry: {mesh: {file: ../meshes/a.stl, scale: 2}}}\n  hand: {geometry: {mesh: {file: c.obj}}, parent: forearm}\n"


def included_robot(tmp_path):
    """scene.yaml includes parts/robot.yaml, which includes parts/arm/arm.yaml, each with meshes
    relative to its own folder; the scene's own frame has one relative to its."""
    (tmp_path / "parts" / "meshes").mkdir(parents=True)
    (tmp_path / "parts" / "arm").mkdir()
    (tmp_path / "robot" / "meshes").mkdir(parents=True)
    for name in ("parts/meshes/a.stl", "parts/meshes/two.glb", "parts/arm/c.obj", "own.stl", "robot/meshes/a.stl"):
        (tmp_path / name).write_bytes(name.encode())
    (tmp_path / "parts" / "robot.yaml").write_text(PART)
    (tmp_path / "parts" / "arm" / "arm.yaml").write_text(ARM)
    main = tmp_path / "scene.yaml"
    main.write_text("frametree: 1\nframes:\n  world: {}\n  mount:\n    parent: world\n"
                    "    include: {file: parts/robot.yaml, prefix: r/}\n"
                    "  tool: {parent: r/hand, translation: [0, 0, 0.1], geometry: {mesh: {file: own.stl}}}\n")
    return main


def test_an_included_files_mesh_paths_are_made_relative_to_the_including_file(tmp_path):
    """On main the included files' paths were kept relative to their own folders, so they did not
    resolve from the scene file's (the viewer looked in the wrong folder)."""
    main = included_robot(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ft.GeometryWarning)  # (each file's meshes found beside it)
        tree = ft.load_scene(main)
    files = {f: [g.file for g in tree.geometry(f)] for f in ("r/link", "r/forearm", "r/hand", "tool")}
    assert files == {"r/link": [os.path.join("parts", "meshes", "a.stl"),
                                os.path.join("parts", "meshes", "two.glb") + "#meshes/1",
                                "package://robot/meshes/a.stl"],  # (a URI: as written)
                     "r/forearm": [os.path.join("parts", "meshes", "a.stl")],
                     "r/hand": [os.path.join("parts", "arm", "c.obj")], "tool": ["own.stl"]}
    found = {f: [g.find_file(tmp_path) for g in tree.geometry(f)] for f in files}
    assert found == {"r/link": [str(tmp_path / "parts/meshes/a.stl"), str(tmp_path / "parts/meshes/two.glb"),
                                str(tmp_path / "robot/meshes/a.stl")],
                     "r/forearm": [str(tmp_path / "parts/meshes/a.stl")], "r/hand": [str(tmp_path / "parts/arm/c.obj")],
                     "tool": [str(tmp_path / "own.stl")]}
    assert tree.geometry("r/forearm")[0].scale == (2.0, 2.0, 2.0)
    # each file loaded on its own keeps its own paths, relative to its own folder
    assert ft.load_scene(tmp_path / "parts" / "arm" / "arm.yaml").geometry("hand")[0].file == "c.obj"
    assert ft.load_scene(tmp_path / "parts" / "robot.yaml").geometry("hand")[0].file == os.path.join("arm", "c.obj")


def test_a_save_of_the_including_file_leaves_the_included_paths_as_written(tmp_path):
    main = included_robot(tmp_path)
    texts = {p: p.read_text() for p in (main, tmp_path / "parts/robot.yaml", tmp_path / "parts/arm/arm.yaml")}
    sf = ft.SceneFile.open(main)
    sf.save()
    assert {p: p.read_text() for p in texts} == texts
    sf.tree.set_transform("tool", ft.Transform.from_translation([0, 0, 0.2]))
    sf.save()
    now = {p: p.read_text() for p in texts}
    kept = texts[main].split("  tool:")[0]  # (the include as written; the moved frame rewritten)
    assert now[main].startswith(kept) and "translation: [0.0, 0.0, 0.2]" in now[main] and "r/" not in now[main][len(kept):].replace("parent: r/hand", "")
    assert {p: t for p, t in now.items() if p != main} == {p: t for p, t in texts.items() if p != main}
    again = ft.load_scene(main)
    assert [g.file for g in again.geometry("r/hand")] == [os.path.join("parts", "arm", "c.obj")]
