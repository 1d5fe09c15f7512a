"""Covariances of edges, and poses with their covariance propagated along the path.

``Covariances`` is the mixin half of ``FrameTree`` that reads what its ``CovarianceTable``
(``covtable``) keeps, per frame an optional 6×6 covariance of its edge ``tf_parent_frame``
and of its samples, and answers ``pose(..., covariance=True)``. The convention and the algebra are ``_uncertainty``'s:
``T = exp(ξ) T̄`` with ``ξ = (ω, v)`` in the parent's axes (pytransform3d's global
perturbation). Edges are taken as independent. A joint frame's covariance is its
origin's, which under a left perturbation is also its edge's at every position.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from .. import _quaternion as q
from .. import _uncertainty as u
from .._errors import FrameTreeError
from .._transform import Transform
from .common import _IDENTITY
from .covtable import checked_covariance
from .walk import edge_at, times_on
from .store import FrameStore

__all__ = ["Covariances", "UncertainPose", "pose_fusion"]


class UncertainPose(NamedTuple):
    """A pose and its 6×6 covariance, from ``pose(..., covariance=True)``.

    ``covariance`` is of ``ξ = (ω, v)`` (rotation first, then translation, exponential
    coordinates) in a left perturbation ``T = exp(ξ) T̄`` of ``pose``: the uncertainty in
    the axes of the frame the pose is relative to, as pytransform3d's ``uncertainty``
    module writes it. ``(6, 6)`` at one time, ``(N, 6, 6)`` at N.
    """

    pose: Transform
    covariance: np.ndarray


def pose_fusion(poses: Transform, covariances: Any) -> UncertainPose:
    """The one pose that K independent estimates of it, each with its covariance, agree on best.

    Barfoot & Furgale's fusion (as pytransform3d's ``pose_fusion``): Gauss-Newton on
    ``Σₖ ½ eₖᵀ Σₖ⁻¹ eₖ``, ``eₖ = log(T T̄ₖ⁻¹)``, in ``UncertainPose``'s convention.

    Parameters
    ----------
    poses : Transform
        A stack of K estimates of the same pose (relative to the same frame).
    covariances : array, shape (K, 6, 6)
        Their covariances, positive definite (fusion weighs each by its inverse).

    Returns
    -------
    UncertainPose
        The fused pose and its covariance.
    """
    if not isinstance(poses, Transform) or poses.single:
        raise FrameTreeError(f"pose_fusion: poses: expected a stack of K transforms, got "
                             f"{'one transform' if isinstance(poses, Transform) else type(poses).__name__}")
    covs = np.asarray(covariances, dtype=float) if np.ndim(covariances) == 3 else None
    if covs is None or len(covs) != len(poses):
        raise FrameTreeError(f"pose_fusion: covariances: expected {len(poses)} 6x6 matrices, one per pose, got "
                             f"shape {np.shape(covariances)}")
    checked = np.array([checked_covariance(c, f"estimate {k}") for k, c in enumerate(covs)])
    for k, c in enumerate(checked):
        if np.linalg.eigvalsh(c)[0] <= 1e-300:
            raise FrameTreeError(f"pose_fusion: covariances[{k}]: expected a positive definite matrix (fusion "
                                 "weighs each estimate by its inverse), got a singular one")
    mean, cov = u.fuse(poses._dq, checked)
    return UncertainPose(Transform._wrap(mean), cov)


class Covariances(FrameStore):
    """Edge covariances and the poses that carry them, over the ``CovarianceTable`` in ``_covariances``."""

    def sample_covariances(self, frame: str) -> dict[float, np.ndarray]:
        """The covariances of dynamic frame ``frame``'s samples that carry one, by stamp (copies).

        Given with ``set_transform(..., stamp=, covariance=)``; a sample without one has its
        edge's (``covariance``), if any, else none. See ``pose`` for how they are interpolated.
        """
        i = self._id(frame)
        history = self._dynamic.get(i)
        return {} if history is None else self._covariances.samples(i, history)

    def covariance(self, frame: str) -> np.ndarray | None:
        """The 6×6 covariance of ``frame``'s edge (see ``UncertainPose``), ``None`` when it has none.

        Set with ``add_frame(..., covariance=)`` or ``set_transform(..., covariance=)``; a
        ``set_transform`` without one leaves the edge without, and ``reparent`` with
        ``keep="pose"`` (a new edge) drops it.
        """
        cov = self._covariances.edge.get(self._id(frame))
        return None if cov is None else cov.copy()

    def _uncertain_pose(self, frame: str, relative_to: str, at: Any, order: Any) -> UncertainPose:
        """``pose(frame, relative_to=..., at=..., covariance=order)``."""
        tree: Any = self
        if order is True:
            order = "first"
        if order not in u.ORDERS:
            raise FrameTreeError(f"covariance: expected True, 'first' or 'fourth', got {order!r}")
        i, r = tree._id(frame), tree._id(relative_to)
        side_i, side_r, times, single = times_on(tree, i, r, at)
        mean_i, cov_i = self._down(side_i, times, order)
        mean_r, cov_r = self._down(side_r, times, order)
        _, cov = u.compound(*u.invert(mean_r, cov_r), mean_i, cov_i, order)
        pose = tree.pose(frame, relative_to=relative_to, at=at)
        return UncertainPose(pose, cov[0] if single else cov)

    def _down(self, chain: list[int], times: np.ndarray, order: str) -> tuple[np.ndarray, np.ndarray]:
        """The mean ``(N, 8)`` and covariance ``(N, 6, 6)`` of the chain's last frame in the frame
        above its first (frames top-down), compounding edge by edge."""
        tree: Any = self
        n = len(times)
        mean = np.tile(_IDENTITY, (n, 1))
        cov = np.zeros((n, 6, 6))
        for x in chain:
            edge = edge_at(tree, x, times)
            own = self._covariances.at(x, self._dynamic.get(x), times)
            if own is None:  # an exact edge adds nothing, at any order
                mean = q.dqmul(mean, edge)
            else:
                mean, cov = u.compound(mean, cov, edge, own, order)
        return mean, cov
