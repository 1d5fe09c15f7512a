"""``frametree set FRAME --at T`` and ``rm FRAME --at T`` on copies of the turntable.

Poses after an edit are read back with ``load_scene`` and compared with angles worked by
hand (a keyframe of 30 degrees at t = 1 between 0 at t = 0 and 90 at t = 2: linear gives
15 degrees at t = 0.5 and 60 at t = 1.5); the text of every frame not edited stays byte
for byte; a refused edit leaves the file as it was, with one line naming the frame and
the flag that does it on purpose.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import frametree as ft

TURNTABLE = Path(__file__).resolve().parents[1] / "scenes" / "turntable.yaml"


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "frametree", *args], capture_output=True, text=True, timeout=120)


@pytest.fixture
def scene(tmp_path: Path) -> Path:
    path = tmp_path / "turntable.yaml"
    shutil.copy(TURNTABLE, path)
    return path


def angle_about_z(tree: ft.FrameTree, name: str, t: float) -> float:
    tf = tree.pose(name, relative_to=tree.parent(name), at=t)
    w, x, y, z = tf.rotation
    assert abs(x) < 1e-12 and abs(y) < 1e-12
    return math.degrees(2 * math.atan2(z, w))


def block(text: str, name: str) -> str:
    """The lines of frame ``name`` in the file (its key line to the next frame's)."""
    lines = text.splitlines(keepends=True)
    start = next(k for k, line in enumerate(lines) if line.startswith(f"  {name}:"))
    end = next((k for k in range(start + 1, len(lines)) if lines[k].startswith("  ") and
                not lines[k].startswith("    ") and lines[k].strip()), len(lines))
    return "".join(lines[start:end])


def test_set_at_adds_then_replaces_a_keyframe_keeping_the_other_frames_text(scene):
    before = scene.read_text()
    proc = run("set", "platter", "--scene", str(scene), "--at", "1", "--rotation", "{axis: [0, 0, 1], angle: 30}")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"{scene}: added the keyframe at t=1 of 'platter' (3 keyframes, t 0 to 2)\n"
    tree = ft.load_scene(scene)
    np.testing.assert_array_equal(tree.samples("platter")[0], [0.0, 1.0, 2.0])
    assert angle_about_z(tree, "platter", 1.0) == pytest.approx(30, abs=1e-9)
    assert angle_about_z(tree, "platter", 0.5) == pytest.approx(15, abs=1e-9)
    assert angle_about_z(tree, "platter", 1.5) == pytest.approx(60, abs=1e-9)
    after = scene.read_text()
    for name in ("stand", "cup", "marker_linear", "marker_sclerp"):
        assert block(after, name) == block(before, name)
    assert after.startswith(before[:before.index("frames:")])  # the header comments too

    # --translation alone keeps the rotation the frame has at that time
    proc = run("set", "platter", "--scene", str(scene), "--at", "2", "--translation", "0", "0", "0.1")
    assert proc.returncode == 0, proc.stderr
    assert "replaced the keyframe at t=2 of 'platter' (3 keyframes, t 0 to 2)" in proc.stdout
    tree = ft.load_scene(scene)
    assert angle_about_z(tree, "platter", 2.0) == pytest.approx(90, abs=1e-9)
    np.testing.assert_allclose(tree.pose("platter", relative_to="stand", at=2.0).translation, [0, 0, 0.1])
    np.testing.assert_allclose(tree.pose("platter", relative_to="stand", at=1.5).translation, [0, 0, 0.05])

    same = run("set", "platter", "--scene", str(scene), "--at", "1", "--rotation", "{axis: [0, 0, 1], angle: 30}")
    assert same.returncode == 0 and "unchanged" in same.stdout and "nothing written" in same.stdout


def test_rm_at_drops_one_keyframe(scene):
    assert run("set", "platter", "--scene", str(scene), "--at", "1", "--rotation", "{axis: [0, 0, 1], angle: 30}").returncode == 0
    proc = run("rm", "platter", "--scene", str(scene), "--at", "1")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"{scene}: removed the keyframe at t=1 of 'platter' (2 keyframes, t 0 to 2)\n"
    tree = ft.load_scene(scene)
    np.testing.assert_array_equal(tree.samples("platter")[0], [0.0, 2.0])
    assert angle_about_z(tree, "platter", 1.0) == pytest.approx(45, abs=1e-9)


@pytest.mark.parametrize(("args", "needles"), [
    (("set", "cup", "--scene", "{f}", "--at", "1", "--translation", "0.2", "0", "0"),
     ("frame 'cup' is static", "--moving")),
    (("set", "platter", "--scene", "{f}", "--rotation", "{{axis: [0, 0, 1], angle: 30}}"),
     ("frame 'platter' moves (2 keyframes, t 0 to 2)", "--at T", "--static")),
    (("rm", "platter", "--scene", "{f}", "--at", "1.5"), ("frame 'platter' has no keyframe at t=1.5",)),
    (("rm", "stand", "--scene", "{f}", "--at", "0"), ("frame 'stand' is static", "without --at")),
    (("set", "platter", "--scene", "{f}", "--at", "1", "--parent", "room", "--translation", "0", "0", "0"),
     ("frame 'platter'", "parent", "another call")),
])
def test_a_keyframe_edit_on_the_wrong_kind_of_frame_is_refused_leaving_the_file(scene, args, needles):
    before = scene.read_bytes()
    proc = run(*(a.format(f=scene) for a in args))
    assert proc.returncode == 4 and proc.stdout == "" and "Traceback" not in proc.stderr
    assert len(proc.stderr.splitlines()) == 1
    for needle in needles:
        assert needle in proc.stderr
    assert scene.read_bytes() == before


@pytest.mark.parametrize("args", [
    ("set", "platter", "--scene", "{f}", "--at", "1", "--static"),
    ("set", "cup", "--scene", "{f}", "--moving", "--translation", "0", "0", "0"),
    ("rm", "platter", "--scene", "{f}", "--at", "1", "--children", "delete"),
    ("set", "cup", "--scene", "{f}", "--interpolation", "step", "--translation", "0", "0", "0"),
])
def test_flags_that_cannot_go_together_are_usage_errors(scene, args):
    before = scene.read_bytes()
    proc = run(*(a.format(f=scene) for a in args))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert scene.read_bytes() == before


def test_moving_and_static_turn_a_frame_on_purpose_and_a_new_frame_can_start_moving(scene):
    proc = run("set", "cup", "--scene", str(scene), "--at", "1", "--translation", "0.2", "0", "0", "--moving")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"{scene}: 'cup' moves now (linear), with its keyframe at t=1\n"
    assert run("set", "cup", "--scene", str(scene), "--at", "3", "--translation", "0.4", "0", "0").returncode == 0
    tree = ft.load_scene(scene)
    np.testing.assert_allclose(tree.pose("cup", relative_to="platter", at=2.0).translation, [0.3, 0, 0])
    only = run("rm", "cup", "--scene", str(scene), "--at", "3")
    assert only.returncode == 0, only.stderr
    last = run("rm", "cup", "--scene", str(scene), "--at", "1")
    assert last.returncode == 4 and "only keyframe" in last.stderr and "--static" in last.stderr
    proc = run("set", "cup", "--scene", str(scene), "--static")
    assert proc.returncode == 0, proc.stderr
    assert "'cup' is static now; its keyframes (1 keyframe, at t=1) were dropped" in proc.stdout
    tree = ft.load_scene(scene)
    assert not tree.is_dynamic("cup")
    np.testing.assert_allclose(tree.pose("cup", relative_to="platter").translation, [0.2, 0, 0])

    proc = run("set", "lamp", "--scene", str(scene), "--parent", "room", "--at", "0", "--translation", "1", "0", "2")
    assert proc.returncode == 0, proc.stderr
    assert run("set", "lamp", "--scene", str(scene), "--at", "4", "--translation", "1", "0", "3").returncode == 0
    tree = ft.load_scene(scene)
    assert tree.interpolation("lamp") == "linear" and tree.time_range("lamp") == (0.0, 4.0)
    np.testing.assert_allclose(tree.pose("lamp", relative_to="room", at=1.0).translation, [1, 0, 2.25])


def test_interpolation_is_chosen_when_a_frame_starts_moving_and_kept_after(scene):
    """step holds each keyframe until the next (tf2 has no such mode; glTF's STEP): at t=1
    between (1, 0, 2) at 0 and (1, 0, 3) at 2 it is (1, 0, 2), where linear gives (1, 0, 2.5)."""
    proc = run("set", "lamp", "--scene", str(scene), "--parent", "room", "--at", "0", "--translation", "1", "0", "2",
               "--interpolation", "step")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"{scene}: added 'lamp', moving (step), with its keyframe at t=0\n"
    assert run("set", "lamp", "--scene", str(scene), "--at", "2", "--translation", "1", "0", "3",
               "--interpolation", "step").returncode == 0  # its own: allowed, changes nothing
    assert "interpolation: step" in block(scene.read_text(), "lamp")
    tree = ft.load_scene(scene)
    assert tree.interpolation("lamp") == "step"
    np.testing.assert_allclose(tree.pose("lamp", relative_to="room", at=1.0).translation, [1, 0, 2])

    proc = run("set", "cup", "--scene", str(scene), "--at", "0", "--translation", "0.3", "0", "0", "--moving",
               "--interpolation", "sclerp")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"{scene}: 'cup' moves now (sclerp), with its keyframe at t=0\n"
    assert ft.load_scene(scene).interpolation("cup") == "sclerp"

    before = scene.read_bytes()
    proc = run("set", "platter", "--scene", str(scene), "--at", "1", "--rotation", "{axis: [0, 0, 1], angle: 30}",
               "--interpolation", "sclerp")
    assert proc.returncode == 4 and "Traceback" not in proc.stderr and len(proc.stderr.splitlines()) == 1
    assert "'platter' moves with linear interpolation already" in proc.stderr and "interpolation:" in proc.stderr
    assert scene.read_bytes() == before
