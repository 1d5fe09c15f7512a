"""The history of one dynamic frame's edge: stamped samples of ``tf_parent_child``.

An ``EdgeHistory`` holds sorted, distinct stamps (float seconds) and one unit dual
quaternion per stamp, in a buffer that grows by doubling, so samples arriving in order
cost O(1) each. A sample may arrive out of order (it is put in its place) or at a
stamp already held (it replaces that sample). With a history window, samples older
than ``window`` seconds before the newest are dropped, and a new sample that old is
refused.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._errors import ExtrapolationError, FrameTreeError
from .._interpolate import METHODS, bracket

__all__ = ["EdgeHistory", "check_method", "seconds"]


def check_method(method: Any, frame: str) -> str:
    """``method`` if it names an interpolation, else a ``FrameTreeError`` naming ``frame``."""
    if method not in METHODS:
        raise FrameTreeError(f"frame {frame!r}: interpolation expected one of "
                             f"{', '.join(map(repr, METHODS))}, got {method!r}")
    return method


def seconds(value: Any, what: str) -> np.ndarray:
    """``value``, a time in seconds (a number or a 1-D array of them), as finite floats."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        arr = np.asarray(None)
    if arr.dtype.kind not in "iuf" or arr.ndim > 1 or not np.all(np.isfinite(arr)):
        raise FrameTreeError(f"{what}: expected a finite time in seconds (a number or a 1-D array), "
                             f"got {value!r}")
    return arr.astype(float, copy=False)


class EdgeHistory:
    """Stamped samples of one edge, and how to interpolate between them.

    Parameters
    ----------
    interpolation : {"linear", "sclerp", "step"}
    """

    __slots__ = ("interpolation", "_t", "_dq", "_lo", "_hi")

    def __init__(self, interpolation: str) -> None:
        self.interpolation = interpolation
        self._t = np.empty(4)
        self._dq = np.empty((4, 8))
        self._lo = 0  # samples live in [_lo, _hi) of the buffers
        self._hi = 0

    def __len__(self) -> int:
        return self._hi - self._lo

    def copy(self) -> EdgeHistory:
        other = EdgeHistory(self.interpolation)
        other._t, other._dq = self.stamps.copy(), self.samples.copy()
        other._hi = len(other._t)
        return other

    @property
    def stamps(self) -> np.ndarray:
        """The stamps, sorted (a view)."""
        return self._t[self._lo:self._hi]

    @property
    def samples(self) -> np.ndarray:
        """The samples ``(N, 8)``, in stamp order (a view)."""
        return self._dq[self._lo:self._hi]

    def time_range(self) -> tuple[float, float] | None:
        """``(first, last)`` stamp, ``None`` when empty."""
        if self._hi == self._lo:
            return None
        return float(self._t[self._lo]), float(self._t[self._hi - 1])

    def latest(self) -> np.ndarray | None:
        """The newest sample, ``None`` when empty."""
        return None if self._hi == self._lo else self._dq[self._hi - 1]

    # ------------------------------------------------------------------ writing
    def _room(self, extra: int) -> None:
        """Make the buffers hold ``extra`` more samples after ``_hi``."""
        n = len(self)
        if self._hi + extra <= len(self._t):
            return
        cap = max(4, 2 * (n + extra)) if n + extra > len(self._t) // 2 else len(self._t)
        t, dq = np.empty(cap), np.empty((cap, 8))
        t[:n], dq[:n] = self.stamps, self.samples
        self._t, self._dq, self._lo, self._hi = t, dq, 0, n

    def insert(self, stamps: np.ndarray, dqs: np.ndarray, window: float | None, frame: str) -> None:
        """Add samples ``dqs`` ``(8,)`` or ``(N, 8)`` at ``stamps`` (a float or ``(N,)``).

        A sample at a stamp already held replaces it (the last one wins within one
        call). Raises ``FrameTreeError`` for a sample older than the window allows.
        """
        stamps, dqs = np.atleast_1d(stamps), np.atleast_2d(dqs)
        if len(stamps) != len(dqs):
            raise FrameTreeError(f"frame {frame!r}: expected one stamp per transform, "
                                 f"got {len(stamps)} stamps and {len(dqs)} transforms")
        if len(stamps) == 0:
            return
        newest = self._t[self._hi - 1] if len(self) else -np.inf
        if window is not None and np.min(stamps) < newest - window:
            raise FrameTreeError(
                f"frame {frame!r}: a sample at t={float(np.min(stamps))!r} is older than the history "
                f"window allows ({window:g} s before the newest sample, at t={float(newest)!r}); "
                "it would be dropped at once")
        if len(stamps) == 1:
            self._insert_one(float(stamps[0]), dqs[0])
        else:
            self._merge(stamps, dqs)
        if window is not None:
            cut = np.searchsorted(self.stamps, self._t[self._hi - 1] - window, side="left")
            self._lo += int(cut)

    def _insert_one(self, t: float, dq: np.ndarray) -> None:
        hi = self._hi
        if hi == self._lo or t > self._t[hi - 1]:  # in order: append
            self._room(1)
            self._t[self._hi], self._dq[self._hi] = t, dq
            self._hi += 1
            return
        k = self._lo + int(np.searchsorted(self.stamps, t))
        if self._t[k] == t:
            self._dq[k] = dq
            return
        self._room(1)  # may move the samples to the start of new buffers
        k = self._lo + int(np.searchsorted(self.stamps, t))
        self._t[k + 1:self._hi + 1] = self._t[k:self._hi].copy()
        self._dq[k + 1:self._hi + 1] = self._dq[k:self._hi].copy()
        self._t[k], self._dq[k] = t, dq
        self._hi += 1

    def _merge(self, stamps: np.ndarray, dqs: np.ndarray) -> None:
        if (self._hi == self._lo or stamps[0] > self._t[self._hi - 1]) and np.all(stamps[1:] > stamps[:-1]):
            self._room(len(stamps))  # in order, after the newest: append (O(new), not O(held))
            self._t[self._hi:self._hi + len(stamps)] = stamps
            self._dq[self._hi:self._hi + len(stamps)] = dqs
            self._hi += len(stamps)
            return
        t = np.concatenate([self.stamps, stamps])
        dq = np.concatenate([self.samples, dqs])
        order = np.argsort(t, kind="stable")  # equal stamps keep arrival order: old, then new
        t, dq = t[order], dq[order]
        keep = np.append(t[1:] != t[:-1], True)  # the last of each run of equal stamps
        t, dq = t[keep], dq[keep]
        self._t, self._dq, self._lo, self._hi = t, dq, 0, len(t)

    # ------------------------------------------------------------------ reading
    def bracket(self, times: np.ndarray, tolerance: float, frame: str,
                parent: str | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The samples ``(dq0, dq1, s)`` around each of ``times`` ``(N,)``.

        Times up to ``tolerance`` beyond either end hold the end sample; further out,
        an ``ExtrapolationError`` naming the edge.
        """
        if self._hi == self._lo:
            raise ExtrapolationError(ExtrapolationError.NO_DATA, frame, parent,
                                     float(times[0]) if len(times) else None, None)
        stamps = self.stamps
        early, late = times < stamps[0] - tolerance, times > stamps[-1] + tolerance
        if early.any() or late.any():
            self._extrapolation(times, early, late, frame, parent)
        lo, hi, s = bracket(stamps, times)
        samples = self.samples
        return samples.take(lo, axis=0), samples.take(hi, axis=0), s

    def _extrapolation(self, times: np.ndarray, early: np.ndarray, late: np.ndarray,
                       frame: str, parent: str | None) -> None:
        bad = early | late
        k = int(np.argmax(bad))
        kind = ExtrapolationError.PAST if early[k] else ExtrapolationError.FUTURE
        raise ExtrapolationError(kind, frame, parent, float(times[k]), self.time_range(),
                                 count=int(np.count_nonzero(bad)))
