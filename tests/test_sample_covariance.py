"""Covariances carried by a moving frame's samples, and how a pose at a time uses them.

Oracles: pytransform3d's ``concat_globally_uncertain_transforms`` folded along the path,
with the moving edge's covariance at ``t`` written out by hand from the rule the docs give
(``(1 − s) Σ₀ + s Σ₁``, ``s = (t − t₀)/(t₁ − t₀)``; ``step``: the earlier sample's), and the
edge's mean from 4×4 matrices interpolated with pytransform3d's own ``pq_slerp``.
"""

from __future__ import annotations

import numpy as np
import pytest

import frametree as ft
from frametree import FrameTree, FrameTreeError, Transform

pt = pytest.importorskip("pytransform3d")
from pytransform3d.transformations import (  # noqa: E402
    pq_slerp,
    transform_from_pq,
)
from pytransform3d.uncertainty import concat_globally_uncertain_transforms  # noqa: E402


def random_cov(rng: np.random.Generator, size: float = 0.05) -> np.ndarray:
    a = rng.normal(size=(6, 6)) * size
    return a @ a.T + np.eye(6) * size**2 * 0.1


def random_pq(rng: np.random.Generator) -> np.ndarray:
    quat = rng.normal(size=4)
    return np.r_[rng.normal(size=3), quat / np.linalg.norm(quat) * np.sign(quat[0])]


def fold(edges: list) -> tuple[np.ndarray, np.ndarray]:
    mean, cov = np.eye(4), np.zeros((6, 6))
    for edge, edge_cov in edges:
        mean, cov = concat_globally_uncertain_transforms(edge, edge_cov, mean, cov)
    return mean, cov


@pytest.mark.parametrize("interpolation", ["linear", "step"])
def test_a_pose_through_a_moving_edge_blends_its_samples_covariances(interpolation: str) -> None:
    rng = np.random.default_rng(12 if interpolation == "linear" else 13)
    stamps = np.array([0.0, 1.0, 3.0])
    pqs = [random_pq(rng) for _ in stamps]
    covs = np.array([random_cov(rng) for _ in stamps])
    base, base_cov, tip, tip_cov = random_pq(rng), random_cov(rng), random_pq(rng), random_cov(rng)
    tree = FrameTree()
    tree.add_frame("world")
    tree.add_frame("base", "world", Transform.from_quaternion(base[3:], translation=base[:3]), covariance=base_cov)
    tree.add_frame("arm", "base", Transform.from_quaternion(np.array([p[3:] for p in pqs]),
                                                            translation=np.array([p[:3] for p in pqs])),
                   stamp=stamps, covariance=covs, interpolation=interpolation)
    tree.add_frame("tip", "arm", Transform.from_quaternion(tip[3:], translation=tip[:3]), covariance=tip_cov)
    times = np.array([0.0, 0.25, 1.0, 2.5, 3.0])
    got = tree.pose("tip", relative_to="world", at=times, covariance="fourth")
    for k, t in enumerate(times):
        j = min(int(np.searchsorted(stamps, t, side="right")) - 1, len(stamps) - 2)
        s = (t - stamps[j]) / (stamps[j + 1] - stamps[j])
        if interpolation == "step":
            s = float(s >= 1.0)
        arm = transform_from_pq(pq_slerp(pqs[j], pqs[j + 1], s))
        arm_cov = (1 - s) * covs[j] + s * covs[j + 1]
        mean, cov = fold([(transform_from_pq(base), base_cov), (arm, arm_cov), (transform_from_pq(tip), tip_cov)])
        np.testing.assert_allclose(got.pose[k].as_matrix(), mean, atol=1e-9)
        np.testing.assert_allclose(got.covariance[k], cov, rtol=1e-9, atol=1e-14)


def test_one_covariance_for_a_batch_and_samples_without_one() -> None:
    one, edge = np.diag([1e-4] * 3 + [1e-2] * 3), np.eye(6) * 1e-6
    tree = FrameTree()
    tree.add_frame("world")
    tree.add_frame("m", "world", interpolation="linear")
    tree.set_transform("m", Transform.from_translation([[0, 0, 0], [1, 0, 0]]), stamp=[0.0, 1.0], covariance=one)
    assert sorted(tree.sample_covariances("m")) == [0.0, 1.0]
    np.testing.assert_array_equal(tree.sample_covariances("m")[1.0], one)
    np.testing.assert_allclose(tree.pose("m", relative_to="world", at=0.5, covariance=True).covariance, one)
    tree.set_transform("m", Transform.from_translation([2, 0, 0]), stamp=2.0)  # without: exact
    np.testing.assert_allclose(tree.pose("m", relative_to="world", at=1.25, covariance=True).covariance, 0.75 * one)
    tree.make_static("m")
    tree.set_transform("m", Transform.identity(), covariance=edge)
    tree.make_dynamic("m", stamp=0.0)
    tree.set_transform("m", Transform.identity(), stamp=1.0, covariance=one)
    # a sample without its own counts with the edge's
    np.testing.assert_allclose(tree.pose("m", relative_to="world", at=0.5, covariance=True).covariance,
                               0.5 * edge + 0.5 * one)
    tree.set_transform("m", Transform.identity(), stamp=1.0)  # the sample written again, without: the edge's
    assert tree.sample_covariances("m") == {}
    np.testing.assert_allclose(tree.pose("m", relative_to="world", at=0.5, covariance=True).covariance, edge)


def test_sample_covariances_go_with_their_samples() -> None:
    one = np.eye(6) * 1e-3
    tree = FrameTree(history=2.0)
    tree.add_frame("world")
    tree.add_frame("m", "world", Transform.identity(), stamp=0.0, covariance=one)
    for t in range(1, 40):
        tree.set_transform("m", Transform.from_translation([t, 0, 0]), stamp=float(t), covariance=one * t)
    assert sorted(tree.sample_covariances("m")) == [37.0, 38.0, 39.0]  # the window's
    assert len(tree._covariances._samples[tree._id("m")]) <= 2 * 3 + 16  # what it dropped is forgotten
    copy = tree.copy()
    tree.remove_sample("m", 38.0)
    assert sorted(tree.sample_covariances("m")) == [37.0, 39.0]
    assert sorted(copy.sample_covariances("m")) == [37.0, 38.0, 39.0]
    tree.clear_samples("m")
    tree.set_transform("m", Transform.identity(), stamp=39.0)
    assert tree.sample_covariances("m") == {}
    copy.make_static("m")
    copy.make_dynamic("m", stamp=50.0)
    assert copy.sample_covariances("m") == {}
    copy.remove_frame("m")
    copy.add_frame("m", "world", Transform.identity(), stamp=39.0)
    assert copy.sample_covariances("m") == {}


def test_bad_sample_covariances_are_refused_and_change_nothing() -> None:
    tree = FrameTree()
    tree.add_frame("world")
    tree.add_frame("m", "world", Transform.identity(), stamp=0.0)
    two = Transform.from_translation([[1, 0, 0], [2, 0, 0]])
    with pytest.raises(FrameTreeError, match=r"frame 'm': covariance: expected one 6x6 for every sample or 2, "
                                             r"one per sample, got 3"):
        tree.set_transform("m", two, stamp=[1.0, 2.0], covariance=np.zeros((3, 6, 6)))
    bad = np.array([np.eye(6), -np.eye(6)])
    with pytest.raises(FrameTreeError, match=r"frame 'm': covariance\[1\] \(of sample 1\): expected a positive "
                                             r"semi-definite matrix, got one with eigenvalue -1.0"):
        tree.set_transform("m", two, stamp=[1.0, 2.0], covariance=bad)
    with pytest.raises(FrameTreeError, match=r"covariance: expected a 6x6 array of finite numbers, got shape \(5, 5\)"):
        tree.set_transform("m", two, stamp=[1.0, 2.0], covariance=np.eye(5))
    assert len(tree.samples("m")[0]) == 1 and tree.sample_covariances("m") == {}


def test_nan_rows_are_samples_without_one() -> None:
    """``parse_samples(covariances=True)``'s form: a row of NaN is a sample that carries none."""
    tree = FrameTree()
    tree.add_frame("world")
    tree.add_frame("m", "world", interpolation="linear")
    covs = np.array([np.eye(6), np.full((6, 6), np.nan), 3 * np.eye(6)])
    tree.set_transform("m", Transform.identity(3), stamp=[0.0, 1.0, 2.0], covariance=covs)
    assert sorted(tree.sample_covariances("m")) == [0.0, 2.0]
    np.testing.assert_allclose(tree.pose("m", relative_to="world", at=0.5, covariance=True).covariance, 0.5 * np.eye(6))
    half = np.eye(6)
    half[0, 0] = np.nan  # partly NaN is no covariance at all
    with pytest.raises(FrameTreeError, match=r"covariance\[0\] \(of sample 0\): expected a 6x6 array of finite"):
        tree.set_transform("m", Transform.identity(1), stamp=[3.0], covariance=half[None])


def test_a_scene_file_keeps_sample_covariances(tmp_path) -> None:
    rng = np.random.default_rng(40)
    tree = FrameTree()
    tree.add_frame("world")
    covs = np.array([random_cov(rng), np.full((6, 6), np.nan), np.diag([1e-4] * 3 + [1e-2] * 3)])
    tree.add_frame("m", "world", Transform.from_translation([[0, 0, 0], [1, 0, 0], [2, 0, 0]]),
                   stamp=[0.0, 1.0, 2.0], covariance=covs)
    path = tmp_path / "scene.yaml"
    ft.save_scene(tree, path)
    text = path.read_text()
    assert "covariance: {diagonal: [0.0001, 0.0001, 0.0001, 0.01, 0.01, 0.01]}}" in text
    back = ft.load_scene(path)
    assert sorted(back.sample_covariances("m")) == [0.0, 2.0]
    for t, cov in tree.sample_covariances("m").items():
        np.testing.assert_array_equal(back.sample_covariances("m")[t], cov)
    sf = ft.SceneFile.open(path)
    sf.tree.set_transform("m", Transform.from_translation([1, 0, 0]), stamp=1.0, covariance=np.eye(6))  # same pose
    sf.save()
    assert ft.load_scene(path).sample_covariances("m").keys() == {0.0, 1.0, 2.0}


def test_an_include_of_a_tree_keeps_its_sample_covariances() -> None:
    from frametree._graph.graft import graft

    part = FrameTree()
    part.add_frame("base")
    part.add_frame("m", "base", Transform.from_translation([[0, 0, 0], [1, 0, 0]]), stamp=[0.0, 1.0],
                   covariance=np.array([np.eye(6), 2 * np.eye(6)]))
    tree = FrameTree()
    tree.add_frame("site")
    graft(tree, part, under="site", prefix="p/")
    assert sorted(tree.sample_covariances("p/m")) == [0.0, 1.0]
    np.testing.assert_array_equal(tree.sample_covariances("p/m")[1.0], 2 * np.eye(6))


def test_a_copy_shares_sample_covariances_until_either_writes() -> None:
    """A copy (what a service's big read takes) costs O(frames): the covariances are shared, and
    copied by whichever tree writes first, so neither sees the other's writes."""
    tree = FrameTree()
    tree.add_frame("world")
    tree.add_frame("m", "world", Transform.identity(3), stamp=[0.0, 1.0, 2.0], covariance=np.eye(6))
    copy = tree.copy()
    i = tree._id("m")
    assert copy._covariances._samples[i] is tree._covariances._samples[i]
    tree.set_transform("m", Transform.identity(), stamp=3.0, covariance=2 * np.eye(6))
    tree.remove_sample("m", 0.0)
    assert sorted(tree.sample_covariances("m")) == [1.0, 2.0, 3.0]
    assert sorted(copy.sample_covariances("m")) == [0.0, 1.0, 2.0]
    copy.set_transform("m", Transform.identity(), stamp=1.0)  # written again without one
    assert sorted(copy.sample_covariances("m")) == [0.0, 2.0]
    assert sorted(tree.sample_covariances("m")) == [1.0, 2.0, 3.0]
    third = copy.copy()
    copy.remove_sample("m", 2.0)
    assert sorted(third.sample_covariances("m")) == [0.0, 2.0] and sorted(copy.sample_covariances("m")) == [0.0]


def _seen(tree: FrameTree) -> tuple[dict[float, bytes], bytes | str]:
    """What a reader of ``tree`` sees of frame ``m``'s covariances: by sample, and one pose's."""
    stamps = tree.samples("m")[0]
    try:
        pose = tree.pose("m", relative_to="w", at=float(stamps[0]) + 0.1, covariance=True).covariance.tobytes()
    except (FrameTreeError, IndexError) as exc:  # (no samples, or one)
        pose = repr(exc)
    return {t: c.tobytes() for t, c in tree.sample_covariances("m").items()}, pose


@pytest.mark.parametrize("seed", range(12))
def test_copies_sharing_sample_covariances_never_see_each_others_writes(seed: int) -> None:
    """Random writes (samples with and without covariances, alone and in batches with NaN
    rows, removed, cleared, dropped by a history window, another frame removed and added in
    a freed slot; and arrays the caller or a reader changes after) on one of three
    trees copied from one another: each tree's covariances are those of its own model (a
    plain dict per tree), and the other trees see nothing of the write."""
    rng = np.random.default_rng(seed)
    tree = FrameTree(history=[None, 2.0][seed % 2])
    tree.add_frame("w")
    tree.add_frame("m", "w", interpolation="linear")
    trees, models = [tree], [{}]
    for step in range(60):
        k = int(rng.integers(len(trees)))
        if len(trees) < 3 and rng.random() < 0.15:
            trees.append(trees[k].copy())
            models.append(dict(models[k]))
            continue
        tree, model = trees[k], models[k]
        others = [_seen(t) for j, t in enumerate(trees) if j != k]
        op = int(rng.integers(6))
        if op <= 1:  # samples: one, or two of which one may carry none (a NaN row)
            stamps = np.round(rng.uniform(0, 10, 1 + op), 2)
            covs = np.array([random_cov(rng) for _ in stamps])
            if op and rng.random() < 0.4:
                covs[1] = np.nan
            given = covs.copy()
            try:
                tree.set_transform("m", Transform.from_translation(rng.normal(size=(len(stamps), 3))),
                                   stamp=stamps, covariance=covs)
            except FrameTreeError:
                continue  # (older than the window allows)
            covs[:] = 7.0  # the caller reuses its array
            for t, c in zip(stamps.tolist(), given):
                if np.isnan(c[0, 0]):
                    model.pop(t, None)
                else:
                    model[t] = c
        elif op == 2 and len(tree.samples("m")[0]) > 1:
            t = float(tree.samples("m")[0][0])
            tree.remove_sample("m", t)
            model.pop(t, None)
        elif op == 3 and rng.random() < 0.3:
            tree.clear_samples("m")
            model.clear()
        elif op == 4:  # a frame removed, and one added in its slot
            if "n" in tree:
                tree.remove_frame("n")
            else:
                tree.add_frame("n", "w", Transform.identity(2), stamp=[0.0, 1.0], covariance=random_cov(rng))
        elif op == 5:  # a reader changes what it was given
            for c in tree.sample_covariances("m").values():
                c[:] = -1.0
        held = tree.samples("m")[0].tolist()
        for t in [t for t in model if t not in held]:
            del model[t]  # (dropped by the window)
        got = tree.sample_covariances("m")
        assert sorted(got) == sorted(model), (seed, step)
        assert all(np.array_equal(got[t], model[t]) for t in model), (seed, step)
        assert [_seen(t) for j, t in enumerate(trees) if j != k] == others, (seed, step, op)
