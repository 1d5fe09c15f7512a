"""The seed page's worked example, line by line, against frametree.

Oracles: a Hamilton product written here (not frametree's), the seed page's printed
numbers (``reference/dual_quaternion_example.txt``), scipy's ``Rotation`` and
``RigidTransform``. The seed page multiplies child-first and extracts ``t = 2 r* d``;
under the conventions (parent-first, ``t = 2 d r*``) the prop sits at (50, 0, 86.60).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import RigidTransform, Rotation

import frametree
from frametree import Transform

# --- a Hamilton algebra written in the test (i² = j² = k² = ijk = −1, scalar first) ---


def qmul(a, b):
    """Hamilton product of two quaternions (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def qconj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


def dqmul(a, b):
    """(a_r + ε a_d)(b_r + ε b_d) = a_r b_r + ε (a_r b_d + a_d b_r), 8 numbers."""
    ar, ad = np.asarray(a[:4], float), np.asarray(a[4:], float)
    br, bd = np.asarray(b[:4], float), np.asarray(b[4:], float)
    return np.concatenate([qmul(ar, br), qmul(ar, bd) + qmul(ad, br)])


# The seed page's numbers.
SEED_R = np.array([0.9659, 0.0, 0.2588, 0.0])  # Q(container, home), printed to 4 places
SEED_PROP = np.array([1.0, 0, 0, 0, 0, 0, 0, 50.0])  # Q(prop, container) = 1 + ε(0, 0, 0, 50)
SEED_CONTAINER = np.concatenate([SEED_R, np.zeros(4)])
SEED_RAW_PRODUCT = np.array([0.9659, 0, 0.2588, 0, 0, -12.94, 0, 48.295])
STANDARD_PRODUCT = np.array([0.9659, 0, 0.2588, 0, 0, 12.94, 0, 48.296])


def test_hamilton_product_written_here_obeys_the_algebra():
    one, i, j, k = np.eye(4)
    for u in (i, j, k):
        np.testing.assert_allclose(qmul(u, u), -one)
    np.testing.assert_allclose(qmul(qmul(i, j), k), -one)
    np.testing.assert_allclose(qmul(i, j), k)
    np.testing.assert_allclose(qmul(j, i), -k)


def test_seed_raw_product_reproduced_with_our_hamilton_product():
    # (1 + ε(0, 0, 0, 50)) · (0.9659, 0, 0.2588, 0) = (0.9659, 0, 0.2588, 0) + ε(0, −12.94, 0, 48.295)
    product = dqmul(SEED_PROP, SEED_CONTAINER)
    np.testing.assert_allclose(product, SEED_RAW_PRODUCT, atol=5e-4)


def test_seed_flipped_translation_reading():
    # The seed extracts t = 2 r* d, which gives (0, −50, 0, 86.6): a −30° turn.
    product = dqmul(SEED_PROP, SEED_CONTAINER)
    r, d = product[:4], product[4:]
    t_seed = 2 * qmul(qconj(r), d)
    np.testing.assert_allclose(t_seed, [0, -50, 0, 86.6], atol=0.05)
    # ... and its own page's numbers: 2 (0.9659, 0, −0.2588, 0)(0, −12.94, 0, 48.295)
    t_page = 2 * qmul(qconj(SEED_R), SEED_RAW_PRODUCT[4:])
    np.testing.assert_allclose(t_page, [0, -50, 0, 86.6], atol=0.05)
    np.testing.assert_allclose(t_page / 2, [0, -25.0, 0, 43.3], atol=0.05)
    # The seed's -50 is what a rotation by -30° about y would give.
    np.testing.assert_allclose(
        Rotation.from_euler("y", -30, degrees=True).apply([0, 0, 100]), t_seed[1:], atol=0.05
    )


def test_seed_inverse_check_reproduced():
    # Q(prop,home) * Q(container,home)† = 1 + ε(0, 0, 0, 50) on the seed page.
    back = dqmul(SEED_RAW_PRODUCT, np.concatenate([qconj(SEED_R), np.zeros(4)]))
    np.testing.assert_allclose(back, SEED_PROP, atol=0.02)


def test_standard_product_with_our_hamilton_product():
    # Parent first: tf_scene_prop = tf_scene_container * tf_container_prop.
    product = dqmul(SEED_CONTAINER, SEED_PROP)
    # 48.295 with the printed (unnormalised) 0.9659, 48.296 with cos 15° exactly.
    np.testing.assert_allclose(product, STANDARD_PRODUCT, atol=2e-3)
    r, d = product[:4], product[4:]
    t = 2 * qmul(d, qconj(r))
    np.testing.assert_allclose(t, [0, 50, 0, 86.60], atol=0.05)


@pytest.fixture
def seed_transforms():
    tf_scene_container = Transform.from_quaternion(SEED_R)  # unnormalised, as printed
    tf_container_prop = Transform.from_translation([0, 0, 100])
    return tf_scene_container, tf_container_prop


def test_frametree_normalises_the_printed_quaternion(seed_transforms):
    tf_scene_container, _ = seed_transforms
    assert abs(np.linalg.norm(SEED_R) - 1) > 1e-5  # the printed value is not unit
    r = tf_scene_container.rotation
    assert np.linalg.norm(r) == pytest.approx(1.0, abs=1e-12)
    # Same direction and same sign as what the user wrote.
    np.testing.assert_allclose(r, SEED_R / np.linalg.norm(SEED_R), atol=1e-12)
    np.testing.assert_allclose(tf_scene_container.dual, np.zeros(4), atol=1e-12)
    np.testing.assert_allclose(tf_scene_container.translation, np.zeros(3), atol=1e-12)


def test_frametree_prop_in_scene(seed_transforms):
    tf_scene_container, tf_container_prop = seed_transforms
    tf_scene_prop = tf_scene_container * tf_container_prop
    np.testing.assert_allclose(tf_scene_prop.real, [0.9659, 0, 0.2588, 0], atol=1e-4)
    np.testing.assert_allclose(tf_scene_prop.dual, [0, 12.94, 0, 48.296], atol=5e-3)
    np.testing.assert_allclose(
        tf_scene_prop.dual_quaternion, STANDARD_PRODUCT, atol=5e-3
    )
    np.testing.assert_allclose(tf_scene_prop.translation, [50, 0, 86.60], atol=0.01)
    # scipy's answer for the same question.
    expected = Rotation.from_euler("y", 30, degrees=True).apply([0, 0, 100])
    np.testing.assert_allclose(tf_scene_prop.translation, expected, atol=0.01)
    # and the point itself, mapped by the container's edge.
    np.testing.assert_allclose(tf_scene_container.apply([0, 0, 100]), expected, atol=0.01)


def test_frametree_with_exact_thirty_degrees_matches_scipy_exactly():
    tf_scene_container = Transform.from_axis_angle([0, 1, 0], 30, degrees=True)
    tf_container_prop = Transform.from_translation([0, 0, 100])
    tf_scene_prop = tf_scene_container * tf_container_prop
    expected_t = Rotation.from_euler("y", 30, degrees=True).apply([0, 0, 100])
    np.testing.assert_allclose(tf_scene_prop.translation, expected_t, atol=1e-12)
    np.testing.assert_allclose(tf_scene_prop.translation, [50, 0, 50 * np.sqrt(3)], atol=1e-12)
    c, s = np.cos(np.radians(15)), np.sin(np.radians(15))
    np.testing.assert_allclose(
        tf_scene_prop.dual_quaternion, [c, 0, s, 0, 0, 50 * s, 0, 50 * c], atol=1e-12
    )
    # scipy's RigidTransform uses the same dual-quaternion convention.
    rt = RigidTransform.from_components(expected_t, Rotation.from_euler("y", 30, degrees=True))
    np.testing.assert_allclose(
        tf_scene_prop.dual_quaternion, rt.as_dual_quat(scalar_first=True), atol=1e-12
    )


def test_frametree_product_in_the_seed_order_is_the_raw_product(seed_transforms):
    # frametree's * is the plain Hamilton dual-quaternion product: in the seed's order it
    # reproduces the seed's raw numbers, but that product means "rotate, then move by
    # (0, 0, 100)" -- not the prop in the scene.
    tf_scene_container, tf_container_prop = seed_transforms
    flipped = tf_container_prop * tf_scene_container
    np.testing.assert_allclose(flipped.dual_quaternion, SEED_RAW_PRODUCT, atol=5e-3)
    np.testing.assert_allclose(flipped.translation, [0, 0, 100], atol=1e-9)


def test_frametree_inverse_check(seed_transforms):
    tf_scene_container, tf_container_prop = seed_transforms
    tf_scene_prop = tf_scene_container * tf_container_prop
    back = tf_scene_container.inv() * tf_scene_prop
    assert back.approx_equal(tf_container_prop, atol=1e-9)
    np.testing.assert_allclose(back.dual_quaternion, SEED_PROP, atol=1e-9)


def test_frametree_tree_answers_the_seed_question():
    tree = frametree.FrameTree()
    tree.add_frame("scene")
    tree.add_frame("container", "scene", Transform.from_quaternion(SEED_R))
    tree.add_frame("prop", "container", Transform.from_translation([0, 0, 100]))
    tf_scene_prop = tree.pose("prop", relative_to="scene")
    np.testing.assert_allclose(tf_scene_prop.translation, [50, 0, 86.60], atol=0.01)
    np.testing.assert_allclose(tf_scene_prop.dual, [0, 12.94, 0, 48.296], atol=5e-3)
    tf_prop_scene = tree.pose("scene", relative_to="prop")
    # The scene origin seen from the prop: back 100 along the prop's z.
    np.testing.assert_allclose(tf_prop_scene.translation, [0, 0, -100], atol=1e-9)
