"""Scenes from parts (``include:``): a real URDF included twice against ``load_urdf`` composed by
hand with 4x4 products, nested includes, and every located error."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import frametree as ft

pybullet_data = pytest.importorskip("pybullet_data", reason="pybullet (a test dependency) is not installed")
KUKA = os.path.join(pybullet_data.getDataPath(), "kuka_iiwa", "model.urdf")

TWO_ARMS = """\
frametree: 1
frames:
  world: {}
  bench:
    parent: world
    translation: [1, 2, 0]
    rotation: {axis: [0, 0, 1], angle: 90}
  left_arm:
    parent: bench
    translation: [0, 0.4, 0]
    include: {file: arms/kuka.urdf, prefix: left/}
  right_arm:   # the same robot again
    parent: bench
    translation: [0, -0.4, 0]
    rotation: {axis: [1, 0, 0], angle: 180}
    include: {file: arms/kuka.urdf, prefix: right/, joints: {lbr_iiwa_joint_2: 30, lbr_iiwa_joint_4: -45}}
"""


def _rz(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _t(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


@pytest.fixture
def two_arms(tmp_path):
    (tmp_path / "arms").mkdir()
    shutil.copy(KUKA, tmp_path / "arms" / "kuka.urdf")
    scene = tmp_path / "cell.yaml"
    scene.write_text(TWO_ARMS)
    return scene


def test_two_includes_of_one_urdf_link_by_link(two_arms):
    tree = ft.load_scene(two_arms)
    robot = ft.load_urdf(KUKA)
    world_bench = _t(1, 2, 0) @ _rz(90)
    mounts = {"left/": world_bench @ _t(0, 0.4, 0), "right/": world_bench @ _t(0, -0.4, 0) @ _rx(180)}
    right = ft.load_urdf(KUKA)
    right.set_joint_positions({"lbr_iiwa_joint_2": np.radians(30), "lbr_iiwa_joint_4": np.radians(-45)})
    robots = {"left/": robot, "right/": right}
    root = robot.roots()[0]
    for prefix, mount in mounts.items():
        for link in robot:
            expected = mount @ robots[prefix].pose(link, relative_to=root).as_matrix()
            got = tree.pose(prefix + link, relative_to="world").as_matrix()
            np.testing.assert_allclose(got, expected, atol=1e-12, err_msg=prefix + link)
    assert set(tree.joints()) == {p + j for p in mounts for j in robot.joints()}
    assert tree.parent("left/" + root) == "left_arm" and tree.parent("right/" + root) == "right_arm"
    # the included robot's joints move as the file's own would
    rng = np.random.default_rng(22)
    positions = {j: float(rng.uniform(*robot.joint(f).limits)) for j, f in robot.joints().items()}
    robot.set_joint_positions(positions)
    tree.set_joint_positions({"left/" + j: v for j, v in positions.items()})
    for link in robot:
        np.testing.assert_allclose(tree.pose("left/" + link, relative_to="world").as_matrix(),
                                   mounts["left/"] @ robot.pose(link, relative_to=root).as_matrix(), atol=1e-12)


def test_prefix_on_the_loaders_and_the_cli(tmp_path):
    plain, left = ft.load_urdf(KUKA), ft.load_urdf(KUKA, prefix="left/")
    assert list(left) == ["left/" + n for n in plain]
    assert list(left.joints()) == ["left/" + j for j in plain.joints()]
    for n in plain:
        np.testing.assert_allclose(left.pose("left/" + n, relative_to="left/" + plain.roots()[0]).as_matrix(),
                                   plain.pose(n, relative_to=plain.roots()[0]).as_matrix(), atol=1e-15)
    with pytest.raises(ft.FrameTreeError, match="prefix: expected printable characters"):
        ft.load_urdf(KUKA, prefix="a\nb")
    out = tmp_path / "left.yaml"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    done = subprocess.run([sys.executable, "-m", "frametree", "import", KUKA, "--prefix", "left/", "-o", str(out)],
                          capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr
    assert set(ft.load_scene(out)) == set(left)


def _write(folder, name: str, text: str):
    path = folder / name
    path.write_text(text)
    return path


def test_nested_includes_three_deep(tmp_path):
    shutil.copy(KUKA, tmp_path / "kuka.urdf")
    _write(tmp_path, "tool.yaml", "frametree: 1\nframes:\n  flange: {}\n  robot:\n    parent: flange\n"
           "    translation: [0, 0, 0.05]\n    include: {file: kuka.urdf, prefix: r/, "
           "joints: {lbr_iiwa_joint_1: 90}}\n")
    _write(tmp_path, "arm.yaml", "frametree: 1\nframes:\n  mount: {}\n  tool:\n    parent: mount\n"
           "    translation: [0, 0, 0.1]\n    include: {file: tool.yaml, prefix: t/}\n")
    sub = tmp_path / "cells"
    sub.mkdir()
    _write(sub, "cell.yaml", "frametree: 1\nframes:\n  world: {}\n  station:\n    parent: world\n"
           "    translation: [2, 0, 0]\n    include: {file: ../arm.yaml, prefix: a/}\n")
    tree = ft.load_scene(sub / "cell.yaml")
    robot = ft.load_urdf(KUKA)
    robot.set_joint_positions({"lbr_iiwa_joint_1": np.pi / 2})
    expected = (_t(2, 0, 0) @ _t(0, 0, 0.1) @ _t(0, 0, 0.05)
                @ robot.pose("lbr_iiwa_link_7", relative_to="lbr_iiwa_link_0").as_matrix())
    np.testing.assert_allclose(tree.pose("a/t/r/lbr_iiwa_link_7", relative_to="world").as_matrix(), expected,
                               atol=1e-12)
    assert tree.parent("a/mount") == "station" and tree.parent("a/t/flange") == "a/tool"
    assert tree.parent("a/t/r/lbr_iiwa_link_0") == "a/t/robot"
    assert tree.joint_positions()["a/t/r/lbr_iiwa_joint_1"] == pytest.approx(np.pi / 2)


def _problems(path) -> str:
    with pytest.raises(ft.SceneError) as info:
        ft.load_scene(path)
    return str(info.value)


def test_an_include_cycle_names_every_file_and_line(tmp_path):
    _write(tmp_path, "a.yaml", "frametree: 1\nframes:\n  a: {}\n  b:\n    parent: a\n"
           "    include: {file: b.yaml, prefix: b/}\n")
    _write(tmp_path, "b.yaml", "frametree: 1\nframes:\n  r: {}\n  x:\n    parent: r\n"
           "    include: {file: a.yaml, prefix: a/}\n")
    text = _problems(tmp_path / "a.yaml")
    a, b = str(tmp_path / "a.yaml"), str(tmp_path / "b.yaml")
    assert f"{a}:6:15: frame 'b': include: file: {b} does not load" in text
    assert f"{b}:6:15: frame 'x': include: file: a cycle of includes: {a}:6:5 includes {b}; " \
           f"{b}:6:5 includes {a}" in text
    _write(tmp_path, "self.yaml", "frametree: 1\nframes:\n  r:\n    include: {file: self.yaml}\n")
    assert "a cycle of includes" in _problems(tmp_path / "self.yaml")


def test_each_located_error(tmp_path):
    shutil.copy(KUKA, tmp_path / "kuka.urdf")
    _write(tmp_path, "broken.yaml", "frametree: 1\nframes:\n  r:\n    parent: nowhere\n")
    path = _write(tmp_path, "bad.yaml", """\
frametree: 1
frames:
  w: {}
  missing:
    parent: w
    include: {file: nope.urdf}
  tab:
    parent: w
    include: {file: kuka.urdf, prefix: "a\\tb"}
  lbr_iiwa_link_3: {parent: w}
  clash:
    parent: w
    include: {file: kuka.urdf}
  broken:
    parent: w
    include: {file: broken.yaml, prefix: x/}
  unknown_kind:
    parent: w
    include: {file: notes.txt}
  joints:
    parent: w
    include: {file: kuka.urdf, prefix: j/, joints: {elbow: 3, lbr_iiwa_joint_2: 500}}
""")
    _write(tmp_path, "notes.txt", "hello")
    text = _problems(path)
    f = str(path)
    assert f"{f}:6:15: frame 'missing': include: file: no such file {str(tmp_path / 'nope.urdf')!r}" in text
    assert f"{f}:9:32: frame 'tab': include: prefix: expected printable characters" in text
    assert (f"{f}:13:14: frame 'clash': include: prefix: frame 'lbr_iiwa_link_3' from {tmp_path / 'kuka.urdf'} "
            f"is already in the scene, at {f}:10:3") in text
    assert f"{f}:16:15: frame 'broken': include: file: {tmp_path / 'broken.yaml'} does not load" in text
    assert f"{tmp_path / 'broken.yaml'}:4:13: frame 'r': parent: unknown frame 'nowhere'" in text
    assert f"{f}:19:15: frame 'unknown_kind': include: file: cannot tell what" in text
    assert f"{f}:22:53: frame 'joints': include: joints: {tmp_path / 'kuka.urdf'} has no joint 'elbow'" in text
    assert f"{f}:22:63: frame 'joints': include: joints: lbr_iiwa_joint_2: 500 (in this file's units) is refused" \
        in text and "within [-2.09439510239, 2.09439510239] rad" in text


def test_two_includes_that_collide_name_both_lines(tmp_path):
    shutil.copy(KUKA, tmp_path / "kuka.urdf")
    path = _write(tmp_path, "twice.yaml", "frametree: 1\nframes:\n  w: {}\n  a:\n    parent: w\n"
                  "    include: {file: kuka.urdf, prefix: r/}\n  b:\n    parent: w\n"
                  "    include: {file: kuka.urdf, prefix: r/}\n")
    text = _problems(path)
    assert (f"{path}:9:32: frame 'b': include: prefix: frame 'r/lbr_iiwa_link_0' from {tmp_path / 'kuka.urdf'} "
            f"is already in the scene, from {tmp_path / 'kuka.urdf'} (the include at {path}:6:5)") in text


def test_the_json_schema_knows_include():
    schema = ft.scene_json_schema()
    frame = schema["$defs"]["FrameModel"]["properties"]
    assert "include" in frame
    include = schema["$defs"]["IncludeModel"]
    assert include["required"] == ["file"] and set(include["properties"]) == {"file", "prefix", "joints", "poses"}


def test_a_frame_body_takes_no_include():
    """A PUT body or a CLI flag is one frame: an include there is refused, not ignored."""
    with pytest.raises(ft.SceneError, match=r"include: expected one pose here, got an include"):
        ft.parse_frame({"parent": "w", "include": {"file": "arm.urdf"}})


def test_moving_frames_and_joints_come_in_with_their_keyframes(tmp_path):
    _write(tmp_path, "turntable.yaml", """\
frametree: 1
frames:
  base: {}
  plate:
    parent: base
    interpolation: sclerp
    keyframes:
      - {t: 0, rotation: {axis: [0, 0, 1], angle: 0}}
      - {t: 2, rotation: {axis: [0, 0, 1], angle: 90}, translation: [0, 0, 1]}
  arm:
    parent: plate
    translation: [1, 0, 0]
    keyframes:
      - {t: 0, position: 0}
      - {t: 2, position: 60}
    joint: {type: revolute, axis: [0, 0, 1], limits: [-90, 90], name: shoulder}
  finger:
    parent: arm
    translation: [0.5, 0, 0]
    joint: {type: revolute, axis: [0, 1, 0], mimic: {joint: shoulder, multiplier: 0.5}}
""")
    path = _write(tmp_path, "hall.yaml", "frametree: 1\nframes:\n  hall: {}\n  spot:\n    parent: hall\n"
                  "    translation: [3, 0, 0]\n    include: {file: turntable.yaml, prefix: tt/}\n")
    tree, part = ft.load_scene(path), ft.load_scene(tmp_path / "turntable.yaml")
    assert tree.interpolation("tt/plate") == "sclerp" and tree.is_dynamic("tt/arm")
    assert tree.joint(tree.joints()["tt/shoulder"]).name == "tt/shoulder"
    assert tree.joint("tt/finger").mimic.joint == "tt/shoulder"
    for t in (0.0, 0.5, 1.3, 2.0):
        for name in ("plate", "arm", "finger"):
            np.testing.assert_allclose(tree.pose("tt/" + name, relative_to="hall", at=t).as_matrix(),
                                       _t(3, 0, 0) @ part.pose(name, relative_to="base", at=t).as_matrix(),
                                       atol=1e-12)
    scene = ft.SceneFile.open(path)  # a new sample of an included moving joint is its file's to hold
    scene.tree.set_joint_positions({"tt/shoulder": 0.1}, stamp=3.0)
    with pytest.raises(ft.IncludedFrameError, match="frame 'tt/arm' belongs to .*turntable.yaml"):
        scene.save()


# ------------------------------------------------- the including file's frames below included ones
GRIPPED = """\
# a gripper from another vendor on the left arm's flange, a camera moving on the right one
frametree: 1
frames:
  world: {}
  gripper:   # listed before the include that brings its parent
    parent: left/lbr_iiwa_link_7
    translation: [0, 0, 0.05]
    rotation: {axis: [0, 0, 1], angle: 90}
  finger:
    parent: gripper
    translation: [0.02, 0, 0.1]
    joint: {type: prismatic, axis: [1, 0, 0], limits: [0, 0.04], position: 0.01}
  left_arm:
    parent: world
    translation: [0, 0.4, 0]
    include: {file: kuka.urdf, prefix: left/, joints: {lbr_iiwa_joint_2: 30}}
  right_arm:
    parent: world
    translation: [0, -0.4, 0]
    include: {file: kuka.urdf, prefix: right/}
  camera:
    parent: right/lbr_iiwa_link_4
    keyframes:
      - {t: 0, translation: [0, 0, 0]}
      - {t: 2, translation: [0, 0.2, 0]}
"""


def test_frames_of_the_including_file_hang_below_included_ones(tmp_path):
    shutil.copy(KUKA, tmp_path / "kuka.urdf")
    path = _write(tmp_path, "cell.yaml", GRIPPED)
    tree = ft.load_scene(path)
    left = ft.load_urdf(KUKA)
    left.set_joint_positions({"lbr_iiwa_joint_2": np.radians(30)})
    right = ft.load_urdf(KUKA)
    flange = _t(0, 0.4, 0) @ left.pose("lbr_iiwa_link_7", relative_to="lbr_iiwa_link_0").as_matrix()
    gripper = flange @ _t(0, 0, 0.05) @ _rz(90)
    np.testing.assert_allclose(tree.pose("gripper", relative_to="world").as_matrix(), gripper, atol=1e-12)
    np.testing.assert_allclose(tree.pose("finger", relative_to="world").as_matrix(),
                               gripper @ _t(0.02, 0, 0.1) @ _t(0.01, 0, 0), atol=1e-12)
    wrist = _t(0, -0.4, 0) @ right.pose("lbr_iiwa_link_4", relative_to="lbr_iiwa_link_0").as_matrix()
    np.testing.assert_allclose(tree.pose("camera", relative_to="world", at=0.5).as_matrix(),
                               wrist @ _t(0, 0.05, 0), atol=1e-12)
    assert tree.joint_positions()["finger"] == pytest.approx(0.01)
    scene = ft.SceneFile.open(path)
    assert scene.included("gripper") is None and scene.included("left/lbr_iiwa_link_7") is not None
    scene.save()
    assert path.read_text() == GRIPPED  # nothing changed: the text byte for byte
    scene.tree.set_transform("gripper", ft.Transform.from_translation([0, 0, 0.06]))
    scene.tree.add_frame("light", "right/lbr_iiwa_link_2", ft.Transform.from_translation([0, 0, 0.3]))
    scene.tree.set_joint_positions({"finger": 0.03})
    scene.save()
    text = path.read_text()
    assert text.startswith(GRIPPED[:GRIPPED.index("  gripper:")]) and "  right_arm:\n" in text
    assert GRIPPED[GRIPPED.index("  left_arm:"):GRIPPED.index("  camera:")] in text  # the includes as written
    again = ft.load_scene(path)
    np.testing.assert_allclose(again.pose("light", relative_to="world").as_matrix(),
                               _t(0, -0.4, 0) @ right.pose("lbr_iiwa_link_2", relative_to="lbr_iiwa_link_0")
                               .as_matrix() @ _t(0, 0, 0.3), atol=1e-12)
    np.testing.assert_allclose(again.pose("finger", relative_to="world").as_matrix(),
                               flange @ _t(0, 0, 0.06) @ _t(0.02, 0, 0.1) @ _t(0.03, 0, 0), atol=1e-12)
    scene = ft.SceneFile.open(path)
    scene.tree.remove_frame("light")
    scene.save()
    assert "light" not in ft.load_scene(path)


def test_a_frame_below_an_included_one_in_a_file_included_in_turn(tmp_path):
    shutil.copy(KUKA, tmp_path / "kuka.urdf")
    _write(tmp_path, "arm.yaml", "frametree: 1\nframes:\n  tool:\n    parent: r/lbr_iiwa_link_7\n"
           "    translation: [0, 0, 0.1]\n  mount: {}\n  robot:\n    parent: mount\n"
           "    include: {file: kuka.urdf, prefix: r/}\n")
    path = _write(tmp_path, "cell.yaml", "frametree: 1\nframes:\n  world: {}\n  station:\n    parent: world\n"
                  "    translation: [2, 0, 0]\n    include: {file: arm.yaml, prefix: a/}\n"
                  "  probe:\n    parent: a/tool\n    translation: [0, 0, 0.01]\n")
    tree = ft.load_scene(path)
    robot = ft.load_urdf(KUKA)
    expected = _t(2, 0, 0) @ robot.pose("lbr_iiwa_link_7", relative_to="lbr_iiwa_link_0").as_matrix() @ \
        _t(0, 0, 0.1) @ _t(0, 0, 0.01)
    np.testing.assert_allclose(tree.pose("probe", relative_to="world").as_matrix(), expected, atol=1e-12)
    scene = ft.SceneFile.open(path)
    assert scene.included("a/tool").owner == str(tmp_path / "arm.yaml")  # the arm file's own frame


def test_below_an_included_frame_each_located_error(tmp_path):
    shutil.copy(KUKA, tmp_path / "kuka.urdf")
    path = _write(tmp_path, "bad.yaml", """\
frametree: 1
frames:
  w: {}
  typo:
    parent: left/lbr_iiwa_link_77
  under_typo:
    parent: typo
  left/lbr_iiwa_link_7:
    parent: left/lbr_iiwa_link_6
  arm:
    parent: w
    include: {file: kuka.urdf, prefix: left/}
""")
    text = _problems(path)
    f = str(path)
    assert (f"{f}:5:13: frame 'typo': parent: unknown frame 'left/lbr_iiwa_link_77' (did you mean "
            "'left/lbr_iiwa_link_7'?); expected the name of a frame in this file or in a file it includes") in text
    assert f"{f}:8:3: frame 'left/lbr_iiwa_link_7': frame 'left/lbr_iiwa_link_7' is also brought from " \
           f"{tmp_path / 'kuka.urdf'} (the include at {f}:12:5); expected names that are new" in text
    assert "under_typo" not in text  # below a refused frame: that frame's problem says it
    loop = _write(tmp_path, "loop.yaml", "frametree: 1\nframes:\n  arm:\n    include: {file: kuka.urdf}\n"
                  "  loop_a: {parent: loop_b}\n  loop_b: {parent: loop_a}\n")
    assert f"{loop}:5:20: frame 'loop_a': parent: is in a parent cycle" in _problems(loop)  # (no parent outside)
    done = subprocess.run([sys.executable, "-m", "frametree", "check", "--scene", f], capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert done.returncode != 0 and "Traceback" not in done.stderr + done.stdout
    assert "did you mean 'left/lbr_iiwa_link_7'?" in done.stdout + done.stderr
