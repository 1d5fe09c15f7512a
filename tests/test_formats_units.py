"""URDF and ROS messages are in metres: a scene in centimetres is converted on export.

The oracle is the same robot written by hand in metres (every length divided by 100),
composed with 4x4 products; the exported file read back must give its poses, and the
ROS message must carry its numbers.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import frametree as ft
from frametree import FrameTree, Joint, Mimic, Transform


def _matrix(rpy: tuple[float, float, float], xyz: tuple[float, float, float]) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    m = np.eye(4)
    m[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    m[:3, 3] = xyz
    return m


def _slide(axis: tuple[float, float, float], d: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = np.asarray(axis) * d
    return m


BASE_ARM = ((0.0, 0.0, 0.3), (100.0, 0.0, 50.0))
ARM_SLIDE = ((0.1, 0.0, 0.0), (0.0, 20.0, 0.0))


def _robot_in_cm() -> FrameTree:
    """A base, an arm 1 m out, a slider on it (prismatic, at 10 cm, limits -20..30 cm) and a
    finger that mimics the slider at half its travel plus 2 cm."""
    tree = FrameTree(length_unit="cm")
    tree.add_frame("base")
    tree.add_frame("arm", "base", Transform.from_rpy(BASE_ARM[0], translation=BASE_ARM[1]))
    tree.add_frame("slider", "arm", Transform.from_rpy(ARM_SLIDE[0], translation=ARM_SLIDE[1]),
                   joint=Joint("prismatic", axis=(0.0, 0.0, 1.0), limits=(-20.0, 30.0), position=10.0, name="slide"))
    tree.add_frame("finger", "slider", Transform.identity(),
                   joint=Joint("prismatic", axis=(1.0, 0.0, 0.0), limits=(-50.0, 50.0), name="finger_joint",
                               mimic=Mimic("slide", multiplier=0.5, offset=2.0)))
    return tree


def _oracle_in_m() -> dict[str, np.ndarray]:
    """Each link's pose in base, in metres, by 4x4 products of the hand-converted numbers."""
    base_arm = _matrix(BASE_ARM[0], tuple(v / 100 for v in BASE_ARM[1]))
    arm_slider = _matrix(ARM_SLIDE[0], tuple(v / 100 for v in ARM_SLIDE[1])) @ _slide((0, 0, 1), 0.10)
    slider_finger = _slide((1, 0, 0), 0.5 * 0.10 + 0.02)
    return {"arm": base_arm, "slider": base_arm @ arm_slider, "finger": base_arm @ arm_slider @ slider_finger}


def test_a_centimetre_robot_exports_to_urdf_in_metres(tmp_path: Path) -> None:
    path = tmp_path / "robot.urdf"
    ft.save_urdf(_robot_in_cm(), path)
    back = ft.load_urdf(path)
    assert back.length_unit == "m"
    for frame, expected in _oracle_in_m().items():
        np.testing.assert_allclose(back.pose(frame, relative_to="base").as_matrix(), expected, atol=1e-12)
    slide = back.joint(back.joints()["slide"])
    assert slide.limits == pytest.approx((-0.2, 0.3))
    assert back.joint_positions()["slide"] == pytest.approx(0.10)


def test_a_centimetre_scene_exports_ros_messages_in_metres() -> None:
    tree = FrameTree(length_unit="cm")
    tree.add_frame("map")
    tree.add_frame("base", "map", Transform.from_translation([100.0, -250.0, 3.0]))
    message = json.loads(ft.dumps_tf_json(tree))["transforms"][0]["transform"]["translation"]
    assert message == {"x": 1.0, "y": -2.5, "z": 0.03}


def test_a_unit_that_does_not_convert_is_refused_naming_it() -> None:
    tree = FrameTree(length_unit="furlong")
    tree.add_frame("map")
    tree.add_frame("base", "map", Transform.from_translation([1.0, 0.0, 0.0]))
    for dump in (ft.dumps_urdf, ft.dumps_tf_json):
        with pytest.raises(ft.FrameTreeError, match="furlong"):
            dump(tree)
