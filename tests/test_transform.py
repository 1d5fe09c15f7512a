"""Transform constructors, exporters, invariants and input validation.

Oracles: scipy.spatial.transform (Rotation with ``scalar_first=True``, RigidTransform),
rotation matrices Rx/Ry/Rz and 4×4 homogeneous matrices written here with numpy, and
the formulas of ``CONVENTIONS.md``. Nothing here compares frametree with itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import RigidTransform, Rotation

from oracles import homogeneous
from oracles import rx as Rx
from oracles import ry as Ry
from oracles import rz as Rz

import frametree
from frametree import Transform, TransformError
from frametree._transform import unit_quaternion  # the one rule, which the scene loader shares

RNG = np.random.default_rng(20240501)


# --- oracles written here -------------------------------------------------------------


AXIS_MATRIX = {"x": Rx, "y": Ry, "z": Rz}


def matrix_of(tf: Transform) -> np.ndarray:
    """A 4×4 built from frametree's (w,x,y,z) rotation and translation by scipy."""
    return homogeneous(
        Rotation.from_quat(tf.rotation, scalar_first=True).as_matrix(), tf.translation
    )


def assert_invariant(tf: Transform, atol=1e-12):
    dq = np.atleast_2d(tf.dual_quaternion)
    assert dq.shape[-1] == 8
    assert np.all(np.isfinite(dq))
    np.testing.assert_allclose(np.linalg.norm(dq[:, :4], axis=1), 1.0, atol=atol)
    np.testing.assert_allclose(np.einsum("ij,ij->i", dq[:, :4], dq[:, 4:]), 0.0, atol=atol * 100)


def assert_same_rotation_quat(q1, q2, atol=1e-12):
    """q and −q are the same rotation."""
    q1, q2 = np.asarray(q1, float), np.asarray(q2, float)
    assert min(np.abs(q1 - q2).max(), np.abs(q1 + q2).max()) <= atol, (q1, q2)


def assert_error_says(exc_info, *given):
    """The message says what was expected and what was given."""
    msg = str(exc_info.value)
    assert "expected" in msg.lower(), msg
    assert "got" in msg.lower(), msg
    for fragment in given:
        assert fragment.lower() in msg.lower(), (fragment, msg)


def random_quat_wxyz(n=None):
    return Rotation.random(n, rng=RNG).as_quat(scalar_first=True)


# --- identity and the exception hierarchy ---------------------------------------------


def test_identity():
    tf = Transform.identity()
    assert tf.single
    np.testing.assert_array_equal(tf.dual_quaternion, [1, 0, 0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(tf.as_matrix(), np.eye(4))
    np.testing.assert_array_equal(tf.translation, np.zeros(3))
    np.testing.assert_array_equal(tf.rotation, [1, 0, 0, 0])
    np.testing.assert_allclose(tf.apply([1.0, 2.0, 3.0]), [1, 2, 3])


def test_identity_stack():
    tf = Transform.identity(5)
    assert not tf.single
    assert len(tf) == 5
    np.testing.assert_array_equal(tf.dual_quaternion, np.tile([1, 0, 0, 0, 0, 0, 0, 0], (5, 1)))
    np.testing.assert_array_equal(tf.as_matrix(), np.tile(np.eye(4), (5, 1, 1)))


def test_transform_error_is_value_error_and_frametree_error():
    assert issubclass(TransformError, ValueError)
    assert issubclass(TransformError, frametree.FrameTreeError)
    with pytest.raises(ValueError):
        Transform.from_quaternion([0, 0, 0, 0])


# --- from_components / from_translation / from_quaternion -----------------------------


@pytest.mark.parametrize("seed", range(5))
def test_from_components_against_scipy(seed):
    rng = np.random.default_rng(seed)
    t = rng.uniform(-10, 10, 3)
    rot = Rotation.random(rng=rng)
    q = rot.as_quat(scalar_first=True)
    tf = Transform.from_components(translation=t, rotation=q)
    assert_invariant(tf)
    np.testing.assert_allclose(tf.translation, t, atol=1e-12)
    np.testing.assert_allclose(tf.rotation, q, atol=1e-12)  # the user's sign is kept
    np.testing.assert_allclose(tf.as_matrix(), homogeneous(rot.as_matrix(), t), atol=1e-12)
    np.testing.assert_allclose(tf.as_rotation_matrix(), rot.as_matrix(), atol=1e-12)
    # scipy's RigidTransform: same dual quaternion convention (d = ½ t r).
    rt = RigidTransform.from_components(t, rot)
    expected_dq = rt.as_dual_quat(scalar_first=True)
    assert_same_rotation_quat(tf.dual_quaternion, expected_dq, atol=1e-12)
    # and the formula d = ½ t r written out with scipy-free numbers
    np.testing.assert_allclose(
        tf.dual_quaternion[4:], 0.5 * hamilton(np.r_[0.0, t], q), atol=1e-12
    )


def hamilton(a, b):
    aw, av = a[0], np.asarray(a[1:])
    bw, bv = b[0], np.asarray(b[1:])
    return np.r_[aw * bw - av @ bv, aw * bv + bw * av + np.cross(av, bv)]


def test_from_components_defaults():
    tf = Transform.from_components()
    np.testing.assert_allclose(tf.dual_quaternion, [1, 0, 0, 0, 0, 0, 0, 0])
    tf = Transform.from_components(translation=[1, 2, 3])
    np.testing.assert_allclose(tf.translation, [1, 2, 3])
    np.testing.assert_allclose(tf.rotation, [1, 0, 0, 0])
    q = random_quat_wxyz()
    tf = Transform.from_components(rotation=q)
    np.testing.assert_allclose(tf.translation, 0, atol=1e-15)
    np.testing.assert_allclose(tf.rotation, q, atol=1e-12)


def test_from_translation():
    tf = Transform.from_translation([1.5, -2.0, 3.25])
    assert_invariant(tf)
    np.testing.assert_allclose(tf.translation, [1.5, -2.0, 3.25])
    np.testing.assert_allclose(tf.dual_quaternion, [1, 0, 0, 0, 0, 0.75, -1.0, 1.625])
    np.testing.assert_allclose(tf.as_matrix(), homogeneous(np.eye(3), [1.5, -2.0, 3.25]))


def test_from_quaternion_wxyz_and_xyzw():
    rot = Rotation.random(rng=RNG)
    xyzw = rot.as_quat()  # scipy's default order
    wxyz = rot.as_quat(scalar_first=True)
    a = Transform.from_quaternion(wxyz)
    b = Transform.from_quaternion(wxyz, order="wxyz")
    c = Transform.from_quaternion(xyzw, order="xyzw")
    for tf in (a, b, c):
        assert_invariant(tf)
        np.testing.assert_allclose(tf.rotation, wxyz, atol=1e-12)
        np.testing.assert_allclose(tf.as_rotation_matrix(), rot.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(c.as_quaternion(order="xyzw"), xyzw, atol=1e-12)
    np.testing.assert_allclose(c.as_quaternion(), wxyz, atol=1e-12)
    np.testing.assert_allclose(c.as_quaternion(order="wxyz"), wxyz, atol=1e-12)


def test_from_quaternion_with_translation():
    q = random_quat_wxyz()
    t = np.array([3.0, -1.0, 0.5])
    tf = Transform.from_quaternion(q, translation=t)
    np.testing.assert_allclose(tf.translation, t, atol=1e-12)
    np.testing.assert_allclose(
        tf.as_matrix(),
        homogeneous(Rotation.from_quat(q, scalar_first=True).as_matrix(), t),
        atol=1e-12,
    )


def test_from_quaternion_order_xyzw_really_reorders():
    # 90° about z: wxyz = (c, 0, 0, s). Read as xyzw the same numbers are a turn about x.
    c = s = math.sqrt(0.5)
    as_wxyz = Transform.from_quaternion([c, 0, 0, s], order="wxyz")
    as_xyzw = Transform.from_quaternion([c, 0, 0, s], order="xyzw")
    np.testing.assert_allclose(as_wxyz.as_rotation_matrix(), Rz(math.pi / 2), atol=1e-12)
    np.testing.assert_allclose(as_xyzw.as_rotation_matrix(), Rx(math.pi / 2), atol=1e-12)


def test_user_sign_is_kept_but_minus_q_is_the_same_rotation():
    q = np.array([-0.5, 0.5, -0.5, 0.5])
    tf = Transform.from_quaternion(q)
    np.testing.assert_allclose(tf.rotation, q, atol=1e-15)  # never flip a value a user wrote
    np.testing.assert_allclose(
        tf.as_rotation_matrix(), Transform.from_quaternion(-q).as_rotation_matrix(), atol=1e-12
    )
    assert tf.as_quaternion(canonical=True)[0] > 0
    np.testing.assert_allclose(tf.as_quaternion(canonical=True), -q, atol=1e-15)


def test_unnormalised_quaternion_is_normalised():
    q = np.array([2.0, 0.0, 2.0, 0.0])
    tf = Transform.from_quaternion(q, translation=[1, 2, 3])
    assert_invariant(tf)
    np.testing.assert_allclose(tf.rotation, q / np.linalg.norm(q), atol=1e-15)
    np.testing.assert_allclose(tf.translation, [1, 2, 3], atol=1e-12)


# --- axis-angle, rpy, euler ------------------------------------------------------------


@pytest.mark.parametrize(
    "axis, angle_deg",
    [([0, 2, 0], 30), ([3, 0, 0], -45), ([0, 0, 0.1], 170), ([1, 2, 3], 77), ([-1, 1, 5], 359)],
)
def test_from_axis_angle_non_unit_axis_degrees_and_radians(axis, angle_deg):
    axis = np.asarray(axis, float)
    unit = axis / np.linalg.norm(axis)
    expected = Rotation.from_rotvec(unit * math.radians(angle_deg)).as_matrix()
    deg = Transform.from_axis_angle(axis, angle_deg, degrees=True)
    rad = Transform.from_axis_angle(axis, math.radians(angle_deg))
    for tf in (deg, rad):
        assert_invariant(tf)
        np.testing.assert_allclose(tf.as_rotation_matrix(), expected, atol=1e-12)
        np.testing.assert_allclose(tf.translation, 0, atol=1e-15)
    # q = (cos θ/2, sin θ/2 · axis), up to sign
    half = math.radians(angle_deg) / 2
    assert_same_rotation_quat(deg.rotation, np.r_[math.cos(half), math.sin(half) * unit], 1e-12)


def test_from_axis_angle_with_translation():
    tf = Transform.from_axis_angle([0, 0, 1], 90, degrees=True, translation=[1, 0, 0])
    np.testing.assert_allclose(tf.as_matrix(), homogeneous(Rz(math.pi / 2), [1, 0, 0]), atol=1e-12)
    # rotate first, then translate
    np.testing.assert_allclose(tf.apply([1, 0, 0]), [1, 1, 0], atol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_from_rpy_is_rz_ry_rx(seed):
    rng = np.random.default_rng(100 + seed)
    r, p, y = rng.uniform(-math.pi, math.pi, 3)
    expected = Rz(y) @ Ry(p) @ Rx(r)
    tf = Transform.from_rpy([r, p, y])
    assert_invariant(tf)
    np.testing.assert_allclose(tf.as_rotation_matrix(), expected, atol=1e-12)
    tf_deg = Transform.from_rpy(np.degrees([r, p, y]), degrees=True, translation=[1, 2, 3])
    np.testing.assert_allclose(tf_deg.as_matrix(), homogeneous(expected, [1, 2, 3]), atol=1e-12)
    # scipy: extrinsic xyz is the same thing
    np.testing.assert_allclose(
        expected, Rotation.from_euler("xyz", [r, p, y]).as_matrix(), atol=1e-12
    )


def test_from_rpy_single_axes():
    np.testing.assert_allclose(
        Transform.from_rpy([90, 0, 0], degrees=True).as_rotation_matrix(), Rx(math.pi / 2), atol=1e-12
    )
    np.testing.assert_allclose(
        Transform.from_rpy([0, 90, 0], degrees=True).as_rotation_matrix(), Ry(math.pi / 2), atol=1e-12
    )
    np.testing.assert_allclose(
        Transform.from_rpy([0, 0, 90], degrees=True).as_rotation_matrix(), Rz(math.pi / 2), atol=1e-12
    )


EULER_SEQS = ["xyz", "zyx", "zxz", "yzy", "xzy", "XYZ", "ZYX", "ZXZ", "XZX", "YXZ"]


@pytest.mark.parametrize("seq", EULER_SEQS)
def test_from_euler_against_matrices_and_scipy(seq):
    rng = np.random.default_rng(len(seq) * 7 + ord(seq[0]))
    angles = rng.uniform(-math.pi, math.pi, len(seq))
    mats = [AXIS_MATRIX[c.lower()](a) for c, a in zip(seq, angles)]
    if seq.islower():  # extrinsic: the first turn is applied first, about fixed axes
        expected = np.eye(3)
        for m in mats:
            expected = m @ expected
    else:  # intrinsic: about moving axes, R = R1 R2 R3
        expected = np.eye(3)
        for m in mats:
            expected = expected @ m
    np.testing.assert_allclose(expected, Rotation.from_euler(seq, angles).as_matrix(), atol=1e-12)
    tf = Transform.from_euler(seq, angles)
    assert_invariant(tf)
    np.testing.assert_allclose(tf.as_rotation_matrix(), expected, atol=1e-12)
    tf_deg = Transform.from_euler(seq, np.degrees(angles), degrees=True, translation=[0, 1, 0])
    np.testing.assert_allclose(tf_deg.as_matrix(), homogeneous(expected, [0, 1, 0]), atol=1e-12)


def test_lowercase_and_uppercase_euler_differ():
    angles = [0.3, -0.7, 1.1]
    ext = Transform.from_euler("xyz", angles)
    intr = Transform.from_euler("XYZ", angles)
    assert not ext.approx_equal(intr, atol=1e-6)
    # intrinsic XYZ(a, b, c) == extrinsic zyx(c, b, a)
    assert intr.approx_equal(Transform.from_euler("zyx", angles[::-1]), atol=1e-12)


@pytest.mark.parametrize("seq", ["xyq", "xYz", "xxz", "", "wxyz", 3])
def test_from_euler_bad_sequence(seq):
    with pytest.raises((ValueError, TypeError)):
        Transform.from_euler(seq, [0.1, 0.2, 0.3])


def test_from_euler_wrong_number_of_angles():
    with pytest.raises(ValueError):
        Transform.from_euler("xyz", [0.1, 0.2])


# --- rotation matrices and 4x4 matrices ------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_from_rotation_matrix_and_from_matrix(seed):
    rng = np.random.default_rng(200 + seed)
    rot = Rotation.random(rng=rng)
    R = rot.as_matrix()
    t = rng.uniform(-5, 5, 3)
    a = Transform.from_rotation_matrix(R)
    b = Transform.from_rotation_matrix(R, translation=t)
    c = Transform.from_matrix(homogeneous(R, t))
    for tf in (a, b, c):
        assert_invariant(tf)
        np.testing.assert_allclose(tf.as_rotation_matrix(), R, atol=1e-12)
        assert_same_rotation_quat(tf.rotation, rot.as_quat(scalar_first=True), 1e-12)
    np.testing.assert_allclose(a.translation, 0, atol=1e-15)
    np.testing.assert_allclose(b.translation, t, atol=1e-12)
    np.testing.assert_allclose(c.translation, t, atol=1e-12)
    np.testing.assert_allclose(c.as_matrix(), homogeneous(R, t), atol=1e-12)


def test_rotation_from_a_matrix_is_canonical():
    # A matrix carries no sign: the library generates the quaternion, so w >= 0.
    for seed in range(20):
        R = Rotation.random(rng=np.random.default_rng(seed)).as_matrix()
        assert Transform.from_rotation_matrix(R).rotation[0] >= 0
        assert Transform.from_matrix(homogeneous(R, [1, 2, 3])).rotation[0] >= 0


@pytest.mark.parametrize(
    "R, expected",
    [
        (np.diag([1.0, -1, -1]), [0, 1, 0, 0]),
        (np.array([[0, -1, 0], [-1, 0, 0], [0, 0, -1.0]]), [0, math.sqrt(0.5), -math.sqrt(0.5), 0]),
        (np.array([[-1, 0, 0], [0, 0, -1], [0, -1, 0.0]]), [0, 0, math.sqrt(0.5), -math.sqrt(0.5)]),
    ],
)
def test_canonical_half_turn_first_non_zero_of_xyz_positive(R, expected):
    # w = 0: the first non-zero of x, y, z is positive (as scipy does)
    np.testing.assert_allclose(
        R, Rotation.from_quat(expected, scalar_first=True).as_matrix(), atol=1e-15
    )
    np.testing.assert_allclose(Transform.from_rotation_matrix(R).rotation, expected, atol=1e-15)
    np.testing.assert_allclose(
        Transform.from_quaternion(-np.array(expected)).as_quaternion(canonical=True), expected, atol=1e-15
    )
    np.testing.assert_allclose(
        Rotation.from_matrix(R).as_quat(scalar_first=True, canonical=True), expected, atol=1e-15
    )


def test_from_matrix_half_turns():
    for R in (Rx(math.pi), Ry(math.pi), Rz(math.pi), Rotation.from_rotvec([math.pi / math.sqrt(2)] * 2 + [0]).as_matrix()):
        tf = Transform.from_matrix(homogeneous(R, [0.5, 0, 0]))
        assert_invariant(tf)
        np.testing.assert_allclose(tf.as_rotation_matrix(), R, atol=1e-12)


def test_from_matrix_accepts_float32_and_lists():
    m = homogeneous(Rz(0.3), [1, 2, 3])
    tf = Transform.from_matrix(m.tolist())
    np.testing.assert_allclose(tf.as_matrix(), m, atol=1e-12)
    tf32 = Transform.from_matrix(m.astype(np.float32))
    np.testing.assert_allclose(tf32.as_matrix(), m, atol=1e-6)
    assert_invariant(tf32)


@pytest.mark.parametrize(
    "bad, label",
    [
        (homogeneous(2 * np.eye(3), [0, 0, 0]), "uniform scale"),
        (homogeneous(np.diag([1.0, 1.0, 3.0]), [0, 0, 0]), "non-uniform scale"),
        (homogeneous(np.diag([-1.0, 1.0, 1.0]), [0, 0, 0]), "reflection"),
        (homogeneous(-Rz(0.4), [1, 0, 0]), "reflection (det -1)"),
        (homogeneous(np.array([[1, 0.5, 0], [0, 1, 0], [0, 0, 1.0]]), [0, 0, 0]), "shear"),
        (np.r_[homogeneous(Rz(0.2), [1, 2, 3])[:3], [[0, 0, 1, 1]]], "bottom row"),
        (np.r_[homogeneous(Rz(0.2), [1, 2, 3])[:3], [[0, 0, 0, 2]]], "bottom row w"),
        (np.r_[homogeneous(Rz(0.2), [1, 2, 3])[:3], [[0.1, 0, 0, 1]]], "projective"),
        (np.zeros((4, 4)), "zeros"),
    ],
)
def test_from_matrix_refuses_non_rigid(bad, label):
    with pytest.raises(TransformError) as exc_info:
        Transform.from_matrix(bad)
    assert_error_says(exc_info)
    msg = str(exc_info.value).lower()
    if "reflection" in label:
        assert "reflection" in msg or "determinant -1" in msg, msg
    if "scale" in label:
        assert "scale" in msg or "length" in msg, msg
    if "bottom" in label:
        assert "bottom row" in msg, msg


def test_from_matrix_message_for_bottom_row_shows_what_was_given():
    m = homogeneous(Rz(0.2), [1, 2, 3])
    m[3] = [0, 0, 1, 1]
    with pytest.raises(TransformError) as exc_info:
        Transform.from_matrix(m)
    assert_error_says(exc_info)
    assert "bottom" in str(exc_info.value).lower() or "row" in str(exc_info.value).lower()


@pytest.mark.parametrize("shape", [(3, 3), (3, 4), (4, 3), (16,), (4, 4, 4, 4)])
def test_from_matrix_wrong_shape(shape):
    m = np.zeros(shape)
    with pytest.raises(TransformError) as exc_info:
        Transform.from_matrix(m)
    assert_error_says(exc_info, str(shape))


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_from_matrix_non_finite(value):
    m = homogeneous(Rz(0.2), [1, 2, 3])
    m[0, 3] = value
    with pytest.raises(TransformError) as exc_info:
        Transform.from_matrix(m)
    assert_error_says(exc_info)


@pytest.mark.parametrize(
    "R",
    [2 * np.eye(3), np.diag([-1.0, 1, 1]), np.diag([1.0, 1, 0]), np.full((3, 3), np.nan)],
)
def test_from_rotation_matrix_refuses_non_rotation(R):
    with pytest.raises(TransformError) as exc_info:
        Transform.from_rotation_matrix(R)
    assert_error_says(exc_info)


@pytest.mark.parametrize("shape", [(4, 4), (2, 2), (9,)])
def test_from_rotation_matrix_wrong_shape(shape):
    with pytest.raises(TransformError) as exc_info:
        Transform.from_rotation_matrix(np.eye(*shape) if len(shape) == 2 else np.ones(shape))
    assert_error_says(exc_info, str(shape))


# --- dual quaternions --------------------------------------------------------------------


def test_from_dual_quaternion_unit_input_is_kept():
    rot = Rotation.random(rng=RNG)
    t = np.array([1.0, -2.0, 0.5])
    dq = RigidTransform.from_components(t, rot).as_dual_quat(scalar_first=True)
    tf = Transform.from_dual_quaternion(dq)
    assert_invariant(tf)
    np.testing.assert_allclose(tf.dual_quaternion, dq, atol=1e-12)
    np.testing.assert_allclose(tf.translation, t, atol=1e-12)
    np.testing.assert_allclose(tf.as_rotation_matrix(), rot.as_matrix(), atol=1e-12)
    # minus sigma as written is kept (not flipped), and is the same transform
    neg = Transform.from_dual_quaternion(-dq)
    np.testing.assert_allclose(neg.dual_quaternion, -dq, atol=1e-12)
    np.testing.assert_allclose(neg.as_matrix(), tf.as_matrix(), atol=1e-12)
    # Transform(dq) is from_dual_quaternion(dq)
    np.testing.assert_allclose(Transform(dq).dual_quaternion, dq, atol=1e-12)


def test_from_dual_quaternion_normalises_by_the_conventions_rule():
    # r = a/|a|, d = b/|a| − r (r·b)/|a|: keeps the translation, restores r·d = 0.
    a = np.array([1.0, 0.4, -0.3, 0.2]) * 1.7
    b = np.array([0.9, -0.2, 0.3, 0.5])  # not orthogonal to a
    assert abs(a @ b) > 0.5
    na = np.linalg.norm(a)
    r = a / na
    d = b / na - r * (r @ b) / na
    tf = Transform.from_dual_quaternion(np.r_[a, b])
    assert_invariant(tf)
    np.testing.assert_allclose(tf.real, r, atol=1e-12)
    np.testing.assert_allclose(tf.dual, d, atol=1e-12)
    # the translation kept: vector part of 2 b a* / |a|^2
    a_conj = a * [1, -1, -1, -1]
    t = 2 * hamilton(b, a_conj)[1:] / na**2
    np.testing.assert_allclose(tf.translation, t, atol=1e-12)


def test_dual_quaternion_exporters():
    rot = Rotation.from_euler("zyx", [0.3, 0.2, 0.1])
    t = [0.1, 0.2, 0.3]
    tf = Transform.from_components(t, rot.as_quat(scalar_first=True))
    dq = RigidTransform.from_components(t, rot).as_dual_quat(scalar_first=True)
    np.testing.assert_allclose(tf.dual_quaternion, dq, atol=1e-12)
    np.testing.assert_allclose(tf.dual_quaternion, dq, atol=1e-12)
    np.testing.assert_allclose(tf.real, dq[:4], atol=1e-12)
    np.testing.assert_allclose(tf.dual, dq[4:], atol=1e-12)
    np.testing.assert_allclose(tf.rotation, dq[:4], atol=1e-12)


def test_exported_arrays_do_not_alias_the_transform():
    tf = Transform.from_translation([1, 2, 3])
    for getter in (lambda: tf.translation, lambda: tf.dual_quaternion, lambda: tf.rotation):
        arr = getter()
        try:
            arr[...] = 99.0
        except (ValueError, TypeError):
            pass  # read-only is fine too
    np.testing.assert_allclose(tf.translation, [1, 2, 3])
    np.testing.assert_allclose(tf.rotation, [1, 0, 0, 0])


# --- exporters: as_matrix, as_rpy, as_euler, as_axis_angle, as_quaternion ---------------


@pytest.mark.parametrize("seed", range(8))
def test_exporters_against_scipy(seed):
    rng = np.random.default_rng(300 + seed)
    rot = Rotation.random(rng=rng)
    t = rng.uniform(-3, 3, 3)
    tf = Transform.from_components(t, rot.as_quat(scalar_first=True))
    R = rot.as_matrix()
    np.testing.assert_allclose(tf.as_matrix(), homogeneous(R, t), atol=1e-12)
    np.testing.assert_allclose(tf.as_rotation_matrix(), R, atol=1e-12)
    # as_quaternion
    assert_same_rotation_quat(tf.as_quaternion(), rot.as_quat(scalar_first=True), 1e-12)
    assert_same_rotation_quat(tf.as_quaternion(order="xyzw"), rot.as_quat(), 1e-12)
    canon = tf.as_quaternion(canonical=True)
    assert canon[0] >= 0
    assert_same_rotation_quat(canon, rot.as_quat(scalar_first=True), 1e-12)
    # as_axis_angle: angle in [0, π], axis·angle = rotvec
    axis, angle = tf.as_axis_angle()
    rotvec = rot.as_rotvec()
    assert 0 <= angle <= math.pi
    np.testing.assert_allclose(np.linalg.norm(axis), 1, atol=1e-12)
    np.testing.assert_allclose(angle, np.linalg.norm(rotvec), atol=1e-10)
    np.testing.assert_allclose(np.asarray(axis) * angle, rotvec, atol=1e-10)
    axis_d, angle_d = tf.as_axis_angle(degrees=True)
    np.testing.assert_allclose(angle_d, math.degrees(np.linalg.norm(rotvec)), atol=1e-8)
    np.testing.assert_allclose(axis_d, axis, atol=1e-12)
    # as_rpy: R = Rz(y) Ry(p) Rx(r), scipy's extrinsic xyz
    r, p, y = tf.as_rpy()
    np.testing.assert_allclose(Rz(y) @ Ry(p) @ Rx(r), R, atol=1e-10)
    np.testing.assert_allclose([r, p, y], rot.as_euler("xyz"), atol=1e-9)
    np.testing.assert_allclose(tf.as_rpy(degrees=True), rot.as_euler("xyz", degrees=True), atol=1e-7)
    # as_euler: the angles rebuild the rotation with scipy's reading of the letters
    for seq in ("xyz", "ZYX", "zxz", "XZX"):
        angles = tf.as_euler(seq)
        np.testing.assert_allclose(Rotation.from_euler(seq, angles).as_matrix(), R, atol=1e-10)
        angles_d = tf.as_euler(seq, degrees=True)
        np.testing.assert_allclose(np.radians(angles_d), angles, atol=1e-10)


def test_as_axis_angle_of_identity_and_half_turn():
    axis, angle = Transform.identity().as_axis_angle()
    assert angle == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(np.linalg.norm(axis), 1.0)
    axis, angle = Transform.from_axis_angle([0, 0, 5], 180, degrees=True).as_axis_angle(degrees=True)
    assert angle == pytest.approx(180.0)
    np.testing.assert_allclose(np.abs(axis), [0, 0, 1], atol=1e-12)
    # a 270° turn is a 90° turn the other way
    axis, angle = Transform.from_axis_angle([0, 1, 0], 270, degrees=True).as_axis_angle(degrees=True)
    assert angle == pytest.approx(90.0)
    np.testing.assert_allclose(axis, [0, -1, 0], atol=1e-12)


def test_as_rpy_round_trip_of_published_numbers():
    tf = Transform.from_rpy([10, 20, 30], degrees=True)
    np.testing.assert_allclose(tf.as_rpy(degrees=True), [10, 20, 30], atol=1e-10)
    np.testing.assert_allclose(tf.as_euler("xyz", degrees=True), [10, 20, 30], atol=1e-10)
    np.testing.assert_allclose(tf.as_euler("ZYX", degrees=True), [30, 20, 10], atol=1e-10)


def test_as_quaternion_bad_order():
    with pytest.raises(ValueError):
        Transform.identity().as_quaternion(order="zyxw")


# --- the invariant for every constructor -------------------------------------------------


def all_constructed():
    q = np.array([0.9659, 0, 0.2588, 0])
    t = [1.0, 2.0, 3.0]
    R = Rotation.from_euler("zyx", [0.5, -0.2, 1.0]).as_matrix()
    yield Transform.identity()
    yield Transform.identity(3)
    yield Transform.from_components(t, q)
    yield Transform.from_components(translation=t)
    yield Transform.from_translation(t)
    yield Transform.from_quaternion(q, translation=t)
    yield Transform.from_quaternion([0.1, 0.2, 0.3, 4.0], order="xyzw", translation=t)
    yield Transform.from_axis_angle([1, 1, 0], 2.0, translation=t)
    yield Transform.from_axis_angle([0, 0, 3], 720, degrees=True)
    yield Transform.from_rpy([0.1, 0.2, 0.3], translation=t)
    yield Transform.from_euler("ZXZ", [10, 20, 30], degrees=True, translation=t)
    yield Transform.from_rotation_matrix(R, translation=t)
    yield Transform.from_matrix(homogeneous(R, t))
    yield Transform.from_dual_quaternion([2, 0, 0, 0, 1, 1, 1, 1])
    yield Transform.from_dual_quaternion(np.tile([1, 1, 0, 0, 3, 0, 0, 1], (4, 1)))


@pytest.mark.parametrize("tf", list(all_constructed()), ids=lambda tf: repr(tf)[:40])
def test_invariant_holds_for_every_constructor(tf):
    assert_invariant(tf)


def test_invariant_holds_after_operations():
    a = Transform.from_components([1, 2, 3], [0.9659, 0, 0.2588, 0])
    b = Transform.from_rpy([0.3, 0.2, 0.1], translation=[-4, 5, 6])
    for tf in (a * b, a.inv(), b * a * b.inv(), a.interpolate(b, 0.3), Transform.exp(a.log())):
        assert_invariant(tf)


def test_long_products_stay_unit():
    rng = np.random.default_rng(7)
    tf = Transform.identity()
    for _ in range(2000):
        step = Transform.from_components(
            rng.uniform(-1, 1, 3), Rotation.random(rng=rng).as_quat(scalar_first=True)
        )
        tf = tf * step
    assert_invariant(tf, atol=1e-10)


# --- bad input -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "make",
    [
        lambda: Transform.from_quaternion([0, 0, 0, 0]),
        lambda: Transform.from_quaternion([0, 0, 0, 0], order="xyzw"),
        lambda: Transform.from_components(rotation=[0, 0, 0, 0]),
        lambda: Transform.from_dual_quaternion([0, 0, 0, 0, 1, 2, 3, 4]),
        lambda: Transform.from_dual_quaternion(np.zeros(8)),
    ],
    ids=["quat", "quat-xyzw", "components", "dq-real-zero", "dq-zero"],
)
def test_zero_quaternion_refused(make):
    with pytest.raises(TransformError) as exc_info:
        make()
    assert_error_says(exc_info)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize(
    "make",
    [
        lambda v: Transform.from_quaternion([1, v, 0, 0]),
        lambda v: Transform.from_components(translation=[0, v, 0]),
        lambda v: Transform.from_components(translation=[0, 0, 0], rotation=[v, 0, 0, 1]),
        lambda v: Transform.from_translation([v, 0, 0]),
        lambda v: Transform.from_axis_angle([0, 0, 1], v),
        lambda v: Transform.from_axis_angle([0, v, 1], 0.5),
        lambda v: Transform.from_rpy([0, v, 0]),
        lambda v: Transform.from_euler("xyz", [0, 0, v]),
        lambda v: Transform.from_rotation_matrix([[1, 0, 0], [0, 1, 0], [0, 0, v]]),
        lambda v: Transform.from_dual_quaternion([1, 0, 0, 0, 0, v, 0, 0]),
        lambda v: Transform.from_quaternion([1, 0, 0, 0], translation=[0, 0, v]),
    ],
    ids=[
        "quat", "translation", "rotation", "from_translation", "angle", "axis", "rpy", "euler",
        "rotation_matrix", "dq", "quat+translation",
    ],
)
def test_non_finite_refused(make, value):
    with pytest.raises(TransformError) as exc_info:
        make(value)
    assert_error_says(exc_info)


def test_nan_message_mentions_nan():
    with pytest.raises(TransformError) as exc_info:
        Transform.from_quaternion([1, np.nan, 0, 0])
    assert "nan" in str(exc_info.value).lower()
    with pytest.raises(TransformError) as exc_info:
        Transform.from_translation([np.inf, 0, 0])
    assert "inf" in str(exc_info.value).lower()


@pytest.mark.parametrize(
    "make, shape",
    [
        (lambda: Transform.from_quaternion([1, 0, 0]), "(3,)"),
        (lambda: Transform.from_quaternion([1, 0, 0, 0, 0]), "(5,)"),
        (lambda: Transform.from_components(translation=[1, 2]), "(2,)"),
        (lambda: Transform.from_components(translation=[1, 2, 3, 4]), "(4,)"),
        (lambda: Transform.from_translation([[1, 2, 3, 4]]), "(1, 4)"),
        (lambda: Transform.from_dual_quaternion(np.ones(7)), "(7,)"),
        (lambda: Transform.from_dual_quaternion(np.ones((2, 4))), "(2, 4)"),
        (lambda: Transform.from_dual_quaternion(np.ones((2, 2, 8))), "(2, 2, 8)"),
        (lambda: Transform.from_axis_angle([0, 1], 0.5), "(2,)"),
        (lambda: Transform.from_rpy([0.1, 0.2]), "(2,)"),
    ],
)
def test_wrong_shapes_refused(make, shape):
    with pytest.raises(TransformError) as exc_info:
        make()
    assert_error_says(exc_info, shape)


def test_zero_axis_refused():
    with pytest.raises(TransformError) as exc_info:
        Transform.from_axis_angle([0, 0, 0], 0.5)
    assert_error_says(exc_info)


def test_bad_order_refused():
    with pytest.raises(ValueError) as exc_info:
        Transform.from_quaternion([1, 0, 0, 0], order="zyxw")
    assert "zyxw" in str(exc_info.value)


def test_non_numeric_refused():
    with pytest.raises((TransformError, TypeError)):
        Transform.from_translation(["a", "b", "c"])


# --- equality ------------------------------------------------------------------------------


def _dq_example():
    return RigidTransform.from_components(
        [1, 2, 3], Rotation.from_rotvec([0.1, 0.2, 0.3])
    ).as_dual_quat(scalar_first=True)


def test_approx_equal_is_sign_insensitive():
    dq = _dq_example()
    a = Transform.from_dual_quaternion(dq)
    b = Transform.from_dual_quaternion(dq.copy())
    neg = Transform.from_dual_quaternion(-dq)
    assert a.approx_equal(neg)
    assert neg.approx_equal(a)
    assert a.approx_equal(b)
    assert a == a


def test_eq_compares_exact_values_not_sign_insensitive():
    dq = _dq_example()
    a = Transform.from_dual_quaternion(dq)
    b = Transform.from_dual_quaternion(dq.copy())
    neg = Transform.from_dual_quaternion(-dq)
    assert a == b
    assert not (a != b)
    assert not (a == neg)
    assert a != neg
    assert Transform.identity() == Transform.identity()


def test_approx_equal_tolerance():
    a = Transform.from_translation([1, 2, 3])
    assert a.approx_equal(Transform.from_translation([1, 2, 3 + 1e-12]))
    assert not a.approx_equal(Transform.from_translation([1, 2, 3 + 1e-3]))
    assert a.approx_equal(Transform.from_translation([1, 2, 3 + 1e-3]), atol=1e-2)
    b = Transform.from_axis_angle([0, 0, 1], 1e-3, translation=[1, 2, 3])
    assert not a.approx_equal(b)
    assert a.approx_equal(b, atol=1e-2)


def test_approx_equal_stacks_gives_one_answer_per_pair():
    a = Transform.concatenate([Transform.from_translation([i, 0, 0]) for i in range(3)])
    b = Transform.concatenate(
        [Transform.from_translation([0, 0, 0]), Transform.from_translation([1, 0, 0]),
         Transform.from_dual_quaternion(-Transform.from_translation([2, 0, 0]).dual_quaternion)]
    )
    np.testing.assert_array_equal(a.approx_equal(b), [True, True, True])
    c = Transform.identity(3)
    np.testing.assert_array_equal(a.approx_equal(c), [True, False, False])


# --- products, inverse and apply against 4x4 matrices (fixed cases) -------------------------


def test_product_and_inverse_against_matrices():
    rng = np.random.default_rng(11)
    for _ in range(10):
        ra, rb = Rotation.random(2, rng=rng)
        ta, tb = rng.uniform(-10, 10, (2, 3))
        A = homogeneous(ra.as_matrix(), ta)
        B = homogeneous(rb.as_matrix(), tb)
        a = Transform.from_components(ta, ra.as_quat(scalar_first=True))
        b = Transform.from_components(tb, rb.as_quat(scalar_first=True))
        np.testing.assert_allclose(matrix_of(a * b), A @ B, atol=1e-11)
        np.testing.assert_allclose(matrix_of(b * a), B @ A, atol=1e-11)
        np.testing.assert_allclose(matrix_of(a.inv()), np.linalg.inv(A), atol=1e-11)
        p = rng.uniform(-10, 10, 3)
        np.testing.assert_allclose(a.apply(p), (A @ np.r_[p, 1])[:3], atol=1e-11)
        pts = rng.uniform(-10, 10, (7, 3))
        np.testing.assert_allclose(a.apply(pts), (A @ np.c_[pts, np.ones(7)].T).T[:, :3], atol=1e-11)


def test_inverse_is_quaternion_conjugate():
    # the inverse of a unit σ = r + ε d is σ* = r* + ε d*
    dq = RigidTransform.from_components([1, -2, 3], Rotation.from_rotvec([0.3, 0.1, -0.2])).as_dual_quat(
        scalar_first=True
    )
    inv = Transform.from_dual_quaternion(dq).inv()
    conj = dq * np.array([1, -1, -1, -1, 1, -1, -1, -1])
    assert_same_rotation_quat(inv.dual_quaternion, conj, 1e-12)


def test_apply_shapes():
    tf = Transform.from_translation([1, 0, 0])
    assert tf.apply([0, 0, 0]).shape == (3,)
    assert tf.apply(np.zeros((5, 3))).shape == (5, 3)
    assert tf.apply(np.zeros((0, 3))).shape == (0, 3)
    with pytest.raises(ValueError):
        tf.apply([1, 2])
    with pytest.raises(ValueError):
        tf.apply(np.zeros((4, 2)))


def test_multiplying_by_a_non_transform_is_refused():
    tf = Transform.identity()
    with pytest.raises(TypeError):
        tf * np.eye(4)
    with pytest.raises(TypeError):
        tf * 2


# --- blend (DLB) ----------------------------------------------------------------------------


def normalise_dq(v):
    a, b = v[:4], v[4:]
    na = np.linalg.norm(a)
    r = a / na
    return np.r_[r, b / na - r * (r @ b) / na]


def test_blend_matches_dlb_formula():
    rng = np.random.default_rng(5)
    base = Rotation.from_rotvec([0.2, 0.1, 0.0])
    tfs, dqs = [], []
    for _ in range(4):
        rot = base * Rotation.from_rotvec(rng.uniform(-0.3, 0.3, 3))
        dq = RigidTransform.from_components(rng.uniform(-1, 1, 3), rot).as_dual_quat(scalar_first=True)
        if dq[0] < 0:
            dq = -dq
        dqs.append(dq)
        tfs.append(Transform.from_dual_quaternion(dq))
    w = np.array([0.1, 0.2, 0.3, 0.4])
    expected = normalise_dq(np.sum(w[:, None] * np.array(dqs), axis=0))
    blended = Transform.blend(Transform.concatenate(tfs), w)
    assert_invariant(blended)
    assert_same_rotation_quat(blended.dual_quaternion, expected, 1e-12)


def test_blend_edge_cases():
    a = Transform.from_rpy([0.1, 0.2, 0.3], translation=[1, 2, 3])
    b = Transform.from_rpy([-0.5, 0.4, 0.9], translation=[-1, 0, 2])
    stack = Transform.concatenate([a, b])
    assert Transform.blend(stack, [1.0, 0.0]).approx_equal(a, atol=1e-12)
    assert Transform.blend(stack, [0.0, 1.0]).approx_equal(b, atol=1e-12)
    assert Transform.blend(Transform.concatenate([a, a]), [0.5, 0.5]).approx_equal(a, atol=1e-12)
    # σ and −σ are one transform: blending them must give that transform, not garbage.
    neg_a = Transform.from_dual_quaternion(-a.dual_quaternion)
    assert Transform.blend(Transform.concatenate([a, neg_a]), [0.5, 0.5]).approx_equal(a, atol=1e-12)


def test_blend_pure_translations_is_weighted_mean():
    stack = Transform.concatenate([Transform.from_translation([0, 0, 0]), Transform.from_translation([4, 8, -2])])
    np.testing.assert_allclose(Transform.blend(stack, [0.75, 0.25]).translation, [1, 2, -0.5], atol=1e-12)


@pytest.mark.parametrize("make", [
    lambda: Transform.from_quaternion([1e200, 0, 0, 0]),
    lambda: Transform.from_axis_angle([1e200, 0, 0], 30, degrees=True),
    lambda: Transform.from_dual_quaternion([1e300, 0, 0, 0, 0, 1e300, 0, 0]),
])
def test_huge_finite_input_still_gives_a_unit_transform(make):
    tf = make()
    assert np.linalg.norm(tf.rotation) == pytest.approx(1.0)
    assert np.all(np.isfinite(tf.dual_quaternion))


@pytest.mark.parametrize("bad", [["1", "2", "3"], [True, False, True], [1e200, 0, 0]])
def test_non_numbers_and_absurd_translations_are_refused(bad):
    with pytest.raises(TransformError, match="translation"):
        Transform.from_translation(bad)


def test_stacked_axes_with_one_angle_and_mismatched_lengths():
    tf = Transform.from_axis_angle([[0, 0, 1], [0, 1, 0]], np.pi / 2)
    assert len(tf) == 2
    np.testing.assert_allclose(tf.as_rotation_matrix()[1], Ry(np.pi / 2), atol=1e-12)
    with pytest.raises(TransformError, match="as many angles as axes"):
        Transform.from_axis_angle([[0, 0, 1], [0, 1, 0]], [0.1, 0.2, 0.3])


# --- edge cases: huge twists, counts, short Euler sequences, tiny quaternions ----------


def test_exp_of_a_huge_twist_is_refused_not_nan():
    with pytest.raises(TransformError) as exc:
        Transform.exp([1e300, 0, 0, 0, 0, 0])
    assert_error_says(exc, "twist", "1e+300")


@pytest.mark.parametrize("theta", [1e3, 1e6, 1e150])
def test_exp_of_a_large_turn_is_finite_and_a_screw(theta):
    # t = ((I − R)(ω × v) + ω ωᵀ v) / θ², the closed form, with R from scipy
    omega, v = np.array([theta, 0.0, 0.0]), np.array([1.0, 2.0, 3.0])
    tf = Transform.exp(np.concatenate([omega, v]))
    assert_invariant(tf)
    R = Rotation.from_rotvec([math.remainder(theta, 2 * math.pi), 0, 0]).as_matrix()
    expected = ((np.eye(3) - R) @ np.cross(omega, v) + omega * (omega @ v)) / theta**2
    np.testing.assert_allclose(tf.translation, expected, atol=1e-9)
    if theta < 1e10:  # beyond that the angle itself is rounding: only finiteness is promised
        np.testing.assert_allclose(tf.as_rotation_matrix(), R, atol=1e-9)


def test_from_rotvec_huge_names_the_rotation_vector_not_none():
    with pytest.raises(TransformError) as exc:
        Transform.from_rotvec([1e300, 0, 0])
    assert_error_says(exc, "rotation vector", "1e+300")
    assert "None" not in str(exc.value)


@pytest.mark.parametrize("n", [-1, 2.5, True, "3"])
def test_identity_refuses_a_bad_count_with_transform_error(n):
    with pytest.raises(TransformError) as exc:
        Transform.identity(n)
    assert_error_says(exc, "identity", repr(n))


def test_identity_of_zero_and_of_a_numpy_count():
    assert Transform.identity(0).dual_quaternion.shape == (0, 8)
    assert len(Transform.identity(np.int64(2))) == 2


SHORT_SEQUENCES = ["x", "y", "z", "X", "Y", "Z", "xy", "yx", "xz", "zx", "yz", "zy",
                   "XY", "YX", "XZ", "ZX", "YZ", "ZY"]


@pytest.mark.parametrize("seq", SHORT_SEQUENCES)
def test_as_euler_takes_what_from_euler_takes(seq):
    # scipy's reading of the letters is the oracle; the angles may differ by the
    # representation, the rotation may not
    angles = RNG.uniform(-180, 180, size=(50, len(seq)))
    angles[:5, -1] = 90.0  # the 2-letter analogue of gimbal lock
    angles[5:10, 0] = 180.0
    tf = Transform.from_rotation_matrix(Rotation.from_euler(seq, angles, degrees=True).as_matrix())
    back = tf.as_euler(seq, degrees=True)
    assert back.shape == (50, len(seq))
    assert np.all(np.abs(back) <= 180)
    rebuilt = Rotation.from_euler(seq, back, degrees=True)
    assert np.max((rebuilt.inv() * Rotation.from_euler(seq, angles, degrees=True)).magnitude()) < 1e-9
    single = Transform.from_euler(seq, angles[11], degrees=True).as_euler(seq, degrees=True)
    assert single.shape == (len(seq),)


@pytest.mark.parametrize("seq", ["z", "xy", "ZX"])
def test_as_euler_short_sequence_refuses_a_rotation_it_cannot_describe(seq):
    tf = Transform.from_euler("xyz", [10, 20, 30], degrees=True)
    with pytest.raises(TransformError) as exc:
        tf.as_euler(seq)
    assert_error_says(exc, repr(seq))


def test_euler_letters_are_refused_alike_by_both_directions():
    for bad in ("", "xyzx", "xx", "xY", "w"):
        with pytest.raises(TransformError):
            Transform.from_euler(bad, [0] * max(len(bad), 1))
        with pytest.raises(TransformError):
            Transform.identity().as_euler(bad)


TINY = [1e-300, 0, 0, 0]


@pytest.mark.parametrize("build", [
    lambda: Transform.from_quaternion(TINY),
    lambda: Transform.from_quaternion(TINY[::-1], order="xyzw"),
    lambda: Transform.from_components([1, 2, 3], TINY),
    lambda: Transform.from_components(rotation=np.array([TINY, [1, 0, 0, 0]])),
    lambda: unit_quaternion(TINY),
    lambda: Transform.from_dual_quaternion(TINY + [0, 0, 0, 0]),
    lambda: Transform.from_axis_angle(TINY[:3], 1.0),
])
def test_tiny_quaternions_are_refused_like_zero_ones(build):
    with pytest.raises(TransformError) as exc:
        build()
    assert_error_says(exc, "1e-12", "1e-300")


@pytest.mark.parametrize("text", [
    "rotation: {wxyz: [1e-300, 0, 0, 0]}",
    "rotation: {xyzw: [0, 0, 0, 1e-300]}",
    "rotation: {w: 1.0e-300, x: 0, y: 0, z: 0}",
    "dual_quaternion: {real: [1e-300, 0, 0, 0], dual: [0, 0, 0, 0]}",
])
def test_tiny_quaternions_in_a_file_get_the_same_rule(text):
    with pytest.raises(frametree.SceneError) as exc:
        frametree.parse_frame(f"parent: a\n{text}")
    assert "1e-12" in str(exc.value) and "1e-300" in str(exc.value)


def test_a_small_but_clear_quaternion_is_a_rotation_everywhere():
    q = [2e-12, 0, 2e-12, 0]  # norm above the limit: a turn of 180° about (1, 0, 1)/√2
    tf = Transform.from_quaternion(q)
    assert_same_rotation_quat(tf.rotation, np.array([1, 0, 1, 0]) / math.sqrt(2))
    _, tf_file, _ = frametree.parse_frame("parent: a\nrotation: {wxyz: [2.0e-12, 0, 2.0e-12, 0]}")
    assert tf_file.approx_equal(tf, atol=1e-15)
