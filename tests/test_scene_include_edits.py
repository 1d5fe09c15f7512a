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
    scene.tree.set_metadata("left/lbr_iiwa_link_2", {"a": 1})  # (its pose may be overridden; its data not)
    with pytest.raises(ft.IncludedFrameError, match="belongs to .*kuka.urdf"):
        scene.save()
    assert cell.read_text() == CELL


def test_the_cli_refuses_set_and_rm_of_included_frames_and_overrides_joints(cell):
    for argv in (["set", "left/lbr_iiwa_link_2", "--parent", "world"], ["rm", "left/lbr_iiwa_link_7"]):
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


# ------------------------------------------------------------------ pose overrides
def test_pose_overrides_of_included_frames_in_the_file_the_cli_and_the_library(cell):
    """A calibrated mount: the including file overrides an included joint's origin (URDF) and a
    static frame's pose (scene file); saves write, keep and drop the overrides; the included
    files are never touched."""
    included = _bytes(cell.parent)
    text = CELL.replace("include: {file: arms/kuka.urdf, prefix: left/}",
                        "include: {file: arms/kuka.urdf, prefix: left/, poses: {lbr_iiwa_link_1: "
                        "{translation: [0, 0, 0.2], rotation: {axis: [0, 0, 1], angle: 90}}}}")
    cell.write_text(text)
    tree, robot = ft.load_scene(cell), ft.load_urdf(KUKA)
    mount = np.eye(4)
    mount[:3, 3] = (1, 2.4, 0)  # world -> bench -> left_arm
    link1 = np.array([[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0.2], [0, 0, 0, 1.0]])  # the override, by hand
    np.testing.assert_allclose(tree.pose("left/lbr_iiwa_link_7", relative_to="world").as_matrix(),
                               mount @ link1 @ robot.pose("lbr_iiwa_link_7", relative_to="lbr_iiwa_link_1").as_matrix(),
                               atol=1e-12)
    scene = ft.SceneFile.open(cell)
    scene.save()
    assert cell.read_text() == text  # nothing changed: byte for byte
    assert scene.overridable("left/lbr_iiwa_link_3") and not scene.overridable("left/lbr_iiwa_link_0")  # a root
    done = _cli("set", "right/mount2", "--scene", str(cell))  # (no such frame: refused as a usage problem)
    assert done.returncode != 0
    done = _cli("set", "right/r/lbr_iiwa_link_3", "--translation", "0", "0.1", "0.2", "--scene", str(cell))
    assert done.returncode == 0, done.stderr
    written = cell.read_text()
    assert ("include: {file: arms/arm.yaml, prefix: right/, joints: {r/lbr_iiwa_joint_2: 30.0}, poses: "
            "{r/lbr_iiwa_link_3: {translation: [0.0, 0.1, 0.2], rotation: {wxyz: [") in written
    again = ft.load_scene(cell)
    np.testing.assert_allclose(again.transform("right/r/lbr_iiwa_link_3").translation, [0, 0.1, 0.2], atol=1e-15)
    np.testing.assert_allclose(again.transform("right/r/lbr_iiwa_link_3").rotation,
                               robot.transform("lbr_iiwa_link_3").rotation, atol=1e-15)  # --translation alone
    scene = ft.SceneFile.open(cell)  # back to the file's own pose: the override goes
    scene.tree.set_transform("left/lbr_iiwa_link_1", robot.transform("lbr_iiwa_link_1"))
    scene.save()
    assert "lbr_iiwa_link_1" not in cell.read_text() and "poses: {r/lbr_iiwa_link_3:" in cell.read_text()
    assert _bytes(cell.parent) == included
    for argv in (["set", "right/r/lbr_iiwa_link_3", "--parent", "world"],
                 ["set", "right/r/lbr_iiwa_link_3", "--metadata", "{a: 1}"],
                 ["set", "left/lbr_iiwa_link_0", "--translation", "1", "0", "0"]):  # a root of its file
        before = cell.read_text()
        done = _cli(*argv, "--scene", str(cell))
        assert done.returncode == 3 and "belongs to" in done.stderr and cell.read_text() == before, done.stderr


def test_pose_overrides_each_located_error(tmp_path):
    shutil.copy(KUKA, tmp_path / "kuka.urdf")
    (tmp_path / "moving.yaml").write_text("frametree: 1\nframes:\n  base: {}\n  plate:\n    parent: base\n"
                                          "    keyframes: [{t: 0}, {t: 1, translation: [1, 0, 0]}]\n")
    path = tmp_path / "bad.yaml"
    path.write_text("""\
frametree: 1
frames:
  w: {}
  a:
    parent: w
    include: {file: kuka.urdf, prefix: a/, poses: {lbr_iiwa_link_77: {translation: [0, 0, 1]}, lbr_iiwa_link_0: {}}}
  b:
    parent: w
    include: {file: kuka.urdf, prefix: b/, poses: {lbr_iiwa_link_2: {rotation: {wxyz: [0, 0, 0, 0]}}}}
  c:
    parent: w
    include: {file: moving.yaml, prefix: c/, poses: {plate: {translation: [0, 0, 1]}}}
""")
    with pytest.raises(ft.SceneError) as info:
        ft.load_scene(path)
    text, f = str(info.value), str(path)
    assert (f"{f}:6:52: frame 'a': include: poses: {tmp_path / 'kuka.urdf'} has no frame 'lbr_iiwa_link_77' "
            "(did you mean 'lbr_iiwa_link_7'?)") in text
    assert f"frame 'a': include: poses: 'lbr_iiwa_link_0' is a root of {tmp_path / 'kuka.urdf'}" in text
    assert f"{f}:9:81: frame 'b': include: poses: lbr_iiwa_link_2: rotation.wxyz: expected a non-zero quaternion" in text
    assert f"frame 'c': include: poses: 'plate' moves in {tmp_path / 'moving.yaml'}" in text
    (tmp_path / "schema.yaml").write_text(path.read_text().replace("{translation: [0, 0, 1]}}}\n",
                                                                   "{translation: [0, 1]}}}\n"))
    with pytest.raises(ft.SceneError, match=r"schema.yaml:12:\d+: frame 'c': include.poses.plate.translation: "
                       r"expected 3 numbers \[x, y, z\], got 2 items"):
        ft.load_scene(tmp_path / "schema.yaml")


def test_put_of_an_included_frames_pose_writes_the_override(tmp_path):
    from service_helpers import ServiceProcess

    shutil.copy(KUKA, tmp_path / "kuka.urdf")
    path = tmp_path / "cell.yaml"
    path.write_text("frametree: 1\nframes:\n  world: {}\n  arm:\n    parent: world\n"
                    "    include: {file: kuka.urdf, prefix: k/}\n")
    import httpx

    with ServiceProcess(path) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        held = http.get("/frames/k/lbr_iiwa_link_2").json()  # PUT says all of a frame: its data as it is
        body = {"parent": "k/lbr_iiwa_link_1", "translation": [0, 0.3, 0.2], "metadata": held.get("metadata") or {}}
        reply = http.put("/frames/k/lbr_iiwa_link_2", json=body)
        assert reply.status_code == 200, reply.text
        assert "poses: {lbr_iiwa_link_2: {translation: [0.0, 0.3, 0.2], rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}}}" \
            in path.read_text()
        moved = http.put("/frames/k/lbr_iiwa_link_2", json={"parent": "world", "translation": [0, 0, 0]})
        assert moved.status_code == 409 and moved.json()["error"] == "included_frame"
    np.testing.assert_allclose(ft.load_scene(path).transform("k/lbr_iiwa_link_2").translation, [0, 0.3, 0.2],
                               atol=1e-15)
