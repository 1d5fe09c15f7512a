"""Hypothesis laws of moving frames, against scipy and 4×4 matrices.

A query at a sample's stamp is that sample; interpolation at s = 0 and s = 1 gives the
ends; a query at an array of times equals the queries one time at a time; linear
matches scipy's ``Slerp`` with a lerp of translations and sclerp the matrix power
``T₀ expm(s logm(T₀⁻¹ T₁))``.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from quick import examples
from scipy.linalg import expm, logm
from scipy.spatial.transform import Rotation, Slerp

from frametree import FrameTree, Transform
from frametree._interpolate import METHODS, interpolate

SETTINGS = settings(max_examples=examples(40), deadline=None, suppress_health_check=[HealthCheck.too_slow])

seeds = st.integers(0, 2**32 - 1)
methods = st.sampled_from(METHODS)


def random_samples(seed: int, n: int) -> tuple[np.ndarray, Transform]:
    """``n`` increasing stamps and ``n`` random transforms."""
    rng = np.random.default_rng(seed)
    stamps = np.cumsum(rng.uniform(0.01, 2.0, size=n)) + rng.uniform(-100, 100)
    rot = Rotation.random(n, random_state=seed % 2**31)
    return stamps, Transform.from_quaternion(rot.as_quat(), order="xyzw", translation=rng.normal(size=(n, 3)) * 5)


def tree_with(stamps: np.ndarray, samples: Transform, method: str) -> FrameTree:
    tree = FrameTree()
    tree.add_frame("world")
    tree.add_frame("base", "world", Transform.from_translation([1.0, 2.0, 3.0]))
    tree.add_frame("m", "base", samples, stamp=stamps, interpolation=method)
    tree.add_frame("tip", "m", Transform.from_axis_angle([1, 0, 0], 0.3, translation=[0, 0, 1]))
    return tree


@SETTINGS
@given(seeds, st.integers(1, 8), methods)
def test_a_query_at_a_stamp_is_that_sample(seed, n, method):
    stamps, samples = random_samples(seed, n)
    tree = tree_with(stamps, samples, method)
    for k in range(n):
        assert tree.pose("m", relative_to="base", at=float(stamps[k])) == samples[k]
    stacked = tree.pose("m", relative_to="base", at=stamps)
    assert stacked == samples


@SETTINGS
@given(seeds, methods)
def test_interpolation_at_zero_and_one_gives_the_ends(seed, method):
    _, samples = random_samples(seed, 2)
    dq0 = np.repeat(samples[0].dual_quaternion[None], 2, axis=0)
    dq1 = np.repeat(samples[1].dual_quaternion[None], 2, axis=0)
    out = interpolate(dq0, dq1, np.array([0.0, 1.0]), method)
    np.testing.assert_array_equal(out[0], dq0[0])
    np.testing.assert_array_equal(out[1], dq1[0])


@SETTINGS
@given(seeds, st.integers(2, 6), methods, st.lists(st.floats(0, 1), min_size=1, max_size=8))
def test_the_stacked_query_equals_the_single_ones(seed, n, method, fractions):
    stamps, samples = random_samples(seed, n)
    tree = tree_with(stamps, samples, method)
    times = stamps[0] + np.array(fractions) * (stamps[-1] - stamps[0])
    stacked = tree.pose("tip", relative_to="world", at=times)
    for k, t in enumerate(times):
        assert stacked[k].approx_equal(tree.pose("tip", relative_to="world", at=float(t)), atol=1e-12)
    points = tree.transform_points([0.5, 0.5, 0.5], "tip", "world", at=times)
    np.testing.assert_allclose(points, stacked.apply([0.5, 0.5, 0.5]), atol=1e-12)


@SETTINGS
@given(seeds, st.floats(0, 1))
def test_linear_is_lerp_and_scipy_slerp(seed, s):
    stamps, samples = random_samples(seed, 2)
    tree = tree_with(stamps, samples, "linear")
    t = stamps[0] + s * (stamps[1] - stamps[0])
    got = tree.pose("m", relative_to="base", at=t)
    rot = Slerp(stamps, Rotation.from_matrix(samples.as_rotation_matrix()))([t])[0]
    trans = samples.translation
    np.testing.assert_allclose(got.as_rotation_matrix(), rot.as_matrix(), atol=1e-9)
    np.testing.assert_allclose(got.translation, trans[0] + s * (trans[1] - trans[0]), atol=1e-9)


@SETTINGS
@given(seeds, st.floats(0, 1))
def test_sclerp_is_the_matrix_power(seed, s):
    stamps, samples = random_samples(seed, 2)
    m0, m1 = samples.as_matrix()
    rel = np.linalg.inv(m0) @ m1
    angle = Rotation.from_matrix(rel[:3, :3]).magnitude()
    assume(angle < np.pi - 1e-3)  # logm's branch is the shorter way round only away from π
    want = m0 @ np.real(expm(s * logm(rel)))
    tree = tree_with(stamps, samples, "sclerp")
    got = tree.pose("m", relative_to="base", at=stamps[0] + s * (stamps[1] - stamps[0]))
    np.testing.assert_allclose(got.as_matrix(), want, atol=1e-8)
