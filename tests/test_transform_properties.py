"""Hypothesis properties of Transform, against 4×4 matrices and scipy.

Every property compares frametree with an oracle built here (numpy 4×4 products,
scipy Rotation / Slerp) or with an algebraic law (associativity, inverse, powers).
Stacks are checked item by item against singles.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from quick import examples
from scipy.spatial.transform import Rotation, Slerp

from frametree import Transform, TransformError

SETTINGS = settings(
    max_examples=examples(60), deadline=None, suppress_health_check=[HealthCheck.too_slow]
)

coord = st.floats(-100, 100, allow_nan=False, allow_infinity=False)
unit = st.floats(-1, 1, allow_nan=False, allow_infinity=False)


@st.composite
def quaternions(draw):
    q = np.array([draw(unit) for _ in range(4)])
    assume(np.linalg.norm(q) > 0.1)
    return q


@st.composite
def components(draw):
    """(translation, rotation wxyz unnormalised) and its 4x4 oracle."""
    t = np.array([draw(coord) for _ in range(3)])
    q = draw(quaternions())
    return t, q


def make(tq):
    t, q = tq
    return Transform.from_components(translation=t, rotation=q)


def oracle(tq):
    t, q = tq
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat(q, scalar_first=True).as_matrix()
    m[:3, 3] = t
    return m


def matrix_of(tf):
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat(tf.rotation, scalar_first=True).as_matrix()
    m[:3, 3] = tf.translation
    return m


def close(a, b, atol=1e-8):
    np.testing.assert_allclose(a, b, atol=atol, rtol=1e-9)


points = st.lists(st.tuples(coord, coord, coord), min_size=1, max_size=8).map(np.array)
transforms = components()


# --- algebra ---------------------------------------------------------------------------


@SETTINGS
@given(transforms, transforms, transforms)
def test_associativity(a, b, c):
    A, B, C = make(a), make(b), make(c)
    assert ((A * B) * C).approx_equal(A * (B * C), atol=1e-8)
    close(matrix_of((A * B) * C), oracle(a) @ oracle(b) @ oracle(c), atol=1e-8)


@SETTINGS
@given(transforms)
def test_inverse(a):
    A = make(a)
    ident = Transform.identity()
    assert (A * A.inv()).approx_equal(ident, atol=1e-9)
    assert (A.inv() * A).approx_equal(ident, atol=1e-9)
    close(matrix_of(A.inv()), np.linalg.inv(oracle(a)), atol=1e-9)
    assert A.inv().inv().approx_equal(A, atol=1e-9)


@SETTINGS
@given(transforms, transforms)
def test_product_is_matrix_product(a, b):
    close(matrix_of(make(a) * make(b)), oracle(a) @ oracle(b), atol=1e-8)
    close((make(a) * make(b)).as_matrix(), oracle(a) @ oracle(b), atol=1e-8)


@SETTINGS
@given(transforms, points)
def test_apply_against_matrix(a, pts):
    A = make(a)
    M = oracle(a)
    hom = np.c_[pts, np.ones(len(pts))]
    close(A.apply(pts), (M @ hom.T).T[:, :3], atol=1e-8)
    close(A.apply(pts[0]), (M @ hom[0])[:3], atol=1e-8)
    close(A.as_matrix(), M, atol=1e-12)


@SETTINGS
@given(transforms, transforms, points)
def test_apply_of_product_is_apply_of_apply(a, b, pts):
    A, B = make(a), make(b)
    close((A * B).apply(pts), A.apply(B.apply(pts)), atol=1e-8)


@SETTINGS
@given(transforms, transforms)
def test_minus_sigma_is_the_same_transform(a, b):
    A = make(a)
    neg = Transform.from_dual_quaternion(-A.dual_quaternion)
    np.testing.assert_allclose(neg.dual_quaternion, -A.dual_quaternion, atol=1e-14)  # kept
    assert A.approx_equal(neg)
    assert neg.approx_equal(A)
    close(neg.as_matrix(), oracle(a), atol=1e-12)
    B = make(b)
    assert (neg * B).approx_equal(A * B, atol=1e-8)
    assert (B * neg).approx_equal(B * A, atol=1e-8)
    assert neg.inv().approx_equal(A.inv(), atol=1e-9)


@SETTINGS
@given(transforms, transforms)
def test_approx_equal_tells_different_transforms_apart(a, b):
    Ma, Mb = oracle(a), oracle(b)
    assume(np.abs(Ma - Mb).max() > 1e-6)
    assert not make(a).approx_equal(make(b))


# --- round trips -----------------------------------------------------------------------


@SETTINGS
@given(transforms)
def test_matrix_round_trip(a):
    A = make(a)
    back = Transform.from_matrix(A.as_matrix())
    assert back.approx_equal(A, atol=1e-10)
    close(back.as_matrix(), oracle(a), atol=1e-10)
    back_r = Transform.from_rotation_matrix(A.as_rotation_matrix(), translation=A.translation)
    assert back_r.approx_equal(A, atol=1e-10)


@SETTINGS
@given(transforms)
def test_matrix_of_scipy_round_trip(a):
    M = oracle(a)
    close(Transform.from_matrix(M).as_matrix(), M, atol=1e-10)


@SETTINGS
@given(transforms)
def test_log_exp_round_trip(a):
    A = make(a)
    _, angle = A.as_axis_angle()
    twist = A.log()
    assert np.shape(twist) == (6,)
    assert Transform.exp(twist).approx_equal(A, atol=1e-7)


@SETTINGS
@given(transforms)
def test_exp_half_log_is_a_square_root(a):
    A = make(a)
    axis, angle = A.as_axis_angle()
    assume(angle < np.pi - 1e-3)  # the half turn has two square roots
    half = Transform.exp(0.5 * np.asarray(A.log()))
    assert (half * half).approx_equal(A, atol=1e-7)


@pytest.mark.parametrize("angle", [0.1, 1e-3, 1e-9, 0.0])
def test_log_exp_round_trip_small_angles_ok(angle):
    A = Transform.from_axis_angle([1, 0, 0], angle, translation=[0, 0, 100])
    assert Transform.exp(A.log()).approx_equal(A, atol=1e-8)


@pytest.mark.parametrize("angle", [1e-4, 1e-5, 1e-6])
def test_log_exp_round_trip_small_angles(angle):
    A = Transform.from_axis_angle([1, 0, 0], angle, translation=[0, 0, 100])
    np.testing.assert_allclose(Transform.exp(A.log()).translation, [0, 0, 100], rtol=0, atol=1e-8)


@pytest.mark.parametrize("angle", [1e-4, 1e-5, 1e-6])
def test_interpolate_endpoint_small_angles(angle):
    A = Transform.from_axis_angle([1, 0, 0], angle, translation=[0, 0, 100])
    end = Transform.identity().interpolate(A, 1.0)
    np.testing.assert_allclose(end.translation, [0, 0, 100], rtol=0, atol=1e-8)


def test_log_of_identity_and_pure_translation():
    np.testing.assert_allclose(Transform.identity().log(), np.zeros(6), atol=1e-15)
    assert Transform.exp(np.zeros(6)).approx_equal(Transform.identity())
    t = Transform.from_translation([1.0, -2.0, 3.0])
    assert Transform.exp(t.log()).approx_equal(t, atol=1e-12)
    assert Transform.exp(0.5 * np.asarray(t.log())).approx_equal(
        Transform.from_translation([0.5, -1.0, 1.5]), atol=1e-12
    )
    # the half turn, and a half turn with a translation
    for tf in (
        Transform.from_axis_angle([0, 0, 1], np.pi),
        Transform.from_axis_angle([1, 1, 0], np.pi, translation=[1, 2, 3]),
        Transform.from_axis_angle([0, 1, 0], 1e-9, translation=[4, 5, 6]),
    ):
        assert Transform.exp(tf.log()).approx_equal(tf, atol=1e-9)


@SETTINGS
@given(transforms)
def test_rpy_round_trip(a):
    A = make(a)
    rpy = A.as_rpy()
    r, p, y = rpy
    assume(abs(abs(p) - np.pi / 2) > 1e-3)  # away from gimbal lock
    back = Transform.from_rpy(rpy, translation=A.translation)
    assert back.approx_equal(A, atol=1e-9)
    close(Rotation.from_euler("xyz", rpy).as_matrix(), oracle(a)[:3, :3], atol=1e-9)


@SETTINGS
@given(transforms, st.sampled_from(["xyz", "ZYX", "zxz", "YXY", "yzx"]))
def test_euler_round_trip_with_scipy(a, seq):
    A = make(a)
    angles = A.as_euler(seq)
    # away from gimbal lock, where the angles are not unique (scipy warns there too)
    middle = angles[1]
    if seq[0].lower() == seq[2].lower():
        assume(abs(np.sin(middle)) > 1e-3)
    else:
        assume(abs(np.cos(middle)) > 1e-3)
    close(Rotation.from_euler(seq, angles).as_matrix(), oracle(a)[:3, :3], atol=1e-8)
    assert Transform.from_euler(seq, angles, translation=A.translation).approx_equal(A, atol=1e-8)


@SETTINGS
@given(transforms)
def test_axis_angle_round_trip(a):
    A = make(a)
    axis, angle = A.as_axis_angle()
    assert 0 <= angle <= np.pi + 1e-12
    back = Transform.from_axis_angle(axis, angle, translation=A.translation)
    assert back.approx_equal(A, atol=1e-9)
    rv = Rotation.from_quat(a[1], scalar_first=True).as_rotvec()
    close(np.asarray(axis) * angle, rv, atol=1e-7) if angle < np.pi - 1e-6 else None


@SETTINGS
@given(transforms)
def test_quaternion_orders(a):
    A = make(a)
    q = a[1] / np.linalg.norm(a[1])
    close(A.as_quaternion(), q, atol=1e-12)  # the user's sign kept
    close(A.as_quaternion(order="xyzw"), np.r_[q[1:], q[0]], atol=1e-12)
    canon = A.as_quaternion(canonical=True)
    assert canon[0] >= 0
    close(Transform.from_quaternion(A.as_quaternion(order="xyzw"), order="xyzw").rotation, q, 1e-12)


# --- interpolation ---------------------------------------------------------------------


@SETTINGS
@given(transforms, transforms)
def test_interpolate_endpoints(a, b):
    A, B = make(a), make(b)
    _, angle = (A.inv() * B).as_axis_angle()
    assert A.interpolate(B, 0.0).approx_equal(A, atol=1e-8)
    assert A.interpolate(B, 1.0).approx_equal(B, atol=1e-7)


@SETTINGS
@given(quaternions(), quaternions())
def test_interpolate_pure_rotation_midpoint_is_scipy_slerp(qa, qb):
    ra = Rotation.from_quat(qa, scalar_first=True)
    rb = Rotation.from_quat(qb, scalar_first=True)
    rel_angle = (ra.inv() * rb).magnitude()
    assume(rel_angle < np.pi - 1e-4)  # the half turn has no unique shortest path
    expected = Slerp([0, 1], Rotation.concatenate([ra, rb]))(0.5)
    mid = Transform.from_quaternion(qa).interpolate(Transform.from_quaternion(qb), 0.5)
    close(mid.as_rotation_matrix(), expected.as_matrix(), atol=1e-8)
    close(mid.translation, np.zeros(3), atol=1e-9)
    # same with the other sign of the end: the shorter way round either way
    mid_neg = Transform.from_quaternion(qa).interpolate(Transform.from_quaternion(-qb), 0.5)
    close(mid_neg.as_rotation_matrix(), expected.as_matrix(), atol=1e-8)


@SETTINGS
@given(quaternions(), quaternions(), st.floats(0, 1))
def test_interpolate_pure_rotation_any_s_is_scipy_slerp(qa, qb, s):
    ra = Rotation.from_quat(qa, scalar_first=True)
    rb = Rotation.from_quat(qb, scalar_first=True)
    assume((ra.inv() * rb).magnitude() < np.pi - 1e-4)
    expected = Slerp([0, 1], Rotation.concatenate([ra, rb]))(s)
    got = Transform.from_quaternion(qa).interpolate(Transform.from_quaternion(qb), s)
    close(got.as_rotation_matrix(), expected.as_matrix(), atol=1e-8)


@SETTINGS
@given(transforms, transforms)
def test_interpolate_midpoint_is_the_screw_square_root(a, b):
    A, B = make(a), make(b)
    rel = A.inv() * B
    _, angle = rel.as_axis_angle()
    assume(angle < np.pi - 1e-3)
    mid = A.interpolate(B, 0.5)
    step = A.inv() * mid
    assert (step * step).approx_equal(rel, atol=1e-7)
    # symmetric: from the other end, the same midpoint
    assert B.interpolate(A, 0.5).approx_equal(mid, atol=1e-7)


@SETTINGS
@given(st.tuples(coord, coord, coord), st.tuples(coord, coord, coord), st.floats(0, 1))
def test_interpolate_pure_translation_is_linear(ta, tb, s):
    ta, tb = np.array(ta), np.array(tb)
    got = Transform.from_translation(ta).interpolate(Transform.from_translation(tb), s)
    close(got.translation, (1 - s) * ta + s * tb, atol=1e-8)
    close(got.rotation, [1, 0, 0, 0], atol=1e-12)


def test_interpolate_with_array_of_s_gives_a_stack():
    a = Transform.from_rpy([0.1, 0.2, 0.3], translation=[1, 2, 3])
    b = Transform.from_rpy([0.5, -0.2, 1.0], translation=[-1, 0, 5])
    s = np.linspace(0, 1, 5)
    stack = a.interpolate(b, s)
    assert len(stack) == 5
    for i, si in enumerate(s):
        assert stack[i].approx_equal(a.interpolate(b, float(si)), atol=1e-12)


# --- stacks ----------------------------------------------------------------------------


@st.composite
def stacks(draw, n=None):
    if n is None:
        n = draw(st.integers(1, 6))
    return [draw(transforms) for _ in range(n)]


def stack_of(items):
    return Transform.concatenate([make(x) for x in items])


@SETTINGS
@given(st.integers(1, 6).flatmap(lambda n: st.tuples(stacks(n), stacks(n))), points)
def test_stack_operations_match_a_loop(ab, pts):
    a_items, b_items = ab
    n = len(a_items)
    A = stack_of(a_items)
    B = stack_of(b_items)
    assert not A.single
    assert len(A) == n
    assert A.dual_quaternion.shape == (n, 8)
    prod = A * B
    inv = A.inv()
    assert len(prod) == n and len(inv) == n
    for i in range(n):
        Ai, Bi = make(a_items[i]), make(b_items[i])
        assert A[i].single
        assert A[i].approx_equal(Ai, atol=1e-12)
        assert prod[i].approx_equal(Ai * Bi, atol=1e-9)
        close(matrix_of(prod[i]), oracle(a_items[i]) @ oracle(b_items[i]), atol=1e-8)
        assert inv[i].approx_equal(Ai.inv(), atol=1e-9)
    # broadcasting a single against a stack
    S = make(b_items[0])
    left, right = S * A, A * S
    for i in range(n):
        close(matrix_of(left[i]), oracle(b_items[0]) @ oracle(a_items[i]), atol=1e-8)
        close(matrix_of(right[i]), oracle(a_items[i]) @ oracle(b_items[0]), atol=1e-8)
    # apply: one point through each, and N points pairwise
    p = pts[0]
    one = A.apply(p)
    assert one.shape == (n, 3)
    many_pts = np.resize(pts, (n, 3))
    pairwise = A.apply(many_pts)
    assert pairwise.shape == (n, 3)
    for i in range(n):
        M = oracle(a_items[i])
        close(one[i], (M @ np.r_[p, 1])[:3])
        close(pairwise[i], (M @ np.r_[many_pts[i], 1])[:3])


@SETTINGS
@given(stacks())
def test_stack_exporters_match_a_loop(items):
    A = stack_of(items)
    n = len(items)
    singles = [make(x) for x in items]
    assert A.translation.shape == (n, 3)
    assert A.rotation.shape == (n, 4)
    assert A.real.shape == (n, 4) and A.dual.shape == (n, 4)
    assert A.as_matrix().shape == (n, 4, 4)
    assert A.as_rotation_matrix().shape == (n, 3, 3)
    axes, angles = A.as_axis_angle()
    assert np.shape(axes) == (n, 3) and np.shape(angles) == (n,)
    rpy = A.as_rpy()
    eul = A.as_euler("ZYX", degrees=True)
    qx = A.as_quaternion(order="xyzw")
    qc = A.as_quaternion(canonical=True)
    for i, s in enumerate(singles):
        close(A.translation[i], s.translation, 1e-12)
        close(A.rotation[i], s.rotation, 1e-12)
        close(A.dual_quaternion[i], s.dual_quaternion, 1e-12)
        close(A.as_matrix()[i], oracle(items[i]), 1e-10)
        close(A.as_rotation_matrix()[i], oracle(items[i])[:3, :3], 1e-10)
        ax, an = s.as_axis_angle()
        close(angles[i], an, 1e-10)
        close(np.asarray(axes[i]) * angles[i], np.asarray(ax) * an, 1e-9)
        close(rpy[i], s.as_rpy(), 1e-9)
        close(eul[i], s.as_euler("ZYX", degrees=True), 1e-7)
        close(qx[i], s.as_quaternion(order="xyzw"), 1e-12)
        close(qc[i], s.as_quaternion(canonical=True), 1e-12)
    # iteration and slicing
    listed = list(A)
    assert len(listed) == n
    for i, s in enumerate(listed):
        assert s.single and s.approx_equal(singles[i], atol=1e-12)
    assert A[-1].approx_equal(singles[-1], atol=1e-12)
    sliced = A[1:]
    assert not sliced.single and len(sliced) == n - 1
    # from_dual_quaternion of the (N, 8) array gives the same stack back
    again = Transform.from_dual_quaternion(A.dual_quaternion)
    assert np.all(again.approx_equal(A, atol=1e-12))


def test_stack_of_length_one_is_a_stack():
    A = Transform.concatenate([Transform.from_translation([1, 2, 3])])
    assert not A.single
    assert len(A) == 1
    assert A.translation.shape == (1, 3)
    assert A[0].single


def test_stack_index_out_of_range():
    with pytest.raises(IndexError):
        Transform.identity(3)[3]


def test_stacks_of_different_lengths_are_refused_clearly():
    a = Transform.identity(3)
    b = Transform.identity(4)
    with pytest.raises(TransformError) as exc_info:
        a * b
    msg = str(exc_info.value)
    assert "3" in msg and "4" in msg, msg
    with pytest.raises(TransformError):
        a.apply(np.zeros((4, 3)))


def test_approx_equal_of_stacks_of_different_lengths_is_refused_clearly():
    with pytest.raises(TransformError) as exc_info:
        Transform.identity(3).approx_equal(Transform.identity(4))
    msg = str(exc_info.value)
    assert "3" in msg and "4" in msg, msg


def test_concatenate_of_stacks_and_singles():
    a = Transform.identity(2)
    b = Transform.from_translation([1, 0, 0])
    c = Transform.concatenate([a, b, a])
    assert len(c) == 5
    np.testing.assert_allclose(c.translation[2], [1, 0, 0])


# --- single values (the float fast path) agree with stacks and with 4×4 matrices -------

big = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@SETTINGS
@given(st.lists(big, min_size=3, max_size=3), st.lists(unit, min_size=4, max_size=4),
       st.lists(big, min_size=3, max_size=3), st.lists(unit, min_size=4, max_size=4),
       st.lists(big, min_size=3, max_size=3))
def test_single_values_match_the_stacked_path_and_the_matrix_oracle(t1, q1, t2, q2, p):
    assume(np.linalg.norm(q1) > 0.1 and np.linalg.norm(q2) > 0.1)
    a, b = Transform.from_components(t1, q1), Transform.from_components(t2, q2)
    sa = Transform.from_components([t1], [q1])  # a stack of one: the numpy path
    sb = Transform.from_components([t2], [q2])
    # the float path evaluates the same table in the same order as the stacked one
    np.testing.assert_allclose(a.dual_quaternion, sa.dual_quaternion[0], rtol=0, atol=1e-15 * (1 + max(map(abs, t1))))
    np.testing.assert_array_equal((a * b).dual_quaternion, (sa * sb).dual_quaternion[0])
    np.testing.assert_array_equal(a.translation, sa.translation[0])
    np.testing.assert_array_equal(a.inv().dual_quaternion, sa.inv().dual_quaternion[0])
    # and against 4×4 products of scipy's matrices
    ma, mb = oracle((np.array(t1), np.array(q1))), oracle((np.array(t2), np.array(q2)))
    scale = 1 + np.abs(ma).max() + np.abs(mb).max()
    np.testing.assert_allclose(a.as_matrix(), ma, atol=1e-12 * scale)
    np.testing.assert_allclose((a * b).as_matrix(), ma @ mb, atol=1e-12 * scale**2)
    np.testing.assert_allclose(a.inv().as_matrix(), np.linalg.inv(ma), atol=1e-9 * scale)
    np.testing.assert_allclose(a.apply(p), (ma @ [*p, 1.0])[:3], atol=1e-12 * scale * (1 + max(map(abs, p))))
    np.testing.assert_allclose(a.apply(p), sa.apply(np.array(p)[None])[0], atol=1e-12 * scale * (1 + max(map(abs, p))))
    assert Transform.from_quaternion(q1[1:] + q1[:1], order="xyzw", translation=t1) == a
    assert Transform.from_translation(t1) == Transform.from_components(np.array(t1), np.array([1.0, 0, 0, 0]))


BAD_SINGLES = [
    ([1, 2, float("nan")], [1, 0, 0, 0]), ([1, 2, float("inf")], [1, 0, 0, 0]), ([1e151, 0, 0], [1, 0, 0, 0]),
    ([1, "2", 0], [1, 0, 0, 0]), (["1", 0, 0], [1, 0, 0, 0]), ([0, 0, 0], [1, 0, None, 0]), ([1, 2], [1, 0, 0, 0]), ([[1, 2, 3]], [1, 0, 0, 0, 0]),
    ([0, 0, 0], [0, 0, 0, 0]), ([0, 0, 0], [1e-13, 0, 0, 0]), ([0, 0, 0], [float("nan"), 0, 0, 0]),
    ([0, 0, 0], [1, 0, 0]), ([0, 0, 0], [1, 0, 0, "x"]), ([0, 0, 0], [10**400, 0, 0, 0]),
    ([10**400, 0, 0], [1, 0, 0, 0]),
]


@pytest.mark.parametrize("t, r", BAD_SINGLES)
def test_single_values_are_checked_like_arrays(t, r):
    """Whatever the fast path turns away meets the checked path's message, as before."""
    with pytest.raises(TransformError) as from_list:
        Transform.from_components(t, r)
    try:
        arrays = (np.array(t), np.array(r))
    except (ValueError, OverflowError):
        return
    with pytest.raises(TransformError) as from_arrays:
        Transform.from_components(*arrays)
    assert str(from_list.value).split(", got")[0] == str(from_arrays.value).split(", got")[0]


@pytest.mark.parametrize("p", [[1, 2, float("nan")], [float("inf"), 0, 0], [1, 2], ["a", 0, 0]])
def test_apply_checks_a_single_point(p):
    with pytest.raises(TransformError):
        Transform.from_translation([1, 2, 3]).apply(p)


def test_huge_but_finite_quaternions_still_normalise():
    tf = Transform.from_quaternion([1e200, 0, 1e200, 0])
    np.testing.assert_allclose(tf.rotation, [2**-0.5, 0, 2**-0.5, 0], atol=1e-15)
    assert Transform.from_components([1, 2, 3], [1, 0, 0, 0]).rotation.tolist() == [1, 0, 0, 0]


@given(st.lists(big, min_size=3, max_size=3), st.lists(unit, min_size=4, max_size=4))
def test_written_out_single_value_products_give_the_stacked_paths_bits(t, r):
    """The single-value construction and translation, written out term by term, against numpy's
    table product of a stack of one (zeros and signs included)."""
    from frametree import _quaternion as q

    assume(np.linalg.norm(r) > 0.1)
    r = (np.array(r) / np.linalg.norm(r)).tolist()
    dq = q.dq_from_rt_scalar(r, t)
    np.testing.assert_array_equal(np.array(dq), q.dq_from_rt(np.array([r]), np.array([t]))[0])
    assert [math.copysign(1.0, v) for v in dq] == [math.copysign(1.0, v) for v in
                                                   q.dq_from_rt(np.array([r]), np.array([t]))[0]]
    np.testing.assert_array_equal(np.array(q.dq_translation_scalar(dq)), q.dq_translation(np.array([dq]))[0])
