"""The closed-form ScLERP of many pairs, and the bracket search behind queries at many times.

Oracles: the matrix power ``T₀ expm(s logm(T₀⁻¹ T₁))`` and, for the rotation, scipy's
``Slerp``; ``Transform.interpolate`` (by se(3) log and exp) must agree too. Pairs cover
the closed form's corners: turns below its series threshold, pure translations, turns
near a half turn, and the second sample given with the other sign.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm, logm
from scipy.spatial.transform import Rotation, Slerp

from frametree import Transform
from frametree._interpolate import bracket, interpolate


def _pairs(kind: str, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    r0 = Rotation.random(n, random_state=seed)
    angle = {"random": rng.uniform(0, np.pi - 1e-3, n), "tiny": 10.0 ** rng.uniform(-12, -5, n),
             "none": np.zeros(n), "half turn": np.pi - 10.0 ** rng.uniform(-6, -2, n)}[kind]
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    r1 = r0 * Rotation.from_rotvec(axis * angle[:, None])
    t0, t1 = rng.normal(size=(n, 3)) * 3, rng.normal(size=(n, 3)) * 3
    a = Transform.from_quaternion(r0.as_quat(), order="xyzw", translation=t0)._dq
    b = Transform.from_quaternion(r1.as_quat(), order="xyzw", translation=t1)._dq
    return a, b, rng.uniform(0, 1, n)


def _matrix_sclerp(a: np.ndarray, b: np.ndarray, s: np.ndarray) -> np.ndarray:
    m0, m1 = Transform._wrap(a).as_matrix(), Transform._wrap(b).as_matrix()
    return np.array([x @ np.real(expm(si * logm(np.linalg.inv(x) @ y))) for x, y, si in zip(m0, m1, s)])


@pytest.mark.parametrize("kind", ["random", "tiny", "none", "half turn"])
def test_sclerp_matches_the_matrix_power_slerp_and_interpolate(kind):
    a, b, s = _pairs(kind, 60, seed=7)
    got = interpolate(a, b, s, "sclerp")
    m = Transform._wrap(np.ascontiguousarray(got)).as_matrix()
    np.testing.assert_allclose(m, _matrix_sclerp(a, b, s), atol=1e-9 if kind == "half turn" else 1e-12)
    for k in range(0, 60, 11):
        keys = Rotation.from_quat(np.array([a[k, [1, 2, 3, 0]], b[k, [1, 2, 3, 0]]]))
        want = Slerp([0.0, 1.0], keys)([s[k]]).as_matrix()[0]
        np.testing.assert_allclose(m[k, :3, :3], want, atol=1e-9 if kind == "half turn" else 1e-12)
    ref = Transform._wrap(a).interpolate(Transform._wrap(b), s)
    assert np.all(Transform._wrap(np.ascontiguousarray(got)).approx_equal(ref, atol=1e-9))


def test_sclerp_ignores_the_sign_of_either_sample():
    a, b, s = _pairs("random", 100, seed=8)
    plain = Transform._wrap(np.ascontiguousarray(interpolate(a, b, s, "sclerp")))
    for x, y in ((-a, b), (a, -b), (-a, -b)):
        other = Transform._wrap(np.ascontiguousarray(interpolate(x, y, s, "sclerp")))
        assert np.all(plain.approx_equal(other, atol=1e-12))


def test_sclerp_at_the_ends_is_each_sample_to_the_bit():
    a, b, _ = _pairs("random", 50, seed=9)
    s = np.tile([0.0, 1.0], 25)
    got = interpolate(a, b, s, "sclerp")
    want = np.where((s == 0)[:, None], a, b)
    assert np.array_equal(got, want)


@pytest.mark.parametrize("spacing", ["even", "uneven", "gappy"])
def test_bracket_equals_a_binary_search(spacing):
    rng = np.random.default_rng(10)
    n = 1000
    steps = {"even": np.full(n, 0.01), "uneven": rng.uniform(0.001, 0.02, n),
             "gappy": np.where(rng.uniform(size=n) < 0.01, 5.0, 0.01)}[spacing]
    stamps = np.cumsum(steps)
    times = np.sort(np.concatenate([rng.uniform(stamps[0] - 1, stamps[-1] + 1, 5000), stamps[::7],
                                    [stamps[0], stamps[-1], -1e300, 1e300]]))
    lo, hi, s = bracket(stamps, times)
    want_hi = np.clip(np.searchsorted(stamps, times, side="right"), 1, n - 1)
    assert np.array_equal(hi, want_hi) and np.array_equal(lo, want_hi - 1)
    t0 = stamps[want_hi - 1]
    assert np.array_equal(s, np.clip((times - t0) / (stamps[want_hi] - t0), 0.0, 1.0))
