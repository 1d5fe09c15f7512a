"""Moving frames: stamped samples, interpolation, extrapolation and time travel.

tf2's buffer-core cases, worked out here with scipy's ``Rotation``/``Slerp`` and 4×4
matrix products (never with the code under test): interpolation at a quarter and a
half, a helix sampled at steps and queried at half steps, extrapolation into the past,
the future and with no data, a static frame bridging two dynamic ones, and the
six-argument lookup.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from frametree import ExtrapolationError, FrameTree, FrameTreeError, NoPathError, Transform, UnknownFrameError
from oracles import homogeneous, rz


def tf(rot: Rotation, t) -> Transform:
    """A frametree transform from a scipy rotation and a translation."""
    return Transform.from_quaternion(rot.as_quat(), order="xyzw", translation=t)


def lerp_slerp(rots: Rotation, trans: np.ndarray, stamps, t: float) -> np.ndarray:
    """tf2's interpolation as a 4×4 matrix: scipy's Slerp of rotations, lerp of translations."""
    rot = Slerp(stamps, rots)([t])[0]
    trans_t = np.array([np.interp(t, stamps, trans[:, k]) for k in range(3)])
    return homogeneous(rot.as_matrix(), trans_t)


@pytest.fixture
def two_samples():
    rng = np.random.default_rng(7)
    rots = Rotation.random(2, random_state=8)
    trans = rng.normal(size=(2, 3))
    tree = FrameTree()
    tree.add_frame("world")
    tree.add_frame("arm", "world", tf(rots[0], trans[0]), stamp=10.0)
    tree.set_transform("arm", tf(rots[1], trans[1]), stamp=20.0)
    return tree, rots, trans


# ---------------------------------------------------------------- tf2's cases
@pytest.mark.parametrize("fraction", [0.25, 0.5, 0.75])
def test_interpolation_between_two_samples(two_samples, fraction):
    tree, rots, trans = two_samples
    t = 10.0 + 10.0 * fraction
    want = lerp_slerp(rots, trans, [10.0, 20.0], t)
    got = tree.pose("arm", relative_to="world", at=t).as_matrix()
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_tf2_cartesian_and_angular_interpolation_over_100_steps(two_samples):
    """tf2's TimeCache tests: 100 steps between two samples, lerp and slerp."""
    tree, rots, trans = two_samples
    times = 10.0 + 10.0 * np.arange(100) / 100.0
    got = tree.pose("arm", relative_to="world", at=times)
    want_rot = Slerp([10.0, 20.0], rots)(times)
    want_t = trans[0] + (trans[1] - trans[0]) * (np.arange(100) / 100.0)[:, None]
    np.testing.assert_allclose(got.translation, want_t, atol=1e-12)
    np.testing.assert_allclose(got.as_rotation_matrix(), want_rot.as_matrix(), atol=1e-12)


def test_helix_sampled_at_steps_queried_at_half_steps():
    """tf2's helix: yaw and height grow with time; a point at x = 1 traces a helix."""
    t0, step = 10.0, 0.05
    stamps = t0 + step * np.arange(41)
    tree = FrameTree()
    tree.add_frame("root")
    spin = Transform.from_axis_angle([0, 0, 1], stamps - t0, translation=np.c_[0 * stamps, 0 * stamps, stamps - t0])
    tree.add_frame("a", "root", spin, stamp=stamps)
    tree.add_frame("b", "a", Transform.from_translation([1.0, 0.0, 0.0]))
    half = stamps[:-1] + step / 2
    for t in half:  # one at a time, as tf2 does
        theta = t - t0
        want = homogeneous(rz(theta), [0, 0, theta]) @ homogeneous(np.eye(3), [1, 0, 0])
        np.testing.assert_allclose(tree.pose("b", relative_to="root", at=t).as_matrix(), want, atol=1e-12)
    points = tree.transform_points([0, 0, 0], "b", "root", at=half)
    theta = half - t0
    np.testing.assert_allclose(points, np.c_[np.cos(theta), np.sin(theta), theta], atol=1e-12)


def test_extrapolation_into_the_past_and_the_future(two_samples):
    tree, _, _ = two_samples
    with pytest.raises(ExtrapolationError) as past:
        tree.pose("arm", relative_to="world", at=9.5)
    assert past.value.kind == ExtrapolationError.PAST == "past"
    assert (past.value.frame, past.value.parent, past.value.time) == ("arm", "world", 9.5)
    assert past.value.data_range == (10.0, 20.0)
    message = str(past.value)
    assert "'arm'" in message and "'world'" in message and "9.5" in message and "10.0" in message
    assert "20.0" in message and "past" in message
    with pytest.raises(ExtrapolationError) as future:
        tree.pose("world", relative_to="arm", at=[15.0, 20.5, 21.0])
    assert future.value.kind == "future" and future.value.time == 20.5
    assert "2 more" not in str(future.value) and "1 more" in str(future.value)


def test_extrapolation_with_no_data():
    tree = FrameTree()
    tree.add_frame("world")
    tree.add_frame("arm", "world", interpolation="linear")
    assert tree.is_dynamic("arm") and tree.time_range("arm") is None
    for at in (None, 1.0):
        with pytest.raises(ExtrapolationError) as err:
            tree.pose("arm", relative_to="world", at=at)
        assert err.value.kind == ExtrapolationError.NO_DATA and err.value.data_range is None
        assert "'arm'" in str(err.value) and "no samples" in str(err.value)


def test_static_frame_bridging_two_dynamic_ones():
    """root -(dynamic)- a -(static)- b -(dynamic)- c: every edge in the product at its time."""
    rots_a, rots_c = Rotation.random(3, random_state=1), Rotation.random(2, random_state=2)
    rng = np.random.default_rng(3)
    trans_a, trans_c, trans_b = rng.normal(size=(3, 3)), rng.normal(size=(2, 3)), rng.normal(size=3)
    rot_b = Rotation.random(random_state=4)
    stamps_a, stamps_c = [0.0, 1.0, 2.0], [0.5, 3.0]
    tree = FrameTree()
    tree.add_frame("root")
    tree.add_frame("a", "root", tf(rots_a, trans_a), stamp=stamps_a)
    tree.add_frame("b", "a", tf(rot_b, trans_b))
    tree.add_frame("c", "b", tf(rots_c, trans_c), stamp=stamps_c)
    m_b = homogeneous(rot_b.as_matrix(), trans_b)
    for t in (0.5, 0.75, 1.3, 2.0):
        want = lerp_slerp(rots_a, trans_a, stamps_a, t) @ m_b @ lerp_slerp(rots_c, trans_c, stamps_c, t)
        np.testing.assert_allclose(tree.pose("c", relative_to="root", at=t).as_matrix(), want, atol=1e-12)
        np.testing.assert_allclose(tree.pose("root", relative_to="c", at=t).as_matrix(), np.linalg.inv(want),
                                   atol=1e-12)
    # the latest common time is where both have data: a ends at 2.0, c at 3.0
    assert tree.latest_time("c", relative_to="root") == 2.0
    np.testing.assert_allclose(tree.pose("c", relative_to="root").as_matrix(),
                               tree.pose("c", relative_to="root", at=2.0).as_matrix(), atol=0)
    with pytest.raises(ExtrapolationError) as err:
        tree.pose("c", relative_to="root", at=0.25)  # a has data, c not yet
    assert err.value.frame == "c" and err.value.kind == "past"
    # between b and c only c's edge matters: a's range does not limit it
    assert tree.latest_time("c", relative_to="b") == 3.0
    assert tree.latest_time("b", relative_to="a") is None


def test_six_argument_lookup():
    """Where was the cup (seen by the camera at t = 1) at t = 3, in the gripper's frame?"""
    rots_base, rots_cam = Rotation.random(2, random_state=11), Rotation.random(2, random_state=12)
    rng = np.random.default_rng(13)
    trans_base, trans_cam = rng.normal(size=(2, 3)), rng.normal(size=(2, 3))
    cup = rng.normal(size=3)
    tree = FrameTree()
    tree.add_frame("odom")
    tree.add_frame("base", "odom", tf(rots_base, trans_base), stamp=[0.0, 4.0])
    tree.add_frame("camera", "base", tf(rots_cam, trans_cam), stamp=[0.0, 4.0])
    tree.add_frame("cup", "camera", Transform.from_translation(cup))
    tree.add_frame("gripper", "base", Transform.from_translation([0.1, 0.2, 0.3]))

    def m_odom_base(t):
        return lerp_slerp(rots_base, trans_base, [0.0, 4.0], t)

    def m_base_cam(t):
        return lerp_slerp(rots_cam, trans_cam, [0.0, 4.0], t)

    m_base_gripper = homogeneous(np.eye(3), [0.1, 0.2, 0.3])
    m_odom_cup_then = m_odom_base(1.0) @ m_base_cam(1.0) @ homogeneous(np.eye(3), cup)
    want = np.linalg.inv(m_odom_base(3.0) @ m_base_gripper) @ m_odom_cup_then
    got = tree.pose("cup", relative_to="gripper", at=3.0, source_at=1.0, fixed="odom")
    np.testing.assert_allclose(got.as_matrix(), want, atol=1e-12)
    stacked = tree.pose("cup", relative_to="gripper", at=[3.0, 3.0], source_at=1.0, fixed="odom")
    np.testing.assert_allclose(stacked.as_matrix(), [want, want], atol=1e-12)
    with pytest.raises(FrameTreeError, match="fixed"):
        tree.pose("cup", relative_to="gripper", at=3.0, source_at=1.0)


# ---------------------------------------------------------------- screw vs chord
def quarter_turn_about_offset_axis(interpolation: str) -> FrameTree:
    """A body at the origin turned a quarter about the z axis through (1, 0, 0)."""
    centre = np.array([1.0, 0.0, 0.0])
    tree = FrameTree()
    tree.add_frame("scene")
    tree.add_frame("body", "scene", Transform.identity(), stamp=0.0, interpolation=interpolation)
    turned = homogeneous(rz(math.pi / 2), centre - rz(math.pi / 2) @ centre)
    tree.set_transform("body", Transform.from_matrix(turned), stamp=1.0)
    return tree


def test_sclerp_midpoint_of_an_offset_quarter_turn_lies_on_the_arc():
    tree = quarter_turn_about_offset_axis("sclerp")
    mid = tree.pose("body", relative_to="scene", at=0.5)
    c = math.cos(math.pi / 4)
    np.testing.assert_allclose(mid.translation, [1 - c, -c, 0.0], atol=1e-12)  # 1 from (1, 0, 0)
    np.testing.assert_allclose(mid.as_rotation_matrix(), rz(math.pi / 4), atol=1e-12)


def test_linear_midpoint_of_an_offset_quarter_turn_lies_on_the_chord():
    tree = quarter_turn_about_offset_axis("linear")
    mid = tree.pose("body", relative_to="scene", at=0.5)
    np.testing.assert_allclose(mid.translation, [0.5, -0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(mid.as_rotation_matrix(), rz(math.pi / 4), atol=1e-12)


def test_step_holds_the_earlier_sample():
    tree = quarter_turn_about_offset_axis("step")
    assert tree.interpolation("body") == "step"
    assert tree.pose("body", relative_to="scene", at=0.999) == Transform.identity()
    np.testing.assert_allclose(tree.pose("body", relative_to="scene", at=1.0).translation, [1, -1, 0], atol=1e-12)


# ---------------------------------------------------------------- samples in, samples out
def test_out_of_order_inserts_and_replacement_at_an_equal_stamp():
    rng = np.random.default_rng(21)
    stamps = np.arange(20, dtype=float)
    edges = Transform.from_rotvec(rng.normal(size=(20, 3)), translation=rng.normal(size=(20, 3)))
    tree = FrameTree()
    tree.add_frame("w")
    order = rng.permutation(20)
    tree.add_frame("m", "w", edges[int(order[0])], stamp=stamps[order[0]])
    for k in order[1:]:
        tree.set_transform("m", edges[int(k)], stamp=float(stamps[k]))
    got_stamps, got = tree.samples("m")
    np.testing.assert_array_equal(got_stamps, stamps)
    np.testing.assert_array_equal(got.dual_quaternion, edges.dual_quaternion)
    assert tree.time_range("m") == (0.0, 19.0)
    tree.set_transform("m", Transform.from_translation([5, 5, 5]), stamp=7.0)
    assert len(tree.samples("m")[0]) == 20
    np.testing.assert_allclose(tree.pose("m", relative_to="w", at=7.0).translation, [5, 5, 5])
    # a bulk insert: shuffled, with a repeat (the later one wins)
    bulk = FrameTree()
    bulk.add_frame("w")
    bulk.add_frame("m", "w", interpolation="linear")
    shuffled = np.append(order, order[0])
    doubled = Transform.concatenate([edges[order], Transform.from_translation([9, 9, 9])])
    bulk.set_transform("m", doubled, stamp=stamps[shuffled])
    bulk_stamps, bulk_edges = bulk.samples("m")
    np.testing.assert_array_equal(bulk_stamps, stamps)
    want = edges.dual_quaternion.copy()
    want[order[0]] = Transform.from_translation([9, 9, 9]).dual_quaternion
    np.testing.assert_array_equal(bulk_edges.dual_quaternion, want)


def test_history_window_keeps_only_recent_samples_and_refuses_older_ones():
    tree = FrameTree(history=1.0)
    tree.add_frame("w")
    tree.add_frame("m", "w", Transform.identity(), stamp=0.0)
    for t in np.arange(0.5, 3.01, 0.5):
        tree.set_transform("m", Transform.from_translation([t, 0, 0]), stamp=float(t))
    assert tree.time_range("m") == (2.0, 3.0)
    with pytest.raises(FrameTreeError, match="older than the history window") as err:
        tree.set_transform("m", Transform.identity(), stamp=1.5)
    assert "'m'" in str(err.value) and "1.5" in str(err.value)
    tree.set_transform("m", Transform.from_translation([7, 0, 0]), stamp=2.0)  # at the edge: kept
    with pytest.raises(ExtrapolationError):
        tree.pose("m", relative_to="w", at=1.9)
    tree.set_transform("m", Transform.identity(), stamp=10.0)
    assert tree.time_range("m") == (10.0, 10.0)
    for bad in (-1, "10", float("nan"), True):
        with pytest.raises(FrameTreeError, match="history"):
            FrameTree(history=bad)


def test_extrapolation_tolerance_is_opt_in_and_holds_the_end_sample(two_samples):
    _, rots, trans = two_samples
    tree = FrameTree(extrapolation=0.1)
    tree.add_frame("world")
    tree.add_frame("arm", "world", tf(rots, trans), stamp=[10.0, 20.0])
    np.testing.assert_allclose(tree.pose("arm", relative_to="world", at=20.05).translation, trans[1], atol=1e-12)
    np.testing.assert_allclose(tree.pose("arm", relative_to="world", at=9.95).translation, trans[0], atol=1e-12)
    with pytest.raises(ExtrapolationError):
        tree.pose("arm", relative_to="world", at=20.2)
    assert FrameTree().extrapolation == 0.0


def test_static_and_dynamic_sets_are_not_mixed_silently():
    tree = FrameTree()
    tree.add_frame("w")
    tree.add_frame("s", "w", Transform.from_translation([1, 0, 0]))
    with pytest.raises(FrameTreeError, match=r"'s' is static.*make_dynamic\('s'\)"):
        tree.set_transform("s", Transform.identity(), stamp=1.0)
    tree.make_dynamic("s", stamp=0.0)
    assert tree.is_dynamic("s") and tree.time_range("s") == (0.0, 0.0)
    with pytest.raises(FrameTreeError, match=r"'s' is dynamic.*stamp=t.*make_static\('s'\)"):
        tree.set_transform("s", Transform.identity())
    tree.set_transform("s", Transform.from_translation([3, 0, 0]), stamp=2.0)
    np.testing.assert_allclose(tree.pose("s", relative_to="w", at=1.0).translation, [2, 0, 0])
    tree.make_static("s")
    assert not tree.is_dynamic("s") and tree.interpolation("s") is None
    np.testing.assert_allclose(tree.pose("s", relative_to="w").translation, [3, 0, 0])
    with pytest.raises(FrameTreeError, match="root"):
        tree.add_frame("r", stamp=0.0)
    with pytest.raises(FrameTreeError, match="interpolation"):
        tree.add_frame("x", "w", Transform.identity(), stamp=0.0, interpolation="cubic")
    with pytest.raises(FrameTreeError, match="stamp"):
        tree.add_frame("x", "w", Transform.identity(), stamp="noon")
    with pytest.raises(FrameTreeError, match="stamp=t"):
        tree.add_frame("x", "w", Transform.identity(), interpolation="linear")


def test_static_frames_under_a_moving_one_follow_it_and_caches_stay_right():
    tree = FrameTree()
    tree.add_frame("w")
    tree.add_frame("table", "w", Transform.from_translation([0, 0, 1]))
    tree.add_frame("spin", "table", Transform.identity(), stamp=0.0)
    tree.set_transform("spin", Transform.from_axis_angle([0, 0, 1], math.pi / 2), stamp=1.0)
    tree.add_frame("cup", "spin", Transform.from_translation([1, 0, 0]))
    tree.add_frame("handle", "cup", Transform.from_translation([0.1, 0, 0]))
    np.testing.assert_allclose(tree.pose("handle", relative_to="cup").translation, [0.1, 0, 0])
    np.testing.assert_allclose(tree.pose("handle", relative_to="w", at=1.0).translation, [0, 1.1, 1], atol=1e-12)
    tree.set_transform("cup", Transform.from_translation([2, 0, 0]))  # a static edit under the moving frame
    np.testing.assert_allclose(tree.pose("handle", relative_to="w", at=1.0).translation, [0, 2.1, 1], atol=1e-12)
    poses = tree.poses(["handle", "cup", "table"], relative_to="w", at=1.0)
    np.testing.assert_allclose(poses.translation, [[0, 2.1, 1], [0, 2, 1], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(tree.poses(relative_to="w").translation[-1], [0, 2.1, 1], atol=1e-12)
    # make_dynamic / make_static re-anchor the subtree
    tree.make_dynamic("table", stamp=0.0)
    tree.set_transform("table", Transform.from_translation([0, 0, 3]), stamp=1.0)
    np.testing.assert_allclose(tree.pose("handle", relative_to="w", at=1.0).translation, [0, 2.1, 3], atol=1e-12)
    tree.make_static("spin", Transform.identity())
    np.testing.assert_allclose(tree.pose("handle", relative_to="table").translation, [2.1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(tree.pose("handle", relative_to="w", at=0.5).translation, [2.1, 0, 2], atol=1e-12)
    # a static query at an array of times gives a stack of the same pose
    assert len(tree.pose("handle", relative_to="cup", at=[0.0, 1.0, 2.0])) == 3


def test_copy_reparent_and_remove_keep_histories_apart():
    tree = FrameTree()
    tree.add_frame("w")
    tree.add_frame("a", "w", Transform.identity())
    tree.add_frame("m", "w", Transform.from_translation([1, 0, 0]), stamp=0.0)
    other = tree.copy()
    other.set_transform("m", Transform.from_translation([2, 0, 0]), stamp=1.0)
    assert tree.time_range("m") == (0.0, 0.0) and other.time_range("m") == (0.0, 1.0)
    with pytest.raises(FrameTreeError, match="keep='transform'"):
        tree.reparent("m", "a")
    tree.reparent("m", "a", keep="transform")
    assert tree.parent("m") == "a" and tree.is_dynamic("m")
    tree.remove_frame("m")
    tree.add_frame("n", "w", Transform.from_translation([4, 0, 0]))  # may reuse m's slot
    assert not tree.is_dynamic("n")
    np.testing.assert_allclose(tree.pose("n", relative_to="w").translation, [4, 0, 0])
    with pytest.raises(FrameTreeError, match="static"):
        tree.samples("n")


def test_a_copy_shares_samples_until_either_side_writes():
    """``copy`` is O(1) a history (the service copies its tree for each big read): every write,
    on either side, leaves the other's samples exactly as they were (append, replace at a held
    stamp, insert out of order, remove, a window cut, ScLERP's cached deltas)."""
    def held(t: FrameTree) -> tuple[list, list]:
        stamps, samples = t.samples("m")
        return stamps.tolist(), samples.dual_quaternion.tolist()

    turns = Transform.from_axis_angle([0, 0, 1], np.linspace(0, 3, 12), translation=np.eye(3)[np.arange(12) % 3])

    def built() -> FrameTree:
        tree = FrameTree(history=100.0)
        tree.add_frame("w")
        tree.add_frame("m", "w")
        tree.make_dynamic("m", interpolation="sclerp")
        tree.set_transform("m", turns, stamp=np.arange(12.0))
        tree.pose("m", relative_to="w", at=5.5)  # builds the cached deltas, then shared by the copy
        return tree

    writes = [lambda t: t.set_transform("m", turns[0], stamp=20.0),  # append
              lambda t: t.set_transform("m", turns[5], stamp=3.0),  # replace
              lambda t: t.set_transform("m", turns[7], stamp=4.5),  # out of order
              lambda t: t.remove_sample("m", 2.0),
              lambda t: t.set_transform("m", turns[:3], stamp=np.arange(200.0, 203.0))]  # cuts the window
    for write in writes:
        for writer in ("original", "copy"):
            tree = built()
            other = tree.copy()
            target, kept = (tree, other) if writer == "original" else (other, tree)
            before = held(kept), kept.pose("m", relative_to="w", at=kept.time_range("m")[0] + 0.5).dual_quaternion
            write(target)
            assert held(target) != before[0]
            assert held(kept) == before[0], (write, writer)
            at = kept.time_range("m")[0] + 0.5
            assert np.array_equal(kept.pose("m", relative_to="w", at=at).dual_quaternion, before[1])


def test_bad_times_and_missing_paths_through_moving_frames_are_clear_errors():
    tree = FrameTree()
    tree.add_frame("w")
    tree.add_frame("m", "w", Transform.identity(), stamp=0.0)
    tree.add_frame("other")
    tree.add_frame("n", "other", Transform.identity(), stamp=0.0)
    with pytest.raises(NoPathError):
        tree.pose("m", relative_to="n")
    with pytest.raises(NoPathError):
        tree.poses(["m", "n"], relative_to="w", at=0.0)
    for bad in ("noon", float("nan"), [[0.0]], [0.0, float("inf")]):
        with pytest.raises(FrameTreeError, match="at: expected a finite time in seconds"):
            tree.pose("m", relative_to="w", at=bad)
    with pytest.raises(FrameTreeError, match="source_at: expected a finite time"):
        tree.pose("m", relative_to="w", at=0.0, source_at="then", fixed="w")
    with pytest.raises(UnknownFrameError):
        tree.pose("m", relative_to="w", at=0.0, fixed="nowhere")
