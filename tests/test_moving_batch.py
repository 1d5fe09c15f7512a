"""Many frames at many times, and the batched path's own state, against 4×4 matrices.

``poses(frames, relative_to=ref, at=times)`` is a list with one stack per frame;
each is checked against matrix products of the edges, the moving ones interpolated
with scipy (``Slerp`` and a lerp for ``"linear"``, ``T₀ expm(s logm(T₀⁻¹ T₁))`` for
``"sclerp"``), and against the single queries. A batch large enough to take the
chunked path, and ScLERP's kept relative samples after every kind of insert, are
checked the same way.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm, logm
from scipy.spatial.transform import Rotation, Slerp

from frametree import ExtrapolationError, FrameTree, Transform
from oracles import homogeneous


def tf(rot: Rotation, t) -> Transform:
    return Transform.from_quaternion(rot.as_quat(), order="xyzw", translation=t)


def edge_matrix(stamps: np.ndarray, rots: Rotation, trans: np.ndarray, method: str, t: float) -> np.ndarray:
    """A moving edge at ``t`` as a 4×4 matrix, by scipy (never by frametree)."""
    k = int(np.clip(np.searchsorted(stamps, t, side="right") - 1, 0, len(stamps) - 2))
    s = (t - stamps[k]) / (stamps[k + 1] - stamps[k])
    m0 = homogeneous(rots[k].as_matrix(), trans[k])
    m1 = homogeneous(rots[k + 1].as_matrix(), trans[k + 1])
    if s <= 0.0:  # at a sample, every method gives it
        return m0
    if method == "step":
        return m1 if s >= 1.0 else m0
    if method == "sclerp":
        return m0 @ np.real(expm(s * logm(np.linalg.inv(m0) @ m1)))
    rot = Slerp(stamps[k:k + 2], rots[k:k + 2])([t])[0]
    return homogeneous(rot.as_matrix(), trans[k] + s * (trans[k + 1] - trans[k]))


class Scene:
    """world ─ base ─ arm* ─ wrist* ─ tool, world ─ cart* ─ camera (* moving), with matrices."""

    def __init__(self, seed: int, n: int = 6) -> None:
        rng = np.random.default_rng(seed)
        self.stamps = np.cumsum(rng.uniform(0.1, 1.0, size=n))
        self.tree = FrameTree()
        self.tree.add_frame("world")
        self.static = {}
        self.moving = {}
        for name, parent in (("base", "world"), ("tool", "wrist"), ("camera", "cart")):
            rot, t = Rotation.random(random_state=int(rng.integers(2**31))), rng.normal(size=3)
            self.static[name] = (parent, homogeneous(rot.as_matrix(), t), tf(rot, t))
        self._edges: dict[tuple[str, float], np.ndarray] = {}  # scipy's logm is slow: each edge once
        self.parents = {"base": "world", "arm": "base", "wrist": "arm", "tool": "wrist",
                        "cart": "world", "camera": "cart"}
        for name, method in (("arm", "sclerp"), ("wrist", "linear"), ("cart", "step")):
            # small turns between samples keep logm on its principal branch
            rotvecs = np.cumsum(rng.normal(scale=0.4, size=(n, 3)), axis=0)
            rots, trans = Rotation.from_rotvec(rotvecs), rng.normal(size=(n, 3))
            self.moving[name] = (method, rots, trans)
        for name in ("base", "arm", "wrist", "tool", "cart", "camera"):
            parent = self.parents[name]
            if name in self.static:
                self.tree.add_frame(name, parent, self.static[name][2])
            else:
                method, rots, trans = self.moving[name]
                self.tree.add_frame(name, parent, tf(rots, trans), stamp=self.stamps, interpolation=method)

    def in_world(self, name: str, t: float) -> np.ndarray:
        m = np.eye(4)
        while name != "world":
            if name in self.static:
                edge = self.static[name][1]
            else:
                if (name, t) not in self._edges:
                    method, rots, trans = self.moving[name]
                    self._edges[name, t] = edge_matrix(self.stamps, rots, trans, method, t)
                edge = self._edges[name, t]
            m = edge @ m
            name = self.parents[name]
        return m

    def matrix(self, name: str, ref: str, t: float) -> np.ndarray:
        return np.linalg.inv(self.in_world(ref, t)) @ self.in_world(name, t)


FRAMES = ["tool", "camera", "base", "wrist", "world", "arm"]


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("ref", ["world", "wrist", "camera"])
def test_poses_at_many_times_are_one_stack_per_frame_matching_matrices(seed, ref):
    scene = Scene(seed)
    rng = np.random.default_rng(seed + 100)
    times = rng.uniform(scene.stamps[0], scene.stamps[-1], size=7)
    times[2] = scene.stamps[3]  # at a stamp, and twice the same time
    times[5] = times[1]
    out = scene.tree.poses(FRAMES, relative_to=ref, at=times)
    assert isinstance(out, list) and len(out) == len(FRAMES)
    for frame, stack in zip(FRAMES, out):
        assert len(stack) == len(times)
        single = scene.tree.pose(frame, relative_to=ref, at=times)
        assert stack.approx_equal(single, atol=1e-12).all()
        for j, t in enumerate(times):
            np.testing.assert_allclose(stack[j].as_matrix(), scene.matrix(frame, ref, t), atol=1e-8)


def test_poses_at_one_time_keeps_its_stack_and_every_frame_by_default():
    scene = Scene(4)
    t = float(np.mean(scene.stamps))
    one = scene.tree.poses(FRAMES, relative_to="camera", at=t)
    assert isinstance(one, Transform) and len(one) == len(FRAMES)
    for k, frame in enumerate(FRAMES):
        np.testing.assert_allclose(one[k].as_matrix(), scene.matrix(frame, "camera", t), atol=1e-8)
    every = scene.tree.poses(relative_to="world", at=[t, t])
    assert len(every) == len(scene.tree) and all(len(stack) == 2 for stack in every)
    assert scene.tree.poses([], relative_to="world", at=[t, t]) == []


def test_poses_at_many_times_refuses_a_time_outside_the_data_naming_the_edge():
    scene = Scene(5)
    with pytest.raises(ExtrapolationError) as err:
        scene.tree.poses(["tool", "camera"], relative_to="world", at=[scene.stamps[0], scene.stamps[-1] + 1.0])
    assert err.value.kind == "future" and err.value.frame in ("arm", "wrist", "cart")


@pytest.mark.parametrize("method", ["linear", "sclerp", "step"])
def test_a_large_unsorted_batch_matches_the_matrices(method):
    """Enough times and edges for the chunked path, in random order."""
    rng = np.random.default_rng(9)
    n, edges = 40, 3
    stamps = np.cumsum(rng.uniform(0.5, 1.5, size=n))
    tree = FrameTree()
    tree.add_frame("f0")
    data = []
    for k in range(edges):
        rots = Rotation.from_rotvec(np.cumsum(rng.normal(scale=0.3, size=(n, 3)), axis=0))
        trans = rng.normal(size=(n, 3))
        data.append((rots, trans))
        tree.add_frame(f"f{k + 1}", f"f{k}", tf(rots, trans), stamp=stamps, interpolation=method)
    times = rng.uniform(stamps[0], stamps[-1], size=5000)
    got = tree.pose(f"f{edges}", relative_to="f0", at=times)
    for j in rng.choice(len(times), size=8, replace=False):
        want = np.eye(4)
        for rots, trans in data:
            want = want @ edge_matrix(stamps, rots, trans, method, times[j])
        np.testing.assert_allclose(got[j].as_matrix(), want, atol=1e-8)
        assert got[j].approx_equal(tree.pose(f"f{edges}", relative_to="f0", at=float(times[j])), atol=1e-12)


def test_sclerp_after_every_kind_of_insert_matches_the_matrix_power():
    """ScLERP keeps each sample's relative to the next; every edit must reach it."""
    rng = np.random.default_rng(11)
    tree = FrameTree(history=50.0)
    tree.add_frame("w")
    held: dict[float, tuple[Rotation, np.ndarray]] = {}

    def put(stamps, count=None) -> None:
        rots = Rotation.from_rotvec(rng.normal(scale=0.5, size=(len(stamps), 3)))
        trans = rng.normal(size=(len(stamps), 3))
        for k, t in enumerate(stamps):
            held[float(t)] = (rots[k], trans[k])
        if "m" not in tree:
            tree.add_frame("m", "w", tf(rots, trans), stamp=np.asarray(stamps, float), interpolation="sclerp")
        elif len(stamps) == 1:
            tree.set_transform("m", tf(rots[0], trans[0]), stamp=float(stamps[0]))
        else:
            tree.set_transform("m", tf(rots, trans), stamp=np.asarray(stamps, float))

    def check() -> None:
        newest = max(held)
        for t in [t for t in held if t < newest - 50.0]:
            del held[t]
        stamps = np.array(sorted(held))
        rots = Rotation.concatenate([held[t][0] for t in stamps])
        trans = np.array([held[t][1] for t in stamps])
        times = rng.uniform(stamps[0], stamps[-1], size=5000)  # enough for the per-edge path
        times[:len(stamps)] = stamps
        got = tree.pose("m", relative_to="w", at=times).as_matrix()
        for j in [0, len(stamps) - 1, *rng.choice(len(times), size=3, replace=False)]:
            np.testing.assert_allclose(got[j], edge_matrix(stamps, rots, trans, "sclerp", times[j]), atol=1e-8)

    put([0.0, 1.0, 2.0, 3.0])
    check()
    for t in (4.0, 5.0, 6.0, 7.0, 8.0):  # appends, through buffer growth
        put([t])
    check()
    put([2.5])  # out of order, in the middle
    check()
    put([5.0])  # a stamp already held: replaced
    check()
    put([0.0])  # the first one replaced
    check()
    put([6.5, 1.5, 9.0])  # a bulk merge
    check()
    for t in np.arange(10.0, 70.0, 3.0):  # past the window: old samples dropped
        put([float(t)])
    check()
    put([45.5])
    check()
    copy = tree.copy()
    put([70.5])
    times = np.linspace(50.0, 67.0, 5000)
    assert copy.pose("m", relative_to="w", at=times).approx_equal(
        tree.pose("m", relative_to="w", at=times), atol=1e-12).all()
