"""``FrameTree.velocity`` and ``joint_velocities``: the twist of one frame measured in another.

Three oracles, none of them the code under test: central differences of ``pose()`` (4×4
matrices, ``Ṙ Rᵀ`` for the angular velocity) at random trees, frames and times away from
the samples' stamps; closed forms (a turntable's ``v = ω × r``, a carousel on it, a screw);
and the measured-in / expressed-in cases tf2's maintainers named as ambiguous when they
brought ``lookupTwist`` back (ros/geometry2#40, ros2/geometry2#643), each worked by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from frametree import ExtrapolationError, FrameTree, Joint, Mimic, NoPathError, Transform, Twist

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
QUARTER = math.pi / 2
RATE = math.pi / 4  # a quarter turn in two seconds


def turntable() -> FrameTree:
    """The moving-frames guide's turntable: a quarter turn about z in 2 s, a cup 0.3 from the axis."""
    tree = FrameTree()
    tree.add_frame("room")
    tree.add_frame("stand", "room", Transform.from_translation([0, 0, 0.8]))
    tree.add_frame("platter", "stand", Transform.identity(), stamp=0.0)
    tree.set_transform("platter", Transform.from_axis_angle([0, 0, 1], QUARTER), stamp=2.0)
    tree.add_frame("cup", "platter", Transform.from_translation([0.3, 0, 0]))
    tree.add_frame("lamp", "room", Transform.from_translation([1.0, 0, 0.8]))
    return tree


# ---------------------------------------------------------------- closed forms
def test_a_turntable_moves_the_cup_at_omega_cross_r() -> None:
    tree = turntable()
    for t in (0.0, 0.5, 1.0, 1.7, 2.0):
        angle = RATE * t
        r = 0.3 * np.array([math.cos(angle), math.sin(angle), 0.0])  # the cup, from the axis, in room axes
        twist = tree.velocity("cup", relative_to="room", at=t)
        assert isinstance(twist, Twist)
        np.testing.assert_allclose(twist.angular, [0, 0, RATE], atol=1e-12)
        np.testing.assert_allclose(twist.linear, np.cross([0, 0, RATE], r), atol=1e-12)


def test_a_stack_of_times_gives_stacks() -> None:
    tree = turntable()
    times = np.array([0.25, 1.0, 1.5])
    twist = tree.velocity("cup", relative_to="room", at=times)
    assert twist.linear.shape == twist.angular.shape == (3, 3)
    for k, t in enumerate(times):
        one = tree.velocity("cup", relative_to="room", at=float(t))
        np.testing.assert_allclose(twist.linear[k], one.linear, atol=1e-15)
        np.testing.assert_allclose(twist.angular[k], one.angular, atol=1e-15)


def test_a_carousel_on_a_turntable_composes_with_the_transport_term() -> None:
    # the platter turns at w1 about z; on it, 0.5 out along x at t=0, a seat turns at w2 about
    # its own z; a rider sits 0.2 out on the seat. With a = w1 t, b = w2 t (from the samples):
    # rider = R(a) [0.5, 0, 0] + R(a + b) [0.2, 0, 0], so
    # v = w1 ẑ × R(a)[0.5,0,0] + (w1 + w2) ẑ × R(a+b)[0.2,0,0] and ω = (w1 + w2) ẑ.
    w1, w2 = 0.4, 1.1
    tree = FrameTree()
    tree.add_frame("ground")
    tree.add_frame("platter", "ground", Transform.from_axis_angle([0, 0, 1], [0.0, 2 * w1]),
                   stamp=[0.0, 2.0])
    tree.add_frame("seat", "platter", Transform.from_axis_angle([0, 0, 1], [0.0, 2 * w2],
                                                                translation=[[0.5, 0, 0], [0.5, 0, 0]]),
                   stamp=[0.0, 2.0])
    tree.add_frame("rider", "seat", Transform.from_translation([0.2, 0, 0]))
    t = 1.3
    a, b = w1 * t, w2 * t
    z = np.array([0, 0, 1.0])
    arm1 = 0.5 * np.array([math.cos(a), math.sin(a), 0])
    arm2 = 0.2 * np.array([math.cos(a + b), math.sin(a + b), 0])
    twist = tree.velocity("rider", relative_to="ground", at=t)
    np.testing.assert_allclose(twist.angular, (w1 + w2) * z, atol=1e-12)
    np.testing.assert_allclose(twist.linear, w1 * np.cross(z, arm1) + (w1 + w2) * np.cross(z, arm2), atol=1e-12)
    # not a sum of the edges' own twists: each edge turns about its own origin (no linear part)
    for frame, ref in (("platter", "ground"), ("seat", "platter")):
        assert np.allclose(tree.velocity(frame, relative_to=ref, at=t).linear, 0, atol=1e-12)


def test_sclerp_gives_the_screws_own_twist() -> None:
    # a screw about the vertical line through (1, 0, 0): a quarter turn and 0.4 up in 2 s.
    # A frame on the axis slides up at 0.2; the screw's origin, 1 from the axis, also turns.
    axis_point = np.array([1.0, 0, 0])
    end = Transform.from_translation(axis_point) * Transform.from_axis_angle([0, 0, 1], QUARTER,
                                                                            translation=[0, 0, 0.4]) \
        * Transform.from_translation(-axis_point)
    tree = FrameTree()
    tree.add_frame("world")
    tree.add_frame("nut", "world", Transform.concatenate([Transform.identity(), end]), stamp=[0.0, 2.0],
                   interpolation="sclerp")
    tree.add_frame("on_axis", "nut", Transform.from_translation(axis_point))
    for t in (0.0, 0.6, 1.9):
        angle = RATE * t
        on = tree.velocity("on_axis", relative_to="world", at=t)
        np.testing.assert_allclose(on.linear, [0, 0, 0.2], atol=1e-12)
        np.testing.assert_allclose(on.angular, [0, 0, RATE], atol=1e-12)
        origin = tree.velocity("nut", relative_to="world", at=t)  # at R(angle)(−1, 0, 0) from the axis
        r = np.array([-math.cos(angle), -math.sin(angle), 0])
        np.testing.assert_allclose(origin.linear, np.cross([0, 0, RATE], r) + [0, 0, 0.2], atol=1e-12)
    # linear interpolation of the same two samples moves the origin on a straight line instead
    tree.remove_frame("nut", children="delete")
    tree.add_frame("nut", "world", Transform.concatenate([Transform.identity(), end]), stamp=[0.0, 2.0])
    np.testing.assert_allclose(tree.velocity("nut", relative_to="world", at=0.6).linear,
                               end.translation / 2.0, atol=1e-12)


def test_step_static_and_self_have_no_twist() -> None:
    tree = turntable()
    tree.add_frame("blink", "room", Transform.concatenate([Transform.identity(), Transform.from_translation([1, 0, 0])]),
                   stamp=[0.0, 2.0], interpolation="step")
    for frame, ref in (("blink", "room"), ("lamp", "room"), ("cup", "platter"), ("cup", "cup")):
        twist = tree.velocity(frame, relative_to=ref, at=1.0)
        assert not twist.linear.any() and not twist.angular.any(), (frame, ref)
    static = tree.velocity("lamp", relative_to="stand")  # a static path: no time needed
    assert static.linear.shape == (3,) and not static.linear.any()


def test_at_a_stamp_the_interval_that_starts_there_and_at_the_last_stamp_the_last() -> None:
    tree = FrameTree()
    tree.add_frame("rail")
    tree.add_frame("cart", "rail", Transform.from_translation([[0, 0, 0], [1, 0, 0], [1, 3, 0]]),
                   stamp=[0.0, 1.0, 2.0])
    np.testing.assert_allclose(tree.velocity("cart", relative_to="rail", at=0.0).linear, [1, 0, 0])
    np.testing.assert_allclose(tree.velocity("cart", relative_to="rail", at=1.0).linear, [0, 3, 0])
    np.testing.assert_allclose(tree.velocity("cart", relative_to="rail", at=2.0).linear, [0, 3, 0])
    np.testing.assert_allclose(tree.velocity("cart", relative_to="rail").linear, [0, 3, 0])  # latest: t=2
    with pytest.raises(ExtrapolationError):
        tree.velocity("cart", relative_to="rail", at=2.5)
    tree.extrapolation = 1.0  # where the end sample holds, nothing moves
    assert not tree.velocity("cart", relative_to="rail", at=[-0.5, 2.5]).linear.any()


def test_no_path_is_refused_as_pose_refuses_it() -> None:
    tree = turntable()
    tree.add_frame("elsewhere")
    with pytest.raises(NoPathError):
        tree.velocity("cup", relative_to="elsewhere", at=1.0)


def test_a_moving_joint_has_its_joint_velocity_and_moves_its_children() -> None:
    tree = FrameTree()
    tree.add_frame("base")
    tree.add_frame("arm", "base", Transform.from_axis_angle([1, 0, 0], QUARTER, translation=[0, 0, 1]),
                   joint=Joint("revolute", axis=[0, 0, 2], name="shoulder"))
    tree.add_frame("hand", "arm", Transform.from_translation([0.5, 0, 0]))
    tree.add_frame("slide", "base", joint=Joint("prismatic", axis=[0, 1, 0], name="rail"))
    tree.add_frame("follower", "base", joint=Joint("revolute", axis=[0, 0, 1], name="copy",
                                                   mimic=Mimic("shoulder", 2.0)))
    tree.make_dynamic("arm", stamp=0.0)
    tree.set_joint_positions({"shoulder": 1.2}, stamp=2.0)
    tree.make_dynamic("slide", stamp=0.0)
    tree.set_joint_positions({"rail": 0.3}, stamp=1.0)
    speeds = tree.joint_velocities(at=0.5)
    assert speeds == pytest.approx({"shoulder": 0.6, "rail": 0.3, "copy": 1.2})
    # the joint turns about its axis (origin z), which the origin's +90° about x lays along −y of base
    twist = tree.velocity("hand", relative_to="base", at=0.5)
    omega = np.array([0, -0.6, 0])
    position = tree.pose("hand", relative_to="base", at=0.5).translation - np.array([0, 0, 1])
    np.testing.assert_allclose(twist.angular, omega, atol=1e-12)
    np.testing.assert_allclose(twist.linear, np.cross(omega, position), atol=1e-12)
    np.testing.assert_allclose(tree.velocity("slide", relative_to="base", at=0.5).linear, [0, 0.3, 0], atol=1e-12)


def test_joint_velocities_past_the_samples() -> None:
    tree = FrameTree()
    tree.add_frame("base")
    tree.add_frame("slide", "base", joint=Joint("prismatic", axis=[0, 1, 0], name="rail"))
    tree.make_dynamic("slide", stamp=0.0)
    tree.set_joint_positions({"rail": 0.3}, stamp=1.0)
    with pytest.raises(ExtrapolationError):
        tree.joint_velocities(at=1.5)
    assert tree.joint_velocities() == {"rail": pytest.approx(0.3)}  # at its newest sample: the last interval
    tree.extrapolation = 1.0
    assert tree.joint_velocities(at=[0.5, 1.5])["rail"] == pytest.approx([0.3, 0.0])


# ---------------------------------------------------------------- tf2's ambiguous cases, by hand
def test_measured_in_matters_the_cup_moves_in_the_room_not_on_the_platter() -> None:
    # at t = 1 the platter is 45° round: the cup is at 0.3 (cos 45°, sin 45°) from the axis and
    # moves at ω r = 0.2356 along (−sin 45°, cos 45°) in the room; on the platter it sits still.
    tree = turntable()
    c = 0.3 * RATE / math.sqrt(2)  # 0.16661
    np.testing.assert_allclose(tree.velocity("cup", relative_to="room", at=1.0).linear, [-c, c, 0], atol=1e-12)
    np.testing.assert_allclose(tree.velocity("cup", relative_to="platter", at=1.0).linear, [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(tree.velocity("cup", relative_to="platter", at=1.0).angular, [0, 0, 0], atol=1e-12)


def test_expressed_in_only_changes_the_axes_the_vectors_are_written_in() -> None:
    # the same motion (the cup, measured in the room) written in the cup's own axes: the cup
    # is turned 45°, so the room's (−c, c, 0) is (0, 0.2356, 0) along the cup's y, tangent to
    # the rim; ω along z is the same in both. In the lamp's axes (parallel to the room's):
    # the room's numbers, though the lamp is elsewhere: expressing moves no origin.
    tree = turntable()
    in_cup = tree.velocity("cup", relative_to="room", at=1.0, expressed_in="cup")
    np.testing.assert_allclose(in_cup.linear, [0, 0.3 * RATE, 0], atol=1e-12)
    np.testing.assert_allclose(in_cup.angular, [0, 0, RATE], atol=1e-12)
    in_lamp = tree.velocity("cup", relative_to="room", at=1.0, expressed_in="lamp")
    c = 0.3 * RATE / math.sqrt(2)
    np.testing.assert_allclose(in_lamp.linear, [-c, c, 0], atol=1e-12)


def test_reversing_the_pair_is_not_negating_the_twist() -> None:
    # at t = 0 the cup is at (0.3, 0, 0.8) and the lamp at (1, 0, 0.8), in the room.
    # The cup measured in the lamp: (0, 0.3 ω, 0). The lamp measured in the cup, in the cup's
    # axes (parallel to the room's at t = 0): the cup turns at ω about the platter's axis, so
    # it sees the lamp, 1 from that axis, go round at −ω: v = −ω ẑ × (1, 0, 0) = (0, −ω, 0),
    # not −(0, 0.3 ω, 0).
    tree = turntable()
    np.testing.assert_allclose(tree.velocity("cup", relative_to="lamp", at=0.0).linear, [0, 0.3 * RATE, 0],
                               atol=1e-12)
    back = tree.velocity("lamp", relative_to="cup", at=0.0)
    np.testing.assert_allclose(back.linear, [0, -RATE, 0], atol=1e-12)
    np.testing.assert_allclose(back.angular, [0, 0, -RATE], atol=1e-12)


def test_which_point_the_linear_part_is_the_frames_own_origin() -> None:
    # the platter and the cup turn together (same ω) but their origins move differently:
    # the platter's origin is on the axis, still; the cup's, 0.3 out, moves at ω × r.
    # A twist is of a frame's origin; for another point, ask for a frame there.
    tree = turntable()
    platter = tree.velocity("platter", relative_to="room", at=0.0)
    cup = tree.velocity("cup", relative_to="room", at=0.0)
    np.testing.assert_allclose(platter.angular, cup.angular, atol=1e-12)
    np.testing.assert_allclose(platter.linear, [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(cup.linear, [0, 0.3 * RATE, 0], atol=1e-12)


# ---------------------------------------------------------------- central differences at random
H = 1e-5


def random_tree(seed: int) -> tuple[FrameTree, list[np.ndarray]]:
    """Up to 8 frames: static, sampled (each interpolation) and moving joints, every history
    covering [0, 10] with stamps at least 1 s apart; and every history's stamps."""
    rng = np.random.default_rng(seed)
    tree = FrameTree()
    tree.add_frame("f0")
    stamps_all = []
    for k in range(1, int(rng.integers(2, 9))):
        name, parent = f"f{k}", f"f{int(rng.integers(0, k))}"
        kind = rng.choice(["static", "linear", "sclerp", "step", "revolute", "prismatic"])
        offset = Transform.from_quaternion(Rotation.random(random_state=rng.integers(2**31)).as_quat(),
                                           order="xyzw", translation=rng.normal(size=3))
        inner = np.sort(rng.choice(np.arange(1, 10), size=int(rng.integers(0, 4)), replace=False)).astype(float)
        stamps = np.concatenate([[0.0], inner, [10.0]])
        if kind == "static":
            tree.add_frame(name, parent, offset)
            continue
        stamps_all.append(stamps)
        if kind in ("revolute", "prismatic"):
            tree.add_frame(name, parent, offset, joint=Joint(kind, axis=rng.normal(size=3)))
            tree.make_dynamic(name)
            tree.set_joint_positions({name: rng.uniform(-3, 3, size=len(stamps))}, stamp=stamps)
            continue
        turns = Rotation.random(len(stamps), random_state=rng.integers(2**31))
        tree.add_frame(name, parent, Transform.from_quaternion(turns.as_quat(), order="xyzw",
                                                               translation=rng.normal(size=(len(stamps), 3))),
                       stamp=stamps, interpolation=str(kind))
    return tree, stamps_all


def numeric_twist(tree: FrameTree, frame: str, ref: str, t: float) -> tuple[np.ndarray, np.ndarray]:
    """``(v, ω)`` of ``pose(frame, relative_to=ref)`` by central differences of 4×4 matrices, in ref's axes."""
    before = tree.pose(frame, relative_to=ref, at=t - H).as_matrix()
    after = tree.pose(frame, relative_to=ref, at=t + H).as_matrix()
    now = tree.pose(frame, relative_to=ref, at=t).as_matrix()
    v = (after[:3, 3] - before[:3, 3]) / (2 * H)
    spin = (after[:3, :3] - before[:3, :3]) / (2 * H) @ now[:3, :3].T  # Ṙ Rᵀ = [ω]×
    spin = 0.5 * (spin - spin.T)
    return v, np.array([spin[2, 1], spin[0, 2], spin[1, 0]])


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.data())
def test_velocity_matches_central_differences_of_pose(seed: int, data: st.DataObject) -> None:
    tree, stamps_all = random_tree(seed)
    names = list(tree)
    frame = data.draw(st.sampled_from(names))
    ref = data.draw(st.sampled_from(names))
    seen = data.draw(st.sampled_from(names))
    t = data.draw(st.floats(0.0, 10.0))
    gap = min([float(np.min(np.abs(s - t))) for s in stamps_all], default=1.0)
    assume(gap > 1e-3)  # the step stays within one interval of every edge
    v, w = numeric_twist(tree, frame, ref, t)
    twist = tree.velocity(frame, relative_to=ref, at=t)
    scale = 1.0 + np.abs(v).max() + np.abs(w).max()
    np.testing.assert_allclose(twist.linear, v, atol=1e-5 * scale)
    np.testing.assert_allclose(twist.angular, w, atol=1e-5 * scale)
    turn = tree.pose(ref, relative_to=seen, at=t).as_rotation_matrix()
    other = tree.velocity(frame, relative_to=ref, at=t, expressed_in=seen)
    np.testing.assert_allclose(other.linear, turn @ v, atol=1e-5 * scale)
    np.testing.assert_allclose(other.angular, turn @ w, atol=1e-5 * scale)
    stacked = tree.velocity(frame, relative_to=ref, at=[t, t])
    np.testing.assert_allclose(stacked.linear[1], twist.linear, atol=1e-12)
