"""timeit-style timing: calibrate a loop count, repeat, keep the best and the median.

Every timed call goes through ``measure``, so all rows share one method: the number of
calls per repeat is chosen (as ``timeit.Timer.autorange`` does) so that one repeat lasts
at least ``min_time``, then the loop is repeated ``repeat`` times. A row reports the
best repeat (the least disturbed run) and keeps the median beside it.
"""

from __future__ import annotations

import gc
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["Timing", "measure", "matmul_floor", "format_seconds"]


@dataclass(frozen=True)
class Timing:
    """Seconds per operation over ``repeat`` repeats of ``number`` calls of ``per`` operations."""

    best: float
    median: float
    repeat: int
    number: int
    per: int = 1

    def describe(self) -> str:
        """How the time was taken, e.g. ``best of 7 × 1000 calls (median 3.1 µs)``."""
        ops = self.number * self.per
        loops = f" × {ops:,} ops" if ops > 1 else ""
        return f"best of {self.repeat}{loops} (median {format_seconds(self.median)})"


def _run(fn: Callable[[], object], number: int) -> float:
    start = time.perf_counter()
    for _ in range(number):
        fn()
    return time.perf_counter() - start


def measure(fn: Callable[[], object], *, repeat: int, number: int | None = None,
            min_time: float = 0.2, per: int = 1, collect: bool = False) -> Timing:
    """Time ``fn()``, which performs ``per`` operations, and return seconds per operation.

    Parameters
    ----------
    fn : callable
        The work; called ``number`` times per repeat.
    repeat : int
        How many repeats to keep.
    number : int, optional
        Calls per repeat; by default the smallest of 1, 2, 5, 10, 20, ... reaching
        ``min_time`` (the calibration runs double as warm-up).
    min_time : float
        Seconds one repeat should last when ``number`` is calibrated.
    per : int
        Operations done by one call of ``fn`` (a loop over query pairs, say).
    collect : bool
        Leave the cyclic garbage collector on (``timeit`` turns it off). Builds of
        many objects pay for it in real use, so their rows keep it.
    """
    was_enabled = gc.isenabled()
    if not collect:
        gc.disable()
    try:
        if number is None:
            number = 1
            while True:
                elapsed = 0.0
                for n in (1, 2, 5):
                    elapsed = _run(fn, number * n)
                    if elapsed >= min_time:
                        number *= n
                        break
                else:
                    number *= 10
                    continue
                break
        times = [_run(fn, number) / (number * per) for _ in range(repeat)]
    finally:
        if was_enabled:
            gc.enable()
    return Timing(best=min(times), median=statistics.median(times), repeat=repeat, number=number, per=per)


def matmul_floor(count: int, *, repeat: int, min_time: float) -> Timing:
    """One 4×4 float64 numpy matmul ``a @ b`` per item, looped over ``count`` random pairs.

    The floor of rows that do one small thing at a time: the loop costs the same on
    both sides, and a matmul is what any 4×4-matrix library pays per step.
    """
    import numpy as np

    rng = np.random.default_rng(5)
    mats = [(m[0], m[1]) for m in rng.normal(size=(count, 2, 4, 4))]

    def matmuls() -> None:
        for a, b in mats:
            a @ b
    return measure(matmuls, repeat=repeat, min_time=min_time, per=count)


def format_seconds(seconds: float) -> str:
    """``seconds`` with a unit that leaves three significant digits (ns, µs, ms, s)."""
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if seconds >= scale:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds / 1e-9:.3g} ns"
