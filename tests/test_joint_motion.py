"""Moving joints: stamped joint positions, interpolated in joint space.

The oracle is plain 4x4 matrices: ``origin @ Rz(theta)`` (or ``@ T(axis * d)``) with
``theta`` interpolated by ``np.interp``, never the code under test.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import frametree as ft
from frametree import FrameTree, Joint, Mimic, Transform

SCENES = Path(__file__).resolve().parent.parent / "scenes"


def rot(axis, angle: float) -> np.ndarray:
    """A 4x4 turn of ``angle`` about ``axis`` (Rodrigues)."""
    u = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    m = np.eye(4)
    m[:3, :3] = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    return m


def shift(v) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = v
    return m


ORIGIN = shift([0.2, -0.1, 0.5]) @ rot([1, 1, 0], 0.4)
ORIGIN_TF = Transform.from_matrix(ORIGIN)


def swing_tree(kind: str = "continuous", axis=(0, 0, 1), limits=None) -> FrameTree:
    tree = FrameTree()
    tree.add_frame("base")
    tree.add_frame("link", "base", ORIGIN_TF, joint=Joint(kind, axis=axis, limits=limits, name="j"))
    tree.add_frame("tool", "link", Transform.from_translation([0.3, 0.0, 0.0]))
    tree.make_dynamic("link")
    return tree


def test_revolute_oracle_at_mid_times() -> None:
    tree = swing_tree()
    stamps = np.array([0.0, 1.0, 2.5, 4.0])
    thetas = np.array([0.0, 0.8, -0.4, 2.0])
    tree.set_joint_positions({"j": thetas}, stamp=stamps)
    times = np.linspace(-0.0, 4.0, 23)
    got = tree.pose("tool", relative_to="base", at=times).as_matrix()
    for t, m in zip(times, got):
        want = ORIGIN @ rot([0, 0, 1], np.interp(t, stamps, thetas)) @ shift([0.3, 0, 0])
        np.testing.assert_allclose(m, want, atol=1e-12)
    one = tree.pose("tool", relative_to="base", at=1.7).as_matrix()
    np.testing.assert_allclose(one, ORIGIN @ rot([0, 0, 1], np.interp(1.7, stamps, thetas)) @ shift([0.3, 0, 0]),
                               atol=1e-12)
    positions = tree.joint_positions(at=times)["j"]
    np.testing.assert_allclose(positions, np.interp(times, stamps, thetas), atol=1e-15)
    assert tree.joint_positions(at=2.5) == {"j": -0.4}


def test_the_long_way_round() -> None:
    """0 -> 270 deg: half way the joint is at 135 deg, where interpolating the edges says -45."""
    tree = swing_tree()
    tree.set_joint_positions({"j": [0.0, np.radians(270)]}, stamp=[0.0, 2.0])
    mid = tree.pose("link", relative_to="base", at=1.0).as_matrix()
    np.testing.assert_allclose(mid, ORIGIN @ rot([0, 0, 1], np.radians(135)), atol=1e-12)
    short = ORIGIN @ rot([0, 0, 1], np.radians(-45))
    assert not np.allclose(mid, short, atol=1e-3)
    # the same samples held as poses go the short way: that is what the joint history avoids
    other = FrameTree()
    other.add_frame("base")
    other.add_frame("link", "base", stamp=[0.0, 2.0],
                    transform=Transform.from_matrix(np.array([ORIGIN, ORIGIN @ rot([0, 0, 1], np.radians(270))])))
    np.testing.assert_allclose(other.pose("link", relative_to="base", at=1.0).as_matrix(), short, atol=1e-9)


def test_prismatic_and_step() -> None:
    tree = FrameTree()
    tree.add_frame("base")
    tree.add_frame("slide", "base", ORIGIN_TF, joint=Joint("prismatic", axis=[1, 2, 0], limits=(0.0, 1.0)))
    tree.make_dynamic("slide")
    tree.set_joint_positions({"slide": np.array([0.0, 1.0, 0.25])}, stamp=np.array([0.0, 1.0, 3.0]))
    u = np.array([1, 2, 0]) / np.sqrt(5)
    for t in (0.0, 0.3, 1.0, 2.2, 3.0):
        d = np.interp(t, [0, 1, 3], [0, 1, 0.25])
        np.testing.assert_allclose(tree.pose("slide", relative_to="base", at=t).as_matrix(),
                                   ORIGIN @ shift(d * u), atol=1e-12)
    stepped = swing_tree()
    stepped.make_static("link")
    stepped.make_dynamic("link", interpolation="step")
    stepped.set_joint_positions({"j": [0.0, 1.0]}, stamp=[0.0, 1.0])
    assert stepped.interpolation("link") == "step"
    assert stepped.joint_positions(at=[0.0, 0.99, 1.0])["j"].tolist() == [0.0, 0.0, 1.0]


def test_mimic_follows_at_every_time() -> None:
    tree = swing_tree()
    tree.add_frame("finger", "link", Transform.from_translation([0.1, 0, 0]),
                   joint=Joint("continuous", axis=[0, 1, 0], mimic=Mimic("j", -0.5, 0.25)))
    assert tree.is_dynamic("finger")  # made after: follows its moving leader
    stamps, thetas = np.array([0.0, 2.0, 3.0]), np.array([0.0, 3.0, 1.0])
    tree.set_joint_positions({"j": thetas}, stamp=stamps)
    for t in (0.5, 1.9, 2.6):
        theta = np.interp(t, stamps, thetas)
        want = ORIGIN @ rot([0, 0, 1], theta) @ shift([0.1, 0, 0]) @ rot([0, 1, 0], -0.5 * theta + 0.25)
        np.testing.assert_allclose(tree.pose("finger", relative_to="base", at=t).as_matrix(), want, atol=1e-12)
    assert tree.joint_positions(at=1.0)["finger"] == pytest.approx(-0.5 * 1.5 + 0.25)
    with pytest.raises(ft.FrameTreeError, match="mimics 'j'"):
        tree.set_joint_positions({"finger": 1.0}, stamp=4.0)
    with pytest.raises(ft.FrameTreeError, match="make that one static"):
        tree.make_static("finger")
    tree.make_static("link")
    assert not tree.is_dynamic("finger")
    assert tree.joint_positions() == pytest.approx({"j": 1.0, "finger": -0.25})


def test_mimic_made_before_moving() -> None:
    tree = FrameTree()
    tree.add_frame("base")
    tree.add_frame("a", "base", joint=Joint("continuous", axis=[0, 0, 1]))
    tree.add_frame("b", "a", joint=Joint("continuous", axis=[0, 0, 1], mimic=Mimic("a", 2.0)))
    with pytest.raises(ft.FrameTreeError, match="make that one dynamic"):
        tree.make_dynamic("b")
    tree.make_dynamic("a", stamp=0.0)
    assert tree.is_dynamic("b") and tree.time_range("b") == (0.0, 0.0)
    tree.set_joint_positions({"a": 1.0}, stamp=2.0)
    np.testing.assert_allclose(tree.pose("b", relative_to="base", at=1.0).as_matrix(), rot([0, 0, 1], 1.5),
                               atol=1e-12)


def test_refusals_name_the_joint_and_the_call() -> None:
    tree = swing_tree(kind="revolute", limits=(-1.0, 1.0))
    with pytest.raises(ft.FrameTreeError, match=r"joint 'j' is moving: .*stamp=t.*make_static\('link'\)"):
        tree.set_joint_positions({"j": 0.5})
    static = FrameTree()
    static.add_frame("base")
    static.add_frame("link", "base", joint=Joint("revolute", limits=(-1, 1), name="j"))
    with pytest.raises(ft.FrameTreeError, match=r"joint 'j' is static: .*make_dynamic\('link'\)"):
        static.set_joint_positions({"j": 0.5}, stamp=1.0)
    with pytest.raises(ft.FrameTreeError, match=r"within \[-1.0, 1.0\].*got 1.5.*clamp=True"):
        tree.set_joint_positions({"j": [0.0, 1.5]}, stamp=[0.0, 1.0])
    assert tree.time_range("link") is None  # all or nothing
    tree.set_joint_positions({"j": [0.0, 1.5, -3.0]}, stamp=[0.0, 1.0, 2.0], clamp=True)
    assert tree.joint_positions(at=[1.0, 2.0])["j"].tolist() == [1.0, -1.0]
    with pytest.raises(ft.FrameTreeError, match="expected 2 finite numbers"):
        tree.set_joint_positions({"j": [0.0]}, stamp=[3.0, 4.0])
    with pytest.raises(ft.FrameTreeError, match="holds at every time"):
        tree.set_transform("link", ORIGIN_TF, stamp=1.0)
    with pytest.raises(ft.FrameTreeError, match="make it static first"):
        tree.set_joint("link", None)
    with pytest.raises(ft.FrameTreeError, match="has a fixed joint"):
        fixed = FrameTree()
        fixed.add_frame("base")
        fixed.add_frame("plate", "base", joint=Joint("fixed"))
        fixed.make_dynamic("plate")


def test_extrapolation_latest_time_window_and_six_argument_lookup() -> None:
    tree = swing_tree()
    with pytest.raises(ft.ExtrapolationError):
        tree.pose("tool", relative_to="base")  # no samples yet
    tree.set_joint_positions({"j": [0.0, 1.0]}, stamp=[10.0, 12.0])
    with pytest.raises(ft.ExtrapolationError, match="after its last sample"):
        tree.pose("tool", relative_to="base", at=12.5)
    with pytest.raises(ft.ExtrapolationError, match="before"):
        tree.joint_positions(at=9.0)
    assert tree.latest_time("tool", relative_to="base") == 12.0
    np.testing.assert_allclose(tree.pose("tool", relative_to="base").as_matrix(),
                               ORIGIN @ rot([0, 0, 1], 1.0) @ shift([0.3, 0, 0]), atol=1e-12)
    tree.extrapolation = 1.0
    np.testing.assert_allclose(tree.pose("link", relative_to="base", at=12.5).as_matrix(),
                               ORIGIN @ rot([0, 0, 1], 1.0), atol=1e-12)
    # tf2's time travel: the tool at t=10 through base (not moving), seen from the link at t=12
    got = tree.pose("tool", relative_to="link", at=12.0, source_at=10.0, fixed="base").as_matrix()
    want = np.linalg.inv(ORIGIN @ rot([0, 0, 1], 1.0)) @ ORIGIN @ shift([0.3, 0, 0])
    np.testing.assert_allclose(got, want, atol=1e-12)
    both = tree.poses(["tool", "link"], relative_to="base", at=[10.0, 11.0])
    np.testing.assert_allclose(both[0][1].as_matrix(), ORIGIN @ rot([0, 0, 1], 0.5) @ shift([0.3, 0, 0]),
                               atol=1e-12)
    windowed = FrameTree(history=1.0)
    windowed.add_frame("base")
    windowed.add_frame("link", "base", joint=Joint("continuous", axis=[0, 0, 1], name="j"))
    windowed.make_dynamic("link")
    windowed.set_joint_positions({"j": [0.0, 1.0, 2.0]}, stamp=[0.0, 1.0, 2.0])
    assert windowed.time_range("link") == (1.0, 2.0)
    with pytest.raises(ft.FrameTreeError, match="older than the history window"):
        windowed.set_joint_positions({"j": 0.0}, stamp=0.5)


def test_origin_changes_and_copies() -> None:
    tree = swing_tree()
    tree.set_joint_positions({"j": [0.0, 2.0]}, stamp=[0.0, 1.0])
    copy = tree.copy()
    tree.set_transform("link", Transform.identity())  # the origin, at every time
    np.testing.assert_allclose(tree.pose("link", relative_to="base", at=0.5).as_matrix(), rot([0, 0, 1], 1.0),
                               atol=1e-12)
    np.testing.assert_allclose(copy.pose("link", relative_to="base", at=0.5).as_matrix(),
                               ORIGIN @ rot([0, 0, 1], 1.0), atol=1e-12)
    stamps, edges = tree.samples("link")
    np.testing.assert_allclose(edges.as_matrix(), [np.eye(4), rot([0, 0, 1], 2.0)], atol=1e-12)
    assert stamps.tolist() == [0.0, 1.0]
    copy.set_joint_positions({"j": 3.0}, stamp=2.0)
    assert tree.time_range("link") == (0.0, 1.0)


def test_urdf_robot_with_stamped_joint_states() -> None:
    tree = ft.load_urdf(SCENES / "two_link_arm.urdf")
    tree.make_dynamic("upper_arm")
    tree.make_dynamic("forearm")
    stamps = np.array([0.0, 0.1, 0.2])
    shoulder, elbow = np.array([0.0, 1.2, 2.8]), np.array([0.5, -0.5, -2.4])
    tree.set_joint_positions({"shoulder": shoulder, "elbow": elbow}, stamp=stamps)
    times = np.array([0.05, 0.125, 0.17])
    got = tree.pose("flange", relative_to="base", at=times).as_matrix()
    for t, m in zip(times, got):
        want = shift([0, 0, 0.1]) @ rot([0, 0, 1], np.interp(t, stamps, shoulder)) @ shift([0.5, 0, 0]) \
            @ rot([0, 0, 1], np.interp(t, stamps, elbow)) @ shift([0.3, 0, 0])
        np.testing.assert_allclose(m, want, atol=1e-12)
    with pytest.raises(ft.FrameTreeError, match="within"):
        tree.set_joint_positions({"shoulder": [3.0], "elbow": [0.0]}, stamp=[0.3])


# ---------------------------------------------------------------- scene files
SWING = """\
frametree: 1
units: {angle: deg, length: m}
frames:
  base: {}
  # the arm swings the long way, as the joint did
  arm:
    parent: base
    translation: [0, 0, 1]
    keyframes:
      - {t: 0, position: 0}
      - {t: 2, position: 270}    # three quarters round
    joint: {type: revolute, axis: [0, 0, 1], limits: [-10, 300], name: shoulder}
  finger:
    parent: arm
    translation: [0.1, 0, 0]
    joint: {type: continuous, axis: [0, 1, 0], mimic: {joint: shoulder, multiplier: 0.5}}
  hand: {parent: arm, translation: [1, 0, 0]}
"""


def test_scene_keyframes_of_positions_load_and_interpolate() -> None:
    tree = ft.loads_scene(SWING)
    assert tree.is_dynamic("arm") and tree.is_dynamic("finger") and tree.interpolation("arm") == "linear"
    for t in (0.0, 0.5, 1.0, 1.7, 2.0):
        theta = np.radians(np.interp(t, [0, 2], [0, 270]))
        np.testing.assert_allclose(tree.pose("hand", relative_to="base", at=t).as_matrix(),
                                   shift([0, 0, 1]) @ rot([0, 0, 1], theta) @ shift([1, 0, 0]), atol=1e-12)
        np.testing.assert_allclose(tree.pose("finger", relative_to="base", at=t).as_matrix(),
                                   shift([0, 0, 1]) @ rot([0, 0, 1], theta) @ shift([0.1, 0, 0])
                                   @ rot([0, 1, 0], theta / 2), atol=1e-12)
    radians = ft.loads_scene(SWING.replace("angle: deg", "angle: rad").replace("position: 270", "position: 4.5")
                             .replace("limits: [-10, 300]", "limits: [-1, 5]"))
    assert radians.joint_positions(at=1.0)["shoulder"] == pytest.approx(2.25)


def test_scene_joint_keyframes_round_trip() -> None:
    tree = ft.loads_scene(SWING)
    text = ft.dumps_scene(tree)
    assert "- {t: 2.0, position: 270.0}" in text and "mimic" in text
    back = ft.loads_scene(text)
    stamps, positions = back.joint_samples("arm")
    np.testing.assert_array_equal(stamps, [0.0, 2.0])
    np.testing.assert_allclose(positions, [0.0, np.radians(270)], atol=1e-15)
    times = np.linspace(0, 2, 9)
    got = back.poses(["hand", "finger"], relative_to="base", at=times)
    want = tree.poses(["hand", "finger"], relative_to="base", at=times)
    for g, w in zip(got, want):
        np.testing.assert_allclose(g.as_matrix(), w.as_matrix(), atol=1e-12)
    built = FrameTree()  # built in code, step, no samples on one joint yet
    built.add_frame("base")
    built.add_frame("slide", "base", ORIGIN_TF, joint=Joint("prismatic", axis=[1, 0, 0], limits=(0, 2)))
    built.add_frame("idle", "base", joint=Joint("continuous", axis=[0, 0, 1]))
    built.make_dynamic("slide", interpolation="step")
    built.make_dynamic("idle")
    built.set_joint_positions({"slide": [0.5, 1.5]}, stamp=[1.0, 3.0])
    again = ft.loads_scene(ft.dumps_scene(built))
    assert again.interpolation("slide") == "step" and again.time_range("idle") is None
    with pytest.raises(ft.ExtrapolationError, match="set_joint_positions"):
        again.joint_positions(at=1.0)  # 'idle' has no samples yet
    again.set_joint_positions({"idle": 0.0}, stamp=0.0)
    again.extrapolation = 5.0
    assert again.joint_positions(at=[1.0, 2.9, 3.0])["slide"].tolist() == [0.5, 0.5, 1.5]
    np.testing.assert_allclose(again.joint_origin("slide").as_matrix(), ORIGIN, atol=1e-12)


def test_scene_joint_keyframes_save_keeps_the_text(tmp_path: Path) -> None:
    path = tmp_path / "swing.yaml"
    path.write_text(SWING)
    sf = ft.SceneFile.open(path)
    sf.save()
    assert path.read_text() == SWING  # no change: byte for byte
    sf.tree.set_transform("hand", Transform.from_translation([2, 0, 0]))
    sf.save()
    assert "# three quarters round" in path.read_text()  # the moving joint was not rewritten
    sf.tree.set_joint_positions({"shoulder": np.radians(90)}, stamp=3.0)
    sf.save()
    text = path.read_text()
    assert "# the arm swings the long way" in text and "- {t: 3.0, position: 90.0}" in text
    again = ft.load_scene(path)
    assert again.joint_positions(at=2.5)["shoulder"] == pytest.approx(np.radians(180))
    assert again.pose("hand", relative_to="base", at=1.0).approx_equal(
        sf.tree.pose("hand", relative_to="base", at=1.0), atol=1e-12)


def test_json_schema_takes_joint_keyframes() -> None:
    jsonschema = pytest.importorskip("jsonschema")
    from ruamel.yaml import YAML

    schema = ft.scene_json_schema()
    yaml = YAML(typ="safe")
    jsonschema.validate(yaml.load(SWING), schema)
    for bad in (SWING.replace("{t: 0, position: 0}", "{t: 0, translation: [0, 0, 0]}"),  # a pose on a joint
                SWING.replace("  hand: {parent: arm, translation: [1, 0, 0]}",
                              "  hand: {parent: arm, keyframes: [{t: 0, position: 1}]}"),  # no joint
                SWING.replace("    keyframes:\n", "    interpolation: sclerp\n    keyframes:\n")):
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(yaml.load(bad), schema)


def test_remove_sample_drops_a_joint_position_and_its_followers() -> None:
    tree = swing_tree()
    tree.add_frame("finger", "link", Transform.from_translation([0.1, 0, 0]),
                   joint=Joint("continuous", axis=[0, 1, 0], mimic=Mimic("j", -0.5, 0.25)))
    stamps, thetas = np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.0, 2.5, 3.0, 1.0])
    tree.set_joint_positions({"j": thetas}, stamp=stamps)
    with pytest.raises(ft.FrameTreeError, match="mimics 'j'.*drop the sample there"):
        tree.remove_sample("finger", 1.0)
    tree.remove_sample("link", 1.0)
    tree.remove_sample("link", 3.0)  # the newest: the present position is the one before
    kept_stamps, kept = np.array([0.0, 2.0]), np.array([0.0, 3.0])
    for frame in ("link", "finger"):
        np.testing.assert_array_equal(tree.joint_samples(frame)[0], kept_stamps)
    assert tree.joint_positions() == pytest.approx({"j": 3.0, "finger": -1.25})
    for t in (0.5, 1.0, 1.5):  # between 0 and 3 rad in joint space, the long way as the joint went
        theta = np.interp(t, kept_stamps, kept)
        want = ORIGIN @ rot([0, 0, 1], theta) @ shift([0.1, 0, 0]) @ rot([0, 1, 0], -0.5 * theta + 0.25)
        np.testing.assert_allclose(tree.pose("finger", relative_to="base", at=t).as_matrix(), want, atol=1e-12)
    np.testing.assert_allclose(tree.pose("tool", relative_to="base").as_matrix(),
                               ORIGIN @ rot([0, 0, 1], 3.0) @ shift([0.3, 0, 0]), atol=1e-12)
    with pytest.raises(ft.FrameTreeError, match="no sample at t=1"):
        tree.remove_sample("link", 1.0)
    tree.remove_sample("link", 0.0)
    with pytest.raises(ft.FrameTreeError, match="only sample"):
        tree.remove_sample("link", 2.0)


def test_rm_at_drops_a_joint_keyframe_from_the_file(tmp_path: Path) -> None:
    import subprocess
    import sys

    path = tmp_path / "swing.yaml"
    path.write_text(SWING.replace("      - {t: 2, position: 270}", "      - {t: 1, position: 90}\n"
                                  "      - {t: 2, position: 270}"))
    proc = subprocess.run([sys.executable, "-m", "frametree", "rm", str(path), "arm", "--at", "1"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"{path}: removed the keyframe at t=1 of 'arm' (2 keyframes, t 0 to 2)\n"
    text = path.read_text()
    assert text.endswith(SWING[SWING.index("  finger:"):])  # the frames not edited, byte for byte
    assert "- {t: 2.0, position: 270.0}" in text and "t: 1" not in text
    stamps, positions = ft.load_scene(path).joint_samples("arm")
    np.testing.assert_array_equal(stamps, [0.0, 2.0])
    np.testing.assert_allclose(positions, np.radians([0, 270]), atol=1e-15)
