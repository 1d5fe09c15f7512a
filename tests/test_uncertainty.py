"""Edge covariances and ``pose(..., covariance=...)``, against pytransform3d and Monte Carlo.

Oracles: pytransform3d's ``concat_globally_uncertain_transforms`` (Barfoot & Furgale's
fourth-order compounding) and ``invert_uncertain_transform`` folded along the path by
hand, its ``adjoint_from_transform`` for the first-order sum, and Monte Carlo: 10⁵ poses
drawn edge by edge as ``exp(ξ) T̄`` with 4×4 matrices (pytransform3d's exponential map),
whose sample covariance of ``log(T T̄⁻¹)`` must be within its statistical error of the
propagated covariance, on chains of 2 to 20 edges.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from frametree import FrameTree, FrameTreeError, Joint, Transform, UncertainPose

pt = pytest.importorskip("pytransform3d")
from pytransform3d.trajectories import (  # noqa: E402
    exponential_coordinates_from_transforms,
    transforms_from_exponential_coordinates,
)
from pytransform3d.transformations import adjoint_from_transform, invert_transform  # noqa: E402
from pytransform3d.uncertainty import concat_globally_uncertain_transforms, invert_uncertain_transform  # noqa: E402

SETTINGS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def random_cov(rng: np.random.Generator, rot: float = 0.03, trans: float = 0.03) -> np.ndarray:
    """A random positive definite 6×6 covariance, rotation (rad) then translation std about ``rot``, ``trans``."""
    a = rng.normal(size=(6, 6)) * np.array([rot] * 3 + [trans] * 3)[:, None] / np.sqrt(6)
    return a @ a.T + np.diag([rot**2] * 3 + [trans**2] * 3) * 0.1


def random_edge(rng: np.random.Generator) -> Transform:
    return Transform.from_rotvec(rng.normal(size=3), translation=rng.normal(size=3))


def two_sided(rng: np.random.Generator, n_frame: int, n_ref: int) -> tuple[FrameTree, list, list]:
    """A root ``c`` with a chain of ``n_frame`` uncertain edges down to ``a`` and ``n_ref`` down to ``r``;
    and each side's (4×4 mean, covariance) pairs, top-down."""
    tree = FrameTree()
    tree.add_frame("c")
    sides = []
    for prefix, n, end in (("a", n_frame, "a"), ("r", n_ref, "r")):
        parent, edges = "c", []
        for k in range(n):
            name = end if k == n - 1 else f"{prefix}{k}"
            edge, cov = random_edge(rng), random_cov(rng)
            tree.add_frame(name, parent, edge, covariance=cov)
            edges.append((edge.as_matrix(), cov))
            parent = name
        sides.append(edges)
    return tree, sides[0], sides[1]


def fold(edges: list) -> tuple[np.ndarray, np.ndarray]:
    """pytransform3d: the chain's product top-down, ``T₁ T₂ …`` (B2C left-multiplied to A2B)."""
    mean, cov = np.eye(4), np.zeros((6, 6))
    for edge, edge_cov in edges:
        mean, cov = concat_globally_uncertain_transforms(edge, edge_cov, mean, cov)
    return mean, cov


def fold_first(edges: list) -> tuple[np.ndarray, np.ndarray]:
    """The first-order sum ``Σ₁ + Ad Σ₂ Adᵀ`` with pytransform3d's adjoint."""
    mean, cov = np.eye(4), np.zeros((6, 6))
    for edge, edge_cov in edges:
        ad = adjoint_from_transform(mean)
        mean, cov = mean @ edge, cov + ad @ edge_cov @ ad.T
    return mean, cov


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.integers(1, 20), st.integers(0, 6))
def test_pose_covariance_matches_pytransform3d(seed: int, n_frame: int, n_ref: int) -> None:
    rng = np.random.default_rng(seed)
    tree, side_a, side_r = two_sided(rng, n_frame, n_ref)
    ref = "r" if n_ref else "c"
    mean_a, cov_a = fold(side_a)
    mean_r, cov_r = fold(side_r)
    inv_r, inv_cov = invert_uncertain_transform(mean_r, cov_r)
    mean, cov = concat_globally_uncertain_transforms(mean_a, cov_a, inv_r, inv_cov)
    got = tree.pose("a", relative_to=ref, covariance="fourth")
    assert isinstance(got, UncertainPose)
    np.testing.assert_allclose(got.pose.as_matrix(), mean, atol=1e-9)
    np.testing.assert_allclose(got.covariance, cov, atol=1e-12, rtol=1e-9)
    # first order (the default): the adjoint sum, inverted exactly
    mean_a, cov_a = fold_first(side_a)
    mean_r, cov_r = fold_first(side_r)
    inv_r, inv_cov = invert_uncertain_transform(mean_r, cov_r)
    ad = adjoint_from_transform(inv_r)
    np.testing.assert_allclose(tree.pose("a", relative_to=ref, covariance=True).covariance,
                               inv_cov + ad @ cov_a @ ad.T, atol=1e-12, rtol=1e-9)


def test_inversion_alone_is_pytransform3ds() -> None:
    rng = np.random.default_rng(7)
    edge, cov = random_edge(rng), random_cov(rng, 0.2, 0.5)
    tree = FrameTree()
    tree.add_frame("world")
    tree.add_frame("camera", "world", edge, covariance=cov)
    mean, want = invert_uncertain_transform(edge.as_matrix(), cov)
    got = tree.pose("world", relative_to="camera", covariance=True)
    np.testing.assert_allclose(got.pose.as_matrix(), mean, atol=1e-12)
    np.testing.assert_allclose(got.covariance, want, atol=1e-14)
    np.testing.assert_allclose(tree.pose("camera", relative_to="world", covariance=True).covariance, cov)


def monte_carlo(edges_a: list, edges_r: list, n: int, rng: np.random.Generator) -> np.ndarray:
    """Sample covariance of ``log(T T̄⁻¹)``, ``T = inv(T_c_r) T_c_a``, each edge drawn as ``exp(ξ) T̄``."""
    def draw(edges: list) -> tuple[np.ndarray, np.ndarray]:
        samples = np.broadcast_to(np.eye(4), (n, 4, 4))
        mean = np.eye(4)
        for edge, cov in edges:
            xi = rng.multivariate_normal(np.zeros(6), cov, size=n)
            samples = samples @ (transforms_from_exponential_coordinates(xi) @ edge)
            mean = mean @ edge
        return samples, mean
    sa, ma = draw(edges_a)
    sr, mr = draw(edges_r)
    samples = np.linalg.inv(sr) @ sa
    mean = invert_transform(mr) @ ma
    xi = exponential_coordinates_from_transforms(samples @ invert_transform(mean))
    return np.cov(xi.T)


@pytest.mark.parametrize(("n_frame", "n_ref", "order"), [(2, 0, "first"), (1, 1, "fourth"), (5, 3, "fourth"),
                                                         (20, 0, "fourth"), (12, 8, "first")])
def test_pose_covariance_matches_monte_carlo(n_frame: int, n_ref: int, order: str) -> None:
    rng = np.random.default_rng(100 * n_frame + n_ref)
    tree, side_a, side_r = two_sided(rng, n_frame, n_ref)
    n = 100_000
    sample = monte_carlo(side_a, side_r, n, rng)
    cov = tree.pose("a", relative_to="r" if n_ref else "c", covariance=order).covariance
    # the standard error of each entry of a sample covariance of n Gaussian draws
    se = np.sqrt((np.outer(np.diag(cov), np.diag(cov)) + cov**2) / n)
    assert np.all(np.abs(sample - cov) < 5 * se), np.max(np.abs(sample - cov) / se)


def test_at_times_a_stack_of_covariances_through_a_moving_edge() -> None:
    rng = np.random.default_rng(3)
    cov_base, cov_tip = random_cov(rng), random_cov(rng)
    tree = FrameTree()
    tree.add_frame("world")
    tree.add_frame("base", "world", random_edge(rng), covariance=cov_base)
    tree.add_frame("arm", "base", Transform.from_axis_angle([0, 0, 1], [0.0, 2.0], translation=[[1, 0, 0]] * 2),
                   stamp=[0.0, 1.0])
    tree.add_frame("tip", "arm", random_edge(rng), covariance=cov_tip)
    times = np.array([0.0, 0.3, 1.0])
    got = tree.pose("tip", relative_to="world", at=times, covariance=True)
    assert got.covariance.shape == (3, 6, 6) and len(got.pose) == 3
    for k, t in enumerate(times):
        arm = tree.pose("arm", relative_to="base", at=float(t)).as_matrix()
        base = tree.pose("base", relative_to="world").as_matrix()
        want = fold_first([(base, cov_base), (arm, np.zeros((6, 6))), (tree.transform("tip").as_matrix(), cov_tip)])
        np.testing.assert_allclose(got.covariance[k], want[1], atol=1e-12)
        np.testing.assert_allclose(got.pose[k].as_matrix(), want[0], atol=1e-12)
    single = tree.pose("tip", relative_to="world", at=0.3, covariance=True)
    assert single.covariance.shape == (6, 6)


def test_a_joint_frames_covariance_is_its_origins_at_every_position() -> None:
    rng = np.random.default_rng(5)
    cov = random_cov(rng)
    origin = random_edge(rng)
    tree = FrameTree()
    tree.add_frame("base")
    tree.add_frame("arm", "base", origin, joint=Joint("revolute", axis=[0, 0, 1]), covariance=cov)
    tree.add_frame("hand", "arm", Transform.from_translation([1, 0, 0]))
    tree.set_joint_positions({"arm": 0.7})
    np.testing.assert_allclose(tree.pose("hand", relative_to="base", covariance=True).covariance, cov)
    np.testing.assert_allclose(tree.pose("arm", relative_to="base", covariance=True).covariance, cov)


def test_edges_keep_drop_and_copy_their_covariance() -> None:
    cov = np.diag([1e-4] * 3 + [1e-2] * 3)
    tree = FrameTree()
    tree.add_frame("world")
    tree.add_frame("a", "world", Transform.from_translation([1, 0, 0]), covariance=cov)
    tree.add_frame("b", "world")
    assert tree.covariance("b") is None
    np.testing.assert_array_equal(tree.covariance("a"), cov)
    other = tree.copy()
    tree.set_transform("a", Transform.from_translation([2, 0, 0]))  # a new value, given exact
    assert tree.covariance("a") is None
    np.testing.assert_array_equal(other.covariance("a"), cov)
    assert not tree.pose("a", relative_to="world", covariance=True).covariance.any()
    tree.set_transform("a", Transform.from_translation([2, 0, 0]), covariance=cov)
    tree.reparent("a", "b", keep="transform")  # the same edge: its covariance stays
    np.testing.assert_array_equal(tree.covariance("a"), cov)
    tree.reparent("a", "world")  # a new edge (the pose kept): the old edge's covariance is not its
    assert tree.covariance("a") is None
    tree.set_transform("a", Transform.identity(), covariance=cov)
    tree.remove_frame("a")
    tree.add_frame("a", "world")  # the slot reused: nothing left over
    assert tree.covariance("a") is None


@pytest.mark.parametrize(("value", "words"), [
    (np.eye(5), "expected a 6x6 array of finite numbers, got shape (5, 5)"),
    ("big", "expected a 6x6 array of finite numbers"),
    (np.full((6, 6), np.nan), "expected a 6x6 array of finite numbers"),
    (np.triu(np.ones((6, 6))), "expected a symmetric matrix"),
    (-np.eye(6), "expected a positive semi-definite matrix, got one with eigenvalue -1.0"),
])
def test_a_bad_covariance_is_refused_naming_the_frame(value: object, words: str) -> None:
    tree = FrameTree()
    tree.add_frame("world")
    with pytest.raises(FrameTreeError, match="frame 'a': covariance: ") as info:
        tree.add_frame("a", "world", covariance=value)
    assert words in str(info.value)
    assert "a" not in tree  # refused before anything changed


def test_a_bad_covariance_order_is_refused() -> None:
    tree = FrameTree()
    tree.add_frame("world")
    tree.add_frame("m", "world", Transform.identity(), stamp=0.0)
    with pytest.raises(FrameTreeError, match="covariance: expected True, 'first' or 'fourth', got 'second'"):
        tree.pose("m", relative_to="world", covariance="second")  # type: ignore[call-overload]


def test_pose_fusion_matches_pytransform3d() -> None:
    from pytransform3d.uncertainty import pose_fusion as pt_fusion

    from frametree import pose_fusion

    rng = np.random.default_rng(11)
    base = random_edge(rng)
    for k in (2, 3, 6):
        estimates = Transform.concatenate([Transform.exp(rng.normal(size=6) * 0.3) * base for _ in range(k)])
        covs = np.array([random_cov(rng, 0.1, 0.2) for _ in range(k)])
        mean, cov, _ = pt_fusion(estimates.as_matrix(), covs)
        fused = pose_fusion(estimates, covs)
        assert isinstance(fused, UncertainPose)
        np.testing.assert_allclose(fused.pose.as_matrix(), mean, atol=1e-10)
        np.testing.assert_allclose(fused.covariance, cov, atol=1e-12, rtol=1e-8)
    # two equal estimates: the same pose, half the covariance
    one = random_cov(rng)
    twice = pose_fusion(Transform.concatenate([base, base]), [one, one])
    np.testing.assert_allclose(twice.pose.as_matrix(), base.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(twice.covariance, one / 2, atol=1e-15)
    with pytest.raises(FrameTreeError, match=r"covariances\[1\]: expected a positive definite matrix"):
        pose_fusion(Transform.concatenate([base, base]), [one, np.zeros((6, 6))])
    with pytest.raises(FrameTreeError, match="expected 2 6x6 matrices, one per pose, got shape"):
        pose_fusion(Transform.concatenate([base, base]), [one])
