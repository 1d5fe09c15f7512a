"""Covariances of edges, and poses with their covariance propagated along the path.

``Covariances`` is the mixin half of ``FrameTree`` that keeps, per frame, an optional 6×6
covariance of its edge ``tf_parent_frame`` (``_covariance``, by slot) and answers
``pose(..., covariance=True)``. The convention and the algebra are ``_uncertainty``'s:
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
from .._interpolate import bracket
from .._transform import Transform
from .common import _IDENTITY
from .walk import edge_at, times_on
from .store import FrameStore

__all__ = ["Covariances", "UncertainPose", "blended", "checked_covariance", "covariance_problem", "pose_fusion"]


class UncertainPose(NamedTuple):
    """A pose and its 6×6 covariance, from ``pose(..., covariance=True)``.

    ``covariance`` is of ``ξ = (ω, v)`` (rotation first, then translation, exponential
    coordinates) in a left perturbation ``T = exp(ξ) T̄`` of ``pose``: the uncertainty in
    the axes of the frame the pose is relative to, as pytransform3d's ``uncertainty``
    module writes it. ``(6, 6)`` at one time, ``(N, 6, 6)`` at N.
    """

    pose: Transform
    covariance: np.ndarray


def covariance_problem(value: Any) -> tuple[np.ndarray | None, str | None]:
    """``(the symmetric 6×6 float array, None)`` for a valid covariance, else ``(None, what is wrong)``
    (``"expected ..., got ..."``): a 6×6 array of finite numbers, symmetric and positive
    semi-definite, each to 1e-9 of its largest entry (the mean of it and its transpose is kept)."""
    try:
        cov = np.array(value, dtype=float)
    except (TypeError, ValueError):
        cov = np.zeros(0)
    if cov.shape != (6, 6) or not np.all(np.isfinite(cov)):
        return None, ("expected a 6x6 array of finite numbers, "
                      f"got {'shape ' + str(cov.shape) if cov.size else repr(value)}")
    scale = max(1.0, float(np.abs(cov).max()))
    if not np.allclose(cov, cov.T, rtol=0.0, atol=1e-9 * scale):
        row, col = np.unravel_index(int(np.argmax(np.abs(cov - cov.T))), cov.shape)
        return None, (f"expected a symmetric matrix, got one that is not ([{row}][{col}] is "
                      f"{float(cov[row, col])!r}, [{col}][{row}] is {float(cov[col, row])!r})")
    cov = 0.5 * (cov + cov.T)
    lowest = float(np.linalg.eigvalsh(cov)[0])
    if lowest < -1e-9 * scale:
        return None, f"expected a positive semi-definite matrix, got one with eigenvalue {lowest!r}"
    return cov, None


def checked_covariance(value: Any, frame: str) -> np.ndarray:
    """``value`` as a symmetric positive semi-definite 6×6 float array (``covariance_problem``),
    else ``FrameTreeError`` naming ``frame``."""
    cov, problem = covariance_problem(value)
    if cov is None:
        raise FrameTreeError(f"frame {frame!r}: covariance: {problem}")
    return cov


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


def blended(stamps: np.ndarray, kept: dict[float, np.ndarray], other: np.ndarray | None, times: np.ndarray,
            step: bool) -> np.ndarray:
    """The covariance ``(N, 6, 6)`` at each of ``times`` of an edge whose samples at ``stamps`` (sorted)
    carry ``kept`` (by stamp; the others count with ``other``, the edge's, or as exact).

    The two samples around each time are blended as their poses are, ``(1 − s) Σ₀ + s Σ₁`` with
    ``s`` the fraction of the interval (``linear``, ``sclerp``), or the earlier one holds (``step``);
    beyond the ends the end sample's holds.
    """
    lo, hi, s = bracket(stamps, times)
    weight = (s >= 1.0).astype(float) if step else s
    used = np.unique(np.concatenate([lo, hi]))
    fallback = np.zeros((6, 6)) if other is None else other
    table = np.array([kept.get(t, fallback) for t in stamps[used].tolist()]).reshape(-1, 6, 6)
    w = weight[:, None, None]
    return (1.0 - w) * table[np.searchsorted(used, lo)] + w * table[np.searchsorted(used, hi)]


class Covariances(FrameStore):
    """Edge covariances and the poses that carry them."""

    _covariance: dict[int, np.ndarray]
    _sample_covariance: dict[int, dict[float, np.ndarray]]  # slot -> stamp -> 6x6, of dynamic frames' samples
    _shared_covariances: set[int]  # slots whose dict above a copy of the tree shares (copied before a write)

    def _keep_covariance(self, root: bool, name: str, covariance: Any, stamp: Any) -> np.ndarray | None:
        """The checked covariance a write gives frame ``name`` (``None``: none), before anything changes
        (``root``: it has no parent): a 6×6 for an edge; with ``stamp``, a 6×6 for every sample or
        ``(N, 6, 6)``, one per sample, all NaN for a sample without one (their count is checked by
        ``_per_sample``)."""
        if covariance is None:
            return None
        if root:
            raise FrameTreeError(f"frame {name!r}: covariance: a root (no parent) has no edge to be unsure of; "
                                 "give it a parent")
        if stamp is None or np.ndim(covariance) != 3:
            return checked_covariance(covariance, name)
        out = []
        for k, value in enumerate(covariance):
            if np.shape(value) == (6, 6) and np.isnan(np.asarray(value, dtype=float)).all():
                out.append(np.full((6, 6), np.nan))  # this sample carries none
                continue
            cov, problem = covariance_problem(value)
            if cov is None:
                raise FrameTreeError(f"frame {name!r}: covariance[{k}] (of sample {k}): {problem}")
            out.append(cov)
        return np.array(out).reshape(-1, 6, 6)

    def _per_sample(self, name: str, covariance: np.ndarray | None, count: int) -> np.ndarray | None:
        """``covariance`` (from ``_keep_covariance``) as one 6×6 per sample ``(count, 6, 6)``."""
        if covariance is None or covariance.ndim == 2:
            return None if covariance is None else np.broadcast_to(covariance, (count, 6, 6))
        if len(covariance) != count:
            raise FrameTreeError(f"frame {name!r}: covariance: expected one 6x6 for every sample or "
                                 f"{count}, one per sample, got {len(covariance)}")
        return covariance

    def _put_sample_covariances(self, i: int, stamps: np.ndarray, covariances: np.ndarray | None) -> None:
        """Keep the covariances of slot ``i``'s samples just written at ``stamps`` (``None``, or a NaN
        row: they carry none, so any they replaced goes); forgets those of samples the history no
        longer holds."""
        if covariances is None:
            if self._sample_covariance.get(i):
                kept = self._own_sample_covariances(i)
                for t in np.atleast_1d(stamps).tolist():
                    kept.pop(t, None)
            return
        kept = self._own_sample_covariances(i)
        for t, cov, none in zip(np.atleast_1d(stamps).tolist(), covariances, np.isnan(covariances[:, 0, 0])):
            if none:
                kept.pop(t, None)
            else:
                kept[t] = cov
        tree: Any = self
        history = tree._dynamic[i]
        if len(kept) > 2 * len(history) + 16:  # the window dropped samples: drop their covariances too
            self._sample_covariance[i] = {t: kept[t] for t in history.stamps.tolist() if t in kept}

    def _own_sample_covariances(self, i: int) -> dict[float, np.ndarray]:
        """Slot ``i``'s covariances by stamp, to write to: its own, not one a copy of the tree shares."""
        kept = self._sample_covariance.get(i)
        if kept is None or i in self._shared_covariances:
            kept = self._sample_covariance[i] = dict(kept or {})
            self._shared_covariances.discard(i)
        return kept

    def sample_covariances(self, frame: str) -> dict[float, np.ndarray]:
        """The covariances of dynamic frame ``frame``'s samples that carry one, by stamp (copies).

        Given with ``set_transform(..., stamp=, covariance=)``; a sample without one has its
        edge's (``covariance``), if any, else none. See ``pose`` for how they are interpolated.
        """
        tree: Any = self
        i = tree._id(frame)
        kept = self._sample_covariance.get(i)
        if not kept:
            return {}
        return {t: kept[t].copy() for t in tree._dynamic[i].stamps.tolist() if t in kept}

    def _edge_covariance(self, x: int, times: np.ndarray) -> np.ndarray | None:
        """Frame slot ``x``'s edge covariance at each of ``times`` ``(N, 6, 6)`` (``blended``), ``None``: exact."""
        edge = self._covariance.get(x)
        kept = self._sample_covariance.get(x)
        if not kept:
            return None if edge is None else np.broadcast_to(edge, (len(times), 6, 6))
        tree: Any = self
        history = tree._dynamic[x]
        return blended(history.stamps, kept, edge, times, history.interpolation == "step")

    def covariance(self, frame: str) -> np.ndarray | None:
        """The 6×6 covariance of ``frame``'s edge (see ``UncertainPose``), ``None`` when it has none.

        Set with ``add_frame(..., covariance=)`` or ``set_transform(..., covariance=)``; a
        ``set_transform`` without one leaves the edge without, and ``reparent`` with
        ``keep="pose"`` (a new edge) drops it.
        """
        tree: Any = self
        cov = self._covariance.get(tree._id(frame))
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
            own = self._edge_covariance(x, times)
            if own is None:  # an exact edge adds nothing, at any order
                mean = q.dqmul(mean, edge)
            else:
                mean, cov = u.compound(mean, cov, edge, own, order)
        return mean, cov
