"""What a ``FrameTree`` keeps of its edges' covariances: ``CovarianceTable``, and the checks of a
covariance written to it.

Per frame slot, an optional 6×6 covariance of its edge ``tf_parent_frame`` (``edge``) and,
for a dynamic frame, the covariances of those of its samples that carry one, by stamp. The
convention is ``_uncertainty``'s: ``T = exp(ξ) T̄`` with ``ξ = (ω, v)`` in the parent's axes.
A copy of the table shares the samples' dictionaries until one of the two writes to one
(copy on write), as a copied tree shares its samples.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._errors import FrameTreeError
from .._interpolate import bracket
from .history import EdgeHistory

__all__ = ["CovarianceTable", "blended", "checked_covariance", "covariance_problem", "per_sample", "written_covariance"]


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


def written_covariance(root: bool, name: str, covariance: Any, stamp: Any) -> np.ndarray | None:
    """The checked covariance a write gives frame ``name`` (``None``: none), before anything changes
    (``root``: it has no parent): a 6×6 for an edge; with ``stamp``, a 6×6 for every sample or
    ``(N, 6, 6)``, one per sample, all NaN for a sample without one (their count is checked by
    ``per_sample``)."""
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


def per_sample(name: str, covariance: np.ndarray | None, count: int) -> np.ndarray | None:
    """``covariance`` (from ``written_covariance``) as one 6×6 per sample ``(count, 6, 6)``."""
    if covariance is None or covariance.ndim == 2:
        return None if covariance is None else np.broadcast_to(covariance, (count, 6, 6))
    if len(covariance) != count:
        raise FrameTreeError(f"frame {name!r}: covariance: expected one 6x6 for every sample or "
                             f"{count}, one per sample, got {len(covariance)}")
    return covariance


class CovarianceTable:
    """Per frame slot, its edge's 6×6 covariance (``edge``) and its samples' by stamp."""

    __slots__ = ("edge", "_samples", "_shared")

    def __init__(self) -> None:
        self.edge: dict[int, np.ndarray] = {}  # slot -> 6x6 covariance of its edge, where given
        self._samples: dict[int, dict[float, np.ndarray]] = {}  # slot -> stamp -> its sample's 6x6
        self._shared: set[int] = set()  # slots whose dict above a copy shares (copied before a write)

    def copy(self) -> CovarianceTable:
        """An independent copy; the samples' dictionaries are shared until either writes to one."""
        other = CovarianceTable()
        other.edge = {k: cov.copy() for k, cov in self.edge.items()}
        other._samples = dict(self._samples)
        self._shared = set(self._samples)
        other._shared = set(self._samples)
        return other

    def drop(self, slot: int) -> None:
        """Forget everything of ``slot`` (a frame removed)."""
        self.edge.pop(slot, None)
        self._samples.pop(slot, None)

    def drop_samples(self, slot: int) -> None:
        """Forget ``slot``'s samples' covariances (its samples cleared, or the frame made static)."""
        self._samples.pop(slot, None)

    def samples(self, slot: int, history: EdgeHistory) -> dict[float, np.ndarray]:
        """Copies of the covariances of ``slot``'s samples that carry one, by stamp, in stamp order."""
        kept = self._samples.get(slot)
        if not kept:
            return {}
        return {t: kept[t].copy() for t in history.stamps.tolist() if t in kept}

    def remove_sample(self, slot: int, t: float) -> None:
        """Forget the covariance of ``slot``'s sample at ``t``, if it has one."""
        if t in self._samples.get(slot, {}):
            self._own(slot).pop(t)

    def put_samples(self, slot: int, stamps: np.ndarray, covariances: np.ndarray | None,
                    history: EdgeHistory) -> None:
        """Keep the covariances of ``slot``'s samples just written at ``stamps`` (``None``, or a NaN
        row: they carry none, so any they replaced goes); forgets those of samples ``history``
        no longer holds."""
        if covariances is None:
            if self._samples.get(slot):
                kept = self._own(slot)
                for t in np.atleast_1d(stamps).tolist():
                    kept.pop(t, None)
            return
        kept = self._own(slot)
        for t, cov, none in zip(np.atleast_1d(stamps).tolist(), covariances, np.isnan(covariances[:, 0, 0])):
            if none:
                kept.pop(t, None)
            else:
                kept[t] = cov
        if len(kept) > 2 * len(history) + 16:  # the window dropped samples: drop their covariances too
            self._samples[slot] = {t: kept[t] for t in history.stamps.tolist() if t in kept}

    def at(self, slot: int, history: EdgeHistory | None, times: np.ndarray) -> np.ndarray | None:
        """``slot``'s edge covariance at each of ``times`` ``(N, 6, 6)`` (``blended``), ``None``: exact."""
        edge = self.edge.get(slot)
        kept = self._samples.get(slot)
        if not kept or history is None:
            return None if edge is None else np.broadcast_to(edge, (len(times), 6, 6))
        return blended(history.stamps, kept, edge, times, history.interpolation == "step")

    def _own(self, slot: int) -> dict[float, np.ndarray]:
        """``slot``'s covariances by stamp, to write to: its own, not one a copy shares."""
        kept = self._samples.get(slot)
        if kept is None or slot in self._shared:
            kept = self._samples[slot] = dict(kept or {})
            self._shared.discard(slot)
        return kept
