"""Interpolation between stacked rigid-transform samples, at many times at once.

numpy only; knows nothing of frames. Samples are unit dual quaternions ``(N, 8)`` at
sorted, distinct stamps ``(N,)``. Three ways to go from one sample to the next, with
``s`` in ``[0, 1]`` the fraction of the way:

* ``"linear"``: the translation moves on the straight line (lerp) and the rotation
  turns at a constant rate the shorter way round (SLERP), each on its own. This is
  tf2's, so tf2's numbers come out.
* ``"sclerp"``: screw linear interpolation of the dual quaternion,
  ``σ(s) = σ₀ (σ₀* σ₁)^s`` (``Transform.interpolate``): the body screws about one
  fixed axis, so a point turning about an offset axis stays on its arc.
* ``"step"``: the earlier sample holds until the next one.

At ``s = 0`` and ``s = 1`` every method gives the end sample's own numbers exactly.

``bracket_one`` is ``bracket`` for one time in plain floats (a query at one time, where
numpy's per-call cost would be most of it); an edge history interpolates that one time
from what it keeps per interval (``_quaternion.dq_lerp_scalar``, ``dq_screw_scalar``),
by the closed-form turn ``_quaternion.turn_scales`` that the stacked path uses too.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from . import _quaternion as q

__all__ = ["METHODS", "bracket", "bracket_one", "hold_ends", "interpolate", "interpolate_rows",
           "sample"]

METHODS = ("linear", "sclerp", "step")


def interpolate(dq0: np.ndarray, dq1: np.ndarray, s: np.ndarray, method: str) -> np.ndarray:
    """The pose ``s`` of the way from ``dq0`` to ``dq1``, pairwise over stacks.

    Parameters
    ----------
    dq0, dq1 : ndarray, shape (N, 8)
        Unit dual quaternions: the earlier and the later sample of each pair.
    s : ndarray, shape (N,)
        Fractions in ``[0, 1]``.
    method : {"linear", "sclerp", "step"}

    Returns
    -------
    ndarray, shape (N, 8)
    """
    return interpolate_rows(np.ascontiguousarray(dq0.T), np.ascontiguousarray(dq1.T), s, method).T


def interpolate_rows(a: np.ndarray, b: np.ndarray, s: np.ndarray, method: str) -> np.ndarray:
    """``interpolate`` on component-first rows: ``a``, ``b`` and the result ``(8, N)``."""
    if method == "step":
        return np.where(s >= 1.0, b, a)
    if method == "linear":
        out = q.dq_lerp_rows(a, q.dq_lerp_steps_rows(a, b), s)
    elif method == "sclerp":
        out = q.dq_sclerp_rows(a, b, s)
    else:
        raise ValueError(f"interpolation: expected one of {', '.join(METHODS)}, got {method!r}")
    return hold_ends(out, a, s, lambda end: b[:, end])


def hold_ends(out: np.ndarray, a: np.ndarray, s: np.ndarray,
              later: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """``out`` (rows ``(8, N)``) with the end samples' own numbers where ``s`` is 0 or 1.

    ``a`` holds the earlier samples' rows; ``later(mask)`` gives the later ones' where ``mask``.
    """
    start, end = s <= 0.0, s >= 1.0
    if start.any():
        out[:, start] = a[:, start]
    if end.any():
        out[:, end] = later(end)
    return out


def bracket(stamps: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The samples around each time: indices ``lo``, ``hi`` and the fraction ``s``.

    ``stamps`` is sorted and non-empty; ``times`` outside its range get ``s`` clipped to
    0 or 1 (the end sample holds). A time equal to a stamp gets that sample with
    ``s = 0`` (or ``s = 1`` at the last stamp).
    """
    n = len(stamps)
    if n == 1:
        zero = np.zeros(len(times), dtype=np.int64)
        return zero, zero, np.zeros(len(times))
    # guess each bracket as if the stamps were evenly spaced, and search only where that
    # missed: at a steady sample rate no time needs the binary search's cache misses
    first, last = stamps[0], stamps[-1]
    guess = (times - first) * ((n - 1) / (last - first))
    np.minimum(np.maximum(guess, 0.0, out=guess), n - 2.0, out=guess)  # (np.clip costs µs more per call)
    lo = guess.astype(np.int64)
    hi = lo + 1
    t0, t1 = stamps.take(lo), stamps.take(hi)
    missed = np.flatnonzero((t0 > times) | (times >= t1))
    if len(missed):
        found = np.searchsorted(stamps, times[missed], side="right")
        np.minimum(np.maximum(found, 1, out=found), n - 1, out=found)
        hi[missed], lo[missed] = found, found - 1
        t0[missed], t1[missed] = stamps[found - 1], stamps[found]
    s = (times - t0) / (t1 - t0)
    np.minimum(np.maximum(s, 0.0, out=s), 1.0, out=s)
    return lo, hi, s


def bracket_one(stamps: np.ndarray, lo: int, hi: int, first: float, last: float, t: float) -> tuple[int, float]:
    """``bracket`` for one time ``t`` in plain floats, on the sorted stamps in ``stamps[lo:hi]``
    (non-empty; ``first`` and ``last`` are its ends, which the caller has read): the index ``k``
    (into ``stamps``) of the earlier sample and the fraction ``s`` (the later sample is
    ``k + 1``, or ``k`` for a single stamp), as ``bracket`` gives them."""
    n = hi - lo
    if n == 1:
        return lo, 0.0
    guess = (t - first) * ((n - 1) / (last - first))  # as if evenly spaced; searched only where that misses
    k = lo if guess <= 0.0 else hi - 2 if guess >= n - 2 else lo + int(guess)
    t0, t1 = stamps.item(k), stamps.item(k + 1)
    if t0 > t or t >= t1:
        found = int(stamps[lo:hi].searchsorted(t, side="right"))
        k = lo - 1 + (1 if found < 1 else n - 1 if found > n - 1 else found)
        t0, t1 = stamps.item(k), stamps.item(k + 1)
    s = (t - t0) / (t1 - t0)
    return k, 0.0 if s <= 0.0 else 1.0 if s >= 1.0 else s


def sample(stamps: np.ndarray, samples: np.ndarray, times: np.ndarray, method: str) -> np.ndarray:
    """The poses ``(len(times), 8)`` that ``samples`` at ``stamps`` give at ``times``."""
    lo, hi, s = bracket(stamps, times)
    return interpolate(samples[lo], samples[hi], s, method)
