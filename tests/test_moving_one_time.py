"""A query at one time, in plain floats, against the stacked path and against 4×4 matrices.

``pose(at=t)`` for one time takes its own path (``EdgeHistory.value_at``: the bracket,
the interpolation and the composition in Python floats); at an array of times the stacked
one (rows ``(8, N)``). These laws hold at random trees and times: the two agree to 1e-12,
raise the same errors (extrapolation refused, no data, no overlap at the latest common
time), and both match an oracle of hand-composed 4×4 matrices whose interpolation is
scipy's (``Slerp`` with a lerp of translations; the matrix power
``T₀ expm(s logm(T₀⁻¹ T₁))`` for sclerp; the earlier sample for step).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from quick import examples
from scipy.linalg import expm, logm
from scipy.spatial.transform import Rotation, Slerp

from frametree import ExtrapolationError, FrameTree, FrameTreeError, Joint, Mimic, Transform
from frametree import _quaternion as q
from frametree._interpolate import METHODS, bracket, bracket_one, interpolate_rows

SETTINGS = settings(max_examples=examples(60), deadline=None, suppress_health_check=[HealthCheck.too_slow])
seeds = st.integers(0, 2**32 - 1)


# ---------------------------------------------------------------------- the random trees
class Model:
    """What a random tree holds, kept beside it for the oracle: parents, static matrices, samples."""

    def __init__(self, seed: int) -> None:
        rng = np.random.default_rng(seed)
        self.rng = rng
        n = int(rng.integers(2, 10))
        self.tolerance = float(rng.choice([0.0, 0.0, 0.25]))
        self.tree = FrameTree(extrapolation=self.tolerance)
        self.parent: dict[str, str | None] = {"f0": None}
        self.static: dict[str, np.ndarray] = {"f0": np.eye(4)}
        self.moving: dict[str, tuple[str, np.ndarray, np.ndarray]] = {}  # name -> (method, stamps, matrices)
        self.tree.add_frame("f0")
        for k in range(1, n):
            name, parent = f"f{k}", f"f{int(rng.integers(0, k))}"
            self.parent[name] = parent
            if rng.random() < 0.4:
                m = _random_matrix(rng)
                self.static[name] = m
                self.tree.add_frame(name, parent, Transform.from_matrix(m))
                continue
            method = str(rng.choice(METHODS))
            count = int(rng.choice([0, 1, 2, 3, 5]))
            stamps = np.sort(rng.choice(np.arange(0.0, 10.0, 0.5), size=count, replace=False))
            mats = _random_walk(rng, count)
            self.moving[name] = (method, stamps, mats)
            self.tree.add_frame(name, parent, interpolation=method)
            if count:
                self.tree.set_transform(name, Transform.from_matrix(mats), stamp=stamps)

    def times(self) -> list[float]:
        """Times worth asking at: every stamp, the window's edges and beyond, random ones."""
        stamps = [float(t) for _, s, _ in self.moving.values() for t in s]
        edges = [t + d for t in stamps for d in (self.tolerance, -self.tolerance, 1e-9, -1e-9)]
        return [*stamps, *edges, *self.rng.uniform(-1.0, 11.0, size=6).tolist()]

    def path_moving(self, a: str, b: str) -> list[str]:
        """The dynamic frames whose edges lie on the path between ``a`` and ``b``."""
        up_a, up_b = self._up(a), self._up(b)
        common = set(up_a) & set(up_b)
        return [f for f in (*up_a, *up_b) if f not in common and f in self.moving]

    def _up(self, f: str) -> list[str]:
        out = [f]
        while self.parent[out[-1]] is not None:
            out.append(self.parent[out[-1]])  # type: ignore[arg-type]
        return out

    def oracle(self, a: str, b: str, t: float) -> np.ndarray:
        """``tf_b_a`` at ``t`` as a 4×4 matrix, each edge interpolated by scipy and matrices."""
        top = next(f for f in self._up(a) if f in self._up(b))
        return np.linalg.inv(self._pose_in(b, top, t)) @ self._pose_in(a, top, t)

    def _pose_in(self, f: str, top: str, t: float) -> np.ndarray:
        """``tf_top_f`` for ``top`` an ancestor of ``f`` (or ``f``)."""
        m = np.eye(4)
        for g in self._up(f):
            if g == top:
                return m
            m = self._edge(g, t) @ m
        raise AssertionError(f"{top} is not above {f}")

    def _edge(self, f: str, t: float) -> np.ndarray:
        if f in self.static:
            return self.static[f]
        method, stamps, mats = self.moving[f]
        if t <= stamps[0]:
            return mats[0]
        if t >= stamps[-1]:
            return mats[-1]
        k = int(np.searchsorted(stamps, t, side="right")) - 1
        s = (t - stamps[k]) / (stamps[k + 1] - stamps[k])
        m0, m1 = mats[k], mats[k + 1]
        if method == "step" or s == 0.0:
            return m0
        if method == "sclerp":
            return m0 @ np.real(expm(s * logm(np.linalg.inv(m0) @ m1)))
        rot = Slerp([0.0, 1.0], Rotation.from_matrix([m0[:3, :3], m1[:3, :3]]))([s])[0]
        out = np.eye(4)
        out[:3, :3] = rot.as_matrix()
        out[:3, 3] = m0[:3, 3] + s * (m1[:3, 3] - m0[:3, 3])
        return out

    def refused(self, a: str, b: str, t: float) -> bool:
        """Whether some dynamic edge on the path has no data at ``t`` (beyond the tolerance)."""
        for f in self.path_moving(a, b):
            stamps = self.moving[f][1]
            if not len(stamps) or t < stamps[0] - self.tolerance or t > stamps[-1] + self.tolerance:
                return True
        return False


def _random_matrix(rng: np.random.Generator) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
    m[:3, 3] = rng.normal(size=3)
    return m


def _random_walk(rng: np.random.Generator, count: int) -> np.ndarray:
    """``count`` matrices, each turned less than 1.5 rad from the one before (logm's branch
    is the shorter way round only away from π)."""
    out = np.empty((count, 4, 4))
    m = _random_matrix(rng)
    for k in range(count):
        step = rng.normal(size=3)
        step *= rng.uniform(0.0, 1.5) / max(np.linalg.norm(step), 1e-12)
        if rng.random() < 0.2:
            step *= 1e-7  # the series of the screw and the slerp
        turn = np.eye(4)
        turn[:3, :3] = Rotation.from_rotvec(step).as_matrix()
        turn[:3, 3] = rng.normal(size=3)
        m = m @ turn
        out[k] = m
    return out


def _outcome(call):
    """``("ok", value)`` or ``("error", type, message)``."""
    try:
        return ("ok", call())
    except FrameTreeError as exc:
        return ("error", type(exc), str(exc))


# ---------------------------------------------------------------------- the laws
@SETTINGS
@given(seeds)
def test_one_time_is_the_stacked_query_and_the_matrix_oracle(seed):
    model = Model(seed)
    tree, names = model.tree, list(model.parent)
    rng = model.rng
    for t in model.times():
        a, b = (str(x) for x in rng.choice(names, size=2))
        one = _outcome(lambda: tree.pose(a, relative_to=b, at=t))
        stacked = _outcome(lambda: tree.pose(a, relative_to=b, at=np.array([t]))[0])
        assert one[0] == stacked[0], (a, b, t, one, stacked)
        if one[0] == "error":
            assert one[1:] == stacked[1:]
            assert one[1] is ExtrapolationError and model.refused(a, b, t)
            continue
        assert not model.refused(a, b, t)
        np.testing.assert_allclose(one[1].dual_quaternion, stacked[1].dual_quaternion, rtol=0, atol=1e-12)
        np.testing.assert_allclose(one[1].as_matrix(), model.oracle(a, b, t), rtol=0, atol=1e-8)
        fine = [f for f in names if not model.refused(f, b, t)]  # the batched one-time path, frame by frame
        every = tree.poses(fine, relative_to=b, at=t)
        np.testing.assert_allclose(every[fine.index(a)].dual_quaternion, one[1].dual_quaternion, rtol=0, atol=1e-12)


@SETTINGS
@given(seeds)
def test_the_latest_common_time_as_the_stacked_path_and_the_oracle_give_it(seed):
    model = Model(seed)
    tree, names = model.tree, list(model.parent)
    for a in names:
        for b in names[:3]:
            default = _outcome(lambda: tree.pose(a, relative_to=b))
            moving = model.path_moving(a, b)
            spans = [model.moving[f][1] for f in moving]
            if any(len(s) == 0 for s in spans):
                assert default[0] == "error" and default[1] is ExtrapolationError
                assert "holds no samples" in default[2]
                continue
            if not spans:
                assert default[0] == "ok" and tree.latest_time(a, relative_to=b) is None
                continue
            latest = min(float(s[-1]) for s in spans)
            if max(float(s[0]) for s in spans) - model.tolerance > latest:
                assert default[0] == "error" and default[1] is ExtrapolationError
                assert default[1:] == _outcome(lambda: tree.latest_time(a, relative_to=b))[1:]
                continue
            assert tree.latest_time(a, relative_to=b) == latest
            stacked = tree.pose(a, relative_to=b, at=np.array([latest]))[0]
            np.testing.assert_allclose(default[1].dual_quaternion, stacked.dual_quaternion, rtol=0, atol=1e-12)
            np.testing.assert_allclose(default[1].as_matrix(), model.oracle(a, b, latest), rtol=0, atol=1e-8)


@SETTINGS
@given(seeds, st.sampled_from(METHODS))
def test_at_a_sample_stamp_the_frame_in_its_parent_is_that_sample_to_the_bit(seed, method):
    rng = np.random.default_rng(seed)
    stamps = np.cumsum(rng.uniform(0.001, 1.0, size=6))
    samples = Transform.from_matrix(_random_walk(rng, 6))
    tree = FrameTree()
    tree.add_frame("world")
    tree.add_frame("m", "world", samples, stamp=stamps, interpolation=method)
    for k, t in enumerate(stamps):
        assert tree.pose("m", relative_to="world", at=float(t)) == samples[k]
        assert tree.pose("m", relative_to="world", at=np.float64(t)) == samples[k]
    whole = int(np.ceil(stamps[0]))  # a Python int, inside the window
    if whole <= stamps[-1]:
        assert tree.pose("m", relative_to="world", at=whole) == tree.pose("m", relative_to="world",
                                                                           at=np.array([whole]))[0]


def test_time_travel_one_time_equals_the_stacked_one():
    model = Model(7)
    tree = model.tree
    names = [n for n in model.parent if n in model.moving and len(model.moving[n][1]) >= 2]
    assert names
    a = names[0]
    lo, hi = model.moving[a][1][0], model.moving[a][1][-1]
    for at, source in ((lo, hi), (hi, lo), ((lo + hi) / 2, lo)):
        one = tree.pose(a, relative_to="f0", at=float(at), source_at=float(source), fixed="f0")
        stacked = tree.pose(a, relative_to="f0", at=np.array([at]), source_at=np.array([source]), fixed="f0")
        np.testing.assert_allclose(one.dual_quaternion, stacked[0].dual_quaternion, rtol=0, atol=1e-12)


def test_moving_joints_one_time_against_the_stacked_path_and_matrices():
    tree = FrameTree()
    tree.add_frame("base")
    origin = Transform.from_axis_angle([1, 1, 0], 0.4, translation=[0.2, -0.1, 0.5])
    tree.add_frame("link", "base", origin, joint=Joint("continuous", axis=[0, 0, 1], name="j"))
    tree.add_frame("finger", "link", Transform.from_translation([0.1, 0, 0]),
                   joint=Joint("continuous", axis=[0, 1, 0], mimic=Mimic("j", -0.5, 0.25)))
    screw = Transform.from_axis_angle([0, 0, 1], [0.0, 1.0], translation=[[0, 0, 0], [0, 0, 1]])  # along its axis
    tree.add_frame("cart", "finger", screw, stamp=np.array([0.0, 4.0]), interpolation="sclerp")
    tree.make_dynamic("link")
    stamps, thetas = np.array([0.0, 1.0, 2.5, 4.0]), np.array([0.0, 3.0, -0.4, 5.0])
    tree.set_joint_positions({"j": thetas}, stamp=stamps)
    for t in (*stamps, 0.3, 1.7, 3.99):
        theta = float(np.interp(t, stamps, thetas))
        cart = Transform.from_axis_angle([0, 0, 1], t / 4.0, translation=[0, 0, t / 4.0])
        want = (origin.as_matrix() @ Transform.from_axis_angle([0, 0, 1], theta).as_matrix()
                @ Transform.from_translation([0.1, 0, 0]).as_matrix()
                @ Transform.from_axis_angle([0, 1, 0], -0.5 * theta + 0.25).as_matrix())
        one = tree.pose("finger", relative_to="base", at=float(t))
        np.testing.assert_allclose(one.as_matrix(), want, atol=1e-12)
        stacked = tree.pose("finger", relative_to="base", at=np.array([t]))[0]
        np.testing.assert_allclose(one.dual_quaternion, stacked.dual_quaternion, rtol=0, atol=1e-12)
        np.testing.assert_allclose(tree.pose("cart", relative_to="finger", at=float(t)).as_matrix(),
                                   cart.as_matrix(), atol=1e-12)
    with pytest.raises(ExtrapolationError) as one_error:
        tree.pose("finger", relative_to="base", at=4.5)
    with pytest.raises(ExtrapolationError) as stacked_error:
        tree.pose("finger", relative_to="base", at=np.array([4.5]))
    assert str(one_error.value) == str(stacked_error.value)


def test_a_clock_that_jumped_back_and_cleared_samples_at_one_time():
    tree = FrameTree(jump_back=1.0)
    tree.add_frame("world")
    tree.add_frame("m", "world", interpolation="sclerp")
    tree.set_transform("m", Transform.from_translation(np.arange(6.0)[:, None] * [1, 0, 0]), stamp=np.arange(6.0))
    tree.set_transform("m", Transform.from_translation([9, 0, 0]), stamp=0.5)  # back by more than 1 s: cleared
    assert tree.pose("m", relative_to="world", at=0.5) == Transform.from_translation([9, 0, 0])
    for t in (3.0, 0.25):
        one = _outcome(lambda: tree.pose("m", relative_to="world", at=t))
        assert one[0] == "error" and one == _outcome(lambda: tree.pose("m", relative_to="world", at=np.array([t])))
    tree.clear_samples("m")
    one = _outcome(lambda: tree.pose("m", relative_to="world", at=0.5))
    assert one[0] == "error" and "holds no samples" in one[2]
    assert one == _outcome(lambda: tree.pose("m", relative_to="world", at=np.array([0.5])))
    for bad in (float("nan"), float("inf"), -float("inf"), True, "1.0", 10**400):
        assert _outcome(lambda: tree.pose("m", relative_to="world", at=bad))[0] == "error"


# ---------------------------------------------------------------------- the kernels
@SETTINGS
@given(seeds, st.integers(1, 12))
def test_bracket_one_is_bracket(seed, n):
    rng = np.random.default_rng(seed)
    uneven = np.cumsum(rng.uniform(0.001, 1.0, size=n))
    even = np.arange(n) * 0.001 + rng.uniform(-5, 5)
    for stamps in (uneven, even):
        times = np.concatenate([stamps, rng.uniform(stamps[0] - 1, stamps[-1] + 1, size=20),
                                np.nextafter(stamps, np.inf), np.nextafter(stamps, -np.inf)])
        lo, _, s = bracket(stamps, times)
        pad = np.concatenate([[np.nan] * 3, stamps, [np.nan]])  # the samples inside a bigger buffer
        for k, t in enumerate(times):
            ends = float(stamps[0]), float(stamps[-1])
            assert bracket_one(stamps, 0, n, *ends, float(t)) == (lo[k], s[k])
            assert bracket_one(pad, 3, 3 + n, *ends, float(t)) == (lo[k] + 3, s[k])


def _pairs(rng: np.random.Generator, count: int) -> tuple[np.ndarray, np.ndarray]:
    walk = Transform.from_matrix(_random_walk(rng, 2 * count)).dual_quaternion
    return walk[0::2], walk[1::2]


@SETTINGS
@given(seeds)
def test_dq_lerp_scalar_is_interpolate_rows(seed):
    """The one-time linear interpolation, from the pair's kept turn and change of translation, is the
    stacked one, and its rotation and translation are SLERP and lerp (scipy's Slerp, numpy's lerp)."""
    from scipy.spatial.transform import Rotation, Slerp

    rng = np.random.default_rng(seed)
    a, b = _pairs(rng, 8)
    a[0], b[0] = a[1], a[1]  # no turn at all: the series at sin h = 0
    s = rng.uniform(0, 1, size=8)
    rows_a, rows_b = np.ascontiguousarray(a.T), np.ascontiguousarray(b.T)
    rows = interpolate_rows(rows_a, rows_b, s, "linear")
    steps = q.dq_lerp_steps_rows(rows_a, rows_b)
    for k in range(8):
        one = q.dq_lerp_scalar(a[k].tolist(), steps[:, k].tolist(), float(s[k]))
        np.testing.assert_allclose(one, rows[:, k], rtol=0, atol=1e-12)
        ta, tb = Transform(a[k]).translation, Transform(b[k]).translation
        ends = Rotation.from_quat(np.array([a[k, [1, 2, 3, 0]], b[k, [1, 2, 3, 0]]]))
        want = np.eye(4)
        want[:3, :3] = Slerp([0.0, 1.0], ends)(float(s[k])).as_matrix()
        want[:3, 3] = ta + s[k] * (tb - ta)
        np.testing.assert_allclose(Transform(np.array(one)).as_matrix(), want, rtol=0, atol=1e-9)


@SETTINGS
@given(seeds)
def test_dq_screw_scalar_is_dq_screw_rows(seed):
    rng = np.random.default_rng(seed)
    a, b = _pairs(rng, 8)
    a[0], b[0] = a[1], a[1]  # no motion at all: the series at sin h = 0
    s = rng.uniform(0, 1, size=8)
    rel = q.dq_relative_rows(np.ascontiguousarray(a.T), np.ascontiguousarray(b.T))
    rows = q.dq_screw_rows(np.ascontiguousarray(a.T), rel.copy(), s)
    for k in range(8):
        one = q.dq_screw_scalar(a[k].tolist(), rel[:, k].tolist(), float(s[k]))
        np.testing.assert_allclose(one, rows[:, k], rtol=0, atol=1e-12)


def test_the_paths_a_one_time_query_keeps_follow_every_change_of_the_tree():
    """One-time queries keep each pair's moving edges until the tree changes: after a reparent, a
    frame made static or moving, and a frame removed and added again under another parent (its
    slot reused), each answer is the 4×4 product of the edges the tree has then."""
    turn = Transform.from_axis_angle([0, 0, 1], 90, degrees=True)
    samples = Transform.from_translation([[0.0, 0, 0], [2.0, 0, 0]])
    tree = FrameTree()
    tree.add_frame("world")
    tree.add_frame("base", "world", Transform.from_translation([0, 1, 0]))
    tree.add_frame("cart", "base", samples, stamp=[0.0, 1.0])
    tree.add_frame("tool", "cart", turn)

    def at_half(frame: str) -> np.ndarray:
        return tree.pose(frame, relative_to="world", at=0.5).as_matrix()

    def shift(x: float, y: float) -> np.ndarray:
        return Transform.from_translation([x, y, 0]).as_matrix()

    np.testing.assert_allclose(at_half("tool"), shift(1, 1) @ turn.as_matrix(), atol=1e-12)
    tree.reparent("tool", "base", keep="transform")  # now base -> tool: no moving edge between
    np.testing.assert_allclose(at_half("tool"), shift(0, 1) @ turn.as_matrix(), atol=1e-12)
    tree.reparent("tool", "cart", keep="transform")
    tree.make_static("cart", Transform.from_translation([5, 0, 0]))
    np.testing.assert_allclose(at_half("tool"), shift(5, 1) @ turn.as_matrix(), atol=1e-12)
    tree.make_dynamic("cart")
    tree.set_transform("cart", Transform.from_translation([[0.0, 0, 0], [0.0, 4, 0]]), stamp=[0.0, 1.0])
    np.testing.assert_allclose(at_half("tool"), shift(0, 3) @ turn.as_matrix(), atol=1e-12)
    tree.remove_frame("tool")
    tree.add_frame("arm", "world", samples, stamp=[0.0, 1.0])
    tree.add_frame("tool", "arm")  # the freed slot, under a new moving parent
    np.testing.assert_allclose(at_half("tool"), shift(1, 0), atol=1e-12)
