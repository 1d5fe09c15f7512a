"""Moving a leader so that a mimicking joint would leave its limits: all or nothing.

A gripper: ``left`` slides within [0, 0.04]; ``right`` mimics it, ``2 * left + 0.01``, within
[0, 0.05]. Setting ``left`` to 0.03 would put ``right`` at 0.07: the whole call is refused,
naming ``right`` and its limits, before anything moves (no version step, no sample kept),
in the library and, over HTTP, as a 422 (not a 500).
"""

from __future__ import annotations

import re

import httpx
import numpy as np
import pytest
from service_helpers import ServiceProcess

import frametree as ft
from frametree import FrameTree, Joint, Mimic, Transform

GRIPPER = """\
frametree: 1
frames:
  hand: {}
  left:
    parent: hand
    joint: {type: prismatic, axis: [0, 1, 0], limits: [0, 0.04], position: 0.01}
  right:
    parent: hand
    joint: {type: prismatic, axis: [0, -1, 0], limits: [0, 0.05], position: 0.03,
            mimic: {joint: left, multiplier: 2, offset: 0.01}}
"""


def _gripper() -> FrameTree:
    tree = FrameTree()
    tree.add_frame("hand")
    tree.add_frame("left", "hand", joint=Joint("prismatic", axis=[0, 1, 0], limits=(0, 0.04), position=0.01))
    tree.add_frame("right", "hand", joint=Joint("prismatic", axis=[0, -1, 0], limits=(0, 0.05),
                                                mimic=Mimic("left", 2.0, 0.01)))
    return tree


def _where(tree: FrameTree) -> tuple[list[float], list[float]]:
    return (tree.pose("left", relative_to="hand").translation.tolist(),
            tree.pose("right", relative_to="hand").translation.tolist())


def test_a_follower_leaving_its_limits_refuses_the_whole_set():
    tree = _gripper()
    tree.add_frame("wrist", "hand", joint=Joint("revolute", axis=[0, 0, 1], limits=(-1, 1)))
    version = tree.version
    # oracle: left slides 0.01 along +y, right 2 * 0.01 + 0.01 = 0.03 along -y
    assert _where(tree) == ([0, 0.01, 0], [0, -0.03, 0])
    for clamp in (False, True):  # clamping is for the joints asked; a follower out of its limits is refused
        with pytest.raises(ft.FrameTreeError) as err:
            tree.set_joint_positions({"wrist": 0.5, "left": 0.03}, clamp=clamp)
        text = str(err.value)
        assert "joint 'right'" in text and "mimics 'left'" in text
        assert "expected a position within [0.0, 0.05]" in text and re.search(r"got 0\.0(7|69999)", text)
        assert "keep 'left' within [-0.005, 0.02]" in text
        assert tree.version == version and _where(tree) == ([0, 0.01, 0], [0, -0.03, 0])
        assert tree.joint_positions() == {"left": 0.01, "right": 0.03, "wrist": 0.0}
    tree.set_joint_positions({"wrist": 0.5, "left": 0.02})  # right at its upper limit, 0.05
    np.testing.assert_allclose(_where(tree)[1], [0, -0.05, 0], atol=1e-15)


def test_a_stamped_set_keeps_no_sample_when_a_follower_would_leave_its_limits():
    tree = _gripper()
    tree.make_dynamic("left", stamp=0.0)
    version = tree.version
    with pytest.raises(ft.FrameTreeError, match=r"joint 'right'.*got 0\.0(7|69999+) at t=2\.0"):
        tree.set_joint_positions({"left": [0.015, 0.03]}, stamp=[1.0, 2.0])
    assert tree.version == version
    for frame, position in (("left", 0.01), ("right", 0.03)):
        stamps, positions = tree.joint_samples(frame)
        assert stamps.tolist() == [0.0] and positions.tolist() == [position]


def test_a_new_follower_must_fit_every_sample_of_a_moving_leader():
    tree = _gripper()
    tree.make_dynamic("left", stamp=0.0)
    tree.set_joint_positions({"left": [0.015, 0.02]}, stamp=[1.0, 2.0])
    version = tree.version
    with pytest.raises(ft.FrameTreeError, match=r"joint 'thumb'.*within \[0\.0, 0\.045\].*got 0\.05 at t=2\.0"):
        tree.add_frame("thumb", "hand", Transform.identity(), joint=Joint(
            "prismatic", axis=[1, 0, 0], limits=(0, 0.045), mimic=Mimic("left", 2.0, 0.01)))
    assert "thumb" not in tree and tree.version == version


def test_the_service_answers_422_naming_the_follower_and_keeps_the_file(tmp_path):
    path = tmp_path / "gripper.yaml"
    path.write_text(GRIPPER)
    with ServiceProcess(path) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        before = http.get("/joints").json()
        reply = http.put("/joints", json={"positions": {"left": 0.03}})
        assert reply.status_code == 422, reply.text
        body = reply.json()
        assert body["error"] == "invalid" and "Traceback" not in reply.text
        assert "joint 'right'" in body["detail"] and "expected a position within [0.0, 0.05]" in body["detail"]
        assert http.get("/joints").json() == before and path.read_text() == GRIPPER
        np.testing.assert_allclose(http.get("/pose", params={"frame": "right", "relative_to": "hand"}).json()[
            "translation"], [0, -0.03, 0], atol=1e-15)
        reply = http.put("/joints", json={"positions": {"left": 0.02}})  # within: it moves, and saves
        assert reply.status_code == 200, reply.text
        assert sorted(reply.json()["moved"]) == ["left", "right"]
        assert ft.load_scene(path).joint_positions() == pytest.approx({"left": 0.02, "right": 0.05})
        assert "internal" not in srv.log()
