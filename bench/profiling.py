"""cProfile of a row's frametree operation, for rows that miss their goal.

The operation is repeated until the profile covers ``min_time`` seconds, and each
function is listed with its share of the total: own time (``tottime``) and time
including callees (``cumtime``). cProfile adds a roughly constant cost per call, so
shares of many tiny calls are inflated; read the list as "where the time goes", not as
exact numbers.
"""

from __future__ import annotations

import cProfile
import pstats
import time
from collections.abc import Callable

__all__ = ["profile_text"]


def profile_text(fn: Callable[[], object], *, limit: int = 15, min_time: float = 1.0) -> str:
    """The ``limit`` functions with the most own time while running ``fn``, as a text table."""
    profiler = cProfile.Profile()
    runs, start = 0, time.perf_counter()
    while runs == 0 or time.perf_counter() - start < min_time:
        profiler.runcall(fn)
        runs += 1
    stats = pstats.Stats(profiler).stats  # {(file, line, name): (primitive calls, calls, tottime, cumtime, callers)}
    total = sum(tt for _, _, tt, _, _ in stats.values())
    top = sorted(stats.items(), key=lambda item: -item[1][2])[:limit]
    lines = [f"{runs} run(s), {total:.3f} s profiled; per run: {total / runs * 1e3:.3f} ms",
             f"{'own %':>6} {'cum %':>6} {'calls/run':>10}  function"]
    for (file, line, name), (_, calls, tt, ct, _) in top:
        where = name if file == "~" else f"{file.rsplit('/', 1)[-1]}:{line}({name})"
        lines.append(f"{100 * tt / total:6.1f} {100 * ct / total:6.1f} {calls / runs:10.1f}  {where}")
    return "\n".join(lines)
