"""The scene the Foxglove (MCAP) and rerun export tests write and read back, and its oracles.

Static frames, a moving revolute joint that swings more than a quarter turn between two
keyframes (so its exports need samples in between), a moving prismatic joint, a frame
interpolated by screw motion with a static child, and a step-interpolated one, stamped
at Unix-epoch seconds as a robot stamps them.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

import frametree as ft

T0 = 1_700_000_000.0
SCENE = """\
frametree: 1
units: {angle: deg, length: m}
frames:
  world: {}
  base: {parent: world, translation: [1, 2, 0.5], rotation: {axis: [0, 0, 1], angle: 30}}
  arm:
    parent: base
    translation: [0, 0, 0.3]
    keyframes:
      - {t: 1700000000.0, position: 0}
      - {t: 1700000000.5, position: 200}
      - {t: 1700000001.0, position: 90}
    joint: {type: revolute, axis: [0, 1, 0], limits: [-10, 300], name: shoulder}
  slider:
    parent: arm
    translation: [0.5, 0, 0]
    keyframes: [{t: 1700000000.0, position: 0.0}, {t: 1700000001.0, position: 0.2}]
    joint: {type: prismatic, axis: [1, 0, 0], limits: [0, 1], name: slide}
  drone:
    parent: world
    interpolation: sclerp
    keyframes:
      - {t: 1700000000.0, translation: [0, 0, 1]}
      - {t: 1700000000.25, translation: [1, 0, 1.5], rotation: {axis: [1, 2, 2], angle: 80}}
      - {t: 1700000001.0, translation: [2, 1, 1], rotation: {axis: [0, 0, 1], angle: -120}}
  camera: {parent: drone, translation: [0.1, 0, -0.05], rotation: {rpy: [-90, 0, -90]}}
  gate:
    parent: world
    interpolation: step
    keyframes:
      - {t: 1700000000.0, translation: [5, 0, 0]}
      - {t: 1700000000.75, translation: [5, 0, 2]}
      - {t: 1700000001.0, translation: [6, 0, 2]}
"""
#: The times the round trips compare poses at: keyframes and between them.
TIMES = T0 + np.array([0.0, 0.1, 0.25, 0.3, 0.5, 0.61, 0.75, 0.9, 1.0])
STATIC = {"base", "camera"}
MOVING = {"arm", "slider", "drone", "gate"}


def scene() -> ft.FrameTree:
    """The scene, loaded."""
    return ft.loads_scene(SCENE)


def matrix(translation: list[float], rotation_xyzw: list[float]) -> np.ndarray:
    """The 4x4 matrix of a translation and a rotation (x, y, z, w), made by scipy."""
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = Rotation.from_quat(rotation_xyzw).as_matrix(), translation
    return m


def assert_same_poses(ours: ft.FrameTree, theirs: ft.FrameTree, atol: float) -> None:
    """Every frame of ``ours`` in ``theirs`` too, at the same pose in the world at each of ``TIMES``
    (as 4x4 matrices, so a quaternion's sign does not count)."""
    assert set(ours) == set(theirs)
    for name in ours:
        assert theirs.parent(name) == ours.parent(name)
        a = ours.pose(name, relative_to="world", at=TIMES).as_matrix()
        b = theirs.pose(name, relative_to="world", at=TIMES).as_matrix()
        np.testing.assert_allclose(b, a, atol=atol, rtol=0, err_msg=name)
