"""Pose keyframes a half turn or more apart: the tree turns the way the file writes it.

``angle: 0`` then ``angle: 270`` about one axis is three quarters of a turn, not a quarter
back; ``angle: 360`` is a whole turn, not no motion. The oracles are scipy's rotations of
the angle at each time and positions worked out by hand (a point on a circle, a line);
refusals are located (FILE:LINE:COL) by the loader and by ``frametree check``; a save
writes what loads back the same; the fast reader hands such files to the careful one.
"""

from __future__ import annotations

import math
import subprocess
import sys

import httpx
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from service_helpers import ServiceProcess

import frametree as ft
from frametree import SceneError, SceneFile, dumps_scene, loads_scene, parse_samples
from frametree._scene._bulk import fast_frames
from frametree._scene._load import load_text

TIMES = np.linspace(0.0, 4.0, 33)


def scene(*keys: str, interpolation: str = "linear", unit: str = "deg") -> str:
    body = "".join(f"      - {k}\n" for k in keys)
    return (f"frametree: 1\nunits: {{angle: {unit}}}\nframes:\n  w: {{}}\n  m:\n    parent: w\n"
            f"    interpolation: {interpolation}\n    keyframes:\n{body}")


def rz(degrees: np.ndarray) -> np.ndarray:
    return Rotation.from_euler("z", np.asarray(degrees, dtype=float)[:, None], degrees=True).as_matrix()


def poses(tree: ft.FrameTree, times: np.ndarray = TIMES) -> tuple[np.ndarray, np.ndarray]:
    tf = tree.pose("m", relative_to="w", at=times)
    return tf.as_rotation_matrix(), tf.translation


@pytest.mark.parametrize("interpolation", ["linear", "sclerp"])
@pytest.mark.parametrize("end", [180, 270, 360, 720, -270])
def test_a_turn_about_one_axis_goes_the_way_the_angles_say(interpolation, end):
    tree = loads_scene(scene("{t: 0, rotation: {axis: [0, 0, 1], angle: 0}}",
                             f"{{t: 4, rotation: {{axis: [0, 0, 1], angle: {end}}}}}", interpolation=interpolation))
    rotations, translations = poses(tree)
    np.testing.assert_allclose(rotations, rz(end * TIMES / 4), atol=1e-12)
    np.testing.assert_allclose(translations, 0, atol=1e-12)
    # intermediate samples at most a quarter turn apart, at equal steps of time
    stamps = tree.samples("m")[0]
    assert len(stamps) == max(2, math.ceil(abs(end) / 90)) + 1 and stamps[0] == 0 and stamps[-1] == 4


def test_the_axis_written_the_other_way_and_radians():
    down = loads_scene(scene("{t: 0, rotation: {axis: [0, 0, 2], angle: 0}}",
                             "{t: 4, rotation: {axis: [0, 0, -1], angle: 270}}"))  # -270 about +z
    np.testing.assert_allclose(poses(down)[0], rz(-270 * TIMES / 4), atol=1e-12)
    radians = loads_scene(scene("{t: 0, rotation: {axis: [0, 0, 1], angle: 0}}",
                                f"{{t: 4, rotation: {{axis: [0, 0, 1], angle: {2 * math.pi!r}}}}}", unit="rad"))
    np.testing.assert_allclose(poses(radians)[0], rz(360 * TIMES / 4), atol=1e-12)
    bare = loads_scene(scene("{t: 0, translation: [0, 0, 0]}", "{t: 4, rotation: {axis: [0, 0, 1], angle: 360}}"))
    np.testing.assert_allclose(poses(bare)[0], rz(360 * TIMES / 4), atol=1e-12)  # no rotation is angle 0


def test_linear_moves_on_the_line_and_sclerp_on_the_screw():
    keys = ("{t: 0, translation: [1, 0, 0], rotation: {axis: [0, 0, 1], angle: 0}}",
            "{t: 4, translation: [0, -1, 0], rotation: {axis: [0, 0, 1], angle: 270}}")
    s = TIMES / 4
    angle = np.radians(270 * s)
    rotations, translations = poses(loads_scene(scene(*keys)))
    np.testing.assert_allclose(rotations, rz(270 * s), atol=1e-12)
    np.testing.assert_allclose(translations, np.c_[1 - s, -s, 0 * s], atol=1e-12)  # the straight line
    rotations, translations = poses(loads_scene(scene(*keys, interpolation="sclerp")))
    np.testing.assert_allclose(rotations, rz(270 * s), atol=1e-12)
    # a rigid body turning about the z axis through the origin: the origin on the unit circle
    np.testing.assert_allclose(translations, np.c_[np.cos(angle), np.sin(angle), 0 * s], atol=1e-12)
    # whole turns with a slide along the axis: a screw of pitch 2 per turn
    rotations, translations = poses(loads_scene(scene(
        "{t: 0, translation: [1, 0, 0], rotation: {axis: [0, 0, 1], angle: 0}}",
        "{t: 4, translation: [1, 0, 2], rotation: {axis: [0, 0, 1], angle: 360}}", interpolation="sclerp")))
    np.testing.assert_allclose(rotations, rz(360 * s), atol=1e-12)
    np.testing.assert_allclose(translations, np.c_[1 + 0 * s, 0 * s, 2 * s], atol=1e-12)


def test_sclerp_about_a_tilted_offset_axis_is_the_screw_worked_out_by_hand():
    u = np.array([1.0, 2.0, 2.0]) / 3.0  # the axis, through c, with a slide of h per keyframe span
    c, h, t0, a0, a1 = np.array([0.5, -1.0, 2.0]), 0.7, np.array([2.0, 1.0, -1.0]), 40.0, 340.0

    def at(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        turn = Rotation.from_rotvec(np.radians((a1 - a0) * s)[:, None] * u)
        return (Rotation.from_rotvec(np.radians(a0 + (a1 - a0) * s)[:, None] * u).as_matrix(),
                c + turn.apply(t0 - c) + h * s[:, None] * u)

    _, (t1,) = at(np.array([1.0]))
    axis = ", ".join(map(repr, u.tolist()))
    tree = loads_scene(scene(f"{{t: 0, translation: {t0.tolist()}, rotation: {{axis: [{axis}], angle: {a0}}}}}",
                             f"{{t: 4, translation: {t1.tolist()}, rotation: {{axis: [{axis}], angle: {a1}}}}}",
                             interpolation="sclerp"))
    rotations, translations = poses(tree)
    want_r, want_t = at(TIMES / 4)
    np.testing.assert_allclose(rotations, want_r, atol=1e-12)
    np.testing.assert_allclose(translations, want_t, atol=1e-12)


def test_one_euler_angle_changing_is_a_turn_about_one_axis():
    rpy = loads_scene(scene("{t: 0, rotation: {rpy: [10, 20, 0]}}", "{t: 4, rotation: {rpy: [10, 20, 300]}}"))
    want = Rotation.from_euler("xyz", np.c_[10 + 0 * TIMES, 20 + 0 * TIMES, 75 * TIMES], degrees=True)
    np.testing.assert_allclose(poses(rpy)[0], want.as_matrix(), atol=1e-12)
    euler = loads_scene(scene("{t: 0, rotation: {euler: [10, 0, 20], sequence: ZXY}}",
                              "{t: 4, rotation: {euler: [10, -200, 20], sequence: ZXY}}"))
    want = Rotation.from_euler("ZXY", np.c_[10 + 0 * TIMES, -50 * TIMES, 20 + 0 * TIMES], degrees=True)
    np.testing.assert_allclose(poses(euler)[0], want.as_matrix(), atol=1e-12)


def test_short_turns_step_and_quaternions_are_as_before():
    short = loads_scene(scene("{t: 0, rotation: {axis: [0, 0, 1], angle: 0}}",
                              "{t: 4, rotation: {axis: [0, 0, 1], angle: 170}}"))
    assert len(short.samples("m")[0]) == 2
    np.testing.assert_allclose(poses(short)[0], rz(170 * TIMES / 4), atol=1e-12)
    step = loads_scene(scene("{t: 0, rotation: {axis: [0, 0, 1], angle: 0}}",
                             "{t: 4, rotation: {axis: [0, 0, 1], angle: 270}}", interpolation="step"))
    assert len(step.samples("m")[0]) == 2
    np.testing.assert_allclose(poses(step, np.array([3.9]))[0][0], np.eye(3), atol=1e-12)
    # quaternions are orientations (q and -q alike): the shorter way, a quarter turn back
    quats = loads_scene(scene("{t: 0, rotation: {wxyz: [1, 0, 0, 0]}}",
                              f"{{t: 4, rotation: {{wxyz: [{math.cos(math.radians(135))!r}, 0, 0, "
                              f"{math.sin(math.radians(135))!r}]}}}}"))
    np.testing.assert_allclose(poses(quats)[0], rz(-90 * TIMES / 4), atol=1e-12)


REFUSED = {
    "two angles change": ("{t: 0, rotation: {rpy: [0, 0, 0]}}", "{t: 4, rotation: {rpy: [10, 0, 270]}}",
                          "linear", 10, 16, "not about one axis"),
    "different axes": ("{t: 0, rotation: {axis: [0, 0, 1], angle: 0}}",
                       "{t: 4, rotation: {axis: [1, 0, 0], angle: 270}}", "linear", 10, 16, "not about one axis"),
    "a quaternion then angles": ("{t: 0, rotation: {wxyz: [1, 0, 0, 0]}}",
                                 "{t: 4, rotation: {axis: [0, 0, 1], angle: 360}}", "linear", 10, 16,
                                 "not about one axis"),
    "sclerp whole turns across the axis": ("{t: 0, translation: [1, 0, 0], rotation: {axis: [0, 0, 1], angle: 0}}",
                                           "{t: 4, translation: [0, 0, 0], rotation: {axis: [0, 0, 1], angle: 360}}",
                                           "sclerp", 10, 40, "no screw does both"),
}


@pytest.mark.parametrize("case", REFUSED)
def test_what_cannot_be_honoured_is_refused_located_and_check_says_so(case, tmp_path):
    first, second, interpolation, line, column, why = REFUSED[case]
    text = scene(first, second, interpolation=interpolation)
    with pytest.raises(SceneError) as err:
        loads_scene(text, source="s.yaml")
    (problem,) = err.value.problems
    assert (problem.file, problem.line, problem.column, problem.frame) == ("s.yaml", line, column, "m")
    assert why in problem.message and ("intermediate keyframes" in problem.message)
    path = tmp_path / "s.yaml"
    path.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "frametree", "check", str(path)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 1 and f"s.yaml:{line}:{column}: frame 'm': keyframes[1]" in proc.stdout
    assert why in proc.stdout and "Traceback" not in proc.stdout + proc.stderr


LONG = scene("{t: 0, translation: [1, 0, 0], rotation: {axis: [0, 0, 1], angle: 0}}",
             "{t: 4, translation: [0, -1, 0], rotation: {axis: [0, 0, 1], angle: 270}}",
             "{t: 6, translation: [0, -1, 0], rotation: {axis: [0, 0, 1], angle: 630}}", interpolation="sclerp")


def test_saves_write_what_loads_back_the_same(tmp_path):
    tree = loads_scene(LONG)
    times = np.linspace(0, 6, 49)
    want = tree.pose("m", relative_to="w", at=times).as_matrix()
    path = tmp_path / "long.yaml"
    path.write_text(LONG)
    opened = SceneFile.open(path)
    opened.save()
    assert path.read_text() == LONG  # unchanged: the file's own text is kept
    text = dumps_scene(tree)  # the canonical form: every sample, a quaternion each
    again = loads_scene(text)
    np.testing.assert_array_equal(again.samples("m")[0], tree.samples("m")[0])
    np.testing.assert_allclose(again.pose("m", relative_to="w", at=times).as_matrix(), want, atol=1e-12)
    assert dumps_scene(again) == text
    opened.tree.add_frame("extra", "w")  # another frame changes: this one's text stays
    opened.save()
    assert LONG.split("frames:")[1] in path.read_text()
    np.testing.assert_allclose(ft.load_scene(path).pose("m", relative_to="w", at=times).as_matrix(), want,
                               atol=1e-12)


def test_the_fast_reader_adds_the_samples_the_careful_one_adds():
    assert fast_frames(LONG) is not None  # (keyframes take the fast path: tests/test_scene_fast_keyframes.py)
    (stamps, samples), (careful_stamps, careful_samples) = (
        load_text(LONG, "<t>", try_fast=fast).tree.samples("m") for fast in (True, False))
    assert len(stamps) > 2
    np.testing.assert_array_equal(stamps, careful_stamps)
    np.testing.assert_array_equal(samples.dual_quaternion, careful_samples.dual_quaternion)


def test_samples_a_half_turn_apart_as_written_are_refused():
    items = [{"frame": "m", "stamp": 0, "rotation": {"axis": [0, 0, 1], "angle": 0}},
             {"frame": "n", "stamp": 0.5, "rotation": {"axis": [0, 0, 1], "angle": 270}},
             {"frame": "m", "stamp": 1, "rotation": {"axis": [0, 0, 1], "angle": 270}}]
    with pytest.raises(SceneError) as err:
        parse_samples(items)
    (problem,) = err.value.problems
    assert problem.location == (2, "rotation") and "send samples less than a half turn apart" in problem.message
    assert parse_samples(items[:2])[0] == ["m", "n"]  # one each: nothing to turn between
    for first, second in ((({"rpy": [0, 0, 10]}), {"rpy": [0, 0, -175]}),
                          ({"euler": [10, 20, 0], "sequence": "XYZ"}, {"euler": [10, 20, 200], "sequence": "XYZ"}),
                          ({"wxyz": [1, 0, 0, 0]}, {"axis": [0, 0, 1], "angle": 360}),
                          ({"axis": [1, 0, 0], "angle": 0}, {"axis": [0, 1, 0], "angle": 190})):
        pair = [{"frame": "m", "stamp": 2, "rotation": second}, {"frame": "m", "stamp": 1, "rotation": first}]
        with pytest.raises(SceneError) as err:
            parse_samples(pair)
        assert [p.location for p in err.value.problems] == [(0, "rotation")], (first, second)
    assert len(parse_samples([{"frame": "m", "stamp": 1, "rotation": {"rpy": [0, 0, 10]}},
                              {"frame": "m", "stamp": 2, "rotation": {"rpy": [0, 0, -160]}}])[0]) == 2


def test_served_the_turn_is_the_files_and_a_mirror_agrees(tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text(LONG)
    times = [1.0, 2.0, 3.0, 5.0]
    want = loads_scene(LONG).pose("m", relative_to="w", at=np.array(times))
    with ServiceProcess(path) as srv, ft.Client(srv.url) as client:
        for k, at in enumerate(times):
            report = httpx.get(srv.url + "/pose", params={"frame": "m", "relative_to": "w", "at": at}).json()
            np.testing.assert_allclose(report["matrix"], want[k].as_matrix(), atol=1e-12)
        angle = np.radians(270 * 2 / 4)  # t=2: half of 270 degrees, on the unit circle
        np.testing.assert_allclose(want[1].translation, [math.cos(angle), math.sin(angle), 0], atol=1e-12)
        with client.mirror() as mirror:
            np.testing.assert_allclose(mirror.pose("m", relative_to="w", at=np.array(times)).as_matrix(),
                                       want.as_matrix(), atol=1e-12)
        reply = httpx.post(srv.url + "/samples", json={"declare": [{"frame": "live", "parent": "w"}], "samples": [
            {"frame": "live", "stamp": 0, "rotation": {"axis": [0, 0, 1], "angle": 0}},
            {"frame": "live", "stamp": 1, "rotation": {"axis": [0, 0, 1], "angle": 270}}]})
        assert reply.status_code == 422 and "half turn" in reply.text
        assert reply.json()["problems"][0]["location"] == ["samples", 1, "rotation"]


def test_several_frames_each_get_their_own_steps():
    text = ("frametree: 1\nframes:\n  w: {}\n"
            "  a:\n    parent: w\n    keyframes:\n"
            "      - {t: 0, rotation: {axis: [1, 0, 0], angle: 0}}\n"
            "      - {t: 1, rotation: {axis: [1, 0, 0], angle: 100}}\n"
            "      - {t: 3, rotation: {axis: [1, 0, 0], angle: 500}}\n"
            "  b:\n    parent: a\n    interpolation: sclerp\n    keyframes:\n"
            "      - {t: 0, rotation: {axis: [0, 1, 0], angle: 0}}\n"
            "      - {t: 3, rotation: {axis: [0, 1, 0], angle: -200}}\n")
    tree = loads_scene(text)
    times = np.linspace(0, 3, 25)
    angle_a = np.where(times <= 1, 100 * times, 100 + 200 * (times - 1))
    want_a = Rotation.from_rotvec(np.radians(angle_a)[:, None] * [1, 0, 0])
    want_b = want_a * Rotation.from_rotvec(np.radians(-200 * times / 3)[:, None] * [0, 1, 0])
    np.testing.assert_allclose(tree.pose("b", relative_to="w", at=times).as_rotation_matrix(), want_b.as_matrix(),
                               atol=1e-12)
    assert [len(tree.samples(f)[0]) for f in ("a", "b")] == [3 + 4, 2 + 2]
