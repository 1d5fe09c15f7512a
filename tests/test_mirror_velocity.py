"""Mirrors answer ``velocity`` and ``joint_velocities`` as the library does, against a real
service on loopback: the swing scene's shoulder turns 270 degrees in 2 s (a joint rate of
135 deg/s), so the hand, 1 m out, moves at 135 deg/s × 1 m about the vertical axis."""

from __future__ import annotations

import math

import numpy as np
import pytest
from service_helpers import ServiceProcess
from test_joint_motion import SWING

import frametree as ft


def test_a_mirror_gives_the_twists_of_the_served_scene(tmp_path) -> None:
    path = tmp_path / "swing.yaml"
    path.write_text(SWING)
    rate = math.radians(135.0)
    with ServiceProcess(path) as srv, ft.Client(srv.url) as client, client.mirror() as mirror:
        for t in (0.25, 1.0, 1.7):
            theta = rate * t
            twist = mirror.velocity("hand", relative_to="base", at=t)
            np.testing.assert_allclose(twist.angular, [0, 0, rate], atol=1e-12)
            np.testing.assert_allclose(twist.linear, rate * np.array([-math.sin(theta), math.cos(theta), 0]),
                                       atol=1e-12)
            in_hand = mirror.velocity("hand", relative_to="base", at=t, expressed_in="hand")
            np.testing.assert_allclose(in_hand.linear, [0, rate, 0], atol=1e-12)  # along the hand's y
        # the finger mimics the shoulder at half its position: half its rate
        assert mirror.joint_velocities(at=1.0) == {"shoulder": pytest.approx(rate), "finger": pytest.approx(rate / 2)}
