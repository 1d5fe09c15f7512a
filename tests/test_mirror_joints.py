"""Mirrors replicate joints as joints, against a real service on loopback.

A moving joint swung 0 -> 270 degrees in 2 s is at 135 degrees at t = 1 (the way the
joint went); edge samples interpolated between would say -45. The mirror must answer
as the service does, from the snapshot (JSON and packed) and after every change that
reaches it: a reload after the file's keyframes or joints are edited, ``PUT /joints``,
``PUT /frames`` on a joint frame. The oracle is plain 4x4 matrices with the angle from
``np.interp``, never the code under test.
"""

from __future__ import annotations

import json
import re

import httpx
import numpy as np
import pytest
from service_helpers import ServiceProcess, wait_until
from test_joint_motion import SWING, rot, shift  # SWING: base, arm (shoulder, 0 -> 270 deg), finger, hand

import frametree as ft
from frametree._mirror import _tree_of

SCENE = SWING + """\
  wrist:
    parent: hand
    translation: [0.2, 0, 0]
    joint: {type: revolute, axis: [1, 0, 0], position: 10, limits: [-90, 90], name: twist}
  thumb:
    parent: wrist
    translation: [0, 0.05, 0]
    joint: {type: continuous, axis: [0, 0, 1], mimic: {joint: twist, multiplier: 2, offset: 5}}
"""
TIMES = (0.25, 1.0, 1.7)


def turn(axis, degrees: float) -> np.ndarray:
    """A 4x4 turn of ``degrees`` about ``axis``."""
    return rot(axis, np.radians(degrees))


def oracle(t: float, keys: list[tuple[float, float]], twist: float = 10.0) -> dict[str, np.ndarray]:
    """Each frame's pose in ``base`` at ``t``: the shoulder at ``np.interp`` of the ``(t, degrees)``
    keyframes, the finger at half of it, the thumb at twice the twist plus 5 degrees."""
    theta = np.interp(t, [k[0] for k in keys], [k[1] for k in keys])
    arm = shift([0, 0, 1]) @ turn([0, 0, 1], theta)
    hand = arm @ shift([1, 0, 0])
    wrist = hand @ shift([0.2, 0, 0]) @ turn([1, 0, 0], twist)
    return {"arm": arm, "hand": hand, "finger": arm @ shift([0.1, 0, 0]) @ turn([0, 1, 0], theta / 2),
            "wrist": wrist, "thumb": wrist @ shift([0, 0.05, 0]) @ turn([0, 0, 1], 2 * twist + 5)}


@pytest.fixture
def served(tmp_path):
    path = tmp_path / "swing.yaml"
    path.write_text(SCENE)
    with ServiceProcess(path) as srv, ft.Client(srv.url) as client:
        yield srv, client


def _served_pose(srv: ServiceProcess, frame: str, t: float) -> np.ndarray:
    reply = httpx.get(srv.url + "/pose", params={"frame": frame, "relative_to": "base", "at": repr(t)}, timeout=30)
    assert reply.status_code == 200, reply.text
    return np.asarray(reply.json()["matrix"], dtype=float)


def _check(srv: ServiceProcess, replica, keys: list[tuple[float, float]], twist: float = 10.0) -> None:
    """``replica`` (a mirror or a tree), the service and the oracle agree to 1e-12."""
    for t in TIMES:
        want = oracle(t, keys, twist)
        for frame, matrix in want.items():
            got = replica.pose(frame, relative_to="base", at=t).as_matrix()
            np.testing.assert_allclose(got, matrix, atol=1e-12, err_msg=f"{frame} at t={t}")
            np.testing.assert_allclose(_served_pose(srv, frame, t), matrix, atol=1e-12, err_msg=f"{frame} at t={t}")


def _file_positions(srv: ServiceProcess) -> tuple[np.ndarray, np.ndarray]:
    return ft.load_scene(srv.scene).joint_samples("arm")


def _seq_when(client: ft.Client, done) -> int:
    """The service's ``seq`` once its snapshot satisfies ``done`` (a file reload is not instant)."""
    return wait_until(lambda: (lambda snap: done(snap) and snap["seq"])(client.snapshot()), timeout=15)


def _item(snap: dict, name: str) -> dict:
    return next(f for f in snap["frames"] if f["name"] == name)


def test_the_snapshot_carries_joints_and_positions(served):
    srv, client = served
    snap = client.snapshot()
    arm = _item(snap, "arm")
    assert arm["interpolation"] == "linear" and "dual_quaternions" not in arm
    assert arm["stamps"] == [0.0, 2.0]
    np.testing.assert_allclose(arm["positions"], np.radians([0, 270]), atol=1e-15)
    assert arm["joint"]["type"] == "revolute" and arm["joint"]["name"] == "shoulder"
    np.testing.assert_allclose(arm["joint"]["limits"], np.radians([-10, 300]), atol=1e-15)
    finger = _item(snap, "finger")
    assert finger["joint"]["mimic"] == {"joint": "shoulder", "multiplier": 0.5, "offset": 0.0}
    assert finger["interpolation"] == "linear" and "positions" not in finger  # it follows its leader
    wrist = _item(snap, "wrist")
    assert wrist["joint"]["position"] == pytest.approx(np.radians(10)) and "dual_quaternion" in wrist  # (old readers)
    packed = httpx.get(srv.url + "/snapshot", params={"samples": "packed"}, timeout=30).json()
    assert set(_item(packed, "arm")) == {"name", "parent", "joint", "interpolation", "packed_positions"}
    print("\nsnapshot bytes of the moving joint 'arm' (2 keyframes): json",
          len(json.dumps(arm, separators=(",", ":"))), "packed",
          len(json.dumps(_item(packed, "arm"), separators=(",", ":"))))


def test_a_mirror_swings_the_long_way_as_the_service_does(served):
    srv, client = served
    keys = [(0, 0), (2, 270)]
    _check(srv, _tree_of(client.snapshot()), keys)  # the JSON snapshot
    with client.mirror() as mirror:  # the packed one
        _check(srv, mirror, keys)
        # not the short way: at t = 1 the hand is at 135 degrees, not -45
        hand = mirror.pose("hand", relative_to="base", at=1.0).as_matrix()
        assert not np.allclose(hand, shift([0, 0, 1]) @ turn([0, 0, 1], -45) @ shift([1, 0, 0]), atol=1e-3)
        tree = mirror.tree()
        stamps, positions = tree.joint_samples("arm")
        want_stamps, want_positions = _file_positions(srv)
        np.testing.assert_array_equal(stamps, want_stamps)
        np.testing.assert_array_equal(positions, want_positions)
        np.testing.assert_array_equal(tree.joint_samples("finger")[1], 0.5 * want_positions)
        assert tree.joint("arm") == ft.load_scene(srv.scene).joint("arm")
        assert tree.joint("thumb").mimic == ft.Mimic("twist", 2.0, np.radians(5))
        assert mirror.snapshots == 1


def test_a_mirror_follows_keyframes_edited_in_the_file(served):
    srv, client = served
    with client.mirror() as mirror:
        edited = SCENE.replace("      - {t: 2, position: 270}", "      - {t: 1.5, position: 120}\n"
                               "      - {t: 2, position: 300}")
        srv.scene.write_text(edited)
        seq = _seq_when(client, lambda snap: len(_item(snap, "arm")["stamps"]) == 3)
        assert mirror.wait(seq, timeout=15)
        keys = [(0, 0), (1.5, 120), (2, 300)]
        _check(srv, mirror, keys)
        _check(srv, _tree_of(client.snapshot()), keys)
        stamps, positions = mirror.tree().joint_samples("arm")
        want_stamps, want_positions = _file_positions(srv)
        np.testing.assert_array_equal(stamps, want_stamps)
        np.testing.assert_array_equal(positions, want_positions)
        # the same edges, not the same swing: 300 -> -60 degrees at t = 2 turns the other way
        srv.scene.write_text(edited.replace("position: 300}", "position: -60}").replace("position: 120}", "position: -10}")
                             .replace("limits: [-10, 300]", "limits: [-90, 300]"))
        seq = _seq_when(client, lambda snap: _item(snap, "arm")["positions"][-1] < 0)
        assert mirror.wait(seq, timeout=15)
        _check(srv, mirror, [(0, 0), (1.5, -10), (2, -60)])


def test_static_joints_moved_or_edited_reach_the_mirror_as_joints(served):
    srv, client = served
    keys = [(0, 0), (2, 270)]
    with client.mirror() as mirror:
        client.set_joints({"twist": 30})  # PUT /joints: the wrist and the thumb that mimics it
        seq = client.snapshot()["seq"]
        assert mirror.wait(seq, timeout=15)
        _check(srv, mirror, keys, twist=30)
        assert mirror.tree().joint("wrist").position == pytest.approx(np.radians(30))
        assert mirror.snapshots == 1  # applied as a joint change, no snapshot read again
        # PUT /frames on a joint frame moves its origin; the joint stays where it is
        client.set_frame("wrist", parent="hand", translation=[0.2, 0, 0.5])
        assert mirror.wait(client.snapshot()["seq"], timeout=15)
        np.testing.assert_allclose(mirror.pose("thumb", relative_to="base", at=1.0).as_matrix(),
                                   oracle(1.0, keys)["hand"] @ shift([0.2, 0, 0.5]) @ turn([1, 0, 0], 30)
                                   @ shift([0, 0.05, 0]) @ turn([0, 0, 1], 65), atol=1e-12)
        assert mirror.snapshots == 1
        # a file edit of the joint alone (its name and limits: the same edges) reaches it too
        text, n = re.subn(r"limits: \[-90(\.0)?, 90(\.0)?\], name: twist", "limits: [-45, 45], name: roll",
                          srv.scene.read_text())
        assert n == 1
        srv.scene.write_text(text.replace("mimic: {joint: twist,", "mimic: {joint: roll,"))
        seq = _seq_when(client, lambda snap: _item(snap, "wrist")["joint"]["name"] == "roll")
        assert mirror.wait(seq, timeout=15)
        tree, served_tree = mirror.tree(), ft.load_scene(srv.scene)
        for frame in ("wrist", "thumb"):
            assert tree.joint(frame) == served_tree.joint(frame), frame
            np.testing.assert_allclose(tree.pose(frame, relative_to="base", at=1.7).as_matrix(),
                                       _served_pose(srv, frame, 1.7), atol=1e-12)
        assert tree.joints()["roll"] == "wrist"
        assert mirror.snapshots == 1  # static joints' events are applied, not read again


def test_a_moving_joints_event_has_the_mirror_read_the_snapshot(served):
    """A frame event does not carry a moving frame's samples, so the mirror reads the
    snapshot again on one (the reload of an edited keyframe here)."""
    srv, client = served
    with client.mirror() as mirror:
        before = client.snapshot()
        srv.scene.write_text(SCENE.replace("position: 270}", "position: 200}"))
        seq = _seq_when(client, lambda snap: _item(snap, "arm")["positions"][-1] < 4)
        assert seq - before["seq"] == 3  # arm, finger (its follower, its text unchanged), reloaded
        with client.events(timeout=15, last_event_id=f"{before['instance']}-{before['seq']}") as events:
            seen = [next(events) for _ in range(3)]  # kept by the service: no wait
        assert [(e.kind, e.frame) for e in seen] == [("replaced", "arm"), ("replaced", "finger"), ("reloaded", None)]
        assert seen[0].data["joint"]["name"] == "shoulder" and seen[0].data["interpolation"] == "linear"
        assert seen[1].data["joint"]["mimic"]["joint"] == "shoulder"
        assert mirror.wait(seen[-1].seq, timeout=15)
        wait_until(lambda: mirror.snapshots >= 2, timeout=15)
        _check(srv, mirror, [(0, 0), (2, 200)])
