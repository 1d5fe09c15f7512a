"""Every scene in scenes/ loads, and at least one frame of each matches a 4x4 worked by hand.

The oracles are matrices written out here (the hand computation is in each scene's
header comment), and, for every frame, the product of 4x4 matrices built here from the
file's own numbers with textbook Rx/Ry/Rz.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from ruamel.yaml import YAML

from oracles import rx, ry, rz

from frametree import load_scene

SCENES = Path(__file__).resolve().parent.parent / "scenes"
ALL = sorted(p.name for p in SCENES.glob("*.yaml"))


def quat_matrix(w, x, y, z):
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def edge_matrix(body: dict, degrees: bool) -> np.ndarray:
    """The 4x4 of one frame body, from the textbook definitions (no frametree code)."""
    m = np.eye(4)
    if not body:
        return m
    if "keyframes" in body:  # a moving frame, queried at its last keyframe (all end together)
        return edge_matrix(body["keyframes"][-1], degrees)
    if "matrix" in body:
        return np.array(body["matrix"], dtype=float)
    if "dual_quaternion" in body:
        r = body["dual_quaternion"]["real"]
        d = body["dual_quaternion"]["dual"]
        # t = 2 d r* (vector part), written out
        w, x, y, z = r
        a, b, c, e = d
        t = 2 * np.array([-a * x + b * w - c * z + e * y, -a * y + b * z + c * w - e * x,
                          -a * z - b * y + c * x + e * w])
        m[:3, :3], m[:3, 3] = quat_matrix(*r), t
        return m
    rot = body.get("rotation", {})
    conv = math.radians if degrees else float
    if "axis" in rot:
        k = np.array(rot["axis"], dtype=float)
        k /= np.linalg.norm(k)
        a = conv(rot["angle"])
        kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        r = np.eye(3) + math.sin(a) * kx + (1 - math.cos(a)) * kx @ kx  # Rodrigues
    elif "rpy" in rot:
        roll, pitch, yaw = (conv(v) for v in rot["rpy"])
        r = rz(yaw) @ ry(pitch) @ rx(roll)
    elif "euler" in rot:
        seq, angles = rot["sequence"], [conv(v) for v in rot["euler"]]
        mats = [{"x": rx, "y": ry, "z": rz}[c.lower()](a) for c, a in zip(seq, angles)]
        if seq.islower():  # extrinsic: the first turn is applied first, about fixed axes
            r = mats[2] @ mats[1] @ mats[0]
        else:  # intrinsic: about moving axes
            r = mats[0] @ mats[1] @ mats[2]
    elif "wxyz" in rot:
        r = quat_matrix(*rot["wxyz"])
    elif "xyzw" in rot:
        x, y, z, w = rot["xyzw"]
        r = quat_matrix(w, x, y, z)
    elif "w" in rot:
        r = quat_matrix(rot["w"], rot["x"], rot["y"], rot["z"])
    elif "matrix" in rot:
        r = np.array(rot["matrix"], dtype=float)
    else:
        r = np.eye(3)
    m[:3, :3] = r
    m[:3, 3] = body.get("translation", [0, 0, 0])
    return m


def oracle_in_root(frames: dict, name: str, degrees: bool) -> np.ndarray:
    m = np.eye(4)
    while name is not None:
        body = frames[name] or {}
        m = edge_matrix(body, degrees) @ m
        name = body.get("parent")
    return m


@pytest.mark.parametrize("scene", ALL)
def test_every_frame_matches_the_product_of_4x4_matrices(scene):
    tree = load_scene(SCENES / scene)
    data = YAML(typ="safe").load((SCENES / scene).read_text())
    degrees = (data.get("units") or {}).get("angle", "deg") == "deg"
    frames = data["frames"]
    assert list(tree) == list(frames)
    for name in frames:
        root = name
        while frames[root] and frames[root].get("parent"):
            root = frames[root]["parent"]
        got = tree.pose(name, relative_to=root).as_matrix()
        np.testing.assert_allclose(got, oracle_in_root(frames, name, degrees), atol=1e-9, err_msg=name)


def test_there_are_the_scenes_the_issue_asks_for():
    assert {"prop_in_container.yaml", "robot_arm.yaml", "living_room.yaml", "warehouse.yaml"} <= set(ALL)
    assert len(load_scene(SCENES / "warehouse.yaml")) > 100


def test_seed_prop_is_at_50_0_86_6():
    tree = load_scene(SCENES / "prop_in_container.yaml")
    pose = tree.pose("prop", relative_to="scene")
    c, s = math.sqrt(3) / 2, 0.5  # cos 30, sin 30
    expected = np.array([[c, 0, s, 50.0], [0, 1, 0, 0], [-s, 0, c, 100 * c], [0, 0, 0, 1]])
    np.testing.assert_allclose(pose.as_matrix(), expected, atol=1e-12)
    np.testing.assert_allclose(pose.translation, [50, 0, 86.60254037844386], atol=1e-12)
    # the standard answer's dual part (0, 12.94, 0, 48.30) with real (0.9659, 0, 0.2588, 0)
    np.testing.assert_allclose(np.abs(pose.dual_quaternion), [0.96593, 0, 0.25882, 0, 0, 12.941, 0, 48.296],
                               atol=1e-3)
    assert tree.length_unit == "cm"


def test_robot_arm_gripper_tip_by_hand():
    tree = load_scene(SCENES / "robot_arm.yaml")
    expected = np.array([[-1, 0, 0, -0.11], [0, 0, -1, 0.195], [0, -1, 0, 1.532], [0, 0, 0, 1]])
    np.testing.assert_allclose(tree.pose("gripper_tip", relative_to="world").as_matrix(), expected, atol=1e-6)
    assert tree.path("gripper_tip", relative_to="world")[:2] in (["gripper_tip", "tool0"], ["world", "base_link"])
    # the optical frame looks along the camera's x axis (REP 103)
    optical = tree.pose("camera_optical_frame", relative_to="camera_link").as_rotation_matrix()
    np.testing.assert_allclose(optical[:, 2], [1, 0, 0], atol=1e-6)
    np.testing.assert_allclose(optical[:, 1], [0, 0, -1], atol=1e-6)


def test_living_room_cup_by_hand():
    tree = load_scene(SCENES / "living_room.yaml")
    h = math.sqrt(2) / 2  # cos 135 = -h, sin 135 = h
    expected = np.array([[-h, -h, 0, 1.9], [h, -h, 0, 1.8], [0, 0, 1, 0.75], [0, 0, 0, 1]])
    np.testing.assert_allclose(tree.pose("cup", relative_to="room").as_matrix(), expected, atol=1e-12)
    np.testing.assert_allclose(tree.pose("ceiling_lamp", relative_to="room").translation, [2.5, 2.0, 2.5])
    assert tree.metadata("cup") == {"mesh": "props/cup.glb", "contents": "tea"}


def test_warehouse_fork_by_hand():
    tree = load_scene(SCENES / "warehouse.yaml")
    expected = np.array([[-1, 0, 0, 11.8], [0, -1, 0, 4.0], [0, 0, 1, 1.4], [0, 0, 0, 1]])
    np.testing.assert_allclose(tree.pose("robot_2/fork", relative_to="warehouse").as_matrix(), expected,
                               atol=1e-12)
