"""The history of one dynamic frame's edge: stamped samples of ``tf_parent_child``.

An ``EdgeHistory`` holds sorted, distinct stamps (float seconds) and one unit dual
quaternion per stamp, in a buffer that grows by doubling, so samples arriving in order
cost O(1) each. The buffer starts on a cache line, so one sample is one line. For
ScLERP it also keeps, built when first asked for and kept up to date from where the
samples last changed, each sample's relative ``δ = a* b`` to the next, which a query
would otherwise recompute at every time. A sample may arrive out of order (it is put in its place) or at a
stamp already held (it replaces that sample). With a history window, samples older
than ``window`` seconds before the newest are dropped, and a new sample that old is
refused.

Reading is ``check`` then ``values`` at an array of times (rows ``(8, N)``), or
``value_at`` at one time: the same window, bracket and interpolation in plain floats.
"""

from __future__ import annotations

from typing import Any, NoReturn

import numpy as np

from .. import _quaternion as q
from .._errors import ExtrapolationError, FrameTreeError
from .._interpolate import METHODS, bracket, bracket_one, hold_ends, interpolate_rows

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


def _aligned(rows: int) -> np.ndarray:
    """An empty ``(rows, 8)`` float buffer that starts on a 64-byte boundary."""
    raw = np.empty(8 * rows + 8)
    skip = (-raw.ctypes.data % 64) // 8
    return raw[skip:skip + 8 * rows].reshape(rows, 8)


class EdgeHistory:
    """Stamped samples of one edge, and how to interpolate between them.

    Parameters
    ----------
    interpolation : {"linear", "sclerp", "step"}
    """

    __slots__ = ("interpolation", "_t", "_dq", "_lo", "_hi", "_rel", "_ok", "_borrowed")

    batched = True  # the time queries may interpolate many edge histories in one call, through ``rows``

    def __init__(self, interpolation: str) -> None:
        self.interpolation = interpolation
        self._t = np.empty(4)
        self._dq = _aligned(4)
        self._lo = 0  # samples live in [_lo, _hi) of the buffers
        self._hi = 0
        self._rel: np.ndarray | None = None  # _rel[k]: what interpolation keeps of samples k and k + 1 (_relative)
        self._ok = 0  # ... for k in [_lo, _ok)
        self._borrowed = False  # _t and _dq may be shared with a copy: copy them before writing

    def __len__(self) -> int:
        return self._hi - self._lo

    def copy(self) -> EdgeHistory:
        """An independent copy, in O(1): both share the buffers until one of them writes
        (``insert``, ``remove``), which first takes its own (copy on write). A tree copied
        for a reader in another thread is so made without copying its samples."""
        other = object.__new__(EdgeHistory)
        other.interpolation = self.interpolation
        other._t, other._dq, other._lo, other._hi = self._t, self._dq, self._lo, self._hi
        other._rel, other._ok = None, self._lo
        other._borrowed = self._borrowed = True
        return other

    def _own(self) -> None:
        """Take private buffers before writing, if they may be shared with a copy."""
        if self._borrowed:
            dq = _aligned(len(self._dq))
            dq[:] = self._dq
            self._t, self._dq, self._borrowed = self._t.copy(), dq, False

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
        t, dq = np.empty(cap), _aligned(cap)
        t[:n], dq[:n] = self.stamps, self.samples
        if self._rel is not None:
            rel, valid = _aligned(cap), max(0, self._ok - self._lo)
            rel[:valid] = self._rel[self._lo:self._ok]
            self._rel, self._ok = rel, valid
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
        self.check_window(stamps, window, frame)
        self._own()
        if len(stamps) == 1:
            self._insert_one(float(stamps[0]), dqs[0])
        else:
            self._merge(stamps, dqs)
        if window is not None:
            cut = np.searchsorted(self.stamps, self._t[self._hi - 1] - window, side="left")
            self._lo += int(cut)
            self._ok = max(self._ok, self._lo)

    def check_window(self, stamps: np.ndarray, window: float | None, frame: str) -> None:
        """Refuse (``FrameTreeError``) samples at ``stamps`` older than ``window`` allows."""
        newest = self._t[self._hi - 1] if len(self) else -np.inf
        if window is not None and len(stamps) and np.min(stamps) < newest - window:
            raise FrameTreeError(
                f"frame {frame!r}: a sample at t={float(np.min(stamps))!r} is older than the history "
                f"window allows ({window:g} s before the newest sample, at t={float(newest)!r}); "
                "it would be dropped at once")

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
            self._ok = min(self._ok, max(k - 1, self._lo))
            return
        self._room(1)  # may move the samples to the start of new buffers
        k = self._lo + int(np.searchsorted(self.stamps, t))
        self._ok = min(self._ok, max(k - 1, self._lo))
        self._t[k + 1:self._hi + 1] = self._t[k:self._hi].copy()
        self._dq[k + 1:self._hi + 1] = self._dq[k:self._hi].copy()
        self._t[k], self._dq[k] = t, dq
        self._hi += 1

    def clear(self) -> None:
        """Drop every sample."""
        self._lo = self._hi = self._ok = 0
        self._rel = None

    def jumps_back(self, stamps: np.ndarray, threshold: float) -> bool:
        """Whether one of ``stamps`` is more than ``threshold`` seconds before the newest sample
        (a clock that jumped back)."""
        return bool(len(self) and len(stamps) and np.min(stamps) < self._t[self._hi - 1] - threshold)

    def remove(self, t: float) -> bool:
        """Drop the sample at stamp ``t`` exactly; whether there was one."""
        k = self._lo + int(np.searchsorted(self.stamps, t))
        if k == self._hi or self._t[k] != t:
            return False
        self._own()
        self._t[k:self._hi - 1] = self._t[k + 1:self._hi].copy()
        self._dq[k:self._hi - 1] = self._dq[k + 1:self._hi].copy()
        self._hi -= 1
        self._ok = min(self._ok, max(k - 1, self._lo))
        return True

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
        self._t, self._dq = t[keep], _aligned(int(np.count_nonzero(keep)))
        self._dq[:] = dq[keep]
        self._lo, self._hi, self._rel, self._ok = 0, len(self._t), None, 0

    # ------------------------------------------------------------------ reading
    def check(self, times: np.ndarray, tolerance: float, frame: str, parent: str | None) -> None:
        """Raise ``ExtrapolationError`` (naming the edge) unless every one of ``times`` has data.

        Times up to ``tolerance`` beyond either end count as covered: the end sample holds.
        """
        if self._hi == self._lo:
            self._refuse(times, tolerance, frame, parent)
        early = times < self._t[self._lo] - tolerance
        late = times > self._t[self._hi - 1] + tolerance
        if early.any() or late.any():
            self._refuse(times, tolerance, frame, parent)

    def bracket_at(self, t: float, tolerance: float, frame: str, parent: str | None) -> tuple[int, float]:
        """``bracket_one`` at one time ``t`` (a float), checked first as ``check`` checks (and
        with its error): the buffer index of the earlier sample, and the fraction."""
        lo, hi, stamps = self._lo, self._hi, self._t
        if hi > lo:
            first, last = stamps.item(lo), stamps.item(hi - 1)
            if first - tolerance <= t <= last + tolerance:
                return bracket_one(stamps, lo, hi, first, last, t)
        self._refuse(np.array([t]), tolerance, frame, parent)

    def value_at(self, t: float, tolerance: float, frame: str, parent: str | None) -> tuple[float, ...] | list[float]:
        """The edge at one time ``t`` (checked, as ``check`` does), as 8 floats: ``values`` for
        one time, in plain floats (numpy's per-call cost would outweigh the arithmetic)."""
        k, s = self.bracket_at(t, tolerance, frame, parent)
        if s >= 1.0:
            return self._dq[k + 1].tolist()
        a = self._dq[k].tolist()
        if s <= 0.0 or self.interpolation == "step":
            return a
        if self._rel is None or self._ok <= k:
            self._relative()
        step = self._rel[k].tolist()  # type: ignore[index]
        return q.dq_screw_scalar(a, step, s) if self.interpolation == "sclerp" else q.dq_lerp_scalar(a, step, s)

    def rows(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The samples around each of ``times`` ``(N,)``, as rows ``(8, N)``, and the fractions.

        Returns ``(dq0, dq1, s)``. Call ``check`` first; beyond the ends the end sample holds.
        """
        lo, hi, s = bracket(self.stamps, times)
        samples = self.samples
        return _rows(samples, lo), _rows(samples, hi), s

    def values(self, times: np.ndarray) -> np.ndarray:
        """The edge at each of ``times`` ``(N,)`` (call ``check`` first), as rows ``(8, N)``."""
        if self.interpolation == "step" or len(self) < 2:
            return interpolate_rows(*self.rows(times), self.interpolation)
        lo, hi, s = bracket(self.stamps, times)
        samples = self.samples
        a, steps = _rows(samples, lo), _rows(self._relative(), lo)
        out = q.dq_screw_rows(a, steps, s) if self.interpolation == "sclerp" else q.dq_lerp_rows(a, steps, s)
        return hold_ends(out, a, s, lambda end: _rows(samples, hi[end]))

    def _relative(self) -> np.ndarray:
        """What the interpolation keeps of each sample and the next, ``(len - 1, 8)`` (a view):
        for ScLERP ``δ = ±a* b`` (``w ≥ 0``), for linear its turn and change of translation
        (``dq_lerp_steps_rows``)."""
        end = self._hi - 1
        if self._rel is None:
            self._rel, self._ok = _aligned(len(self._dq)), self._lo
        ok = self._ok
        if ok < end:
            dq = self._dq
            steps = q.dq_relative_rows if self.interpolation == "sclerp" else q.dq_lerp_steps_rows
            self._rel[ok:end] = steps(np.ascontiguousarray(dq[ok:end].T), np.ascontiguousarray(dq[ok + 1:end + 1].T)).T
            self._ok = end
        return self._rel[self._lo:end]

    def _refuse(self, times: np.ndarray, tolerance: float, frame: str, parent: str | None) -> NoReturn:
        """The ``ExtrapolationError`` for the first of ``times`` without data (some has none)."""
        if self._hi == self._lo:
            raise ExtrapolationError(ExtrapolationError.NO_DATA, frame, parent,
                                     float(times[0]) if len(times) else None, None)
        early = times < self._t[self._lo] - tolerance
        bad = early | (times > self._t[self._hi - 1] + tolerance)
        k = int(np.argmax(bad))
        kind = ExtrapolationError.PAST if early[k] else ExtrapolationError.FUTURE
        raise ExtrapolationError(kind, frame, parent, float(times[k]), self.time_range(),
                                 count=int(np.count_nonzero(bad)))


def _rows(stack: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``stack[index]`` as component-first rows ``(8, N)``."""
    return np.ascontiguousarray(stack.take(index, axis=0).T)
