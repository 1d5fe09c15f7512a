"""What is whose in a scene made of parts: included frames belong to their files (edits refused,
naming the file), joint positions are overridden in the including file's text, and no save
ever rewrites an included file."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import frametree as ft

pybullet_data = pytest.importorskip("pybullet_data", reason="pybullet (a test dependency) is not installed")
KUKA = os.path.join(pybullet_data.getDataPath(), "kuka_iiwa", "model.urdf")

CELL = """\
# a cell: two copies of one arm
frametree: 1
frames:
  world: {}
  bench:   # the table
    parent: world
    translation: [1, 2, 0]
  left_arm:
    parent: bench
    translation: [0, 0.4, 0]
    include: {file: arms/kuka.urdf, prefix: left/}
  right_arm:
    parent: bench
    translation: [0, -0.4, 0]
    include: {file: arms/arm.yaml, prefix: right/, joints: {r/lbr_iiwa_joint_2: 30}}
"""
ARM = "frametree: 1\nframes:\n  mount: {}\n  robot:\n    parent: mount\n    include: {file: kuka.urdf, prefix: r/}\n"


@pytest.fixture
def cell(tmp_path):
    (tmp_path / "arms").mkdir()
    shutil.copy(KUKA, tmp_path / "arms" / "kuka.urdf")
    (tmp_path / "arms" / "arm.yaml").write_text(ARM)
    path = tmp_path / "cell.yaml"
    path.write_text(CELL)
    return path


def _bytes(folder) -> dict[str, bytes]:
    return {p: open(os.path.join(folder, p), "rb").read() for p in ("arms/kuka.urdf", "arms/arm.yaml")}


def _cli(*argv: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    return subprocess.run([sys.executable, "-m", "frametree", *argv], capture_output=True, text=True, env=env)


def test_saves_keep_the_including_text_and_never_touch_an_included_file(cell):
    included = _bytes(cell.parent)
    scene = ft.SceneFile.open(cell)
    scene.save()
    scene.tree.set_transform("bench", ft.Transform.from_translation([1, 2, 0]))  # set back to what it was
    scene.save()
    ft.save_scene(ft.load_scene(cell), cell)
    assert cell.read_text() == CELL
    scene.tree.set_joint_positions({"left/lbr_iiwa_joint_1": 0.5})
    scene.save()
    assert _bytes(cell.parent) == included
    text = cell.read_text()
    assert text.startswith("# a cell: two copies of one arm\nframetree: 1\nframes:\n  world: {}\n  bench:   # the table\n")
    assert "include: {file: arms/kuka.urdf, prefix: left/, joints: {lbr_iiwa_joint_1: 28.64788975654116}}" in text
    assert text.endswith(CELL[CELL.index("  right_arm:"):])  # the other include, byte for byte


def test_joint_overrides_through_the_library(cell):
    scene = ft.SceneFile.open(cell)
    assert scene.tree.joint_positions()["right/r/lbr_iiwa_joint_2"] == pytest.approx(math.radians(30))
    scene.tree.set_joint_positions({"right/r/lbr_iiwa_joint_4": -0.25, "left/lbr_iiwa_joint_7": 1.0})
    scene.save()
    again = ft.load_scene(cell)
    robot = ft.load_urdf(KUKA)
    robot.set_joint_positions({"lbr_iiwa_joint_2": math.radians(30), "lbr_iiwa_joint_4": -0.25})
    base = np.eye(4)
    base[:3, 3] = (1, 1.6, 0)  # world -> bench -> right_arm
    np.testing.assert_allclose(again.pose("right/r/lbr_iiwa_link_7", relative_to="world").as_matrix(),
                               base @ robot.pose("lbr_iiwa_link_7", relative_to="lbr_iiwa_link_0").as_matrix(),
                               atol=1e-12)
    assert again.joint_positions()["left/lbr_iiwa_joint_7"] == pytest.approx(1.0)
    assert "joints: {r/lbr_iiwa_joint_2: 30.0, r/lbr_iiwa_joint_4: -14.32394487827058}" in cell.read_text()


def test_the_place_of_an_include_follows_the_saves(cell):
    scene = ft.SceneFile.open(cell)
    assert str(scene.included("right/mount")).startswith(f"{cell}:15:5: ")
    scene.tree.set_joint_positions({"left/lbr_iiwa_joint_1": 0.5})  # left_arm gains its rotation line
    scene.tree.add_frame("lamp", "world")
    scene.save()
    line = cell.read_text().splitlines().index("    include: {file: arms/arm.yaml, prefix: right/, "
                                               "joints: {r/lbr_iiwa_joint_2: 30}}") + 1
    assert line == 16 and str(scene.included("right/mount")).startswith(f"{cell}:{line}:5: ")


def test_edits_of_included_frames_say_whose_they_are(cell):
    scene = ft.SceneFile.open(cell)
    refused = scene.included("right/r/lbr_iiwa_link_3")
    assert isinstance(refused, ft.IncludedFrameError)
    assert refused.owner == str(cell.parent / "arms" / "kuka.urdf") and refused.including == "right_arm"
    assert str(refused).startswith(f"{cell}:15:5: frame 'right/r/lbr_iiwa_link_3' belongs to ")
    assert scene.included("right/mount").owner == str(cell.parent / "arms" / "arm.yaml")
    assert scene.included("bench") is None
    scene.tree.set_transform("left/lbr_iiwa_link_2", ft.Transform.from_translation([0, 0, 1]))
    with pytest.raises(ft.IncludedFrameError, match="belongs to .*kuka.urdf"):
        scene.save()
    assert cell.read_text() == CELL


def test_the_cli_refuses_set_and_rm_of_included_frames_and_overrides_joints(cell):
    for argv in (["set", "left/lbr_iiwa_link_2", "--translation", "0", "0", "1"], ["rm", "left/lbr_iiwa_link_7"]):
        done = _cli(*argv, "--scene", str(cell))
        assert done.returncode == 3, done.stderr
        assert f"{cell}:11:5: frame 'left/lbr_iiwa_link_7' belongs to" in done.stderr or \
            f"{cell}:11:5: frame 'left/lbr_iiwa_link_2' belongs to" in done.stderr, done.stderr
        assert "kuka.urdf" in done.stderr and cell.read_text() == CELL
    done = _cli("set", "--joint", "left/lbr_iiwa_joint_2=-20", "--scene", str(cell))
    assert done.returncode == 0, done.stderr
    assert "include: {file: arms/kuka.urdf, prefix: left/, joints: {lbr_iiwa_joint_2: -20" in cell.read_text()
    assert ft.load_scene(cell).joint_positions()["left/lbr_iiwa_joint_2"] == pytest.approx(math.radians(-20))
    done = _cli("set", "tool", "--parent", "left/lbr_iiwa_link_7", "--translation", "0", "0", "0.1",
                "--scene", str(cell))  # a frame of this file, below an included one
    assert done.returncode == 0, done.stderr
    assert cell.read_text().endswith("  tool:\n    parent: left/lbr_iiwa_link_7\n    translation: [0.0, 0.0, 0.1]\n"
                                     "    rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}\n")
    assert ft.load_scene(cell).parent("tool") == "left/lbr_iiwa_link_7"
    assert _cli("rm", "tool", "--scene", str(cell)).returncode == 0 and "tool" not in ft.load_scene(cell)
    tree = _cli("tree", "--scene", str(cell)).stdout
    assert "left_arm  t=(0, 0.4, 0)  [include arms/kuka.urdf as left/: 8 frames]" in tree
    assert "right_arm  t=(0, -0.4, 0)  [include arms/arm.yaml as right/: 10 frames]" in tree
    assert "22 frames (18 of them from 2 included file(s))" in _cli("check", str(cell)).stdout


def test_graph_draws_each_include_as_a_box_of_the_frames_it_brought(cell):
    dot = _cli("graph", "--scene", str(cell)).stdout
    box = dot[dot.index("  subgraph cluster_0 {"):]
    box = box[:box.index("  }\n")]
    assert 'label="include arms/kuka.urdf as left/";' in box
    assert sorted(line.strip()[1:-2] for line in box.splitlines()[3:]) == sorted("left/" + n for n in ft.load_urdf(KUKA))
    assert '"left_arm" -> "left/lbr_iiwa_link_0";' in dot and '  "bench";\n' in dot  # the file's own: outside
    assert 'label="include arms/arm.yaml as right/";' in dot  # (its nested include inside its box)
    assert dot.count("subgraph") == 2 and all(dot.count(f'  "{n}";') == 1 for n in ft.load_scene(cell))
    mermaid = _cli("graph", "--scene", str(cell), "--format", "mermaid").stdout
    assert '  subgraph include0["include arms/kuka.urdf as left/"]' in mermaid and mermaid.count("  end\n") == 2
